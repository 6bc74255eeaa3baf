"""C3 of a J of one variable s: every critical point located, classified, and the global minimisers among them.

Part of the trusted kernel.  Each rule reads J as written; with :mod:`.rules_separable` they
decide every part of J that lives in one variable.  A global minimiser of a C^1 function on R is
a critical point; in one variable a strict local minimiser that is an isolated critical point is
an asymptotically stable equilibrium of z' = -J'(z) (V = J - J(x*) > 0 and dV/dt = -J'^2 < 0
beside it), and so is a critical point with J'' > 0.  Each rule finds a finite set of candidate
minima that holds every global minimiser: the minima whose enclosure of J reaches down to the
least upper end U among them (J's minimum is <= U).  When every candidate is such a minimum, every
global minimiser is asymptotically stable ("each one must be", docs/readings.md: c3-minimiser).

- ``c3.polynomial-line``: J as written is a polynomial p(s) once each quotient A/B of polynomials
  with B dividing A exactly is replaced by A/B (an exact identity where B != 0; J is undefined
  where a divisor B is 0: the *holes*, finitely many).  Odd degree, or a negative leading
  coefficient: J is unbounded below (holes do not change that): no global minimiser.  Else p is
  coercive and attains its minimum at a critical point.  The real roots of p' are isolated by
  python-flint's ``fmpz_poly.complex_roots`` (arb's certified isolation: disjoint enclosures, the
  real roots with imaginary part exactly 0); the sign of p' between them is exact (p' at
  rationals), so each root is a strict local minimum, maximum or neither.  A candidate is a hole
  when it is a root of gcd(p', B) (exact).  No candidate a hole: J's global minimisers are p's,
  each asymptotically stable.  Every candidate a hole: p > min p on J's domain, whose infimum
  min p is approached at a hole and not attained: J has no global minimiser.
- ``c3.line`` (data ``cuts``, rationals c_0 < ... < c_K, c_0 <= -1 <= 1 <= c_K; or ``period``:
  the cuts start a period [c_0, c_0 + 2 pi]): on each piece [c_i, c_i+1] the interval jets
  enclose J' and J'' (and prove J C^2 there); a piece is monotone (J' excludes 0), or holds exactly
  one critical point (J'' excludes 0 and J' has opposite signs at its ends, exactly or by balls):
  a minimum when J'' > 0, a maximum when J'' < 0; otherwise it is rejected.  The tails s <= c_0 and
  s >= c_K are read by the envelopes of :func:`.univariate.tail_jets` and by the interval jets
  over the half-line itself (both valid; their intersection is taken).
  * no critical point at all (J' != 0 on every piece and tail, one sign): no equilibrium, no
    global minimiser; with J' of that sign on every piece but only >= 0 (<= 0) on a tail, J is
    monotone, strictly on the core: a global minimiser x, if any, lies on a tail where J is
    constant between x and the tail's end at infinity, so it is not isolated;
  * J -> -oo on a tail (a growing envelope with a negative coefficient): J is unbounded below;
  * else, with U the least upper end of J over the minimum pieces (min J <= U), each tail holds
    no global minimiser: J > U on it, or J' >= 0 on the right tail (<= 0 on the left one) with
    J' != 0 at its cut, so J(s) >= J(c_K) > min J there.  J's minimum over R is then attained in
    (c_0, c_K) at a critical point: the candidates above;
  * ``period``: J(s + 2 pi) = J(s) is checked on the tree (:func:`periodic`); every point of R is
    a translate of one of [c_0, c_0 + 2 pi], so every global minimiser is a translate of a
    candidate: infinitely many, each asymptotically stable.
- ``c3.periodic-composition``: J = A h(P(s)) + B as written (h = sin or cos, A != 0 and B
  constants, P a nonconstant polynomial with rational coefficients).  A h(t) >= -|A| with equality
  exactly on t0 + 2 pi Z (t0 = -pi/2, pi/2, pi or 0 by h and the sign of A), where its second
  derivative is |A|.  P(R) is an unbounded interval, so J attains -|A| + B, at every s with
  P(s) in t0 + 2 pi Z, where J'' = |A| P'(s)^2.  At each real root c of P' (isolated as above)
  the ball (P(c) - t0) / (2 pi) lies strictly between two integers, so P' != 0 at every global
  minimiser: each has J'' > 0 (infinitely many, each asymptotically stable).
"""
from __future__ import annotations

from fractions import Fraction

from flint import arb, fmpq, fmpq_poly, fmpz_poly

