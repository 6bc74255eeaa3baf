"""The controller pieces: eq. (4), (7)-(8), (13), the limits and the feedback f."""
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from bcast.errors import InputError
from bcast.sim.controllers import (
    cdrm,
    effective_gain,
    identity,
    make_controller,
    modified,
    project_ball,
    saturate,
    standard,
)
from bcast.sim.controllers import CONTROLLERS
from bcast.sim.feedback import feedback
from bcast.theory.gains import Constant, Gains

finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
d_arrays = hnp.arrays(np.float64, hnp.array_shapes(min_dims=3, max_dims=3, max_side=4), elements=finite)
levels = st.floats(1e-3, 10.0)


@given(d_arrays, levels)
def test_saturate_is_gamma(d, e):
    out, active = saturate(e).apply(d)
    np.testing.assert_array_equal(out, np.sign(d) * np.minimum(np.abs(d), e))  # eq. (7)
    assert np.abs(out).max(initial=0.0) <= e
    np.testing.assert_array_equal(active, (np.abs(d) > e).any(axis=(-2, -1)))


@given(d_arrays, levels)
def test_project_ball_limits_each_robot(d, e):
    out, active = project_ball(e).apply(d)
    norm = np.sqrt((d * d).sum(-1))
    out_norm = np.sqrt((out * out).sum(-1))
    assert (out_norm <= e * (1 + 4 * np.finfo(float).eps)).all()
    inside = norm <= e
    np.testing.assert_array_equal(out[inside], d[inside])  # untouched inside the ball
    # Projected robots keep their direction: out = t d with t in (0, 1].
    over = ~inside & (norm > 0)
    np.testing.assert_allclose(out[over] * norm[over][:, None] / e, d[over], rtol=1e-12, atol=1e-300)
    np.testing.assert_array_equal(active, over.any(axis=-1))


def test_identity_passes_d():
    d = np.arange(12.0).reshape(1, 6, 2)
    out, active = identity().apply(d)
    assert out is d and not active.any()


def _gains(a=0.3, c=2.0):
    return Gains(Constant(a), Constant(c))


def test_standard_step_is_eq4():
    ctrl = standard(_gains())
    x0 = np.zeros((2, 3, 2))
    state = ctrl.init(x0)
    beta = np.array([[[1, -1], [1, 1], [-1, -1]], [[-1, 1], [1, -1], [1, 1]]], dtype=float)
    y0 = np.array([10.0, 20.0])
    u, state, info = ctrl.step(0, state, y0, beta)
    np.testing.assert_array_equal(u, 2.0 * beta)  # c(k) beta
    np.testing.assert_array_equal(state.xi1, beta)
    np.testing.assert_array_equal(state.xi2, 2.0 * beta)
    np.testing.assert_array_equal(state.xi3, y0)
    assert info == {}
    y1 = np.array([14.0, 12.0])
    u, held, info = ctrl.step(1, state, y1, None)
    delta = y1 - y0
    expected = -2.0 * beta - 0.3 * (delta / 2.0)[:, None, None] / beta
    np.testing.assert_allclose(u, expected, rtol=1e-15)
    assert held is state  # odd k: memory held
    np.testing.assert_array_equal(info["delta_J"], delta)
    np.testing.assert_array_equal(info["ahat"], [0.3, 0.3])
    assert not info["saturated"].any()


def test_modified_step_is_eq7_and_eq13():
    a, c, e = 0.3, 2.0, 0.5
    ctrl = modified(_gains(a, c), e)
    beta = np.ones((2, 1, 2))
    state = ctrl.init(np.zeros((2, 1, 2)))
    _, state, _ = ctrl.step(0, state, np.array([0.0, 0.0]), beta)
    y1 = np.array([1.0, 10.0])  # |d| = a |dJ| / c = 0.15 and 1.5
    u, _, info = ctrl.step(1, state, y1, None)
    np.testing.assert_allclose(u[0], -2.0 - 0.15)
    np.testing.assert_allclose(u[1], -2.0 - 0.5)
    np.testing.assert_array_equal(info["saturated"], [False, True])
    # eq. (13): ahat = e c / |dJ| if |dJ| > c e / a (= 3.33), else a; with |beta| = 1 it is the applied gain.
    np.testing.assert_allclose(info["ahat"], [a, e * c / 10.0])
    np.testing.assert_allclose(-(u[1] + 2.0), info["ahat"][1] * (10.0 / c))


def test_effective_gain_formula():
    got = effective_gain(0.2, 1.0, 0.5, np.array([-10.0, 1.0, 0.0, 2.5, 2.6]))
    np.testing.assert_allclose(got, [0.05, 0.2, 0.2, 0.2, 0.5 / 2.6])
    np.testing.assert_array_equal(effective_gain(0.2, 1.0, None, np.array([5.0])), [0.2])


def test_cdrm_uses_c_bar_everywhere():
    ctrl = cdrm(_gains(0.3, 2.0), 0.7)
    beta = np.ones((1, 1, 1))
    state = ctrl.init(np.zeros((1, 1, 1)))
    u, state, _ = ctrl.step(0, state, np.array([1.0]), beta)
    np.testing.assert_array_equal(u, [[[0.7]]])
    u, _, _ = ctrl.step(1, state, np.array([2.0]), None)
    np.testing.assert_allclose(u, [[[-0.7 - 0.3 * 1.0 / 0.7]]])
    assert "interpretation" in CONTROLLERS["cdrm"].note


@pytest.mark.parametrize(
    "call",
    [
        lambda: modified(_gains(), None),
        lambda: modified(_gains(), 0.0),
        lambda: modified(_gains(), -1.0),
        lambda: modified(_gains(), float("nan")),
        lambda: modified(_gains(), 0.5, limit="manhattan"),
        lambda: cdrm(_gains(), -1.0),
        lambda: make_controller("fancy", _gains()),
        lambda: feedback("quantize"),
        lambda: feedback("quantize", q=0.0),
        lambda: feedback("noise"),
        lambda: feedback("noise", sigma=-1.0),
        lambda: feedback("cube"),
    ],
)
def test_bad_input_is_input_error(call):
    with pytest.raises(InputError):
        call()


def test_feedback_functions():
    J = np.array([0.26, 1.0, 2.5])
    np.testing.assert_array_equal(feedback("identity").apply(J), J)
    np.testing.assert_array_equal(feedback("log").apply(J), np.log(J))
    np.testing.assert_allclose(feedback("quantize", q=0.5).apply(J), [0.5, 1.0, 2.5])
    z = np.array([1.0, -2.0, 0.0])
    np.testing.assert_array_equal(feedback("noise", sigma=0.1).apply(J, z), J + 0.1 * z)
    assert feedback("noise", sigma=0.1).needs_noise and not feedback("log").needs_noise
