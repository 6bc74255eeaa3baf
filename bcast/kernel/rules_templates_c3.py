"""C3 per template: strong convexity on a box by block Gershgorin, the sublevel set per robot, quadratics, translations.

Part of the trusted kernel; J is read per template (:mod:`.templates`), so the work grows with
the instances (robots, pairs) times the size of one template, never with (nN)^2 entries.

- ``c3.templates-region`` (local, holds): a box X = {x : |x - c|_oo <= r} (``centre`` c, rationals;
  ``radius`` r).  Every instance's interval Hessian over X (jets, which also prove it C^2 on an
  open set around X) is added into the n x n blocks of the robots it touches.  By block
  Gershgorin (Feingold and Varga 1962) every eigenvalue of a symmetric H lies in some
  [lambda_min(H_rr) - sum_{s != r} ||H_rs||_2, ...]; lambda_min(H_rr) is at least the scalar
  Gershgorin bound min_d (lo H_rr,dd - sum_{e != d} |H_rr,de|), and ||H_rs||_2 is at most the sum,
  over the instances that couple r and s, of their blocks' Frobenius norms.  So H(x) >= mu I on X
  with mu the least of these, and mu > 0 is required: J is mu-strongly convex on X.  With
  g = nabla J(c) (point jets) and 2 ||g||_2 < mu r: on the sphere |x - c|_2 = rho', rho' in
  (2 ||g|| / mu, r], J(x) >= J(c) - ||g|| rho' + mu rho'^2 / 2 > J(c) (Taylor along the segment
  inside X), so J's minimum over that ball is interior, a critical point x*; strong convexity on
  the convex X leaves no other critical point in X.  nabla^2 J(x*) >= mu I: x* is a strict local
  minimiser and an asymptotically stable equilibrium of z' = -nabla J(z) (Lyapunov's indirect
  method).  The global rules below name the same box.
- ``c3.templates-sublevel`` (global, holds): J(c) <= ``level``.  The terms that are polynomials
  of degree <= 2 in the coordinates of ONE robot sum to q(x) = sum_r q_r(x_r),
  q_r(x_r) = x_r^T A_r x_r + l_r.x_r + k_r with every A_r positive definite (exact LDL^T); every
  other term is >= a lower bound over R^{nN} (once per translation-invariant template, as
  :func:`.rules_global.term_lower_bound` gives it: order-0 jets on a bisection tree, or a profile;
  ``covers``, one per written term), summing to L.  Then {J <= level} lies in the box B:
  q_r(x_r) - min q_r <= s = level - L - sum_r min q_r for every r, so x_r lies in the ellipse
  (x_r - x_q,r)^T A_r (x_r - x_q,r) <= s, whose coordinates stay within sqrt(s (A_r^-1)_dd) of
  x_q,r = -A_r^-1 l_r / 2.  B lies in X is required.  The sublevel set is then a closed subset of
  the compact X (J is continuous there), nonempty (it holds c), so J attains its minimum over
  R^{nN} at a point of it, a critical point (J is C^2 around X), which is x*: x* is J's unique
  global minimiser.
- ``c3.templates-nonnegative`` (global, holds): a rational z in X with J(z) <= L, the sum of the
  lower bounds of all the terms (as above): J >= L >= J(z), so z is a global minimiser, critical,
  hence z = x*.
- ``c3.templates-quadratic`` (holds): every term is a polynomial of degree <= 2 in its variables,
  so nabla^2 J is the constant H assembled from each template's constant local Hessian (sparse).
  When H = A (x) I_n (every n x n block a multiple of I_n, checked entry by entry) the exact
  LDL^T is of the N x N matrix A (positive definite iff H is: its eigenvalues are A's, each n
  times), else of H.  All pivots > 0 and nabla J(x*) = 0 exactly at the given x* (each instance's
  gradient K y + b, exact): x* is the unique critical point and global minimiser of the strictly
  convex J, globally asymptotically stable (as ``c3.quadratic``).
- ``c3.templates-translation`` (fails): a rational u != 0 with P(x + t (u, u), p) = P(x, p) for
  every maximal polynomial subtree P of every template (targets read as variables, exact in
  Q[x, p, t]) and P(x + t v) = P(x) for the plain terms, v = (u, ..., u): then
  J(x + t v) = J(x) wherever J is defined (every robot moved by u), so every equilibrium lies on a
  line of equilibria and none is asymptotically stable (as ``c3.invariant-direction``).
"""
from __future__ import annotations

