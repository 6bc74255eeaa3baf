"""The kernel's rules for C4, on the schedules a(k), c(k) as written (the variable k = 0, 1, 2, ...).

- ``c4.paired`` (holds): every path from the root to k passes through ``k//2`` (or ``floor(k/2)``),
  so s(2j) = s(2j + 1).
- ``c4.unpaired`` (fails): an even k with s(k) != s(k + 1), evaluated exactly or by disjoint balls.
- ``c4.positive`` (holds): s is defined for every real k >= 0 (interval evaluation over [0, oo)
  refuses any operation that may leave its domain) and s > 0 there, by sign rules: a positive
  number, exp, cosh and softplus of anything, a product, quotient or real power of positive
  factors, a sum of nonnegative terms one of which is positive, f(u) with u > 0 for the
  increasing f vanishing at 0 (sqrt, atan, tanh, sinh, log1p), log u with u > 1, or an interval
  lower bound > 0.  This covers every integer k.
- ``c4.value-at`` (fails): a k where s(k) <= 0 or is undefined (exactly or by a ball).
- ``c4.bertrand`` (holds or fails, for the limits and the sums): s is recognised as written as
  s(k) = C * prod_i b_i(k)^(-p_i) * prod_l log(b'_l(k))^(-q_l), each b affine in k or in k//2
  with a positive slope, C a constant; then s(k) / (C' k^-P (log k)^-Q) -> 1 with
  P = sum p_i, Q = sum q_l and C' = C prod (slope_i / rho_i)^-p_i (rho = 1 for k, 2 for k//2).
  Hence, for C > 0 (the limit comparison test and Bertrand's series): s -> 0 iff P > 0, or P = 0
  and Q > 0; sum_k s(k) < oo iff P > 1, or P = 1 and Q > 1.  (a/c)^2 has C'' = (C'_a / C'_c)^2,
  P = 2 (P_a - P_c), Q = 2 (Q_a - Q_c).  The sums need both schedules positive (``c4.positive``'s
  rules, checked again here), so every term is a finite positive number.
"""
from __future__ import annotations

from fractions import Fraction

from flint import arb, fmpq

from bcast.kernel.algebra import NotPolynomial, context, polynomial
from bcast.kernel.core import Conclusion, Rejected, rational_text, rule
from bcast.kernel.evaluate import Undefined, at_point, constant, exact_exponent, jets
from bcast.kernel.reals import Iv, NotCertain, exact_arb

__all__ = ["positive", "shape"]

_SCHEDULES = ("a", "c")


def _which(data):
    which = data.get("schedule")
    if which not in _SCHEDULES:
        raise Rejected("the schedule must be 'a' or 'c'")
    return which


def _paired_atom(node) -> bool:
    if node.op == "floordiv":
        k, two = node.args
        return k.op == "var" and two.op == "num" and two.value == 2
    if node.op == "call" and node.value == "floor" and node.args[0].op == "div":
        k, two = node.args[0].args
        return k.op == "var" and two.op == "num" and two.value == 2
    return False


def _paired(root) -> bool:
    seen, stack = set(), [root]
    while stack:
        node = stack.pop()
        if id(node) in seen or _paired_atom(node):
            continue
        seen.add(id(node))
        if node.op == "var":
            return False
        stack.extend(node.args)
    return True


@rule("c4.paired", "C4",
       "s depends on k only through k//2")
def c4_paired(data, ctx):
    which = _which(data)
    if not _paired(ctx.schedule(which).root):
        raise Rejected(f"{which}(k) depends on k other than through k//2")
    return [Conclusion(f"{which}_paired", "holds", {})]


def _value(root, k: int):
    return at_point(root, {"k": fmpq(k)})


def _differ(u, v) -> bool:
    if isinstance(u, fmpq) and isinstance(v, fmpq):
        return u != v
    gap = exact_arb(u) - exact_arb(v)
    return gap > 0 or gap < 0


@rule("c4.unpaired", "C4",
       "s(k) != s(k+1) at an even k, exactly")
def c4_unpaired(data, ctx):
    which, k = _which(data), data.get("k")
    if not (isinstance(k, int) and k >= 0 and k % 2 == 0 and k <= 10**9):
        raise Rejected("k must be an even integer >= 0")
    root = ctx.schedule(which).root
    try:
        if not _differ(_value(root, k), _value(root, k + 1)):
            raise Rejected(f"{which}({k}) = {which}({k + 1}) is not refuted")
    except Undefined:
        raise Rejected("a value is undefined: use c4.value-at") from None
    return [Conclusion(f"{which}_paired", "fails", {"where": f"({which}({k}) != {which}({k + 1}))"})]


