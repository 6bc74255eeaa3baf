"""``repro --out`` and ``simulate --out`` against bad destinations (issue 10).

Both commands check the whole destination before computing (a dangling symlink, a
file in place of the directory, a directory where a file goes, an unwritable
parent) and publish all their files together (bcast.files.StagedOutput), removing
the staging left by a killed run.  repro's computation is replaced by a stub that
records whether it ran, so a refusal is seen to come before any computing.
"""
import os

import pytest

from bcast.cli import main
from bcast.files import StagedOutput
from bcast.paper_repro import run as repro_run
from bcast.sim.outputs import OUTPUT_FILES

REPRO_FILES = repro_run.FILES
SIMULATE = ("simulate", "--task", "consensus", "--iters", "6", "--quiet")


@pytest.fixture
def stub_repro(monkeypatch):
    """repro with its computation and drawing stubbed: records calls, writes every declared file."""
    calls = []

    def compute(config, log=None):
        calls.append("compute")
        return {"table2": []}

    def write_outputs(directory, results, config, format="png"):
        for name in repro_run.files_for(format):
            with open(os.path.join(directory, name), "w") as handle:
                handle.write(f"new {name}\n")
        return list(repro_run.files_for(format))

    monkeypatch.setattr(repro_run, "compute", compute)
    monkeypatch.setattr(repro_run, "write_outputs", write_outputs)
    return calls


def _bad_destinations(tmp_path, files):
    """(label, path, what the message says) for each kind of bad --out."""
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "missing")
    a_file = tmp_path / "a_file"
    a_file.write_text("not a directory\n")
    occupied = tmp_path / "occupied"
    occupied.mkdir()
    (occupied / files[-1]).mkdir()  # a directory where the index file goes
    dangling_inside = tmp_path / "dangling_inside"
    dangling_inside.mkdir()
    (dangling_inside / files[0]).symlink_to(tmp_path / "nowhere")
    under_file = a_file / "sub"
    return [
        ("dangling symlink", dangling, "symlink to a missing place"),
        ("file in place of the directory", a_file, "exists and is not a directory"),
        ("directory where a file goes", occupied, "is not a regular file"),
        ("dangling symlink where a file goes", dangling_inside, "dangling symlink"),
        ("parent is a file", under_file, "is not a directory"),
    ]


def test_repro_refuses_every_bad_destination_before_computing(tmp_path, capsys, stub_repro):
    for label, path, fragment in _bad_destinations(tmp_path, REPRO_FILES):
        assert main(["repro", "--quick", "--out", str(path)]) == 2, label
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and fragment in err, (label, err)
        assert stub_repro == [], label  # refused before any computing
    assert (tmp_path / "occupied" / "report.md").is_dir()  # nothing published beside the blocker


def test_simulate_refuses_every_bad_destination(tmp_path, capsys):
    for label, path, fragment in _bad_destinations(tmp_path, OUTPUT_FILES):
        assert main([*SIMULATE, "--out", str(path)]) == 2, label
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and fragment in err, (label, err)


def test_unwritable_parent_is_refused(tmp_path, capsys, stub_repro, monkeypatch):
    parent = tmp_path / "locked"
    parent.mkdir()
    real_access = os.access
    # root ignores permission bits, so the check is exercised through os.access itself
    monkeypatch.setattr(os, "access", lambda path, mode: False if os.fspath(path) == str(parent)
                        else real_access(path, mode))
    for argv in (["repro", "--quick", "--out", str(parent / "out")], [*SIMULATE, "--out", str(parent / "out")]):
        assert main(argv) == 2
        assert "is not writable" in capsys.readouterr().err
    assert stub_repro == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes through permission bits")
def test_unwritable_parent_is_refused_by_the_file_system(tmp_path, capsys, stub_repro):
    parent = tmp_path / "locked"
    parent.mkdir()
    parent.chmod(0o555)
    try:
        assert main(["repro", "--quick", "--out", str(parent / "out")]) == 2
        assert "is not writable" in capsys.readouterr().err
    finally:
        parent.chmod(0o755)


def _killed_staging(tmp_path, name):
    """A staging directory left by a process that no longer exists."""
    dead = 2**22 + 12345  # above the default pid_max: no such process
    staging = tmp_path / f".{name}.bcast-staging-{dead}-abcd"
    staging.mkdir()
    (staging / "half-written.png").write_text("partial\n")
    return staging


def test_repro_publishes_every_file_together_and_cleans_a_killed_runs_staging(tmp_path, capsys, stub_repro):
    out = tmp_path / "out"
    leftover = _killed_staging(tmp_path, "out")
    assert main(["repro", "--quick", "--out", str(out)]) == 0
    assert sorted(os.listdir(out)) == sorted(REPRO_FILES)
    assert not leftover.exists() and sorted(os.listdir(tmp_path)) == ["out"]
    # into an existing directory: every file replaced, nothing else touched
    (out / "keep.txt").write_text("mine\n")
    assert main(["repro", "--quick", "--out", str(out)]) == 0
    assert (out / "keep.txt").read_text() == "mine\n"
    assert all((out / name).read_text() == f"new {name}\n" for name in REPRO_FILES)


def test_simulate_cleans_a_killed_runs_staging(tmp_path, capsys):
    out = tmp_path / "sim"
    leftover = _killed_staging(tmp_path, "sim")
    assert main([*SIMULATE, "--out", str(out)]) == 0
    assert not leftover.exists()
    assert set(os.listdir(out)) <= set(OUTPUT_FILES) and "histories.npz" in os.listdir(out)


def test_a_failure_while_writing_leaves_the_destination_as_it_was(tmp_path, stub_repro, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.md").write_text("old report\n")

    def broken(directory, results, config, format="png"):
        with open(os.path.join(directory, "fig4.png"), "w") as handle:
            handle.write("half\n")
        raise RuntimeError("disk full")

    monkeypatch.setattr(repro_run, "write_outputs", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        repro_run.reproduce(out, quick=True)
    assert os.listdir(out) == ["report.md"] and (out / "report.md").read_text() == "old report\n"
    assert sorted(os.listdir(tmp_path)) == ["out"]


def test_a_destination_broken_during_the_computation_is_refused_at_publishing(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(Exception) as info:
        with StagedOutput(out, ["a.txt", "report.md"]) as staging:
            (out / "report.md").mkdir()  # appears while computing
            with open(os.path.join(staging, "a.txt"), "w") as handle:
                handle.write("a\n")
    assert "report.md" in str(info.value)
    assert not (out / "a.txt").exists()  # nothing published