import hashlib

from flint import arb, fmpq, fmpq_mat

from bcast.kernel import syntax
from bcast.kernel.algebra import NotPolynomial, context, ldl_pivots, polynomial
from bcast.kernel.core import Conclusion, Rejected, number, rule
from bcast.kernel.reals import Iv, to_fmpq
from bcast.kernel.rules_c1 import decimal, point_text
from bcast.kernel.rules_c3 import maximal_polynomials
from bcast.kernel.rules_krawczyk import box_minimiser
from bcast.kernel.rules_global import _covers, term_lower_bound
from bcast.kernel.templates import local_name, written

__all__ = ["region", "sublevel_box", "lower_total", "assemble", "kronecker", "POINT_WORDS"]

#: Points with more coordinates than this are named by their count and a digest in statements.
POINT_WORDS = 24


def _point(ctx, values, what: str) -> list:
    w = written(ctx)
    if not (isinstance(values, list) and len(values) == len(w.names)):
        raise Rejected(f"the {what} must have one coordinate per variable")
    return [number(v) for v in values]


def _named(ctx, values: list, texts: list) -> str:
    """A point as statements name it: its coordinates, or for a large one its count and a digest."""
    names = written(ctx).names
    if len(names) <= POINT_WORDS:
        return point_text(dict(zip(names, values)), names)
    digest = hashlib.sha256(",".join(str(t) for t in texts).encode()).hexdigest()[:12]
    return f"the certificate's point ({len(names)} coordinates, SHA-256 {digest})"


def _box_text(ctx, data, centre: list) -> str:
    r = number(data.get("radius"))
    names = written(ctx).names
    if len(names) <= POINT_WORDS:
        return (f"in the box |x - c|_oo <= {decimal(r)} around c = (" + ", ".join(decimal(v) for v in centre) + ")")
    return f"in the box |x - c|_oo <= {decimal(r)} around c = {_named(ctx, centre, data['centre'])}"


def _magnitude(value: Iv) -> arb:
    m = value.magnitude()
    if isinstance(m, float):
        raise Rejected("an entry of an instance's Hessian is unbounded on the box")
    return m


