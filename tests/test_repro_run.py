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
    from bcast.sim import engine, kernels

    out = tmp_path_factory.mktemp("repro") / "out"
    log, asked = [], []
    choose = engine.choose_backend

    def recording(cfg):  # the kernel each simulation asks the engine for
        asked.append(kernels.kernel_spec(cfg)[0])
        return choose(cfg)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(engine, "choose_backend", recording)
        results = run.reproduce(out, quick=True, seed=0, log=log.append)
    tables = json.loads((out / "tables.json").read_text())
    return {"out": out, "results": results, "tables": tables, "report": (out / "report.md").read_text(), "log": log,
            "kernels": list(dict.fromkeys(asked))}


def test_the_kernels_compiled_ahead_are_those_the_simulations_ask_for_in_that_order(quick):
    assert quick["kernels"] == list(run.KERNELS)


def test_every_step_is_logged_once_so_the_bar_ends_full(quick):
    assert len(quick["log"]) == run.LOGGED_STEPS, quick["log"]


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


def test_tables_json_matches_its_schema(quick):
    """tables.json against bcast/schemas/tables.schema.json (JSON Schema draft 2020-12, shipped with the package)."""
    import jsonschema

    schema = run.tables_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    errors = sorted(jsonschema.Draft202012Validator(schema).iter_errors(quick["tables"]), key=str)
    assert not errors, "\n".join(f"{list(e.absolute_path)}: {e.message}" for e in errors[:5])


def test_schema_refuses_a_wrong_outcome_and_a_flattened_condition(quick):
    """The schema can fail: an unknown outcome word, or a condition not in Verdict.to_dict() shape."""
    import jsonschema

    validator = jsonschema.Draft202012Validator(run.tables_schema())
    bad = copy.deepcopy(quick["tables"])
    bad["table2"][0]["cells"]["modified"]["cost_curve"]["verdict"] = "settled"
    assert not validator.is_valid(bad)
    flat = copy.deepcopy(quick["tables"])
    flat["conditions"]["table1"]["conditions"]["C1"] = "fails"
    assert not validator.is_valid(flat)


def test_tables_json_contents(quick):
    t = quick["tables"]
    assert len(t["table2"]) == 5
    for row in t["table2"]:
        for c in CONTROLLERS:
            cell = row["cells"][c]
            for criterion in experiments.CRITERIA:
                assert sum(cell[criterion]["fractions"].values()) == pytest.approx(1.0)
                assert row["agrees"][criterion][c] == (cell[criterion]["verdict"] == row["paper"][c])
        assert row["e"] == 0.5 and row["c_bar_cdrm"] == row["gains"]["c0"]
        assert row["cells"]["cdrm"]["ran"]["c_bar"] == row["gains"]["c0"]
    assert set(t["table3"]["paper"]) == set(CONTROLLERS)
    for c in CONTROLLERS:
        assert t["table3"]["paper"][c] == {k: TABLE3[c][k] for k in ("min", "max", "mean", "std")}
        lo, hi = t["table3"]["runs1000"][c]["ci95"]
        assert lo <= t["table3"]["runs1000"][c]["mean"] <= hi
    assert len(t["proofs"]) == 2
    assert t["seeds"] == ReproConfig.make(quick=True, seed=0).seeds()


def test_conditions_entries_are_verdict_dicts_as_bcast_check_gives(quick):
    """Each condition is Verdict.to_dict() of what bcast.theory.conditions returns (C4 recomputed here)."""
    from bcast.theory.conditions import CONDITIONS, check_c4
    from bcast.theory.gains import PAPER_GAIN_SETS

    conditions = quick["tables"]["conditions"]
    assert set(conditions) == set(PAPER_GAIN_SETS)
    for name, entry in conditions.items():
        assert list(entry["conditions"]) == list(CONDITIONS.names)
        expected = CONDITIONS["C4"].run({"gains": experiments.gains_of(PAPER_GAIN_SETS[name])}).to_dict()
        assert expected["statement"] == CONDITIONS["C4"].statement  # what bcast check --json gives
        assert expected["verdict"] == check_c4(experiments.gains_of(PAPER_GAIN_SETS[name])).verdict
        assert entry["conditions"]["C4"] == run._jsonable(expected)


def test_table2_pattern_our_simulation_reproduces(quick):
    for row in quick["tables"]["table2"]:
        cells = row["cells"]
        for c in ("standard", "cdrm"):
            assert cells[c]["cost_curve"]["fractions"]["diverge"] == 1.0
            assert cells[c]["cost_curve"]["verdict"] == cells[c]["role_assignment"]["verdict"] == "diverge"
        assert cells["modified"]["cost_curve"]["fractions"]["diverge"] == 0.0
        assert cells["modified"]["cost_curve"]["verdict"] != "diverge"


