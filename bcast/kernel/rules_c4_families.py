"""C4 by comparison: a schedule bounded, for every k >= k0, between two multiples of one scale function.

Part of the trusted kernel.  ``c4.comparison`` (data ``part``, ``k0`` an integer >= 16): each
schedule s involved is read as written into a :class:`Scale`: for every integer k >= k0,

    s(k) in C * E(k),   E(k) = e^(-L k) k^-P (log k)^-Q (log log k)^-R,

C a bounded interval, L, P, Q, R exact rationals or (for an irrational exponent such as pi/5) arb
balls.  The rules, each an elementary inequality valid for k >= k0 >= 16 (so log k > 2.7 and
log log k > 1), are:

- a constant c: C = [c]; k: E = k; ``k//2`` (or ``floor(k/2)``): k/2 - 1/2 <= k//2 <= k/2, so
  C = [1/2 - 1/(2 k0), 1/2];
- products and quotients multiply the C (a divisor's C excludes 0) and add the exponents; a power
  by a constant e (rational, or a constant subtree enclosed by a ball) raises C (C > 0 unless e is
  an integer) and multiplies the exponents;
- a sum takes the lexicographically slowest scale (L first, then P, Q, R); every other term's ratio
  to it, e^(-dL k) k^-dP (log k)^-dQ (log log k)^-dR with (dL, dP, dQ, dR) > 0, is at most its
  supremum over k >= k0 (:func:`_ratio_sup`), so it adds C_t * [0, sup] to C;
- log B for B -> oo: with L_B < 0, log B = k (-L_B + t), |t| <= (|log C_B| + (|P_B| + |Q_B| +
  |R_B|) log k0) / k0 (log k / k decreases); with L_B = 0 > P_B, log B = log k (-P_B + t) with |t| <= (|log C_B| + (|Q_B| + |R_B|) log log k0)
  / log k0 (log log k / log k decreases for k >= 16), so its scale is (log k)^1 (Q = -1); for
  B ~ (log k)^q (L = P = 0 < q, R_B = 0): log B = log log k (q + t), |t| <= |log C_B| / log log k0;
  for a bounded B with C_B > 0: C = log C_B;
- floor(B) for B -> oo along an increasing scale: B - 1 <= floor(B) <= B, so C_B [1 - 1/B_min, 1];
- atan, tanh, sin, log1p of B -> 0 with B >= 0: f(u)/u decreases on (0, u_max] from 1, so
  f(B) = B [f(u_max)/u_max, 1] (u_max = B's bound at k0, <= 1); exp(B) with B = c k + d
  (exactly, k or k//2): E gets L = -c;
- any other subtree whose interval value over k >= k0 (order-0 jets over [k0, oo)) is bounded: C
  that enclosure, E = 1 (a bounded factor: cos, atan or tanh of a growing argument, ...).

Then, by comparison with sum_k E(k) (Cauchy condensation and the integral test: sum e^(-L k) k^-P
(log k)^-Q (log log k)^-R converges iff (L, P, Q, R) > (0, 1, 1, 1) lexicographically):

- ``a_to_zero`` (``c_to_zero``): holds when (L, P, Q, R) > 0; fails when (L, P, Q, R) <= 0 with C
  excluding 0;
- ``sum_a_diverges`` (``sum_c_diverges``): with the schedule positive (``c4.positive``'s sign
  rules), holds when (L, P, Q, R) <= (0, 1, 1, 1) and C > 0, fails when > (0, 1, 1, 1) (every term
  finite, the tail summable);
- ``sum_a_over_c_sq_converges``: (a/c)^2 has C = (C_a / C_c)^2 and exponents 2 (a - c); with both
  schedules positive, holds when > (0, 1, 1, 1), fails when <= (0, 1, 1, 1) and C > 0.
"""
from __future__ import annotations

from flint import arb, fmpq

from bcast.kernel.core import Conclusion, Rejected, rule
from bcast.kernel.evaluate import constant, exact_exponent, jets
from bcast.kernel.reals import Iv, NotCertain, exact_arb
from bcast.kernel.rules_c4 import _paired_atom, _positive_schedule
from bcast.kernel.series import _decided_sign

