"""C3's uniqueness from lower bounds: every global minimiser puts every term at its lower bound, inside the box.

Part of the trusted kernel.  ``c3.global-unique`` takes the data of ``c3.global-nonnegative`` (a
Krawczyk box X, a point z of X, a lower-bound method per written term: ``covers``), and
``c3.templates-unique`` that of ``c3.templates-nonnegative`` (the strongly convex box X of
``c3.templates-region``, z, a method per template).  Each first repeats its rule's test: J is the
written sum of terms s_k T_k (per template: every instance of every template, with its weight's sign),
s_k T_k >= l_k on R^{nN} (:func:`.rules_global.term_pieces`: the leaves of a bisection tree, or a
profile's sweep), and J(z) <= L, the outward sum of the l_k (times each template's count).

**The argument.**  Let y be any global minimiser.  J(y) <= J(z) <= sum_k l_k <= sum_k s_k T_k(y) =
J(y), so s_k T_k(y) = l_k for every term: y lies in each term's *attaining set*
A_k = {x : s_k T_k(x) <= l_k}, and so does z (J(z) = J(y)).  The kernel encloses A_k in the term's
variables, by the pieces of a method M_k that also bounds s_k T_k below (``attaining``, one method or
null per written term: null is the term's own cover; M_k's pieces are compared with l_k, the bound the
sum used, never with M_k's own):

- a bisection tree: A_k lies in the union of the leaves whose lower end is <= l_k (on every other
  leaf s_k T_k >= its end > l_k);
- an affine profile T = g(u), u = a.x + b: u(A_k) lies in the hull [alpha, beta] of the sweep's
  regions of g whose lower end is <= l_k (g's values over the others exceed l_k), a region also
  dropped when g's own interval value over it exceeds l_k (a second enclosure of the same values);
- a quadratic profile T = g(Q), Q = q0 + sum_j w_j (L_j.x + b_j)^2, S = sum_j w_j L_j L_j^T positive
  definite (exact LDL^T): Q(A_k) lies in [alpha, beta] likewise, and Q(x) = Q(c) + (x - c)^T S (x - c)
  with S c = -sum_j w_j b_j L_j (exact) and Q(c) >= q0, so every x of A_k has
  |x_d - c_d| <= sqrt((beta - q0) (S^-1)_dd) (the largest e_d.v over v^T S v <= beta - q0).

Where s_k g is strictly monotone or strictly convex on [alpha, beta] (one jet of g over it: s_k g' or
s_k g'' excludes 0), it takes the value l_k at one point of [alpha, beta] at most, and u(z) (Q(z)) is
such a point: u(A_k) = {u(z)}, resp. Q(A_k) = {Q(z)} (beta replaced by Q(z)).  Likewise, where a tree's
attaining leaves meet the current box C (below) in a bounded hull H on which the interval Hessian of
s_k T_k is positive definite (Gershgorin: every diagonal entry's lower end exceeds its row's off-diagonal
magnitudes), s_k T_k is strictly convex on the convex H and >= l_k, so A_k meets C only at z's
coordinates.

Starting from C = R^{nN}, each term's enclosure is intersected with C in turn (a tree: the hull of its
attaining leaves' intersections with C; an affine profile: the interval equation u(x) in U solved for
each coordinate given the others' intervals; a quadratic profile: the ellipsoid's box), for passes until
nothing changes (at most :data:`MAX_PASSES`).  Every global minimiser stays in C.  C inside X is then
required: every global minimiser lies in X, where J is C^2 (the box rules' jets), so it is a critical
point of J in X, and X holds exactly one, x*.  So x* is J's only global minimiser.

Per template, each instance is a term (an instance of a translation-invariant template is its
representative h at y = x_a - p_a: its enclosure is computed once, in the local variables, and moved by
the instance's shift; z's local coordinates are the instance's).
"""
from __future__ import annotations

from flint import arb, fmpq, fmpq_mat

from bcast.kernel.algebra import ldl_pivots, terms
from bcast.kernel.core import Conclusion, Rejected, number, rule
from bcast.kernel.evaluate import jets
from bcast.kernel.profiles import _forms, affine_profile, quadratic_profile
from bcast.kernel.reals import Iv, NotCertain
from bcast.kernel.rules_c1 import canonical
from bcast.kernel.rules_global import _covers, _pi_point, _rational_point, _sum_lower, term_lower_bound, term_pieces
from bcast.kernel.rules_krawczyk import krawczyk

