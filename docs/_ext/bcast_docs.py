"""The docs site's generated parts: each comes from the one place that owns it, never from a copy.

Directives (each lists *every* registered item, so a new verb, public name, condition or kernel
rule appears on the site without an edit here):

- ``bcast-cli``: one section per verb of :data:`bcast.cli.SUBCOMMAND_MODULES`, holding exactly what
  ``bcast VERB --help`` prints in a terminal :data:`HELP_COLUMNS` wide (``tests/test_docs_site.py``
  compares the built page with the command);
- ``bcast-api``: autodoc entries for every name in ``bcast.__all__`` and ``bcast.testing.__all__``;
- ``bcast-conditions``: Theorem 1's C1-C5 as printed and as read, from the condition specs
  (``bcast.theory.conditions.CONDITIONS``), each reading linked to its section of readings.md;
- ``bcast-kernel-rules``: the trusted kernel's rules (``bcast.kernel.core.RULES``) and its size.

And :func:`figure_scraper`, sphinx-gallery's scraper for the matplotlib Figures that bcast returns
(``result.plot()``: Figures on their own canvas, which pyplot's scraper cannot see).
"""
from __future__ import annotations

import contextlib
import importlib
import inspect
import os
from pathlib import Path

from docutils import nodes
from docutils.statemachine import StringList
from sphinx import addnodes
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

ROOT = Path(__file__).resolve().parents[2]
#: The terminal width the CLI reference is rendered at (argparse wraps to $COLUMNS).
HELP_COLUMNS = 80


@contextlib.contextmanager
def _columns(width: int):
    saved = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(width)
    try:
        yield
    finally:
        if saved is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = saved


def help_text(verb: str | None) -> str:
    """What ``bcast VERB --help`` (``bcast --help`` for None) prints at :data:`HELP_COLUMNS` columns."""
    from bcast.cli import build_parser

    with _columns(HELP_COLUMNS):
        parser = build_parser([verb] if verb else [])
        if verb is None:
            return parser.format_help()
        return parser._subparsers._group_actions[0].choices[verb].format_help()


def verbs() -> list[tuple[str, str]]:
    """(NAME, HELP) of every registered subcommand, in ``bcast --help``'s order."""
    from bcast.cli import SUBCOMMAND_MODULES

    return [(module.NAME, module.HELP) for module in map(importlib.import_module, SUBCOMMAND_MODULES)]


def _section(directive, title: str, label: str) -> nodes.section:
    section = nodes.section(ids=[label], names=[label])
    section += nodes.title(text=title)
    directive.state.document.note_explicit_target(section)
    return section


def _paragraph(*parts) -> nodes.paragraph:
    paragraph = nodes.paragraph()
    for part in parts:
        paragraph += nodes.Text(part) if isinstance(part, str) else part
    return paragraph


def _ref(label: str, text: str):
    """A cross-reference to a label; an unresolved one is a warning (an error with -W)."""
    ref = addnodes.pending_xref("", refdomain="std", reftype="ref", reftarget=label, refexplicit=True,
                                refwarn=True)
    ref += nodes.inline(text=text)
    return ref


class CliReference(SphinxDirective):
    """Every verb's ``--help``, one section each (label ``cli-VERB``)."""

    def run(self):
        top = _section(self, "bcast", "cli-bcast")
        top += nodes.literal_block(text=help_text(None).rstrip("\n"), language="text")
        out = [top]
        for name, summary in verbs():
            section = _section(self, f"bcast {name}", f"cli-{name}")
            section += _paragraph(summary[:1].upper() + summary[1:] + ("" if summary.endswith(".") else "."))
            section += nodes.literal_block(text=help_text(name).rstrip("\n"), language="text")
            out.append(section)
        return out


def public_names():
    """[(qualified name, object)] of ``bcast.__all__`` (less ``__version__``) and ``bcast.testing.__all__``."""
    import bcast
    import bcast.testing

    names = [(f"bcast.{name}", getattr(bcast, name)) for name in bcast.__all__ if name != "__version__"]
    names += [(f"bcast.testing.{name}", getattr(bcast.testing, name)) for name in bcast.testing.__all__]
    return names


def _kind(obj) -> str:
    return "class" if inspect.isclass(obj) else "function" if callable(obj) else "data"