__all__ = ["Scale", "scale_of", "MAX_K0"]

#: The largest k0 a certificate may start its tail at.
MAX_K0 = 10**12
_ZERO4 = (fmpq(0),) * 4
_ONE = (fmpq(0), fmpq(1), fmpq(1), fmpq(1))


def _sign(x) -> int:
    """The sign of an exponent (fmpq exact, arb decided), else NotCertain."""
    return _decided_sign(x, "an exponent")


def _lex(a, b) -> int:
    """The lexicographic sign of a - b for exponent tuples."""
    for x, y in zip(a, b):
        s = _sign(x - y if isinstance(x, fmpq) and isinstance(y, fmpq) else exact_arb(x) - exact_arb(y))
        if s:
            return s
    return 0


def _times(x, e):
    if isinstance(x, fmpq) and (isinstance(e, fmpq) or x == 0):
        return x * e if isinstance(e, fmpq) else fmpq(0)
    return exact_arb(x) * exact_arb(e)


def _plus(x, y):
    return x + y if isinstance(x, fmpq) and isinstance(y, fmpq) else exact_arb(x) + exact_arb(y)


class Scale:
    """s(k) in C * e^(-L k) k^-P (log k)^-Q (log log k)^-R for every integer k >= k0."""

    __slots__ = ("C", "e")

    def __init__(self, C: Iv, e=_ZERO4):
        if not C.bounded:
            raise NotCertain("an unbounded constant")
        self.C, self.e = C, tuple(e)

    def times(self, other, sign=1) -> "Scale":
        C = self.C * (other.C if sign > 0 else other.C.reciprocal())
        return Scale(C, tuple(_plus(a, b if sign > 0 else _times(b, fmpq(-1))) for a, b in zip(self.e, other.e)))

    def text(self) -> str:
        def show(x):
            return str(x) if isinstance(x, fmpq) else x.str(6)

        def shown(x, factor):  # a factor with exponent exactly 0 is 1: left out
            return "" if isinstance(x, fmpq) and x == 0 else factor.format(show(x))

        C = f"[{arb(self.C.lo).str(5, radius=False)}, {arb(self.C.hi).str(5, radius=False)}]"
        L, P, Q, R = self.e
        factors = [shown(L, "e^(-{} k)"), f"k^-{show(P)}", shown(Q, "(log k)^-{}"), shown(R, "(log log k)^-{}")]
        return f"{C} " + " ".join(f for f in factors if f)


def _ratio_sup(d, k0) -> arb:
    """sup over k >= k0 (>= 16: log k, log log k >= 1) of e^(-dL k) k^-dP (log k)^-dQ (log log k)^-dR for
    (dL, dP, dQ, dR) > 0 (lex).  A factor with a nonnegative exponent is <= 1; one with a negative exponent
    is bounded by a power of the variable of the first nonzero exponent (log log k <= log k <= k)."""
    K = arb(k0)
    growth = [abs(exact_arb(x)) if _sign(x) < 0 else arb(0) for x in d]
    if _sign(d[0]) > 0:
        return _sup(growth[1] + growth[2] + growth[3], exact_arb(d[0]), K)
    if _sign(d[1]) > 0:
        return _sup(growth[2] + growth[3], exact_arb(d[1]), K.log())
    if _sign(d[2]) > 0:
        return _sup(growth[3], exact_arb(d[2]), K.log().log())
    return K.log().log() ** (-exact_arb(d[3]))


def _sup(a: arb, b: arb, T: arb) -> arb:
    """sup over u >= T > 0 of u^a e^(-b u), a >= 0, b > 0."""
    if a == 0 or a / b <= T:
        return T ** a * (-b * T).exp() if a != 0 else (-b * T).exp()
    return (a / b) ** a * (-a).exp()


