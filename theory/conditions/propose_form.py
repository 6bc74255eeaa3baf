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


def _polynomial_of_form(parts, names, ring):
    """For a polynomial part P = h(Q) of degree 2k (k a power of 2), Q's data: its quadratic part the k-th root of
    P's top homogeneous part (exact square roots), its linear part P_(2k-1) / (k Q_2^(k-1)), then squares
    completed (:func:`.propose_c1.complete_squares`); or None."""
    from bcast.theory.conditions.propose_c1 import complete_squares, text

    moving = [p for p in parts if p.total_degree() >= 4]
    if not moving:
        return None
    P = max(moving, key=lambda p: p.total_degree())
    d = P.total_degree()
    k = d // 2
    if d % 2 or k & (k - 1):
        return None
    gens = ring.gens()
    homogeneous = {}
    for monomial, c in P.to_dict().items():
        term = ring.constant(c)
        for g, e in zip(gens, monomial):
            term = term * g ** e
        homogeneous[sum(monomial)] = homogeneous.get(sum(monomial), ring.constant(0)) + term
    top = homogeneous[d]
    for sign in (1, -1):
        root, power = sign * top, k
        try:
            while power > 1:
                root, power = root.sqrt(), power // 2
        except Exception:  # noqa: BLE001 - not a perfect square: no form of this kind
            continue
        if root.total_degree() != 2:
            continue
        linear = homogeneous.get(d - 1, ring.constant(0))
        denominator = k * root ** (k - 1) * sign
        quotient, remainder = divmod(linear, denominator) if linear != 0 else (ring.constant(0), ring.constant(0))
        if remainder != 0:
            continue
        Q = root + quotient
        found = complete_squares(Q - Q(*([fmpq(0)] * len(names))), names, ring)
        if found is not None:
            q0, forms = found
            return {"method": "quadratic", "q0": text(q0 + Q(*([fmpq(0)] * len(names)))), "forms": forms}
    return None


def propose_form(s, task, verdict) -> None:
    ctx = s.ctx
    if s.verdict is not None or s.base["task"].get("box") is not None or len(ctx.names) > 40:
        return
    ring, parts = _parts(ctx.tree.root, list(ctx.names))
    data = quadratic_candidate(parts, list(ctx.names), ring) if parts else None
    if data is None and parts:
        data = _polynomial_of_form(parts, list(ctx.names), ring)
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
