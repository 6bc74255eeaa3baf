"""C3's global sub-check: the critical point of a Krawczyk box is J's global minimiser.

Part of the trusted kernel.  Each rule takes the data of a ``c3.krawczyk`` proof (the box X and
its preconditioner; the box test is repeated, or read from the bundle's cache) and concludes
``minimiser_global`` for the same ``x_star``: the unique critical point x* of J in X.  Lower
bounds of a written term T over R^{nN} come from a bisection tree over T's variables (``covers``:
one tree or null per written term, the leaves may be unbounded): on every leaf the interval
value of T (order-0 jets, which also prove T defined there) is >= the leaf's lower end; or from
an ``affine`` / ``quadratic`` profile of T (:mod:`.profiles`), whose sweep encloses the values
of g over R (resp. [q0, oo)), which hold every value of T.

- ``c3.global-nonnegative``: the sum L of the terms' lower bounds (with their signs) satisfies
  L >= J(z) for a rational point z of X (J(z) exact, or a ball), or for a point ``z_pi`` of X
  with coordinates r + s pi (J(z) exactly in Q[pi], :mod:`.pi_values`: a periodic task's
  minimiser such as 3 pi / 2).  Then J >= L >= J(z) on R^{nN},
  so z is a global minimiser; J is C^2 around X (Krawczyk's jets), so nabla J(z) = 0 and z is
  the only critical point x* of X.
- ``c3.global-sublevel``: J(c) <= ``level`` at X's centre.  The terms that are polynomials of
  degree <= 2 sum to q(x) = x^T A x + l.x + k with A positive definite (exact LDL^T); the others
  are >= their lower bounds, summing to L.  So {J <= level} lies in {q <= level - L}, the ellipsoid
  (x - x_q)^T A (x - x_q) <= level - L - q(x_q) (x_q = -A^-1 l / 2, exact), inside the box B with
  half-widths sqrt((level - L - q(x_q)) (A^-1)_kk).  X lies in B, and the interval Hessian is
  positive definite on every leaf of a bisection of B (``cover``), so J is strictly convex on B.
  The sublevel set is compact and holds c, so J attains its minimum at a point of B, a critical
  point (J is C^2 around B); strict convexity leaves at most one critical point in B, so that
  point is x*: x* is J's unique global minimiser (every global minimiser lies in B and is
  critical).
- ``c3.global-convex``: ``methods`` gives each written term as ``polynomial`` (degree <= 2: its
  exact Hessian, summed into S0, which must be positive semidefinite) or as an ``affine`` /
  ``quadratic`` profile of :mod:`.profiles` with sign +: g'' >= 0 on R (affine), g' >= 0 and
  g'' >= 0 on [q0, oo) (quadratic), pointwise from the sweep's enclosures, so each term's Hessian
  g''(u) a a^T, resp. g''(Q) nabla Q nabla Q^T + 2 g'(Q) S, is positive semidefinite; where g'' > 0
  (affine), resp. g' > 0 (quadratic), everywhere, it is >= a positive multiple of a a^T, resp. S.
  If S0 plus those a a^T and S is positive definite (exact LDL^T), nabla^2 J(x) is positive
  definite at every x: J is strictly convex on R^{nN}, so the box's critical point is its unique
  global minimiser.
- ``c3.global-branch-bound`` (up to 8 coordinates): the sublevel box B of ``c3.global-sublevel``
  (so {J <= level} lies in B, J(c) <= level, X in B), and every leaf of a bisection ``tree`` of B
  either has J > level on it (interval value), or a gradient component whose enclosure excludes 0
  (no critical point; the jets prove J C^1 there), or lies in X; the enclosures natural or by the
  mean value forms of :mod:`.leaf_tests`.  The leaves of the last two
  kinds form a compact set K holding c, on which J is continuous; elsewhere J > level >= J(c).  So
  J's minimum over K is its global minimum, attained at a critical point, which lies in X: it is
  x*, the unique global minimiser.
- ``c3.no-minimiser`` (fails): J > 0 on R^{nN} by the sign rules of :func:`.rules_c4.positive`
  (exp, cosh, softplus > 0; sums of nonnegative terms with a positive one; products, quotients
  and powers of positive factors), and along the ray q + t v (rationals) the tail envelope
  (:func:`.univariate.tail_jets`, t >= ``T``) of t -> J(q + t v) decays: J -> 0.  So inf J = 0
  is not attained, and J has no global minimiser.
"""
from __future__ import annotations

