"""Table 2's criterion, the cost curve (bcast.paper_repro.config.CostRule, stats.cost_curve_outcomes).

Synthetic curves with a known answer: a noisy flat level converges, a curve
still falling or rising by more than the factor over the last tenth does not,
one that settled above its start does not, and divergence is the engine's step.
"""
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bcast.paper_repro import stats
from bcast.paper_repro.config import CostRule, ReproConfig
from bcast.testing.strategies import cost_curves

K = 2000
NEVER = -1


def _grade(curves, steps=None, horizon=K, factor=2.0):
    curves = np.atleast_2d(np.asarray(curves, dtype=float))
    steps = np.full(curves.shape[0], NEVER) if steps is None else np.asarray(steps)
    return list(stats.cost_curve_outcomes(curves, steps, horizon, factor))


def _falling_then_flat(level=10.0, start=1e4, knee=1000, k=K):
    t = np.arange(k + 1)
    return np.where(t < knee, start * (level / start) ** (t / knee), level)


def test_the_rule_is_the_documented_one():
    rule = ReproConfig().cost_rule
    assert rule == CostRule(tail=0.1, factor=2.0, points=21)
    assert ReproConfig.make(quick=True).cost_rule == rule  # quick mode grades the same way


def test_settled_noisy_curve_with_alternating_perturbed_states_converges():
    rng = np.random.default_rng(0)
    curve = _falling_then_flat() * rng.lognormal(0, 0.3, K + 1)
    curve[1::2] *= 3.0  # perturbed (odd k) states cost more: the median absorbs it
    assert _grade(curve) == ["converge"]


def test_curve_still_falling_fast_in_the_last_tenth_does_not_converge():
    t = np.arange(K + 1)
    curve = 1e6 * 10.0 ** (-t / 200)  # one decade per 200 steps, to the end
    assert _grade(curve) == ["no-convergence"]
    assert _grade(curve, factor=20.0) == ["converge"]  # within a factor 20 it is "settled"


def test_rising_curve_does_not_converge():
    t = np.arange(K + 1)
    assert _grade(1.0 + 1e-6 * np.exp(t / 100.0)) == ["no-convergence"]


def test_curve_that_settles_above_its_start_does_not_converge():
    t = np.arange(K + 1)
    curve = np.where(t < 100, 10.0, 1000.0)
    assert _grade(curve) == ["no-convergence"]


def test_divergence_is_the_engines_step_and_is_graded_at_the_horizon():
    curve = _falling_then_flat()
    diverged = curve.copy()
    diverged[1500:] = np.nan
    assert _grade([diverged], [1500]) == ["diverge"]
    assert _grade([curve], [1500], horizon=1000) == ["converge"]  # diverged only after the horizon


def test_exactly_zero_cost_converges():
    curve = _falling_then_flat()
    curve[500:] = 0.0
    assert _grade(curve) == ["converge"]


def test_horizon_shorter_than_twice_the_window_is_refused():
    with pytest.raises(ValueError):
        stats.running_median_tail(np.ones((1, 10)), 20)


@given(cost_curves(), st.floats(1e-6, 1e6), st.sampled_from([500, 1000, 2000, 4000]))
def test_outcome_is_scale_free_and_depends_only_on_the_prefix(curve, scale, horizon):
    base = _grade(curve, horizon=horizon)
    assert _grade(scale * curve, horizon=horizon) == base
    assert _grade(curve[: horizon + 1], horizon=horizon) == base


@given(cost_curves())
def test_a_looser_factor_never_turns_a_converged_curve_into_another_outcome(curve):
    grades = [_grade(curve, factor=f)[0] for f in (1.5, 2.0, 4.0)]
    for tight, loose in zip(grades, grades[1:]):
        assert tight != "converge" or loose == "converge"
