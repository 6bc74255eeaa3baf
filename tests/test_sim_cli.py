"""`bcast simulate` / `bcast bench`: JSON summary, files, one-line errors."""
import json
import os

import numpy as np
import pytest

from bcast.cli import main


def _run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_simulate_json_summary(capsys):
    code, out, err = _run(capsys, ["simulate", "--task", "consensus", "--controller", "modified", "--e", "1",
                                   "--runs", "3", "--iters", "1500", "--threshold", "5", "--json"])
    assert code == 0 and err == ""
    data = json.loads(out)
    assert data["config"]["controller"] == "modified" and data["config"]["e"] == 1.0
    assert data["config"]["runs"] == 3 and data["config"]["task"]["name"] == "consensus"
    assert len(data["convergence_times"]) == 3 and len(data["diverged"]) == 3
    st = data["stats"]
    assert set(st) >= {"min", "max", "mean", "std", "median", "converged", "diverged"}
    times = [t for t in data["convergence_times"] if t is not None]
    assert st["converged"] == len(times)
    if times:
        assert st["min"] == min(times) and st["max"] == max(times)
    assert all(s is None or 0 <= s <= 1 for s in data["saturation_fraction"])


def test_simulate_standard_role_assignment_reports_divergence(capsys):
    code, out, _ = _run(capsys, ["simulate", "--task", "role-assignment", "--controller", "standard",
                                 "--runs", "2", "--iters", "50", "--json"])
    assert code == 0
    data = json.loads(out)
    assert all(data["diverged"]) and all(isinstance(k, int) for k in data["divergence_step"])
    assert data["convergence_times"] is None and data["stats"]["diverged"] == 2


def test_simulate_cdrm_is_labelled_interpretation(capsys):
    code, out, _ = _run(capsys, ["simulate", "--task", "consensus", "--controller", "cdrm", "--iters", "20"])
    assert code == 0 and "interpretation" in out
    code, out, _ = _run(capsys, ["simulate", "--task", "consensus", "--controller", "cdrm", "--iters", "20",
                                 "--json"])
    assert any("interpretation" in note for note in json.loads(out)["config"]["notes"])


def test_simulate_out_writes_files_atomically(tmp_path, capsys):
    out_dir = tmp_path / "res"
    code, _, _ = _run(capsys, ["simulate", "--task", "role-assignment", "--controller", "modified", "--e", "0.5",
                               "--runs", "2", "--iters", "60", "--out", str(out_dir), "--quiet"])
    assert code == 0
    names = sorted(os.listdir(out_dir))
    assert names == ["cost.png", "histories.npz", "paths.png"]
    with np.load(out_dir / "histories.npz") as z:
        assert z["cost"].shape == (2, 61)
        assert z["positions"].shape[0] == 2 and z["positions"].shape[2:] == (6, 2)
        assert json.loads(str(z["config_json"]))["controller"] == "modified"
    for png in ("cost.png", "paths.png"):
        assert (out_dir / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "extra",
    [
        ["--controller", "modified", "--e", "0"],
        ["--controller", "modified", "--e", "-0.5"],
        ["--controller", "modified", "--e", "nan"],
        ["--controller", "cdrm", "--c-bar", "-1"],
        ["--controller", "standard", "--bound", "nan"],
        ["--controller", "standard", "--feedback", "quantize"],
        ["--controller", "standard", "--feedback", "noise", "--sigma", "-1"],
        ["--controller", "standard", "--runs", "0"],
        ["--controller", "standard", "--gains", "a0=-1,av=1,ap=1,c0=1,cp=0.1"],
        ["--controller", "standard", "--radius", "0"],
        ["--controller", "standard", "--radius", "nan"],
        ["--controller", "standard", "--threshold", "nan"],
        ["--controller", "standard", "--threshold", "inf"],
        ["--controller", "cdrm", "--c-bar", "nan"],
        ["--controller", "standard", "--feedback", "quantize", "--q", "0"],
        ["--controller", "standard", "--iters", "-5"],
        ["--controller", "standard", "--N", "0"],
        # an option the chosen controller / feedback would silently ignore
        ["--controller", "standard", "--e", "0.5"],
        ["--controller", "cdrm", "--e", "0.5"],
        ["--controller", "standard", "--limit", "euclidean"],
        ["--controller", "standard", "--limit", "elementwise"],
        ["--controller", "modified", "--e", "1", "--c-bar", "1"],
        ["--controller", "standard", "--q", "0.1"],
        ["--controller", "standard", "--feedback", "quantize", "--q", "1", "--sigma", "0.1"],
        # a task expression naming a robot beyond --N
        ["--task-expr", "x_1_1**2 + x_2_1**2", "--N", "1", "--controller", "standard"],
    ],
)
def test_simulate_bad_input_one_line_exit_2(tmp_path, capsys, extra):
    out_dir = tmp_path / "never"
    code, out, err = _run(capsys, ["simulate", "--task", "consensus", "--iters", "10", "--out", str(out_dir)] + extra)
    assert code == 2
    assert out == "" and err.startswith("bcast: error: ") and err.count("\n") == 1
    assert not out_dir.exists()  # no partial output


