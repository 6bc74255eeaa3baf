"""Proposals that complete a C3 whose x* is proven global but not the only one (the kernel decides).

A searcher (:data:`.certify_c3.C3_PROPOSERS`): after ``c3.global-nonnegative`` (J >= J(z) with z
in a Krawczyk box: x* global, perhaps one of several), ``c3.each-nondegenerate`` needs a cover of
R^{nN} whose leaves have J > J(z) or a positive definite interval Hessian.  The cover is found by
bisection with the kernel's own leaf tests: an unbounded side is cut at x*'s coordinate, then a
half-line beyond its end, a bounded side at its dyadic midpoint.  Small dimensions only.
"""
from __future__ import annotations

import time
from fractions import Fraction

from flint import fmpq

from bcast.kernel import Rejected
from bcast.kernel.evaluate import jets
from bcast.kernel.reals import Iv, NotCertain, precision, to_fmpq
from bcast.kernel.rules_c3_each import upper_level
from bcast.kernel.rules_krawczyk import hessian_positive_definite

__all__ = ["propose_each", "each_cover", "MAX_DIMENSION", "SECONDS"]

#: Coordinates a cover is looked for in; leaves and seconds it may take.
MAX_DIMENSION, MAX_LEAVES, SECONDS = 4, 1500, 15.0


def _leaf_ok(ctx, box, level) -> bool:
    try:
        with precision():
            if jets(ctx.tree.root, box, 0).value.lo > level:
                return True
            hessian_positive_definite(ctx, box)
            return True
    except (Rejected, NotCertain, ArithmeticError, ValueError):
        return False


def _cut(iv, centre: fmpq) -> fmpq | None:
    lo, hi = iv.lo, iv.hi
    if isinstance(lo, float) and isinstance(hi, float):
        return centre
    if isinstance(hi, float):
        a = to_fmpq(lo)
        return a + max(fmpq(1), abs(a))
    if isinstance(lo, float):
        b = to_fmpq(hi)
        return b - max(fmpq(1), abs(b))
    a, b = to_fmpq(lo), to_fmpq(hi)
    return (a + b) / 2 if a < b else None


def _rank(iv) -> int:
    return isinstance(iv.lo, float) + isinstance(iv.hi, float)


def _width(iv) -> float:
    if isinstance(iv.lo, float) or isinstance(iv.hi, float):
        return float("inf")
    return float(iv.hi.mid()) - float(iv.lo.mid())


def each_cover(ctx, level, centre: dict, deadline, box=None, depth=0, budget=None):
    """A bisection tree of R^m (or ``box``) the kernel's each-nondegenerate leaves accept, or False."""
    names = list(ctx.names)
    box = box or {n: Iv.whole() for n in names}
    budget = budget if budget is not None else [MAX_LEAVES]
    if _leaf_ok(ctx, box, level):
        budget[0] -= 1
        return None if budget[0] >= 0 else False
    if depth >= 48 or budget[0] <= 0 or time.monotonic() > deadline:
        return False
    m = len(names)  # the widest side (R before half-lines before bounded ones), ties in turn by depth
    k = max(range(m), key=lambda j: (_rank(box[names[j]]), _width(box[names[j]]), -((j - depth) % m)))
    mid = _cut(box[names[k]], centre[names[k]])
    if mid is None:
        return False
    point = Iv.point(mid)
    parts = []
    for half in (Iv(box[names[k]].lo, point.hi), Iv(point.lo, box[names[k]].hi)):
        tree = each_cover(ctx, level, centre, deadline, {**box, names[k]: half}, depth + 1, budget)
        if tree is False:
            return False
        parts.append(tree)
    return [k, str(Fraction(int(mid.p), int(mid.q))), *parts]


def propose_each(s, task, verdict) -> None:
    """``c3.each-nondegenerate`` after a ``c3.global-nonnegative`` proof (see the module docstring)."""
    ctx = s.ctx
    if s.verdict is not None or len(ctx.names) > MAX_DIMENSION:
        return
    proof = next((p for p in s.proofs if p["rule"] == "c3.global-nonnegative"), None)
    if proof is None:
        return
    data = {key: proof["data"][key] for key in ("z", "z_pi") if key in proof["data"]}
    try:
        with precision():
            level = upper_level(ctx, data)
    except (Rejected, NotCertain, ArithmeticError, ValueError):
        return
    centre = {n: fmpq(*Fraction(v).limit_denominator(2**20).as_integer_ratio())
              for n, v in zip(ctx.names, proof["data"]["centre"])}
    tree = each_cover(ctx, level, centre, time.monotonic() + SECONDS)
    if tree is not False:
        s.prove("c3.each-nondegenerate", {**data, "tree": tree}, aim=("each_minimiser_stable",))
