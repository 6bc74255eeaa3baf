"""A rigorous bound on ||nabla^2 J||_2 over all of R^{nN}, term by term: C1 beyond polynomials.

J is split into its sum's terms T_t; ||nabla^2 J||_2 <= sum_t ||nabla^2 T_t||_2
(triangle inequality), and each term is bounded by the first rule that applies:

1. a polynomial of degree <= 2: its constant Hessian, exactly (max row sum);
2. an interval enclosure (mpmath.iv) of its Hessian on [-oo, oo]^{nN} (e.g. sin(x_1));
3. T = g(l(x)) with l linear, l(x) = a . x + b: nabla^2 T = g''(l) a a^T, so
   ||nabla^2 T||_2 <= sup_u |g''(u)| ||a||^2;
4. T = g(P(x)) with P = P* + (x - x*)^T M (x - x*), M positive semidefinite:
   nabla^2 T = g'(P) 2 M + g''(P) nabla P nabla P^T and |nabla P|^2 <= 4 ||M|| (P - P*),
   so ||nabla^2 T||_2 <= 2 ||M|| (sup_{u >= P*} |g'(u)| + 2 sup_{u >= P*} |g''(u)| (u - P*)).

The univariate suprema are rigorous: interval bisection on a compact core
[c - R, c + R], and on each tail the compactifying substitution u = c +- 1/y,
y in (0, 1/R], simplified by sympy (an exact identity for y > 0) and enclosed on
[0, 1/R] by bisection; a tail whose simplified form is not continuous at y = 0
stays unresolved, and the whole bound is then not claimed.
"""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import sympy

from bcast.theory.conditions.sympy_guard import guarded
from bcast.theory.intervals import (IntervalProgram, Unresolved, exact_ends, interval_bounds, interval_number, magnitude,
                                    max_row_sum, round_down, round_up, to_fraction)

__all__ = ["whole_space_bound", "univariate_sup"]

_U = sympy.Symbol("u", real=True)  # J uses only x_<i>_<d>, so "u" cannot clash
_Y = sympy.Symbol("y", positive=True)
#: Half-width of the compact core of the univariate suprema.
CORE_RADIUS = 8
_BUDGET = 256


def _sup_on(expr, variable, lo, hi, pieces=64, record=None) -> float | None:
    """A rigorous upper bound of |expr| on [lo, hi]: ``pieces`` equal sub-intervals, each bisected where unresolved.

    ``record`` (a list) receives ``[a, b, bound]`` per piece: the box partition of the certificate.
    """
    program = IntervalProgram([expr], [variable], closed=True)
    # the float range must contain the exact [lo, hi] (float(1/10) > 1/10): round the ends outward;
    # linspace keeps both ends exactly and consecutive pieces share their edges, so nothing is left out
    edges = np.linspace(_below(lo), _above(hi), pieces + 1)
    best = 0.0
    for a, b in zip(edges[:-1], edges[1:]):
        bounds, _, _ = interval_bounds(program, [a], [b], budget=_BUDGET)
        if bounds is None:
            return None
        best = max(best, float(bounds[0]))
        if record is not None:
            record.append([float(a), float(b), float(bounds[0])])
    return best


def _below(value) -> float:
    """The greatest double <= the real constant ``value`` (exact for rationals, else by its interval enclosure)."""
    try:
        return round_down(value)
    except ValueError:
        return round_down(exact_ends(interval_number(sympy.sympify(value)))[0])


def _above(value) -> float:
    """The least double >= the real constant ``value`` (exact for rationals, else by its interval enclosure)."""
    try:
        return round_up(value)
    except ValueError:
        return round_up(exact_ends(interval_number(sympy.sympify(value)))[1])


def _upper(exact: Fraction, *floats) -> float | None:
    """The least double >= exact * prod(floats), the product taken exactly; None if a factor is not finite."""
    if not all(math.isfinite(f) for f in floats):
        return None
    for f in floats:
        exact *= Fraction(f)
    return round_up(exact)


