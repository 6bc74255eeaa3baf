"""Rigorous interval enclosures (mpmath.iv) of sympy expressions over boxes.

Used wherever a verdict needs a *proof* that a quantity is bounded on a box:
C1's omega_0 (bcast.theory.conditions), the re-verification of witnesses in
proofs_checks, the exact signs of :mod:`bcast.theory.conditions.exact`
(:func:`enclose_constant`, real algebraic numbers by their isolating intervals).
Every operation is evaluated only where it is smooth; anything else raises
:class:`Unresolved`, so an enclosure is never silently wrong.  Two opt-in
relaxations, for value bounds only: ``closed=True`` encloses u^p (p > 0) on a
base touching 0 (continuous there, not smooth), ``unbounded=True`` accepts
infinite enclosures (a lower bound of 1 + x^2 on R).  :func:`interval_precision`
sets the working precision (mpmath.iv has no ``workprec``).

A bound that decides a verdict is computed in exact rationals (:func:`exact_ends`,
:func:`magnitude`, :func:`max_row_sum`) and rounded outward once, to the tightest
double (:func:`round_up`, :func:`round_down`), never summed in floats.
"""
from __future__ import annotations

import contextlib
import math
import sys
from fractions import Fraction
from functools import reduce

import numpy as np
import sympy
from mpmath import iv, mp, mpf

__all__ = ["IntervalProgram", "Unresolved", "enclose_constant", "exact_ends", "interval_precision", "interval_bounds",
           "interval_number", "magnitude", "max_row_sum", "round_down", "round_up", "to_fraction", "upper_float"]


@contextlib.contextmanager
def interval_precision(bits: int):
    """Run the enclosed interval evaluations at ``bits`` bits (mpmath.iv has no workprec)."""
    previous = iv.prec
    iv.prec = max(int(bits), previous)
    try:
        yield
    finally:
        iv.prec = previous


class Unresolved(Exception):
    """The interval enclosure is infinite or leaves a function's smooth domain."""


def interval_number(value) -> "iv.mpf":
    """A rigorous enclosure of the real constant ``value`` at the current ``iv.prec``
    (:func:`bcast.theory.constants.enclose`); :class:`Unresolved` when it cannot be enclosed."""
    from bcast.theory import constants

    if isinstance(value, sympy.CRootOf) and value.is_real:
        return _algebraic_root(value)
    try:
        return constants.enclose(value, iv.prec)
    except (constants.NotReal, constants.Undecided, constants.TooLarge, ValueError) as exc:
        raise Unresolved(f"constant {sympy.sstr(value)[:60]}: {exc}") from None


def _algebraic_root(root) -> "iv.mpf":
    """A real root of a polynomial by its exact isolating interval, refined to the working precision."""
    from fractions import Fraction

    def exact(q):  # sympy's ground rationals (python or flint)
        return Fraction(int(getattr(q, "numerator", getattr(q, "p", q))), int(getattr(q, "denominator", getattr(q, "q", 1))))

    interval = root._get_interval()
    width = Fraction(1, 2 ** iv.prec) * max(1, abs(exact(interval.a)))
    for _ in range(4 * iv.prec):
        if exact(interval.b) - exact(interval.a) <= width:
            break
        interval = interval.refine()
    a, b = exact(interval.a), exact(interval.b)
    low = iv.mpf(a.numerator) / iv.mpf(a.denominator)
    high = iv.mpf(b.numerator) / iv.mpf(b.denominator)
    return iv.mpf([low.a, high.b])


def _monotone(function, x) -> "iv.mpf":
    """Enclosure of an increasing function, evaluated at 30 extra bits and padded outward."""
    with mp.workprec(90):
        lo = function(mpf(x.a.a))
        hi = function(mpf(x.b.b))
        pad = mpf(2) ** -60
    return iv.mpf([lo - abs(lo) * pad - mpf(2) ** -1000, hi + abs(hi) * pad + mpf(2) ** -1000])


def _excludes_zero(x) -> bool:
    return x.a > 0 or x.b < 0


