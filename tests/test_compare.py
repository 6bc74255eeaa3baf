"""bcast compare and simulate --halfwidth: the contract of issue 28 (verdicts, JSON, refusals, batches, power, type I)."""
import json
import time

import numpy as np
import pytest

import bcast
from bcast.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


CONSENSUS = dict(iters=4000, threshold=5)


def test_modified_is_decided_later_than_standard_on_consensus_within_300_paired_runs(capsys):
    """Power (the paper's consensus gains and e, Table 3's K and threshold): one seed, the cheap form of
    bench's row over 20 seeds.  With the range [-K, K] of a paired difference the bets are capped, so the
    interval needs about 280 pairs for a mean difference of about 110 steps."""
    code, out, _ = run(capsys, "compare", "--task", "consensus", "--controllers", "modified,standard", "--iters",
                       "4000", "--threshold", "5", "--seed", "0", "--json")
    result = json.loads(out)
    assert code == 0 and result["verdict"] == "first-larger" and result["runs"] <= 300
    assert result["interval"][0] > 0 and result["alpha"] == 0.05 and "Waudby-Smith" in result["method"]
    assert result["claim"] == (f"modified converges later than standard (decided after {result['runs']} paired "
                               "runs, anytime-valid at 95%)")
    code, text, _ = run(capsys, "compare", "--task", "consensus", "--controllers", "modified,standard", "--iters",
                        "4000", "--threshold", "5", "--seed", "0", "--quiet")
    assert text.splitlines()[0] == result["claim"]


def test_a_configuration_against_itself_is_undecided(capsys):
    """Common random numbers make identical configurations give identical runs: every difference is 0."""
    for controllers, extra in (("modified,modified", ()), ("modified:e=1,modified", ("--e", "1.0"))):
        code, out, _ = run(capsys, "compare", "--task", "consensus", "--controllers", controllers, *extra,
                           "--iters", "1200", "--threshold", "5", "--max-runs", "200", "--batch", "50", "--json")
        result = json.loads(out)
        assert code == 0 and result["verdict"] == "undecided" and result["runs"] == 200
        assert result["interval"][0] < 0 < result["interval"][1]


def test_the_same_controller_on_independent_streams_is_undecided_in_most_seeds():
    """Type I error on a genuinely random null: the same configuration, its second copy on its own streams,
    up to 2,000 paired runs, 20 seeds: undecided in at least 95% of them."""
    undecided = 0
    for seed in range(20):
        result = bcast.compare("consensus", controllers="modified,modified", iters=1200, threshold=5, seed=seed,
                               max_runs=2000, batch=250, streams="independent")
        undecided += result.verdict == "undecided"
    assert undecided >= 19


def test_runs_do_not_depend_on_the_batch_size():
    small = bcast.compare("consensus", controllers="modified,standard", iters=1200, threshold=5, max_runs=60, batch=7)
    large = bcast.compare("consensus", controllers="modified,standard", iters=1200, threshold=5, max_runs=60, batch=30)
    assert np.array_equal(small.first_values, large.first_values)
    assert np.array_equal(small.second_values, large.second_values)
    alone = bcast.simulate("consensus", controller="standard", runs=60, iters=1200, threshold=5)
    assert np.array_equal(np.where(alone.convergence_time >= 0, alone.convergence_time, 1200), small.second_values)


def test_a_keyword_goes_to_the_configurations_that_take_it():
    result = bcast.compare("consensus", controllers="modified,standard", e=0.5, iters=300, threshold=5, max_runs=20)
    assert result.configs[0]["e"] == 0.5 and result.configs[1]["e"] is None
    own = bcast.compare("consensus", controllers="modified:e=0.5,modified", e=2, iters=300, threshold=5, max_runs=20)
    assert [config["e"] for config in own.configs] == [0.5, 2.0]


