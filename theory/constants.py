"""Exact decisions on constants: sign, zero, realness and size, with rigorous intervals at bounded precision.

A constant (a sympy expression without free symbols) is decided by
:func:`decide`:

1. a rigorous enclosure (:func:`enclose`, mpmath's outward-rounded interval
   arithmetic ``mpmath.iv``) at :data:`PRECISIONS` bits in turn, never beyond
   :data:`MAX_PRECISION_BITS`.  An enclosure that excludes 0 proves the sign;
   one whose function argument leaves the real domain (``sqrt`` or ``log`` of
   a provably negative number, a fractional power of one) proves the constant
   is not real;
2. if 0 stays inside at the largest precision, an exact proof that the constant
   is 0: sympy's ``simplify`` gives 0, or its minimal polynomial is ``x``;
3. otherwise the constant is undecided: :class:`Undecided`, which callers
   turn into a one-line refusal.

Floats never decide anything here; evalf is never called.  Every evaluation
is bounded: no precision above :data:`MAX_PRECISION_BITS`, and ``exp`` of an
argument above :data:`MAX_EXP_ARGUMENT` is refused (:class:`TooLarge`) rather
than computed.
"""
from __future__ import annotations

from typing import NamedTuple

import sympy
from mpmath import iv

__all__ = [
    "MAX_PRECISION_BITS",
    "PRECISIONS",
    "MAX_EXP_ARGUMENT",
    "NotReal",
    "TooLarge",
    "Undecided",
    "Decision",
    "enclose",
    "endpoints",
    "integer_ends",
    "decide",
    "magnitude_bits",
]

#: The largest precision (bits) at which a constant is ever evaluated (about 617 digits).
MAX_PRECISION_BITS = 2048
#: The precisions tried in turn; most constants are decided at the first.
PRECISIONS = (64, 256, MAX_PRECISION_BITS)
#: ``exp(u)`` with ``u`` above this is refused as too large (e**4000 ~ 2**5771) instead of evaluated.
MAX_EXP_ARGUMENT = 4000


class NotReal(Exception):
    """The constant is provably not a real number (e.g. ``sqrt`` of a negative number)."""


class TooLarge(Exception):
    """Evaluating the constant would need numbers beyond the evaluation limits."""


class Undecided(Exception):
    """The constant's sign (or realness, or a floor) could not be decided within the limits."""


class Decision(NamedTuple):
    """What :func:`decide` found: ``sign`` (-1, 0, 1), the exact ``value`` (0 when proven zero, else the
    constant itself) and an ``enclosure`` (mpmath.iv interval) of the value."""

    sign: int
    value: sympy.Expr
    enclosure: object


def _contains_zero(x) -> bool:
    return not (x.a > 0 or x.b < 0)


def endpoints(x):
    """The interval's exact ends as mpmath mpf (``x.a`` would round them to the current iv.prec)."""
    from mpmath import mp

    low, high = x._mpi_
    return mp.make_mpf(low), mp.make_mpf(high)


def integer_ends(x, *, ceiling: bool = False) -> tuple[int, int]:
    """floor (or ceiling) of both ends as exact Python ints (mp.floor would round to mp.prec)."""
    from mpmath.libmp import round_ceiling, round_floor, to_int

    rounding = round_ceiling if ceiling else round_floor
    low, high = x._mpi_
    return to_int(low, rounding), to_int(high, rounding)


def enclose(expr: sympy.Expr, prec: int):
    """A rigorous real interval (mpmath.iv.mpf) containing the constant ``expr``, at ``prec`` bits.

    Raises :class:`NotReal` when an operation provably leaves the reals,
    :class:`Undecided` when the enclosure is too wide to tell (a pole, a branch
    point, a floor jump inside it), :class:`TooLarge` beyond the evaluation limits.
    """
    if prec > MAX_PRECISION_BITS:
        raise ValueError(f"precision {prec} exceeds MAX_PRECISION_BITS = {MAX_PRECISION_BITS}")
    saved = iv.prec
    iv.prec = prec
    try:
        return _enclose(expr, {})
    finally:
        iv.prec = saved


def _enclose(node, memo):
    if node in memo:
        return memo[node]
    value = _node(node, memo)
    memo[node] = value
    return value