class IntervalProgram:
    """Interval (mpmath.iv) evaluation of a list of sympy expressions, cse-shared.

    Every operation is evaluated only where it is smooth: a fractional power,
    log or Abs needs its argument bounded away from the kink, a negative power
    its base bounded away from 0; otherwise :class:`Unresolved` is raised (the
    caller subdivides).  Infinite enclosures raise as well.
    """

    def __init__(self, exprs, symbols, *, closed=False, unbounded=False):
        # closed=True: also enclose u^p (p > 0) for u >= 0 touching 0 -- the value of a continuous
        # function, for value bounds only (it is not smooth there, so never for C1's smoothness proofs)
        self.closed = closed
        self.unbounded = unbounded  # accept infinite enclosures (e.g. a lower bound of 1 + x^2 on R)
        self.symbols = tuple(symbols)
        self.replacements, self.outputs = sympy.cse(list(exprs), order="none")

    def __call__(self, lower, upper):
        """Enclosures of the outputs on the box [lower, upper] (floats, one pair per symbol)."""
        return self.evaluate([iv.mpf([float(a), float(b)]) for a, b in zip(lower, upper)])

    def evaluate(self, intervals):
        """Enclosures of the outputs for interval inputs: one ``mpmath.iv.mpf`` per symbol, in order.

        Evaluated at the caller's ``iv.prec``; raises :class:`Unresolved` where an
        operation is not smooth on its argument's enclosure or an enclosure is unbounded.
        """
        intervals = list(intervals)
        if len(intervals) != len(self.symbols):
            raise ValueError(f"expected {len(self.symbols)} intervals (one per symbol), got {len(intervals)}")
        env = dict(zip(self.symbols, intervals))
        try:
            for symbol, sub in self.replacements:
                env[symbol] = self._eval(sub, env)
            return [self._eval(out, env) for out in self.outputs]
        except (ValueError, ZeroDivisionError, ArithmeticError, TypeError) as exc:
            raise Unresolved(str(exc)) from None

    def _eval(self, node, env):
        if node in env:
            return env[node]
        value = self._node(node, env)
        if not self.unbounded and not (math.isfinite(float(value.a)) and math.isfinite(float(value.b))):
            raise Unresolved(f"unbounded enclosure of {sympy.sstr(node)[:60]}")
        env[node] = value
        return value

    def _node(self, node, env):
        if node.is_Number or node.is_NumberSymbol:
            return interval_number(node)
        if isinstance(node, sympy.CRootOf):
            return _root_enclosure(node)
        args = [self._eval(arg, env) for arg in node.args] if not node.is_Pow else None
        if node.is_Add:
            return reduce(lambda a, b: a + b, args)
        if node.is_Mul:
            return reduce(lambda a, b: a * b, args)
        if node.is_Pow:
            base = self._eval(node.base, env)
            exponent = node.exp
            if exponent.is_Integer:
                if exponent < 0 and not _excludes_zero(base):
                    raise Unresolved("pole: base of a negative power contains 0")
                return base ** int(exponent)
            if not base.a > 0:
                if self.closed and base.a >= 0 and exponent.is_Rational and exponent > 0:
                    power = float(exponent)
                    top = _monotone(lambda v: v ** mpf(power), iv.mpf([base.b, base.b]))
                    return iv.mpf([0, top.b])
                raise Unresolved("branch: base of a fractional power not bounded away from 0")
            if exponent == sympy.Rational(1, 2):
                return iv.sqrt(base)
            return iv.exp(self._eval(exponent, env) * iv.log(base))
        (arg,) = args if len(args) == 1 else (None,)
        if isinstance(node, sympy.exp):
            return iv.exp(arg)
        if isinstance(node, sympy.log):
            if not arg.a > 0:
                raise Unresolved("log argument not bounded away from 0")
            return iv.log(arg)
        if isinstance(node, sympy.sin):
            return iv.sin(arg)
        if isinstance(node, sympy.cos):
            return iv.cos(arg)
        if isinstance(node, sympy.tan):
            cosine = iv.cos(arg)
            if not _excludes_zero(cosine):
                raise Unresolved("tan: cos of the argument contains 0")
            return iv.sin(arg) / cosine
        if isinstance(node, sympy.atan):
            return _monotone(mp.atan, arg)
        if isinstance(node, sympy.tanh):
            return _monotone(mp.tanh, arg)
        if isinstance(node, sympy.Abs):
            if arg.a > 0:
                return arg
            if arg.b < 0:
                return -arg
            raise Unresolved("Abs argument contains its kink 0")
        if isinstance(node, sympy.sign):
            if _excludes_zero(arg):
                return iv.mpf(1 if arg.a > 0 else -1)
            raise Unresolved("sign argument contains its jump 0")
        if isinstance(node, (sympy.DiracDelta, sympy.Heaviside)) and len(args) == 1:
            if _excludes_zero(arg):
                return iv.mpf(0 if isinstance(node, sympy.DiracDelta) or arg.b < 0 else 1)
            raise Unresolved(f"{type(node).__name__} argument contains 0")
        if isinstance(node, (sympy.floor, sympy.ceiling)):
            lo, hi = mp.floor(arg.a.a), mp.floor(arg.b.b)
            if lo == hi and lo != arg.a.a:
                return iv.mpf(lo if isinstance(node, sympy.floor) else lo + 1)
            raise Unresolved(f"{type(node).__name__} jumps inside the enclosure")
        raise Unresolved(f"no interval rule for {type(node).__name__}")