def test_simulate_out_refused_before_simulating(tmp_path, capsys, monkeypatch):
    from bcast.sim import engine

    def never(*args, **kwargs):  # pragma: no cover - reached only on a regression
        raise AssertionError("simulated before refusing --out")

    monkeypatch.setattr(engine, "simulate", never)
    a_file = tmp_path / "file.txt"
    a_file.write_text("keep")
    for target in (a_file, a_file / "sub"):
        code, out, err = _run(capsys, ["simulate", "--task", "consensus", "--controller", "standard",
                                       "--out", str(target)])
        assert code == 2 and out == "" and err.startswith("bcast: error: ") and err.count("\n") == 1
    assert a_file.read_text() == "keep"
    # --out histories beyond the recording limit: refused up front, nothing created.
    code, out, err = _run(capsys, ["simulate", "--task", "consensus", "--controller", "standard", "--runs",
                                   "100000", "--iters", "2000", "--out", str(tmp_path / "big")])
    assert code == 2 and "--out" in err and not (tmp_path / "big").exists()


def test_simulate_modified_defaults_to_the_papers_e(capsys):
    for task, e in (("consensus", 1.0), ("role-assignment", 0.5)):
        code, out, _ = _run(capsys, ["simulate", "--task", task, "--controller", "modified", "--iters", "10",
                                     "--json"])
        assert code == 0 and json.loads(out)["config"]["e"] == e


def test_simulate_divergent_out_figures_and_permissions(tmp_path, capsys):
    out_dir = tmp_path / "div"
    code, out, err = _run(capsys, ["simulate", "--task", "role-assignment", "--controller", "standard", "--runs",
                                   "3", "--iters", "200", "--out", str(out_dir), "--json"])
    assert code == 0 and err == ""
    data = json.loads(out)
    assert all(data["diverged"]) and data["stats"]["diverged"] == 3
    with np.load(out_dir / "histories.npz") as z:
        cost, k_div = z["cost"], z["divergence_step"]
        assert cost.shape == (3, 201) and list(k_div) == data["divergence_step"]
        for r in range(3):
            assert np.isnan(cost[r, k_div[r] + 1:]).all() and np.isfinite(cost[r, :k_div[r]]).all()
    umask = os.umask(0)
    os.umask(umask)
    for name in ("cost.png", "paths.png", "histories.npz"):
        assert (out_dir / name).stat().st_mode & 0o777 == 0o666 & ~umask, name


def test_simulate_progress_bar_on_a_terminal_only(capsys, monkeypatch):
    from bcast.sim import progress

    monkeypatch.setattr(progress.ProgressBar.__init__, "__defaults__", ("simulate", None, 0.0))  # draw at once
    # Not a terminal (pytest captures stderr): no bar, so CI logs stay clean.
    code, out, err = _run(capsys, ["simulate", "--task", "consensus", "--controller", "standard", "--iters", "300"])
    assert code == 0 and err == ""
    monkeypatch.setattr(progress, "on_terminal", lambda stream=None: True)
    code, out, err = _run(capsys, ["simulate", "--task", "consensus", "--controller", "standard", "--iters", "300"])
    assert code == 0 and "simulate:" in err and "%|" in err and "%|" not in out
    for flag in ("--json", "--quiet"):
        code, out, err = _run(capsys, ["simulate", "--task", "consensus", "--controller", "standard", "--iters",
                                       "300", flag])
        assert code == 0 and err == ""
    json.loads(_run(capsys, ["simulate", "--task", "consensus", "--iters", "300", "--json"])[1])


