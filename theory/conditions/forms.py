"""J as a sum of powers of positive semidefinite quadratic forms centred at one point: Lyapunov by structure.

:func:`form_sum` recognises

    J(x) = J* + (x - x*)^T A (x - x*) + sum_k c_k q_k(x)^(e_k),
    q_k(x) = (x - x*)^T M_k (x - x*),

with exact rationals, A and every M_k positive semidefinite, c_k > 0, e_k > 0
rational and A + sum_k M_k positive definite (exact LDL^T); a term may also be
g_k(P_k(x)) with P_k = P_k(x*) + q_k quadratic and g_k strictly increasing beyond
P_k(x*) (g_k' > 0 there by sympy's assumptions, g_k' finite at P_k(x*)), such as
log(1 + q), sqrt(1 + q) or 1 - exp(-q).  The terms are read
from J's sum: polynomials of degree <= 2 form the quadratic part; ``c L^e``
(L affine, e even), ``c |L|^e`` (q = L^2, exponent e/2) and ``c B^e`` (B a
quadratic polynomial) the others; x* solves the exact linear system "every
L_k = 0, every grad B_k = 0, grad of the quadratic part = 0", and B_k(x*) = 0 is
checked exactly.  Then (the proof C3 reports):

- J - J* >= 0 with equality only at x* (the sum of the forms is positive
  definite), so x* is the unique global minimiser;
- where J is differentiable, <grad J(x), x - x*> = 2 (x - x*)^T A (x - x*) +
  sum_k 2 c_k e_k q_k^(e_k) (+ sum 2 g_k'(P_k) q_k) > 0 for x != x* (Euler's
  identity for the homogeneous q_k), so x* is the only equilibrium of z' = -grad J(z);
- J is differentiable everywhere iff every e_k > 1/2 (a term with e_k <= 1/2 has
  a cone at x*); then V = J - J* is a Lyapunov function with
  dV/dt = -|grad J|^2 < 0 away from x*: x* is globally asymptotically stable.

This settles degenerate minima (x^4, (x_1 + 7 x_2)^2 + (x_1 - x_2)^4,
(x_1^2 + x_2^2)^(3/2)) without any Hessian test, in any dimension.
"""
from __future__ import annotations

from typing import NamedTuple

import sympy

from bcast.theory.conditions.exact import Definiteness, definiteness, exact_sign
from bcast.theory.conditions.sympy_guard import guarded

__all__ = ["FormTerm", "FormSum", "form_sum"]


class FormTerm(NamedTuple):
    """One term c q(x)^e, q(x) = (x - x*)^T M (x - x*) (``text``: the term of J it came from).

    An ``increasing`` term is c g(P(x)) with P = P(x*) + q a quadratic polynomial and
    g' > 0 on (P(x*), oo), finite at P(x*) (``exponent`` is then None and
    ``curvature`` = c g'(P(x*)): its Hessian at x* is 2 curvature M).
    """

    coefficient: sympy.Rational
    matrix: tuple
    exponent: sympy.Rational | None
    text: str
    curvature: object = None

    @property
    def hessian_factor(self):
        """h with nabla^2 term(x*) = 2 h M, or None when the term is not C^2 at x*."""
        if self.exponent is None:
            return self.curvature
        if self.exponent == 1:
            return self.coefficient
        return sympy.Integer(0) if self.exponent > 1 else None


