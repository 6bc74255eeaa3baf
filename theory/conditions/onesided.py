"""Exact one-sided directional derivatives: the certificate that J has a kink (is not differentiable) at a point.

For an exact point x_s and an exact direction d, :func:`one_sided_derivatives`
returns D+(d) = lim_{t -> 0+} (J(x_s + t d) - J(x_s)) / t and D+(-d), exactly:

1. J is restricted to the line, t a positive symbol;
2. every fractional power or Abs whose base vanishes at t = 0 is rewritten
   exactly: a base b(t) = t^k b~(t) with b~(0) != 0 (polynomial division) gives
   b^e = t^(k e) b~^e and |b| = t^k sign(b~(0)) b~ for small t > 0;
3. the limit is sympy's (Gruntz), confirmed by rigorous interval enclosures of
   the difference quotient at t = 2^-40 and 2^-80 (mpmath.iv at 300 bits), which
   must approach it.

If J were differentiable at x_s, D+(-d) = -D+(d); so D+(d) + D+(-d) != 0
(decided by :func:`~bcast.theory.conditions.exact.exact_sign`) proves a kink.
Anything undecided returns None: no kink is claimed from floating point.
"""
from __future__ import annotations

from typing import NamedTuple

import sympy

from bcast.theory.conditions.exact import exact_sign
from bcast.theory.conditions.sympy_guard import guarded

__all__ = ["Kink", "one_sided_derivatives", "kink_at"]

_T = sympy.Symbol("t", positive=True)


class Kink(NamedTuple):
    """A verified kink: J is not differentiable at ``point`` (exact), seen along ``direction``."""

    point: tuple
    direction: tuple
    plus: sympy.Expr
    minus: sympy.Expr
    J: sympy.Expr

    def certificate(self) -> dict:
        return {
            "point": [sympy.sstr(v) for v in self.point],
            "point_float": [float(v) for v in self.point],
            "direction": [sympy.sstr(v) for v in self.direction],
            "D_plus_d": sympy.sstr(self.plus),
            "D_plus_minus_d": sympy.sstr(self.minus),
            "J": sympy.sstr(self.J),
            "J_float": float(self.J) if self.J.is_finite else None,
            "reason": "D+(d) + D+(-d) != 0, but a differentiable J has D+(-d) = -D+(d)",
        }


def _split_vanishing(base):
    """(k, rest) with base(t) = t^k rest(t), rest(0) != 0, for a polynomial base in t; else None."""
    if not base.is_polynomial(_T):
        return None
    poly = sympy.Poly(sympy.expand(base), _T)
    if poly.is_zero:
        return None
    k = min(monom[0] for monom in poly.monoms())
    rest = sympy.expand(sympy.cancel(poly.as_expr() / _T**k))
    return k, rest


def _rewrite(line):
    """``line`` with each branch point at t = 0 factored out exactly (see the module docstring), or None."""
    def visit(node):
        if node.is_Atom:
            return node
        args = [visit(a) for a in node.args]
        if any(a is None for a in args):
            return None
        node = node.func(*args) if args != list(node.args) else node
        if isinstance(node, sympy.Abs):
            base = node.args[0]
            if base.xreplace({_T: 0}) != 0:
                return node
            split = _split_vanishing(base)
            if split is None:
                return None
            k, rest = split
            sign = exact_sign(rest.xreplace({_T: 0}))
            if not sign:
                return None
            return _T**k * sign * rest
        if node.is_Pow and not (node.exp.is_Integer and node.exp >= 0):
            base = node.base
            if not base.has(_T) or sympy.expand(base.xreplace({_T: 0})) != 0:
                return node
            split = _split_vanishing(base)
            if split is None:
                return None
            k, rest = split
            if not node.exp.is_Integer and exact_sign(rest.xreplace({_T: 0})) != 1:
                return None  # a fractional power of a negative number: J is not real there
            return _T ** (k * node.exp) * rest**node.exp
        return node

    return visit(line)


def _quotient_enclosure(quotient, t_value):
    from bcast.theory.intervals import IntervalProgram, Unresolved, interval_number, interval_precision

    try:
        with interval_precision(300):
            (box,) = IntervalProgram([quotient], [_T]).evaluate([interval_number(t_value)])
            return box
    except (Unresolved, ValueError, TypeError, ZeroDivisionError):
        return None


def _directional(expr, symbols, point, direction, J0):
    line = expr.xreplace({s: p + _T * d for s, p, d in zip(symbols, point, direction)})
    line = _rewrite(line)
    if line is None:
        return None
    quotient = (line - J0) / _T
    limit, _ = guarded(lambda: sympy.limit(quotient, _T, 0, "+"))
    if limit is None or limit.has(sympy.AccumBounds, sympy.nan, sympy.zoo) or not limit.is_number:
        return None
    if limit.is_extended_real is not True:
        return None  # J leaves the reals along this direction: no real one-sided derivative
    if limit.is_infinite:
        return limit
    # second method: rigorous enclosures of the quotient must close in on the limit
    near = _quotient_enclosure(quotient, sympy.Rational(1, 2**80))
    far = _quotient_enclosure(quotient, sympy.Rational(1, 2**40))
    if near is None or far is None:
        return None
    from bcast.theory.intervals import enclose_constant, interval_precision

    with interval_precision(300):
        value = enclose_constant(limit)
        gap_near = max(abs(near.b - value.a), abs(value.b - near.a))
        gap_far = max(abs(far.b - value.a), abs(value.b - far.a))
    scale = 1 + abs(float(value.a))
    if not (float(gap_near) <= 1e-6 * scale and float(gap_near) <= float(gap_far) + 1e-30):
        return None
    return limit


def one_sided_derivatives(expr, symbols, point, direction):
    """(D+(d), D+(-d), J(point)) exactly (sympy numbers, possibly +-oo), or None if undecided."""
    point = [sympy.Rational(v) if not isinstance(v, sympy.Basic) else v for v in point]
    direction = [sympy.Rational(v) if not isinstance(v, sympy.Basic) else v for v in direction]
    J0 = sympy.sympify(expr).xreplace(dict(zip(symbols, point)))
    if not J0.is_finite or J0.has(sympy.zoo, sympy.nan):
        return None
    plus = _directional(expr, symbols, point, direction, J0)
    minus = _directional(expr, symbols, point, [-d for d in direction], J0)
    if plus is None or minus is None:
        return None
    return plus, minus, J0


def kink_at(expr, symbols, point, directions):
    """A verified :class:`Kink` at the exact ``point`` along one of ``directions``, or None."""
    for direction in directions:
        found = one_sided_derivatives(expr, symbols, point, direction)
        if found is None:
            continue
        plus, minus, J0 = found
        if plus.is_infinite or minus.is_infinite:  # a differentiable J has finite directional derivatives
            return Kink(tuple(point), tuple(direction), plus, minus, J0)
        if exact_sign(plus + minus) not in (0, None):
            return Kink(tuple(point), tuple(direction), plus, minus, J0)
    return None
