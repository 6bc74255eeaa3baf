"""bcast.sim.paired: the paired statistics of two settings on common random numbers, against direct computations."""
import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import stats as scipy_stats

from bcast.errors import InputError
from bcast.schemas import validator
from bcast.sim import paired
from bcast.sim.sweep import make_sweep, run_sweep
from bcast.theory.tasks import make_task

times = st.lists(st.tuples(st.integers(-1, 60), st.integers(-1, 60)), min_size=3, max_size=40)


def _kept(a, b, R, level=0.95):
    """Whether the paired t test of b - R a keeps the null (mean 0) at the level: Fieller's set by definition."""
    t = scipy_stats.t.ppf(0.5 + level / 2, a.size - 1)
    diff = b - R * a
    return abs(diff.mean()) <= t * diff.std(ddof=1) / math.sqrt(a.size)


@given(pairs=times)
def test_every_number_matches_a_direct_computation(pairs):
    a = np.array([p[0] for p in pairs])
    b = np.array([p[1] for p in pairs])
    out = paired.paired_comparison(a, b, labels=("standard", "modified"))
    ia, ib = np.where(a >= 0, a, np.inf), np.where(b >= 0, b, np.inf)
    first, second = int((ia < ib).sum()), int((ib < ia).sum())
    assert out["shares"]["first_earlier"]["count"] == first
    assert out["shares"]["second_earlier"]["count"] == second
    assert out["shares"]["ties"]["count"] == a.size - first - second
    if first + second:
        assert out["sign_test"]["p_value"] == pytest.approx(scipy_stats.binomtest(first, first + second).pvalue,
                                                            rel=1e-9)
        assert 10 ** out["sign_test"]["log10_p_value"] == pytest.approx(out["sign_test"]["p_value"], rel=1e-9)
    both = (a >= 0) & (b >= 0)
    assert out["both_converged"] == int(both.sum())
    fa, fb = a[both].astype(float), b[both].astype(float)
    diff = out["difference"]
    if fa.size < 2:
        assert diff is None and out["improvement"] is None
        return
    assert diff["mean"] == pytest.approx((fb - fa).mean())
    if (fb - fa).std() > 0:
        test = scipy_stats.ttest_rel(fb, fa)
        assert diff["t_test"]["t"] == pytest.approx(test.statistic, rel=1e-9)
        assert diff["t_test"]["p_value"] == pytest.approx(test.pvalue, rel=1e-6, abs=1e-300)
        lo, hi = diff["ci95"]
        half = scipy_stats.t.ppf(0.975, fa.size - 1) * (fb - fa).std(ddof=1) / math.sqrt(fa.size)
        assert (lo, hi) == pytest.approx(((fb - fa).mean() - half, (fb - fa).mean() + half))


@given(pairs=st.lists(st.tuples(st.integers(500, 1500), st.integers(-200, 200)), min_size=4, max_size=40))
def test_fieller_interval_is_the_set_the_paired_t_test_keeps(pairs):
    a = np.array([p[0] for p in pairs], dtype=float)
    b = a + np.array([p[1] for p in pairs], dtype=float) + 50
    out = paired.paired_comparison(a.astype(int), b.astype(int))
    assert out["ratio"]["ci95"] is not None  # mean(a) >= 500 is far from 0: the set is bounded
    lo, hi = out["ratio"]["ci95"]
    eps = 1e-7 * (hi - lo + abs(out["ratio"]["value"]))
    assert lo <= out["ratio"]["value"] <= hi
    if hi - lo > 4 * eps:  # (equal pairs give the single point R: nothing strictly inside)
        assert _kept(a, b, lo + eps) and _kept(a, b, hi - eps) and _kept(a, b, out["ratio"]["value"])
    assert not _kept(a, b, lo - eps) and not _kept(a, b, hi + eps)
    assert out["improvement"]["ci95"] == pytest.approx([1 - hi, 1 - lo])


def test_the_pairing_narrows_the_interval_of_correlated_runs():
    """Correlated pairs (the common random numbers): Fieller and the paired bootstrap are far narrower than
    resampling the two sets independently, and the two paired intervals agree."""
    rng = np.random.default_rng(0)
    base = rng.normal(870, 75, 1000)
    a = np.round(base).astype(int)
    b = np.round(base * 1.12 + rng.normal(0, 25, 1000)).astype(int)
    out = paired.paired_comparison(a, b)
    boot = paired.paired_bootstrap(a, b, np.random.default_rng(1), 4000)
    ia, ib = rng.integers(0, 1000, (4000, 1000)), rng.integers(0, 1000, (4000, 1000))
    independent = np.quantile(1 - b[ib].mean(axis=1) / a[ia].mean(axis=1), [0.025, 0.975])
    width = out["improvement"]["ci95"][1] - out["improvement"]["ci95"][0]
    assert width < 0.5 * (independent[1] - independent[0])
    assert boot["ci95"] == pytest.approx(out["improvement"]["ci95"], abs=0.2 * width)
    assert out["correlation"] > 0.9


def test_never_converged_runs_count_as_later_and_two_of_them_tie():
    out = paired.paired_comparison(np.array([10, -1, -1, 5]), np.array([-1, 3, -1, 5]))
    assert out["shares"]["first_earlier"]["count"] == 1
    assert out["shares"]["second_earlier"]["count"] == 1
    assert out["shares"]["ties"]["count"] == 2
    assert out["both_converged"] == 1 and out["difference"] is None


def test_sign_test_far_below_the_float_range_keeps_its_logarithm():
    out = paired.sign_test(0, 3000)
    assert out["p_value"] == 0.0  # 2^-2999 underflows
    assert out["log10_p_value"] == pytest.approx(-2999 * math.log10(2))
    assert paired.t_test_p(200.0, 999)[1] < -300


def test_unequal_lengths_are_refused():
    with pytest.raises(ValueError):
        paired.paired_comparison(np.arange(3), np.arange(4))


def test_a_sweep_pairs_cells_only_on_common_streams():
    task = make_task("consensus", N=2, n=1)
    keywords = dict(gain_sets=[{"a0": 2, "av": 10, "ap": 0.8, "c0": 0.5, "cp": 0.1},
                               {"a0": 4, "av": 10, "ap": 0.8, "c0": 0.5, "cp": 0.1}],
                    runs=12, iters=300, threshold=1.0)
    own = run_sweep(make_sweep(task, **keywords))
    with pytest.raises(InputError, match="not paired"):
        own.paired(0, 1)
    assert "paired" not in own.to_dict()
    common = run_sweep(make_sweep(task, streams="common", **keywords))
    data = common.to_dict()
    (entry,) = data["paired"]
    t = common.arrays["convergence_time"]
    expected = paired.paired_comparison(t[0], t[1], labels=("cell 0", "cell 1"))
    assert entry["first"] == 0 and entry["second"] == 1
    assert entry["shares"] == expected["shares"] and entry["sign_test"] == expected["sign_test"]
    assert "sign_test" in data["methods"]["paired"]
    validator("sweep").validate(json.loads(json.dumps(data)))  # the schema knows the paired entries
