"""C3 where J is not twice differentiable: a kink at a global minimiser, or a strictly convex C^1 J.

Part of the trusted kernel.

- ``c3.kink-minimiser`` (``minimiser_differentiable`` fails): J >= L on R^{nN}, L the sum of its
  written terms' lower bounds (:func:`.rules_global.term_lower_bound`, ``covers`` as there), and
  J(z) <= L at a rational point z: z is a global minimiser.  The one-sided expansions of
  t -> J(z + t d) and t -> J(z - t d) (:mod:`.series`) have first coefficients that do not cancel,
  so J is not differentiable at z (a differentiable J has D(-d) = -D(d)): a global minimiser of J is
  not an equilibrium of z' = -nabla J(z), and C3 fails.
- ``c3.convex-c1`` (holds): ``methods`` gives each written term as ``polynomial`` (degree <= 2; their
  exact Hessians sum to S0, which must be positive definite), ``positive-part`` (the term is
  c max(u, 0)^k or c max(0, u)^k as written, c > 0 a constant factor, u a polynomial of degree 1,
  k >= 2: convex, as a convex nondecreasing function of an affine form, and C^1), or a convex
  profile of :mod:`.profiles` (as in ``c3.global-convex``).  Then J is C^1 and strictly convex, and
  J >= (a positive definite quadratic) + (affine minorants of the convex terms), so coercive: it has
  one minimiser x*, its only critical point, and V = J - J(x*) has dV/dt = -||nabla J||^2 < 0 off x*:
  x* is the unique global minimiser and asymptotically stable (J need not be C^2, so no Hessian is
  asked for at x*).
"""
from __future__ import annotations

from flint import fmpq

from bcast.kernel.algebra import NotPolynomial, context, ldl_pivots, polynomial, terms
from bcast.kernel.core import Conclusion, Rejected, rule
from bcast.kernel.evaluate import at_point, constant, exact_exponent
from bcast.kernel.profiles import affine_profile, profile_sweep, quadratic_profile
from bcast.kernel.reals import Iv, NotCertain
from bcast.kernel.rules_c1 import canonical, point_text
from bcast.kernel.series import along

__all__ = ["positive_part"]


@rule("c3.kink-minimiser", "C3", "J at its lower bound at a point where its one-sided derivatives do not cancel")
def c3_kink_minimiser(data, ctx):
    from bcast.kernel.rules_global import _covers, _sum_lower

    if ctx.task.get("box") is not None:
        raise Rejected("C3 is decided on R^{nN}")
    z = ctx.point(data.get("z"), "z")
    d = ctx.point(data.get("direction"), "direction")
    if all(v == 0 for v in d.values()):
        raise Rejected("the direction is 0")
    written = terms(ctx.tree.root)
    low = _sum_lower(ctx, written, _covers(data, len(written)))
    if not Iv.point(at_point(ctx.tree.root, z)).hi <= low:
        raise Rejected("J(z) is not shown to reach J's lower bound")
    plus = along(ctx.tree.root, z, d, 1)
    minus = along(ctx.tree.root, z, {k: -v for k, v in d.items()}, 1)
    gap = plus.c[1] + minus.c[1]
    if not (gap > 0 or gap < 0):
        raise Rejected("the one-sided derivatives along d are not shown to differ")
    where = f"(at {point_text(z, ctx.names)}, a global minimiser: the one-sided derivatives along d do not cancel)"
    return [Conclusion("minimiser_differentiable", "fails", {"where": where})]


def positive_part(node):
    """(c, u, k) when the term is c * max(u, 0)**k or max(0, u)**k as written (c a constant), else None."""
    factor, power = fmpq(1), node
    if node.op == "mul" and len(node.args) == 2:
        a, b = node.args
        for const, other in ((a, b), (b, a)):
            if not const.variables():
                value = constant(const)
                if not isinstance(value, fmpq):
                    return None
                factor, power = value, other
                break
    if power.op != "pow" or power.args[0].op != "call" or power.args[0].value != "max" or len(power.args[0].args) != 2:
        return None
    k = exact_exponent(power.args[1])
    first, second = power.args[0].args
    zero = [arg for arg in (first, second) if not arg.variables() and constant(arg) == 0]
    inner = [arg for arg in (first, second) if arg.variables()]
    if k is None or len(zero) != 1 or len(inner) != 1:
        return None
    return factor, inner[0], k


@rule("c3.convex-c1", "C3", "J a sum of convex C^1 terms with a positive definite quadratic part")
def c3_convex_c1(data, ctx):
    if ctx.task.get("box") is not None:
        raise Rejected("C3 is decided on R^{nN}")
    written = terms(ctx.tree.root)
    methods = data.get("methods")
    if not (isinstance(methods, list) and len(methods) == len(written)):
        raise Rejected(f"c3.convex-c1 needs one method per written term ({len(written)})")
    index = ctx.order
    S0 = {}
    for (sign, node), method in zip(written, methods):
        ctx.tick()
        if not node.variables():
            continue
        name = method.get("method") if isinstance(method, dict) else None
        local = sorted(node.variables(), key=index.__getitem__)
        if name == "polynomial":
            try:
                p = sign * polynomial(node, context(local))
            except NotPolynomial as reason:
                raise Rejected(f"polynomial: {reason}") from None
            if p.total_degree() > 2:
                raise Rejected("a polynomial term of degree > 2")
            for i, x in enumerate(local):
                dx = p.derivative(i)
                for j in range(i, len(local)):
                    value = sum(dx.derivative(j).to_dict().values(), fmpq(0))
                    if value != 0:
                        key = tuple(sorted((index[x], index[local[j]])))
                        S0[key] = S0.get(key, fmpq(0)) + value
        elif name == "positive-part":
            found = positive_part(node)
            if found is None or sign < 0:
                raise Rejected("not c max(u, 0)^k with a sign +")
            c, u, k = found
            try:
                degree = polynomial(u, context(local)).total_degree()
            except NotPolynomial:
                degree = None
            if not (c > 0 and k >= 2 and degree == 1):
                raise Rejected("positive-part needs c > 0, k >= 2 and u of degree 1")
        elif name in ("affine", "quadratic") and sign > 0:
            names = canonical(node, index)[1]
            try:
                if name == "affine":
                    g, _ = affine_profile(node, names, method)
                    ok = profile_sweep(ctx, g, None, None, method).nonnegative(2)
                else:
                    g, q0, _ = quadratic_profile(node, names, method)
                    swept = profile_sweep(ctx, g, q0, q0, method)
                    ok = swept.nonnegative(1) and swept.nonnegative(2)
            except NotCertain as doubt:
                raise Rejected(f"a profile is not swept: {doubt}") from None
            if not ok:
                raise Rejected("a profile is not shown convex")
        else:
            raise Rejected("each term must be a quadratic polynomial, a positive part or a convex profile")
    pivots, _ = ldl_pivots(S0, list(range(len(ctx.names))))
    if not all(p > 0 for p in pivots):
        raise Rejected("the quadratic terms' Hessian is not positive definite")
    x_star = "(the minimiser of the strictly convex C^1 J)"
    facts = {"x_star": x_star, "where": x_star}
    return [Conclusion("asymptotically_stable", "holds", facts),
            Conclusion("minimiser_global", "holds", {**facts, "where": "", "unique": "yes"})]