from bcast.kernel import syntax
from bcast.kernel.algebra import NotPolynomial, context, polynomial, terms
from bcast.kernel.core import Conclusion, Rejected, number, rule
from bcast.kernel.evaluate import constant, exact_exponent, jets
from bcast.kernel.profiles import profile_tree
from bcast.kernel.reals import Iv, NotCertain, to_fmpq
from bcast.kernel.rules_c1 import decimal
from bcast.kernel.univariate import tail_jets

__all__ = ["one_variable", "real_roots", "horner", "periodic", "minima_conclusions", "line_tree"]

#: Pieces of one line cover, and the largest degree a polynomial line is read to.
MAX_PIECES, MAX_DEGREE = 4096, 200


def one_variable(ctx) -> str:
    if len(ctx.names) != 1:
        raise Rejected("this rule reads a J of one variable (a part of J in one variable)")
    if ctx.task.get("box") is not None:
        raise Rejected("C3 is decided on R^{nN}")
    return ctx.names[0]


def horner(p: fmpq_poly, x: arb) -> arb:
    total = arb(0)
    for c in reversed(p.coeffs()):
        total = total * x + arb(c)
    return total


def real_roots(p: fmpq_poly) -> list:
    """The real roots of p (nonzero), ascending, as disjoint arb balls (arb's certified isolation)."""
    found = []
    for root, _ in fmpz_poly(p.numer()).complex_roots():
        if root.imag.is_exact() and root.imag == 0:
            found.append(root.real)
    found.sort(key=lambda r: float(r.mid()))
    for left, right in zip(found, found[1:]):
        if not left.upper() < right.lower():
            raise Rejected("two real roots are not separated")
    return found


def _between(balls) -> list:
    """Rationals left of, between and right of the sorted disjoint balls."""
    if not balls:
        return [fmpq(0)]
    ends = [to_fmpq(b.lower()) for b in balls], [to_fmpq(b.upper()) for b in balls]
    points = [ends[0][0] - 1]
    points += [(hi + lo) / 2 for hi, lo in zip(ends[1][:-1], ends[0][1:])]
    return points + [ends[1][-1] + 1]


def _interval_text(ball) -> str:
    lo, hi = to_fmpq(ball.lower()), to_fmpq(ball.upper())
    return decimal(lo) if lo == hi else ball.str(12)


def minima_conclusions(name, minima, how: str, several=False):
    """The conclusions for candidates ``minima`` = [(interval text, J ball)], each an asymptotically stable minimum."""
    upper = min(value.upper() for _, value in minima)
    candidates = [where for where, value in minima if value.lower() <= upper]
    if len(candidates) == 1 and not several:
        x_star = f"(the critical point {name} in {candidates[0]}{how})"
        return [Conclusion("asymptotically_stable", "holds", {"x_star": x_star, "where": x_star}),
                Conclusion("minimiser_global", "holds", {"x_star": x_star, "where": "", "unique": "yes"})]
    shown = ", ".join(candidates[:4]) + (", ..." if len(candidates) > 4 else "")
    x_star = f"(a global minimiser; every one is {name} in {shown}{how}, a strict minimum)"
    return [Conclusion("asymptotically_stable", "holds", {"x_star": x_star, "where": x_star}),
            Conclusion("minimiser_global", "holds", {"x_star": x_star, "where": "", "unique": "no"}),
            Conclusion("each_minimiser_stable", "holds", {"where": "(each is a strict local minimum and an isolated "
                                                                   "critical point)"})]


def _no_minimiser(why: str):
    return [Conclusion("minimiser_global", "fails", {"where": f"({why})"})]


# ------------------------------------------------------------------ polynomial lines


