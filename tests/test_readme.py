"""The README's two set-up commands stay true: CI runs the same test command."""
import doctest
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def readme_commands():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```(?:sh|bash)\n(.*?)```", text, flags=re.S)
    return [line.strip() for block in blocks for line in block.splitlines() if line.strip()]


def test_ci_runs_the_readme_test_command():
    ci = (ROOT / ".ci" / "run").read_text()
    test_command = next(c for c in readme_commands() if "pytest" in c)
    assert test_command in ci, f"README test command {test_command!r} is not what .ci/run runs"


def test_readme_main_command_installs_and_runs_repro():
    main = next(c for c in readme_commands() if "bcast repro" in c)
    assert "pip install" in main


def test_every_reading_cited_is_in_docs_readings():
    """Outputs cite readings as 'docs/readings.md: <name>'; each name is a section of that file."""
    names = set(re.findall(r"^## ([a-z0-9-]+):", (ROOT / "docs" / "readings.md").read_text(), flags=re.M))
    cited = set()
    for path in ROOT.rglob("*.py"):
        if ".venv" in path.parts or "build" in path.parts:
            continue
        cited |= set(re.findall(r"docs/readings\.md: ([a-z0-9-]+)", path.read_text()))
    assert cited and cited <= names, f"cited but not in docs/readings.md: {sorted(cited - names)}"
    old = "READING" + ".md"  # the project's own docs are cited, not the shared notes
    assert not [p for p in ROOT.rglob("*.py") if ".venv" not in p.parts and old in p.read_text()]


def test_console_examples_print_what_the_readme_shows():
    """Every ```console block, run for real (scripts/readme_examples.py), prints what README.md shows."""
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "readme_examples.py"), "check"],
                          capture_output=True, text=True, timeout=1200)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]


def test_the_python_session_is_a_doctest(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the session writes consensus.npz
    failures, tried = doctest.testfile(str(ROOT / "README.md"), module_relative=False, verbose=False,
                                       optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert tried >= 8 and failures == 0


def test_the_ci_test_file_runs_as_written(tmp_path):
    text = (ROOT / "README.md").read_text()
    (block,) = [b for b in re.findall(r"```python\n(.*?)```", text, flags=re.S) if b.startswith("# test_")]
    name = block.splitlines()[0].removeprefix("# ").strip()
    (tmp_path / name).write_text(block)
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", name], cwd=tmp_path,
                          capture_output=True, text=True, timeout=900,
                          env={**os.environ, "HYPOTHESIS_PROFILE": "bcast-ci", "MPLBACKEND": "Agg"})
    assert done.returncode == 0, done.stdout[-3000:]
    assert " passed" in done.stdout and "failed" not in done.stdout