__all__ = ["Enclosure", "enclosure", "MAX_PASSES"]

#: Rounds of intersecting every term's enclosure with the box.
MAX_PASSES = 8


class Enclosure:
    """What a term's attaining set allows, in its variables (``names``, canonical order); see the module docstring.

    ``kind``: "none" (no bound), "leaves" (``leaves``, boxes as Iv lists; ``node`` and ``sign`` for the
    convexity test), "affine" (``a``, ``b``, ``U`` an Iv, or None for u(z)), "ellipsoid" (``c``, ``inverse``
    diagonal, ``forms``, ``q0`` and ``delta``, an Iv, or None for Q(z) - q0).
    """

    def __init__(self, kind, names, **facts):
        self.kind, self.names = kind, names
        self.__dict__.update(facts)

    def contract(self, box: list, z: list) -> list:
        """The box (an Iv per name) intersected with this enclosure; ``z`` z's coordinates (Iv)."""
        if self.kind == "leaves":
            return self._leaves(box, z)
        if self.kind == "affine":
            return self._affine(box, z)
        if self.kind == "ellipsoid":
            return self._ellipsoid(box, z)
        return box

    def _leaves(self, box, z):
        hull = None
        for leaf in self.leaves:
            met = [_meet(a, b) for a, b in zip(leaf, box)]
            if any(m is None for m in met):
                continue
            hull = met if hull is None else [a.hull(b) for a, b in zip(hull, met)]
        if hull is None:
            raise Rejected("no attaining leaf of a term meets the box: z does not reach the lower bound")
        if all(iv.bounded for iv in hull) and _strictly_convex(self.node, self.sign, dict(zip(self.names, hull))):
            return _meet_all(hull, z)
        return hull

    def _affine(self, box, z):
        U = self.U if self.U is not None else _dot(self.a, z, self.b)
        out = list(box)
        for d, a_d in enumerate(self.a):
            if a_d == 0:
                continue
            rest = U - Iv.point(self.b)
            for e, a_e in enumerate(self.a):
                if e != d and a_e != 0:
                    rest = rest - Iv.point(a_e) * out[e]
            out[d] = _meet(out[d], Iv.point(1 / a_d) * rest)
            if out[d] is None:
                raise Rejected("an affine profile's attaining slab misses the box")
        return out

    def _ellipsoid(self, box, z):
        delta = self.delta
        if delta is None:
            Q = Iv.point(self.q0)
            for L, b, w in self.forms:
                Q = Q + Iv.point(w) * _dot(L, z, b).square()
            delta = Q - Iv.point(self.q0)
        if isinstance(delta.hi, float) or delta.hi < 0:
            raise Rejected("a quadratic profile's attaining ellipsoid is not bounded")
        out = []
        for d, (box_d, c_d, inverse_d) in enumerate(zip(box, self.c, self.inverse)):
            if delta.hi == 0:  # exactly 0: the ellipsoid is its centre
                around = Iv.point(c_d)
            else:  # outward: each end's ball rounded away from c_d
                half = Iv.point((arb(delta.hi) * arb(inverse_d)).sqrt()).hi
                around = Iv(Iv.point(Iv.point(c_d).lo - half).lo, Iv.point(Iv.point(c_d).hi + half).hi)
            met = _meet(box_d, around)
            if met is None:
                raise Rejected("a quadratic profile's attaining ellipsoid misses the box")
            out.append(met)
        return out


def _meet(a: Iv, b: Iv):
    met = a.meet(b)
    return None if met.lo > met.hi else met


def _meet_all(box, z):
    out = [_meet(a, b) for a, b in zip(box, z)]
    if any(m is None for m in out):
        raise Rejected("z is not in a term's attaining hull")
    return out


def _dot(a, z, b) -> Iv:
    total = Iv.point(b)
    for a_d, z_d in zip(a, z):
        if a_d != 0:
            total = total + Iv.point(a_d) * z_d
    return total


def _strictly_convex(node, sign, box: dict) -> bool:
    """s T strictly convex on the box: its interval Hessian is diagonally dominant with positive diagonal."""
    try:
        hess = jets(node, box, 2).hess
    except NotCertain:
        return False
    names = list(box)
    for a in names:
        diagonal = hess.get((a, a))
        if diagonal is None:
            return False
        low = (diagonal if sign > 0 else -diagonal).lo
        if isinstance(low, float):
            return False
        off = arb(0)
        for b in names:
            if b != a:
                entry = hess.get((a, b) if a <= b else (b, a))
                if entry is not None:
                    m = entry.magnitude()
                    if isinstance(m, float):
                        return False
                    off += m
        if not low > off:
            return False
    return True