def _rewritten(node, ring, divisors, memo):
    """The tree as a polynomial of ``ring``, each exact quotient by a polynomial replaced; divisors collected."""
    key = id(node)
    if key in memo:
        return memo[key]
    if node.op == "div" and node.args[1].variables():
        top = _rewritten(node.args[0], ring, divisors, memo)
        bottom = _rewritten(node.args[1], ring, divisors, memo)
        quotient, remainder = divmod(top, bottom)
        if remainder != 0:
            raise Rejected("a quotient by a polynomial that does not divide exactly")
        divisors.append(bottom)
        result = quotient
    elif node.op in ("add", "mul", "neg", "pow", "div") or not node.args:
        if node.op == "pow" and node.variables():
            e = exact_exponent(node.args[1])
            if e is None or e.q != 1 or e < 0 or e > MAX_DEGREE:
                raise Rejected("a power that is not a small nonnegative integer")
            result = _rewritten(node.args[0], ring, divisors, memo) ** int(e.p)
        elif node.args and node.variables():
            parts = [_rewritten(child, ring, divisors, memo) for child in node.args]
            if node.op == "add":
                result = sum(parts[1:], parts[0])
            elif node.op == "mul":
                result = parts[0]
                for part in parts[1:]:
                    result = result * part
            elif node.op == "neg":
                result = -parts[0]
            else:
                value = constant(node.args[1])
                if not isinstance(value, fmpq) or value == 0:
                    raise Rejected("a quotient by an irrational or zero constant")
                result = parts[0] / value
        else:
            try:
                result = polynomial(node, ring)
            except NotPolynomial as reason:
                raise Rejected(f"not a polynomial: {reason}") from None
    else:
        raise Rejected(f"{node.value or node.op} is not polynomial")
    if result.total_degree() > MAX_DEGREE:
        raise Rejected("a polynomial of too high a degree")
    memo[key] = result
    return result


def _univariate(p) -> fmpq_poly:
    coeffs = {m[0]: c for m, c in p.to_dict().items()}
    return fmpq_poly([coeffs.get(k, fmpq(0)) for k in range(max(coeffs, default=-1) + 1)])


def _is_root_of(ball, q: fmpq_poly) -> bool:
    """Whether q (nonzero) has a root in ``ball`` (q's roots are roots of the polynomial ``ball`` isolates one of)."""
    if q.degree() < 1:
        return False
    inside = [r for r in real_roots(q) if r.lower() <= ball.upper() and ball.lower() <= r.upper()]
    return bool(inside)


@rule("c3.polynomial-line", "C3", "a polynomial of one variable (exact quotients removed): its real critical points "
                                  "isolated")
def c3_polynomial_line(data, ctx):
    name = one_variable(ctx)
    ring = context((name,))
    divisors = []
    p = _univariate(_rewritten(ctx.tree.root, ring, divisors, {}))
    holes = [_univariate(d) for d in divisors]
    d = p.degree()
    if d < 1:
        raise Rejected("J is constant where defined")
    lead = p.coeffs()[-1]
    if d % 2 == 1 or lead < 0:
        return _no_minimiser(f"J = p({name}) where defined, p of degree {d} with leading coefficient "
                             f"{decimal(lead)}: unbounded below")
    slope = p.derivative()
    roots = real_roots(slope)
    signs = [(slope(q) > 0) - (slope(q) < 0) for q in _between(roots)]
    minima, where_holes = [], []
    for k, root in enumerate(roots):
        ctx.tick()
        if signs[k] < 0 < signs[k + 1]:
            hole = any(_is_root_of(root, slope.gcd(h)) for h in holes)
            minima.append((_interval_text(root), horner(p, root), hole))
    upper = min(value.upper() for _, value, _ in minima)
    candidates = [(where, value, hole) for where, value, hole in minima if value.lower() <= upper]
    if all(hole for _, _, hole in candidates):
        shown = ", ".join(where for where, _, _ in candidates)
        return _no_minimiser(f"J = p({name}) where defined; p's least values are at {shown}, where J is undefined "
                             "(a division by 0): inf J is not attained")
    if any(hole for _, _, hole in candidates):
        raise Rejected("some of the least minima of p are holes of J and others not: not decided")
    return minima_conclusions(name, [(where, value) for where, value, _ in candidates], " (a root of p', p the "
                              "polynomial J is where defined)")


# ------------------------------------------------------------------ covers of the line


def line_tree(root, name):
    """The tree with the variable ``name`` renamed s (what the tail envelopes read)."""
    s = syntax.Node("var", (), "s", 0)
    return profile_tree(root, {id(node): s for node in root.walk() if node.op == "var" and node.value == name})


def _sign(iv: Iv) -> int:
    return 1 if iv.lo > 0 else (-1 if iv.hi < 0 else 0)


def _slope_at(root, name, end) -> int:
    try:
        jet = jets(root, {name: Iv.point(end) if not isinstance(end, Iv) else end}, 1)
    except NotCertain as doubt:
        raise Rejected(f"J' is not enclosed at a cut: {doubt}") from None
    return _sign(jet.grad.get(name, Iv.point(fmpq(0))))