def test_step_progress_prints_lines_and_draws_a_bar_on_a_terminal_only(monkeypatch):
    import io

    from bcast.sim import progress

    stream = io.StringIO()
    with progress.StepProgress(2, "job", stream=stream) as steps:
        steps("step one done")
        steps("step two done")
    assert stream.getvalue() == "step one done\nstep two done\n"  # not a terminal: the lines, no bar
    monkeypatch.setattr(progress, "on_terminal", lambda stream=None: True)
    for lines in (True, False):
        stream = io.StringIO()
        with progress.StepProgress(2, "job", stream=stream, lines=lines) as steps:
            steps("step one done")
        text = stream.getvalue()
        assert "job:" in text and "1/2" in text and ("step one done" in text) == lines


def test_bench_quick_json(capsys, monkeypatch):
    from bcast.sim import bench

    real = bench.run_all

    def tiny(**kwargs):
        return real(**{**kwargs, "repeats": 1})

    monkeypatch.setattr(bench, "run_all", tiny)
    from bcast.sim import progress

    announced = []
    monkeypatch.setattr(progress.StepProgress, "__call__", lambda self, message, done=None: announced.append(
        (message, done)))
    # The quick sizes still take a few seconds; the numbers are not asserted (speed is
    # measured by the bench, never by timed tests), only the report's shape.
    code, out, _ = _run(capsys, ["bench", "--quick", "--json"])
    assert code == 0
    assert [done for _, done in announced] == list(range(bench.STEPS)), announced  # the bar's steps are right
    data = json.loads(out)
    assert set(data["verdicts"]) == set(bench.TARGETS) == {
        "engine_ratio", "process_ratio", "role_assignment_s", "swarm_s", "peak_memory_MiB", "repro_full_s",
        "check_role_assignment_s", "check_consensus_s", "cold_simulate_ratio", "cold_repro_ratio",
        "check_pairwise_10_s", "check_pairwise_20_s", "structured_simulate_ratio"}
    assert all(entry["seconds"] > 0 for entry in data["check"].values())
    # every throughput figure is a ratio to the plain loop timed in the same run
    tp = data["throughput"]
    assert tp["engine_ratio"] == pytest.approx(tp["plain_loop_s_per_run"] / tp["engine_s_per_run"])
    assert data["process"]["ratio"] > 0 and data["memory"]["peak_MiB"] > 0 and data["repro"]["seconds"] > 0
    assert all(data["startup"][key]["seconds"] > 0 for key in ("numba", "numpy", "version"))
    # (k): cold over warm, each measured; the cold run's compile notices are kept
    for entry in data["first_run"].values():
        assert entry["ratio"] == pytest.approx(entry["cold_seconds"] / entry["warm_seconds"])
    # Quick sizes: the verdicts are kept for the record but not judged against the full-size targets.
    assert data["quick"] is True and data["judged"] is False
    assert all(isinstance(v, bool) for v in data["verdicts"].values())
    from bcast import schemas

    errors = list(schemas.validator("bench").iter_errors(data))
    assert not errors, [f"{list(e.absolute_path)}: {e.message}" for e in errors[:3]]


