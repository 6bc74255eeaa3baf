"""C3 near a numerically found minimiser: Krawczyk's interval Newton test and an interval Hessian.

Part of the trusted kernel.  ``c3.krawczyk`` (holds) takes a box X = {x : |x - c|_oo <= r}
(data ``centre`` c, rationals; ``radius`` r > 0) and a preconditioner Y (``Y``, m x m
rationals).  The kernel encloses g = nabla J(c) (interval jets at the point c) and an interval
matrix G holding nabla^2 J(x) for every x in X (jets over X, which also prove J C^2 on an open
set around X).  Then:

- **Krawczyk**: K(X) = c - Y g + (I - Y G)(X - c).  If K(X) lies in the interior of X, nabla J
  has exactly one zero x* in X (Krawczyk 1969, Moore 1977).  Coordinate i of K(X) lies within
  |(Y g)_i| + r rho_i of c_i with rho_i = sum_j |(I - Y G)_ij|, so the test is
  |(Y g)_i| + r rho_i < r for every i (arb balls, decided only when certain).
- **Positive definite on X**: M the symmetric rational matrix of (rounded) midpoints of G and
  rho >= max_i sum_j |G_ij - M_ij| (so ||H - M||_2 <= rho for every symmetric H in G, a
  symmetric matrix's spectral norm being at most its largest absolute row sum); if M - rho I is
  positive definite (all pivots of an exact LDL^T > 0, Sylvester), every Hessian on X is.

So J is strictly convex on X: x* is a strict local minimiser and the only critical point in X,
and V = J - J(x*) > 0, dV/dt = -||nabla J||^2 < 0 on int X minus x*, so x* is an
asymptotically stable equilibrium of z' = -nabla J(z) (Lyapunov's direct method).  That is a
local statement: whether x* is also J's global minimiser is the business of
:mod:`.rules_global`, whose rules name the same box.
"""
from __future__ import annotations

from flint import arb, arb_mat, fmpq

from bcast.kernel.algebra import ldl_pivots
from bcast.kernel.core import Conclusion, Rejected, number, rule
from bcast.kernel.evaluate import jets
from bcast.kernel.reals import Iv, NotCertain, to_fmpq
from bcast.kernel.rules_c1 import decimal

__all__ = ["krawczyk", "one_zero", "hessian_positive_definite", "hessian_matrix", "box_text", "MAX_DIMENSION"]

#: Coordinates a Krawczyk box may have (the work is dense, m^3).
MAX_DIMENSION = 200


def _key(a, b):
    return (a, b) if a <= b else (b, a)


def hessian_matrix(ctx, box: dict):
    """The interval Hessian over ``box`` as an m x m arb_mat (the jets prove J C^2 around the box)."""
    names = ctx.names
    try:
        jet = jets(ctx.tree.root, box, 2)
    except NotCertain as doubt:
        raise Rejected(f"the Hessian is not enclosed on the box: {doubt}") from None
    m = len(names)
    G = arb_mat(m, m)
    for i, a in enumerate(names):
        for j in range(i, m):
            value = jet.hess.get(_key(a, names[j]))
            if value is None:
                continue
            if not value.bounded:
                raise Rejected("a Hessian entry is unbounded on the box")
            ball = value.ball()
            G[i, j] = ball
            G[j, i] = ball
    return G


def hessian_positive_definite(ctx, box: dict, order=None) -> None:
    """Reject unless every Hessian of J over ``box`` is positive definite (see the module docstring)."""
    G = hessian_matrix(ctx, box)
    m = G.nrows()
    mid = {}
    rows = [arb(0)] * m
    for i in range(m):
        for j in range(i, m):
            entry = G[i, j]
            q = fmpq(*float(entry.mid()).as_integer_ratio()) if entry.mid().is_finite() else None
            if q is None:
                raise Rejected("a Hessian entry does not fit a double")
            error = abs(entry - arb(q)).upper()
            rows[i] += error
            if i != j:
                rows[j] += error
            if q != 0:
                mid[(i, j)] = q
        ctx.tick()
    rho = to_fmpq(max(r.upper() for r in rows)) if m else fmpq(0)
    for i in range(m):
        mid[(i, i)] = mid.get((i, i), fmpq(0)) - rho
    try:
        pivots, _ = ldl_pivots(mid, list(range(m)) if order is None else order)
    except ValueError as error:
        raise Rejected(str(error)) from None
    if not all(p > 0 for p in pivots):
        raise Rejected("the interval Hessian is not shown positive definite on the box (mid - rho I has a pivot <= 0)")