def _node(node, memo):
    if node.is_Integer:
        return iv.mpf(int(node))
    if node.is_Rational:
        return iv.mpf(int(node.p)) / iv.mpf(int(node.q))
    if node is sympy.pi:
        return iv.pi
    if node is sympy.E:
        return iv.e
    if node.is_Float:
        from mpmath import mpf

        return iv.mpf(mpf(node._mpf_))  # the binary number the Float is, exactly
    if node.free_symbols:
        raise ValueError(f"not a constant: {sympy.sstr(node)[:60]}")
    if node.has(sympy.I) or node in (sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
        raise NotReal(sympy.sstr(node)[:60])
    if node.is_Add:
        total = iv.mpf(0)
        for arg in node.args:
            total = total + _enclose(arg, memo)
        return total
    if node.is_Mul:
        product = iv.mpf(1)
        for arg in node.args:
            product = product * _enclose(arg, memo)
        return product
    if node.is_Pow:
        return _power(node, memo)
    if isinstance(node, sympy.exp):
        return _exp(_enclose(node.args[0], memo))
    (arg,) = node.args if len(node.args) == 1 else (None,)
    if arg is None:
        raise Undecided(f"no interval rule for {type(node).__name__}")
    x = _enclose(arg, memo)
    if isinstance(node, sympy.log):
        if x.b <= 0:
            raise NotReal(f"log of a number <= 0: {sympy.sstr(node)[:60]}")
        if not x.a > 0:
            raise Undecided(f"sign of the log argument in {sympy.sstr(node)[:60]}")
        return iv.log(x)
    if isinstance(node, sympy.sin):
        return iv.sin(x)
    if isinstance(node, sympy.cos):
        return iv.cos(x)
    if isinstance(node, sympy.tan):
        cosine = iv.cos(x)
        if _contains_zero(cosine):
            raise Undecided(f"tan near a pole: {sympy.sstr(node)[:60]}")
        return iv.sin(x) / cosine
    if isinstance(node, sympy.atan):
        return iv.atan2(x, iv.mpf(1))
    if isinstance(node, sympy.tanh):
        # tanh increases: enclose it at each end of x, so a large |x| never reaches exp
        return iv.mpf([_tanh_at(iv.mpf(x.a)).a, _tanh_at(iv.mpf(x.b)).b])
    if isinstance(node, sympy.Abs):
        if x.a >= 0:
            return x
        if x.b <= 0:
            return -x
        return iv.mpf([0, max(-x.a, x.b)])
    if isinstance(node, (sympy.floor, sympy.ceiling)):
        low, high = integer_ends(x, ceiling=isinstance(node, sympy.ceiling))
        if low == high:
            return iv.mpf(low)
        raise Undecided(f"{type(node).__name__} jumps inside the enclosure of {sympy.sstr(arg)[:60]}")
    raise Undecided(f"no interval rule for {type(node).__name__}")


def _tanh_at(x):
    """tanh at a point interval x: 1 - 2/(exp(2x) + 1), each operation outward rounded, or, where 2|x|
    exceeds MAX_EXP_ARGUMENT, within 2 e**-2|x| < 2**-4000 of +-1."""
    if 2 * x.a > MAX_EXP_ARGUMENT:
        return iv.mpf([(iv.mpf(1) - iv.mpf(2) ** -MAX_EXP_ARGUMENT).a, 1])
    if 2 * x.b < -MAX_EXP_ARGUMENT:
        return iv.mpf([-1, (iv.mpf(-1) + iv.mpf(2) ** -MAX_EXP_ARGUMENT).b])
    return 1 - 2 / (_exp(2 * x) + 1)


def _exp(x):
    """exp on an interval; refused above MAX_EXP_ARGUMENT (mpmath evaluates tiny results exactly as well)."""
    if x.b > MAX_EXP_ARGUMENT:
        raise TooLarge(f"exp of a number above {MAX_EXP_ARGUMENT}")
    return iv.exp(x)


def _power(node, memo):
    base, exponent = node.base, node.exp
    if exponent.is_Integer:
        x = _enclose(base, memo)
        if exponent < 0 and _contains_zero(x):
            raise Undecided(f"pole: the base of {sympy.sstr(node)[:60]} is not bounded away from 0")
        return x ** int(exponent)
    x = _enclose(base, memo)
    if x.b < 0 or (exponent.is_Rational and x.b <= 0 and exponent < 0):
        raise NotReal(f"a fractional power of a negative number: {sympy.sstr(node)[:60]}")
    if not x.a > 0:
        if x.b <= 0:
            raise NotReal(f"a fractional power of a number <= 0: {sympy.sstr(node)[:60]}")
        raise Undecided(f"sign of the base of {sympy.sstr(node)[:60]}")
    if exponent == sympy.Rational(1, 2):
        return iv.sqrt(x)
    y = _enclose(exponent, memo)
    return _exp(y * iv.log(x))


def magnitude_bits(enclosure) -> float:
    """log2 of the largest |value| in the enclosure (-inf for [0, 0])."""
    from mpmath import mp

    top = max(abs(end) for end in endpoints(enclosure))
    if top == 0:
        return float("-inf")
    return float(mp.log(top, 2))


def _proven_zero(expr: sympy.Expr) -> bool:
    """An exact proof that the constant is 0: sympy simplifies it to 0, or (for an algebraic number:
    rationals and radicals only) its minimal polynomial is x."""
    simplified = sympy.simplify(expr)
    if simplified == 0:
        return True
    if simplified.is_Number or expr.atoms(sympy.Function, sympy.NumberSymbol):
        return False
    x = sympy.Dummy("x")
    try:
        return sympy.minimal_polynomial(expr, x) == x
    except Exception:  # noqa: BLE001 - NotAlgebraic, NotImplementedError, ...: no proof
        return False


def decide(expr: sympy.Expr) -> Decision:
    """The sign of the real constant ``expr``, proven: an enclosure excluding 0, or an exact proof of 0.

    Raises :class:`NotReal` (provably not real), :class:`TooLarge`, or
    :class:`Undecided` (neither a sign nor an exact zero found within the limits).
    The exact proof of zero runs sympy's ``simplify``: call this under a time limit
    (the parser runs it within the budget's ``parse`` step).
    """
    if expr.is_Number:
        if expr in (sympy.nan, sympy.zoo, sympy.oo, -sympy.oo):
            raise NotReal(sympy.sstr(expr))
        value = enclose(expr, PRECISIONS[0])
        return Decision(int(bool(expr > 0)) - int(bool(expr < 0)), expr, value)
    last = None
    for prec in PRECISIONS:
        try:
            value = enclose(expr, prec)
        except Undecided as reason:
            last = reason
            continue
        if value.a > 0:
            return Decision(1, expr, value)
        if value.b < 0:
            return Decision(-1, expr, value)
        last = Undecided(f"|value| < 2**{magnitude_bits(value):.0f} at {prec} bits")
    if _proven_zero(expr):
        return Decision(0, sympy.Integer(0), iv.mpf(0))
    raise Undecided(str(last) if last else "undecided")
