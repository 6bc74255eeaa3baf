"""Exact proofs that J is coercive (J(x) -> oo as |x| -> oo), so its minimum is attained at a critical point.

:func:`coercivity` tries, in order:

1. a **quadratic minorant**: every term of J = sum_t T_t is bounded below by a
   quadratic (exactly, term by term: a polynomial of degree <= 2 is its own
   minorant; c B^e >= c (B - 1) for c > 0 and B^e with e an even integer or
   B >= 0 and e >= 1; c L^(2k) >= c (L^2 - 1) and c |L|^e >= c (L^2 - 1) (e >= 2)
   for an affine L; a term bounded on R^{nN} by interval arithmetic is >= its
   lower bound).  When the minorant's Hessian is positive definite (exact LDL^T),
   the minorant -- and so J -- is coercive;
2. for a polynomial J, the leading homogeneous form: positive definite in one
   or two variables (exact root count), or J separable into univariate
   polynomials of even degree with positive leading coefficients.

Each success returns a :class:`Coercivity` naming the method and its certificate.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
import sympy

from bcast.theory.conditions.exact import definiteness, exact_sign
from bcast.theory.conditions.sympy_guard import guarded

__all__ = ["Coercivity", "coercivity", "quadratic_minorant"]


class Coercivity(NamedTuple):
    """A proof that J is coercive: ``method`` in words, ``certificate`` JSON-friendly."""

    method: str
    certificate: dict


def _degree(expr, symbols):
    if not expr.is_polynomial(*symbols):
        return None
    return sympy.Poly(expr, *symbols).total_degree() if expr.free_symbols & set(symbols) else 0


def _nonnegative_quadratic(q, symbols) -> bool:
    """Whether the quadratic polynomial q is >= 0 on R^m (exact: PSD Hessian and a minimum >= 0)."""
    hessian = [[sympy.diff(q, a, b) for b in symbols] for a in symbols]
    if not definiteness(hessian).positive_semidefinite:
        return False
    solutions, _ = guarded(lambda: list(sympy.linsolve([sympy.diff(q, s) for s in symbols], list(symbols))))
    if not solutions:
        return False  # unbounded below along a null direction with a linear part (or not decided)
    (centre,) = solutions
    free = set().union(*[sympy.sympify(v).free_symbols for v in centre])
    value = q.xreplace(dict(zip(symbols, centre))).xreplace({f: 0 for f in free})
    return exact_sign(sympy.expand(value)) in (0, 1)


def _bounded_below(term, symbols):
    """A rational lower bound of ``term`` on R^m from one interval evaluation, or None."""
    from bcast.theory.intervals import IntervalProgram, Unresolved

    if term.is_polynomial(*symbols):
        return None  # a nonconstant polynomial term is never bounded by one enclosure
    try:
        (box,) = IntervalProgram([term], symbols)(np.full(len(symbols), -np.inf), np.full(len(symbols), np.inf))
    except Unresolved:
        return None
    lower = float(box.a)
    if not np.isfinite(lower):
        return None
    return sympy.Rational(np.nextafter(lower, -np.inf))


def _term_minorant(term, symbols):
    """A quadratic polynomial <= term everywhere (exact rule), with the rule's name; or None."""
    degree = _degree(term, symbols)
    if degree is not None and degree <= 2:
        return term, "itself"
    coefficient, rest = term.as_coeff_Mul()
    base, exponent = rest.as_base_exp()
    if coefficient > 0 and exponent.is_Rational and exponent > 0:
        absolute = isinstance(base, sympy.Abs)
        inner = base.args[0] if absolute else base
        inner_degree = _degree(inner, symbols)
        if inner_degree == 1 and exponent >= 2 and (absolute or (exponent.is_Integer and exponent % 2 == 0)):
            return coefficient * (inner**2 - 1), "c L^e >= c (L^2 - 1) for an affine L, e >= 2 even or |L|"
        if inner_degree == 2 and not absolute and exponent >= 1:
            if exponent.is_Integer and exponent % 2 == 0:
                return coefficient * (inner - 1), "c B^e >= c (B - 1) for e even"
            if _nonnegative_quadratic(inner, symbols):
                return coefficient * (inner - 1), "c B^e >= c (B - 1) for B >= 0 (exact), e >= 1"
    lower = _bounded_below(term, symbols)
    if lower is not None:
        return lower, "bounded on R^{nN} (interval arithmetic)"
    return None