_INCREASING_FROM_ZERO = ("sqrt", "atan", "tanh", "sinh", "log1p")
_ALWAYS_POSITIVE = ("exp", "cosh", "softplus")


def positive(node, box, memo=None) -> bool:
    """Sign rules: True when the subtree is > 0 at every point of ``box`` (it is defined there)."""
    memo = {} if memo is None else memo
    key = id(node)
    if key in memo:
        return memo[key]
    op, result = node.op, False
    if op in ("num", "const"):
        value = constant(node)
        result = value > 0
    elif op == "var":
        result = box[node.value].lo > 0
    elif op == "mul":
        result = all(positive(c, box, memo) for c in node.args)
    elif op == "div":
        result = positive(node.args[0], box, memo) and positive(node.args[1], box, memo)
    elif op == "pow":
        result = positive(node.args[0], box, memo)
    elif op == "add":
        ranges = [jets(c, box, 0).value for c in node.args]
        result = all(r.lo >= 0 for r in ranges) and any(positive(c, box, memo) for c in node.args)
    elif op == "call" and node.value in _ALWAYS_POSITIVE:
        result = True
    elif op == "call" and node.value in _INCREASING_FROM_ZERO:
        result = positive(node.args[0], box, memo)
    elif op == "call" and node.value == "log":
        result = jets(node.args[0], box, 0).value.lo > 1
    if not result:
        result = jets(node, box, 0).value.lo > 0
    memo[key] = result
    return result


def _positive_schedule(ctx, which) -> None:
    root = ctx.schedule(which).root
    box = {"k": Iv.of(0, None)}
    jets(root, box, 0)  # defined for every k >= 0 (NotCertain otherwise)
    if not positive(root, box):
        raise Rejected(f"{which}(k) > 0 is not shown by the sign rules")


@rule("c4.positive", "C4",
       "sign rules over every real k >= 0")
def c4_positive(data, ctx):
    which = _which(data)
    _positive_schedule(ctx, which)
    return [Conclusion(f"{which}_positive", "holds", {})]


@rule("c4.value-at", "C4",
       "s(k) <= 0 or undefined at an exact k")
def c4_value_at(data, ctx):
    which, k = _which(data), data.get("k")
    if not (isinstance(k, int) and 0 <= k <= 10**9):
        raise Rejected("k must be an integer >= 0")
    try:
        value = _value(ctx.schedule(which).root, k)
    except Undefined as undefined:
        return [Conclusion(f"{which}_positive", "fails", {"where": f"({which}({k}) is undefined: {undefined.reason})"})]
    if isinstance(value, fmpq):
        bad = value <= 0
    else:
        bad = value < 0
    if not bad:
        raise Rejected(f"{which}({k}) <= 0 is not shown")
    shown = rational_text(value) if isinstance(value, fmpq) else value.str(6)
    return [Conclusion(f"{which}_positive", "fails", {"where": f"({which}({k}) = {shown} <= 0)"})]


class Shape:
    """s(k) ~ C k^-P (log k)^-Q as k -> oo (C a ball, P and Q exact)."""

    __slots__ = ("C", "P", "Q")

    def __init__(self, C, P, Q):
        self.C, self.P, self.Q = C, P, Q

    def times(self, other, power=fmpq(1)):
        if power.q != 1 and not other.C > 0:
            raise Rejected("a non-integer power of a factor that is not shown positive")
        factor = other.C ** (exact_arb(power) if power.q != 1 else int(power.p))
        return Shape(self.C * factor, self.P + power * other.P, self.Q + power * other.Q)


def _affine(node):
    """``(slope, rho)`` of a base affine in k (rho = 1) or in k//2 (rho = 2) with a positive slope, else None."""
    kinds = set()
    renamed = {}
    for child in node.walk():
        if _paired_atom(child):
            kinds.add(2)
    plain = not _paired(node)
    if plain:
        kinds.add(1)
    if len(kinds) != 1:
        return None
    rho = kinds.pop()
    ring = context(("u",))
    try:
        p = _polynomial_in_u(node, ring, rho, renamed)
    except NotPolynomial:
        return None
    if p.total_degree() != 1:
        return None
    slope = p.derivative(0).to_dict().get((0,), fmpq(0))
    return (slope, rho) if slope > 0 else None


