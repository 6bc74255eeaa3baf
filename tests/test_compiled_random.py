"""The stream contract inside kernels (sim/compiled.py) against numpy's generators and scipy."""
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bcast.sim.config import run_streams
from bcast.theory.perturbations import PERTURBATION_NAMES, make_perturbation
from bcast.testing import strategies as S

cr = pytest.importorskip("bcast.sim.compiled")
numba = pytest.importorskip("numba")


def _kernel_state(seed, stream_key, r, child):
    state = np.empty(4, dtype=np.uint64)
    prefix = cr.entropy_prefix(seed, stream_key)
    cr.stream_state(prefix, np.uint64(r), child, state, cr.entropy_scratch(prefix))
    return state


@given(st.integers(0, 2**70), st.lists(st.integers(0, 2**40), max_size=3).map(tuple), st.integers(0, 2**40))
def test_streams_rebuilt_in_the_kernel_are_numpys_bit_for_bit(seed, stream_key, r):
    beta, noise = run_streams(seed, r, stream_key)
    state = _kernel_state(seed, stream_key, r, False)
    assert [int(cr.pcg64_next(state)) for _ in range(4)] == [int(w) for w in beta.bit_generator.random_raw(4)]
    state = _kernel_state(seed, stream_key, r, True)
    assert [cr.next_double(state) for _ in range(3)] == noise.random(3).tolist()


def test_a_planted_seeding_slip_is_caught():
    """The check above can fail: run r + 1's stream, or the seed's words without padding, differ."""
    beta, _ = run_streams(5, 3)
    expected = int(beta.bit_generator.random_raw())
    assert int(cr.pcg64_next(_kernel_state(5, (), 4, False))) != expected
    state = np.empty(4, dtype=np.uint64)
    unpadded = np.array([5], dtype=np.uint64)  # the seed's words without the zero padding
    cr.stream_state(unpadded, np.uint64(3), False, state, cr.entropy_scratch(unpadded))
    assert int(cr.pcg64_next(state)) != expected


@pytest.mark.parametrize("name", PERTURBATION_NAMES)
@given(seed=st.integers(0, 2**32 - 1), block=S.block_shapes, steps=st.integers(1, 3))
def test_kernel_step_draws_equal_the_samplers(name, seed, block, steps):
    perturbation = make_perturbation(name)
    expected = perturbation.sample(run_streams(seed, 0)[0], (steps, *block))
    state = _kernel_state(seed, (), 0, False)
    a, b = getattr(perturbation, "a", np.nan), getattr(perturbation, "b", np.nan)
    out = np.empty(int(np.prod(block)))
    got = []
    for _ in range(steps):
        cr.draw_step(state, name, a, b, out)
        got.append(out.reshape(block).copy())
    assert np.array_equal(np.stack(got), expected)


def test_segmented_uniform_parameters_reach_the_kernel():
    perturbation = make_perturbation("segmented-uniform", a=0.25, b=4.0)
    expected = perturbation.sample(run_streams(9, 0)[0], (6, 2))
    out = np.empty(12)
    cr.draw_step(_kernel_state(9, (), 0, False), "segmented-uniform", 0.25, 4.0, out)
    assert np.array_equal(out.reshape(6, 2), expected)


def test_ndtri_is_scipys_bit_for_bit():
    from scipy.special import ndtri

    @numba.njit
    def many(u, out):
        for i in range(u.size):
            out[i] = cr.ndtri(u[i])

    u = np.random.default_rng(0).random(200_000)
    edges = [0.0, 1.0, 0.5, 2.0**-54, 2.0**-1074, 1 - 2.0**-53, 0.13533528323661269189,
             1 - 0.13533528323661269189, np.exp(-32.0), -0.5, 1.5, np.nan]
    u = np.concatenate([u, u * 1e-10, u * 1e-300, 1 - u * 1e-12, edges])
    out = np.empty_like(u)
    many(u, out)
    assert np.array_equal(out, ndtri(u), equal_nan=True)


@given(st.integers(0, 2**64 - 1), st.integers(0, 2**64 - 1))
def test_the_widening_multiply_is_exact(a, b):
    expected = (a * b) >> 64
    assert int(cr.mulhi(np.uint64(a), np.uint64(b))) == expected
    assert int(cr.mulhi_by_halves(np.uint64(a), np.uint64(b))) == expected
