"""The README's two set-up commands stay true: CI runs the same test command."""
import re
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