def _polynomial_in_u(node, ring, rho, memo):
    """The base as a polynomial in u = k (rho 1) or u = k//2 (rho 2)."""
    (u,) = ring.gens()
    op = node.op
    if rho == 2 and _paired_atom(node):
        return u
    if op == "var":
        if rho == 2:
            raise NotPolynomial("k outside k//2")
        return u
    if op == "num":
        return ring.constant(fmpq(node.value.numerator, node.value.denominator))
    if op in ("add", "mul"):
        parts = [_polynomial_in_u(c, ring, rho, memo) for c in node.args]
        total = parts[0]
        for p in parts[1:]:
            total = total + p if op == "add" else total * p
        return total
    if op == "neg":
        return -_polynomial_in_u(node.args[0], ring, rho, memo)
    if op in ("div", "pow"):
        if node.args[1].variables():
            raise NotPolynomial("a variable divisor or exponent")
        value = constant(node.args[1])
        base = _polynomial_in_u(node.args[0], ring, rho, memo)
        if not isinstance(value, fmpq):
            raise NotPolynomial("an irrational constant")
        if op == "div":
            if value == 0:
                raise NotPolynomial("division by 0")
            return base / value
        if value.q != 1 or value < 0:
            raise NotPolynomial("a non-integer power")
        return base ** int(value.p)
    raise NotPolynomial(op)


def shape(node) -> Shape:
    """The Bertrand shape of a schedule subtree (see the module docstring), or Rejected."""
    op = node.op
    if not node.variables():
        value = constant(node)
        return Shape(exact_arb(value), fmpq(0), fmpq(0))
    affine = _affine(node)
    if affine is not None:
        slope, rho = affine
        return Shape(exact_arb(slope) / rho, fmpq(-1), fmpq(0))
    if op == "mul":
        total = Shape(arb(1), fmpq(0), fmpq(0))
        for child in node.args:
            total = total.times(shape(child))
        return total
    if op == "div":
        return shape(node.args[0]).times(shape(node.args[1]), fmpq(-1))
    if op == "neg":
        inner = shape(node.args[0])
        return Shape(-inner.C, inner.P, inner.Q)
    if op == "pow":
        e = exact_exponent(node.args[1])
        if e is None:
            raise Rejected("a power with a variable or irrational exponent")
        return Shape(arb(1), fmpq(0), fmpq(0)).times(shape(node.args[0]), e)
    if op == "call" and node.value == "log" and _affine(node.args[0]) is not None:
        return Shape(arb(1), fmpq(0), fmpq(-1))
    raise Rejected(f"the schedule is not a product of powers of affine terms and their logs ({op} {node.value or ''})")


def _tends_to_zero(s: Shape):
    if s.P > 0 or (s.P == 0 and s.Q > 0):
        return True
    if s.C > 0 or s.C < 0:
        return False
    raise Rejected("the constant factor's sign is not decided")


def _converges(s: Shape) -> bool:
    if not s.C > 0:
        raise Rejected("the series' terms are not shown eventually positive")
    return s.P > 1 or (s.P == 1 and s.Q > 1)


def _text(s: Shape) -> str:
    """``terms ~ C k^-1.55`` (a decimal where it terminates; the log factor only when Q != 0)."""
    text = f"terms ~ C k^-{_decimal(s.P)}"
    return text if s.Q == 0 else f"{text} (log k)^-{_decimal(s.Q)}"


def _decimal(q) -> str:
    """An exact rational as its shortest decimal when it terminates (1.55), else p/q."""
    value = Fraction(int(q.p), int(q.q))
    shown = repr(float(value))
    return shown.removesuffix(".0") if Fraction(shown) == value else rational_text(q)


@rule("c4.bertrand", "C4",
       "limit comparison with Bertrand's series")
def c4_bertrand(data, ctx):
    part = data.get("part")
    if part in ("a_to_zero", "c_to_zero"):
        which = part[0]
        s = shape(ctx.schedule(which).root)
        verdict = "holds" if _tends_to_zero(s) else "fails"
    elif part in ("sum_a_diverges", "sum_c_diverges", "sum_a_over_c_sq_converges"):
        for which in (_SCHEDULES if part == "sum_a_over_c_sq_converges" else (part[4],)):
            _positive_schedule(ctx, which)
        if part == "sum_a_over_c_sq_converges":
            a, c = shape(ctx.schedule("a").root), shape(ctx.schedule("c").root)
            ratio = Shape(arb(1), fmpq(0), fmpq(0)).times(a).times(c, fmpq(-1))
            s = Shape(ratio.C * ratio.C, 2 * ratio.P, 2 * ratio.Q)
            verdict = "holds" if _converges(s) else "fails"
        else:
            s = shape(ctx.schedule(part[4]).root)
            verdict = "fails" if _converges(s) else "holds"
    else:
        raise Rejected(f"c4.bertrand does not decide {part!r}")
    return [Conclusion(part, verdict, {"where": f"({_text(s)})"})]