def quadratic_minorant(expr, symbols):
    """``(minorant, rules)``: a quadratic polynomial <= J everywhere, term by term; or None."""
    symbols = list(symbols)
    total, rules = sympy.Integer(0), []
    for term in sympy.Add.make_args(sympy.sympify(expr)):
        found = _term_minorant(term, symbols)
        if found is None:
            return None
        total += found[0]
        rules.append(found[1])
    return sympy.expand(total), rules


def _via_minorant(expr, symbols):
    found = quadratic_minorant(expr, symbols)
    if found is None:
        return None
    minorant, rules = found
    hessian = [[sympy.diff(minorant, a, b) for b in symbols] for a in symbols]
    verdict = definiteness(hessian)
    if not verdict.positive_definite:
        return None
    return Coercivity(
        "exact: a quadratic minorant with positive definite Hessian (term-wise bounds, LDL^T)",
        {"minorant": sympy.sstr(minorant), "rules": sorted(set(rules)),
         "minorant_hessian_pivots": [sympy.sstr(p) for p in verdict.pivots]},
    )


def _top_form_positive_definite(poly, symbols):
    """True/False/None: is the leading homogeneous form of ``poly`` > 0 away from 0 (exact, <= 2 variables)."""
    degree = poly.total_degree()
    if degree % 2:
        return False
    used = [s for s in symbols if poly.degree(s) > 0]
    top = sympy.Add(*[coef * sympy.Mul(*[s**e for s, e in zip(symbols, monom)])
                      for monom, coef in poly.terms() if sum(monom) == degree])
    if len(used) == 1:
        return bool(top.xreplace({used[0]: 1}) > 0) if len(symbols) == 1 else None
    if len(symbols) != 2 or len(used) != 2:
        return None
    x, y = symbols
    t = sympy.Dummy("t")
    on_lines = top.xreplace({x: 1, y: 0}) > 0 and top.xreplace({x: 0, y: 1}) > 0
    dehomogenised = sympy.Poly(top.xreplace({x: t, y: 1}), t)
    return bool(on_lines and dehomogenised.count_roots() == 0)


def _separable_coercive(poly, symbols):
    """True when J = sum_i p_i(x_i) with every p_i of even degree >= 2 and positive leading coefficient."""
    if any(sum(1 for e in monom if e) > 1 for monom in poly.monoms()):
        return False
    for k, s in enumerate(symbols):
        terms = [(monom[k], coef) for monom, coef in poly.terms() if monom[k] > 0]
        if not terms:
            return False
        degree, lead = max(terms)
        if degree % 2 or lead <= 0:
            return False
    return True


def coercivity(expr, symbols) -> Coercivity | None:
    """A proof that J is coercive on R^m, or None (see the module docstring)."""
    symbols = list(symbols)
    try:  # not one guarded call around it: its sign decisions are guarded inside (a nested guard cancels)
        found = _via_minorant(expr, symbols)
    except Exception:  # noqa: BLE001 - a sympy failure makes the method inconclusive
        found = None
    if found is not None:
        return found
    if expr.is_polynomial(*symbols):
        poly = sympy.Poly(expr, *symbols)
        if _separable_coercive(poly, symbols):
            return Coercivity("exact: J is a sum of univariate even-degree polynomials with positive leading "
                              "coefficients", {})
        if _top_form_positive_definite(poly, symbols):
            return Coercivity("exact: the leading homogeneous form of J is positive definite (root count)",
                              {"degree": poly.total_degree()})
    return None
