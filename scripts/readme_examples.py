"""Keep every example in the README and the docs pages real: run each page top to bottom and compare, or update.

    python scripts/readme_examples.py check [PAGE ...]    # exit 1 and show the first difference if any is stale
    python scripts/readme_examples.py update [PAGE ...]   # rewrite each console block's output from a real run

The pages are README.md and every docs/**/*.md (not the build's output, nor the generated gallery),
or the PAGEs given.  Each page runs top to bottom in one fresh temporary directory, its blocks in
the order they appear:

- a ``console`` block is a sequence of ``$ command`` lines, each followed by the output it prints
  (stdout, then stderr, as a terminal shows them); the commands run in bash with ``MPLBACKEND=Agg``
  and ``COLUMNS=100``, stdout and stderr interleaved as on a terminal; lines are compared with
  trailing white space removed;
- a ``pycon`` block is a doctest (ELLIPSIS, NORMALIZE_WHITESPACE), the page's blocks sharing one
  namespace, in the same directory;
- a ``python`` block whose first line is ``# NAME.py`` is a file the page asks you to create: it is
  written there, for the commands after it.

A block may be indented as a whole (a fence inside a list item): its lines are read without that
indent, and an update writes them back with it.

Blocks whose output depends on the machine (timings) are written as ``text`` blocks and are not run.
Pages run two at a time (one on a single core), each in its own process, so that the suite's one
pytest process leaves the other core to them; ``tests/test_readme.py`` runs ``check``.
"""
from __future__ import annotations

import doctest
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
#: docs/ folders that hold no hand-written pages: the build's output, sphinx-gallery's generated pages.
NOT_PAGES = ("_build", "gallery")
#: A fenced block, its fence at any indent (inside a list item) and its closing fence at the same one.
BLOCK = re.compile(r"^([ \t]*)```(console|pycon|python)\n(.*?)^\1```", re.S | re.M)
FILE_LINE = re.compile(r"# ([\w.-]+\.py)\n")
ENVIRONMENT = {"MPLBACKEND": "Agg", "COLUMNS": "100", "PYTHONHASHSEED": "0"}


def pages() -> list[Path]:
    """README.md and the docs' hand-written Markdown pages, in a fixed order."""
    found = [path for path in sorted(DOCS.rglob("*.md"))
             if not set(path.relative_to(DOCS).parts[:-1]) & set(NOT_PAGES)]
    return [README, *found]


def commands(block: str) -> list[tuple[list[str], str, list[str]]]:
    """[(the command's lines as written, the command, shown output lines)] of one console block.

    A command may continue on the next line after a trailing backslash.
    """
    out = []
    lines = block.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if not line.startswith("$ "):
            raise ValueError(f"a console block must start with '$ ': {line!r}")
        written = [line]
        command = line[2:]
        while command.endswith("\\"):
            i += 1
            written.append(lines[i])
            command = command[:-1] + " " + lines[i].strip()
        i += 1
        shown = []
        while i < len(lines) and not lines[i].startswith("$ "):
            shown.append(lines[i])
            i += 1
        out.append((written, command, shown))
    return out


def run(command: str, cwd: str) -> list[str]:
    env = {**os.environ, **ENVIRONMENT}
    env.pop("HYPOTHESIS_PROFILE", None)
    # stdout and stderr through one pipe, in the order a terminal shows them
    done = subprocess.run(["/bin/bash", "-c", "{ " + command + "\n} 2>&1"], cwd=cwd, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, env=env, timeout=900)
    return [line.rstrip() for line in done.stdout.rstrip("\n").splitlines()]


def _dedent(body: str, indent: str) -> str:
    """A block's lines without the indent of its fence (a line indented less is kept as it is)."""
    return "".join(line[len(indent):] if line.startswith(indent) else line for line in body.splitlines(True))


def _indent(block: str, indent: str) -> str:
    return "\n".join(indent + line if line else line for line in block.split("\n"))


def _shown(lines):
    return [line.rstrip() for line in lines]


class Page:
    """One page run top to bottom: its console blocks compared (or updated), its pycon blocks doctested."""

    def __init__(self, path: Path, update: bool):
        self.path, self.update = path, update
        self.stale = self.failed = self.commands = self.examples = 0
        self.globs = {"__name__": "__page__"}
        self.runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
        self.name = str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)

    def console(self, block: str, cwd: str) -> str:
        new_block = []
        for written, command, shown in commands(block):
            self.commands += 1
            got = run(command, cwd)
            if _shown(shown) != got and not self.update:
                self.stale += 1
                print(f"stale: {self.name}: $ {command}")
                for a, b in zip(_shown(shown) + [""] * len(got), got + [""] * len(shown)):
                    if a != b:
                        print(f"  shown: {a!r}\n  real:  {b!r}")
                        break
            new_block += written
            new_block += got
        return "\n".join(new_block) + "\n"

    def pycon(self, block: str, offset: int) -> None:
        test = doctest.DocTestParser().get_doctest(block, self.globs, self.name, str(self.path), offset)
        self.examples += len(test.examples)
        result = self.runner.run(test, clear_globs=False)
        self.globs = test.globs  # DocTest copied the namespace: the page's next block goes on from this one
        self.failed += result.failed

    def process(self) -> str:
        text = self.path.read_text()
        here = os.getcwd()
        with tempfile.TemporaryDirectory() as cwd:
            os.chdir(cwd)
            try:
                def replace(match):
                    indent, kind, body = match.group(1), match.group(2), _dedent(match.group(3), match.group(1))
                    if kind == "console":
                        return _indent("```console\n" + self.console(body, cwd) + "```", indent)
                    if kind == "pycon":
                        self.pycon(body, text.count("\n", 0, match.start()) + 1)
                    elif FILE_LINE.match(body):
                        Path(cwd, FILE_LINE.match(body).group(1)).write_text(body)
                    return match.group(0)

                return BLOCK.sub(replace, text)
            finally:
                os.chdir(here)


def run_page(path: str, update: bool) -> tuple:
    """One page, run in this process: (what it printed, stale + failed, commands, examples)."""
    import contextlib
    import io

    os.environ.update({key: value for key, value in ENVIRONMENT.items() if key != "PYTHONHASHSEED"})
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        page = Page(Path(path).resolve(), update)
        new = page.process()
        if update and new != page.path.read_text():
            page.path.write_text(new)
            print(f"{page.name} updated")
    return printed.getvalue(), page.stale + page.failed, page.commands, page.examples


def process(update: bool, paths=None, jobs: int | None = None) -> int:
    """Run the pages, ``jobs`` at a time (default: 2, or 1 on one core), each in its own process."""
    import concurrent.futures
    import multiprocessing

    paths = [str(path) for path in (paths or pages())]
    jobs = jobs or min(2, os.cpu_count() or 1)
    with concurrent.futures.ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        done = list(pool.map(run_page, paths, [update] * len(paths)))
    for printed, *_ in done:  # in page order, whichever finished first
        print(printed, end="")
    bad, commands, examples = (sum(column) for column in list(zip(*done))[1:])
    print(f"{commands} commands and {examples} Python examples run; {bad} stale or failing")
    return 1 if bad else 0


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] not in ("check", "update"):
        print(__doc__)
        return 2
    if os.environ.get("PYTHONHASHSEED") != "0":  # the doctests run in this process: fix its hash seed too
        env = {**os.environ, "PYTHONHASHSEED": "0"}
        return subprocess.run([sys.executable, __file__, *argv], env=env).returncode
    return process(argv[0] == "update", argv[1:])


if __name__ == "__main__":
    sys.exit(main())
