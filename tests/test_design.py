"""bcast design (issue 13): calibration, a search space that meets C4 by construction, the C4 gate,
successive halving on common runs, the final comparison, the CLI."""
import json
from fractions import Fraction

import numpy as np
import pytest

from bcast import cli
from bcast.errors import InputError
from bcast.sim import design as d
from bcast.sim.config import make_config
from bcast.sim.sweep import ChunkStore, c4_of
from bcast.theory.tasks import make_task

SMALL = make_task("consensus", N=2, n=1)
#: A small search: 2 exponent pairs x 2 a-multipliers.
QUICK = dict(threshold=1.0, run_budget=120, iters=300, ap="0.7,1", cp="0.1", a_scales="1,4", c_scales="1")


def test_calibration_follows_spall():
    cfg = make_config(SMALL, iters=300, threshold=1.0)
    cal = d.calibrate(SMALL, cfg, iters=300, seed=0)
    assert cal.state_scale == pytest.approx(40.0)  # robots at 90 and 10: 40 from their centroid
    assert cal.c0 == Fraction("0.4")  # 1% of the state scale: no measurement noise
    assert cal.av == 15  # a tenth of the 150 iterations j = k//2
    assert cal.first_step == 1.0  # e, the paper's for consensus
    # J = sum (x - p)^2; with |beta| = 1 each estimate is |Delta J| / c0, the same for both robots
    x0, p, c0 = SMALL.x0.ravel(), SMALL.targets.ravel(), 0.4
    assert all(v > 0 for v in cal.gradient_sizes) and len(cal.gradient_sizes) == d.GRADIENT_SAMPLES
    possible = {abs(((x0 + c0 * np.array(s) - p) ** 2).sum() - ((x0 - p) ** 2).sum()) / c0
                for s in ((1, 1), (1, -1), (-1, 1), (-1, -1))}
    assert all(min(abs(v - q) for q in possible) < 1e-9 for v in cal.gradient_sizes)
    assert cal.a1 == pytest.approx(1.0 / np.mean(cal.gradient_sizes))
    assert cal.a0(Fraction("0.7")) == Fraction(f"{cal.a1 * 16 ** 0.7:.3g}")
    noisy = make_config(SMALL, iters=300, threshold=1.0, feedback="noise", sigma=0.05)
    assert d.calibrate(SMALL, noisy, iters=300, seed=0).c0 == Fraction("0.05")  # the noise's std
    assert d.calibrate(SMALL, cfg, iters=300, seed=0) == cal  # deterministic


def test_the_search_space_meets_c4_by_construction_and_its_complement_does_not():
    """Exhaustive on a 0.01 grid: every pair kept has C4 'holds', every pair left out fails it."""
    cal = d.calibrate(SMALL, make_config(SMALL, iters=300, threshold=1.0), iters=300, seed=0)
    ap = [Fraction(i, 100) for i in range(40, 111)]
    cp = [Fraction(i, 100) for i in range(0, 61)]
    kept, dropped = d.exponent_pairs(ap, cp)
    assert kept and dropped
    for pairs, verdict in ((kept, "holds"), (dropped, "fails")):
        for cand in d.candidates(cal, pairs, [Fraction(1)], [Fraction(1)]):
            assert c4_of(cand.gains).verdict == verdict, cand.name
    kept, _ = d.exponent_pairs(ap, cp, Fraction("0.3"))
    assert all(2 * (a - c) - 1 >= Fraction("0.3") for a, c in kept)


def _inject(monkeypatch, extra):
    real = d.candidates

    def with_extra(calibration, pairs, a_scales, c_scales):
        return [extra(calibration)] + real(calibration, pairs, a_scales, c_scales)

    monkeypatch.setattr(d, "candidates", with_extra)


def _fast_but_failing(calibration):
    """ap = 0.4: a decays slowly, so it converges fast -- but sum (a/c)^2 diverges (2(ap - cp) = 0.6): C4 fails."""
    return d.Candidate("fails-C4", (calibration.a0(Fraction("0.4"), Fraction(4)), calibration.av, Fraction("0.4"),
                                    calibration.c0, Fraction("0.1")), {"ap": Fraction("0.4"), "cp": Fraction("0.1"),
                                                                       "a_scale": Fraction(4), "c_scale": Fraction(1)})


def test_a_fast_set_failing_c4_is_never_recommended(monkeypatch):
    """Fails if the C4 filter (design.admissible) is removed: the injected set would win (next test)."""
    _inject(monkeypatch, _fast_but_failing)
    result = d.design(SMALL, **QUICK)
    assert c4_of(result.best.gains).verdict == "holds" and result.best.name != "fails-C4"
    assert result.space["excluded_by_c4"] == [{"name": "fails-C4", "c4": "fails"}]
    ranked = [entry["name"] for rung in result.rungs for entry in rung["ranking"]]
    assert "fails-C4" not in ranked  # never even simulated
    data = result.to_dict()
    assert data["best"]["c4"]["verdict"] == "holds"
    assert all(sub["verdict"] == "holds" for sub in data["best"]["c4"]["checks"])