from flint import arb, fmpq, fmpq_mat, fmpq_poly

from bcast.kernel import pi_values
from bcast.kernel.algebra import NotPolynomial, context, ldl_pivots, polynomial, terms
from bcast.kernel.core import Conclusion, Rejected, number, rule
from bcast.kernel.evaluate import at_point, constant, jets
from bcast.kernel.leaf_tests import excluded
from bcast.kernel.reals import Iv, NotCertain, to_fmpq
from bcast.kernel.rules_c1 import _leaves, canonical, decimal, point_text
from bcast.kernel.rules_c4 import positive
from bcast.kernel.univariate import tail_jets
from bcast.kernel.profiles import affine_profile, profile_sweep, profile_tree, quadratic_profile
from bcast.kernel.rules_krawczyk import hessian_positive_definite, krawczyk

__all__ = ["term_lower_bound", "term_pieces", "MAX_COVER"]

#: Leaves of one lower-bound tree, and of the cover of B.
MAX_COVER = 4096


def _covers(data, count):
    covers = data.get("covers")
    if covers is None:
        return [None] * count
    if not (isinstance(covers, list) and len(covers) == count):
        raise Rejected(f"covers must give one tree (or null) per written term ({count})")
    return covers


def term_lower_bound(ctx, sign, node, tree):
    """A lower bound (exact arb) of sign * T over R^{nN}: from the leaves of a bisection ``tree``, or,
    when ``tree`` is an ``affine``/``quadratic`` profile (:mod:`.profiles`), from the profile's sweep
    (T = g(u) takes only values of g over R, resp. over [q0, oo))."""
    if not node.variables():
        value = Iv.point(constant(node))
        return (value if sign > 0 else -value).lo
    return term_pieces(ctx, sign, node, tree)[0]


def term_pieces(ctx, sign, node, tree) -> tuple:
    """``(low, pieces)`` of a term with variables: its lower bound, and the lower end of sign * T on each piece the
    bound rests on (``pieces``: ``[(piece, end)]``, a piece a leaf box as a list of Iv in the order of
    :func:`.rules_c1.canonical`'s names, or a sweep's region of g); cached per bundle by the term's structure."""
    key, names = canonical(node, ctx.order)
    cache = ctx.__dict__.setdefault("_lower_bounds", {})
    cached = cache.get((key, sign, repr(tree)))
    if cached is not None:
        return cached
    if isinstance(tree, dict):
        pieces = [(region, region.values[0]) for region in _profile_values(ctx, node, names, tree)]
    else:
        pieces = []
        whole = {n: Iv.whole() for n in names}
        for leaf in _leaves(tree, whole, names, ctx, MAX_COVER):
            try:
                pieces.append(([leaf[n] for n in names], jets(node, leaf, 0).value))
            except NotCertain as doubt:
                raise Rejected(f"a term is not enclosed on a leaf: {doubt}") from None
    low, ends = None, []
    for piece, value in pieces:
        end = value.lo if sign > 0 else (-value).lo
        if isinstance(end, float):
            raise Rejected("a term is not bounded below on a leaf")
        ends.append((piece, end))
        low = end if low is None or end < low else low
    cache[(key, sign, repr(tree))] = (low, ends)
    return low, ends


def _profile_values(ctx, node, names, method):
    name = method.get("method")
    try:
        if name == "affine":
            g, _ = affine_profile(node, names, method)
            swept = profile_sweep(ctx, g, None, None, method)
        elif name == "quadratic":
            g, q0, _ = quadratic_profile(node, names, method)
            swept = profile_sweep(ctx, g, q0, q0, method)
        else:
            raise Rejected(f"unknown lower-bound method {name!r}")
    except NotCertain as doubt:
        raise Rejected(f"the profile is not swept: {doubt}") from None
    return swept.regions


