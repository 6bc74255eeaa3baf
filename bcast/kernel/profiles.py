"""Profile term methods for C1: a term that is a function of one affine form, or of one PSD quadratic form.

Part of the trusted kernel; the methods register in :data:`.rules_c1.TERM_METHODS` and bound one
written term T on all of R^{nN} (``names``: the term's variables, in the order ``c1.terms``
passes them).  Both read T through its maximal polynomial subtrees P
(:func:`.rules_c3.maximal_polynomials`; every variable of T lies in one):

- ``affine`` (data ``a``: rationals, one per name, not all 0; ``b``): u(x) = a.x + b.  Each P is
  a polynomial in u, P(x) = p(u(x)) identically: p is read off P restricted to the line
  x0 + t a/|a|^2 (on which u = t), and the identity is then checked exactly in Q[x].  So
  T(x) = g(u(x)), g the term's tree with each P replaced by p(s) (and ``log(1 + exp(w))``,
  ``log1p(exp(w))`` read as ``softplus(w)``, the same function by definition).  Hence
  nabla^2 T = g''(u) a a^T and |H_ab| <= sup_R |g''| |a_a a_b|; T is C^2 on R^{nN} because g is
  C^2 on R (:func:`.univariate.sweep`).
- ``quadratic`` (data ``q0`` and ``forms``: ``[[coefficients], b_j, w_j]`` with w_j > 0):
  Q(x) = q0 + sum_j w_j r_j(x)^2, r_j = L_j.x + b_j, so Q >= q0 and nabla^2 Q = 2S with
  S = sum_j w_j L_j L_j^T.  Each P is a polynomial in Q (found by a Q-adic expansion along the
  line t L_1, on which Q has degree 2, then checked exactly), so T = g(Q) and
  nabla^2 T = g''(Q) nabla Q nabla Q^T + 2 g'(Q) S.  By Cauchy-Schwarz,
  (d_a Q)^2 = (2 sum_j w_j r_j L_ja)^2 <= 4 (sum_j w_j r_j^2)(sum_j w_j L_ja^2) = 4 (Q - q0) S_aa,
  so |H_ab| <= sup_{s >= q0} (4 sqrt(S_aa S_bb) |(s - q0) g''(s)| + 2 |S_ab| |g'(s)|) (taken region by region
  of the sweep, and never above the sum of the two sups); on the
  diagonal, (d_a Q)^2 = theta 4 (Q - q0) S_aa with theta in [0, 1], so H_aa = 2 S_aa (g'(Q) + 2 theta (Q - q0)
  g''(Q)), affine in theta: |H_aa| <= 2 S_aa sup_{s >= q0} max(|g'(s)|, |g'(s) + 2 (s - q0) g''(s)|) (the
  smaller of the two bounds is taken);
  T is C^2 on R^{nN} because g is C^2 on [q0, oo), which holds every value of Q.

A bound on R^{nN} holds on any box inside it.  Optional data for both: ``R`` (the core half-width, default 16) and ``pieces`` (default 64).
Sweeps are cached per bundle by the profile's structure, so terms of one shape cost one sweep.
"""
from __future__ import annotations

from fractions import Fraction

from flint import arb, fmpq, fmpq_poly

from bcast.kernel import syntax
from bcast.kernel.algebra import NotPolynomial, context, polynomial
from bcast.kernel.core import Rejected, number
from bcast.kernel.rules_c1 import canonical, term_method
from bcast.kernel.rules_c3 import maximal_polynomials
from bcast.kernel.univariate import sweep

__all__ = ["affine_profile", "quadratic_profile", "profile_sweep", "profile_tree", "MAX_PROFILE_DEGREE"]

#: Largest degree of a maximal polynomial subtree that a profile expands.
MAX_PROFILE_DEGREE = 64


def _vector(data, key, names) -> list:
    values = data.get(key)
    if not (isinstance(values, list) and len(values) == len(names)):
        raise Rejected(f"{key} must give one rational per variable of the term")
    return [number(v) for v in values]


def _univariate(p) -> fmpq_poly:
    """An fmpq_mpoly in the one variable t as an fmpq_poly."""
    coeffs: dict = {}
    for monomial, c in p.to_dict().items():
        coeffs[monomial[0]] = c
    top = max(coeffs, default=-1)
    return fmpq_poly([coeffs.get(k, fmpq(0)) for k in range(top + 1)])


def _horner(p: fmpq_poly, u, ring):
    total = ring.constant(fmpq(0))
    for c in reversed(p.coeffs()):
        total = total * u + c
    return total


def _parts(node, names):
    """The maximal polynomial subtrees of the term with their exact polynomials over ``names``."""
    ring = context(names)
    out = []
    for P in maximal_polynomials(node):
        try:
            poly = polynomial(P, ring)
        except NotPolynomial as reason:
            raise Rejected(f"profile: {reason}") from None
        if poly.total_degree() > MAX_PROFILE_DEGREE:
            raise Rejected("profile: a polynomial part of too high a degree")
        out.append((P, poly))
    return ring, out


