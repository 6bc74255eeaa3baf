"""One installed import name, ``bcast``; subcommands never go missing quietly (issue 8)."""
import os
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from bcast import cli

ROOT = Path(__file__).resolve().parents[1]
TOP_LEVEL_DIRS = {"bcast": "bcast", "theory": "bcast.theory", "sim": "bcast.sim",
                  "proofs_checks": "bcast.proofs_checks", "paper_repro": "bcast.paper_repro"}


def _pyproject():
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def _package_dirs():
    """{dotted package name: directory} for every package directory of the repository."""
    found = {}
    for top, dotted in TOP_LEVEL_DIRS.items():
        for init in sorted((ROOT / top).rglob("__init__.py")):
            rel = init.parent.relative_to(ROOT / top).parts
            found[".".join((dotted, *rel))] = init.parent
    return found


def test_every_package_directory_is_installed_under_bcast():
    setuptools = _pyproject()["tool"]["setuptools"]
    assert sorted(setuptools["packages"]) == sorted(_package_dirs()), (
        "pyproject.toml [tool.setuptools] packages must list every package directory "
        "(a missing one is absent from a non-editable install)")
    mapping = setuptools["package-dir"]
    for top, dotted in TOP_LEVEL_DIRS.items():
        assert mapping[dotted] == top


def test_no_code_imports_the_top_level_directory_names():
    offenders = []
    for path in ROOT.rglob("*.py"):
        if ".venv" in path.parts or "build" in path.parts:
            continue
        for number, line in enumerate(path.read_text().splitlines(), start=1):
            stripped = line.strip()
            for top in ("theory", "sim", "proofs_checks", "paper_repro"):
                if stripped.startswith((f"from {top} ", f"from {top}.", f"import {top}")):
                    offenders.append(f"{path.relative_to(ROOT)}:{number}: {stripped}")
    assert not offenders, "imports must use bcast.* names:\n" + "\n".join(offenders)


def _run(args, cwd, env=None):
    return subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "MPLBACKEND": "Agg", **(env or {})})


@pytest.mark.parametrize("shadow", ["sim.py", "theory.py", "tests.py", "paper_repro.py", "proofs_checks.py"])
def test_files_in_the_working_directory_shadow_nothing(tmp_path, shadow):
    (tmp_path / shadow).write_text("raise SystemExit('this file must never be imported')\n")
    (tmp_path / "sim.py").write_text("raise SystemExit('this file must never be imported')\n")
    code = ("import bcast.sim.engine, bcast.theory.tasks, bcast.proofs_checks.run, bcast.paper_repro.run; "
            "print('ok')")
    done = _run(["-c", code], tmp_path)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr
    done = _run(["-m", "bcast", "simulate", "--task", "consensus", "--runs", "1", "--iters", "4", "--json"],
                tmp_path)
    assert done.returncode == 0, done.stderr
    done = _run(["-m", "bcast", "--help"], tmp_path)
    assert done.returncode == 0
    for name in ("check", "simulate", "bench", "proofs", "repro"):
        assert name in done.stdout


def test_a_subcommand_module_that_fails_to_import_is_an_internal_error(monkeypatch, capsys):
    monkeypatch.setattr(cli, "SUBCOMMAND_MODULES", (*cli.SUBCOMMAND_MODULES, "bcast.cli.no_such_subcommand"))
    code = cli.main(["check", "--task", "consensus"])
    err = capsys.readouterr().err
    assert code == 1
    assert err.count("\n") == 1 and err.startswith("bcast: internal error: ModuleNotFoundError")


def test_the_wheel_holds_only_bcast_and_runs(tmp_path):
    """A non-editable install: build the wheel, check its top-level names, import from it."""
    had_build = (ROOT / "build").exists()
    built = subprocess.run([sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps",
                            "-q", "-w", str(tmp_path)], capture_output=True, text=True, timeout=300)
    if not had_build:  # setuptools stages the wheel in the source tree's build/
        import shutil

        shutil.rmtree(ROOT / "build", ignore_errors=True)
    assert built.returncode == 0, built.stderr
    (wheel,) = tmp_path.glob("bcast-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
        tops = {name.split("/")[0] for name in names}
        archive.extractall(tmp_path / "site")
    assert {top for top in tops if not top.endswith(".dist-info")} == {"bcast"}
    for dotted, directory in _package_dirs().items():
        assert "/".join(dotted.split(".")) + "/__init__.py" in names, f"{dotted} is missing from the wheel"
    code = "import bcast.sim.engine as e; print(e.__file__)"
    done = _run(["-c", code], tmp_path, env={"PYTHONPATH": str(tmp_path / "site")})
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().startswith(str(tmp_path / "site"))