@pytest.mark.parametrize("argv, message", [
    (["--alpha", "0"], "alpha (--alpha) must be a number in (0, 1), got 0.0"),
    (["--alpha", "1.5"], "alpha (--alpha) must be a number in (0, 1), got 1.5"),
    (["--max-runs", "0"], "max_runs (--max-runs) must be an integer >= 1, got 0"),
    (["--controllers", "standard,cdrm", "--e", "1"], "e is taken by neither configuration (standard and cdrm); drop it"),
    (["--controllers", "modified"], "controllers (--controllers) names exactly two configurations, A,B; got 1"),
    (["--controllers", "standard:e=1,modified"], "configuration 'standard': the standard controller does not take 'e'"),
    (["--threshold", None], "metric 'convergence-time' needs a threshold (--threshold)"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    base = {"--controllers": "modified,standard", "--threshold": "5", "--iters": "100"}
    for key, value in zip(argv[::2], argv[1::2]):
        base[key] = value
    words = [word for key, value in base.items() if value is not None for word in (key, value)]
    code, out, err = run(capsys, "compare", "--task", "consensus", *words)
    assert code == 2 and out == "" and err.startswith("bcast: error: " + message) and err.count("\n") == 1
    with pytest.raises(bcast.InputError):
        keywords = {key.lstrip("-").replace("-", "_"): value for key, value in base.items() if value is not None}
        keywords = {k: (float(v) if k in ("threshold", "alpha", "e") else int(v) if k in ("iters", "max_runs") else v)
                    for k, v in keywords.items()}
        bcast.compare("consensus", **keywords)


@pytest.mark.parametrize("argv, message", [
    (["--halfwidth", "0", "--threshold", "5"], "halfwidth (--halfwidth) must be a number > 0, got 0.0"),
    (["--halfwidth", "-3", "--threshold", "5"], "halfwidth (--halfwidth) must be a number > 0, got -3.0"),
    (["--halfwidth", "5", "--threshold", "5", "--max-runs", "0"], "max_runs (--max-runs) must be an integer >= 1"),
    (["--halfwidth", "5", "--threshold", "5", "--alpha", "1"], "alpha (--alpha) must be a number in (0, 1)"),
    (["--halfwidth", "5"], "halfwidth (--halfwidth) is a half-width of the mean convergence time: it needs"),
    (["--halfwidth", "5", "--threshold", "5", "--runs", "3"], "give runs (--runs), or halfwidth"),
    (["--max-runs", "5", "--threshold", "5"], "max_runs and batch (--max-runs, --batch) go with halfwidth"),
])
def test_simulate_halfwidth_refusals(capsys, argv, message):
    code, out, err = run(capsys, "simulate", "--task", "consensus", "--iters", "100", *argv)
    assert code == 2 and out == "" and err.startswith("bcast: error: " + message) and err.count("\n") == 1


def test_simulate_halfwidth_stops_when_the_interval_is_narrow_enough(capsys):
    code, out, _ = run(capsys, "simulate", "--task", "consensus", "--iters", "4000", "--threshold", "5",
                       "--halfwidth", "40", "--max-runs", "600", "--json")
    summary = json.loads(out)
    stats = summary["stats"]
    lo, hi = stats["interval"]
    assert code == 0 and stats["halfwidth_met"] is True and (hi - lo) / 2 <= 40 and stats["runs"] < 600
    assert stats["runs"] % 20 == 0 and lo <= stats["capped_mean"] <= hi
    same = bcast.simulate("consensus", runs=stats["runs"], iters=4000, threshold=5)  # run r is run r
    assert same.convergence_time.tolist() == summary["convergence_times"]
    code, out, _ = run(capsys, "simulate", "--task", "consensus", "--iters", "4000", "--threshold", "5",
                       "--halfwidth", "1", "--max-runs", "40", "--json")
    stats = json.loads(out)["stats"]
    assert stats["halfwidth_met"] is False and stats["runs"] == 40


def test_results_show_as_tables_in_a_notebook_and_their_repr_is_short():
    comparison = bcast.compare("consensus", controllers="modified,standard", iters=300, threshold=5, max_runs=20)
    simulation = bcast.simulate("consensus", runs=3, iters=300, threshold=5)
    report = bcast.check("consensus")
    for value in (comparison, simulation, report):
        html = value._repr_html_()
        assert html.startswith("<table>") and html.endswith("</table>")
        assert len(repr(value)) < 200 and "\n" not in repr(value)
    assert "<td style=\"text-align:left\">C1</td>" in report._repr_html_()
    assert comparison.rows()[-1]["runs"] == comparison.runs


def test_repro_counts_the_runs_that_bcast_compare_needs_on_the_same_seed():
    """Table 3's anytime-valid count is bcast compare's rule on Table 3's runs: one computation, the same number."""
    from bcast.paper_repro.experiments import anytime_table3

    runs, seed = 300, 3
    times = {c: bcast.simulate("consensus", controller=c, runs=runs, seed=seed, **CONSENSUS).convergence_time
             for c in ("modified", "standard", "cdrm")}
    table = anytime_table3({c: t[:10] for c, t in times.items()}, times, CONSENSUS["iters"])
    compared = bcast.compare("consensus", controllers="modified,standard", seed=seed, max_runs=runs, **CONSENSUS)
    assert table["modified_vs_standard"]["runs"] == compared.runs
    assert table["modified_vs_standard"]["verdict"] == compared.verdict
    assert table["modified_vs_standard"]["interval"] == list(compared.interval)


def test_a_sequence_too_long_to_read_is_refused_before_any_run(capsys):
    code, out, err = run(capsys, "compare", "--task", "consensus", "--controllers", "modified,standard",
                         "--threshold", "5", "--max-runs", "1000000", "--batch", "1")
    assert code == 2 and out == "" and "use a larger batch (--batch" in err and err.count("\n") == 1


def test_a_budget_ends_the_comparison_at_a_batch_with_a_valid_result(capsys):
    """20,000 paired runs of 4,000 steps of 200 robots take far longer than 1 s anywhere: the budget stops it, the
    sign stays undecided (or decided: the interval is anytime-valid either way), and the JSON says the budget ended it."""
    from bcast.schemas import validator
    from bcast.theory.budget import COMMAND_OVERHEAD_SECONDS

    start = time.perf_counter()
    code = main(["compare", "--task", "formation", "--N", "200", "--controllers", "modified,standard", "--threshold",
                 "5", "--iters", "4000", "--max-runs", "20000", "--batch", "200", "--budget", "1", "--json"])
    elapsed = time.perf_counter() - start
    out = capsys.readouterr().out
    assert code == 0
    result = json.loads(out)
    validator("compare").validate(result)
    assert result["settings"]["ended_by_budget"] and result["runs"] < 20000
    assert "budget ended it" in result["claim"] or result["verdict"] != "undecided"
    assert elapsed < 1 + COMMAND_OVERHEAD_SECONDS
