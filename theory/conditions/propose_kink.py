"""Proposals for a J that is not twice differentiable (the kernel decides): ``c3.convex-c1`` and
``c3.kink-minimiser`` (:mod:`bcast.kernel.rules_c3_kink`).

A searcher (:data:`.certify_c3.C3_PROPOSERS`).  ``c3.convex-c1``: each written term as a quadratic
polynomial, a positive part c max(u, 0)^k, or a convex profile (:func:`.propose_c1.affine_candidate`,
:func:`.propose_c1.quadratic_candidate`).  ``c3.kink-minimiser``: the search's best points written
as short rationals, the coordinate directions, and the terms' plain lower bounds.
"""
from __future__ import annotations

from fractions import Fraction

from bcast.kernel import algebra
from bcast.kernel.rules_c1 import canonical
from bcast.kernel.rules_c3_kink import positive_part
from bcast.theory.conditions.propose_c1 import _parts, affine_candidate, quadratic_candidate

__all__ = ["propose_convex_c1", "propose_kink_minimiser"]


def _method(node, ctx):
    local = sorted(node.variables(), key=ctx.order.__getitem__)
    try:
        if algebra.polynomial(node, algebra.context(local)).total_degree() <= 2:
            return {"method": "polynomial"}
    except algebra.NotPolynomial:
        pass
    if positive_part(node) is not None:
        return {"method": "positive-part"}
    names = canonical(node, ctx.order)[1]
    ring, parts = _parts(node, names)
    for candidate in (affine_candidate, quadratic_candidate):
        data = candidate(parts, names, ring) if parts else None
        if data is not None:
            return data
    return None


def propose_convex_c1(s, task, verdict) -> None:
    """``c3.convex-c1`` when every written term has a convex method."""
    ctx = s.ctx
    if s.verdict is not None or s.base["task"].get("box") is not None:
        return
    methods = []
    for _, node in algebra.terms(ctx.tree.root):
        method = {"method": "polynomial"} if not node.variables() else _method(node, ctx)
        if method is None:
            return
        methods.append(method)
    if any(m["method"] == "positive-part" for m in methods):  # otherwise c3.global-convex serves, with a box
        s.prove("c3.convex-c1", {"methods": methods}, aim=("asymptotically_stable", "minimiser_global"))


def propose_kink_minimiser(s, task, verdict) -> None:
    """``c3.kink-minimiser`` at a low point of the search where J has a kink."""
    from bcast.theory.conditions.propose_c3 import _candidates, _plain_lows

    ctx = s.ctx
    if s.verdict is not None or s.base["task"].get("box") is not None:
        return
    pairs = algebra.terms(ctx.tree.root)
    if any(low is None for low in _plain_lows(ctx, pairs)):
        return
    m = len(ctx.names)
    for point in _candidates(task, verdict)[:2]:
        for limit in (1, 100, 10**4):
            z = [str(Fraction(float(v)).limit_denominator(limit)) for v in point]
            for k in range(min(m, 8)):
                direction = ["1" if j == k else "0" for j in range(m)]
                if s.prove("c3.kink-minimiser", {"z": z, "direction": direction},
                           aim=("minimiser_differentiable",)):
                    return