class FormSum(NamedTuple):
    """J = J* + (x - x*)^T A (x - x*) + sum_k c_k q_k^(e_k); see the module docstring."""

    x_star: tuple
    J_star: sympy.Expr
    quadratic: tuple
    terms: tuple
    total: Definiteness

    @property
    def differentiable(self) -> bool:
        """J is differentiable everywhere (every exponent > 1/2)."""
        return not self.cone_terms

    @property
    def cone_terms(self) -> tuple:
        """The terms with exponent <= 1/2: each makes a cone of J at x*."""
        return tuple(term for term in self.terms
                     if term.exponent is not None and term.exponent <= sympy.Rational(1, 2))

    def certificate(self, symbols) -> dict:
        """A JSON-friendly certificate: x*, J*, the forms, their exponents, the pivots of their sum."""
        return {
            "x_star": [sympy.sstr(v) for v in self.x_star],
            "J_star": sympy.sstr(self.J_star),
            "quadratic_part_matrix": [[sympy.sstr(v) for v in row] for row in self.quadratic],
            "terms": [{"term": term.text, "coefficient": sympy.sstr(term.coefficient),
                       "exponent_of_form": None if term.exponent is None else sympy.sstr(term.exponent),
                       "increasing_function_slope_at_x_star": None if term.curvature is None
                       else sympy.sstr(term.curvature),
                       "form_matrix": [[sympy.sstr(v) for v in row] for row in term.matrix]}
                      for term in self.terms],
            "sum_of_forms_pivots": [sympy.sstr(p) for p in self.total.pivots],
            "symbols": [str(s) for s in symbols],
        }


def _polynomial_degree(expr, symbols):
    if not expr.free_symbols & set(symbols):
        return 0
    if not expr.is_polynomial(*symbols):
        return None
    return sympy.Poly(expr, *symbols).total_degree()


def _half_hessian(q, symbols):
    return tuple(tuple(sympy.diff(q, a, b) / 2 for b in symbols) for a in symbols)


def _recognise(expr, symbols):
    """(constant + quadratic part, [(c, kind, base, e, text)]) or None."""
    quadratic, others = sympy.Integer(0), []
    for term in sympy.Add.make_args(expr):
        degree = _polynomial_degree(term, symbols)
        if degree is not None and degree <= 2:
            quadratic += term
            continue
        coefficient, rest = term.as_coeff_Mul()
        base, exponent = rest.as_base_exp()
        if not (coefficient.is_Rational and coefficient > 0 and exponent.is_Rational and exponent > 0):
            composed = _composition(term, symbols)
            if composed is None:
                return None
            others.append((sympy.Integer(1), "increasing", composed[0], composed[1], sympy.sstr(term)))
            continue
        if isinstance(base, sympy.Abs):
            inner = base.args[0]
            if _polynomial_degree(inner, symbols) != 1:
                return None
            others.append((coefficient, "affine", inner, exponent / 2, sympy.sstr(term)))
            continue
        degree = _polynomial_degree(base, symbols)
        if degree == 1 and exponent.is_Integer and exponent % 2 == 0:
            others.append((coefficient, "affine", base, exponent / 2, sympy.sstr(term)))
        elif degree == 2:
            others.append((coefficient, "quadratic", sympy.expand(base), exponent, sympy.sstr(term)))
        else:
            composed = _composition(term, symbols)
            if composed is None:
                return None
            others.append((sympy.Integer(1), "increasing", composed[0], composed[1], sympy.sstr(term)))
    return sympy.expand(quadratic), others


_U = sympy.Dummy("u")


def _composition(term, symbols):
    """(P, g) with term = g(P), P one quadratic polynomial, g free of the symbols; or None."""
    wanted = set(symbols)
    maximal = set()

    def visit(node):
        if not (node.free_symbols & wanted):
            return
        if node.is_polynomial(*symbols):
            maximal.add(sympy.expand(node))
            return
        for arg in node.args:
            visit(arg)

    visit(term)
    if len(maximal) != 1:
        return None
    (P,) = maximal
    if _polynomial_degree(P, symbols) != 2:
        return None
    g = term.xreplace({P: _U}) if term.has(P) else None
    if g is None or g.free_symbols & wanted:
        # the polynomial may sit in the tree unexpanded: rebuild it by substitution of its expanded form
        g = _substitute_expanded(term, P, symbols)
        if g is None:
            return None
    return P, g