def _affine(node, k0):
    """(c, d_lo, d_hi) with node in c k + [d_lo, d_hi] for k >= k0 (exact polynomial of degree <= 1 in k and k//2,
    k//2 in k/2 - [0, 1/2]), else None."""
    op = node.op
    if op == "var":
        return fmpq(1), fmpq(0), fmpq(0)
    if _paired_atom(node):
        return fmpq(1, 2), fmpq(-1, 2), fmpq(0)
    if not node.variables():
        value = constant(node)
        return (fmpq(0), value, value) if isinstance(value, fmpq) else None
    if op in ("add", "neg"):
        parts = [_affine(child, k0) for child in node.args]
        if any(p is None for p in parts):
            return None
        if op == "neg":
            c, lo, hi = parts[0]
            return -c, -hi, -lo
        return (sum((p[0] for p in parts), fmpq(0)), sum((p[1] for p in parts), fmpq(0)),
                sum((p[2] for p in parts), fmpq(0)))
    if op in ("mul", "div") and len(node.args) == 2:
        a, b = node.args
        if op == "mul" and not a.variables():
            a, b = b, a
        if b.variables():
            return None
        value = constant(b)
        if not isinstance(value, fmpq) or value == 0:
            return None
        factor = value if op == "mul" else 1 / value
        inner = _affine(a, k0)
        if inner is None:
            return None
        c, lo, hi = inner
        lo, hi = (lo * factor, hi * factor) if factor > 0 else (hi * factor, lo * factor)
        return c * factor, lo, hi
    return None


def _bounded(node, k0) -> Scale:
    try:
        value = jets(node, {"k": Iv.of(fmpq(k0), None)}, 0).value
    except NotCertain as doubt:
        raise Rejected(f"a factor is not enclosed for k >= k0: {doubt}") from None
    if not value.bounded:
        raise Rejected(f"no comparison rule reads {node.op} {node.value or ''}")
    return Scale(value)


def _low(s: Scale, k0):
    """A lower bound of the scale's value over k >= k0 when it is nondecreasing there (growing exponents <= 0)."""
    if s.C.lo > 0 and all(_sign(x) <= 0 for x in s.e):
        K = arb(k0)
        L, P, Q, R = (exact_arb(x) for x in s.e)
        return arb(s.C.lo) * (-L * K).exp() * K ** (-P) * K.log() ** (-Q) * K.log().log() ** (-R)
    return None


def _high(s: Scale, k0):
    """An upper bound over k >= k0 of a nonnegative decreasing scale (exponents >= 0, C >= 0)."""
    if s.C.lo >= 0 and all(_sign(x) >= 0 for x in s.e):
        K = arb(k0)
        L, P, Q, R = (exact_arb(x) for x in s.e)
        return arb(s.C.hi) * (-L * K).exp() * K ** (-P) * K.log() ** (-Q) * K.log().log() ** (-R)
    return None


_SMALL = {"atan": arb.atan, "tanh": arb.tanh, "sin": arb.sin, "log1p": arb.log1p}


def scale_of(node, k0, memo=None) -> Scale:
    """The :class:`Scale` of a schedule subtree for k >= k0 (see the module docstring), or Rejected."""
    memo = {} if memo is None else memo
    if id(node) in memo:
        return memo[id(node)]
    result = _scale(node, k0, memo)
    memo[id(node)] = result
    return result


def _scale(node, k0, memo) -> Scale:
    op = node.op
    if not node.variables():
        return Scale(Iv.point(constant(node)))
    if op == "var":
        return Scale(Iv.point(fmpq(1)), (fmpq(0), fmpq(-1), fmpq(0), fmpq(0)))
    if _paired_atom(node):
        return Scale(Iv.of(fmpq(1, 2) - fmpq(1, 2 * k0), fmpq(1, 2)), (fmpq(0), fmpq(-1), fmpq(0), fmpq(0)))
    try:
        if op == "mul":
            total = Scale(Iv.point(fmpq(1)))
            for child in node.args:
                total = total.times(scale_of(child, k0, memo))
            return total
        if op == "div":
            return scale_of(node.args[0], k0, memo).times(scale_of(node.args[1], k0, memo), -1)
        if op == "neg":
            inner = scale_of(node.args[0], k0, memo)
            return Scale(-inner.C, inner.e)
        if op == "add":
            return _sum([scale_of(child, k0, memo) for child in node.args], k0)
        if op == "pow":
            return _power(node, k0, memo)
        if op == "floordiv":
            return _floor(scale_of(node.args[0], k0, memo).times(scale_of(node.args[1], k0, memo), -1), k0)
        if op == "call" and node.value == "floor":
            return _floor(scale_of(node.args[0], k0, memo), k0)
        if op == "call" and node.value == "sqrt":
            return _raise(scale_of(node.args[0], k0, memo), fmpq(1, 2))
        if op == "call" and node.value == "log":
            return _log(scale_of(node.args[0], k0, memo), k0)
        if op == "call" and node.value in _SMALL:
            found = _small(node.value, scale_of(node.args[0], k0, memo), k0)
            if found is not None:
                return found
        if op == "call" and node.value == "exp":
            found = _exponential(node.args[0], k0)
            if found is not None:
                return found
    except (Rejected, NotCertain):
        pass
    return _bounded(node, k0)