def test_table2_disagreements_are_flagged(quick):
    t = quick["tables"]
    disagreeing = [(row, c) for row in t["table2"] for c in CONTROLLERS
                   if row["cells"][c]["cost_curve"]["verdict"] != row["paper"][c]]
    for row, c in disagreeing:
        assert not row["agrees"]["cost_curve"][c]
    if disagreeing:
        assert any(item.startswith("Table 2,") for item in t["discrepancies"])


def test_headline_names_both_criteria(quick):
    counts = report.table2_counts(quick["tables"]["table2"])
    assert f"Table 2: {counts['cost_curve']} of 15 cells agree with the paper by its criterion, the cost curve" \
        in quick["report"]
    assert f"{counts['role_assignment']} of 15 by the role-assignment criterion" in quick["report"]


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

    class ReusedSymbolicWork:
        process = None

        def __init__(self, config, kernels=()):
            pass

        def finish(self, tasks):
            return {("proofs", label): copy.deepcopy(value) for label, value in first["proofs"].items()}, 0

        def close(self):
            pass

    monkeypatch.setattr(experiments, "conditions", lambda *args, **kwargs: copy.deepcopy(first["conditions"]))
    monkeypatch.setattr(run, "_SymbolicWork", ReusedSymbolicWork)
    # The reading sensitivity has its own determinism test (the costliest step, rerun in part there).
    monkeypatch.setattr(experiments, "reading_sensitivity",
                        lambda *args, **kwargs: copy.deepcopy(first["reading_sensitivity"]))
    run.reproduce(tmp_path / "again", quick=True, seed=0)
    assert (tmp_path / "again" / "tables.json").read_text() == (quick["out"] / "tables.json").read_text()
    assert (tmp_path / "again" / "report.md").read_text() == quick["report"]


#: Cheap jobs of every kind (run.symbolic_jobs), for the tests of the worker process.
CHEAP_JOBS = [("proofs", "consensus (consensus gains, e=1)"), ("condition", "consensus", "C1"),
              ("condition", "table1", "C4"), ("condition", "consensus", "C5"), ("condition", "table2-row2", "C4")]


def _as_dicts(done):
    return {job: value if job[0] == "proofs" else value.to_dict() for job, value in done.items()}


@pytest.mark.parametrize("worker", ["alive", "killed at once"])
def test_symbolic_jobs_give_the_same_results_in_the_worker_or_here(worker, monkeypatch):
    """The worker process and this one share the jobs; a dead worker's jobs run here; same results."""
    monkeypatch.setattr(run, "symbolic_jobs", lambda: list(CHEAP_JOBS))
    config, tasks = ReproConfig.make(quick=True, seed=0), experiments.make_tasks()
    inline = {job: run.run_symbolic_job(config, job, tasks) for job in CHEAP_JOBS}
    work = run._SymbolicWork(config)
    try:
        assert work.process is not None, "no worker process could be started"
        if worker == "killed at once":
            work.process.kill()
        done, in_worker = work.finish(tasks)
    finally:
        work.close()
    assert list(done) == CHEAP_JOBS and 0 <= in_worker <= len(CHEAP_JOBS)
    assert _as_dicts(done) == _as_dicts(inline)
    assert work.process is None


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
                assert f"for {label}: {report.explain(claim)}" in entry


def test_proof_claims_never_print_a_bare_summary(quick):
    """A claim whose detail is only '<verdict>: <sub-check names>' is explained by those sub-checks' details,
    in the discrepancies and in the proofs table (report.explain, as for the conditions)."""
    proofs = quick["tables"]["proofs"]
    bare = [(label, name, claim["detail"]) for label, claims in proofs.items() for name, claim in claims.items()
            if claim["detail"].startswith(f"{claim['verdict']}:") and claim.get("checks")]
    assert bare, "the quick run has C4prime's bare summaries; this test checks they are explained"
    for label, name, detail in bare:
        assert f"| {name} | " in quick["report"] and f"| {detail} |" not in quick["report"]
        assert not any(f"): {detail}." in item for item in quick["tables"]["discrepancies"])
        explained = report.explain(proofs[label][name])
        assert explained != detail and explained.startswith(detail.split(": ", 1)[1].split(",")[0])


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
    assert [alt["name"] for alt in sens["alternatives"]] == list(experiments.ALTERNATIVES)
    for alt in sens["alternatives"]:
        spec = experiments.ALTERNATIVES[alt["name"]]
        assert alt["runs"] == spec.runs(config) and alt["iters"] == spec.iters(config)
        assert alt["label"] in quick["report"]
        assert [row["gain_set"] for row in alt["rows"]] == ["table1", *(f"table2-row{i}" for i in range(1, 6))]
        for row in alt["rows"]:
            assert set(row["cells"]) == set(alt["controllers"])
            for c, cell in row["cells"].items():
                assert cell["runs"] == alt["runs"] and cell["ran"]["iters"] == alt["iters"]
                assert cell["ran"]["seed"] == sens["seed"] and cell["ran"]["task"] == alt["task"]
                for criterion in experiments.CRITERIA:
                    assert row["agrees"][criterion][c] == (cell[criterion]["verdict"] == row["paper"][c])


