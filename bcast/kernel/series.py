"""One-sided expansions along a line, for kinks: t -> J(q + t d) as c0 + c1 t + c2 t^2 + o(t^K), t -> 0+.

Part of the trusted kernel.  If J is twice differentiable at q, then for every direction d,
J(q + t d) = J(q) + t grad J(q).d + (t^2/2) d^T H d + o(t^2) for t -> 0 from either side, so the
expansions along d and along -d agree in c0, satisfy c1(-d) = -c1(d) and c2(-d) = c2(d).  A
difference, decided with certainty, proves that J is not twice differentiable at q.

A :class:`Series` holds balls c_0..c_K (K <= 2: the orders known; a square root of a series
that starts at t^2 loses one).  Branches (abs, min, max, floor, the sign of a base) are taken
only where the leading coefficient's sign is certain, else NotCertain.
"""
from __future__ import annotations

from flint import arb, fmpq

from bcast.kernel.evaluate import Undefined, constant, exact_exponent
from bcast.kernel.reals import ATOMS, Iv, NotCertain, exact_arb, power_range

__all__ = ["Series", "along"]


def _b(value) -> arb:
    return exact_arb(value)


def _decided_sign(x, what: str = "a coefficient") -> int:
    """The sign of ``x`` (fmpq exact, arb decided), else NotCertain naming ``what``."""
    if isinstance(x, fmpq):
        return (x > 0) - (x < 0)
    if x.is_exact() and x == 0:
        return 0
    if x > 0:
        return 1
    if x < 0:
        return -1
    raise NotCertain(f"{what}'s sign is not decided")


class Series:
    """c[0] + c[1] t + ... + c[K] t^K + o(t^K) (K = len(c) - 1)."""

    __slots__ = ("c",)

    def __init__(self, c):
        self.c = list(c)

    @property
    def order(self) -> int:
        return len(self.c) - 1

    def __add__(self, other):
        k = min(self.order, other.order)
        return Series([self.c[i] + other.c[i] for i in range(k + 1)])

    def __neg__(self):
        return Series([-v for v in self.c])

    def __mul__(self, other):
        k = min(self.order, other.order)
        # a factor that vanishes to order v extends the other's known order by v
        return Series([sum((self.c[i] * other.c[n - i] for i in range(n + 1)), arb(0)) for n in range(k + 1)])

    def leading_sign(self) -> int:
        """The sign of the series for small t > 0: that of its first nonzero coefficient."""
        for v in self.c:
            s = _decided_sign(v)
            if s:
                return s
        raise NotCertain("the series vanishes to the order known")

    def compose(self, f0, f1, f2):
        """f(self) for f with f(c0) = f0, f'(c0) = f1, f''(c0) = f2 (balls)."""
        d = [arb(0)] + self.c[1:]
        out = [f0]
        if self.order >= 1:
            out.append(f1 * d[1])
        if self.order >= 2:
            out.append(f1 * d[2] + f2 * d[1] * d[1] / 2)
        return Series(out)


def _ball_of(iv: Iv) -> arb:
    return iv.ball()


def _atom(name: str, u: Series) -> Series:
    atom = ATOMS[name]
    at = Iv.point(u.c[0])
    if not atom.domain(at):
        raise NotCertain(f"{name} may be undefined at the point")
    if name == "abs":
        if all(v.is_exact() and v == 0 for v in u.c):  # u = o(t^K), so |u| = o(t^K) too
            return u
        return u if u.leading_sign() > 0 else -u
    if name == "floor":
        c0 = u.c[0]
        if c0.is_exact() and c0.is_integer():  # floor jumps here: which side is t > 0 on?
            if u.order < 1:
                raise NotCertain("floor at an integer with an unknown slope")
            s = Series([arb(0)] + u.c[1:]).leading_sign()
            return Series([c0 if s > 0 else c0 - 1] + [arb(0)] * u.order)
        if not atom.smooth(at):
            raise NotCertain("floor near an integer")
        return Series([_ball_of(atom.ranges[0](at))] + [arb(0)] * u.order)
    if name == "sqrt" and u.c[0].is_exact() and u.c[0] == 0:
        return _root_at_zero(u)
    if not atom.smooth(at):
        raise NotCertain(f"{name} is not smooth at the point")
    return u.compose(*(_ball_of(atom.ranges[k](at)) for k in range(3)))


def _root_at_zero(u: Series) -> Series:
    """sqrt of a series with c0 = 0: it must start at t^2 with c2 > 0 (then sqrt = sqrt(c2) t + o(t))."""
    if u.order < 2 or _decided_sign(u.c[1]) != 0:
        raise NotCertain("a square root of a series that starts at t^1 is not expanded")
    if _decided_sign(u.c[2]) <= 0:
        raise NotCertain("a square root of a series that starts beyond t^2")
    return Series([arb(0), u.c[2].sqrt()])


def _power(u: Series, c: fmpq) -> Series:
    if c.q == 1 and c >= 0:
        out = Series([arb(1)] + [arb(0)] * u.order)
        for _ in range(int(c.p)):
            out = out * u
        return out
    s0 = _decided_sign(u.c[0])
    if s0 == 0:
        if c == fmpq(1, 2):
            return _root_at_zero(u)
        raise NotCertain("a power of a base that is 0 at the point")
    if s0 < 0 and c.q != 1:
        raise Undefined(None, "a non-integer power of a negative number")
    at = Iv.point(u.c[0])
    return u.compose(*(_ball_of(power_range(at, c, k)) for k in range(3)))


def along(root, point: dict, direction: dict, order: int = 2) -> Series:
    """The expansion of t -> J(point + t direction), t -> 0+, known to ``order`` (1 or 2) at most."""
    done: dict = {}
    for node in root.walk():
        done[id(node)] = _series(node, done, point, direction, order)
    return done[id(root)]


def _series(node, done, point, direction, order) -> Series:
    op = node.op
    zeros = [arb(0)] * order
    if op in ("num", "const"):
        return Series([_b(constant(node))] + zeros)
    if op == "var":
        return Series([_b(point[node.value]), _b(direction[node.value])] + zeros[1:])
    args = [done[id(child)] for child in node.args]
    if op == "add":
        total = args[0]
        for a in args[1:]:
            total = total + a
        return total
    if op == "neg":
        return -args[0]
    if op == "mul":
        total = args[0]
        for a in args[1:]:
            total = total * a
        return total
    if op in ("div", "floordiv"):
        v = args[1]
        if _decided_sign(v.c[0]) == 0:
            raise NotCertain("a division by a series that vanishes at the point")
        inv = v.compose(1 / v.c[0], -1 / (v.c[0] * v.c[0]), 2 / (v.c[0] * v.c[0] * v.c[0]))
        quotient = args[0] * inv
        return quotient if op == "div" else _atom("floor", quotient)
    if op == "pow":
        c = exact_exponent(node.args[1])
        if c is None:
            raise NotCertain("a power with a variable or irrational exponent")
        return _power(args[0], c)
    if op == "call":
        if node.value in ("min", "max"):
            best = args[0]
            for a in args[1:]:
                gap = a + (-best)
                if all(v.is_exact() and v == 0 for v in gap.c):  # a = best + o(t^K): either one, to that order
                    best = Series(best.c[:len(gap.c)])
                    continue
                s = gap.leading_sign() if _decided_sign(a.c[0] - best.c[0]) == 0 else \
                    _decided_sign(a.c[0] - best.c[0])
                if (s > 0) == (node.value == "max"):
                    best = a
            return best
        return _atom(node.value, args[0])
    raise AssertionError(op)  # pragma: no cover
