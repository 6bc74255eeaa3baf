"""The kernel's numbers: exact rationals, arb balls, and outward-rounded intervals with infinite ends.

- An exact number is a ``flint.fmpq``.
- A ball is a ``flint.arb`` (midpoint and radius, rounded outward by arb itself).
- :class:`Iv` is a closed interval ``[lo, hi]`` of the reals whose ends are exact ``arb`` values
  (radius 0) or ``-inf`` / ``+inf`` (the floats :data:`NEG` / :data:`POS`).  Every operation
  rounds its ends outward through arb's own rounding, so an Iv always contains the true range.
  Infinite ends let a variable range over all of R (``Iv.whole()``); a value at a point of the
  domain is always finite, so ``0 * inf`` is 0 at an end.

:data:`ATOMS` is the table of the elementary functions: for each, its natural domain, its open
domain of smoothness, and the range of the function and of its first two derivatives over any
interval, from monotone pieces (the ends and the turning points inside) and the limits at the
ends of the domain.  Everything here is elementary calculus, one line per fact.
"""
from __future__ import annotations

from contextlib import contextmanager
from typing import Callable, NamedTuple

import flint
from flint import arb, fmpq, fmpz

__all__ = ["NEG", "POS", "Iv", "NotCertain", "exact_arb", "to_fmpq", "precision", "ATOMS", "Atom", "power_range", "ipow"]

NEG, POS = float("-inf"), float("inf")
#: Working precision (bits) of every ball and interval end.
PRECISION = 128


class NotCertain(ArithmeticError):
    """An operation whose result cannot be decided: an interval meets a pole or a kink, a sign overlaps 0."""


@contextmanager
def precision(bits: int = PRECISION):
    """arb's working precision for the duration (the kernel sets it; nothing else in bcast uses flint)."""
    saved = flint.ctx.prec
    flint.ctx.prec = bits
    try:
        yield
    finally:
        flint.ctx.prec = saved


def exact_arb(value) -> arb:
    """``value`` (fmpq, int, Fraction-like with numerator/denominator) as a ball (exact when it can be)."""
    if isinstance(value, arb):
        return value
    if isinstance(value, fmpq):
        return arb(value)
    return arb(fmpq(int(value.numerator), int(value.denominator))) if hasattr(value, "numerator") else arb(value)


def ipow(x: arb, k: int) -> arb:
    """x**k for an integer k by repeated squaring (arb's own ``**`` gives nan for a ball that contains 0)."""
    if k < 0:
        return 1 / ipow(x, -k)
    result, base = arb(1), abs(x) if k % 2 == 0 else x
    while k:
        if k & 1:
            result = result * base
        base, k = base * base, k >> 1
    return result


def to_fmpq(end: arb) -> fmpq:
    """An exact (radius-0) finite arb as the rational it is."""
    man, exp = end.mid().man_exp()
    return fmpq(man * fmpz(2) ** exp) if exp >= 0 else fmpq(man, fmpz(2) ** (-exp))


def _finite(end) -> bool:
    return not isinstance(end, float)


def _low(x: arb):
    return x.lower() if x.is_finite() else NEG


def _high(x: arb):
    return x.upper() if x.is_finite() else POS


def _sign(end) -> int:
    if not _finite(end):
        return 1 if end > 0 else -1
    return 1 if end > 0 else (-1 if end < 0 else 0)


def _times(a, b):
    """The product of two ends as a ball, or +-inf (0 * inf is 0: the true factors are finite)."""
    if (_finite(a) and a == 0) or (_finite(b) and b == 0):
        return arb(0)
    if not (_finite(a) and _finite(b)):
        return POS if _sign(a) * _sign(b) > 0 else NEG
    return a * b


def _end_low(x):
    return _low(x) if _finite(x) else x


def _end_high(x):
    return _high(x) if _finite(x) else x


def _min(values):
    best = values[0]
    for v in values[1:]:
        if v < best:
            best = v
    return best


def _max(values):
    best = values[0]
    for v in values[1:]:
        if v > best:
            best = v
    return best


