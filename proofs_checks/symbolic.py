"""Exhaustive symbolic case proofs of the pointwise identities (11)-(16).

Every identity of steps (iii) of the proof is a statement about one element
(i, j) of one robot's step: with a, c, e > 0, ``D = |Delta J|`` and
``b = |beta_ij| > 0``,

    d_ij = a (Delta J / c) beta_ij^{-1},   |d_ij| = a D / (c b),
    gamma(d)_ij = sign(d_ij) min(|d_ij|, e)            (Notation, eq. (7)).

The cases are exhaustive: sign(beta_ij) in {+1, -1}, sign(Delta J) in
{+1, -1}, and D in one of the regions ``D = tau + t`` (t > 0, above the
threshold tau), ``D = tau / (1 + s)`` (s >= 0, in (0, tau]) or ``D = 0``.
In each case sympy decides min(|d|, e) from the assumptions (positive
symbols) and simplifies ``lhs - rhs`` to 0.  ``b = 1`` is the Bernoulli
case (|beta_ij| = 1); a free positive ``b`` covers every perturbation with
beta_ij != 0.  A case that sympy cannot decide makes the proof fail
(returns None), never a "holds".
"""
from __future__ import annotations

from functools import lru_cache

import sympy

A, C, E, T, S, B = sympy.symbols("a c e t s b", positive=True)
_S_NONNEG = sympy.Symbol("s", nonnegative=True)


def _decide_min(x, y):
    """min(x, y) when sympy can order them from the assumptions, else None."""
    diff = sympy.simplify(y - x)
    if diff.is_nonnegative:
        return x
    if diff.is_nonpositive:
        return y
    return None


def _regions(tau):
    """(name, D) for the exhaustive regions of D = |Delta J| >= 0 around tau > 0."""
    return (("D > tau", tau + T), ("0 < D <= tau", tau / (1 + _S_NONNEG)), ("D = 0", sympy.Integer(0)))


def _gamma(d):
    """sign(d) min(|d|, e), decided; None if undecidable."""
    size = sympy.Abs(d)
    smaller = _decide_min(size, E)
    if smaller is None:
        return None
    return sympy.sign(d) * smaller


def _cases(tau, lhs_rhs, regions=None):
    """Run ``lhs_rhs(sb, sj, D, region) -> (lhs, rhs) | None`` over every case.

    Returns the certificate (dict) when every case simplifies to 0, else None.
    """
    lines = []
    for region, D in regions or _regions(tau):
        for sb in (1, -1):
            for sj in (1, -1):
                if region == "D = 0" and sj == -1:
                    continue  # Delta J = 0 has no sign
                pair = lhs_rhs(sb, sj, D, region)
                if pair is None:
                    return None
                lhs, rhs = pair
                if lhs is None or rhs is None:
                    return None
                if sympy.simplify(lhs - rhs) != 0:
                    return None
                lines.append(f"sign(beta)={sb:+d}, sign(Delta J)={sj:+d}, {region}: lhs - rhs = 0")
    return {"method": "sympy case analysis (exhaustive)", "threshold": str(tau), "cases": lines}


def _symbols(unit_beta):
    b = sympy.Integer(1) if unit_beta else B
    return b


def _d(sb, sj, D, b):
    delta_J = sj * D
    beta = sb * b
    return delta_J, beta, A * (delta_J / C) * (1 / beta)


@lru_cache(maxsize=None)
def prove_eq13(unit_beta: bool, elementwise: bool = False):
    """gamma(d)_ij = ahat (Delta J / c) beta_ij^{-1}, eqs. (12)-(13).

    ``elementwise=False``: eq. (13)'s ahat (threshold c e / a).
    ``elementwise=True``: the corrected ahat_ij = min(a, e c / (|Delta J| |beta_ij^{-1}|)).
    """
    b = _symbols(unit_beta)
    tau = C * E * b / A if elementwise else C * E / A

    def lhs_rhs(sb, sj, D, region):
        delta_J, beta, d = _d(sb, sj, D, b)
        if region == "D = 0":
            ahat = A  # "otherwise" branch; min(a, +oo) = a
        elif elementwise:
            ahat = _decide_min(A, E * C * b / D)
        else:
            ahat = E * C / D if region == "D > tau" else A
        if ahat is None:
            return None
        return _gamma(d), ahat * (delta_J / C) * (1 / beta)

    return _cases(tau, lhs_rhs)


@lru_cache(maxsize=None)
def prove_rescaling(unit_beta: bool):
    """gamma(d)_ij = (ahat / a) d_ij with eq. (13)'s ahat: one scalar for every element (the rescaling claim).

    The scalar ahat / a = min(1, e c / (a |Delta J|)) depends on a, c, e and D = |Delta J| only,
    never on (i, j) or sign(beta_ij), so equality in every case means gamma(d) = s d with one
    s in (0, 1].  With a free b = |beta_ij| (``unit_beta=False``) the cases do not all simplify
    (the saturation threshold of element ij is c e b / a, not c e / a), and None is returned.
    """
    b = _symbols(unit_beta)
    tau = C * E / A

    def lhs_rhs(sb, sj, D, region):
        _, _, d = _d(sb, sj, D, b)
        scale = E * C / (A * D) if region == "D > tau" else sympy.Integer(1)  # ahat / a, eq. (13)
        return _gamma(d), scale * d

    return _cases(tau, lhs_rhs)


@lru_cache(maxsize=None)
def prove_eq14():
    """|d_ij| > e implies gamma(d)_ij = e sgn(Delta J beta_ij^{-1}), any b > 0 (eq. (14))."""
    tau = C * E * B / A  # |d_ij| > e  <=>  D > c e b / a

    def lhs_rhs(sb, sj, D, region):
        delta_J, beta, d = _d(sb, sj, D, B)
        if sympy.simplify(sympy.Abs(d) - E).is_positive is not True:
            return None
        return _gamma(d), E * sympy.sign(delta_J * (1 / beta))

    return _cases(tau, lhs_rhs, regions=(("D > tau (|d| > e)", tau + T),))


@lru_cache(maxsize=None)
def prove_eq15(unit_beta: bool, elementwise: bool = False):
    """gamma(d) = e sgn(Delta J beta^{-1}) if |Delta J| > threshold, else d (eq. (15)).

    Threshold e c / a as printed (``elementwise=False``) or the corrected
    e c |beta_ij| / a.
    """
    b = _symbols(unit_beta)
    tau = C * E * b / A if elementwise else C * E / A

    def lhs_rhs(sb, sj, D, region):
        delta_J, beta, d = _d(sb, sj, D, b)
        rhs = E * sympy.sign(delta_J * (1 / beta)) if region == "D > tau" else d
        return _gamma(d), rhs

    return _cases(tau, lhs_rhs)


@lru_cache(maxsize=None)
def prove_eq16(unit_beta: bool, elementwise: bool = False):
    """e sgn(Delta J beta^{-1}) = e c/|Delta J| (Delta J / c) beta^{-1} for Delta J != 0 (eq. (16)).

    Corrected (``elementwise=True``): e c / (|Delta J| |beta_ij^{-1}|) in place of e c / |Delta J|.
    """
    b = _symbols(unit_beta)

    def lhs_rhs(sb, sj, D, region):
        delta_J, beta, _ = _d(sb, sj, D, b)
        scale = E * C * b / D if elementwise else E * C / D
        return E * sympy.sign(delta_J * (1 / beta)), scale * (delta_J / C) * (1 / beta)

    return _cases(sympy.Integer(0), lhs_rhs, regions=(("Delta J != 0", T),))