def _piece(root, name, lo, hi):
    """('+'|'-', None) for a monotone piece, ('min'|'max', J's enclosure) for one critical point, else Rejected."""
    box = {name: Iv(Iv.point(lo).lo, Iv.point(hi).hi) if not isinstance(hi, Iv) else Iv(Iv.point(lo).lo, hi.hi)}
    try:
        jet = jets(root, box, 2)
    except NotCertain as doubt:
        raise Rejected(f"J is not enclosed on a piece: {doubt}") from None
    slope = _sign(jet.grad.get(name, Iv.point(fmpq(0))))
    if slope:
        return ("+" if slope > 0 else "-"), None
    curvature = _sign(jet.hess.get((name, name), Iv.point(fmpq(0))))
    left, right = _slope_at(root, name, lo), _slope_at(root, name, hi)
    if curvature and left * right < 0:
        return ("min" if curvature > 0 else "max"), jet.value
    if curvature and left * right > 0:
        return ("+" if left > 0 else "-"), None
    raise Rejected("a piece is neither monotone nor holds exactly one nondegenerate critical point: refine the cut")


class Tail:
    """What the envelopes show on a tail s = sign * u, u >= T: J's range, the sign of J' (``slope``: weakly,
    0 when not shown; ``strict``: J' != 0 too) and whether J -> -oo (``down``)."""

    def __init__(self, root, name, T, sign):
        half = {name: Iv.of(fmpq(T), None) if sign > 0 else Iv.of(None, fmpq(-T))}
        try:  # the interval jets over the half-line itself (they also prove J C^2 there)
            jet = jets(root, half, 2)
            values, slope = jet.value, jet.grad.get(name, Iv.point(fmpq(0)))
        except NotCertain:
            values = slope = None
        try:
            tail, (h0, h1, _) = tail_jets(line_tree(root, name), T, sign)
            enveloped, derivative = tail.range(h0), tail.range(h1 if sign > 0 else tail.neg(h1))
            self.down = tail.growing(h0) and h0.c.hi < 0
            values = enveloped if values is None else values.meet(enveloped)
            slope = derivative if slope is None else slope.meet(derivative)
        except NotCertain as doubt:
            if values is None:
                raise Rejected(f"a tail is not read: {doubt}") from None
            self.down = False
        self.values = values
        self.slope = 1 if slope.lo >= 0 else -1 if slope.hi <= 0 else 0
        self.strict = slope.excludes_zero()

    def excluded(self, upper, end_slope, outward: int) -> bool:
        """No global minimiser on the tail: J > upper there, or J monotone away from the core and not critical
        at the cut (J(s) >= J(cut) > min J)."""
        return self.values.lo > upper or (self.slope * outward >= 0 and self.slope != 0 and end_slope * outward > 0)


def periodic(root, name) -> bool:
    """J(s + 2 pi) = J(s) from the tree: every s lies in the argument of a sin/cos that is k s + w, k an integer."""
    memo = {}
    ring = context((name,))
    for node in root.walk():
        if name not in node.variables():
            memo[id(node)] = True
        elif node.op == "call" and node.value in ("sin", "cos"):
            try:
                u = _univariate(polynomial(node.args[0], ring))
            except NotPolynomial:
                u = None
            memo[id(node)] = u is not None and u.degree() == 1 and u.coeffs()[1].q == 1
        elif node.op == "var":
            memo[id(node)] = False
        else:
            memo[id(node)] = all(memo[id(child)] for child in node.args)
    return memo[id(root)]


