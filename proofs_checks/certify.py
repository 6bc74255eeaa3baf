"""Re-verification of witnesses: floats may search, only exact or interval arithmetic decides.

A claim of the proof of Theorem 1 is a statement about one pair of steps (2k, 2k+1)
given the state x(2k), the perturbation beta(2k), the step k, the gains and e.  The
simulated trajectory is floating-point, so a float comparison that looks violated is
only a *candidate*.  A candidate becomes a witness only after its two sides have been
evaluated again at the pair taken as given inputs:

- x(2k) and beta(2k): the floats the search found, as the exact binary rationals they are;
- a(2k+1), c(2k+1), c(2k): the schedules' exact forms at k (``schedule.expr`` in the step
  symbol; a power law's exact parameters give e.g. 21/10 / 153^(31/20));
- e: the decimal it prints as (:func:`bcast.theory.gains.exact_number`), like the gains;
- J: the task's sympy expression (``task.expr``), evaluated exactly (Fractions) when it is a
  polynomial with rational coefficients and all inputs are rational, else in outward-rounded
  interval arithmetic (:class:`bcast.theory.intervals.IntervalProgram`, mpmath.iv at
  :data:`PRECISION` bits).

:class:`Real` is the number type of that evaluation: an exact Fraction while every input is
rational, an outward-rounded interval once an irrational number enters.  Every decision
(a comparison, a sign, a branch of eq. (13)) is taken only when it is certain: exact
comparison, or disjoint enclosures; otherwise :class:`Undecided` is raised and the
candidate stays unverified (the claim's verdict then says what floating point saw).

:class:`ExactModel` (one per :class:`bcast.proofs_checks.evidence.ProofEvidence`, its
``exact`` part) evaluates J, grad J and the gains; :class:`ExactPair` is one sampled pair
with the paper's quantities (Delta J, d_ij, gamma(d)_ij, eq. (13)'s ahat) as Reals;
:func:`verification` is the ``witness["verification"]`` entry of a verified witness.
"""
from __future__ import annotations

import math
from contextlib import contextmanager
from fractions import Fraction
from functools import cached_property

from mpmath import iv, libmp

from bcast.errors import InputError

__all__ = ["PRECISION", "SEMANTICS", "Undecided", "Real", "lt", "le", "gt", "differ", "minimum", "maximum",
           "clip", "sqrt", "hull", "precision", "ExactModel", "ExactPair", "verification"]

#: Working precision (bits) of the interval enclosures.
PRECISION = 256

#: What a verified witness asserts, stated in every ``verification`` entry.
SEMANTICS = (
    "the simulated trajectory is floating-point, so the witness is not 'the trajectory': it is the pair "
    "(x(2k), beta(2k), k) taken as given inputs of the claim -- the floats x(2k), beta(2k) as the exact binary "
    "rationals they are, the gains a(2k+1), c(2k+1), c(2k) from the schedules' exact forms at k and e as its "
    "decimal -- at which both sides of the claim are evaluated again, exactly or in outward-rounded intervals"
)


_IV_TYPE = type(iv.mpf(0))


class Undecided(ArithmeticError):
    """No certain decision: the enclosures overlap, an input is not finite, or J has no exact form here."""


# ---------------------------------------------------------------- the number type


def _fraction(raw) -> Fraction:
    """An mpmath raw mpf tuple (finite) as the exact Fraction it is."""
    sign, man, exp, _ = raw
    if raw in (libmp.finf, libmp.fninf, libmp.fnan):
        raise Undecided("unbounded enclosure")
    value = Fraction(man) * (Fraction(2) ** exp if exp >= 0 else Fraction(1, 2 ** -exp))
    return -value if sign else value


