"""`bcast repro --quick`: outputs, the pattern our simulation reproduces, determinism, atomic writes.

One quick reproduction is shared by the module (a few seconds).  The
qualitative assertions are only those our simulation shows robustly (every
run of a cell agrees, across seeds): standard and CDRM diverge on role
assignment in every run, the modified controller in none.  Where our result
differs from the paper (Table 2's modified cells, Table 3's standard), the
test asserts our reproducible result and that the report flags it.
"""
import copy
import json
import os

import numpy as np
import pytest

from bcast.cli import main
from bcast.paper_repro import experiments, report, run, stats
from bcast.paper_repro.config import ReproConfig
from bcast.paper_repro.paper_numbers import CONTROLLERS, TABLE3

FIGURES = [f"fig{i}.png" for i in range(4, 10)]


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro") / "out"
    results = run.reproduce(out, quick=True, seed=0)
    tables = json.loads((out / "tables.json").read_text())
    return {"out": out, "results": results, "tables": tables, "report": (out / "report.md").read_text()}


def test_writes_report_tables_and_figures(quick):
    names = set(os.listdir(quick["out"]))
    assert {"report.md", "tables.json", *FIGURES} <= names
    for name in FIGURES:
        assert (quick["out"] / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"![]({name})" in quick["report"]


def test_report_has_every_section(quick):
    for heading in ("## Summary", "## Setup", "## Figures", "## Table 2", "## Reading sensitivity", "## Table 3",
                    "## Theorem 1's conditions C1-C5", "## Proof checks", "## Discrepancies with the paper"):
        assert heading in quick["report"]
    for name, _ in report.READINGS:
        assert f"**Reading ({name}):**" in quick["report"]


def test_tables_json_schema(quick):
    t = quick["tables"]
    assert len(t["table2"]) == 5
    for row in t["table2"]:
        for c in CONTROLLERS:
            assert row[c] in experiments.OUTCOMES
            assert 0 <= row["fraction_converged"][c] <= 1
        assert row["e"] == 0.5 and row["c_bar_cdrm"] == row["gains"]["c0"]
    assert set(t["table3"]["paper"]) == set(CONTROLLERS)
    for c in CONTROLLERS:
        assert t["table3"]["paper"][c] == {k: TABLE3[c][k] for k in ("min", "max", "mean", "std")}
        assert set(t["table3"]["runs10"][c]) >= {"runs", "min", "max", "mean", "std"}
        lo, hi = t["table3"]["runs1000"][c]["ci95"]
        assert lo <= t["table3"]["runs1000"][c]["mean"] <= hi
    assert set(t["conditions"]) == {"table1", *(f"table2-row{i}" for i in range(1, 6)), "consensus"}
    for entry in t["conditions"].values():
        assert all(entry[key] in ("holds", "fails", "unknown") for key in ("C1", "C2", "C3", "C4", "C5"))
    assert len(t["proofs"]) == 2
    assert t["seeds"] == ReproConfig.make(quick=True, seed=0).seeds()


def test_table2_pattern_our_simulation_reproduces(quick):
    for row in quick["tables"]["table2"]:
        assert row["fraction_diverged"]["standard"] == 1.0
        assert row["fraction_diverged"]["cdrm"] == 1.0
        assert row["standard"] == row["cdrm"] == "diverge"
        assert row["fraction_diverged"]["modified"] == 0.0
        assert row["modified"] != "diverge"


def test_table2_disagreements_are_flagged(quick):
    t = quick["tables"]
    disagreeing = [(row, c) for row in t["table2"] for c in CONTROLLERS if row[c] != row["paper"][c]]
    for row, c in disagreeing:
        assert not row["agrees"][c]
    if disagreeing:
        assert any(item.startswith("Table 2,") for item in t["discrepancies"])


def test_figures_standard_diverges_modified_bounded(quick):
    role = quick["tables"]["figures"]["role"]["controllers"]
    assert role["standard"]["diverged"] and role["cdrm"]["diverged"]
    assert not role["modified"]["diverged"]
    consensus = quick["tables"]["figures"]["consensus"]["controllers"]
    assert all(consensus[c]["convergence_time"] is not None for c in CONTROLLERS)


def test_consensus_converges_for_every_controller(quick):
    for c in CONTROLLERS:
        assert quick["tables"]["table3"]["runs1000"][c]["not_converged"] == 0


def test_table3_standard_disagreement_is_reported(quick):
    """Ours: the standard controller is not the slowest on consensus (robust over seeds);
    the paper's 1390.7 is far above; the report must say so."""
    t3 = quick["tables"]["table3"]["runs1000"]
    assert t3["standard"]["mean"] < TABLE3["standard"]["mean"]
    assert any("Table 3, Standard" in item for item in quick["tables"]["discrepancies"])


def test_ten_run_statistics_are_the_first_ten_runs_of_the_large_set():
    config = ReproConfig.make(quick=True, seed=7)
    tasks = experiments.make_tasks()
    small, _, _ = experiments.table3_times(config, tasks, config.table3_small_runs)
    large, _, _ = experiments.table3_times(config, tasks, config.table3_runs)
    for c in CONTROLLERS:
        assert np.array_equal(small[c], large[c][: config.table3_small_runs])
        assert stats.summarize(small[c]) == stats.summarize(large[c][: config.table3_small_runs])


def test_same_seed_gives_identical_tables(quick, tmp_path, monkeypatch):
    """Everything our code computes is rerun; the conditions and proof checks are
    reused from the first run (their determinism is their owners' to test, and
    bcast.theory.conditions' C3 search has a wall-clock budget)."""
    first = quick["results"]
    monkeypatch.setattr(experiments, "conditions", lambda *args, **kwargs: copy.deepcopy(first["conditions"]))
    monkeypatch.setattr(experiments, "proofs", lambda *args, **kwargs: copy.deepcopy(first["proofs"]))
    run.reproduce(tmp_path / "again", quick=True, seed=0)
    assert (tmp_path / "again" / "tables.json").read_text() == (quick["out"] / "tables.json").read_text()
    assert (tmp_path / "again" / "report.md").read_text() == quick["report"]


def test_failed_run_leaves_existing_report_untouched(quick, tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.md").write_text("good old report\n")
    (out / "tables.json").write_text("{}\n")
    monkeypatch.setattr(run, "compute", lambda config, log=None: copy.deepcopy(quick["results"]))

    def broken_render(*args, **kwargs):
        raise RuntimeError("boom while writing the report")

    monkeypatch.setattr(report, "render", broken_render)
    with pytest.raises(RuntimeError, match="boom"):
        run.reproduce(out, quick=True, seed=0)
    assert (out / "report.md").read_text() == "good old report\n"
    assert (out / "tables.json").read_text() == "{}\n"
    assert sorted(os.listdir(out)) == ["report.md", "tables.json"]
    assert sorted(os.listdir(tmp_path)) == ["out"]  # no staging directory left behind


def test_report_is_moved_into_place_last(quick, tmp_path, monkeypatch):
    monkeypatch.setattr(run, "compute", lambda config, log=None: copy.deepcopy(quick["results"]))
    moved = []
    real_replace = os.replace

    def recording_replace(src, dst):
        moved.append(os.path.basename(dst))
        real_replace(src, dst)

    monkeypatch.setattr(run.os, "replace", recording_replace)
    (tmp_path / "out").mkdir()  # into an existing directory the files move one by one (a new one: one rename)
    run.reproduce(tmp_path / "out", quick=True, seed=0)
    assert moved[-1] == "report.md" and set(moved) == {"report.md", "tables.json", *FIGURES}


def test_out_pointing_to_a_file_is_input_error(tmp_path, capsys):
    target = tmp_path / "file.txt"
    target.write_text("x")
    assert main(["repro", "--out", str(target), "--quick"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("bcast: error:") and "\n" not in err
    assert target.read_text() == "x"


def test_negative_seed_is_input_error(tmp_path, capsys):
    assert main(["repro", "--out", str(tmp_path / "o"), "--seed", "-1"]) == 2
    assert capsys.readouterr().err.startswith("bcast: error:")
    assert not (tmp_path / "o").exists()


def test_proof_discrepancies_keep_each_tasks_own_evidence(quick):
    """A claim failing on both tasks is listed once, but each task's detail is its own (not the first task's)."""
    proofs = quick["tables"]["proofs"]
    items = [item for item in quick["tables"]["discrepancies"] if item.startswith("Proof claim")]
    for label, claims in proofs.items():
        for name, claim in claims.items():
            if claim["verdict"] == "fails":
                entry = next(item for item in items if item.startswith(f"Proof claim '{name}'"))
                assert f"for {label}: {claim['detail']}" in entry


def test_every_figure_disagreement_is_a_discrepancy_with_a_reason(quick):
    for name, sentence in quick["tables"]["figure_verdicts"].items():
        if "disagrees**" in sentence:
            entry = next(item for item in quick["tables"]["discrepancies"] if item.startswith(f"{name}:"))
            assert "Likely reason:" in entry


# ---------------------------------------------------------------- reading sensitivity


def test_reading_sensitivity_section_and_key_exist(quick):
    assert "## Reading sensitivity" in quick["report"]
    assert quick["report"].index("## Table 2") < quick["report"].index("## Reading sensitivity") \
        < quick["report"].index("## Table 3")
    sens = quick["tables"]["reading_sensitivity"]
    config = ReproConfig.make(quick=True, seed=0)
    assert sens["seed"] == config.seeds()["reading_sensitivity"] == quick["tables"]["seeds"]["reading_sensitivity"]
    assert sens["runs"] == config.sensitivity_runs and sens["radius"] == config.radius
    rows = sens["overlap_as_printed"]["rows"]
    assert [row["gain_set"] for row in rows] == ["table1", *(f"table2-row{i}" for i in range(1, 6))]
    for row in rows:
        assert set(row["cells"]) == set(CONTROLLERS)
        for c in CONTROLLERS:
            cell = row["cells"][c]
            assert cell["verdict"] in experiments.OUTCOMES and cell["runs"] == config.sensitivity_runs
            total = cell["fraction_converged"] + cell["fraction_diverged"] + cell["fraction_no_convergence"]
            assert total == pytest.approx(1.0)
            assert row["agrees"][c] == (cell["verdict"] == row["paper"][c])
    assert len(sens["cdrm_c_bar"]["rows"]) == 5
    assert "interpretation" in sens["cdrm_c_bar"]["interpretation"]


def test_as_printed_rows_ran_the_as_printed_task(quick):
    """The engine's own recorded config names the task each cell ran."""
    sens = quick["tables"]["reading_sensitivity"]
    assert sens["overlap_as_printed"]["task"] == "role-assignment-as-printed"
    for row in sens["overlap_as_printed"]["rows"]:
        for c in CONTROLLERS:
            cell = row["cells"][c]
            assert cell["task"] == "role-assignment-as-printed"
            assert "as printed" in cell["task_reading"]
        assert row["cells"]["cdrm"]["c_bar"] == row["gains"]["c0"]
        assert row["cells"]["modified"]["c_bar"] is None
    for row in sens["cdrm_c_bar"]["rows"]:
        assert row["c_bar"]["c0"] == row["gains"]["c0"]
        assert "c0" not in row["cells"]  # ours is Table 2's own cell, not recomputed
        for label, cell in row["cells"].items():
            assert cell["task"] == "role-assignment"
            assert cell["c_bar"] == pytest.approx(row["c_bar"][label], rel=0, abs=0)
    # Our Table 2 still runs our reading.
    assert quick["results"]["table2"][0]["c_bar_cdrm"] == quick["results"]["table2"][0]["gains"]["c0"]


def test_reading_sensitivity_is_deterministic(quick):
    config = ReproConfig.make(quick=True, seed=0)
    with np.errstate(all="ignore"):
        again = experiments.reading_sensitivity(config, experiments.make_tasks())
    assert run._jsonable(again) == quick["tables"]["reading_sensitivity"]


def test_new_seed_leaves_existing_seeds_unchanged():
    for seed in (0, 11):
        seeds = ReproConfig.make(seed=seed).seeds()
        old = ("role_figures", "consensus_figures", "table2", "table3", "proofs", "bootstrap")
        assert [seeds[name] for name in old] == [seed + offset for offset in range(len(old))]
        assert seeds["reading_sensitivity"] == seed + len(old)
        assert list(seeds)[-1] == "reading_sensitivity"