def test_without_the_filter_the_failing_set_would_win(monkeypatch):
    """The test above has teeth: with admissible() a pass-through, the C4-failing set is the fastest, and only
    the last guard (an internal error, never a recommendation) stops it."""
    _inject(monkeypatch, _fast_but_failing)
    monkeypatch.setattr(d, "admissible", lambda cands: (list(cands), []))
    with pytest.raises(RuntimeError, match="fails-C4 does not meet C4"):
        d.design(SMALL, **QUICK)


def test_successive_halving_keeps_runs_and_uses_common_streams():
    result = d.design(SMALL, **QUICK)
    rungs = result.rungs
    assert [r["candidates"] for r in rungs] == [4, 2]
    assert rungs[1]["runs_each"] > rungs[0]["runs_each"]
    survivors = {e["name"] for e in rungs[1]["ranking"]}
    assert survivors == {e["name"] for e in rungs[0]["ranking"][:2]}  # the best of rung 0 go on
    assert result.budget["used"] <= result.budget["run_budget"]
    names = [cand.name for cand, _ in result.comparison]
    assert names == ["design", "task", "spall"]
    spall = result.comparison[2][0]
    assert (spall.gains[2], spall.gains[4]) == (Fraction("0.602"), Fraction("0.101"))
    assert spall.gains[1] == result.calibration.av and spall.gains[3] == result.calibration.c0
    # the same fresh runs for the three sets: a set with the design's own gains gives the design's figures
    assert result.comparison[0][1]["runs"] == result.budget["final_runs_per_set"] == 12


def test_the_final_figures_hold_the_median_in_its_interval():
    result = d.design(SMALL, **QUICK)
    figures = result.comparison[0][1]
    assert figures["converged"] == figures["runs"]
    lo, hi = figures["median_interval"]
    assert lo <= figures["median_time"] <= hi


def test_the_final_sets_are_compared_with_the_design_run_by_run():
    """The final evaluation's runs pair up (common streams): each other set against the design, from the same
    arrays as the counts the CLI prints."""
    from bcast.sim.paired import paired_comparison
    from bcast.sim.sweep import make_sweep, run_sweep

    result = d.design(SMALL, **QUICK)
    data = result.to_dict()
    compared = [cand for cand, _ in result.comparison]
    final = run_sweep(make_sweep(SMALL, gain_sets=d._gain_axis(compared), runs=result.budget["final_runs_per_set"],
                                 stream_base=(d.FINAL_STREAM,), streams="common", controller="modified",
                                 iters=QUICK["iters"], threshold=QUICK["threshold"], seed=0))
    times = final.arrays["convergence_time"]
    for c, entry in enumerate(data["comparison"]):
        if c == 0:
            assert "paired_with_design" not in entry
            continue
        expected = paired_comparison(times[0], times[c], labels=("design", entry["name"]))
        assert entry["paired_with_design"] == expected
        shares = entry["paired_with_design"]["shares"]
        assert data["budget"]["paired"][f"design_earlier_than_{entry['name']}"] == shares["first_earlier"]["count"]
        assert data["budget"]["paired"][f"design_later_than_{entry['name']}"] == shares["second_earlier"]["count"]
    assert "sign_test" in data["methods"]["paired_with_design"]


def test_budget_too_small_names_the_minimum():
    with pytest.raises(InputError, match=r"give --run-budget \d+ or more"):
        d.design(SMALL, **{**QUICK, "run_budget": 20})
    with pytest.raises(InputError, match="needs --threshold"):
        d.design(SMALL, **{**QUICK, "threshold": None})
    with pytest.raises(InputError, match="no \\(ap, cp\\) pair"):
        d.design(SMALL, **{**QUICK, "ap": "0.5,1.2"})


def test_design_resumes_from_the_store(tmp_path):
    store = ChunkStore(tmp_path)
    first = d.design(SMALL, **QUICK, store=store)
    again = d.design(SMALL, **QUICK, store=store)
    assert again.execution["computed"] == 0 and again.execution["from_store"] == first.execution["chunks"]
    one, two = first.to_dict(), again.to_dict()
    one.pop("execution"), two.pop("execution")
    assert one == two


def test_design_cli(tmp_path, capsys):
    with pytest.raises(SystemExit):
        cli.main(["design", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert "Never recommends a gain set whose C4 verdict from bcast.theory is not 'holds'" in help_text
    out = tmp_path / "out"
    argv = ["design", "--task", "consensus", "--N", "2", "--n", "1", "--threshold", "1", "--run-budget", "120",
            "--iters", "300", "--ap", "0.7,1", "--cp", "0.1", "--a-scales", "1,4", "--c-scales", "1",
            "--out", str(out)]
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    for fragment in ("calibration (Spall", "recommended:", "C4: holds", "sum_a_over_c_sq_converges: holds",
                     "task's own", "Spall 0.602/0.101", "paired:"):
        assert fragment in text
    data = json.loads((out / "design.json").read_text())
    assert data["best"]["c4"]["verdict"] == "holds" and len(data["comparison"]) == 3
    assert (out / "design.png").read_bytes()[:4] == b"\x89PNG"
    assert cli.main(["design", "--task", "consensus", "--run-budget", "10"]) == 2  # --threshold is required
    assert capsys.readouterr().err.count("\n") == 1