class Real:
    """A real number known exactly (``q``, a Fraction) or enclosed (``interval``, an mpmath.iv interval).

    Arithmetic stays exact while both operands are; otherwise it is interval arithmetic at
    the working precision of :func:`precision`.  Create with :meth:`of`.
    """

    __slots__ = ("q", "_interval")

    def __init__(self, q=None, interval=None):
        self.q = q
        self._interval = interval

    @staticmethod
    def of(value) -> "Real":
        """``value`` (Real, Fraction, int, finite float, sympy Rational, mpmath interval) as a Real."""
        if isinstance(value, Real):
            return value
        if isinstance(value, (Fraction, int)) and not isinstance(value, bool):
            return Real(q=Fraction(value))
        if isinstance(value, float):
            if not math.isfinite(value):
                raise Undecided(f"non-finite input {value!r}")
            return Real(q=Fraction(value))
        if getattr(value, "is_Rational", False):
            return Real(q=Fraction(int(value.p), int(value.q)))
        if isinstance(value, _IV_TYPE):
            lo, hi = value._mpi_
            if libmp.fnan in (lo, hi) or lo in (libmp.finf, libmp.fninf) or hi in (libmp.finf, libmp.fninf):
                raise Undecided("unbounded enclosure")
            return Real(interval=value)
        raise TypeError(f"not a real number: {value!r}")

    @property
    def exact(self) -> bool:
        return self.q is not None

    @property
    def interval(self):
        if self._interval is None:
            self._interval = iv.mpf(self.q.numerator) / iv.mpf(self.q.denominator)
        return self._interval

    def bounds(self) -> tuple[Fraction, Fraction]:
        """(lower, upper) as exact Fractions (equal when exact)."""
        if self.exact:
            return self.q, self.q
        lo, hi = self.interval._mpi_
        return _fraction(lo), _fraction(hi)

    def _binary(self, other, op, interval_op):
        other = Real.of(other)
        if self.exact and other.exact:
            return Real(q=op(self.q, other.q))
        return Real.of(interval_op(self.interval, other.interval))

    def __add__(self, other):
        return self._binary(other, lambda a, b: a + b, lambda a, b: a + b)

    def __radd__(self, other):
        return Real.of(other) + self

    def __sub__(self, other):
        return self._binary(other, lambda a, b: a - b, lambda a, b: a - b)

    def __rsub__(self, other):
        return Real.of(other) - self

    def __mul__(self, other):
        return self._binary(other, lambda a, b: a * b, lambda a, b: a * b)

    def __rmul__(self, other):
        return Real.of(other) * self

    def __truediv__(self, other):
        other = Real.of(other)
        if other.exact and other.q == 0:
            raise Undecided("division by zero")
        if not other.exact and other.sign_or_none() is None:
            raise Undecided("division by an enclosure that contains 0")
        return self._binary(other, lambda a, b: a / b, lambda a, b: a / b)

    def __rtruediv__(self, other):
        return Real.of(other) / self

    def __neg__(self):
        return Real(q=-self.q) if self.exact else Real(interval=-self.interval)

    def __abs__(self):
        if self.exact:
            return Real(q=abs(self.q))
        s = self.sign_or_none()
        if s is not None:
            return self if s > 0 else -self
        lo, hi = self.bounds()
        return hull(Fraction(0), max(-lo, hi))

    def sign_or_none(self):
        """-1, 0 or 1 when certain, else None."""
        if self.exact:
            return (self.q > 0) - (self.q < 0)
        lo, hi = self.interval._mpi_
        if libmp.mpf_gt(lo, libmp.fzero):
            return 1
        if libmp.mpf_lt(hi, libmp.fzero):
            return -1
        return None

    def sign(self) -> int:
        """-1, 0 or 1; raises :class:`Undecided` when the enclosure contains 0."""
        s = self.sign_or_none()
        if s is None:
            raise Undecided("the sign of an enclosure that contains 0")
        return s

    def to_json(self) -> dict:
        """``{"exact": "p/q", "approx": float}`` or ``{"lower": float <= x, "upper": float >= x}``."""
        if self.exact:
            return {"exact": str(self.q), "approx": float(self.q)}
        lo, hi = self.interval._mpi_
        return {"lower": libmp.to_float(lo, rnd=libmp.round_floor),
                "upper": libmp.to_float(hi, rnd=libmp.round_ceiling)}

    def __repr__(self):
        return f"Real({self.q})" if self.exact else f"Real({self.interval})"


def compare(a, b) -> int:
    """-1, 0 or 1 for a < b, a = b, a > b; raises :class:`Undecided` unless certain (0 only when both are exact)."""
    a, b = Real.of(a), Real.of(b)
    if a.exact and b.exact:
        return (a.q > b.q) - (a.q < b.q)
    a_lo, a_hi = a.interval._mpi_
    b_lo, b_hi = b.interval._mpi_
    if libmp.mpf_lt(a_hi, b_lo):
        return -1
    if libmp.mpf_gt(a_lo, b_hi):
        return 1
    raise Undecided("the enclosures overlap")