class ApiReference(SphinxDirective):
    """autodoc entries for :func:`public_names`, grouped by kind, in ``__all__``'s order."""

    option_spec = {"module": str}

    def run(self):
        prefix = self.options.get("module", "bcast") + "."
        chosen = [(name, obj) for name, obj in public_names() if name.rpartition(".")[0] + "." == prefix]
        lines = []
        for kind, heading in (("function", "Functions"), ("class", "Classes"), ("data", "Constants")):
            members = [name for name, obj in chosen if _kind(obj) == kind]
            if not members:
                continue
            lines += [heading, "-" * len(heading), ""]
            for name in members:
                lines.append(f".. auto{kind}:: {name}")
                if kind == "class":
                    lines += ["   :members:", "   :inherited-members: BaseException, tuple, dict"]
                    fields = getattr(dict(chosen)[name], "_fields", ())
                    if fields:  # a NamedTuple's fields are its Parameters, not "Alias for field number i"
                        lines.append(f"   :exclude-members: {', '.join(fields)}")
                lines.append("")
        node = nodes.section()
        node.document = self.state.document
        nested_parse_with_titles(self.state, StringList(lines, source="bcast-api"), node)
        return node.children


class Conditions(SphinxDirective):
    """C1-C5 from their specs: the paper's words, bcast's reading and the reading's section."""

    def run(self):
        from bcast.theory.conditions import CONDITIONS

        out = []
        for name, spec in CONDITIONS.items():
            section = _section(self, f"{name}: {spec.title}", f"condition-{name.lower()}")
            section += _paragraph(nodes.strong(text="As printed: "), spec.paper)
            if spec.reading is None:
                section += _paragraph(nodes.strong(text="As read: "), "as printed.")
            else:
                section += _paragraph(nodes.strong(text="As read "), "(", _ref(spec.reading_name, spec.reading_name),
                                      "): ", spec.reading)
            if spec.meaning:
                section += _paragraph(nodes.strong(text=f"What '{name} holds' promises: "), spec.meaning)
            if not spec.decidable:
                section += _paragraph("No check decides it: ", nodes.literal(text="--require all-decidable"),
                                      " leaves it out.")
            out.append(section)
        return out


def kernel_size() -> tuple[int, int]:
    """(modules, lines) of the trusted kernel, bcast/kernel/, docstrings included."""
    files = sorted((ROOT / "bcast" / "kernel").glob("*.py"))
    return len(files), sum(len(path.read_text().splitlines()) for path in files)


class KernelRules(SphinxDirective):
    """The kernel's registered rules: name, condition, how it decides, the module that argues it."""

    def run(self):
        import bcast.kernel.verify  # noqa: F401  (imports every rule module, filling RULES)
        from bcast.kernel.core import RULES

        modules, lines = kernel_size()
        out = [_paragraph(f"The kernel is {modules} modules, {lines:,} lines with their docstrings; it knows "
                          f"{len(RULES)} rules:")]
        listing = nodes.bullet_list()
        for rule in sorted(RULES.values(), key=lambda r: (r.condition, r.name)):
            item = nodes.list_item()
            item += _paragraph(nodes.literal(text=rule.name), f" ({rule.condition}, ",
                               nodes.literal(text=rule.check.__module__), "): ", rule.title or "(no title)")
            listing += item
        out.append(listing)
        return out


def figure_scraper(block, block_vars, gallery_conf):
    """sphinx-gallery scraper: the matplotlib Figures in the example's globals not shown yet.

    bcast's figures (``SimulationResult.plot``, ``SweepResult.plot``, ...) live on their own Agg canvas,
    outside pyplot, so the default scraper does not see them.
    """
    from matplotlib.figure import Figure
    from sphinx_gallery.scrapers import figure_rst

    example = block_vars["example_globals"]
    shown = example.setdefault("__bcast_shown_figures__", set())  # per example, across its blocks
    paths = []
    for value in list(example.values()):
        candidates = value.values() if isinstance(value, dict) else [value]
        for figure in candidates:
            if isinstance(figure, Figure) and id(figure) not in shown:
                shown.add(id(figure))
                path = next(block_vars["image_path_iterator"])
                figure.savefig(path)
                paths.append(path)
    return figure_rst(paths, gallery_conf["src_dir"]) if paths else ""


def _get_sg_image_scraper():
    """What sphinx-gallery calls for the scraper named "bcast_docs" (a name keeps the config picklable)."""
    return figure_scraper


def setup(app):
    app.add_directive("bcast-cli", CliReference)
    app.add_directive("bcast-api", ApiReference)
    app.add_directive("bcast-conditions", Conditions)
    app.add_directive("bcast-kernel-rules", KernelRules)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
