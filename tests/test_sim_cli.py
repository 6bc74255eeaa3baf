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
        ["--controller", "modified"],  # missing --e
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
    ],
)
def test_simulate_bad_input_one_line_exit_2(tmp_path, capsys, extra):
    out_dir = tmp_path / "never"
    code, out, err = _run(capsys, ["simulate", "--task", "consensus", "--iters", "10", "--out", str(out_dir)] + extra)
    assert code == 2
    assert out == "" and err.startswith("bcast: error: ") and err.count("\n") == 1
    assert not out_dir.exists()  # no partial output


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
