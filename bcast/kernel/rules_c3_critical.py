"""C3 by all the critical points in a region that holds J's sublevel set: every one boxed and classified.

Part of the trusted kernel, for small dimensions (up to 6 coordinates).  ``c3.critical-points``:

- **Region.**  z is a rational point with J(z) <= ``level`` (so min J <= level, if attained), and
  {J <= level} lies in the cube B = [-R, R]^m.  ``region`` ``{"kind": "coercive", "R", "faces"}``:
  J is a polynomial as written of degree d with leading homogeneous part P_d.  Each face of the
  unit cube {|u|_oo = 1} is cut into ``faces``^(m-1) boxes; the interval values there give
  c <= min P_d on the cube's surface, and M = sum of |coefficients| of the lower degrees bounds
  sum_{j<d} |P_j(u)| there (|u^a| <= 1).  With c > 0, for x = r u, r = |x|_oo >= R >= 1:
  J(x) >= c r^d - M r^(d-1) = r^(d-1) (c r - M) >= R^(d-1) (c R - M) > level.
- **Critical points.**  ``boxes``: Krawczyk boxes (:func:`.rules_krawczyk.one_zero`: exactly one
  critical point in each), each a **minimum** (interval Hessian positive definite on it) or, with a
  rational ``direction`` v and v^T H v < 0 for every Hessian of the box, a **saddle or maximum**
  (not a local minimum).  Every leaf of a bisection ``tree`` of B has J > level on it, a gradient
  component whose enclosure excludes 0 (no critical point; the jets prove J C^1 there; natural or
  mean value forms, :mod:`.leaf_tests`), or lies in a box.
- **Conclusion.**  {J <= level} is compact and holds z, so J attains its minimum, at a critical
  point in B, so in a box, and a minimum box; U = the least upper end of J over the minimum boxes
  bounds min J, so every global minimiser lies in a minimum box whose J reaches down to U, where
  the Hessian is positive definite: each is nondegenerate, asymptotically stable.
"""
from __future__ import annotations

from itertools import product

from flint import arb, fmpq

from bcast.kernel.algebra import NotPolynomial, context, polynomial
from bcast.kernel.core import Conclusion, Rejected, number, rule
from bcast.kernel.evaluate import at_point, jets
from bcast.kernel.leaf_tests import excluded
from bcast.kernel.reals import Iv, NotCertain
from bcast.kernel.rules_c1 import _leaves
from bcast.kernel.rules_krawczyk import box_text, hessian_matrix, hessian_positive_definite, one_zero

__all__ = ["coercive_radius", "MAX_DIMENSION"]

#: Coordinates this rule reads, face cuts per side, leaves of the tree.
MAX_DIMENSION, MAX_FACE_CUTS, MAX_LEAVES = 6, 64, 20_000


def _homogeneous(p, names):
    """{degree: polynomial} of p's homogeneous parts."""
    ring = p.context()
    parts: dict = {}
    gens = ring.gens()
    for monomial, c in p.to_dict().items():
        term = ring.constant(c)
        for g, e in zip(gens, monomial):
            term = term * g ** e
        parts[sum(monomial)] = parts.get(sum(monomial), ring.constant(0)) + term
    return parts


def coercive_radius(ctx, region, level) -> fmpq:
    """R with J > level outside [-R, R]^m for a coercive polynomial J (see the module docstring)."""
    names = list(ctx.names)
    ring = context(names)
    try:
        p = polynomial(ctx.tree.root, ring)
    except NotPolynomial as reason:
        raise Rejected(f"the coercive region needs a polynomial J: {reason}") from None
    parts = _homogeneous(p, names)
    d = max(parts)
    cuts = region.get("faces")
    if not (isinstance(cuts, int) and 1 <= cuts <= MAX_FACE_CUTS):
        raise Rejected("faces must be an integer 1..64")
    R = number(region.get("R"))
    if not R >= 1:
        raise Rejected("R must be >= 1")
    lead = parts[d]
    step = fmpq(2, cuts)
    pieces = [Iv.of(-1 + step * k, -1 + step * (k + 1)) for k in range(cuts)]
    low = None
    for k in range(len(names)):
        for side in (-1, 1):
            for rest in product(pieces, repeat=len(names) - 1):
                ctx.tick()
                box = list(rest[:k]) + [Iv.point(fmpq(side))] + list(rest[k:])
                value = _poly_range(lead, box)
                low = value.lo if low is None or value.lo < low else low
    if not low > 0:
        raise Rejected("the leading form is not shown positive on the unit cube's surface")
    M = sum((abs(c) for j, part in parts.items() if j < d for c in part.to_dict().values()), fmpq(0))
    c = arb(low)
    if not (c * arb(R) - arb(M) > 0 and arb(R) ** (d - 1) * (c * arb(R) - arb(M)) > arb(level)):
        raise Rejected("J > level outside [-R, R]^m is not shown")
    return R