class Iv:
    """The closed interval ``[lo, hi]`` (see the module docstring); immutable."""

    __slots__ = ("lo", "hi")

    def __init__(self, lo, hi):
        self.lo, self.hi = lo, hi

    # -- construction
    @staticmethod
    def point(value) -> "Iv":
        """The smallest Iv around a rational or a ball."""
        ball = exact_arb(value)
        return Iv(_low(ball), _high(ball))

    @staticmethod
    def of(lo, hi) -> "Iv":
        """[lo, hi] from rationals/balls (None: infinite)."""
        return Iv(NEG if lo is None else _low(exact_arb(lo)), POS if hi is None else _high(exact_arb(hi)))

    @staticmethod
    def whole() -> "Iv":
        return Iv(NEG, POS)

    def hull(self, other: "Iv") -> "Iv":
        return Iv(_min([self.lo, other.lo]), _max([self.hi, other.hi]))

    # -- reading
    @property
    def bounded(self) -> bool:
        return _finite(self.lo) and _finite(self.hi)

    def positive(self) -> bool:
        return self.lo > 0

    def negative(self) -> bool:
        return self.hi < 0

    def excludes_zero(self) -> bool:
        return self.lo > 0 or self.hi < 0

    def magnitude(self):
        """max |v| over the interval (an exact arb or +inf)."""
        return _max([-self.lo if _finite(self.lo) else POS, self.hi if _finite(self.hi) else POS])

    def ball(self) -> arb:
        """A ball containing the (bounded) interval."""
        if not self.bounded:
            raise NotCertain("an unbounded interval has no ball")
        return arb.union(self.lo, self.hi)

    def contains(self, other: "Iv") -> bool:
        return self.lo <= other.lo and other.hi <= self.hi

    def interior_contains(self, other: "Iv") -> bool:
        return self.lo < other.lo and other.hi < self.hi

    def __repr__(self):
        show = lambda e: str(e) if not _finite(e) else e.str(10, radius=False)  # noqa: E731
        return f"Iv[{show(self.lo)}, {show(self.hi)}]"

    # -- arithmetic
    def __add__(self, other: "Iv") -> "Iv":
        lo = NEG if not (_finite(self.lo) and _finite(other.lo)) else _low(self.lo + other.lo)
        hi = POS if not (_finite(self.hi) and _finite(other.hi)) else _high(self.hi + other.hi)
        return Iv(lo, hi)

    def __neg__(self) -> "Iv":
        return Iv(-self.hi if _finite(self.hi) else NEG, -self.lo if _finite(self.lo) else POS)

    def __sub__(self, other: "Iv") -> "Iv":
        return self + (-other)

    def __mul__(self, other: "Iv") -> "Iv":
        products = [_times(a, b) for a in (self.lo, self.hi) for b in (other.lo, other.hi)]
        return Iv(_min([_end_low(p) for p in products]), _max([_end_high(p) for p in products]))

    def square(self) -> "Iv":
        m = self.magnitude()
        low = arb(0) if not self.excludes_zero() else _min([_end_low(_times(e, e)) for e in (self.lo, self.hi)])
        return Iv(low, _end_high(_times(m, m)))

    def reciprocal(self) -> "Iv":
        if not self.excludes_zero():
            raise NotCertain("a divisor's enclosure contains 0")
        lo = arb(0) if not _finite(self.hi) else _low(1 / self.hi)
        hi = arb(0) if not _finite(self.lo) else _high(1 / self.lo)
        return Iv(lo, hi)

    def scale(self, factor) -> "Iv":
        return Iv.point(factor) * self


# ------------------------------------------------------------------ the elementary functions


class Monotone(NamedTuple):
    """A function of one variable given by its monotone pieces on an open interval (a, b).

    ``at(x)`` is a ball around f(x) for an exact x in (a, b); ``turning`` the points (balls) where
    f changes direction; ``left`` and ``right`` the limits at a and b (balls, or +-inf floats).
    """

    at: Callable[[arb], arb]
    turning: tuple
    left: object
    right: object


def _limit_low(limit):
    return limit if not isinstance(limit, arb) else _low(limit)


def _limit_high(limit):
    return limit if not isinstance(limit, arb) else _high(limit)


def monotone_range(f: Monotone, x: Iv, a=NEG, b=POS) -> Iv:
    """The range of ``f`` over ``x``, an interval inside [a, b] where (a, b) is f's open domain.

    At an infinite end of ``x``, or at an end where f cannot be evaluated (a domain end a or b),
    the limit stands in; an evaluation that overflows elsewhere gives an unbounded (still true) end.
    """
    lows, highs = [], []
    for end, limit, boundary in ((x.lo, f.left, a), (x.hi, f.right, b)):
        value = f.at(end) if _finite(end) else None
        if value is not None and value.is_finite():
            lows.append(_low(value))
            highs.append(_high(value))
        elif value is None or (_finite(boundary) and end == boundary):
            lows.append(_limit_low(limit))
            highs.append(_limit_high(limit))
        else:
            lows.append(NEG)
            highs.append(POS)
    for turn in f.turning:
        if x.lo < turn.upper() and turn.lower() < x.hi:  # the turning point may lie inside: include f there
            value = f.at(turn)
            lows.append(_low(value))
            highs.append(_high(value))
    return Iv(_min(lows), _max(highs))


