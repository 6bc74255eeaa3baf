"""C4's series by exact asymptotic comparison with Bertrand series sum_j j^-p (log j)^-q.

For a term t(j) of constant sign eventually, :func:`bertrand_comparison` finds

    p = lim -log|t| / log j,   and, when p = 1,   q = lim -log(j |t|) / log log j

(sympy's Gruntz limits) and then confirms the comparison with a *second* limit,
L = lim |t| j^p (log j)^q: a finite L > 0 is the limit comparison test with the
Bertrand series, which converges iff p > 1 or (p = 1 and q > 1).  Where L is not
finite and positive, the first limits still decide by the direct comparison:
for p > 1 (or p = 1, q > 1) |t| <= j^-p' (log j)^-q' eventually with p' > 1 (or
p' = 1, q' > 1), and for p < 1 (or p = 1, q < 1) |t| >= j^-p' (log j)^-q'
eventually with p' < 1 (or p' = 1, q' < 1); divergence needs t > 0.

Covers power laws, products of powers and logs, and schedules such as
a(k) = 1/((k//2 + 2) log(k//2 + 2)) (p = q = 1: diverges, like sum 1/(j log j)).
"""
from __future__ import annotations

import sympy

from bcast.theory.conditions.exact import exact_sign
from bcast.theory.conditions.sympy_guard import guarded

__all__ = ["bertrand_comparison"]


def _limit(expr, j):
    value, error = guarded(lambda: sympy.limit(expr, j, sympy.oo))
    if value is None or value.has(sympy.AccumBounds, sympy.nan, sympy.zoo) or not value.is_number:
        return None, error or f"limit {value} is not a definite number"
    if value.is_extended_real is not True:
        return None, f"limit {value} is not real"
    return value, None


def _exponent(text, value):
    return f"{text} = {sympy.sstr(value)}"


def bertrand_comparison(term, j, *, nonnegative: bool):
    """(True: converges / False: diverges / None, reason, data) for sum_j term(j); see the module docstring."""
    magnitude = sympy.Abs(term)
    p, error = _limit(-sympy.log(magnitude) / sympy.log(j), j)
    if p is None:
        return None, f"limit of -log|t|/log j failed ({error})", {}
    data = {"p": sympy.sstr(p)}
    if p == sympy.oo:
        return True, "terms decay faster than any power of j (p = oo)", data
    if p == -sympy.oo:
        return (False, "terms grow faster than any power (p = -oo)", data) if nonnegative else \
            (None, "terms grow; sign unknown", data)
    q = sympy.Integer(0)
    if p == 1:
        q, error = _limit(-sympy.log(j * magnitude) / sympy.log(sympy.log(j)), j)
        if q is None:
            return None, f"p = 1; limit of -log(j|t|)/log log j failed ({error})", data
        data["q"] = sympy.sstr(q)
    converges = p > 1 or (p == 1 and q > 1)
    boundary = p == 1 and q == 1
    if q.is_infinite:
        converges, boundary = q == sympy.oo, False
    if not converges and not nonnegative:
        return None, f"p = {sympy.sstr(p)}, q = {sympy.sstr(q)}: would diverge, but the terms are not proved " \
                     "positive", data
    if q.is_infinite:
        how = "faster than any power of log j" if q == sympy.oo else "slower than any power of log j"
        return converges, f"p = 1 and j |t| decays {how}: {'converges' if converges else 'diverges'}", data
    ratio, error = _limit(magnitude * j**p * sympy.log(j) ** q, j)
    data["L"] = sympy.sstr(ratio) if ratio is not None else f"undecided ({error})"
    def power(value):
        text = sympy.sstr(value)
        return text if value.is_Integer else f"({text})"

    series = f"sum j^-{power(p)}" + (f" (log j)^-{power(q)}" if q != 0 else "")
    if ratio is not None and ratio.is_finite and exact_sign(ratio) == 1:  # L > 0 decided rigorously
        verdict = "converges" if converges else "diverges"
        return converges, (f"limit comparison with the Bertrand series {series} ({_exponent('p', p)}, "
                           f"{_exponent('q', q)}): |t| j^p (log j)^q -> L = {sympy.sstr(ratio)} in (0, oo); "
                           f"{verdict}"), data
    if boundary and ratio == sympy.oo and nonnegative:
        return False, "p = q = 1 and |t| j log j -> oo: t >= 1/(j log j) eventually, diverges", data
    if boundary:
        return None, f"p = q = 1 and |t| j log j -> {data['L']}: the comparison is inconclusive", data
    verdict = "converges" if converges else "diverges"
    return converges, (f"direct comparison with a Bertrand series beside {series} ({_exponent('p', p)}, "
                       f"{_exponent('q', q)}, strict): {verdict}"), data
