"""How the reproduction's report writes numbers: formats shared by its sections.

Every sentence of the report that compares with the paper is derived from the
numbers (:mod:`bcast.paper_repro.report`, :mod:`bcast.paper_repro.report_table3`);
these are the words and formats they share.
"""
from __future__ import annotations

from bcast.sim.controllers import CONTROLLERS as CONTROLLER_SPECS

#: The controllers' labels, from their specs.
NAMES = {name: spec.label for name, spec in CONTROLLER_SPECS.items()}


def fmt(value, digits=1):
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if abs(value) >= 1e5 or (value != 0 and abs(value) < 1e-3):
        return f"{value:.3g}"
    return f"{value:.{digits}f}"


def fmt_share(value):
    """A fraction of steps as a percentage: 0.983 -> '98.3%'; more digits where one would round a
    share strictly between 0 and 1 to 0% or 100% (0.9995 -> '99.95%'), then '<0.001%' / '>99.999%'."""
    if value is None:
        return "n/a"
    for digits in (1, 2, 3):
        text = f"{100 * value:.{digits}f}"
        if not (0 < value < 1) or 0 < float(text) < 100:
            return f"{text}%"
    return "<0.001%" if value < 0.5 else ">99.999%"


def fmt_interval(interval, digits=1):
    if interval is None:
        return "n/a"
    return f"[{fmt(interval[0], digits)}, {fmt(interval[1], digits)}]"


def fmt_percent_interval(interval, digits=1):
    """[-0.1288, -0.1238] -> '[-12.9%, -12.4%]'."""
    if not interval or interval[0] is None or interval[1] is None:
        return "n/a"
    return f"[{100 * interval[0]:.{digits}f}%, {100 * interval[1]:.{digits}f}%]"


def fmt_p(test) -> str:
    """A p-value from a test dict with ``p_value`` and ``log10_p_value``: '0.012', '3e-12', '10^-300.7'."""
    if test is None:
        return "n/a"
    p, log10_p = test.get("p_value"), test.get("log10_p_value")
    if p is not None and p > 1e-300:
        return f"{p:.2g}"
    if log10_p is None:
        return "0 (below the float range)"
    return f"10^{log10_p:.1f}"


def yes_no(flag):
    return {True: "inside", False: "**outside**", None: "n/a"}[flag]


def gains_text(values: dict) -> str:
    return ", ".join(f"{key}={values[key]:g}" for key in ("a0", "av", "ap", "c0", "cp"))


def faster(value):
    if value is None:
        return "n/a"
    return f"{100 * value:.1f}% faster" if value >= 0 else f"{-100 * value:.1f}% slower"


def faster_ci(interval):
    """A CI of 1 - mean ratio in the words of :func:`faster`: 'from 16.3% slower to 8.6% slower'."""
    if not interval or interval[0] is None or interval[1] is None:
        return "n/a"
    return f"from {faster(interval[0])} to {faster(interval[1])}"


def span(values, digits=2, write=None):
    """'lo-hi' of the values (one value when they are equal), each by ``write`` (default fmt(v, digits))."""
    write = write or (lambda v: fmt(v, digits))
    values = [v for v in values if v is not None]
    if not values:
        return "n/a"
    lo, hi = min(values), max(values)
    return write(lo) if lo == hi else f"{write(lo)}-{write(hi)}"


__all__ = ["NAMES", "faster", "faster_ci", "fmt", "fmt_interval", "fmt_p", "fmt_percent_interval", "fmt_share",
           "gains_text", "span", "yes_no"]