def _sum_lower(ctx, pairs, covers):
    total = Iv.point(fmpq(0))
    for (sign, node), tree in zip(pairs, covers):
        ctx.tick()
        end = term_lower_bound(ctx, sign, node, tree)
        total = total + Iv(end, end)
    return total.lo


def _global(x_star: str, unique: bool):
    facts = {"x_star": x_star, "where": f"(the critical point of J {x_star})"}
    return [Conclusion("minimiser_global", "holds", {**facts, "unique": "yes"} if unique else facts)]


@rule("c3.global-nonnegative", "C3",
       "J >= the sum of its terms' lower bounds, attained in the box")
def c3_global_nonnegative(data, ctx):
    """J >= L >= J(z) with z in the box: the box's critical point is a global minimiser."""
    box, x_star = krawczyk(ctx, data)
    coordinates, at_most = _pi_point(ctx, data["z_pi"]) if "z_pi" in data else _rational_point(ctx, data.get("z"))
    if not all(box[n].contains(coordinates[n]) for n in ctx.names):
        raise Rejected("z is not in the box")
    written = terms(ctx.tree.root)
    if not at_most(_sum_lower(ctx, written, _covers(data, len(written)))):
        raise Rejected("the lower bound of J does not reach J(z)")
    return _global(x_star, False)


def _rational_point(ctx, values):
    """z's coordinates as intervals, and the test J(z) <= low (J(z) exact or a ball)."""
    z = ctx.point(values, "z")
    return {n: Iv.point(z[n]) for n in ctx.names}, lambda low: Iv.point(at_point(ctx.tree.root, z)).hi <= low


def _pi_point(ctx, pairs):
    """As :func:`_rational_point` for coordinates r + s pi, with J(z) exact in Q[pi]."""
    if not (isinstance(pairs, list) and len(pairs) == len(ctx.names)):
        raise Rejected("z_pi must have one pair [r, s] per variable")
    z = dict(zip(ctx.names, (pi_values.coordinate(pair) for pair in pairs)))

    def at_most(low) -> bool:
        try:
            value = pi_values.value_at(ctx.tree.root, z)
        except NotCertain as doubt:
            raise Rejected(f"J(z) is not exact in Q[pi]: {doubt}") from None
        if isinstance(low, fmpq):
            return pi_values.sign(value - fmpq_poly([low])) <= 0
        return bool(pi_values.ball(value, 256) <= low)

    return {n: Iv.point(pi_values.ball(z[n], 256)) for n in ctx.names}, at_most


def _quadratic_part(ctx, quadratic):
    """(A, l, k) of the sum of the degree <= 2 terms, exactly; A as an fmpq_mat."""
    names = ctx.names
    index = ctx.order
    m = len(names)
    A = fmpq_mat(m, m)
    l = [fmpq(0)] * m
    k = fmpq(0)
    for sign, node, poly, local in quadratic:
        ctx.tick()
        for monomial, c in poly.to_dict().items():
            c = sign * c
            powers = [(local[v], e) for v, e in enumerate(monomial) if e]
            if not powers:
                k += c
            elif len(powers) == 1 and powers[0][1] == 1:
                l[index[powers[0][0]]] += c
            elif len(powers) == 1:
                i = index[powers[0][0]]
                A[i, i] += c
            else:
                i, j = index[powers[0][0]], index[powers[1][0]]
                A[i, j] += c / 2
                A[j, i] += c / 2
    return A, l, k


