"""Results shown to a reader: the one HTML table that every ``_repr_html_`` renders, and the one way a
long text (a task's written J, a verdict's detail) is shortened for text output and figures
(foundation layer).

Jupyter calls ``_repr_html_()`` on the last value of a cell; bcast's results
(:class:`~bcast.api.reports.ConditionReport`, :class:`~bcast.sim.result.SimulationResult`,
:class:`~bcast.sim.compare.ComparisonResult`) return :func:`html_table` of their own rows, so they
look alike and every cell is escaped once, here.
"""
from __future__ import annotations

import html

__all__ = ["LABEL_TEXT", "html_table", "short_label", "shortened"]

#: Characters of a task's text that a text summary shows (the JSON keeps it whole).
LABEL_TEXT = 120


def shortened(text, width: int) -> str:
    """``text`` on one line (each run of white space one space), cut to at most ``width`` characters
    ending in ``...`` when longer."""
    text = " ".join(str(text).split())
    return text if len(text) <= width else text[: max(width - 3, 1)].rstrip() + "..."


def short_label(label, width: int = LABEL_TEXT) -> str:
    """A task's label (:attr:`bcast.theory.tasks.base.Task.label`: J as written) as every text summary,
    repr and figure title shows it: :func:`shortened`, and when cut, how long the whole text is
    (``sum(i, ...) + ... (11,234 characters)``); the JSON outputs keep it whole."""
    text = " ".join(str(label).split())
    if len(text) <= width:
        return text
    tail = f" ({len(text):,} characters)"
    return shortened(text, max(width - len(tail), 4)) + tail


def html_table(header, rows, caption: str | None = None) -> str:
    """An HTML ``<table>`` of ``header`` (a sequence of column titles) and ``rows`` (sequences of cells, any
    values: each is ``str()``-ed and escaped), with an optional ``caption``."""
    out = ["<table>"]
    if caption:
        out.append(f"<caption>{html.escape(str(caption))}</caption>")
    out.append("<thead><tr>" + "".join(f"<th>{html.escape(str(cell))}</th>" for cell in header) + "</tr></thead>")
    out.append("<tbody>")
    for row in rows:
        out.append("<tr>" + "".join(f"<td style=\"text-align:left\">{html.escape(str(cell))}</td>" for cell in row)
                   + "</tr>")
    out.append("</tbody></table>")
    return "".join(out)