def lt(a, b) -> bool:
    return compare(a, b) < 0


def le(a, b) -> bool:
    return compare(a, b) <= 0


def gt(a, b) -> bool:
    return compare(a, b) > 0


def differ(a, b) -> bool:
    """a != b: exact comparison, or disjoint enclosures (True); equal exact values (False); else Undecided."""
    return compare(a, b) != 0


def minimum(a, b) -> Real:
    """min(a, b), continuous: no decision needed (the enclosure of the min of two enclosures)."""
    a, b = Real.of(a), Real.of(b)
    if a.exact and b.exact:
        return Real(q=min(a.q, b.q))
    (a_lo, a_hi), (b_lo, b_hi) = a.bounds(), b.bounds()
    return hull(min(a_lo, b_lo), min(a_hi, b_hi))


def maximum(*values) -> Real:
    """max of the values, continuous."""
    values = [Real.of(v) for v in values]
    if all(v.exact for v in values):
        return Real(q=max(v.q for v in values))
    bounds = [v.bounds() for v in values]
    return hull(max(lo for lo, _ in bounds), max(hi for _, hi in bounds))


def hull(lo: Fraction, hi: Fraction) -> Real:
    """The interval [lo, hi] of two binary-rational endpoints (rounded outward if they are not)."""
    lower = Real(q=lo).interval
    upper = Real(q=hi).interval
    return Real(interval=iv.mpf([lower.a, upper.b]))


def clip(d, e) -> Real:
    """gamma(d) = sgn(d) min(|d|, e) = max(-e, min(e, d)) for e > 0 (the Notation's saturation), continuous.

    Increasing in d and monotone in e for each sign of d, so the extremes over the
    enclosures are at their corners.
    """
    d, e = Real.of(d), Real.of(e)

    def exact_clip(x, level):
        return max(-level, min(level, x))

    if d.exact and e.exact:
        return Real(q=exact_clip(d.q, e.q))
    (d_lo, d_hi), (e_lo, e_hi) = d.bounds(), e.bounds()
    if e_lo <= 0:
        raise Undecided("saturation level not bounded away from 0")
    lower = min(exact_clip(d_lo, e_lo), exact_clip(d_lo, e_hi))
    upper = max(exact_clip(d_hi, e_lo), exact_clip(d_hi, e_hi))
    return hull(lower, upper)


def sqrt(x) -> Real:
    """The square root (exact for a rational square)."""
    x = Real.of(x)
    if x.exact:
        if x.q < 0:
            raise Undecided("square root of a negative number")
        p, q = math.isqrt(x.q.numerator), math.isqrt(x.q.denominator)
        if p * p == x.q.numerator and q * q == x.q.denominator:
            return Real(q=Fraction(p, q))
    lo, _ = x.bounds()
    if lo < 0:
        raise Undecided("square root of an enclosure that reaches below 0")
    return Real.of(iv.sqrt(x.interval))


@contextmanager
def precision(bits: int = PRECISION):
    """mpmath.iv at ``bits`` bits inside the block (mpmath's precision is global state)."""
    old = iv.prec
    iv.prec = bits
    try:
        yield
    finally:
        iv.prec = old


# ---------------------------------------------------------------- J, grad J, the gains


