"""The paper's printed numbers (bcast.paper_repro.paper_numbers) and the reproduction's statistics.

Each fixture value carries its source (table or figure); these tests check the
fixture against the other copies of the same printed numbers in the toolkit
and against the paper's own arithmetic, and test bcast.paper_repro.stats on inputs
from tests/strategies.py.
"""
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bcast.paper_repro import paper_numbers, stats
from bcast.testing.strategies import convergence_times
from tests.tolerances import REPRO_MINIMISER_OFFSET_BOUND, REPRO_PAPER_PERCENT_ROUNDING


def test_every_printed_block_names_its_source():
    for block in (paper_numbers.TABLE1, paper_numbers.CONSENSUS, paper_numbers.TABLE2, paper_numbers.TABLE3,
                  paper_numbers.FIG4, paper_numbers.FIG7, paper_numbers.FIG9):
        assert block["source"].strip()
        assert block["tolerance"].strip()  # how our number is compared with it, and why


def test_gain_sets_agree_with_theory_gains():
    from bcast.theory import gains

    assert paper_numbers.TABLE1["gains"] == gains.TABLE1_GAINS
    assert [row["gains"] for row in paper_numbers.TABLE2["rows"]] == gains.TABLE2_GAINS
    assert paper_numbers.CONSENSUS["gains"] == gains.CONSENSUS_GAINS
    assert paper_numbers.TABLE1["e"] == gains.TABLE1_E
    assert paper_numbers.CONSENSUS["e"] == gains.CONSENSUS_E


def test_table1_positions_agree_with_the_task_defaults():
    from bcast.theory.tasks import make_task

    task = make_task("role-assignment")
    assert np.array_equal(task.x0, np.asarray(paper_numbers.TABLE1["x0"], dtype=float))
    assert np.array_equal(task.targets, np.asarray(paper_numbers.TABLE1["targets"], dtype=float))
    assert task.params["lam"] == paper_numbers.TABLE1["lam"]
    # "numbered x1(0) until x6(0) counted from the right-hand side" (Fig 5's text)
    assert np.all(np.diff(task.x0[:, 0]) < 0)


def test_table2_prints_the_same_pattern_in_every_row():
    for row in paper_numbers.TABLE2["rows"]:
        assert row["paper"] == {"modified": "converge", "standard": "diverge", "cdrm": "diverge"}


def test_the_papers_32_percent_is_its_own_table3_arithmetic():
    t3 = paper_numbers.TABLE3
    improvement = 1 - t3["modified"]["mean"] / t3["standard"]["mean"]
    assert abs(improvement - t3["improvement_modified_vs_standard"]) <= REPRO_PAPER_PERCENT_ROUNDING


def test_table3_printed_statistics_are_ordered():
    for controller in paper_numbers.CONTROLLERS:
        row = paper_numbers.TABLE3[controller]
        assert row["min"] <= row["mean"] <= row["max"] and row["std"] > 0


def test_radius_choice_claim_minimiser_near_targets():
    """config.CHOICES: a local minimiser of J found from the targets lies within 3 of them."""
    from scipy.optimize import minimize

    from bcast.theory.tasks import make_task

    task = make_task("role-assignment")
    targets = np.asarray(task.targets, dtype=float)

    def log_cost(z):
        with np.errstate(all="ignore"):
            return float(np.log(task.cost(z.reshape(task.N, task.n))))

    result = minimize(log_cost, targets.ravel() + 0.1, method="Nelder-Mead",
                      options={"maxiter": 20000, "maxfev": 20000, "xatol": 1e-6, "fatol": 1e-12})
    offsets = np.linalg.norm(result.x.reshape(task.N, task.n) - targets, axis=1)
    assert np.log(task.cost(targets)) > result.fun  # moved downhill from the targets
    assert offsets.max() <= REPRO_MINIMISER_OFFSET_BOUND


# ---------------------------------------------------------------- stats


@given(convergence_times())
def test_summarize_counts_censored_runs_and_uses_only_converged(times):
    out = stats.summarize(times)
    done = times[times >= 0]
    assert out["runs"] == times.size
    assert out["converged"] + out["not_converged"] == times.size
    assert out["not_converged"] == int(np.sum(times < 0))
    if done.size:
        assert out["min"] == done.min() and out["max"] == done.max()
        assert out["mean"] == pytest.approx(done.mean())
    else:
        assert out["mean"] is None


@given(convergence_times(min_size=3), st.integers(0, 2**32 - 1))
def test_intervals_contain_their_point_estimates(times, seed):
    done, _ = stats.split_times(times)
    rng = np.random.default_rng(seed)
    ci = stats.mean_ci(done)
    if done.size >= 2:
        assert ci[0] <= done.mean() <= ci[1]
        ranges = stats.small_sample_ranges(done, rng, 200, 10)
        for key in ("min", "max", "mean", "std"):
            assert ranges[key][0] <= ranges[key][1]
        assert ranges["min"][0] >= done.min() and ranges["max"][1] <= done.max()
    else:
        assert ci is None


def test_mean_ci_matches_the_t_interval():
    from scipy import stats as scipy_stats

    values = np.array([886.0, 900, 910, 945, 1058, 930, 950, 940, 920, 1018])
    lo, hi = stats.mean_ci(values)
    ref = scipy_stats.t.interval(0.95, values.size - 1, loc=values.mean(), scale=scipy_stats.sem(values))
    assert (lo, hi) == pytest.approx(ref)


def test_improvement_is_one_minus_the_mean_ratio():
    rng = np.random.default_rng(0)
    out = stats.improvement_ci(np.array([1000.0, 1200, 1400]), np.array([900.0, 950, 1000]), rng, 500)
    assert out["value"] == pytest.approx(1 - 950 / 1200)
    assert out["ci95"][0] <= out["ci95"][1]


def test_inside_is_three_valued():
    assert stats.inside(5, [1, 10]) is True
    assert stats.inside(11, [1, 10]) is False
    assert stats.inside(None, [1, 10]) is None and stats.inside(5, None) is None
