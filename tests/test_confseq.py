"""The anytime-valid intervals of bcast.sim.confseq: coverage at every look at once, conservative ends, validity.

The coverage property is the issue's "Done when": over laws with a known mean, the interval covers
the mean at every batch simultaneously in at least 1 - alpha of 1,000 repeated experiments (vectorised:
the 1,000 experiments are one array).  The same harness applied to the fixed-n t interval, looked at
after every batch, misses far more often: the test can fail.
"""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bcast.sim import confseq
from bcast.testing import strategies as S

EXPERIMENTS = 1000
ALPHA = 0.05
LOOKS = tuple(range(10, 201, 10))  # a look after every batch of 10, up to 200 runs


def _misses(lo, hi, mean) -> int:
    """Experiments whose interval missed the mean at some look."""
    return int(((lo > mean) | (hi < mean)).any(axis=-1).sum())


@settings(max_examples=6)
@given(S.bounded_laws(), st.integers(0, 2**32 - 1))
def test_covers_the_mean_at_every_look_at_once(law, seed):
    x = law.sample(np.random.default_rng(seed), (EXPERIMENTS, LOOKS[-1]))
    lo, hi = confseq.confidence_sequence(x, LOOKS, alpha=ALPHA)
    assert _misses(lo, hi, law.mean) <= ALPHA * EXPERIMENTS, law.name
    assert (np.diff(lo, axis=-1) >= 0).all() and (np.diff(hi, axis=-1) <= 0).all()  # the running intersection


def test_the_coverage_harness_catches_a_fixed_n_interval_looked_at_after_every_batch():
    """The t interval is valid for one n fixed in advance; peeking after every batch breaks it."""
    from scipy.special import stdtrit

    x = np.random.default_rng(7).beta(2, 5, size=(EXPERIMENTS, LOOKS[-1]))
    lo, hi = np.empty((EXPERIMENTS, len(LOOKS))), np.empty((EXPERIMENTS, len(LOOKS)))
    for j, n in enumerate(LOOKS):
        half = stdtrit(n - 1, 1 - ALPHA / 2) * x[:, :n].std(axis=1, ddof=1) / math.sqrt(n)
        lo[:, j], hi[:, j] = x[:, :n].mean(axis=1) - half, x[:, :n].mean(axis=1) + half
    assert _misses(lo, hi, 2 / 7) > 2 * ALPHA * EXPERIMENTS  # measured: about 0.2


def _grid_interval(x, alpha, points=4001):
    """An independent oracle: the paper's capital written out per candidate on a grid, in plain Python loops."""
    bets, total, squares, s2 = [], 0.0, 0.0, 0.25
    for i, value in enumerate(x, start=1):
        bets.append(math.sqrt(2 * math.log(2 / alpha) / (s2 * i * math.log(1 + i))))  # from x_1 .. x_{i-1}
        total += value
        squares += (value - (0.5 + total) / (i + 1)) ** 2
        s2 = (0.25 + squares) / (i + 1)
    inside = []
    for k in range(points):
        m = k / (points - 1)
        plus = minus = 1.0
        for value, bet in zip(x, bets):
            plus *= 1 + min(bet, 0.5 / m if m > 0 else math.inf) * (value - m)
            minus *= 1 - min(bet, 0.5 / (1 - m) if m < 1 else math.inf) * (value - m)
        if max(0.5 * plus, 0.5 * minus) < 1 / alpha:
            inside.append(m)
    return inside


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_ends_contain_every_candidate_the_capital_keeps(seed):
    """Conservative: every grid candidate whose capital stays below 1/alpha lies in the reported interval,
    and the reported ends are within a grid step of the oracle's."""
    x = list(np.random.default_rng(seed).beta(1 + seed, 3, size=40))
    inside = _grid_interval(x, ALPHA)
    lo, hi = confseq.unit_interval(np.array(x), ALPHA)
    assert lo <= inside[0] and inside[-1] <= hi
    assert inside[0] - lo <= 1 / 4000 + 1e-12 and hi - inside[-1] <= 1 / 4000 + 1e-12


