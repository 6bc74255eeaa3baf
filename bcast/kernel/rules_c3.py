"""The kernel's rules for C3: x* is an asymptotically stable equilibrium of z' = -nabla J(z) (x* J's minimiser).

- ``c3.quadratic`` (holds): every written term is a polynomial of degree <= 2, so J is quadratic
  with the exact constant Hessian H; all pivots of an exact LDL^T of H are > 0 (positive definite,
  Sylvester), and nabla J(x*) = 0 exactly at the given rational x*.  A strictly convex quadratic
  has x* as its only critical point and unique global minimiser; -H is Hurwitz, so x* is
  (globally) asymptotically stable.
- ``c3.quadratic-direction`` (fails): J quadratic as above and a rational v with v^T H v < 0, or
  with H v = 0 and nabla J . v != 0: then J(x0 + t v) -> -oo, so J has no minimiser.
- ``c3.invariant-direction`` (fails): a rational v != 0 such that every maximal polynomial subtree
  P of the written tree satisfies P(x + t v) = P(x) identically (exact polynomial identity in
  x and t).  Then J(x + t v) = J(x) wherever J is defined: equilibria come in lines x* + t v, so
  none is isolated, and none is asymptotically stable.
- ``c3.forms`` (holds): J = P + sum_k c_k Q_k^(e_k) with P, Q_k polynomials as written, c_k > 0,
  e_k > 1/2 rational; at the rational x*: P(x* + y) = P(x*) + y^T S_0 y, Q_k(x* + y) = y^T S_k y
  (exact identities), S_k PSD and S_0 + sum S_k positive definite (exact LDL^T).  Then
  J - J(x*) > 0 for x != x*, and <nabla J(x* + y), y> = 2 y^T S_0 y + sum 2 e_k c_k (y^T S_k y)^e_k
  > 0 for y != 0 (Euler's identity): x* is the only critical point and the unique global
  minimiser, and V = J - J(x*) is a strict Lyapunov function (Lyapunov's direct method).
"""
from __future__ import annotations

from flint import fmpq

from bcast.kernel.algebra import NotPolynomial, context, ldl_pivots, polynomial, terms
from bcast.kernel.core import Conclusion, Rejected, rational_text, rule
from bcast.kernel.evaluate import constant, exact_exponent
from bcast.kernel.rules_c1 import point_text

__all__ = ["quadratic_parts"]


def _order(data, ctx):
    order = data.get("order")
    if order is None:
        return list(ctx.names)
    if not (isinstance(order, list) and sorted(order) == sorted(ctx.names)):
        raise Rejected("the elimination order must be a permutation of the coordinates")
    return order


def quadratic_parts(ctx):
    """``(H, g, c)`` of the quadratic J = 1/2 x^T H x + g.x + c, exactly, from its written terms; H sparse."""
    H: dict = {}
    g: dict = {}
    c = fmpq(0)
    for sign, node in terms(ctx.tree.root):
        ctx.tick()
        names = sorted(node.variables(), key=ctx.order.__getitem__)
        if not names:
            value = constant(node)
            if not isinstance(value, fmpq):
                raise Rejected("an irrational constant term")
            c += sign * value
            continue
        ring = context(names)
        try:
            p = sign * polynomial(node, ring)
        except NotPolynomial as reason:
            raise Rejected(f"not a quadratic: {reason}") from None
        if p.total_degree() > 2:
            raise Rejected("not a quadratic: a term of degree > 2")
        zero = [fmpq(0)] * len(names)
        c += p(*zero)
        for a, name in enumerate(names):
            da = p.derivative(a)
            g[name] = g.get(name, fmpq(0)) + da(*zero)
            for b in range(a, len(names)):
                value = sum(da.derivative(b).to_dict().values(), fmpq(0))
                if value != 0:
                    key = (name, names[b])
                    H[key] = H.get(key, fmpq(0)) + value
    return H, g, c


def _gradient(H, g, x):
    grad = dict(g)
    for (a, b), v in H.items():
        grad[a] = grad.get(a, fmpq(0)) + v * x[b]
        if a != b:
            grad[b] = grad.get(b, fmpq(0)) + v * x[a]
    return grad


def _where(point, ctx) -> str:
    return "at " + point_text(point, ctx.names)


