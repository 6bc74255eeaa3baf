"""The import layers of DESIGN.md / the context notes, checked statically over every module (AST scan).

foundation (bcast.errors, jsonio, files, registry) < kernel (the trusted checker) < theory < sim < evidence
(where theory meets sim) < proofs_checks < paper_repro < api (the Python facade)
< testing (strategies and assertions for users' tests) < cli.  Every import
counts, also the lazy ones inside functions.
"""
import ast
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

FOUNDATION = ("bcast.errors", "bcast.jsonio", "bcast.files", "bcast.registry", "bcast.schemas", "bcast.display")
ABOVE_THEORY = ("bcast.sim", "bcast.evidence", "bcast.proofs_checks", "bcast.paper_repro", "bcast.api",
                "bcast.testing", "bcast.cli")

#: (layer, the modules in it (with their submodules), the bcast.* modules it must not import).
LAYERS = (
    ("foundation", FOUNDATION, None),  # None: nothing of bcast.* but the foundation
    ("kernel", ("bcast.kernel",), ("bcast.theory",) + ABOVE_THEORY),  # the trusted base: foundation only
    ("theory", ("bcast.theory",), ABOVE_THEORY),
    ("sim", ("bcast.sim",), ABOVE_THEORY[1:]),
    ("evidence", ("bcast.evidence",), ABOVE_THEORY[2:]),
    ("proofs_checks", ("bcast.proofs_checks",), ABOVE_THEORY[3:]),
    ("paper_repro", ("bcast.paper_repro",), ABOVE_THEORY[4:]),
    ("api", ("bcast.api",), ABOVE_THEORY[5:]),
    ("testing", ("bcast.testing",), ABOVE_THEORY[6:]),
    ("cli", ("bcast.cli", "bcast.__main__"), ()),
)


def _within(name: str, prefixes) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def modules():
    """{dotted module name: path} for every module the wheel installs (pyproject's package-dir)."""
    package_dir = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-dir"]
    found = {}
    for dotted, directory in package_dir.items():
        for path in sorted((ROOT / directory).rglob("*.py")):
            parts = path.relative_to(ROOT / directory).with_suffix("").parts
            name = ".".join((dotted, *parts))
            name = name.removesuffix(".__init__")
            if _within(name, [d for d in package_dir if d != dotted and d.startswith(dotted + ".")]):
                continue  # a subpackage with its own directory entry
            found[name] = path
    return found


def imported(source: str, module: str, is_package: bool) -> set:
    """Every module name ``source`` imports (``from a import b`` counts as a and a.b)."""
    names = set()
    package = module if is_package else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                origin = ".".join(base + ([node.module] if node.module else []))
            else:
                origin = node.module
            names.add(origin)
            names.update(f"{origin}.{alias.name}" for alias in node.names)
    return names


def layer_of(module: str):
    if module == "bcast":  # the package's __init__: a docstring and the version
        return "foundation", None
    for layer, members, forbidden in LAYERS:
        if _within(module, members):
            return layer, forbidden
    return None, None


def violations(module: str, names) -> list:
    layer, forbidden = layer_of(module)
    ours = sorted(n for n in names if _within(n, ("bcast",)))
    bad = []
    for name in ours:
        if forbidden is None:
            wrong = name != "bcast" and not _within(name, FOUNDATION)
        else:
            wrong = _within(name, forbidden)
        wrong = wrong or (layer != "cli" and _within(name, ("bcast.cli", "bcast.__main__")))
        if wrong:
            bad.append(f"{module} ({layer}) imports {name}")
    return bad


MODULES = modules()


def test_the_scan_sees_every_package():
    for package in ("bcast", "bcast.cli", "bcast.theory", "bcast.theory.conditions", "bcast.sim",
                    "bcast.proofs_checks", "bcast.paper_repro"):
        assert package in MODULES


