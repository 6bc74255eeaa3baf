"""Exact decisions on numbers and matrices: signs, comparisons, (semi)definiteness.

Every "holds" or "fails" of C1 and C3 that rests on a sign rests on these:

- :func:`exact_sign` decides the sign of a real constant exactly or rigorously:
  rationals by their numerator; anything else by an outward-rounded interval
  enclosure (:func:`bcast.theory.intervals.interval_number`, refined up to
  :data:`MAX_BITS` bits), and 0 only by an exact zero test (the minimal
  polynomial of an algebraic number is ``t``).  ``None`` when undecided -- never
  a float's sign.
- :func:`compare` is the sign of ``a - b``.
- :func:`definiteness` classifies a symmetric matrix by an exact LDL^T
  elimination with diagonal pivoting (Sylvester's law of inertia), over
  :class:`fractions.Fraction` (fast path) or sympy numbers (signs by
  :func:`exact_sign`).  It returns a certificate: the pivots, and for a matrix
  that is not positive semidefinite a vector v with v^T A v < 0 (exact).
"""
from __future__ import annotations

from fractions import Fraction
from typing import NamedTuple

import sympy

from bcast.theory.conditions.sympy_guard import guarded

__all__ = ["MAX_BITS", "exact_sign", "compare", "to_fraction", "Definiteness", "definiteness", "quadratic_form",
           "determinant", "nonsingular", "is_zero"]

#: Largest working precision (bits) of the interval enclosures behind :func:`exact_sign`.
MAX_BITS = 1600
_T = sympy.Dummy("t")


def to_fraction(value) -> Fraction | None:
    """``value`` as an exact Fraction when it is rational (int, Fraction, sympy Rational), else None."""
    if isinstance(value, Fraction):
        return value
    if isinstance(value, int):
        return Fraction(value)
    if isinstance(value, sympy.Basic) and value.is_Rational:
        return Fraction(int(value.p), int(value.q))
    return None


def _enclosure_sign(value, bits: int) -> int | None:
    from bcast.theory.intervals import Unresolved, enclose_constant, interval_precision

    try:
        with interval_precision(bits):
            box = enclose_constant(value)
            if box.a > 0:
                return 1
            if box.b < 0:
                return -1
    except (Unresolved, ValueError, TypeError, ZeroDivisionError, ArithmeticError):
        return None
    return None


def _is_exactly_zero(value) -> bool | None:
    """True/False when decided exactly (minimal polynomial of an algebraic number), else None."""
    minimal, _ = guarded(lambda: sympy.minimal_polynomial(value, _T))
    if minimal is None:
        return None
    return sympy.Poly(minimal, _T).as_expr() == _T


def exact_sign(value) -> int | None:
    """-1, 0 or 1: the sign of a real constant, decided exactly or rigorously; None if undecided.

    Rationals (int, Fraction, sympy Rational) exactly; other sympy constants by
    interval enclosures at 53, 200 and 600 bits, then -- if those contain 0 -- by
    an exact zero test (minimal polynomial) and, for a nonzero algebraic number,
    enclosures up to :data:`MAX_BITS` bits.
    """
    fraction = to_fraction(value)
    if fraction is not None:
        return (fraction > 0) - (fraction < 0)
    value = sympy.sympify(value)
    if not value.is_number:
        return None
    if value.is_zero is True and value.is_Number:
        return 0
    for bits in (53, 200, 600):
        sign = _enclosure_sign(value, bits)
        if sign is not None:
            return sign
    zero = _is_exactly_zero(value)
    if zero is True:
        return 0
    if zero is False:
        return _enclosure_sign(value, MAX_BITS)
    return None


def compare(a, b) -> int | None:
    """Sign of ``a - b`` (exact or rigorous), None if undecided."""
    fa, fb = to_fraction(a), to_fraction(b)
    if fa is not None and fb is not None:
        return (fa > fb) - (fa < fb)
    return exact_sign(sympy.sympify(a) - sympy.sympify(b))


# ---------------------------------------------------------------------------- matrices


class Definiteness(NamedTuple):
    """The inertia class of a symmetric matrix, with its exact certificate.

    ``kind``: ``"positive definite"``, ``"positive semidefinite"`` (singular),
    ``"not positive semidefinite"`` or ``"undecided"``.  ``pivots``: the LDL^T
    pivots in elimination order (exact).  ``negative_vector``: for a matrix that
    is not positive semidefinite, an exact vector v with v^T A v < 0
    (``negative_value``); ``null_vector``: for a singular positive semidefinite
    matrix, an exact v != 0 with A v = 0.
    """

    kind: str
    pivots: tuple
    negative_vector: tuple | None = None
    negative_value: object = None
    null_vector: tuple | None = None

    @property
    def positive_definite(self) -> bool:
        return self.kind == "positive definite"

    @property
    def positive_semidefinite(self) -> bool:
        return self.kind in ("positive definite", "positive semidefinite")


def _ops(rational: bool):
    if rational:
        return (lambda v: (v > 0) - (v < 0)), (lambda v: v)
    return exact_sign, (lambda v: sympy.expand(v) if isinstance(v, sympy.Basic) else v)


def quadratic_form(matrix, vector):
    """v^T A v, exactly (A a list of rows)."""
    m = len(vector)
    return sum(vector[r] * matrix[r][c] * vector[c] for r in range(m) for c in range(m) if vector[r] and vector[c])