def _stable_minimiser(where: str, unique: bool):
    facts = {"x_star": where, "where": where}
    return [Conclusion("critical_points_found", "holds", facts), Conclusion("gradient_zero", "holds", facts),
            Conclusion("asymptotically_stable", "holds", facts),
            Conclusion("minimiser_global", "holds", {**facts, "unique": "yes" if unique else "no"})]


@rule("c3.quadratic", "C3",
       "quadratic J, exact LDL^T of its constant Hessian with pivots > 0, exact x*")
def c3_quadratic(data, ctx):
    H, g, _ = quadratic_parts(ctx)
    x = ctx.point(data.get("x_star"), "x_star")
    pivots, _ = ldl_pivots(H, _order(data, ctx))
    if not all(p > 0 for p in pivots):
        raise Rejected("the Hessian is not positive definite (a pivot <= 0)")
    if any(v != 0 for v in _gradient(H, g, x).values()):
        raise Rejected("nabla J(x*) != 0")
    where = _where(x, ctx)
    facts = {"x_star": where, "where": where}
    return _stable_minimiser(where, True) + [Conclusion("minimiser_positive_definite", "holds", facts),
                                             Conclusion("hessian_nonsingular", "holds", facts)]


@rule("c3.quadratic-direction", "C3",
       "quadratic J unbounded below along an exact direction")
def c3_quadratic_direction(data, ctx):
    H, g, _ = quadratic_parts(ctx)
    v = ctx.point(data.get("direction"), "direction")
    Hv = _gradient(H, {}, v)
    curvature = sum((Hv.get(a, fmpq(0)) * v[a] for a in ctx.names), fmpq(0))
    slope = sum((g.get(a, fmpq(0)) * v[a] for a in ctx.names), fmpq(0))
    if curvature < 0:
        why = f"(v^T H v = {rational_text(curvature)} < 0 along v: {point_text(v, ctx.names)})"
    elif all(value == 0 for value in Hv.values()) and slope != 0:
        why = f"(H v = 0 and nabla J . v = {rational_text(slope)} != 0 along v: {point_text(v, ctx.names)})"
    else:
        raise Rejected("J is bounded below along v")
    return [Conclusion("minimiser_global", "fails", {"where": why})]


def _is_polynomial(node, memo) -> bool:
    key = id(node)
    if key not in memo:
        op = node.op
        if op in ("num", "var"):
            memo[key] = True
        elif op in ("add", "mul", "neg"):
            memo[key] = all(_is_polynomial(c, memo) for c in node.args)
        elif op == "div":
            divisor = constant(node.args[1]) if not node.args[1].variables() else None
            memo[key] = isinstance(divisor, fmpq) and divisor != 0 and _is_polynomial(node.args[0], memo)
        elif op == "pow":
            e = exact_exponent(node.args[1])
            memo[key] = e is not None and e.q == 1 and e >= 0 and _is_polynomial(node.args[0], memo)
        else:
            memo[key] = False
    return memo[key]


def maximal_polynomials(root) -> list:
    """The maximal polynomial subtrees that contain variables (every variable leaf lies in one)."""
    memo: dict = {}
    found, seen, stack = [], set(), [root]
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if _is_polynomial(node, memo):
            if node.variables():
                found.append(node)
            continue
        stack.extend(node.args)
    return found


@rule("c3.invariant-direction", "C3",
       "J(x + t v) = J(x) by exact polynomial identities")
def c3_invariant_direction(data, ctx):
    v = ctx.point(data.get("direction"), "direction")
    if all(value == 0 for value in v.values()):
        raise Rejected("the direction is 0")
    for node in maximal_polynomials(ctx.tree.root):
        ctx.tick()
        names = sorted(node.variables(), key=ctx.order.__getitem__)
        if all(v[n] == 0 for n in names):
            continue
        ring = context(names + ["t__"])
        p = polynomial(node, ring)
        gens = ring.gens()
        shifted = p.compose(*[gens[k] + v[n] * gens[-1] for k, n in enumerate(names)], gens[-1])
        if shifted != p:
            raise Rejected("a polynomial part of J changes along the direction")
    why = f"(J(x + t v) = J(x) for v: {point_text(v, ctx.names)}, so every equilibrium lies on a line of equilibria)"
    return [Conclusion("asymptotically_stable", "fails", {"where": why})]