def sublevel_region(ctx, data, box) -> dict:
    """The box B holding {J <= level} (see the module docstring), after J(centre) <= level and X in B."""
    names = ctx.names
    m = len(names)
    centre = ctx.point(data.get("centre"), "centre")
    level = number(data.get("level"))
    if not Iv.point(at_point(ctx.tree.root, centre)).hi <= level:
        raise Rejected("J(centre) > level")
    quadratic, others = [], []
    for sign, node in terms(ctx.tree.root):
        local = sorted(node.variables(), key=ctx.order.__getitem__)
        poly = None
        if local:
            try:
                poly = polynomial(node, context(local))
            except NotPolynomial:
                poly = None
        if poly is not None and poly.total_degree() <= 2:
            quadratic.append((sign, node, poly, local))
        else:
            others.append((sign, node))
    low = _sum_lower(ctx, others, _covers(data, len(others)))
    A, l, k = _quadratic_part(ctx, quadratic)
    entries = {(i, j): A[i, j] for i in range(m) for j in range(i, m) if A[i, j] != 0}
    pivots, _ = ldl_pivots(entries, list(range(m)))
    if not all(p > 0 for p in pivots):
        raise Rejected("the quadratic part of J is not positive definite")
    inverse = A.inv()
    x_q = [-sum((inverse[i, j] * l[j] for j in range(m)), fmpq(0)) / 2 for i in range(m)]
    q_min = k + sum((l[i] * x_q[i] for i in range(m)), fmpq(0)) / 2
    spread = arb(level) - low - arb(q_min)
    if spread < 0:
        raise Rejected("the sublevel set is empty (inconsistent level)")
    top = spread.upper() if spread.upper() > 0 else arb(0)
    B = {}
    for i, n in enumerate(names):
        half = to_fmpq((top * arb(inverse[i, i])).sqrt().upper())
        B[n] = Iv.of(x_q[i] - half, x_q[i] + half)
    if not all(B[n].contains(box[n]) for n in names):
        raise Rejected("the Krawczyk box is not inside the sublevel box")
    return B


@rule("c3.global-sublevel", "C3",
       "the sublevel set inside a box on which J is strictly convex")
def c3_global_sublevel(data, ctx):
    """{J <= level} lies in a box B on which J is strictly convex: the box's critical point is the global minimiser."""
    box, x_star = krawczyk(ctx, data)
    B = sublevel_region(ctx, data, box)
    for leaf in _leaves(data.get("cover"), B, list(ctx.names), ctx, MAX_COVER):
        hessian_positive_definite(ctx, leaf)
    return _global(x_star, True)

def _add_outer(M, index, names, a, weight=None):
    for i, x in enumerate(names):
        for j, y in enumerate(names):
            value = a[i] * a[j] if weight is None else weight.get((x, y), weight.get((y, x), fmpq(0)))
            if value != 0:
                key = (index[x], index[y])
                if key[0] <= key[1]:
                    M[key] = M.get(key, fmpq(0)) + value


@rule("c3.global-convex", "C3",
       "J strictly convex on all of R^nN")
def c3_global_convex(data, ctx):
    """J is strictly convex on R^{nN}: the box's critical point is its unique global minimiser."""
    _, x_star = krawczyk(ctx, data)
    written = terms(ctx.tree.root)
    methods = data.get("methods")
    if not (isinstance(methods, list) and len(methods) == len(written)):
        raise Rejected(f"c3.global-convex needs one method per written term ({len(written)})")
    index = ctx.order
    S0, M = {}, {}
    for (sign, node), method in zip(written, methods):
        ctx.tick()
        if not node.variables():
            continue
        name = method.get("method") if isinstance(method, dict) else None
        key, names = canonical(node, index)
        if name == "polynomial":
            local = sorted(names, key=index.__getitem__)
            try:
                p = sign * polynomial(node, context(local))
            except NotPolynomial as reason:
                raise Rejected(f"polynomial: {reason}") from None
            if p.total_degree() > 2:
                raise Rejected("a polynomial term of degree > 2 has no constant Hessian")
            for i, x in enumerate(local):
                dx = p.derivative(i)
                for j in range(i, len(local)):
                    value = sum(dx.derivative(j).to_dict().values(), fmpq(0))
                    if value != 0:
                        pair = (index[x], index[local[j]])
                        pair = pair if pair[0] <= pair[1] else pair[::-1]
                        S0[pair] = S0.get(pair, fmpq(0)) + value
            continue
        if sign < 0 or name not in ("affine", "quadratic"):
            raise Rejected("each term must be a polynomial of degree <= 2 or a profile with sign +")
        if name == "affine":
            g, a = affine_profile(node, names, method)
            swept = profile_sweep(ctx, g, None, None, method)
            if not swept.nonnegative(2):
                raise Rejected("affine: g'' >= 0 is not shown on R")
            if swept.positive(2):
                _add_outer(M, index, names, a)
        else:
            g, q0, S = quadratic_profile(node, names, method)
            swept = profile_sweep(ctx, g, q0, q0, method)
            if not (swept.nonnegative(1) and swept.nonnegative(2)):
                raise Rejected("quadratic: g' >= 0 and g'' >= 0 are not shown on [q0, oo)")
            if swept.positive(1):
                _add_outer(M, index, names, None, S)
    m = len(ctx.names)
    pivots, psd = ldl_pivots(S0, list(range(m)))
    if not (psd and all(p >= 0 for p in pivots)):
        raise Rejected("the quadratic terms' Hessian is not positive semidefinite")
    for pair, value in S0.items():
        M[pair] = M.get(pair, fmpq(0)) + value
    pivots, _ = ldl_pivots(M, list(range(m)))
    if not all(p > 0 for p in pivots):
        raise Rejected("the terms' curvature directions do not span R^{nN}")
    return _global(x_star, True)