def _poly_range(p, box) -> Iv:
    total = Iv.point(fmpq(0))
    for monomial, c in p.to_dict().items():
        term = Iv.point(c)
        for iv, e in zip(box, monomial):
            for _ in range(e):
                term = term * iv
        total = total + term
    return total


def _classified(ctx, data):
    """[(box, kind, x_star text)] for the certificate's boxes (kind "min" or "not-min")."""
    out = []
    for entry in data:
        ctx.tick()
        if not isinstance(entry, dict):
            raise Rejected("a box is {centre, radius, Y[, direction]}")
        box = one_zero(ctx, entry)
        if "direction" in entry:
            v = ctx.point(entry["direction"], "direction")
            G = hessian_matrix(ctx, box)
            names = list(ctx.names)
            quad = arb(0)
            for i, a in enumerate(names):
                for j, b in enumerate(names):
                    quad += arb(v[a]) * G[i, j] * arb(v[b])
            if not quad < 0:
                raise Rejected("v^T H v < 0 is not shown on a box")
            out.append((box, "not-min", ""))
        else:
            hessian_positive_definite(ctx, box)
            out.append((box, "min", box_text(ctx, entry)))
    return out


def _inside(leaf, box) -> bool:
    return all(box[n].contains(leaf[n]) for n in box)


@rule("c3.critical-points", "C3", "every critical point in a region holding the sublevel set boxed and classified")
def c3_critical_points(data, ctx):
    names = list(ctx.names)
    if len(names) > MAX_DIMENSION or ctx.task.get("box") is not None:
        raise Rejected(f"c3.critical-points reads up to {MAX_DIMENSION} coordinates, on R^{{nN}}")
    level = number(data.get("level"))
    z = ctx.point(data.get("z"), "z")
    if not Iv.point(at_point(ctx.tree.root, z)).hi <= level:
        raise Rejected("J(z) > level")
    region = data.get("region") or {}
    if region.get("kind") != "coercive":
        raise Rejected("the region must be 'coercive'")
    R = coercive_radius(ctx, region, level)
    boxes = _classified(ctx, data.get("boxes") or [])
    cube = {n: Iv.of(-R, R) for n in names}
    root = ctx.tree.root
    for leaf in _leaves(data.get("tree"), cube, names, ctx, MAX_LEAVES):
        if any(_inside(leaf, box) for box, _, _ in boxes):
            continue
        try:
            if excluded(root, leaf, Iv.point(level)):
                continue
        except NotCertain as doubt:
            raise Rejected(f"a leaf is not enclosed: {doubt}") from None
        raise Rejected("a leaf has neither J > level, nor a gradient component without 0, nor lies in a box")
    minima = []
    for box, kind, text in boxes:
        if kind == "min":
            try:
                minima.append((jets(root, box, 0).value, text))
            except NotCertain as doubt:
                raise Rejected(f"J is not enclosed on a box: {doubt}") from None
    if not minima:
        raise Rejected("no minimum box")
    upper = min(value.hi for value, _ in minima)
    candidates = [text for value, text in minima if value.lo <= upper]
    if len(candidates) == 1:
        x_star = f"(the critical point {candidates[0]})"
        return [Conclusion("asymptotically_stable", "holds", {"x_star": x_star, "where": x_star}),
                Conclusion("minimiser_global", "holds", {"x_star": x_star, "where": "", "unique": "yes"})]
    x_star = f"(a global minimiser; every one is the critical point of one of {len(candidates)} boxes, a nondegenerate " \
             "minimum)"
    return [Conclusion("asymptotically_stable", "holds", {"x_star": x_star, "where": x_star}),
            Conclusion("minimiser_global", "holds", {"x_star": x_star, "where": "", "unique": "no"}),
            Conclusion("each_minimiser_stable", "holds", {"where": "(each has a positive definite Hessian)"})]