class ExactModel:
    """J, grad J, the gains and e of one task, gains and e, evaluated exactly or in intervals.

    Evaluate inside :func:`precision`.  Everything is built on first use: the sympy forms
    (``task.expr``; a polynomial with rational coefficients is evaluated in Fractions), the
    interval programs, and one Real per gain and step.
    """

    def __init__(self, task, gains, e):
        from bcast.theory.gains import exact_number

        self.task, self.gains = task, gains
        self.e = Real(q=exact_number("e", e))
        self._gains_at = {}
        self._pairs = {}

    # -- the symbolic forms (refusals become Undecided: a claim then stays unverified)
    @cached_property
    def _symbolic(self):
        if self._structure is not None:  # term by term: never the sympy of the whole J
            return InputError("J is written with sums: evaluated term by term")
        try:
            return self.task.expr, tuple(self.task.symbols)
        except InputError as exc:
            return exc

    @property
    def _structure(self):
        return getattr(self.task, "structure", None)

    def _form(self):
        form = self._symbolic
        if isinstance(form, InputError):
            raise Undecided(f"J has no symbolic form here: {form}")
        return form

    @cached_property
    def _polynomial(self):
        """J as [(exponents, Fraction coefficient)] when it is a polynomial with rational coefficients, else None."""
        import sympy

        try:
            expr, symbols = self._form()
        except Undecided:
            return None  # no symbolic form: J is evaluated (and refused) by the interval programs
        if expr.atoms(sympy.Float) or not expr.is_polynomial(*symbols):
            return None
        poly = sympy.Poly(expr, *symbols)
        if not all(c.is_Rational for c in poly.coeffs()):
            return None
        return poly

    @cached_property
    def _gradient_polynomials(self):
        poly = self._polynomial
        return None if poly is None else [poly.diff(s) for s in poly.gens]

    @staticmethod
    def _evaluate_poly(poly, values):
        total = Fraction(0)
        for monomial, coeff in poly.terms():
            term = Fraction(int(coeff.p), int(coeff.q))
            for value, power in zip(values, monomial):
                if power:
                    term *= value ** power
            total += term
        return Real(q=total)

    @cached_property
    def cost_program(self):
        """J's interval program: ``evaluate(intervals) -> [J]`` (a structured task's term by term)."""
        from bcast.theory.intervals import IntervalProgram

        if self._structure is not None:
            return self._structure.interval_program()
        expr, symbols = self._form()
        return IntervalProgram([expr], symbols)

    @cached_property
    def _gradient_program(self):
        from bcast.theory.intervals import IntervalProgram

        if self._structure is not None:
            return self._structure.interval_program(gradient=True)
        _, symbols = self._form()
        return IntervalProgram(list(self.task.symbolic_gradient), symbols)

    @staticmethod
    def _run(program, xs):
        from bcast.theory.intervals import Unresolved

        try:
            return [Real.of(v) for v in program.evaluate([x.interval for x in xs])]
        except Unresolved as exc:
            raise Undecided(f"interval evaluation of J unresolved: {exc}") from None

    def cost(self, xs) -> Real:
        """J at the point ``xs`` (nN Reals, robot-major)."""
        xs = [Real.of(x) for x in xs]
        if all(x.exact for x in xs) and self._polynomial is not None:
            return self._evaluate_poly(self._polynomial, [x.q for x in xs])
        return self._run(self.cost_program, xs)[0]

    def gradient(self, xs) -> list:
        """grad J at ``xs`` (nN Reals)."""
        xs = [Real.of(x) for x in xs]
        if all(x.exact for x in xs) and self._gradient_polynomials is not None:
            return [self._evaluate_poly(p, [x.q for x in xs]) for p in self._gradient_polynomials]
        return self._run(self._gradient_program, xs)

    @cached_property
    def constant_hessian_frobenius_sq(self):
        """sum_rs H_rs^2 (a Fraction) when J is a polynomial of degree <= 2 with rational coefficients, else None."""
        if self._structure is not None:
            entries = self._structure.exact_hessian()
            return None if entries is None else sum((v * v for v in entries.values()), Fraction(0))
        poly = self._polynomial
        if poly is None or poly.total_degree() > 2:
            return None
        total = Fraction(0)
        for (r, c), entry in self.task.symbolic_hessian.items():
            if not entry.is_Rational:
                return None
            value = Fraction(int(entry.p), int(entry.q))
            total += value * value * (1 if r == c else 2)  # symbolic_hessian holds r <= c only
        return total

    def gain(self, schedule, k: int) -> Real:
        """``schedule(k)`` from its exact form: a Fraction when rational, else an enclosure."""
        key = (id(schedule), int(k))
        if key not in self._gains_at:
            self._gains_at[key] = self._exact_gain(schedule, int(k))
        value = self._gains_at[key]
        if isinstance(value, Undecided):
            raise value
        return value

    @staticmethod
    def _exact_gain(schedule, k):
        import sympy

        from bcast.theory.gains import step_symbol
        from bcast.theory.intervals import IntervalProgram, Unresolved

        try:
            expr = schedule.expr
        except AttributeError:
            return Undecided(f"schedule {schedule!r} has no exact form")
        value = sympy.sympify(expr).xreplace({step_symbol(): sympy.Integer(k)})
        if value.is_Rational:
            return Real.of(value)
        if value.free_symbols:
            return Undecided(f"schedule {schedule!r} at k = {k} is not a number: {value}")
        try:
            return Real.of(IntervalProgram([value], ()).evaluate([])[0])
        except Unresolved as exc:
            return Undecided(f"schedule at k = {k} unresolved in intervals: {exc}")

    def pair(self, sample, m) -> "ExactPair":
        """Row ``m`` of ``sample`` (:class:`bcast.proofs_checks.trace.StepSample`) as an :class:`ExactPair`."""
        key = (id(sample), int(m))
        if key not in self._pairs:
            self._pairs[key] = ExactPair(self, sample, int(m))
        return self._pairs[key]


