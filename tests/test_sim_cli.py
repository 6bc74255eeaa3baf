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
    from sim import engine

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


def test_simulate_progress_bar_on_stderr_only(capsys, monkeypatch):
    from sim import progress

    monkeypatch.setattr(progress.ProgressBar.__init__, "__defaults__",
                        ("simulate", None, 0.0, 30, 0.0))  # draw at once (no delay, no interval)
    code, out, err = _run(capsys, ["simulate", "--task", "consensus", "--controller", "standard", "--iters", "300"])
    assert code == 0 and "simulate [" in err and "100.0%" in err and "[" not in out
    for flag in ("--json", "--quiet"):
        code, out, err = _run(capsys, ["simulate", "--task", "consensus", "--controller", "standard", "--iters",
                                       "300", flag])
        assert code == 0 and err == ""
    json.loads(_run(capsys, ["simulate", "--task", "consensus", "--iters", "300", "--json"])[1])


def test_bench_quick_json(capsys, monkeypatch):
    from sim import bench

    real = bench.run_all

    def tiny(**kwargs):
        return real(**{**kwargs, "repeats": 1})

    monkeypatch.setattr(bench, "run_all", tiny)
    # The quick sizes still take a few seconds; the numbers are not asserted (speed is
    # measured by the bench, never by timed tests), only the report's shape.
    code, out, _ = _run(capsys, ["bench", "--quick", "--json"])
    assert code == 0
    data = json.loads(out)
    assert set(data["verdicts"]) == {"throughput_ratio", "role_assignment_s", "swarm_s", "peak_memory_MiB",
                                     "check_role_assignment_s", "check_consensus_s"}
    assert all(entry["seconds"] > 0 for entry in data["check"].values())
    assert data["throughput"]["ratio_vs_per_run_loop"] > 0 and data["memory"]["peak_MiB"] > 0