def _sum(parts, k0) -> Scale:
    top = parts[0]
    for p in parts[1:]:
        if _lex(p.e, top.e) < 0:
            top = p
    C = Iv.point(fmpq(0))
    for p in parts:
        if p is top:
            C = C + p.C
            continue
        d = tuple(x - y if isinstance(x, fmpq) and isinstance(y, fmpq) else exact_arb(x) - exact_arb(y)
                  for x, y in zip(p.e, top.e))
        if _lex(d, _ZERO4) == 0:
            C = C + p.C
            continue
        C = C + p.C * Iv.of(fmpq(0), _ratio_sup(d, k0))
    return Scale(C, top.e)


def _raise(base: Scale, e) -> Scale:
    if isinstance(e, fmpq) and e.q == 1:
        if int(e.p) < 0 and not base.C.excludes_zero():
            raise Rejected("a negative power of a factor that may vanish")
        C, m = Iv.point(fmpq(1)), abs(int(e.p))
        for _ in range(m // 2):  # x^m = (x^2)^(m // 2) x^(m % 2): an even power's enclosure is >= 0
            C = C * base.C.square()
        C = C * base.C if m % 2 else C
        C = C if e >= 0 else C.reciprocal()
    else:
        if not base.C.lo > 0:
            raise Rejected("a non-integer power of a factor not shown positive")
        ea = exact_arb(e)
        ends = [arb(base.C.lo) ** ea, arb(base.C.hi) ** ea]
        C = Iv.point(ends[0]).hull(Iv.point(ends[1]))
    return Scale(C, tuple(_times(x, e) for x in base.e))


def _power(node, k0, memo) -> Scale:
    base, exponent = node.args
    if exponent.variables():
        if base.variables():
            raise Rejected("a variable base to a variable power")
        value = constant(base)
        b = exact_arb(value)
        if not b > 0:
            raise Rejected("a nonpositive base to a variable power")
        affine = _affine(exponent, k0)
        if affine is None:
            raise Rejected("a variable exponent that is not affine in k")
        c, lo, hi = affine  # b^(c k + d) = e^(c log b k) b^d
        log_b = b.log()
        d = Iv.of(lo, hi) * Iv.point(log_b)
        C = Iv.point(d.lo.exp() if not isinstance(d.lo, float) else arb(0)).hull(Iv.point(d.hi.exp()))
        return Scale(C, (exact_arb(-c) * log_b, fmpq(0), fmpq(0), fmpq(0)))
    e = exact_exponent(exponent)
    if e is None:
        value = constant(exponent)
        e = value if isinstance(value, fmpq) else arb(value)
    return _raise(scale_of(base, k0, memo), e)


def _floor(inner: Scale, k0) -> Scale:
    low = _low(inner, k0)
    if low is None or not low > 1 or _lex(inner.e, _ZERO4) >= 0:
        raise Rejected("floor of a factor not shown to grow")
    return Scale(inner.C * Iv.of(Iv.point(1 - 1 / low).lo, arb(1)), inner.e)


def _log(inner: Scale, k0) -> Scale:
    L, P, Q, R = inner.e
    if not inner.C.lo > 0:
        raise Rejected("log of a factor not shown positive")
    logC = Iv.point(arb(inner.C.lo).log()).hull(Iv.point(arb(inner.C.hi).log()))
    K = arb(k0)
    if _sign(L) < 0:  # log B = k (-L + t), |t| <= (|log C| + (|P| + |Q| + |R|) log k0) / k0
        spread = (logC.magnitude() + (abs(exact_arb(P)) + abs(exact_arb(Q)) + abs(exact_arb(R))) * K.log()) / K
        return Scale(Iv.point(-exact_arb(L)) + Iv.of(-spread, spread), (fmpq(0), fmpq(-1), fmpq(0), fmpq(0)))
    if _sign(L) == 0 and _sign(P) < 0:
        spread = logC.magnitude() + (abs(exact_arb(Q)) + abs(exact_arb(R))) * K.log().log()
        t = Iv.of(-spread / K.log(), spread / K.log())
        return Scale(Iv.point(-exact_arb(P)) + t, (fmpq(0), fmpq(0), fmpq(-1), fmpq(0)))
    if _sign(L) == 0 and _sign(P) == 0 and _sign(Q) < 0 and _sign(R) == 0:
        spread = logC.magnitude() / K.log().log()
        return Scale(Iv.point(-exact_arb(Q)) + Iv.of(-spread, spread), (fmpq(0), fmpq(0), fmpq(0), fmpq(-1)))
    if all(_sign(x) == 0 for x in inner.e):
        return Scale(logC)
    raise Rejected("log of a factor that does not grow along k or log k")


def _small(name, inner: Scale, k0):
    """f(B) = B [f(u_max)/u_max, 1] for B -> 0 with 0 <= B <= u_max <= 1."""
    if _lex(inner.e, _ZERO4) <= 0:
        return None
    u = _high(inner, k0)
    if u is None or not (u > 0 and u <= 1):
        return None
    ratio = _SMALL[name](u) / u
    return Scale(inner.C * Iv.of(Iv.point(ratio).lo, arb(1)), inner.e)


def _exponential(argument, k0):
    affine = _affine(argument, k0)
    if affine is None:
        return None
    c, lo, hi = affine
    C = Iv.point(exact_arb(lo).exp()).hull(Iv.point(exact_arb(hi).exp()))
    return Scale(C, (-c, fmpq(0), fmpq(0), fmpq(0)))


def _k0(data) -> int:
    k0 = data.get("k0")
    if not (isinstance(k0, int) and 16 <= k0 <= MAX_K0):
        raise Rejected("k0 must be an integer in [16, 10^12]")
    return k0


def _schedule_scale(ctx, which, k0) -> Scale:
    try:
        return scale_of(ctx.schedule(which).root, k0)
    except NotCertain as doubt:
        raise Rejected(f"{which}(k) is not read by comparison: {doubt}") from None


@rule("c4.comparison", "C4", "comparison with e^(-L k) k^-P (log k)^-Q (log log k)^-R from some k0 on")
def c4_comparison(data, ctx):
    part, k0 = data.get("part"), _k0(data)
    if part in ("a_to_zero", "c_to_zero"):
        s = _schedule_scale(ctx, part[0], k0)
        order = _lex(s.e, _ZERO4)
        if order > 0:
            verdict = "holds"
        elif s.C.excludes_zero():  # |s| >= min |C| E(k), and E(k) -> oo (order < 0) or E = 1
            verdict = "fails"
        else:
            raise Rejected("the limit is not decided")
    elif part in ("sum_a_diverges", "sum_c_diverges", "sum_a_over_c_sq_converges"):
        for which in ("a", "c") if part == "sum_a_over_c_sq_converges" else (part[4],):
            _positive_schedule(ctx, which)
        if part == "sum_a_over_c_sq_converges":
            ratio = _schedule_scale(ctx, "a", k0).times(_schedule_scale(ctx, "c", k0), -1)
            s = Scale(ratio.C.square(), tuple(_times(x, fmpq(2)) for x in ratio.e))
        else:
            s = _schedule_scale(ctx, part[4], k0)
        converges = _lex(s.e, _ONE) > 0
        if not converges and not s.C.lo > 0:
            raise Rejected("divergence needs the constant's lower end > 0")
        verdict = ("holds" if converges else "fails") if part == "sum_a_over_c_sq_converges" else \
            ("fails" if converges else "holds")
    else:
        raise Rejected(f"c4.comparison does not decide {part!r}")
    return [Conclusion(part, verdict, {"where": f"(for k >= {k0}: in {s.text()})"})]