def test_each_alternative_ran_what_it_says(quick):
    """The engine's own recorded config names the task, limit, e and c_bar each cell ran."""
    alts = {alt["name"]: alt for alt in quick["tables"]["reading_sensitivity"]["alternatives"]}
    for row in alts["overlap-as-printed"]["rows"]:
        for cell in row["cells"].values():
            assert cell["ran"]["task"] == "role-assignment-as-printed" and "as printed" in cell["ran"]["task_reading"]
        assert row["cells"]["cdrm"]["ran"]["c_bar"] == row["gains"]["c0"]
    for label in ("c(K)", "c0/10"):
        for row in alts[f"cdrm-c_bar={label}"]["rows"]:
            expected = experiments.c_bar_alternatives(row["gains"], 2000)[label]
            assert row["cells"]["cdrm"]["ran"]["c_bar"] == pytest.approx(expected, rel=0, abs=0)
            assert row["cells"]["cdrm"]["ran"]["task"] == "role-assignment"
    for name, e, limit in (("limit=euclidean", 0.5, "euclidean"), ("e/2", 0.25, "elementwise"),
                           ("2e", 1.0, "elementwise")):
        alt = alts[name]
        assert alt["controllers"] == ["modified"]
        for row in alt["rows"]:
            assert (row["cells"]["modified"]["ran"]["e"], row["cells"]["modified"]["ran"]["limit"]) == (e, limit)
    assert alts["K=4000"]["iters"] == 4000
    for row in alts["K=4000"]["rows"]:
        assert set(row["cells"]["modified"]["cost_curve"]["converge_by_horizon"]) == {"500", "1000", "2000", "4000"}
    # Our Table 2 still runs our reading.
    row = quick["tables"]["table2"][0]
    assert row["cells"]["modified"]["ran"]["limit"] == "elementwise" and row["cells"]["modified"]["ran"]["e"] == 0.5


def test_reading_sensitivity_is_deterministic(quick, monkeypatch):
    """Two alternatives rerun (one reading, one parameter) give the same numbers."""
    config = ReproConfig.make(quick=True, seed=0)
    names = ("limit=euclidean", "cdrm-c_bar=c0/10")
    monkeypatch.setattr(experiments, "ALTERNATIVES", {name: experiments.ALTERNATIVES[name] for name in names})
    with np.errstate(all="ignore"):
        again = experiments.reading_sensitivity(config, experiments.make_tasks())
    first = {alt["name"]: alt for alt in quick["tables"]["reading_sensitivity"]["alternatives"]}
    assert run._jsonable(again)["alternatives"] == [first[name] for name in names]


def test_new_seed_leaves_existing_seeds_unchanged():
    for seed in (0, 11):
        seeds = ReproConfig.make(seed=seed).seeds()
        old = ("role_figures", "consensus_figures", "table2", "table3", "proofs", "bootstrap")
        assert [seeds[name] for name in old] == [seed + offset for offset in range(len(old))]
        assert seeds["reading_sensitivity"] == seed + len(old)
        assert list(seeds)[-1] == "reading_sensitivity"


def test_reading_sensitivity_says_its_cells_are_not_paired_with_ours(quick):
    """The alternatives' role-assignment cells use their own seed, ours other seeds: the report says so."""
    tables = quick["tables"]
    sens = tables["reading_sensitivity"]
    ours_seeds = {tables["table2"][0]["seed"], tables["seeds"]["role_figures"]}
    assert sens["seed"] not in ours_seeds
    text = quick["report"][quick["report"].index("## Reading sensitivity"):quick["report"].index("## Table 3:")]
    assert "**not paired** with ours" in text and "sampling noise" in text
    for seed in ours_seeds:
        assert f"seed {seed})" in text


