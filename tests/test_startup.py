"""``bcast simulate`` on a built-in task imports only what it needs (start-up time, issue 12)."""
import json
import subprocess
import sys

import pytest

_PROBE = """
import json, sys
from bcast.cli import main
code = main({argv!r})
print(json.dumps({{"code": code, "modules": sorted(m for m in ("sympy", "scipy", "numba", "matplotlib", "numpy", "tqdm")
                                                  if m in sys.modules)}}), file=sys.stderr)
"""


def _loaded(argv):
    done = subprocess.run([sys.executable, "-c", _PROBE.format(argv=argv)], capture_output=True, text=True)
    report = json.loads(done.stderr.strip().splitlines()[-1])
    assert report["code"] == 0, done.stderr
    return set(report["modules"])


@pytest.mark.parametrize("task", ["consensus", "role-assignment"])
def test_simulate_on_a_builtin_task_never_imports_sympy(task):
    loaded = _loaded(["simulate", "--task", task, "--runs", "3", "--iters", "20", "--threshold", "5", "--json",
                      "--backend", "numba"])
    assert "sympy" not in loaded and "matplotlib" not in loaded
    assert "numba" in loaded  # the compiled backend ran (numba's own import loads scipy, to check its version)


@pytest.mark.parametrize("backend", ["numpy", "auto"])
def test_numba_is_imported_only_when_its_backend_runs(backend):
    """auto on a small request: numpy costs less than loading numba and its kernel, cached or not."""
    loaded = _loaded(["simulate", "--task", "consensus", "--iters", "20", "--backend", backend, "--json"])
    assert not loaded & {"numba", "sympy", "scipy", "matplotlib", "tqdm"}


def test_version_imports_nothing_and_check_neither_numba_nor_matplotlib():
    assert not _loaded(["--version"])  # not even numpy
    assert not _loaded(["check", "--task", "consensus", "--json"]) & {"numba", "matplotlib", "tqdm"}
    assert not _loaded(["check", "--task-expr", "(x_1_1 - 2)**2", "--json"]) & {"numba", "matplotlib"}


def test_a_user_expression_does_need_sympy():
    """The probe can fail: an expression task parses and compiles through sympy."""
    loaded = _loaded(["simulate", "--task-expr", "(x_1_1 - 1)**2", "--N", "1", "--n", "1", "--iters", "10", "--json"])
    assert "sympy" in loaded


def test_the_command_with_numba_loaded_ends_at_once_with_all_its_output():
    """bcast skips the interpreter's teardown once numba is loaded (os._exit after flushing): the
    exit code and every byte of the output are still there."""
    done = subprocess.run([sys.executable, "-m", "bcast.cli", "simulate", "--task", "consensus", "--runs", "300",
                           "--iters", "50", "--backend", "numba", "--json"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["config"]["backend"] == "numba" and len(report["divergence_step"]) == 300
    failed = subprocess.run([sys.executable, "-m", "bcast.cli", "simulate", "--task", "consensus", "--runs", "3",
                             "--iters", "5", "--backend", "numba", "--out", "/proc/version/x"],
                            capture_output=True, text=True)
    assert failed.returncode == 2 and failed.stderr.startswith("bcast: error:")


def test_only_the_bcast_command_ends_early(monkeypatch, capsys):
    """A program that imports bcast.cli (this test run, even as python -m pytest) is not the command:
    main() returns, numba loaded or not; the command is its script or python -m bcast(.cli)."""
    import bcast.cli as cli

    assert cli._AS_COMMAND is False
    assert cli.main(["simulate", "--task", "consensus", "--runs", "2", "--iters", "5", "--backend", "numba",
                     "--json"]) == 0
    assert "numba" in sys.modules and '"backend": "numba"' in capsys.readouterr().out
    for orig_argv, expected in [(["python", "-m", "bcast.cli", "simulate"], True), (["python", "-X", "importtime",
                                "-m", "bcast"], True), (["python", "-m", "pytest", "-m", "bcast"], False),
                                (["python", "-c", "import bcast.cli", "-m", "bcast"], False)]:
        monkeypatch.setattr(sys, "orig_argv", orig_argv)
        monkeypatch.setattr(sys, "argv", ["-m" if "-m" in orig_argv else "-c"])
        assert cli._launched_as_command() is expected, orig_argv