def region(ctx, data) -> tuple:
    """``(box, x_star, centre, mu)`` after the region test (see the module docstring); cached per bundle."""
    if ctx.task.get("box") is not None:
        raise Rejected("C3 is decided on R^{nN}")
    w = written(ctx)
    centre = _point(ctx, data.get("centre"), "centre")
    r = number(data.get("radius"))
    if not (fmpq(0) < r <= fmpq(10**6)):
        raise Rejected("the radius must be in (0, 10^6]")
    cache = ctx.__dict__.setdefault("_template_regions", {})
    key = (tuple(data["centre"]), data["radius"])
    if key in cache:
        return cache[key]
    N, n = w.N, w.n
    box = [Iv.of(c - r, c + r) for c in centre]
    at = [Iv.point(c) for c in centre]
    diagonal = [{} for _ in range(N)]  # robot -> {(d, e): Iv}, d <= e
    off = [arb(0)] * N
    gradient = [Iv.point(fmpq(0))] * len(centre)
    for term in w.terms:
        weight = Iv.point(term.weight)
        scale = arb(abs(term.weight))
        for instance in w.instances(term):
            if not instance.node.variables():
                continue
            where = dict(zip(instance.local, instance.coordinates))
            hessian = w.jets(instance, box, 2).hess
            blocks: dict = {}
            for (a, b), value in hessian.items():
                ca, cb = where[a], where[b]
                ra, rb = ca // n, cb // n
                if ra == rb:
                    d, e = sorted((ca % n, cb % n))
                    block = diagonal[ra]
                    block[(d, e)] = block[(d, e)] + value * weight if (d, e) in block else value * weight
                else:
                    pair = (ra, rb) if ra < rb else (rb, ra)
                    m = _magnitude(value)
                    blocks[pair] = blocks.get(pair, arb(0)) + m * m
            for (ra, rb), squares in blocks.items():
                norm = scale * squares.sqrt()
                off[ra] += norm
                off[rb] += norm
            for a, value in w.jets(instance, at, 1).grad.items():
                k = where[a]
                gradient[k] = gradient[k] + value * weight
    mu = None
    for robot in range(N):
        block = diagonal[robot]
        for d in range(n):
            low = block.get((d, d), Iv.point(fmpq(0))).lo
            if isinstance(low, float):
                raise Rejected(f"robot {robot + 1}'s diagonal Hessian block is not bounded below on the box")
            bound = arb(low) - sum((_magnitude(v) for (a, b), v in block.items() if a != b and d in (a, b)), arb(0))
            bound -= off[robot]
            mu = bound if mu is None or bound.lower() < mu.lower() else mu
    mu = arb(mu.lower())
    if not mu > 0:
        raise Rejected("block Gershgorin does not show the Hessian positive definite on the box (mu <= 0)")
    squares = sum((_magnitude(g) * _magnitude(g) for g in gradient), arb(0))
    if not 2 * squares.sqrt() < mu * arb(r):
        raise Rejected("the gradient at the centre is too large for the box: 2 |nabla J(c)|_2 >= mu r")
    result = (box, _box_text(ctx, data, centre), centre, mu)
    cache[key] = result
    return result


@rule("c3.templates-region", "C3",
       "J strongly convex on a box by block Gershgorin over per-template Hessians, and a small gradient at its centre")
def c3_templates_region(data, ctx):
    """x* in the box is the unique critical point there, a strict local minimiser, asymptotically stable."""
    _, x_star, _, _ = region(ctx, data)
    return box_minimiser(x_star)


def _lower(ctx, term, cover) -> arb:
    """A lower bound of the term's sum of instances over R^{nN} (once when translation-invariant)."""
    w = written(ctx)
    sign = 1 if term.weight > 0 else -1
    scale = arb(abs(term.weight))
    if term.invariant:
        return scale * arb(term_lower_bound(ctx, sign, term.node, cover)) * w.count(term)
    total = arb(0)
    for instance in w.instances(term):
        total += scale * arb(term_lower_bound(ctx, sign, instance.node, cover))
    return total


def _global(x_star: str, unique: bool):
    facts = {"x_star": x_star, "where": f"(the critical point of J {x_star})"}
    return [Conclusion("minimiser_global", "holds", {**facts, "unique": "yes"} if unique else facts)]


def _quadratic_form(node, local) -> tuple | None:
    """``(A, l, k)`` of a polynomial of degree <= 2 in ``local`` (A symmetric, as dicts), or None."""
    if not node.variables():
        return None
    try:
        p = polynomial(node, context(local))
    except NotPolynomial:
        return None
    if p.total_degree() > 2:
        return None
    A, l, k = {}, [fmpq(0)] * len(local), fmpq(0)
    for monomial, c in p.to_dict().items():
        powers = [(v, e) for v, e in enumerate(monomial) if e]
        if not powers:
            k += c
        elif len(powers) == 1 and powers[0][1] == 1:
            l[powers[0][0]] += c
        elif len(powers) == 1:
            A[(powers[0][0],) * 2] = A.get((powers[0][0],) * 2, fmpq(0)) + c
        else:
            (i, _), (j, _) = powers
            A[(i, j)] = A.get((i, j), fmpq(0)) + c / 2
            A[(j, i)] = A.get((j, i), fmpq(0)) + c / 2
    return A, l, k