def test_collision_column_counts_only_runs_within_the_divergence_bound(quick):
    """Standard and CDRM blow up past the bound within a few steps: none of their runs is a collision."""
    for alt in quick["tables"]["reading_sensitivity"]["alternatives"]:
        for row in alt["rows"]:
            for c in set(alt["controllers"]) & {"standard", "cdrm"}:
                assert row["cells"][c]["fraction_diverged_robots_coincide"] == 0.0
    assert "diverged by a collision" in quick["report"]
    assert "In 1 cells" not in quick["report"]


def test_report_names_no_project_history(quick):
    for text in ("graded it before", "issue 1", "before issue", "check_all"):
        assert text not in quick["report"]


def test_run_counts_are_the_configs_and_named_in_the_report(quick):
    config = ReproConfig.make(quick=True, seed=0)
    for alt in quick["tables"]["table3"]["readings"]["alternatives"]:
        expected = config.table3_guess_runs if alt["kind"] == "guess" else config.table3_variant_runs
        assert alt["runs"] == alt["column"]["runs"] == expected
    assert f"{config.variant_runs} for the parameter alternatives" in quick["report"]


def test_each_table3_alternative_ran_what_it_says(quick):
    """Table 3's alternatives: the recorded config names the e, limit and c_bar each ran, on Table 3's seed."""
    t3 = quick["tables"]["table3"]
    alts = {alt["name"]: alt for alt in t3["readings"]["alternatives"]}
    expected = {"limit=euclidean": ("modified", 1.0, "euclidean", None), "e/2": ("modified", 0.5, "elementwise", None),
                "2e": ("modified", 2.0, "elementwise", None),
                "standard-no-undo": ("standard", None, None, None),
                "modified-no-undo": ("modified", 1.0, "elementwise", None),
                **{f"cdrm-c_bar={v:g}": ("cdrm", None, None, v)
                   for v in ReproConfig.make(quick=True).cdrm_c_bars if v != 0.26}}
    assert set(alts) == set(expected)
    for name, (controller, e, limit, c_bar) in expected.items():
        alt = alts[name]
        assert alt["controller"] == controller and alt["seed"] == t3["seed"]
        assert (alt["ran"]["e"], alt["ran"]["limit"], alt["ran"]["c_bar"]) == (e, limit, c_bar)
        assert ("guesses" in alt["ran"]["engine"]) == (alt["kind"] == "guess")


# ---------------------------------------------------------------- Table 3 run by run, and its readings


def test_table3_paired_statistics_match_a_direct_computation_on_the_same_runs(quick):
    """tables.json's paired statistics against scipy and a direct count on Table 3's runs (simulated again: the
    same seed gives the same runs), and the report prints them."""
    from scipy import stats as scipy_stats

    from bcast.paper_repro.text import fmt_percent_interval

    config = ReproConfig.make(quick=True, seed=0)
    times, _, _ = experiments.table3_times(config, experiments.make_tasks(), config.table3_runs)
    t3 = quick["tables"]["table3"]
    for other in ("standard", "cdrm"):
        entry = t3["paired"][f"modified_vs_{other}"]
        a, b = times[other], times["modified"]
        assert (a >= 0).all() and (b >= 0).all()  # consensus: every run converges (see above)
        assert entry["shares"]["first_earlier"]["count"] == int((a < b).sum())
        assert entry["shares"]["second_earlier"]["count"] == int((b < a).sum())
        assert entry["shares"]["ties"]["count"] == int((a == b).sum())
        untied = int((a != b).sum())
        assert entry["sign_test"]["p_value"] == pytest.approx(
            scipy_stats.binomtest(int((a < b).sum()), untied).pvalue, rel=1e-9)
        diff = (b - a).astype(float)
        half = scipy_stats.t.ppf(0.975, diff.size - 1) * diff.std(ddof=1) / np.sqrt(diff.size)
        assert entry["difference"]["mean"] == pytest.approx(diff.mean())
        assert entry["difference"]["ci95"] == pytest.approx([diff.mean() - half, diff.mean() + half])
        assert entry["difference"]["t_test"]["t"] == pytest.approx(scipy_stats.ttest_rel(b, a).statistic)
        assert entry["correlation"] == pytest.approx(np.corrcoef(a, b)[0, 1])
        # Fieller by its definition: the R whose paired t test of b - R a keeps the null.
        ratio = b.mean() / a.mean()
        grid = np.linspace(0.8 * ratio, 1.2 * ratio, 400001)
        resid = b[None, :] - grid[:, None] * a[None, :]
        t = scipy_stats.t.ppf(0.975, a.size - 1)
        keep = grid[np.abs(resid.mean(axis=1)) <= t * resid.std(axis=1, ddof=1) / np.sqrt(a.size)]
        step = grid[1] - grid[0]
        assert entry["ratio"]["ci95"] == pytest.approx([keep.min(), keep.max()], abs=2 * step)
        assert entry["improvement"]["value"] == pytest.approx(1 - ratio)
        boot = entry["paired_bootstrap"]["ci95"]
        assert boot[0] <= entry["improvement"]["value"] <= boot[1]
    imp = t3["improvement_modified_vs_standard"]
    assert imp["runs1000"]["ci95"] == t3["paired"]["modified_vs_standard"]["improvement"]["ci95"]
    width = imp["runs1000"]["ci95"][1] - imp["runs1000"]["ci95"][0]
    independent = imp["independent_bootstrap"]["ci95"]
    assert width < independent[1] - independent[0]  # the pairing narrows it
    assert "Fieller" in imp["runs1000"]["method"] and "ignores the pairing" in imp["independent_bootstrap"]["method"]
    text = quick["report"]
    assert fmt_percent_interval(t3["paired"]["modified_vs_standard"]["improvement"]["ci95"]) in text
    pair = t3["paired"]["modified_vs_standard"]
    assert (f"Modified reached J <= 5 later than Standard in {pair['shares']['first_earlier']['count']} of "
            f"{pair['runs']} pairs") in text
    for label in ("Fieller's 95% interval", "paired bootstrap", "independent bootstrap", "sign test"):
        assert label in text