def _ray(root, q: dict, v: dict):
    """The tree of s -> J(q + s v) (each variable replaced by q_k + v_k s)."""
    from fractions import Fraction

    from bcast.kernel import syntax

    s = syntax.Node("var", (), "s", 0)

    def num(value):
        return syntax.Node("num", (), Fraction(int(value.p), int(value.q)), 0)

    replacements = {}
    for node in root.walk():
        if node.op == "var":
            a, b = q[node.value], v[node.value]
            line = s if b == 1 else syntax.Node("mul", (num(b), s), None, 0)
            replacements[id(node)] = line if a == 0 else syntax.Node("add", (num(a), line), None, 0)
    return profile_tree(root, replacements)


@rule("c3.no-minimiser", "C3",
       "J > 0 everywhere and J -> 0 along a ray")
def c3_no_minimiser(data, ctx):
    """J > 0 everywhere and J -> 0 along a ray: inf J = 0 is not attained, so J has no global minimiser."""
    if ctx.task.get("box") is not None:
        raise Rejected("C3 is decided on R^{nN}")
    q = ctx.point(data.get("point"), "point")
    v = ctx.point(data.get("direction"), "direction")
    if all(value == 0 for value in v.values()):
        raise Rejected("the direction is 0")
    root = ctx.tree.root
    whole = {n: Iv.whole() for n in ctx.names}
    try:
        jets(root, whole, 0)
        if not positive(profile_tree(root, {}), whole):
            raise Rejected("J > 0 on R^{nN} is not shown by the sign rules")
        T = number(data.get("T", "16"))
        tail, (value, _, _) = tail_jets(_ray(root, q, v), T, 1, ctx)
    except NotCertain as doubt:
        raise Rejected(f"not certain: {doubt}") from None
    if not (value.lam < 0 or (value.lam == 0 and value.p < 0)):
        raise Rejected("J does not tend to 0 along the ray")
    where = (f"(J > 0 everywhere, and J(q + t v) <= {value.c.magnitude().str(5)} t^{decimal(value.p)} "
             f"e^({decimal(value.lam)} t) -> 0 for t >= {decimal(T)}: inf J = 0 is not attained; q = "
             f"{point_text(q, ctx.names)}, v = {point_text(v, ctx.names)})")
    return [Conclusion("minimiser_global", "fails", {"where": where})]


def _inside(leaf: dict, box: dict) -> bool:
    return all(box[n].contains(leaf[n]) for n in box)


@rule("c3.global-branch-bound", "C3",
       "interval branch and bound over a box that holds the sublevel set")
def c3_global_branch_bound(data, ctx):
    """Every leaf of a bisection of the sublevel box has J > level, or no critical point, or lies in X."""
    box, x_star = krawczyk(ctx, data)
    names = ctx.names
    if len(names) > 8:
        raise Rejected("branch and bound is checked up to 8 coordinates")
    B = sublevel_region(ctx, data, box)
    level = Iv.point(number(data.get("level")))
    root = ctx.tree.root
    for leaf in _leaves(data.get("tree"), B, list(names), ctx, MAX_COVER):
        if _inside(leaf, box):
            continue
        try:
            if excluded(root, leaf, level):
                continue
        except NotCertain as doubt:
            raise Rejected(f"a leaf is not enclosed: {doubt}") from None
        raise Rejected("a leaf has neither J > level, nor a gradient component without 0, nor lies in X")
    return _global(x_star, True)
