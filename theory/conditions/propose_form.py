"""Proposals for ``c3.profile``: the whole J read as g(Q), Q a positive definite quadratic form.

A searcher (:data:`.certify_c3.C3_PROPOSERS`): Q is completed into squares from the lowest-degree
polynomial part (:func:`.propose_c1.quadratic_candidate`); the kernel's own reading
(:func:`bcast.kernel.rules_c3_profile.form_minimum`) gives g and Q's range [Q_min, oo).  The
increasing case needs no more data; otherwise t1 is the least of g over a grid of rationals above
Q_min (floats choose, the kernel decides).
"""
from __future__ import annotations

from fractions import Fraction

from flint import fmpq

from bcast.kernel import Rejected
from bcast.kernel.evaluate import at_point
from bcast.kernel.reals import NotCertain, precision
from bcast.kernel.rules_c3_profile import form_minimum
from bcast.theory.conditions.propose_c1 import _parts, quadratic_candidate

__all__ = ["propose_form"]

#: Steps of the grid above Q_min (relative to max(1, |Q_min|)), and its points.
_STEPS, _POINTS = (1 / 64, 1 / 8, 1), 200


def _value(g, t) -> float:
    try:
        value = at_point(g, {"s": t})
        return float(Fraction(int(value.p), int(value.q))) if isinstance(value, fmpq) else float(value.mid())
    except (NotCertain, ArithmeticError, ValueError):
        return float("inf")


def propose_form(s, task, verdict) -> None:
    ctx = s.ctx
    if s.verdict is not None or s.base["task"].get("box") is not None or len(ctx.names) > 40:
        return
    ring, parts = _parts(ctx.tree.root, list(ctx.names))
    data = quadratic_candidate(parts, list(ctx.names), ring) if parts else None
    if data is None:
        return
    try:
        with precision():
            g, _, _, q_min = form_minimum(ctx, data)
    except (Rejected, NotCertain, ArithmeticError, ValueError):
        return
    aim = ("asymptotically_stable", "minimiser_global", "each_minimiser_stable")
    if s.prove("c3.profile", data, aim=aim) or len(ctx.names) < 2:
        return
    with precision():
        for step in _STEPS:
            width = fmpq(*Fraction(step).as_integer_ratio()) * max(fmpq(1), abs(q_min))
            grid = [q_min + width * k for k in range(1, _POINTS)]
            best = min(grid, key=lambda t: _value(g, t))
            if _value(g, best) < _value(g, q_min) and s.prove("c3.profile", {**data, "t1": str(best)}, aim=aim):
                return