def _region_interval(region) -> Iv:
    what = region.what
    if what[0] == "tail":
        _, T, side = what
        return Iv.of(T, None) if side > 0 else Iv.of(None, -T)
    return Iv.of(what[0], what[1])


def _strict_profile(g, sign, t: Iv) -> bool:
    """s g strictly monotone or strictly convex on the bounded interval t (one jet of g over it)."""
    if not t.bounded:
        return False
    try:
        jet = jets(g, {"s": t}, 2)
    except NotCertain:
        return False
    slope, curvature = jet.grad.get("s", Iv.point(fmpq(0))), jet.hess.get(("s", "s"), Iv.point(fmpq(0)))
    if sign < 0:
        curvature = -curvature
    return slope.excludes_zero() or curvature.positive()


def _hull(g, sign, regions, threshold) -> Iv:
    """The hull of the regions of g's sweep where s g may be <= threshold: a region is dropped when g's own
    enclosure over it (order-0 jets, a second bound of the same values) exceeds the threshold."""
    t = None
    for region in regions:
        interval = _region_interval(region)
        try:
            value = jets(g, {"s": interval}, 0).value
            end = value.lo if sign > 0 else (-value).lo
            if not isinstance(end, float) and end > threshold:
                continue
        except NotCertain:
            pass
        t = interval if t is None else t.hull(interval)
    if t is None:
        raise Rejected("a term exceeds its lower bound everywhere: z does not reach it")
    return t


def enclosure(ctx, sign, node, method, threshold) -> Enclosure:
    """The enclosure of {s T <= threshold} (see the module docstring), by the pieces of ``method``'s bound."""
    _, names = canonical(node, ctx.order)
    _, pieces = term_pieces(ctx, sign, node, method)
    attaining = [piece for piece, end in pieces if end <= threshold]
    if not attaining:
        raise Rejected("a term exceeds its lower bound everywhere: z does not reach it")
    if not isinstance(method, dict):
        if len(attaining) == 1 and not any(iv.bounded or not isinstance(iv.lo, float) or not isinstance(iv.hi, float)
                                           for iv in attaining[0]):
            return Enclosure("none", names)
        return Enclosure("leaves", names, leaves=attaining, node=node, sign=sign)
    if method.get("method") == "affine":
        g, a = affine_profile(node, names, method)
        t = _hull(g, sign, attaining, threshold)
        strict = _strict_profile(g, sign, t)
        b = number(method.get("b", "0"))
        return Enclosure("affine", names, a=a, b=b, U=None if strict else t)
    g, q0, S = quadratic_profile(node, names, method)
    t = _hull(g, sign, attaining, threshold)
    m = len(names)
    matrix = fmpq_mat(m, m)
    for (x, y), value in S.items():
        i, j = names.index(x), names.index(y)
        matrix[i, j] = value
        matrix[j, i] = value
    entries = {(i, j): matrix[i, j] for i in range(m) for j in range(i, m) if matrix[i, j] != 0}
    pivots, _ = ldl_pivots(entries, list(range(m)))
    if not all(p > 0 for p in pivots):
        return Enclosure("none", names)
    forms = _forms(method, names)
    right = fmpq_mat(m, 1)
    for L, b, w in forms:
        for i in range(m):
            right[i, 0] -= w * b * L[i]
    inverse = matrix.inv()
    c = [sum((inverse[i, j] * right[j, 0] for j in range(m)), fmpq(0)) for i in range(m)]
    strict = _strict_profile(g, sign, t)
    delta = None if strict else (t - Iv.point(q0) if t.bounded else None)
    if delta is None and not strict:
        return Enclosure("none", names)
    return Enclosure("ellipsoid", names, c=c, inverse=[inverse[i, i] for i in range(m)], forms=forms, q0=q0,
                     delta=delta)


def _attaining(data, covers) -> list:
    """Per written term, the method whose pieces enclose where it is at its bound: ``attaining``'s, or its cover."""
    methods = data.get("attaining")
    if methods is None:
        return covers
    if not (isinstance(methods, list) and len(methods) == len(covers)):
        raise Rejected(f"attaining must give one method (or null) per written term ({len(covers)})")
    return [cover if method is None else method for cover, method in zip(covers, methods)]


