"""Keep the README's (and the docs pages') example outputs real: run every ```console block and compare, or update.

    python scripts/readme_examples.py check     # exit 1 and show the first difference if any block is stale
    python scripts/readme_examples.py update    # rewrite each block's output from a real run

A ``console`` block is a sequence of ``$ command`` lines, each followed by the
output it prints (stdout, then stderr, as a terminal shows them).  The commands
run in order, in one fresh temporary directory, with ``MPLBACKEND=Agg`` and
``COLUMNS=100``, stdout and stderr interleaved as on a terminal; lines are compared with
trailing white space removed.  Blocks
whose output depends on the machine (timings) are written as ``text`` blocks
and are not run.  ``tests/test_readme.py`` runs ``check``.  The pages are :data:`PAGES`, each
run in its own temporary directory.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
#: The pages whose console blocks are run: the README and the standalone docs pages.
PAGES = (README, ROOT / "docs" / "anytime-valid.md")
BLOCK = re.compile(r"```console\n(.*?)```", re.S)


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
    env = {**os.environ, "MPLBACKEND": "Agg", "COLUMNS": "100", "PYTHONHASHSEED": "0"}
    env.pop("HYPOTHESIS_PROFILE", None)
    # stdout and stderr through one pipe, in the order a terminal shows them
    done = subprocess.run(["/bin/bash", "-c", "{ " + command + "\n} 2>&1"], cwd=cwd, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, env=env, timeout=900)
    return [line.rstrip() for line in done.stdout.rstrip("\n").splitlines()]


def _shown(lines):
    return [line.rstrip() for line in lines]


def process(update: bool) -> int:
    return sum(process_page(page, update) for page in PAGES)


def process_page(page: Path, update: bool) -> int:
    text = page.read_text()
    stale = 0
    with tempfile.TemporaryDirectory() as cwd:
        def replace(match):
            nonlocal stale
            new_block = []
            for written, command, shown in commands(match.group(1)):
                got = run(command, cwd)
                if _shown(shown) != got and not update:
                    stale += 1
                    print(f"stale: $ {command}")
                    for a, b in zip(_shown(shown) + [""] * len(got), got + [""] * len(shown)):
                        if a != b:
                            print(f"  {page.name}: {a!r}\n  real:   {b!r}")
                            break
                new_block += written
                new_block += got
            return "```console\n" + "\n".join(new_block) + "\n```"

        new = BLOCK.sub(replace, text)
    if update and new != text:
        page.write_text(new)
        print(f"{page.relative_to(ROOT)} updated")
    return 1 if stale else 0


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv not in (["check"], ["update"]):
        print(__doc__)
        return 2
    return process(argv == ["update"])


if __name__ == "__main__":
    sys.exit(main())