def _bench_results(quick, ok):
    """A bench result dict of run_all's shape, with every verdict ``ok`` (no timing involved)."""
    from bcast.sim.bench import TARGETS

    return {
        "quick": quick, "repeats": 1, "judged": not quick, "targets": TARGETS, "backend": "numba",
        "sizes": {"batch_runs": 1, "batch_iters": 1, "role_runs": 1, "role_iters": 1, "swarm_N": 1, "swarm_iters": 1,
                  "memory_runs": 1, "memory_iters": 1},
        "throughput": {"plain_loop_s_per_run": 1.0, "engine_s_per_run": 1.0, "engine_ratio": 1.0,
                       "numpy_backend_s_per_run": 1.0, "numpy_backend_ratio": 1.0, "reference_s_per_run": 1.0,
                       "engine_over_reference": 1.0},
        "process": {"seconds": 1.0, "first_seconds": 1.0, "s_per_run": 1.0, "ratio": 1.0},
        "startup": {"numba": {"seconds": 1.0}, "numpy": {"seconds": 1.0}, "version": {"seconds": 1.0}},
        "first_run": {"simulate": {"command": "bcast simulate --task consensus", "warm_seconds": 1.0,
                                   "cold_seconds": 1.0, "ratio": 1.0, "warm_backend": "numba", "cold_backend": "numpy",
                                   "cold_notices": []},
                      "repro": {"preset": "full", "warm_seconds": 1.0, "cold_seconds": 1.0, "ratio": 1.0,
                                "cold_notices": []}},
        "role_assignment": {"seconds": 1.0}, "swarm": {"seconds": 1.0}, "memory": {"peak_MiB": 1.0},
        "repro": {"seconds": 1.0, "preset": "full"},
        "check": {"role-assignment": {"seconds": 1.0}, "consensus": {"seconds": 1.0}},
        "check_pairwise": {"10": {"seconds": 1.0}, "20": {"seconds": 1.0}},
        "structured_simulate": {"N": 100, "pairs": 4950, "runs": 20, "iters": 1000, "backend": "numba",
                                "engine_seconds": 1.0, "baseline_seconds": 1.0, "ratio": 1.0,
                                "process_warm_seconds": 1.0, "process_cold_seconds": 1.0, "cold_over_warm": 1.0},
        "verdicts": {key: ok for key in TARGETS},
    }


@pytest.mark.parametrize("ok", [True, False])
def test_bench_table_judges_only_full_sizes(ok):
    from bcast.sim.bench import format_table

    quick = format_table(_bench_results(True, ok))
    assert "meets" not in quick and "MISSES" not in quick
    assert quick.count("(quick: not judged)") == 13
    full = format_table(_bench_results(False, ok))
    assert "not judged" not in full
    assert full.count("meets" if ok else "MISSES") == 13


def _summary(capsys, extra):
    code, out, err = _run(capsys, ["simulate", "--quiet"] + extra)
    assert code == 0, err
    return out


def test_simulate_summary_std_is_the_sample_std(capsys):
    out = _summary(capsys, ["--task", "consensus", "--controller", "modified", "--runs", "4", "--iters", "1500",
                            "--threshold", "5"])
    data = json.loads(_run(capsys, ["simulate", "--task", "consensus", "--controller", "modified", "--runs", "4",
                                    "--iters", "1500", "--threshold", "5", "--json"])[1])
    times = [t for t in data["convergence_times"] if t is not None]
    assert len(times) >= 2  # consensus with the paper's gains converges by k = 1500
    assert data["stats"]["std"] == pytest.approx(np.std(times, ddof=1))
    assert f"std (sample, ddof=1) {np.std(times, ddof=1):.1f}," in out


def test_formation_converges_with_its_default_gains_and_e(capsys):
    code, out, err = _run(capsys, ["simulate", "--task", "formation", "--controller", "modified", "--runs", "10",
                                   "--iters", "4000", "--threshold", "5", "--json"])
    assert code == 0, err
    data = json.loads(out)
    assert data["config"]["e"] == 1.0 and data["stats"]["diverged"] == 0
    assert data["stats"]["converged"] == 10 and data["stats"]["success"] == 10