def univariate_sup(g, lower=None, centre=0, record=None):
    """A rigorous bound on sup |g(u)| over u >= lower (None: all of R), or None (see the module docstring).

    ``record`` (a list) receives the certificate: each region's function, substitution and
    box partition with its interval bounds, so the bound can be re-checked piece by piece.
    """
    g = sympy.sympify(g)
    if lower is None:
        try:
            (box,) = IntervalProgram([g], [_U])(np.array([-np.inf]), np.array([np.inf]))
            if record is not None:
                record.append({"function": sympy.sstr(g), "region": "(-oo, oo)", "enclosure": [float(box.a), float(box.b)]})
            return math.nextafter(max(abs(float(box.a)), abs(float(box.b))), math.inf)
        except Unresolved:
            pass
    anchor = centre if lower is None else lower
    start = anchor - CORE_RADIUS if lower is None else anchor
    pieces = []
    best = _sup_on(g, _U, start, anchor + CORE_RADIUS, record=pieces)
    if best is None:
        return None
    regions = [{"function": sympy.sstr(g), "variable": "u", "region": f"[{float(start):g}, {float(anchor) + CORE_RADIUS:g}]",
                "pieces": pieces}]
    for sign in ([1, -1] if lower is None else [1]):
        # u = anchor + sign / y, y in (0, 1/R]: the tail |u - anchor| >= R, compactified
        substituted, _ = guarded(lambda: sympy.simplify(g.xreplace({_U: anchor + sign / _Y})))
        if substituted is None:
            return None
        pieces = []
        bound = _sup_on(substituted, _Y, 0.0, 1.0 / CORE_RADIUS, pieces=16, record=pieces)
        if bound is None:
            return None
        best = max(best, bound)
        regions.append({"function": sympy.sstr(substituted), "variable": "y",
                        "substitution": f"u = {sympy.sstr(anchor)} {'+' if sign > 0 else '-'} 1/y",
                        "region": f"y in (0, {1 / CORE_RADIUS:g}]", "pieces": pieces})
    if record is not None:
        record.extend(regions)
    return math.nextafter(best, math.inf)


def _linear_form(P, symbols):
    """(a, b) with P = a . x + b, exact, or None."""
    if not P.is_polynomial(*symbols) or sympy.Poly(P, *symbols).total_degree() > 1:
        return None
    a = [sympy.diff(P, s) for s in symbols]
    return a, sympy.expand(P - sum(ai * s for ai, s in zip(a, symbols)))


def _maximal_polynomials(term, symbols):
    wanted, found = set(symbols), []

    def visit(node):
        if not (node.free_symbols & wanted):
            return
        if node.is_polynomial(*symbols):
            found.append(node)
            return
        for arg in node.args:
            visit(arg)

    visit(term)
    return found


def _composed(term, symbols):
    """(kind, P, g, data): term = g(P) with P linear ('linear', data a) or a PSD quadratic ('quadratic'), else None."""
    polys = _maximal_polynomials(term, symbols)
    if not polys:
        return None
    forms = [_linear_form(p, symbols) for p in polys]
    if all(f is not None for f in forms):
        a0 = forms[0][0]
        pivot = next(k for k, v in enumerate(a0) if v != 0)
        replacements = {}
        for p, (a, b) in zip(polys, forms):
            ratio = a[pivot] / a0[pivot]
            if any(sympy.expand(ai - ratio * bi) != 0 for ai, bi in zip(a, a0)):
                return None
            replacements[p] = ratio * _U + b
        g = term.xreplace(replacements)
        if g.free_symbols & set(symbols):
            return None
        return "linear", a0, g
    expanded = {sympy.expand(p) for p in polys}
    if len(expanded) != 1:
        return None
    (P,) = expanded
    if sympy.Poly(P, *symbols).total_degree() != 2:
        return None
    g = term.xreplace({p: _U for p in polys})
    if g.free_symbols & set(symbols):
        return None
    return "quadratic", P, g


def _rank_one(P, symbols):
    """(alpha, L, beta) with P = alpha L^2 + beta exactly, L linear (beta = P's critical value), else None."""
    solutions = list(sympy.linsolve([sympy.diff(P, s) for s in symbols], list(symbols)))
    if not solutions:
        return None
    centre = [sympy.sympify(v).xreplace({f: 0 for f in sympy.sympify(v).free_symbols}) for v in solutions[0]]
    beta = sympy.expand(P.xreplace(dict(zip(symbols, centre))))
    factored = sympy.factor(sympy.expand(P - beta))
    coefficient, rest = factored.as_coeff_Mul()
    base, exponent = rest.as_base_exp()
    if exponent == 2 and _linear_form(base, symbols) is not None:
        return coefficient, base, beta
    return None


def _matrix_norm_bound(M) -> Fraction | None:
    rows = []
    for row in M:
        total = Fraction(0)
        for v in row:
            if not v.is_Rational:
                return None
            total += abs(Fraction(int(v.p), int(v.q)))
        rows.append(total)
    return max(rows, default=Fraction(0))