def test_the_guesses_are_labelled_as_guesses_wherever_they_appear(quick):
    t3 = quick["tables"]["table3"]
    guesses = [e for e in t3["readings"]["alternatives"] if e["kind"] == "guess"]
    assert {e["controller"] for e in guesses} == {"standard", "modified"}
    for e in guesses:
        assert "a guess, not a reading" in e["note"] and "contradicts eq. (4)" in e["note"]
        lines = [line for line in quick["report"].splitlines() if e["label"] in line]
        assert lines
        for line in lines:
            assert "guess" in line
    for item in quick["tables"]["discrepancies"]:
        for e in guesses:
            if e["label"] in item:
                assert "guess, not a reading" in item


def test_table3_readings_are_ranked_by_the_stated_rule(quick):
    readings = quick["tables"]["table3"]["readings"]
    entries = {e["name"]: e for e in [readings["ours"], *readings["alternatives"]]}
    assert {row["name"] for row in readings["ranking"]} == set(entries)
    keys = [(-row["inside_count"], row["rss_z"]) for row in readings["ranking"]]
    assert keys == sorted(keys) and [row["rank"] for row in readings["ranking"]] == list(range(1, len(keys) + 1))
    for name, e in entries.items():
        close = e["closeness"]
        # the full table: ours with the alternative's column in place
        columns = dict(quick["tables"]["table3"]["runs1000"])
        if e["controller"] is not None:
            columns[e["controller"]] = e["column"]
        count = sum(bool(columns[c]["paper_inside"][f"ten_run_{k}"]) for c in CONTROLLERS
                    for k in ("min", "max", "mean", "std"))
        assert close["inside_count"] == count
        for c in CONTROLLERS:
            z = (TABLE3[c]["mean"] - columns[c]["mean"]) / (columns[c]["std"] / np.sqrt(TABLE3["runs"]))
            assert close["z"][c] == pytest.approx(z)
    assert "ranked by how close each comes to the printed table" in " ".join(quick["tables"]["discrepancies"])


def test_table2_says_what_converge_rests_on_and_counts_collisions_at_the_papers_e(quick):
    tables, text = quick["tables"], quick["report"]
    cells = [tables["figures"]["role"]["controllers"]["modified"]["many_runs"]] + \
        [row["cells"]["modified"] for row in tables["table2"]]
    runs = sum(cell["runs"] for cell in cells)
    collisions = sum(round(cell["fraction_diverged_robots_coincide"] * cell["runs"]) for cell in cells)
    assert all(cell["ran"]["e"] == 0.5 for cell in cells)
    note = next(line for line in text.splitlines() if line.startswith("**What 'converge' rests on.**"))
    assert f"{collisions} in {runs} modified runs" in note
    for name, entry in tables["conditions"].items():
        failing = [sub["name"] for sub in entry["conditions"]["C4"]["checks"] if sub["verdict"] == "fails"]
        if entry["task"] == "role-assignment" and failing:
            assert f"{name} ({failing[0]}" in note
    assert "claim 'rescaling'" in note and "J levelling off" in note