def test_the_bets_are_predictable():
    """Bet t depends on x_1 .. x_{t-1} only: changing x_t changes no bet up to t."""
    x = np.random.default_rng(3).random(30)
    changed = x.copy()
    changed[9] = 1 - changed[9]
    assert np.array_equal(confseq.plugin_bets(x, ALPHA)[:10], confseq.plugin_bets(changed, ALPHA)[:10])


def test_the_sequence_does_not_depend_on_the_batch_sizes_of_its_looks():
    x = np.random.default_rng(4).random(120)
    one = confseq.Sequence(alpha=ALPHA)
    for start in range(0, 120, 20):
        one.add(x[start:start + 20])
    lo, hi = confseq.confidence_sequence(x, range(20, 121, 20), alpha=ALPHA)
    assert one.interval == (lo[-1], hi[-1])


def test_equal_means_are_rarely_told_apart():
    """Type I error on a genuinely random null: paired differences of two independent draws of one law,
    looked at every 100 runs up to 2,000: the interval excludes 0 in at most alpha of the experiments."""
    rng = np.random.default_rng(11)
    a, b = rng.beta(2, 3, size=(2, 300, 2000))
    looks = range(100, 2001, 100)
    lo, hi = confseq.confidence_sequence(a - b, looks, alpha=ALPHA, lower=-1.0, upper=1.0)
    decided = ((lo > 0) | (hi < 0)).any(axis=-1).mean()
    assert decided <= ALPHA


@pytest.mark.parametrize("alpha", [0, 1, -0.1, 1.5, float("nan"), "0.05", True])
def test_alpha_outside_the_open_unit_interval_is_refused(alpha):
    with pytest.raises(ValueError, match="alpha"):
        confseq.check_alpha(alpha)


def test_values_outside_their_bounds_are_refused():
    with pytest.raises(ValueError, match="bounds"):
        confseq.confidence_sequence([0.5, 2.0], [2], alpha=ALPHA)


#: The reference implementation's output on three seeded data sets (n = 300, alpha = 0.05): the ends of
#: ``confseq.betting.hedged_cs`` (confseq 0.0.11, Waudby-Smith & Howard; grid of 1000 breaks, padded
#: outward by one step, running intersection) at t = 10, 50, 100, 300, rounded to 3 decimals.  confseq
#: does not build on Python 3.11 here (its pinned pybind11), so the numbers were computed once, by the
#: lead, from its betting.py and predmix.py run as they are; they are data, not code.
CONFSEQ_HEDGED = {
    (11, "beta"): [(10, 0.069, 0.589), (50, 0.205, 0.376), (100, 0.23, 0.334), (300, 0.254, 0.317)],
    (12, "bernoulli"): [(10, 0.0, 0.636), (50, 0.132, 0.487), (100, 0.176, 0.48), (300, 0.225, 0.421)],
    (13, "uniform"): [(10, 0.276, 0.752), (50, 0.441, 0.578), (100, 0.472, 0.546), (300, 0.488, 0.516)],
}


@pytest.mark.parametrize("seed, law", sorted(CONFSEQ_HEDGED))
def test_the_capital_agrees_with_the_reference_implementation(seed, law):
    """With confseq's bets (its lambda_predmix_eb uses log(1/alpha) where we use log(2/alpha)), our
    ends equal confseq's hedged_cs within its grid step (1/1000) and the rounding of the numbers above."""
    rng = np.random.default_rng(seed)
    n, alpha = 300, 0.05
    x = {"beta": lambda: rng.beta(2, 5, n), "bernoulli": lambda: rng.binomial(1, 0.3, n).astype(float),
         "uniform": lambda: rng.uniform(0.4, 0.6, n)}[law]()
    bets = confseq.plugin_bets(x, alpha) * math.sqrt(math.log(1 / alpha) / math.log(2 / alpha))
    state = (np.zeros(()), np.ones(()))
    ends = {}
    for t in range(1, n + 1):  # confseq intersects over every t
        state = confseq.intersect(state, confseq.unit_interval(x[:t], alpha, bets[:t]))
        ends[t] = (float(state[0]), float(state[1]))
    for t, lo, hi in CONFSEQ_HEDGED[seed, law]:
        assert abs(ends[t][0] - lo) <= 1.5e-3 and abs(ends[t][1] - hi) <= 1.5e-3, (t, ends[t], (lo, hi))