def test_simulate_summary_names_the_gains_and_e_in_force(capsys):
    out = _summary(capsys, ["--task", "consensus", "--controller", "modified", "--iters", "10"])
    consensus = "the paper's consensus gains and e (the paragraph after eq. (21))"
    assert f"gains: a0=2.2,av=450,ap=0.95,c0=0.26,cp=0.16 (default: {consensus})" in out
    assert "e=1.0 (default: the task's)" in out
    out = _summary(capsys, ["--task", "role-assignment", "--controller", "modified", "--iters", "10"])
    assert "gains: a0=2.1,av=150,ap=1.55,c0=6,cp=0.86 (default: Table 1's)" in out
    assert "e=0.5 (default: the task's)" in out and "(default: Table 1's)" in out
    # each family's phrase, read from the family: formation's and the user expression's are bcast's
    out = _summary(capsys, ["--task", "formation", "--controller", "modified", "--iters", "10"])
    assert "gains: a0=15,av=450,ap=0.95,c0=0.26,cp=0.16 (default: bcast's default for formation" in out
    assert "e=1.0 (default: the task's)" in out and "bcast's default for formation" in out and "not from the paper" in out
    out = _summary(capsys, ["--task-expr", "x_1_1**2", "--controller", "modified", "--iters", "10"])
    assert "gains: a0=0.5,av=10,ap=0.9,c0=0.1,cp=0.2 (default: bcast's default for expression tasks" in out
    assert "e=0.5 (default: the task's)" in out
    # Given values are printed without a default label.
    out = _summary(capsys, ["--task", "consensus", "--controller", "modified", "--e", "0.25", "--iters", "10",
                            "--gains", "a0=1,av=2,ap=0.9,c0=0.5,cp=0.2"])
    assert "gains: a0=1,av=2,ap=0.9,c0=0.5,cp=0.2\n" in out and "e=0.25," in out and "default" not in out
    # An expression schedule is printed as its text; the schedule not given is labelled default.
    out = _summary(capsys, ["--task", "consensus", "--controller", "standard", "--iters", "10", "--a-expr",
                            "0.01/(k//2 + 1)"])
    assert "gains: a(k) = 0.01/(k//2 + 1); c(k) = 0.26/(k//2 + 1)^0.16 (default c: the paper's consensus gains" in out
    assert "e=" not in out  # the standard controller has no e


def test_simulate_radius_without_targets_is_refused(tmp_path, capsys):
    code, out, err = _run(capsys, ["simulate", "--task-expr", "x_1_1**2", "--N", "2", "--n", "1", "--radius", "3",
                                   "--out", str(tmp_path / "never")])
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith("bcast: error: radius is used only by tasks with targets")
    assert not (tmp_path / "never").exists()
    # Without --radius the same task runs, and its configuration claims no radius.
    code, out, _ = _run(capsys, ["simulate", "--task-expr", "x_1_1**2", "--N", "2", "--n", "1", "--iters", "10",
                                 "--json"])
    assert code == 0 and json.loads(out)["config"]["radius"] is None and json.loads(out)["success"] is None


def _png_pixels(path):
    import matplotlib.image

    return matplotlib.image.imread(path)


def test_simulate_out_figures_label_robots_and_even_steps(tmp_path, monkeypatch, capsys):
    """The figures' legends say which robot is which, mark start/end/targets, and name the even-k line."""
    import matplotlib.axes

    texts = []
    real_legend = matplotlib.axes.Axes.legend

    def spy(self, *args, **kwargs):
        legend = real_legend(self, *args, **kwargs)
        texts.append([t.get_text() for t in legend.get_texts()])
        return legend

    monkeypatch.setattr(matplotlib.axes.Axes, "legend", spy)
    out_dir = tmp_path / "figs"
    code, _, _ = _run(capsys, ["simulate", "--task", "consensus", "--controller", "modified", "--runs", "2",
                               "--iters", "400", "--threshold", "5", "--out", str(out_dir), "--quiet"])
    assert code == 0 and len(texts) == 2
    cost_legend, paths_legend = texts
    assert any("even k" in t and "unperturbed" in t for t in cost_legend)
    assert any("every k" in t and "perturbed" in t for t in cost_legend)
    assert [f"robot {i}" for i in range(1, 7)] == [t for t in paths_legend if t.startswith("robot")]
    assert any(t.startswith("start") for t in paths_legend) and any(t.startswith("end") for t in paths_legend)
    assert "targets p_j" in paths_legend
    for png in ("cost.png", "paths.png"):
        assert _png_pixels(out_dir / png).ndim == 3