def _s_tree(p: fmpq_poly):
    """The tree of p(s) (a sum of c_k * s**k)."""
    s = syntax.Node("var", (), "s", 0)
    terms = []
    for k, c in enumerate(p.coeffs()):
        if c == 0:
            continue
        number_node = syntax.Node("num", (), Fraction(int(c.p), int(c.q)), 0)
        if k == 0:
            terms.append(number_node)
            continue
        power = s if k == 1 else syntax.Node("pow", (s, syntax.Node("num", (), Fraction(k), 0)), None, 0)
        terms.append(power if c == 1 else syntax.Node("mul", (number_node, power), None, 0))
    if not terms:
        return syntax.Node("num", (), Fraction(0), 0)
    return terms[0] if len(terms) == 1 else syntax.Node("add", tuple(terms), None, 0)


def _softplus_argument(node):
    """w when ``node`` is log(1 + exp(w)), log(exp(w) + 1) or log1p(exp(w)), else None."""
    if node.op != "call" or len(node.args) != 1:
        return None
    arg = node.args[0]
    if node.value == "log1p" and arg.op == "call" and arg.value == "exp":
        return arg.args[0]
    if node.value == "log" and arg.op == "add" and len(arg.args) == 2:
        for one, other in (arg.args, arg.args[::-1]):
            if one.op == "num" and one.value == 1 and other.op == "call" and other.value == "exp":
                return other.args[0]
    return None


def profile_tree(node, replacements: dict):
    """The term's tree with each node in ``replacements`` (id -> tree) replaced (and softplus read)."""
    memo: dict = {}
    for child in node.walk():
        key = id(child)
        if key in replacements:
            memo[key] = replacements[key]
            continue
        if not child.args:
            memo[key] = child
            continue
        w = _softplus_argument(child)
        if w is not None and id(w) in memo:
            memo[key] = syntax.Node("call", (memo[id(w)],), "softplus", child.pos)
            continue
        memo[key] = syntax.Node(child.op, tuple(memo[id(a)] for a in child.args), child.value, child.pos)
    return memo[id(node)]


def _check_variables(tree):
    if not tree.variables() <= {"s"}:
        raise Rejected("profile: a variable of the term lies outside every polynomial part")


def affine_profile(node, names, data):
    """``(g, a)``: the profile tree in s and the coefficients of u = a.x + b (see the module docstring)."""
    a = _vector(data, "a", names)
    b = number(data.get("b", "0"))
    norm = sum((v * v for v in a), fmpq(0))
    if norm == 0:
        raise Rejected("affine: a = 0")
    ring, parts = _parts(node, names)
    line = context(("t",))
    (t,) = line.gens()
    w = [v / norm for v in a]
    along = [line.constant(-b * wk) + wk * t for wk in w]
    gens = ring.gens()
    u = ring.constant(b)
    for coefficient, x in zip(a, gens):
        u = u + coefficient * x
    replacements = {}
    for P, poly in parts:
        p = _univariate(poly.compose(*along, ctx=line))
        if _horner(p, u, ring) != poly:
            raise Rejected("affine: a polynomial part of the term is not a polynomial in a.x + b")
        replacements[id(P)] = _s_tree(p)
    g = profile_tree(node, replacements)
    _check_variables(g)
    return g, a


def _forms(data, names):
    forms = data.get("forms")
    if not (isinstance(forms, list) and forms and len(forms) <= 4 * len(names) + 4):
        raise Rejected("quadratic: forms must be a nonempty list of [coefficients, b, w]")
    out = []
    for form in forms:
        if not (isinstance(form, list) and len(form) == 3):
            raise Rejected("quadratic: a form is [coefficients, b, w]")
        L = _vector({"L": form[0]}, "L", names)
        b, weight = number(form[1]), number(form[2])
        if not weight > 0:
            raise Rejected("quadratic: a weight must be > 0")
        out.append((L, b, weight))
    return out