def _contract_all(ctx, items, C: list, z: list) -> list:
    """Passes over ``items`` ([(enclosure, positions, shifts)]) intersecting C until nothing changes."""
    for _ in range(MAX_PASSES):
        changed = False
        for shape, positions, shifts in items:
            ctx.tick()
            local = [C[k] - Iv.point(s) if s != 0 else C[k] for k, s in zip(positions, shifts)]
            z_local = [z[k] - Iv.point(s) if s != 0 else z[k] for k, s in zip(positions, shifts)]
            new = shape.contract(local, z_local)
            for k, s, iv in zip(positions, shifts, new):
                moved = iv + Iv.point(s) if s != 0 else iv
                met = _meet(C[k], moved)
                if met is None:
                    raise Rejected("the terms' attaining sets do not meet")
                if not (met.lo == C[k].lo and met.hi == C[k].hi):
                    changed = True
                C[k] = met
        if not changed:
            break
    return C


def _unique(x_star: str):
    return [Conclusion("minimiser_global", "holds", {"x_star": x_star, "unique": "yes",
                                                     "where": f"(the critical point of J {x_star})"})]


@rule("c3.global-unique", "C3",
       "J >= the sum of its terms' lower bounds, attained in the box, and only in the box")
def c3_global_unique(data, ctx):
    """J >= L >= J(z), and every point where each term is at its lower bound lies in the box: x* is the only one."""
    if ctx.task.get("box") is not None:
        raise Rejected("C3 is decided on R^{nN}")
    box, x_star = krawczyk(ctx, data)
    coordinates, at_most = _pi_point(ctx, data["z_pi"]) if "z_pi" in data else _rational_point(ctx, data.get("z"))
    names = list(ctx.names)
    if not all(box[n].contains(coordinates[n]) for n in names):
        raise Rejected("z is not in the box")
    written = terms(ctx.tree.root)
    covers = _covers(data, len(written))
    if not at_most(_sum_lower(ctx, written, covers)):
        raise Rejected("the lower bound of J does not reach J(z)")
    index = ctx.order
    items = []
    for (sign, node), cover, method in zip(written, covers, _attaining(data, covers)):
        if node.variables():
            shape = enclosure(ctx, sign, node, method, term_lower_bound(ctx, sign, node, cover))
            if shape.kind != "none":
                items.append((shape, [index[n] for n in shape.names], [fmpq(0)] * len(shape.names)))
    C = _contract_all(ctx, items, [Iv.whole() for _ in names], [coordinates[n] for n in names])
    for n, iv in zip(names, C):
        if not box[n].contains(iv):
            raise Rejected(f"the points where every term is at its lower bound are not shown inside the box ({n})")
    return _unique(x_star)


@rule("c3.templates-unique", "C3",
       "J >= the sum of its templates' lower bounds, attained at a point of the box, and only in the box")
def c3_templates_unique(data, ctx):
    """As ``c3.global-unique``, per template: every instance at its lower bound only inside the strongly convex box."""
    from bcast.kernel.rules_templates_c3 import _point, lower_total, region
    from bcast.kernel.templates import written

    box, x_star, _, _ = region(ctx, data)
    w = written(ctx)
    z = _point(ctx, data.get("z"), "z")
    if not all(b.contains(Iv.point(v)) for b, v in zip(box, z)):
        raise Rejected("z is not in the box")
    covers = data.get("covers")
    if not Iv.point(w.value(z)).hi <= lower_total(ctx, covers).lower():
        raise Rejected("the lower bound of J does not reach J(z)")
    items = []
    plain = _covers({"covers": covers}, len(w.terms))
    for term, cover, method in zip(w.terms, plain, _attaining(data, plain)):
        sign = 1 if term.weight > 0 else -1
        shape = None
        for instance in w.instances(term):
            if not instance.node.variables():
                continue
            if shape is None or not term.invariant:
                shape = enclosure(ctx, sign, instance.node, method,
                                  term_lower_bound(ctx, sign, instance.node, cover))
            if shape.kind == "none":
                if term.invariant:
                    break
                continue
            where = dict(zip(instance.local, zip(instance.coordinates, instance.shift)))
            items.append((shape, [where[n][0] for n in shape.names], [where[n][1] for n in shape.names]))
    C = _contract_all(ctx, items, [Iv.whole() for _ in z], [Iv.point(v) for v in z])
    for k, (b, iv) in enumerate(zip(box, C)):
        if not b.contains(iv):
            raise Rejected(f"the points where every term is at its lower bound are not shown inside the box "
                           f"(coordinate {w.names[k]})")
    return _unique(x_star)