def _term_bound(term, symbols, record=None):
    """(spectral-norm bound of the term's Hessian as a float, rule) or None; ``record`` gets the certificate."""
    from bcast.theory.conditions.exact import definiteness

    m = len(symbols)
    if term.is_polynomial(*symbols) and sympy.Poly(term, *symbols).total_degree() <= 2:
        H = [[sympy.diff(term, a, b) for b in symbols] for a in symbols]
        bound = _matrix_norm_bound(H)
        return (round_up(bound) if bound is not None else None), "constant Hessian (exact)"
    gradient = [sympy.diff(term, s) for s in symbols]
    entries = [sympy.diff(gradient[r], symbols[c]) for r in range(m) for c in range(r, m)]
    try:
        values = IntervalProgram(entries, symbols)(np.full(m, -np.inf), np.full(m, np.inf))
        # exact max |end| of each enclosure, row sums in Fractions, rounded up once
        keys = [(r, c) for r in range(m) for c in range(r, m)]
        rows = max_row_sum({key: magnitude(value) for key, value in zip(keys, values)}, m)
        return round_up(rows), "interval enclosure of the term's Hessian on R^{nN}"
    except Unresolved:
        pass
    composed = _composed(term, symbols)
    if composed is None:
        return None
    kind, P, g = composed
    if kind == "linear":
        a = P
        second = univariate_sup(sympy.diff(g, _U, 2), record=record)
        if second is None:
            return None
        if not all(v.is_Rational for v in a):
            return None
        norm = sum(to_fraction(v) ** 2 for v in a)  # ||a||^2, exact
        return _upper(norm, second), "g''(l) a a^T: sup |g''| on R (intervals)"
    rank_one = _rank_one(P, symbols)
    if rank_one is not None:  # P = alpha L^2 + beta: T = g~(L) with g~(v) = g(alpha v^2 + beta), rule 3
        alpha, L, beta = rank_one
        a, _ = _linear_form(L, symbols)
        regions = []
        second = univariate_sup(sympy.diff(g.xreplace({_U: alpha * _U**2 + beta}), _U, 2), record=regions)
        if second is not None and all(v.is_Rational for v in a):
            if record is not None:
                record.extend(regions)
            norm = sum(to_fraction(v) ** 2 for v in a)  # ||a||^2, exact
            return _upper(norm, second), "g(alpha L^2 + beta), L linear: sup |d^2/dL^2| on R (intervals)"
    hessian = [[sympy.diff(P, x, z) / 2 for z in symbols] for x in symbols]
    if not definiteness(hessian).positive_semidefinite:
        return None
    solutions = list(sympy.linsolve([sympy.diff(P, s) for s in symbols], list(symbols)))
    if not solutions:
        return None
    centre = [sympy.sympify(v).xreplace({f: 0 for f in sympy.sympify(v).free_symbols}) for v in solutions[0]]
    level = sympy.expand(P.xreplace(dict(zip(symbols, centre))))
    if not level.is_Rational:
        return None
    norm = _matrix_norm_bound(hessian)
    first = univariate_sup(sympy.diff(g, _U), lower=level, record=record)
    second = univariate_sup(sympy.diff(g, _U, 2) * (_U - level), lower=level, record=record)
    if norm is None or first is None or second is None:
        return None
    if not (math.isfinite(first) and math.isfinite(second)):
        return None
    bound = 2 * norm * (Fraction(first) + 2 * Fraction(second))  # exact
    return round_up(bound), "g(P), P a PSD quadratic: sups of g', g'' (u - P*) (intervals)"


def whole_space_bound(expr, symbols):
    """(omega_0, [per-term rules]) bounding ||nabla^2 J||_2 on all of R^{nN}, rigorously; or None."""
    symbols = list(symbols)
    total, rules = 0.0, []
    quadratic = sympy.Integer(0)
    for term in sympy.Add.make_args(sympy.sympify(expr)):
        if not (term.free_symbols & set(symbols)):
            continue
        if term.is_polynomial(*symbols) and sympy.Poly(term, *symbols).total_degree() <= 2:
            quadratic += term  # the quadratic part's Hessians add exactly
            continue
        record = []
        try:  # its slow sympy steps are guarded inside (a guard around them would cancel theirs)
            found = _term_bound(term, symbols, record)
        except Exception:  # noqa: BLE001 - a sympy failure makes the bound inconclusive
            found = None
        if found is None or found[0] is None:
            return None
        total = math.nextafter(total + found[0], math.inf)
        rules.append({"term": sympy.sstr(term)[:80], "bound": found[0], "rule": found[1], "regions": record})
    if quadratic != 0:
        bound, rule = _term_bound(quadratic, symbols)
        if bound is None:
            return None
        total = math.nextafter(total + bound, math.inf)
        rules.append({"term": sympy.sstr(quadratic)[:80], "bound": bound, "rule": rule})
    return total, rules