def _forms(term, w):
    """Per instance ``(instance, (A, l, k))`` of a term that is a polynomial of degree <= 2 (the form in the
    instance's local variables; computed once for an invariant template), or None when it is not one."""
    once = None
    for instance in w.instances(term):
        if term.invariant and once is not None:
            yield instance, once
            continue
        form = _quadratic_form(instance.node, list(instance.local)) if instance.node.variables() else ({}, [], fmpq(0))
        if form is None:
            yield instance, None
            return
        once = form
        yield instance, form


def _in_x(form, instance) -> tuple:
    """``(A, l, k)`` in the coordinates x of a form in y = x - shift: A, l - 2 A s, k - l.s + s^T A s."""
    A, l, k = form
    s = instance.shift
    As = [sum((v * s[j] for (i2, j), v in A.items() if i2 == i), fmpq(0)) for i in range(len(s))]
    return (A, [l[i] - 2 * As[i] for i in range(len(l))],
            k - sum((l[i] * s[i] for i in range(len(l))), fmpq(0)) + sum((s[i] * As[i] for i in range(len(l))), fmpq(0)))


def _one_robot(form, instance, n):
    """``(robot, coordinates within it, A, l, k)`` when the form involves one robot's coordinates only, else None."""
    A, l, k = _in_x(form, instance)
    used = {i for key in A for i in key} | {i for i, v in enumerate(l) if v != 0}
    robots = {instance.coordinates[i] // n for i in used}
    if len(robots) != 1:
        return None
    return robots.pop(), [c % n for c in instance.coordinates], A, l, k


def sublevel_box(ctx, level, covers) -> list:
    """The box B (an Iv per coordinate) that holds {J <= level} (see the module docstring)."""
    w = written(ctx)
    n = w.n
    A = [{} for _ in range(w.N)]
    l = [[fmpq(0)] * n for _ in range(w.N)]
    k = [fmpq(0)] * w.N
    low = arb(0)
    for term, cover in zip(w.terms, _covers({"covers": covers}, len(w.terms))):
        ctx.tick()
        forms = None
        if cover is None and term.slots <= 1:
            forms = []
            for instance, form in _forms(term, w):
                found = None if form is None else _one_robot(form, instance, n)
                if found is None:
                    forms = None
                    break
                forms.append(found)
        if forms is None:
            low += _lower(ctx, term, cover)
            continue
        for robot, ds, Aq, lq, kq in forms:
            for (i, j), v in Aq.items():
                key = (ds[i], ds[j])
                A[robot][key] = A[robot].get(key, fmpq(0)) + term.weight * v
            for i, v in enumerate(lq):
                l[robot][ds[i]] += term.weight * v
            k[robot] += term.weight * kq
    centres, inverses, least = [], [], arb(0)
    for robot in range(w.N):
        entries = {key: v for key, v in A[robot].items() if key[0] <= key[1] and v != 0}
        pivots, _ = ldl_pivots(entries, list(range(n)))
        if not all(p > 0 for p in pivots):
            raise Rejected(f"the quadratic part of robot {robot + 1}'s coordinates is not positive definite")
        M = fmpq_mat(n, n)
        for (i, j), v in A[robot].items():
            M[i, j] = v
        inverse = M.inv()
        x_q = [-sum((inverse[i, j] * l[robot][j] for j in range(n)), fmpq(0)) / 2 for i in range(n)]
        least += arb(k[robot] + sum((l[robot][i] * x_q[i] for i in range(n)), fmpq(0)) / 2)
        centres.append(x_q)
        inverses.append([inverse[i, i] for i in range(n)])
        if robot % 256 == 0:
            ctx.tick()
    spread = arb(level) - low - least
    if spread < 0:
        raise Rejected("the sublevel set is empty (inconsistent level)")
    top = spread.upper() if spread.upper() > 0 else arb(0)
    out = []
    for robot in range(w.N):
        for d in range(n):
            half = to_fmpq((top * arb(inverses[robot][d])).sqrt().upper())
            out.append(Iv.of(centres[robot][d] - half, centres[robot][d] + half))
    return out


@rule("c3.templates-sublevel", "C3",
       "the sublevel set, per robot from the quadratic templates and lower bounds of the others, inside the box")
def c3_templates_sublevel(data, ctx):
    """{J <= level} lies in the strongly convex box: its critical point is J's unique global minimiser."""
    box, x_star, centre, _ = region(ctx, data)
    level = number(data.get("level"))
    if not Iv.point(written(ctx).value(centre)).hi <= level:
        raise Rejected("J(centre) > level")
    for k, (b, inner) in enumerate(zip(box, sublevel_box(ctx, level, data.get("covers")))):
        if not b.contains(inner):
            raise Rejected(f"the sublevel box is not inside the box (coordinate {written(ctx).names[k]})")
    return _global(x_star, True)


def lower_total(ctx, covers) -> arb:
    """A lower bound of J over R^{nN}: the sum of every term's (see the module docstring)."""
    w = written(ctx)
    low = arb(0)
    for term, cover in zip(w.terms, _covers({"covers": covers}, len(w.terms))):
        ctx.tick()
        low += _lower(ctx, term, cover)
    return low


@rule("c3.templates-nonnegative", "C3",
       "J >= the sum of its templates' lower bounds, attained at a point of the box")
def c3_templates_nonnegative(data, ctx):
    """J >= L >= J(z) with z in the strongly convex box: z is a global minimiser, the box's critical point."""
    box, x_star, _, _ = region(ctx, data)
    w = written(ctx)
    z = _point(ctx, data.get("z"), "z")
    if not all(b.contains(Iv.point(v)) for b, v in zip(box, z)):
        raise Rejected("z is not in the box")
    low = lower_total(ctx, data.get("covers"))
    if not Iv.point(w.value(z)).hi <= low.lower():
        raise Rejected("the lower bound of J does not reach J(z)")
    return _global(x_star, False)


def assemble(ctx, x: list) -> tuple:
    """``(H, gradient)``: the constant Hessian of a J whose terms are all polynomials of degree <= 2
    (upper triangle, by coordinate) and nabla J at x, exactly; Rejected for any other J."""
    w = written(ctx)
    H: dict = {}
    gradient = [fmpq(0)] * len(w.names)
    for term in w.terms:
        ctx.tick()
        for instance, form in _forms(term, w):
            if form is None:
                raise Rejected("not a quadratic: a term is not a polynomial of degree <= 2")
            A, l, _ = form
            c = instance.coordinates
            y = [x[k] - s for k, s in zip(c, instance.shift)]
            for i, g in enumerate(l):
                gradient[c[i]] += term.weight * g
            for (i, j), v in A.items():
                gradient[c[i]] += 2 * term.weight * v * y[j]
                if c[i] <= c[j]:
                    H[(c[i], c[j])] = H.get((c[i], c[j]), fmpq(0)) + 2 * term.weight * v
    return H, gradient


@rule("c3.templates-quadratic", "C3",
       "quadratic templates: exact LDL^T of the N x N matrix of H = A (x) I_n (or of H), exact x*")
def c3_templates_quadratic(data, ctx):
    """A strictly convex quadratic J assembled per template, with its exact critical point."""
    w = written(ctx)
    x = _point(ctx, data.get("x_star"), "x_star")
    H, gradient = assemble(ctx, x)
    if any(g != 0 for g in gradient):
        raise Rejected("nabla J(x*) != 0")
    matrix, size = kronecker(H, w.N, w.n)
    order = data.get("order")
    if order is None:
        order = list(range(size))
    if not (isinstance(order, list) and sorted(order) == list(range(size))):
        raise Rejected("the elimination order must be a permutation of the matrix's rows")
    try:
        pivots, _ = ldl_pivots(matrix, order)
    except ValueError as error:
        raise Rejected(str(error)) from None
    if not all(p > 0 for p in pivots):
        raise Rejected("the Hessian is not positive definite (a pivot <= 0)")
    where = "at " + _named(ctx, x, data["x_star"])
    if w.targets is not None and x == [fmpq(t.numerator, t.denominator) for row in w.targets for t in row]:
        where = "at the targets p"
    facts = {"x_star": where, "where": where}
    return [Conclusion("critical_points_found", "holds", facts), Conclusion("gradient_zero", "holds", facts),
            Conclusion("asymptotically_stable", "holds", facts),
            Conclusion("minimiser_global", "holds", {**facts, "unique": "yes"}),
            Conclusion("minimiser_positive_definite", "holds", facts), Conclusion("hessian_nonsingular", "holds", facts)]


def kronecker(H: dict, N: int, n: int) -> tuple:
    """``(A, N)`` when H = A (x) I_n exactly (A's entries by robot, upper triangle), else ``(H, N n)``."""
    blocks: dict = {}
    for (a, b), v in H.items():
        if v != 0:
            blocks.setdefault((a // n, b // n), {})[(a % n, b % n)] = v
    A = {}
    for pair, block in blocks.items():
        values = {block.get((d, d), fmpq(0)) for d in range(n)}
        if len(values) != 1 or any(d != e for d, e in block):
            return H, N * n
        A[pair] = values.pop()
    return A, N


@rule("c3.templates-translation", "C3",
       "J(x + t (u, ..., u)) = J(x), every template's polynomial parts unchanged by moving every robot by u")
def c3_templates_translation(data, ctx):
    """Every robot moved by u leaves J unchanged: no equilibrium is isolated, none asymptotically stable."""
    w = written(ctx)
    n = w.n
    raw = data.get("translation")
    if not (isinstance(raw, list) and len(raw) == n):
        raise Rejected("the translation must give n rationals")
    u = [number(v) for v in raw]
    if all(v == 0 for v in u):
        raise Rejected("the translation is 0")
    for term in w.terms:
        ctx.tick()
        if term.index is None:
            tree, names = term.node, sorted(term.node.variables())
            moved = {name: u[int(name.rsplit("_", 1)[1]) - 1] for name in names}
        else:
            tree, names = _with_target_variables(term, n)
            moved = {name: u[int(name.rsplit("_", 1)[1]) - 1] if name.startswith("x_") else fmpq(0)
                     for name in names}
        ring = context(names + ["t__"])
        gens = ring.gens()
        for P in maximal_polynomials(tree):
            poly = polynomial(P, ring)
            shifted = poly.compose(*[gens[k] + moved[v] * gens[-1] for k, v in enumerate(names)], gens[-1])
            if shifted != poly:
                raise Rejected("a polynomial part of J changes when every robot moves by u")
    shown = "(" + ", ".join(decimal(v) for v in u) + ")"
    why = (f"(J(x + t v) = J(x) for v = (u, ..., u), every robot moved by u = {shown}, so every equilibrium lies on a "
           "line of equilibria)")
    return [Conclusion("asymptotically_stable", "fails", {"where": why})]


def _with_target_variables(term, n: int) -> tuple:
    """A template's body over local variables, its targets as the variables p_<slot>_<d>, and those names."""
    from bcast.kernel.templates import local_tree

    slots = {name: k + 1 for k, name in enumerate(term.index.indices)}
    tree = local_tree(term.body, slots, lambda k, d: syntax.Node("var", (), f"p_{k}_{d}", 0))
    names = [local_name(k, d) for k in range(1, term.slots + 1) for d in range(1, n + 1)]
    return tree, names + [f"p_{k}_{d}" for k in range(1, term.slots + 1) for d in range(1, n + 1)]