def _root_enclosure(root) -> "iv.mpf":
    """A real algebraic root (CRootOf) enclosed by its exact isolating interval, refined to iv.prec bits."""
    if not root.is_real:
        raise Unresolved(f"complex root {root}")
    tolerance = sympy.Rational(1, 2 ** (iv.prec + 8))
    centre = root.eval_rational(dx=tolerance, n=max(15, iv.prec // 3))  # |root - centre| <= tolerance
    return iv.mpf([interval_number(centre - tolerance).a, interval_number(centre + tolerance).b])


def enclose_constant(value) -> "iv.mpf":
    """A rigorous enclosure of a real sympy constant at the current ``iv.prec``.

    Evaluated operation by operation by :class:`IntervalProgram` (rationals, pi, E,
    algebraic roots by their exact isolating intervals); raises :class:`Unresolved`
    when an operation leaves its smooth domain or a part has no interval rule.
    """
    (box,) = IntervalProgram([sympy.sympify(value)], []).evaluate([])
    return box


def upper_float(value) -> float:
    """A float >= max |value| over the interval (rounded up)."""
    magnitude = max(abs(float(value.a)), abs(float(value.b)))
    return math.nextafter(magnitude, math.inf)


def to_fraction(value) -> Fraction:
    """``value`` as an exact Fraction: Fraction, int, finite float, sympy Rational or a finite mpmath mpf
    (a point interval too).  Raises ValueError for infinities, NaN and irrational sympy numbers."""
    if isinstance(value, Fraction):
        return value
    if isinstance(value, (int, np.integer)):
        return Fraction(int(value))
    if isinstance(value, (float, np.floating)):
        if not math.isfinite(value):
            raise ValueError(f"not a finite number: {value}")
        return Fraction(float(value))
    if isinstance(value, sympy.Basic) and not isinstance(value, sympy.Float):  # a Float is exact binary: via _mpf_
        if not value.is_Rational:
            raise ValueError(f"not a rational: {sympy.sstr(value)[:60]}")
        return Fraction(int(value.p), int(value.q))
    raw = getattr(value, "_mpf_", None)
    if raw is None:
        interval = getattr(value, "_mpi_", None)
        if interval is None or interval[0] != interval[1]:
            raise ValueError(f"cannot convert {value!r} exactly")
        raw = interval[0]
    return _raw_fraction(raw)


def _raw_fraction(raw) -> Fraction:
    """The exact value of a raw mpmath mpf tuple (sign, man, exp, bc); ValueError for inf/nan."""
    from mpmath.libmp import fnan, finf, fninf

    if raw in (finf, fninf, fnan):
        raise ValueError("not a finite number")
    sign, man, exp, _ = raw
    value = Fraction(int(man) << exp) if exp >= 0 else Fraction(int(man), 1 << -exp)
    return -value if sign else value


def exact_ends(x) -> tuple[Fraction, Fraction]:
    """The exact ends of the interval ``x`` (mpmath.iv.mpf) as Fractions; ValueError if one is infinite."""
    low, high = x._mpi_
    return _raw_fraction(low), _raw_fraction(high)


def magnitude(x) -> Fraction:
    """max |v| over the interval ``x``, exactly (a Fraction); ValueError if the interval is unbounded."""
    low, high = exact_ends(x)
    return max(abs(low), abs(high))


def round_up(value) -> float:
    """The least double >= ``value`` (exact: Fraction, int, float, sympy Rational); inf above the float range."""
    q = to_fraction(value)
    try:
        result = q.numerator / q.denominator  # int / int is correctly rounded (to nearest)
    except OverflowError:
        return math.inf if q > 0 else -sys.float_info.max
    return math.nextafter(result, math.inf) if Fraction(result) < q else result


def round_down(value) -> float:
    """The greatest double <= ``value`` (exact: Fraction, int, float, sympy Rational); -inf below the float range."""
    return -round_up(-to_fraction(value))


def max_row_sum(entry_bounds, m: int) -> Fraction:
    """max_r sum_c |H_rc| (>= the spectral norm of a symmetric H), exactly, from exact bounds
    ``{(r, c): Fraction}`` on the upper triangle (r <= c) of an m x m matrix."""
    rows = [Fraction(0)] * m
    for (r, c), bound in entry_bounds.items():
        bound = abs(to_fraction(bound))
        rows[r] += bound
        if c != r:
            rows[c] += bound
    return max(rows, default=Fraction(0))


def interval_bounds(program, lower, upper, *, budget=512):
    """Bounds on max |e| over the box for each output, by exhaustive bisection.

    Returns ``(bounds, boxes, None)``, or ``(None, boxes, (lo, hi, reason))`` when a
    sub-box stays unresolved within ``budget`` evaluations.
    """
    bounds = np.zeros(len(program.outputs))
    queue = [(np.asarray(lower, float), np.asarray(upper, float))]
    evaluated = 0
    while queue:
        lo, hi = queue.pop()
        if evaluated >= budget:
            return None, evaluated, (lo, hi, "subdivision budget exhausted")
        evaluated += 1
        try:
            values = program(lo, hi)
        except Unresolved as exc:
            width = hi - lo
            k = int(np.argmax(width))
            middle = lo[k] + width[k] / 2
            if not (lo[k] < middle < hi[k]) or width[k] < 1e-9 * max(1.0, abs(middle)):
                return None, evaluated, (lo, hi, str(exc))
            left_hi, right_lo = hi.copy(), lo.copy()
            left_hi[k] = middle
            right_lo[k] = middle
            queue.append((right_lo, hi))
            queue.append((lo, left_hi))
            continue
        bounds = np.maximum(bounds, [upper_float(v) for v in values])
    return bounds, evaluated, None