def definiteness(matrix) -> Definiteness:
    """The class of a symmetric matrix (list of rows, or sympy Matrix), exactly.

    LDL^T with diagonal pivots (a positive pivot first): A is positive definite
    iff all m pivots are > 0 (Sylvester); a zero pivot whose Schur row is zero is
    a null direction; a negative pivot, or a zero pivot with a nonzero Schur row,
    gives an exact vector v with v^T A v < 0.  Signs of non-rational entries come
    from :func:`exact_sign`; an undecided sign gives ``kind="undecided"``.
    """
    if isinstance(matrix, sympy.MatrixBase):
        matrix = matrix.tolist()
    m = len(matrix)
    fractions = [[to_fraction(v) for v in row] for row in matrix]
    rational = all(v is not None for row in fractions for v in row)
    A = fractions if rational else [[sympy.sympify(v) for v in row] for row in matrix]
    sign, tidy = _ops(rational)
    zero = Fraction(0) if rational else sympy.Integer(0)
    one = Fraction(1) if rational else sympy.Integer(1)
    S = [row[:] for row in A]  # Schur complement on the remaining indices
    remaining = list(range(m))
    # T maps reduced coordinates back: after eliminating pivot p, e_j (j remaining) in Schur
    # coordinates corresponds to the vector lift[j] in the original coordinates.
    lift = {j: {j: one} for j in range(m)}
    pivots, null = [], None

    def original(weights):
        v = [zero] * m
        for j, w in weights.items():
            for i, c in lift[j].items():
                v[i] = v[i] + w * c
        return tuple(tidy(x) for x in v)

    while remaining:
        signs = {}
        for j in remaining:
            s = sign(S[j][j])
            if s is None:
                return Definiteness("undecided", tuple(pivots))
            signs[j] = s
        negative = [j for j in remaining if signs[j] < 0]
        if negative:
            v = original({negative[0]: one})
            return Definiteness("not positive semidefinite", tuple(pivots), v, tidy(quadratic_form(A, v)))
        positive = [j for j in remaining if signs[j] > 0]
        if not positive:
            # every remaining diagonal entry is 0: PSD needs the whole Schur block to be 0
            for j in remaining:
                for i in remaining:
                    if i == j:
                        continue
                    s = sign(S[i][j])
                    if s is None:
                        return Definiteness("undecided", tuple(pivots))
                    if s != 0:
                        # (e_i - sign * e_j)^T S (...) = -2 |S_ij| < 0
                        v = original({i: one, j: -one if s > 0 else one})
                        return Definiteness("not positive semidefinite", tuple(pivots), v,
                                            tidy(quadratic_form(A, v)))
            null = original({remaining[0]: one})
            return Definiteness("positive semidefinite", tuple(pivots), null_vector=null)
        p = positive[0]
        d = S[p][p]
        pivots.append(d)
        remaining.remove(p)
        for i in remaining:
            factor = tidy(S[i][p] / d)
            if sign(S[i][p]) == 0:
                continue
            for j in remaining:
                S[i][j] = tidy(S[i][j] - factor * S[p][j])
            # e_i in the new Schur coordinates is e_i - factor * e_p in the old ones
            for k, c in lift[p].items():
                lift[i][k] = tidy(lift[i].get(k, zero) - factor * c)
    return Definiteness("positive definite", tuple(pivots))


def determinant(matrix):
    """The exact determinant of a square matrix (Fractions by elimination; sympy otherwise)."""
    if isinstance(matrix, sympy.MatrixBase):
        matrix = matrix.tolist()
    fractions = [[to_fraction(v) for v in row] for row in matrix]
    if all(v is not None for row in fractions for v in row):
        A = [row[:] for row in fractions]
        m, det = len(A), Fraction(1)
        for k in range(m):
            pivot = next((r for r in range(k, m) if A[r][k] != 0), None)
            if pivot is None:
                return Fraction(0)
            if pivot != k:
                A[k], A[pivot] = A[pivot], A[k]
                det = -det
            det *= A[k][k]
            for r in range(k + 1, m):
                factor = A[r][k] / A[k][k]
                if factor:
                    A[r] = [a - factor * b for a, b in zip(A[r], A[k])]
        return det
    return sympy.expand(sympy.Matrix(matrix).det(method="berkowitz"))


def nonsingular(matrix) -> bool | None:
    """Whether the determinant is nonzero, decided exactly (None: undecided)."""
    value, _ = guarded(determinant, matrix)
    if value is None:
        return None
    sign = exact_sign(value)
    return None if sign is None else sign != 0


def is_zero(value) -> bool | None:
    """Whether a real constant is exactly 0 (None: undecided).

    A polynomial in one real algebraic number r = CRootOf(h, k) is 0 when its
    remainder modulo h is 0 (exact); otherwise :func:`exact_sign` decides.
    """
    fraction = to_fraction(value)
    if fraction is not None:
        return fraction == 0
    value = sympy.sympify(value)
    roots = list(value.atoms(sympy.CRootOf))
    if len(roots) == 1:
        root = roots[0]
        t = sympy.Dummy("t")
        substituted = sympy.expand(value.xreplace({root: t}))
        if substituted.is_polynomial(t) and not (substituted.free_symbols - {t}):
            defining = root.poly.as_expr().xreplace({root.poly.gens[0]: t})
            remainder = sympy.rem(substituted, defining, t)
            if sympy.expand(remainder) == 0:
                return True
    sign = exact_sign(value)
    return None if sign is None else sign == 0
