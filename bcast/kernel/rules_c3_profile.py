"""C3 of a J that is a function of one positive definite quadratic form: J = g(Q).

Part of the trusted kernel.  ``c3.profile``: the whole written J is a quadratic profile
(:func:`.profiles.quadratic_profile`: every maximal polynomial part a polynomial in
Q = q0 + sum_j w_j (L_j.x + b_j)^2, checked exactly), with S = sum_j w_j L_j L_j^T positive
definite (exact LDL^T).  Then Q is strictly convex with the one minimiser
x_q = -S^-1 sum_j w_j b_j L_j (exact) and Q(R^{nN}) = [Q_min, oo), Q_min = Q(x_q); g is swept over
[q0, oo) >= Q's range (:func:`.profiles.profile_sweep`: enclosures of g, g' by pieces and a tail
envelope, which also prove g C^2 there).

- **holds**: g' > 0 on (q0, oo): on the sweep (on its first piece, g'' > 0 and g'(q0) >= 0 will
  do), or, for g = P/D rational as written, exactly: D has no real root >= q0 and the numerator
  P'D - PD' of g' none > q0, and is positive beyond them.  Then J(x) = g(Q(x)) > g(Q_min) = J(x_q) for x != x_q: x_q is
  the unique global minimiser; grad J = 2 g'(Q) S (x - x_q) vanishes only there, so V = J - J(x_q)
  is a strict Lyapunov function: x_q is asymptotically stable.
- **fails** (``each_minimiser_stable``, at least 2 coordinates): g(t1) < g(Q_min) at a rational
  t1 > Q_min, and the sweep's tail (s >= T) has g > g(t1).  g attains its minimum over [Q_min, oo)
  on [Q_min, T], at some t* > Q_min; J's global minimisers are the points of the ellipsoid
  Q = t* (nonempty, of dimension >= 1), none of which is isolated.
"""
from __future__ import annotations

from flint import fmpq, fmpq_mat, fmpq_poly

from bcast.kernel.algebra import ldl_pivots
from bcast.kernel.core import Conclusion, Rejected, number, rule
from bcast.kernel.evaluate import at_point, exact_exponent, jets
from bcast.kernel.profiles import _forms, profile_sweep, quadratic_profile
from bcast.kernel.reals import Iv, NotCertain, to_fmpq
from bcast.kernel.rules_c1 import point_text
from bcast.kernel.rules_c3_line import real_roots

__all__ = ["form_minimum"]


def form_minimum(ctx, data):
    """``(g, q0, x_q, Q_min)`` for the profile J = g(Q) with S positive definite (see the module docstring)."""
    names = list(ctx.names)
    if ctx.task.get("box") is not None:
        raise Rejected("C3 is decided on R^{nN}")
    g, q0, S = quadratic_profile(ctx.tree.root, names, data)
    m = len(names)
    pivots, _ = ldl_pivots({(names.index(a), names.index(b)): v for (a, b), v in S.items()}, list(range(m)))
    if not all(p > 0 for p in pivots):
        raise Rejected("the form's matrix S is not positive definite")
    forms = _forms(data, names)
    A = fmpq_mat(m, m)
    for (a, b), v in S.items():
        A[names.index(a), names.index(b)] = v
        A[names.index(b), names.index(a)] = v
    rhs = fmpq_mat(m, 1, [-sum((w * bj * L[i] for L, bj, w in forms), fmpq(0)) for i in range(m)])
    x_q = A.solve(rhs)
    point = [x_q[i, 0] for i in range(m)]
    q_min = q0 + sum((w * (sum((L[i] * point[i] for i in range(m)), fmpq(0)) + bj) ** 2 for L, bj, w in forms),
                     fmpq(0))
    return g, q0, dict(zip(names, point)), q_min


