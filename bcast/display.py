"""Results shown in a notebook: the one HTML table that every ``_repr_html_`` renders (foundation layer).

Jupyter calls ``_repr_html_()`` on the last value of a cell; bcast's results
(:class:`~bcast.api.reports.ConditionReport`, :class:`~bcast.sim.result.SimulationResult`,
:class:`~bcast.sim.compare.ComparisonResult`) return :func:`html_table` of their own rows, so they
look alike and every cell is escaped once, here.
"""
from __future__ import annotations

import html

__all__ = ["html_table"]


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
