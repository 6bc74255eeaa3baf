"""What the command line's renderers read besides a result: pure formatting, computing nothing.

"Rendering" in bcast means turning a result the facade returned into text, JSON or
a figure file.  The renderers of :mod:`bcast.cli` read the result objects (their
``to_dict()``, ``rows()``, ``config``) and, for wording, these helpers; they import
nothing else below :mod:`bcast.api` (``tests/test_layers.py``).
"""
from __future__ import annotations

from bcast.display import short_label

__all__ = ["bench_table", "controller", "decimal_text", "short_label", "stats_methods", "table2_counts"]


def decimal_text(value) -> str:
    """An exact Fraction as its decimal text when it terminates (``0.65``), else ``n/d``."""
    from bcast.theory.gains import decimal_text as text

    return text(value)


def stats_methods() -> dict:
    """The names of the interval methods of the sweep statistics (``bcast.sim.stats.METHODS``)."""
    from bcast.sim.stats import METHODS

    return dict(METHODS)


def controller(name: str):
    """The spec of the controller ``name`` (its keywords, whether it limits the step, its note)."""
    from bcast.sim.controllers import CONTROLLERS

    return CONTROLLERS[name]


def table2_counts(table2) -> dict:
    """Table 2's cells and how many agree with the paper, by the cost curve and by the role assignment."""
    from bcast.paper_repro.report import table2_counts as counts

    return counts(table2)


def bench_table(results: dict) -> str:
    """The text table ``bcast bench`` prints for :func:`bcast.api.bench`'s results."""
    from bcast.sim.bench import format_table

    return format_table(results)