def _periodic(function: Callable[[arb], arb]) -> Callable[[Iv], Iv]:
    """Range of sin/cos-like functions: the ball image for narrow bounded intervals, else [-1, 1]."""
    def rng(x: Iv) -> Iv:
        if x.bounded and (x.hi - x.lo) < 6:
            return Iv.point(function(x.ball())).meet(Iv(arb(-1), arb(1)))
        return Iv(arb(-1), arb(1))
    return rng


def _meet(self: Iv, other: Iv) -> Iv:
    return Iv(_max([self.lo, other.lo]), _min([self.hi, other.hi]))


Iv.meet = _meet


class Atom(NamedTuple):
    """An elementary function: where it is defined and smooth, and the ranges of f, f', f''.

    ``domain(x)`` is True when f is defined at every point of ``x``; ``smooth(x)`` when f is
    C^2 (indeed C^infinity) on an open set containing ``x``; ``ranges[k](x)`` encloses the k-th
    derivative over ``x`` (required only where ``smooth``; ``ranges[0]`` wherever ``domain``).
    ``at`` evaluates f at a point ball.
    """

    name: str
    at: Callable[[arb], arb]
    domain: Callable[[Iv], bool]
    smooth: Callable[[Iv], bool]
    ranges: tuple


def _everywhere(x: Iv) -> bool:
    return True


def _positive(x: Iv) -> bool:
    return x.lo > 0


def _nonnegative(x: Iv) -> bool:
    return x.lo >= 0


def _above_minus_one(x: Iv) -> bool:
    return x.lo > -1


def _sigmoid(u: arb) -> arb:
    return 1 / (1 + (-u).exp())


_THIRD = arb(1) / 3
_R3 = _THIRD.sqrt()  # 1/sqrt(3): the turning points of atan'' (and of tanh'' after atanh)
_T3 = _R3.atanh()


def _m(at, turning=(), left=NEG, right=POS, a=NEG, b=POS):
    return lambda x: monotone_range(Monotone(at, turning, left, right), x, a, b)


def _tan_range(order: int):
    def rng(x: Iv) -> Iv:
        if not x.bounded:
            raise NotCertain("tan over an unbounded interval")
        t = x.ball().tan()
        if not t.is_finite():
            raise NotCertain("tan meets a pole")
        values = (t, 1 + t * t, 2 * t * (1 + t * t))
        return Iv.point(values[order])
    return rng


def _tan_smooth(x: Iv) -> bool:
    if not x.bounded or (x.hi - x.lo) >= 3:
        return False
    c = x.ball().cos()
    return c > 0 or c < 0


def _abs_range(order: int):
    def rng(x: Iv) -> Iv:
        if order == 0:
            low = arb(0) if not x.excludes_zero() else _min([abs(e) for e in (x.lo, x.hi)])
            return Iv(low, x.magnitude())
        if not x.excludes_zero():
            raise NotCertain("abs is not differentiable at 0")
        if order == 2:
            return Iv(arb(0), arb(0))
        return Iv(arb(1), arb(1)) if x.lo > 0 else Iv(arb(-1), arb(-1))
    return rng


def _floor_range(order: int):
    def rng(x: Iv) -> Iv:
        low = NEG if not _finite(x.lo) else _low(arb(x.lo.floor()))
        high = POS if not _finite(x.hi) else _high(arb(x.hi.floor()))
        return Iv(low, high) if order == 0 else Iv(arb(0), arb(0))
    return rng


def _floor_smooth(x: Iv) -> bool:
    """No integer in [lo, hi]: floor is constant on an open set around it."""
    return x.bounded and x.lo.floor() == x.hi.floor() and not x.lo.is_integer() and not x.hi.is_integer()


