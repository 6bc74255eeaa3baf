"""The report's derived words on synthetic numbers: orders with ties, shares of steps, collisions.

Each sentence that compares with the paper is computed from the numbers
(bcast.paper_repro.report); these cases have a known answer.
"""
import numpy as np
import pytest

from bcast.paper_repro import experiments, report
from bcast.sim.config import DEFAULTS

PAPER_FIG9 = {"modified": 1093, "standard": 1465, "cdrm": 858}  # CDRM < Modified < Standard


def test_order_joins_equal_times_with_equals():
    assert report._order({"modified": 983, "standard": 857, "cdrm": 857}) == "Standard = CDRM < Modified"
    assert report._order(PAPER_FIG9) == "CDRM < Modified < Standard"
    assert report._order({"modified": None, "standard": 900, "cdrm": 800}) == "CDRM < Standard (never: Modified)"


@pytest.mark.parametrize("ours, verdict, words", [
    ({"modified": 1000, "standard": 1200, "cdrm": 900}, "agrees", ""),
    # A tie where the paper has a strict order, nothing reversed: not "agrees".
    ({"modified": 900, "standard": 1200, "cdrm": 900}, "partly disagrees",
     "ours ties Modified = CDRM where the paper has CDRM < Modified"),
    # A reversed pair (and a tie): disagrees, both said.
    ({"modified": 983, "standard": 857, "cdrm": 857}, "disagrees",
     "ours has Standard < Modified where the paper has Modified < Standard; "
     "ours ties Standard = CDRM where the paper has CDRM < Standard"),
    ({"modified": None, "standard": 1200, "cdrm": 900}, "disagrees",  # never = slower than any time
     "ours has Standard < Modified where the paper has Modified < Standard"),
])
def test_order_comparison_treats_ties_honestly(ours, verdict, words):
    assert report._order_comparison(ours, PAPER_FIG9) == (verdict, words)


def test_tied_paper_order_is_matched_only_by_a_tie():
    paper = {"modified": 900, "standard": 900, "cdrm": 800}
    assert report._order_comparison({"modified": 950, "standard": 950, "cdrm": 700}, paper) == ("agrees", "")
    verdict, how = report._order_comparison({"modified": 940, "standard": 950, "cdrm": 700}, paper)
    assert verdict == "partly disagrees" and "Modified = Standard" in how


def test_fig9_sentence_reports_a_tie_and_is_a_discrepancy():
    cc = {c: {"convergence_time": t, "final_cost": 1.0} for c, t in
          {"modified": 1000, "standard": 1200, "cdrm": 1000}.items()}
    sentence = report.figure_sentences(_role_stub(), {"controllers": cc, "seed": 1})["fig9"]
    assert "Modified = CDRM" in sentence or "CDRM = Modified" in sentence
    assert "**partly disagrees**" in sentence and "ties" in sentence and " agrees" not in sentence


def _role_stub():
    cell = {"runs": 4, "median_saturation_fraction": 0.9995,
            "cost_curve": {"verdict": "converge", "fractions": {"converge": 1.0, "diverge": 0.0}},
            "role_assignment": {"verdict": "no-convergence",
                                "fractions": {"converge": 0.0, "no-convergence": 1.0, "diverge": 0.0}}}
    entry = {"diverged": False, "divergence_step": None, "cost_curve": "converge", "success": False,
             "success_from_step": None, "many_runs": cell}
    return {"radius": 5.0, "iters": 2000, "controllers": {c: dict(entry) for c in ("modified", "standard", "cdrm")}}


def test_shares_of_steps_are_percentages_that_never_round_to_all_or_none():
    assert report.fmt_share(None) == "n/a"
    assert report.fmt_share(1.0) == "100.0%" and report.fmt_share(0.0) == "0.0%"
    assert report.fmt_share(0.017) == "1.7%"
    assert report.fmt_share(0.9995) == "99.95%"
    assert report.fmt_share(0.00002) == "0.002%"
    assert report.fmt_share(1 - 1e-9) == ">99.999%" and report.fmt_share(1e-9) == "<0.001%"
    assert "median over the bounded runs" in report.figure_sentences(
        _role_stub(), {"controllers": {c: {"convergence_time": 1, "final_cost": 1.0} for c in PAPER_FIG9},
                       "seed": 1})["fig6"]


def test_faster_ci_uses_the_summarys_words():
    assert report._faster_ci([-0.163, -0.086]) == "from 16.3% slower to 8.6% slower"
    assert report._faster_ci([-0.02, 0.05]) == "from 2.0% slower to 5.0% faster"
    assert report._faster_ci(None) == "n/a"


def test_explain_replaces_a_bare_summary_by_the_sub_checks_details():
    sub = {"name": "sum_ahat_diverges", "verdict": "fails", "detail": "sum ahat <= sum a < oo"}
    ok = {"name": "c_to_zero", "verdict": "holds", "detail": "c -> 0"}
    claim = {"verdict": "fails", "detail": "fails: sum_ahat_diverges", "checks": [ok, sub]}
    assert report.explain(claim) == "sum_ahat_diverges: sum ahat <= sum a < oo"
    unknown = {"verdict": "unknown", "detail": "unknown: sum_ahat_diverges",
               "checks": [ok, {**sub, "verdict": "unknown", "detail": "needs C2"}]}
    assert report.explain(unknown) == "sum_ahat_diverges: needs C2"
    assert report.explain({"verdict": "holds", "detail": "a proof", "checks": []}) == "a proof"


def test_robots_on_one_point_count_only_within_the_divergence_bound():
    bound = DEFAULTS["bound"]
    x = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 4.0]])
    on_one_point = x.copy()
    on_one_point[1] = on_one_point[0]
    # Past the bound the float spacing (~1e7 at 1e23) exceeds the offsets: equal floats by rounding.
    blown_up = np.array([[1e23, 1e23], [1e23 + 1.0, 1e23 + 2.0], [-1e23, 5.0]])
    assert blown_up[0, 0] == blown_up[1, 0] and blown_up[0, 1] == blown_up[1, 1]
    with_nan = on_one_point.copy()
    with_nan[2, 0] = np.nan
    got = experiments.robots_coincide(np.stack([x, on_one_point, blown_up, with_nan]), bound)
    assert got.tolist() == [False, True, False, False]
    assert experiments.robots_coincide(on_one_point * 1e4, bound=1e3) == np.False_