@pytest.mark.parametrize("module", sorted(MODULES))
def test_every_module_respects_its_layer(module):
    path = MODULES[module]
    assert layer_of(module)[0] is not None, f"{module} belongs to no layer: add it to tests/test_layers.py LAYERS"
    names = imported(path.read_text(), module, path.name == "__init__.py")
    assert violations(module, names) == []


@pytest.mark.parametrize(
    "module, source, bad",
    [
        ("bcast.theory.conditions.c2", "def f():\n    from bcast.sim.engine import simulate\n", True),
        ("bcast.theory.conditions.c2", "from bcast import sim\n", True),
        ("bcast.theory.conditions.c2", "from ...sim import engine\n", True),
        ("bcast.theory.conditions.c2", "from ..gains import K\nfrom bcast.errors import InputError\n", False),
        ("bcast.registry", "from bcast.theory import tasks\n", True),
        ("bcast.registry", "from bcast.errors import InputError\n", False),
        ("bcast.sim.engine", "import bcast.paper_repro.run\n", True),
        ("bcast.sim.engine", "from bcast.evidence import c2_evidence_from_simulation\n", True),
        ("bcast.proofs_checks.run", "from bcast.sim.engine import simulate\n", False),
        ("bcast.paper_repro.run", "from bcast.cli.options import task_from_args\n", True),
        ("bcast.cli.check", "from bcast.evidence import c2_evidence_from_simulation\n", False),
    ],
)
def test_the_scan_catches_violations(module, source, bad):
    names = imported(source, module, is_package=False)
    assert bool(violations(module, names)) == bad


# ---------------------------------------------------------------- the command line's one front door

#: What ``bcast.cli`` may import besides itself: the facade (``bcast.api`` and its modules, among them
#: ``bcast.api.parameters``, the declarations the options are built from, and ``bcast.api.rendering``,
#: the wording helpers of the renderers), ``bcast.errors`` (InputError and the exit codes: the CLI
#: renders an outcome as one line and an exit code) and ``bcast`` itself (its version).  "Rendering" is
#: turning a result the facade returned into text, JSON or a figure file; it computes nothing.
CLI_MAY_IMPORT = ("bcast.api", "bcast.errors", "bcast.cli")


def below_the_facade(names) -> list:
    """The bcast modules among ``names`` that the CLI must not import (see :data:`CLI_MAY_IMPORT`)."""
    return sorted(name for name in names if _within(name, ("bcast",)) and name not in ("bcast", "bcast.__version__")
                  and not _within(name, CLI_MAY_IMPORT))


CLI_MODULES = sorted(m for m in MODULES if _within(m, ("bcast.cli", "bcast.__main__")))


def test_the_cli_modules_are_scanned():
    assert {"bcast.cli", "bcast.cli.check", "bcast.cli.simulate", "bcast.cli.proofs", "bcast.cli.repro",
            "bcast.cli.sweep", "bcast.cli.design", "bcast.cli.options", "bcast.cli.bench", "bcast.cli.warmup",
            "bcast.cli.verify"} <= set(CLI_MODULES)


@pytest.mark.parametrize("module", CLI_MODULES)
def test_the_cli_imports_nothing_below_the_facade(module):
    path = MODULES[module]
    names = imported(path.read_text(), module, path.name == "__init__.py")
    assert below_the_facade(names) == [], f"{module} must reach lower layers through bcast.api"


@pytest.mark.parametrize("source, bad", [
    ("from bcast.sim.config import DEFAULTS\n", True),
    ("def f():\n    from bcast.theory.tasks import TASK_NAMES\n", True),
    ("import bcast.sim.outputs\n", True),
    ("from bcast.files import check_out_dir\n", True),
    ("from bcast.api import simulate\nfrom bcast.api.parameters import controllers\n", False),
    ("from bcast.errors import InputError\nfrom bcast import __version__\n", False),
])
def test_the_facade_scan_catches_an_import_below(source, bad):
    assert bool(below_the_facade(imported(source, "bcast.cli.simulate", is_package=False))) == bad