def _parse(ctx, data):
    names = ctx.names
    m = len(names)
    if m > MAX_DIMENSION:
        raise Rejected(f"a Krawczyk box is checked up to {MAX_DIMENSION} coordinates")
    if ctx.task.get("box") is not None:
        raise Rejected("C3 is decided on R^{nN}")
    centre = ctx.point(data.get("centre"), "centre")
    r = number(data.get("radius"))
    if not (fmpq(0) < r <= fmpq(10**6)):
        raise Rejected("the radius must be in (0, 10^6]")
    Y = data.get("Y")
    if not (isinstance(Y, list) and len(Y) == m and all(isinstance(row, list) and len(row) == m for row in Y)):
        raise Rejected("Y must be an m x m matrix of rationals")
    return names, centre, r, Y


def box_text(ctx, data) -> str:
    """The words that name the box (the ``x_star`` fact every rule about it uses)."""
    centre = ctx.point(data.get("centre"), "centre")
    r = number(data.get("radius"))
    return (f"in the box |x - c|_oo <= {decimal(r)} around c = ("
            + ", ".join(decimal(centre[n]) for n in ctx.names) + ")")


def krawczyk(ctx, data) -> tuple:
    """``(box, x_star)`` after the Krawczyk and positive-definiteness tests; cached per bundle."""
    names, centre, r, Y = _parse(ctx, data)
    cache = ctx.__dict__.setdefault("_krawczyk", {})
    key = (tuple(data["centre"]), data["radius"], tuple(tuple(row) for row in Y))
    if key in cache:
        return cache[key]
    box = one_zero(ctx, data)
    hessian_positive_definite(ctx, box)
    result = (box, box_text(ctx, data))
    cache[key] = result
    return result


def one_zero(ctx, data) -> dict:
    """The box X after Krawczyk's test alone: nabla J has exactly one zero in X (no definiteness asked)."""
    names, centre, r, Y = _parse(ctx, data)
    m = len(names)
    box = {n: Iv.of(centre[n] - r, centre[n] + r) for n in names}
    try:
        at = jets(ctx.tree.root, {n: Iv.point(centre[n]) for n in names}, 1)
    except NotCertain as doubt:
        raise Rejected(f"the gradient at the centre is not enclosed: {doubt}") from None
    g = arb_mat(m, 1)
    for i, n in enumerate(names):
        value = at.grad.get(n)
        if value is not None:
            g[i, 0] = value.ball()
    Ym = arb_mat(m, m)
    for i, row in enumerate(Y):
        for j, entry in enumerate(row):
            Ym[i, j] = arb(number(entry))
        ctx.tick()
    G = hessian_matrix(ctx, box)
    YG = Ym * G
    ctx.tick()
    step = Ym * g
    ra = arb(r)
    for i in range(m):
        rho = arb(0)
        for j in range(m):
            rho += abs((1 if i == j else 0) - YG[i, j])
        if not abs(step[i, 0]) + ra * rho < ra:
            raise Rejected(f"Krawczyk's test fails in coordinate {names[i]}: K(X) is not inside the box")
    return box


def box_minimiser(x_star: str) -> list:
    """The local part of C3 for x* (its printed box): the box's only critical point, a nondegenerate strict
    local minimiser, asymptotically stable."""
    first = {"x_star": x_star, "where": x_star}
    facts = {"x_star": x_star, "where": ""}
    return [Conclusion("critical_point_in_box", "holds", first), Conclusion("gradient_zero", "holds", facts),
            Conclusion("minimiser_positive_definite", "holds", facts),
            Conclusion("hessian_nonsingular", "holds", facts),
            Conclusion("asymptotically_stable", "holds", {**facts, "where": "(the critical point in that box)"})]


@rule("c3.krawczyk", "C3",
       "Krawczyk's test: exactly one critical point in a box, the interval Hessian positive definite there")
def c3_krawczyk(data, ctx):
    """x* in the box is the unique critical point there, a strict local minimiser, asymptotically stable."""
    _, x_star = krawczyk(ctx, data)
    return box_minimiser(x_star)