@rule("c3.line", "C3", "J of one variable: each piece of a cover monotone or holding one nondegenerate critical point")
def c3_line(data, ctx):
    name = one_variable(ctx)
    root = ctx.tree.root
    cuts = data.get("cuts")
    if not (isinstance(cuts, list) and 2 <= len(cuts) <= MAX_PIECES):
        raise Rejected("cuts must list at least two rationals")
    cuts = [number(c) for c in cuts]
    if any(b <= a for a, b in zip(cuts, cuts[1:])):
        raise Rejected("the cuts must increase")
    ends = list(cuts)
    if data.get("period"):
        if not periodic(root, name):
            raise Rejected("J(s + 2 pi) = J(s) is not shown by the tree")
        top = Iv.point(arb(cuts[0]) + 2 * arb.pi())
        if not Iv.point(cuts[-1]).hi < top.lo:
            raise Rejected("the cuts must lie inside one period")
        ends.append(top)
    kinds = []
    for lo, hi in zip(ends, ends[1:]):
        ctx.tick()
        kinds.append(_piece(root, name, lo, hi))
    minima = [(f"[{decimal(lo)}, {decimal(hi) if not isinstance(hi, Iv) else f'{decimal(cuts[0])} + 2 pi'}]", value)
              for (lo, hi), (kind, value) in zip(zip(ends, ends[1:]), kinds) if kind == "min"]
    if data.get("period"):
        if not minima:
            raise Rejected("a period without a minimum")
        return minima_conclusions(name, [(w, v.ball()) for w, v in minima], " (up to multiples of 2 pi)", several=True)
    if not (cuts[0] <= -1 and cuts[-1] >= 1):
        raise Rejected("the cuts must reach -1 and 1 (the tails start there)")
    left, right = Tail(root, name, -cuts[0], -1), Tail(root, name, cuts[-1], 1)
    if all(kind in ("+", "-") for kind, _ in kinds) and \
            len({1 if kind == "+" else -1 for kind, _ in kinds} | {left.slope, right.slope}) == 1:
        if left.strict and right.strict:
            why = f"J' {'> 0' if left.slope > 0 else '< 0'} on all of R: no critical point, so no equilibrium"
            facts = {"where": f"({why})"}
            return [Conclusion("asymptotically_stable", "fails", facts),
                    Conclusion("minimiser_global", "fails", facts)]
        sign = "> 0" if left.slope > 0 else "< 0"
        why = (f"J' {sign} on every piece and J' {sign[0]}= 0 on the tails: J is monotone and strictly so on the "
               "core, so a global minimiser, if any, lies on a tail with a half-line of global minimisers beside it")
        return [Conclusion("each_minimiser_stable", "fails", {"where": f"({why})"})]
    if left.down or right.down:
        return _no_minimiser("J -> -oo on a tail (its envelope grows with a negative coefficient): unbounded below")
    if not minima:
        raise Rejected("no piece holds a minimum")
    upper = min(value.hi for _, value in minima)
    if not (left.excluded(upper, _slope_at(root, name, cuts[0]), -1)
            and right.excluded(upper, _slope_at(root, name, cuts[-1]), 1)):
        raise Rejected("the tails are not shown to hold no global minimiser")
    return minima_conclusions(name, [(w, v.ball()) for w, v in minima], "")

_MINIMA = {("sin", 1): (-1, 2), ("sin", -1): (1, 2), ("cos", 1): (1, 1), ("cos", -1): (0, 1)}  # t0 = pi * num / den


@rule("c3.periodic-composition", "C3", "J = A sin(P(s)) + B or A cos(P(s)) + B: every global minimiser has J'' > 0")
def c3_periodic_composition(data, ctx):
    name = one_variable(ctx)
    varied = [(sign, node) for sign, node in terms(ctx.tree.root) if node.variables()]
    if len(varied) != 1:
        raise Rejected("J must be A h(P(s)) + B: one written term with the variable")
    sign, node = varied[0]
    factors = list(node.args) if node.op == "mul" else [node]
    calls = [f for f in factors if f.variables()]
    if len(calls) != 1 or calls[0].op != "call" or calls[0].value not in ("sin", "cos"):
        raise Rejected("the term must be a constant times sin(P) or cos(P)")
    scale = arb(sign)
    for factor in factors:
        if not factor.variables():
            scale = scale * arb(constant(factor)) if isinstance(constant(factor), fmpq) else scale * constant(factor)
    if not (scale > 0 or scale < 0):
        raise Rejected("the constant factor's sign is not decided")
    h = calls[0].value
    try:
        P = _univariate(polynomial(calls[0].args[0], context((name,))))
    except NotPolynomial as reason:
        raise Rejected(f"the argument is not a polynomial with rational coefficients: {reason}") from None
    if P.degree() < 1:
        raise Rejected("the argument is constant")
    num, den = _MINIMA[(h, 1 if scale > 0 else -1)]
    t0 = arb.pi() * num / den
    for c in real_roots(P.derivative()) if P.degree() > 1 else []:
        ctx.tick()
        y = (horner(P, c) - t0) / (2 * arb.pi())
        n = arb(int(y.mid().floor().unique_fmpz()))
        if not (y > n and y < n + 1):
            raise Rejected("P may take a minimising value where P' = 0")
    t0_text = {0: "0", 1: "pi"}.get(num, f"{num} pi / {den}") if den == 1 else f"{'-' if num < 0 else ''}pi/2"
    x_star = (f"(a global minimiser; every one is an s with P(s) in {t0_text} + 2 pi Z, where J'' = |A| P'(s)^2 > 0)")
    return [Conclusion("asymptotically_stable", "holds", {"x_star": x_star, "where": x_star}),
            Conclusion("minimiser_global", "holds", {"x_star": x_star, "where": "", "unique": "no"}),
            Conclusion("each_minimiser_stable", "holds", {"where": "(each is a nondegenerate minimum)"})]