def quadratic_profile(node, names, data):
    """``(g, q0, S)``: the profile tree in s, Q's lower bound and S = sum w_j L_j L_j^T (dict by name pairs)."""
    q0 = number(data.get("q0", "0"))
    forms = _forms(data, names)
    ring, parts = _parts(node, names)
    gens = ring.gens()
    Q = ring.constant(q0)
    for L, b, weight in forms:
        r = ring.constant(b)
        for coefficient, x in zip(L, gens):
            r = r + coefficient * x
        Q = Q + weight * r * r
    first = forms[0][0]
    if all(v == 0 for v in first):
        raise Rejected("quadratic: the first form has no variable")
    line = context(("t",))
    (t,) = line.gens()
    q = _univariate(Q.compose(*[v * t for v in first], ctx=line))
    replacements = {}
    for P, poly in parts:
        rest = _univariate(poly.compose(*[v * t for v in first], ctx=line))
        coeffs = []
        for _ in range(MAX_PROFILE_DEGREE + 1):
            if rest.degree() < 0:
                break
            rest, remainder = divmod(rest, q)
            if remainder.degree() > 0:
                raise Rejected("quadratic: a polynomial part of the term is not a polynomial in Q")
            coeffs.append(remainder.coeffs()[0] if remainder.degree() == 0 else fmpq(0))
        p = fmpq_poly(coeffs)
        if _horner(p, Q, ring) != poly:
            raise Rejected("quadratic: a polynomial part of the term is not a polynomial in Q")
        replacements[id(P)] = _s_tree(p)
    g = profile_tree(node, replacements)
    _check_variables(g)
    S = {}
    for i, a in enumerate(names):
        for j in range(i, len(names)):
            value = sum((w * L[i] * L[j] for L, _, w in forms), fmpq(0))
            if value != 0:
                S[(a, names[j])] = value
    return g, q0, S


def _options(data):
    R = number(data.get("R", "16"))
    pieces = data.get("pieces", 64)
    if not (isinstance(pieces, int) and 1 <= pieces <= 1024):
        raise Rejected("pieces must be an integer 1..1024")
    if not (fmpq(1) <= R <= fmpq(10**4)):
        raise Rejected("R must be in [1, 10^4]")
    return R, pieces


def profile_sweep(ctx, g, lo, weight, data):
    """The sweep of g over R (lo None) or [lo, oo), cached per bundle by g's structure."""
    R, pieces = _options(data)
    cache = ctx.__dict__.setdefault("_profile_sweeps", {})
    key = (canonical(g, {})[0], lo, weight, R, pieces)
    if key not in cache:
        if len(cache) > 10_000:
            cache.clear()
        cache[key] = sweep(g, lo, None, R=R, pieces=pieces, weight=weight, ctx=ctx)
    return cache[key]


def _finite(value, what):
    if isinstance(value, float):
        raise Rejected(f"{what} is not bounded")
    return value


@term_method("affine")
def _affine(node, names, box, data, ctx):
    g, a = affine_profile(node, names, data)
    bound = _finite(profile_sweep(ctx, g, None, None, data).sup_abs(2), "sup |g''| over R")
    out = {}
    for i, x in enumerate(names):
        for j in range(i, len(names)):
            if a[i] != 0 and a[j] != 0:
                out[(x, names[j])] = bound * arb(abs(a[i] * a[j]))
    return out


@term_method("quadratic")
def _quadratic(node, names, box, data, ctx):
    g, q0, S = quadratic_profile(node, names, data)
    swept = profile_sweep(ctx, g, q0, q0, data)
    curvature = _finite(swept.sup_abs(3), "sup |(s - q0) g''(s)| over s >= q0")
    slope = _finite(swept.sup_abs(1), "sup |g'(s)| over s >= q0")
    same = _diagonal_sup(swept)
    out = {}
    for i, x in enumerate(names):
        for j in range(i, len(names)):
            y = names[j]
            diagonal = S.get((x, x), fmpq(0)) * S.get((y, y), fmpq(0))
            value = 4 * arb(diagonal).sqrt() * curvature + 2 * arb(abs(S.get((x, y), fmpq(0)))) * slope
            pointwise = _pointwise_sup(swept, 4 * arb(diagonal).sqrt(), 2 * arb(abs(S.get((x, y), fmpq(0)))))
            if pointwise is not None and pointwise < value:
                value = pointwise
            if x == y and same is not None:
                tighter = 2 * arb(S.get((x, x), fmpq(0))) * same
                value = tighter if tighter < value else value
            if diagonal != 0 or S.get((x, y), fmpq(0)) != 0:
                out[(x, y)] = value
    return out


def _pointwise_sup(swept, weight_curvature, weight_slope):
    """sup over s >= q0 of weight_curvature |(s - q0) g''(s)| + weight_slope |g'(s)|, region by region (the sup of
    the sum, never above the sum of the sups), or None."""
    best = arb(0)
    for region in swept.regions:
        v, g1 = region.values[3].magnitude(), region.values[1].magnitude()
        if isinstance(v, float) or isinstance(g1, float):
            return None
        total = weight_curvature * v + weight_slope * g1
        best = total if total > best else best
    return best


def _diagonal_sup(swept):
    """sup over s >= q0 of max(|g'(s)|, |g'(s) + 2 (s - q0) g''(s)|), region by region (an arb, or None)."""
    best = arb(0)
    for region in swept.regions:
        g1, v = region.values[1], region.values[3]
        for m in (g1.magnitude(), (g1 + v + v).magnitude()):
            if isinstance(m, float):
                return None
            best = m if m > best else best
    return best