class ExactPair:
    """One pair of steps (2k, 2k+1) at exact inputs; the paper's quantities as :class:`Real` s.

    ``x``, ``beta``: nN Reals (robot-major; element (i, j) is ``i * n + j``); ``k`` the even
    step 2k; ``a`` = a(2k+1), ``c`` = c(2k+1), ``c_even`` = c(2k), ``e``.
    """

    def __init__(self, model: ExactModel, sample, m: int):
        self.model = model
        self.source = sample.source
        self.k = int(sample.k[m])
        self.shape = tuple(sample.x.shape[1:])
        self.x = [Real.of(float(v)) for v in sample.x[m].ravel()]
        self.beta = [Real.of(float(v)) for v in sample.beta[m].ravel()]
        gains = model.gains
        self.a = model.gain(gains.a, self.k + 1)
        self.c = model.gain(gains.c, self.k + 1)
        self.c_even = model.gain(gains.c, self.k)
        self.e = model.e

    def index(self, element) -> int:
        i, j = element
        return i * self.shape[1] + j

    @cached_property
    def J0(self) -> Real:
        return self.model.cost(self.x)

    @cached_property
    def J1(self) -> Real:
        """J(x(2k) + c(2k) beta(2k)) = J(x(2k+1)), eq. (10)."""
        return self.model.cost([x + self.c_even * b for x, b in zip(self.x, self.beta)])

    @cached_property
    def delta_J(self) -> Real:
        return self.J1 - self.J0

    @cached_property
    def abs_delta_J(self) -> Real:
        return abs(self.delta_J)

    @cached_property
    def gradient(self) -> list:
        return self.model.gradient(self.x)

    @cached_property
    def gradient_inf(self) -> Real:
        """||grad J(x(2k))||_inf."""
        return maximum(*[abs(g) for g in self.gradient])

    def d(self, element) -> Real:
        """d_ij = a (Delta J / c) beta_ij^{-1}, eq. (8)."""
        return self.a * (self.delta_J / self.c) / self.beta[self.index(element)]

    def gamma(self, element) -> Real:
        """gamma(d)_ij = sgn(d_ij) min(|d_ij|, e)."""
        return clip(self.d(element), self.e)

    def sat_sign(self, element) -> int:
        """sgn(Delta J beta_ij^{-1})."""
        return self.delta_J.sign() * self.beta[self.index(element)].sign()

    @cached_property
    def threshold(self) -> Real:
        """c e / a, eq. (13)'s threshold on |Delta J|."""
        return self.c * self.e / self.a

    @cached_property
    def saturated(self) -> bool:
        """|Delta J| > c e / a (eq. (13)'s first branch), decided."""
        return gt(self.abs_delta_J, self.threshold)

    @cached_property
    def ahat(self) -> Real:
        """Eq. (13): e c / |Delta J| if |Delta J| > c e / a, else a (the same object: ahat = a exactly)."""
        return self.e * self.c / self.abs_delta_J if self.saturated else self.a

    def inputs(self) -> dict:
        return {"k": self.k, "a(2k+1)": self.a.to_json(), "c(2k+1)": self.c.to_json(),
                "c(2k)": self.c_even.to_json(), "e": self.e.to_json()}


def verification(pair: ExactPair, relation: str, **sides) -> dict:
    """The ``witness["verification"]`` entry: method, semantics, the relation and both sides' values."""
    values = {name: Real.of(value) for name, value in sides.items()}
    exact = all(v.exact for v in values.values())
    method = ("exact rational arithmetic (Fractions): the relation is decided exactly" if exact else
              f"outward-rounded interval arithmetic (mpmath.iv, {PRECISION} bits): the enclosures are disjoint")
    return {"method": method, "semantics": SEMANTICS, "relation": relation,
            "inputs": pair.inputs() if pair is not None else None,
            **{name: value.to_json() for name, value in values.items()}}
