"""The README's two set-up commands stay true (CI runs the same test command), and every example of the
README and the docs pages is real (scripts/readme_examples.py runs each page top to bottom)."""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The page holding the "Install bcast in your CI" recipe and the test file it runs.
CI_PAGE = ROOT / "docs" / "tutorials" / "ci-gate.md"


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


def test_every_page_runs_top_to_bottom_and_prints_what_it_shows():
    """Every console block and Python session of the README and the docs pages, run for real in page order
    (scripts/readme_examples.py), prints what the page shows."""
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "readme_examples.py"), "check"],
                          capture_output=True, text=True, timeout=1800)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    commands, examples = map(int, re.search(r"(\d+) commands and (\d+) Python examples run", done.stdout).groups())
    assert commands >= 40 and examples >= 40  # a checker that finds no blocks would pass vacuously


def test_the_checker_finds_a_stale_output_and_a_failing_session(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("```python\n# made.py\nprint('made')\n```\n\n```console\n$ python made.py\nnot what it prints\n```\n\n"
                    "```pycon\n>>> 1 + 1\n3\n\n```\n")
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "readme_examples.py"), "check", str(page)],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert done.returncode == 1
    assert "stale: " in done.stdout and "'made'" in done.stdout and "1 commands and 1 Python examples run; 2 stale" \
        in done.stdout


def test_a_block_inside_a_list_item_is_checked_and_updated_with_its_indent(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("- an item:\n\n  ```console\n  $ echo one; echo two\n  one\n  three\n  ```\n\nafter\n")
    script = str(ROOT / "scripts" / "readme_examples.py")
    done = subprocess.run([sys.executable, script, "check", str(page)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 1 and "shown: 'three'" in done.stdout and "real:  'two'" in done.stdout
    subprocess.run([sys.executable, script, "update", str(page)], capture_output=True, text=True, timeout=120)
    assert page.read_text() == "- an item:\n\n  ```console\n  $ echo one; echo two\n  one\n  two\n  ```\n\nafter\n"
    done = subprocess.run([sys.executable, script, "check", str(page)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout


#: The CI tutorial's recipe names bcast's checkout so; the test puts this one there.
CHECKOUT_PLACEHOLDER = "path/to/bcast"


def ci_recipe() -> str:
    """The shell block of the CI tutorial's "Install bcast in your CI" section (it installs from a wheel)."""
    text = CI_PAGE.read_text()
    section = text[text.index("## Install bcast in your CI"):]
    (block,) = [b for b in re.findall(r"```sh\n(.*?)```", section, flags=re.S) if CHECKOUT_PLACEHOLDER in b][:1]
    return block


@pytest.mark.install
def test_the_ci_recipe_installs_from_a_built_wheel_in_a_fresh_venv(tmp_path):
    """The CI tutorial's recipe, run as written on a fresh venv: build bcast's wheel from this checkout,
    install it with its test extras (pip's own index and cache, nothing else), run the tutorial's test file.

    Only ``path/to/bcast`` is replaced (by this checkout); ``python3`` is the interpreter of this run, on
    an otherwise bare PATH, and nothing of this environment leaks in (no PYTHONPATH, no VIRTUAL_ENV).
    About a minute: installing the dependencies from pip's cache and the first compile of the kernels.
    """
    text = CI_PAGE.read_text()
    (block,) = [b for b in re.findall(r"```python\n(.*?)```", text, flags=re.S) if b.startswith("# test_my_broadcast")]
    name = block.splitlines()[0].removeprefix("# ").strip()
    (tmp_path / name).write_text(block)
    recipe = ci_recipe()
    assert name in recipe, "the recipe must run the tutorial's test file"
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "python3").symlink_to(getattr(sys, "_base_executable", sys.executable))
    keep = {key: value for key, value in os.environ.items()
            if key.startswith(("PIP_", "HOME", "LANG", "LC_", "TMPDIR", "XDG_")) or key in ("USER", "SSL_CERT_FILE")}
    env = {**keep, "PATH": f"{bin_dir}:/usr/bin:/bin", "MPLBACKEND": "Agg"}
    script = "set -euo pipefail\n" + recipe.replace(CHECKOUT_PLACEHOLDER, str(ROOT))
    had_build = (ROOT / "build").exists()
    try:
        done = subprocess.run(["/bin/bash", "-c", script], cwd=tmp_path, capture_output=True, text=True,
                              timeout=900, env=env)
    finally:
        if not had_build:  # setuptools stages the wheel in the source tree's build/
            import shutil

            shutil.rmtree(ROOT / "build", ignore_errors=True)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert " passed" in done.stdout and "failed" not in done.stdout
    installed = subprocess.run([str(tmp_path / ".venv" / "bin" / "python"), "-c", "import bcast; print(bcast.__file__)"],
                               capture_output=True, text=True, env=env, cwd=tmp_path)
    assert installed.stdout.strip().startswith(str(tmp_path / ".venv")), "bcast must come from the wheel"


def test_contributing_names_what_exists():
    """CONTRIBUTING.md names the strategies, the profiles and the dependencies as they are (issue 20)."""
    import tomllib

    text = (ROOT / "CONTRIBUTING.md").read_text()
    for path in re.findall(r"`((?:bcast|tests|theory|sim)/[\w/]+\.py)`", text):
        assert (ROOT / path).exists(), f"CONTRIBUTING.md names {path}, which does not exist"
    assert "bcast/testing/strategies.py" in text and "tests/strategies.py" not in text
    assert "`bcast-dev`" in text and "`bcast-ci`" in text
    dependencies = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    for name in (re.split(r"[<>=\[ ]", dep)[0] for dep in dependencies):
        assert name in text or name.replace("python-", "") in text, f"CONTRIBUTING.md leaves out {name}"


def test_subcommand_docstrings_show_only_options_that_exist(capsys):
    """A module docstring's usage line names only options its parser has (proofs showed --controller)."""
    import importlib

    from bcast.cli import SUBCOMMAND_MODULES, build_parser

    for module_name in SUBCOMMAND_MODULES:
        module = importlib.import_module(module_name)
        usage = [line for line in (module.__doc__ or "").splitlines() if line.strip().startswith(f"bcast {module.NAME}")]
        if not usage:
            continue
        parser = build_parser([module.NAME])
        sub = parser._subparsers._group_actions[0].choices[module.NAME]
        known = {option for action in sub._actions for option in action.option_strings}
        named = set(re.findall(r"(--[a-z][a-z0-9-]*)", " ".join(usage)))
        assert named <= known, f"{module_name}: {sorted(named - known)}"