def _form(sign, node):
    """``(c, base, e)`` for a term written c * B**e or B**e (c a rational constant, e a rational constant), else None."""
    factor, power = fmpq(1), node
    if node.op == "mul" and len(node.args) == 2:
        a, b = node.args
        for const, other in ((a, b), (b, a)):
            if not const.variables() and other.op == "pow":
                value = constant(const)
                if isinstance(value, fmpq):
                    factor, power = value, other
                    break
    if power.op != "pow":
        return None
    e = exact_exponent(power.args[1])
    if e is None:
        return None
    return sign * factor, power.args[0], e


def _as_form(base_poly, e, ring, x, names):
    """``(S, e')``: the term is c (y^T S y)^(e') around x*: B a PSD quadratic form in y = x - x*, or B linear
    in y with e even (then B^e = (B^2)^(e/2)); else None."""
    shifted = _shifted(base_poly, ring, x)
    degrees = {sum(m) for m in shifted.to_dict()}
    if degrees == {2}:
        return _quadratic_form(shifted, names, "the base of a form"), e
    if degrees == {1} and e.q == 1 and int(e.p) % 2 == 0:
        return _quadratic_form(shifted * shifted, names, "the square of a linear base"), e / 2
    return None


def _shifted(p, ring, x):
    gens = ring.gens()
    return p.compose(*[gens[k] + x[n] for k, n in enumerate(ring.names())])


def _quadratic_form(q, names, what: str) -> dict:
    """The matrix of a homogeneous quadratic polynomial (keys (a, b), a <= b); rejects any other degree."""
    S: dict = {}
    for monomial, coefficient in q.to_dict().items():
        if sum(monomial) != 2:
            raise Rejected(f"{what} is not a homogeneous quadratic in x - x*")
        idx = [k for k, e in enumerate(monomial) for _ in range(e)]
        a, b = names[idx[0]], names[idx[1]]
        S[(a, b)] = S.get((a, b), fmpq(0)) + (coefficient if a != b else coefficient * 2)
    return S


@rule("c3.forms", "C3",
       "J - J(x*) a sum of powers of PSD forms in x - x* (Lyapunov's direct method)")
def c3_forms(data, ctx):
    names = list(ctx.names)
    if len(names) > 60:
        raise Rejected("c3.forms is checked up to 60 coordinates")
    x = ctx.point(data.get("x_star"), "x_star")
    ring = context(names)
    polynomial_part = ring.constant(fmpq(0))
    total: dict = {}
    forms = 0
    for sign, node in terms(ctx.tree.root):
        ctx.tick()
        form = _form(sign, node)
        found = None
        if form is not None and form[0] > 0 and form[2] > fmpq(1, 2):
            try:
                found = _as_form(polynomial(form[1], ring), form[2], ring, x, names)
            except NotPolynomial:
                found = None
        if found is None:
            try:
                polynomial_part = polynomial_part + sign * polynomial(node, ring)
            except NotPolynomial as reason:
                raise Rejected(f"a term that is neither a polynomial nor c * Q**e with Q a PSD form: {reason}") \
                    from None
            continue
        S, e = found
        if not e > fmpq(1, 2):
            raise Rejected("a form needs an exponent > 1/2")
        pivots, psd = ldl_pivots(S, names)
        if not (psd and all(p >= 0 for p in pivots)):
            raise Rejected("the base of a form is not positive semidefinite")
        for key, value in S.items():
            total[key] = total.get(key, fmpq(0)) + value
        forms += 1
    shifted = _shifted(polynomial_part, ring, x)
    level = shifted.to_dict().get(tuple([0] * len(names)), fmpq(0))
    S0 = _quadratic_form(shifted - level, names, "the polynomial part") if len(shifted - level) else {}
    for key, value in S0.items():
        total[key] = total.get(key, fmpq(0)) + value
    pivots, psd0 = ldl_pivots(S0, names)
    if not (psd0 and all(p >= 0 for p in pivots)):
        raise Rejected("the polynomial part is not a PSD quadratic around x*")
    pivots, _ = ldl_pivots(total, names)
    if not all(p > 0 for p in pivots):
        raise Rejected("the forms together are not positive definite")
    return _stable_minimiser(_where(x, ctx), True)