def _substitute_expanded(term, P, symbols):
    wanted = set(symbols)

    def visit(node):
        if not (node.free_symbols & wanted):
            return node
        if node.is_polynomial(*symbols):
            return _U if sympy.expand(node) == P else None
        args = [visit(a) for a in node.args]
        return None if any(a is None for a in args) else node.func(*args)

    g = visit(term)
    return None if g is None or g.free_symbols & wanted else g


def _increasing_at(g, level):
    """c g'(level) when g' > 0 on (level, oo) (sympy's assumptions, exact) and g' is finite at level; else None."""
    v = sympy.Symbol("v", positive=True)
    slope = sympy.diff(g, _U)
    beyond, _ = guarded(lambda: sympy.simplify(slope.xreplace({_U: level + v})).is_positive)
    if beyond is not True:
        return None
    at, _ = guarded(lambda: sympy.simplify(slope.xreplace({_U: level})))
    if at is None or not (at.is_number and at.is_finite and exact_sign(at) in (0, 1)):
        return None
    second, _ = guarded(lambda: sympy.simplify(sympy.diff(g, _U, 2).xreplace({_U: level})))
    return at if (second is not None and second.is_number and second.is_finite) else None


def _form_sum(expr, symbols) -> FormSum | None:
    symbols = list(symbols)
    recognised = _recognise(sympy.sympify(expr), symbols)
    if recognised is None:
        return None
    quadratic, others = recognised
    if not others and _polynomial_degree(quadratic, symbols) in (None, 0):
        return None
    equations = [sympy.diff(quadratic, s) for s in symbols]
    for _, kind, base, _, _ in others:
        equations += [base] if kind == "affine" else [sympy.diff(base, s) for s in symbols]
    solutions = list(sympy.linsolve([e for e in equations if e != 0], symbols))
    if len(solutions) != 1:
        return None
    (x_star,) = solutions
    if any(sympy.sympify(v).free_symbols for v in x_star):
        return None  # a family of centres: the forms' sum is singular
    at_star = dict(zip(symbols, x_star))
    A = _half_hessian(quadratic, symbols)
    if not definiteness(A).positive_semidefinite:
        return None
    terms, total = [], [list(row) for row in A]
    for coefficient, kind, base, exponent, text in others:
        if kind == "quadratic" and sympy.expand(base.xreplace(at_star)) != 0:
            # B(x*) != 0: c B^e is an increasing function g(u) = c u^e of B beyond B(x*), if it is one
            kind, exponent = "increasing", coefficient * _U**exponent
        form = sympy.expand(base**2) if kind == "affine" else base
        M = _half_hessian(form, symbols)
        if kind == "increasing" and not definiteness(M).positive_semidefinite:
            # a concave P: write g(P) = g~(-P) with the convex -P
            base, exponent = sympy.expand(-base), exponent.xreplace({_U: -_U})
            M = _half_hessian(base, symbols)
        if kind in ("quadratic", "increasing") and not definiteness(M).positive_semidefinite:
            return None
        if kind == "increasing":
            slope = _increasing_at(exponent, sympy.expand(base.xreplace(at_star)))
            if slope is None:
                return None
            terms.append(FormTerm(coefficient, M, None, text, curvature=slope))
        else:
            terms.append(FormTerm(coefficient, M, exponent, text))
        total = [[total[r][c] + M[r][c] for c in range(len(symbols))] for r in range(len(symbols))]
    verdict = definiteness(total)
    if not verdict.positive_definite:
        return None
    J_star = sympy.expand(sympy.sympify(expr).xreplace(at_star))
    return FormSum(tuple(x_star), J_star, A, tuple(terms), verdict)


def form_sum(expr, symbols) -> FormSum | None:
    """The decomposition of the module docstring, exact, or None (not of that form, or sympy gave up).

    Not wrapped in one ``guarded`` call: its slow steps (signs, simplifications) are guarded
    one by one, and a guard inside a guard would cancel the outer time limit.
    """
    try:
        return _form_sum(expr, symbols)
    except Exception:  # noqa: BLE001 - a sympy failure makes the method inconclusive
        return None