ATOMS = {
    "exp": Atom("exp", arb.exp, _everywhere, _everywhere,
                (_m(arb.exp, (), arb(0), POS),) * 3),
    "log": Atom("log", arb.log, _positive, _positive,
                (_m(arb.log, (), NEG, POS, a=arb(0)),
                 _m(lambda u: 1 / u, (), POS, arb(0), a=arb(0)),
                 _m(lambda u: -1 / (u * u), (), NEG, arb(0), a=arb(0)))),
    "log1p": Atom("log1p", arb.log1p, _above_minus_one, _above_minus_one,
                  (_m(arb.log1p, (), NEG, POS, a=arb(-1)),
                   _m(lambda u: 1 / (1 + u), (), POS, arb(0), a=arb(-1)),
                   _m(lambda u: -1 / ((1 + u) * (1 + u)), (), NEG, arb(0), a=arb(-1)))),
    "sqrt": Atom("sqrt", arb.sqrt, _nonnegative, _positive,
                 (_m(arb.sqrt, (), arb(0), POS, a=arb(0)),
                  _m(lambda u: 1 / (2 * u.sqrt()), (), POS, arb(0), a=arb(0)),
                  _m(lambda u: -1 / (4 * u * u.sqrt()), (), NEG, arb(0), a=arb(0)))),
    "sin": Atom("sin", arb.sin, _everywhere, _everywhere,
                (_periodic(arb.sin), _periodic(arb.cos), _periodic(lambda u: -u.sin()))),
    "cos": Atom("cos", arb.cos, _everywhere, _everywhere,
                (_periodic(arb.cos), _periodic(lambda u: -u.sin()), _periodic(lambda u: -u.cos()))),
    "tan": Atom("tan", arb.tan, _tan_smooth, _tan_smooth, (_tan_range(0), _tan_range(1), _tan_range(2))),
    "atan": Atom("atan", arb.atan, _everywhere, _everywhere,
                 (_m(arb.atan, (), -arb.pi() / 2, arb.pi() / 2),
                  _m(lambda u: 1 / (1 + u * u), (arb(0),), arb(0), arb(0)),
                  _m(lambda u: -2 * u / ((1 + u * u) * (1 + u * u)), (-_R3, _R3), arb(0), arb(0)))),
    "tanh": Atom("tanh", arb.tanh, _everywhere, _everywhere,
                 (_m(arb.tanh, (), arb(-1), arb(1)),
                  _m(lambda u: 1 - u.tanh() ** 2, (arb(0),), arb(0), arb(0)),
                  _m(lambda u: -2 * u.tanh() * (1 - u.tanh() ** 2), (-_T3, _T3), arb(0), arb(0)))),
    "sinh": Atom("sinh", arb.sinh, _everywhere, _everywhere,
                 (_m(arb.sinh, (), NEG, POS), _m(arb.cosh, (arb(0),), POS, POS), _m(arb.sinh, (), NEG, POS))),
    "cosh": Atom("cosh", arb.cosh, _everywhere, _everywhere,
                 (_m(arb.cosh, (arb(0),), POS, POS), _m(arb.sinh, (), NEG, POS), _m(arb.cosh, (arb(0),), POS, POS))),
    "softplus": Atom("softplus", lambda u: u.exp().log1p(), _everywhere, _everywhere,
                     (_m(lambda u: u.exp().log1p(), (), arb(0), POS),
                      _m(_sigmoid, (), arb(0), arb(1)),
                      _m(lambda u: _sigmoid(u) * (1 - _sigmoid(u)), (arb(0),), arb(0), arb(0)))),
    "abs": Atom("abs", abs, _everywhere, Iv.excludes_zero, (_abs_range(0), _abs_range(1), _abs_range(2))),
    "floor": Atom("floor", lambda u: arb(u.floor()), _everywhere, _floor_smooth,
                  (_floor_range(0), _floor_range(1), _floor_range(2))),
}


def power_range(x: Iv, c: fmpq, order: int = 0) -> Iv:
    """The range of d^order/du^order u**c over ``x`` for a constant rational c.

    Integer c: defined on R (c < 0: u != 0); other c: u > 0 (u >= 0 for the value when c > 0).
    The k-th derivative is coef * u**(c - k) with coef = c (c-1) ... (c-k+1).
    """
    coef, e = fmpq(1), c
    for k in range(order):
        coef, e = coef * (c - k), e - 1
    if coef == 0:
        return Iv(arb(0), arb(0))
    integer = e.q == 1
    if not integer or e < 0:
        if not integer and x.lo <= 0 and not (x.lo == 0 and e > 0):
            raise NotCertain("a non-integer power of a number that may be <= 0")
        if integer and not x.excludes_zero():
            raise NotCertain("a negative power of a number that may be 0")
    ea = exact_arb(e)
    at = (lambda u: u ** int(e.p)) if integer else (lambda u: u ** ea)
    if integer and e >= 0:
        even = int(e.p) % 2 == 0
        base = monotone_range(Monotone(at, (arb(0),) if even else (), POS if even else NEG, POS), x) if e > 0 else \
            Iv(arb(1), arb(1))
    elif integer:  # negative integer: one side of 0
        if x.lo > 0:
            base = monotone_range(Monotone(at, (), POS, arb(0)), x, a=arb(0))
        else:
            odd = int(-e.p) % 2 == 1
            base = monotone_range(Monotone(at, (), arb(0), NEG if odd else POS), x, b=arb(0))
    else:
        base = monotone_range(Monotone(at, (), arb(0) if e > 0 else POS, POS if e > 0 else arb(0)), x, a=arb(0))
    return base.scale(coef)