def _rational_function(g):
    """(P, D) with g = P/D as written (numbers, s, +, -, *, /, integer powers), or None."""
    done = {}
    for node in g.walk():
        op = node.op
        if op == "num":
            value = (fmpq_poly([fmpq(node.value.numerator, node.value.denominator)]), fmpq_poly([1]))
        elif op == "var":
            value = (fmpq_poly([0, 1]), fmpq_poly([1]))
        elif op in ("add", "mul", "neg", "div", "pow"):
            args = [done[id(c)] for c in node.args]
            if op == "add":
                value = args[0]
                for p, d in args[1:]:
                    value = (value[0] * d + p * value[1], value[1] * d)
            elif op == "mul":
                value = args[0]
                for p, d in args[1:]:
                    value = (value[0] * p, value[1] * d)
            elif op == "neg":
                value = (-args[0][0], args[0][1])
            elif op == "div":
                if args[1][0] == 0:
                    return None
                value = (args[0][0] * args[1][1], args[0][1] * args[1][0])
            else:
                e = exact_exponent(node.args[1])
                if e is None or e.q != 1 or abs(e) > 64:
                    return None
                p, d = args[0]
                value = (p ** int(e.p), d ** int(e.p)) if e >= 0 else (d ** int(-e.p), p ** int(-e.p))
        else:
            return None
        if value[0].degree() > 256 or value[1].degree() > 256:
            return None
        done[id(node)] = value
    return done[id(g)]


def _increasing_rational(g, q0) -> bool:
    """g = P/D rational with D != 0 on [q0, oo) and g' = (P'D - PD')/D^2 > 0 on (q0, oo), decided exactly
    (the real roots of D and of P'D - PD' isolated, :func:`.rules_c3_line.real_roots`)."""
    found = _rational_function(g)
    if found is None:
        return False
    P, D = found
    if D == 0 or D(q0) == 0 or (D.degree() > 0 and any(r.upper() >= q0 for r in real_roots(D))):
        return False
    N = P.derivative() * D - P * D.derivative()
    if N == 0:
        return False
    roots = real_roots(N) if N.degree() > 0 else []
    if any(not (r.upper() < q0 or (r.lower() <= q0 <= r.upper() and N(q0) == 0)) for r in roots):
        return False
    probe = q0 + 1 + max((abs(to_fmpq(r.upper())) for r in roots), default=fmpq(0))
    return N(probe) > 0


def _slope_at_q0(g, q0):
    try:
        return jets(g, {"s": Iv.point(q0)}, 1).grad.get("s", Iv.point(fmpq(0)))
    except NotCertain as doubt:
        raise Rejected(f"g' is not enclosed at q0: {doubt}") from None


def _g_at(g, s: fmpq):
    try:
        return Iv.point(at_point(g, {"s": s}))
    except (NotCertain, ArithmeticError) as doubt:
        raise Rejected(f"g is not evaluated at {s}: {doubt}") from None


@rule("c3.profile", "C3", "J = g(Q) with Q a positive definite quadratic form: g increasing, or lower inside Q's range")
def c3_profile(data, ctx):
    g, q0, x_q, q_min = form_minimum(ctx, data)
    try:
        swept = profile_sweep(ctx, g, q0, q0, data)
    except NotCertain as doubt:
        raise Rejected(f"g is not swept over [q0, oo): {doubt}") from None
    if "t1" not in data:
        first, rest = swept.regions[0], swept.regions[1:]
        if not (_increasing_rational(g, q0) or (all(region.positive[1] for region in rest) and (
                first.positive[1] or (first.positive[2] and _slope_at_q0(g, q0).lo >= 0)))):
            raise Rejected("g' > 0 on (q0, oo) is not shown")
        where = f"at {point_text(x_q, ctx.names)}"
        facts = {"x_star": where, "where": where}
        return [Conclusion("asymptotically_stable", "holds", facts),
                Conclusion("minimiser_global", "holds", {**facts, "where": "", "unique": "yes"})]
    if len(ctx.names) < 2:
        raise Rejected("a level set of Q is a continuum only in two or more coordinates")
    t1 = number(data.get("t1"))
    low = _g_at(g, t1)
    if not (t1 > q_min and low.hi < _g_at(g, q_min).lo):
        raise Rejected("g(t1) < g(Q_min) at some t1 > Q_min is not shown")
    tail = swept.regions[-1]
    if not (tail.what[0] == "tail" and tail.values[0].lo > low.hi):
        raise Rejected("g > g(t1) on the sweep's tail is not shown")
    where = (f"(J = g(Q) with g(t1) < g(Q_min) at t1 = {t1} and g larger on the tail: g's minimum over Q's range "
             "is at some t* > Q_min, and every point of the ellipsoid Q = t* is a global minimiser, none isolated)")
    return [Conclusion("each_minimiser_stable", "fails", {"where": where})]
