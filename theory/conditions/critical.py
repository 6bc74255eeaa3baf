"""The exact real zero set of a polynomial system: C3's critical points nabla J = 0.

:func:`real_zeros` returns the real solutions of polynomial equations with
rational coefficients as a :class:`RealZeros`: finitely many exact points
(rational, or polynomials in one real algebraic number ``CRootOf``), real
continua with an exact point on each, and ``complete`` -- whether *every* real
solution is among them, which is what a "holds" or "fails" needs.  Methods, in
order (every sympy step runs through :func:`~bcast.theory.conditions.sympy_guard.guarded`):

1. one variable: the exact real roots of the gcd (complete);
2. linear equations: ``linsolve`` (a point, nothing, or a real affine family);
3. a lex Groebner basis: ``[1]`` means no solution at all; a zero-dimensional
   ideal is solved in shape position (x_i = f_i(u), h(u) = 0 for a linear form
   u, possibly after a change of the separating form), whose real solutions
   are exactly those of the real roots of h (complete);
4. a positive-dimensional ideal: sympy's families are checked one by one.  A
   family whose coordinates are polynomials over Q(i) in its free variables is
   real exactly where the imaginary parts vanish, itself a real zero set found
   recursively -- so a complex family such as x_2 = -i x_1 contributes only its
   real points (here the origin), never a continuum; the families are proved
   to cover the whole zero set by radical membership (Rabinowitsch: a product of
   their defining polynomials lies in the radical of the ideal).  Otherwise a
   common factor p of the equations splits the set into the hypersurface
   {p = 0} -- a real continuum when it has a real point and no singular real
   point -- and the zero set of the cofactors, solved recursively.

Anything else leaves ``complete=False`` (the caller then says "unknown").
"""
from __future__ import annotations

import functools
import itertools
from typing import NamedTuple

import sympy

from bcast.theory.conditions.exact import exact_sign
from bcast.theory.conditions.sympy_guard import guarded

__all__ = ["Continuum", "RealZeros", "real_zeros", "INCOMPLETE"]

_MAX_DEPTH = 3


class Continuum(NamedTuple):
    """A set of real solutions with no isolated point, with one exact point on it.

    ``kind``: ``"family"`` (``parametrization``: symbol -> polynomial in the
    ``free`` symbols, real for every real value of them) or ``"hypersurface"``
    (``polynomial`` = 0, a smooth real hypersurface).
    """

    kind: str
    description: str
    point: tuple
    free: tuple = ()
    parametrization: dict | None = None
    polynomial: object = None


class RealZeros(NamedTuple):
    """Real solutions: exact ``points`` and ``continua``; ``complete`` if nothing else solves the system."""

    points: tuple
    continua: tuple
    complete: bool
    method: str
    note: str = ""


def INCOMPLETE(note: str, method: str = "none") -> RealZeros:
    """The empty, incomplete answer (the caller must say "unknown")."""
    return RealZeros((), (), False, method, note)


def _expanded(polys, symbols):
    out = []
    for p in polys:
        p = sympy.expand(p)
        if p != 0:
            out.append(p)
    return out


def _univariate(polys, x) -> RealZeros:
    g = sympy.Poly(polys[0], x)
    for p in polys[1:]:
        g = g.gcd(sympy.Poly(p, x))
    if g.is_zero:
        return RealZeros((), (Continuum("family", f"every {x}", (sympy.Integer(0),), (str(x),), {x: x}),), True,
                         "exact: every real number")
    roots = list(dict.fromkeys(g.real_roots())) if g.degree() > 0 else []
    return RealZeros(tuple((r,) for r in roots), (), True, "exact: real roots of a univariate polynomial")


def _linear(polys, symbols) -> RealZeros:
    solutions = list(sympy.linsolve(polys, list(symbols)))
    method = "exact: linear solve"
    if not solutions:
        return RealZeros((), (), True, method)
    (solution,) = solutions
    free = sorted(set().union(*[sympy.sympify(v).free_symbols for v in solution]), key=str)
    if not free:
        return RealZeros((tuple(solution),), (), True, method)
    point = tuple(sympy.sympify(v).xreplace({f: 0 for f in free}) for v in solution)
    family = dict(zip(symbols, solution))
    text = ", ".join(f"{s} = {sympy.sstr(v)}" for s, v in family.items() if v != s)
    return RealZeros((), (Continuum("family", text, point, tuple(str(f) for f in free), family),), True, method)


def _shape_position(basis, symbols, u):
    """``({x_i: f_i(u)}, h(u))`` if the lex basis (u last) is {x_i - f_i(u)} + {h(u)}, else None."""
    exprs = list(basis.exprs)
    univariate = [e for e in exprs if e.free_symbols <= {u}]
    if len(univariate) != 1 or len(exprs) != len(symbols) + 1:
        return None
    solved = {}
    for e in exprs:
        if e in univariate:
            continue
        poly = sympy.Poly(e, *symbols)
        linear = [s for s in symbols if poly.degree(s) == 1 and s not in solved]
        for s in linear:
            coefficient = sympy.Poly(e, s).coeff_monomial(s)
            rest = sympy.expand(e - coefficient * s)
            if coefficient.is_number and coefficient != 0 and not (rest.free_symbols - {u}):
                solved[s] = sympy.expand(-rest / coefficient)
                break
        else:
            return None
    if len(solved) != len(symbols):
        return None
    return solved, sympy.Poly(univariate[0], u)


@functools.lru_cache(maxsize=16)
def _lex_basis(polys: tuple, order: tuple):
    """The lex Groebner basis of ``polys`` for the variable ``order`` (cached: :func:`real_zeros`
    and :func:`_radical_generators` ask for the same one)."""
    return sympy.groebner(list(polys), *order, order="lex")


def _radical_generators(polys, symbols):
    """``polys`` plus the square-free part of each variable's eliminant (Seidenberg: a radical ideal, same zeros)."""
    extra = []
    for s in symbols:
        others = [t for t in symbols if t != s]
        basis, _ = guarded(lambda: _lex_basis(tuple(polys), (*others, s)))
        if basis is None:
            return None
        univariate = [e for e in basis.exprs if e.free_symbols <= {s}]
        if not univariate:
            return None
        extra.append(sympy.sqf_part(univariate[0]))
    return list(polys) + extra


def _shape_points(polys, symbols, u, form):
    """Real points of a radical zero-dimensional system when it is in shape position for ``u = form``, or None."""
    basis, _ = guarded(lambda: sympy.groebner(list(polys) + [u - form], *symbols, u, order="lex"))
    if basis is None:
        return None
    shape = _shape_position(basis, symbols, u)
    if shape is None:
        return None
    solved, h = shape
    roots, _ = guarded(lambda: list(dict.fromkeys(h.real_roots())))
    if roots is None:
        return None
    return [tuple(sympy.expand(solved[s].xreplace({u: r})) for s in symbols) for r in roots], h.degree()


def _zero_dimensional(polys, symbols, depth) -> RealZeros | None:
    """Real solutions of a zero-dimensional system (complete), or None.

    The ideal is made radical (Seidenberg), the last variable's eliminant is
    factored over Q, factors without real roots are dropped, a rational root is
    substituted (and the rest solved recursively), and an irrational factor's
    component is solved in shape position (separating form: the last variable,
    else a small integer combination).
    """
    u = sympy.Dummy("u")
    polys = _radical_generators(polys, symbols)
    if polys is None:
        return None
    last, rest = symbols[-1], symbols[:-1]
    eliminant = sympy.Poly(polys[-1], last)
    factors, _ = guarded(lambda: sympy.factor_list(eliminant.as_expr(), last)[1])
    if factors is None:
        return None
    points = []
    for factor, _ in factors:
        factor = sympy.Poly(factor, last)
        if factor.degree() < 1 or factor.count_roots() == 0:
            continue  # no real root: no real solution has this last coordinate
        if factor.degree() == 1:
            root = -sympy.Rational(factor.all_coeffs()[1]) / sympy.Rational(factor.all_coeffs()[0])
            sub = real_zeros([p.xreplace({last: root}) for p in polys], rest, depth=depth + 1)
            if not sub.complete or sub.continua:
                return None
            points += [tuple(point) + (root,) for point in sub.points]
            continue
        component = list(polys) + [factor.as_expr()]
        for weights in [(0,) * len(rest) + (1,), tuple(range(1, len(symbols) + 1)),
                        tuple((-1) ** k * (k + 2) for k in range(len(symbols)))]:
            found = _shape_points(component, symbols, u, sum(w * s for w, s in zip(weights, symbols)))
            if found is not None:
                points += found[0]
                break
        else:
            return None
    points = list(dict.fromkeys(points))
    return RealZeros(tuple(points), (), True, "exact: radical zero-dimensional ideal, eliminant factored over Q, "
                     "components in shape position (lex Groebner bases), real roots isolated exactly")


def _gaussian_parts(value, free):
    """(real part, imaginary part) of a polynomial over Q(i) in the real ``free`` symbols, or None."""
    value = sympy.expand(value)
    if not value.is_polynomial(*free):
        return None
    poly = sympy.Poly(value, *free) if free else None
    terms = poly.terms() if poly is not None else [((), value)]
    real, imag = sympy.Integer(0), sympy.Integer(0)
    for monom, coefficient in terms:
        re, im = sympy.expand(coefficient).as_real_imag()
        if not (re.is_Rational and im.is_Rational):
            return None
        monomial = sympy.Mul(*[s**e for s, e in zip(free, monom)])
        real += re * monomial
        imag += im * monomial
    return real, imag


def _covered(polys, symbols, defining) -> bool:
    """Radical membership: does the union of the families {defining[k] = 0} contain every complex zero?"""
    w = sympy.Dummy("w")
    for combination in itertools.product(*defining):
        product = sympy.expand(sympy.Mul(*combination))
        basis, _ = guarded(lambda: sympy.groebner(list(polys) + [1 - w * product], *symbols, w, order="grevlex",
                                                  domain=sympy.QQ_I))
        if basis is None or list(basis.exprs) != [1]:
            return False
    return True


def _families(polys, symbols, depth) -> RealZeros | None:
    solutions, error = guarded(lambda: sympy.solve(polys, list(symbols), dict=True))
    if solutions is None or not solutions:
        return None
    points, continua, defining = [], [], []
    for solution in solutions:
        free = tuple(s for s in symbols if s not in solution)
        values = [sympy.sympify(solution.get(s, s)) for s in symbols]
        if any(v.free_symbols - set(free) for v in values):
            return None
        parts = [_gaussian_parts(v, free) for v in values]
        if any(p is None for p in parts):
            return None  # radicals or other numbers: not a polynomial family over Q(i)
        defining.append([sympy.expand(s - v) for s, v in zip(symbols, values) if s in solution] or [sympy.Integer(0)])
        imaginary = [im for _, im in parts]
        if not free:
            if all(im == 0 for im in imaginary):
                points.append(tuple(re for re, _ in parts))
            continue
        if all(im == 0 for im in imaginary):
            point = tuple(re.xreplace({f: 0 for f in free}) for re, _ in parts)
            text = ", ".join(f"{s} = {sympy.sstr(v)}" for s, v in zip(symbols, values) if s in solution)
            continua.append(Continuum("family", text, point, tuple(str(f) for f in free),
                                      dict(zip(symbols, [re for re, _ in parts]))))
            continue
        locus = real_zeros([im for im in imaginary if im != 0], free, depth=depth + 1)
        if not locus.complete or locus.continua:
            return None
        for params in locus.points:
            substitution = dict(zip(free, params))
            points.append(tuple(sympy.expand(re.xreplace(substitution)) for re, _ in parts))
    if not _covered(polys, symbols, defining):
        return None
    # sympy may list a point of a family again on its own (the order of the symbols decides): not isolated
    points = [p for p in dict.fromkeys(points) if not any(_on_family(p, symbols, c) for c in continua)]
    return RealZeros(tuple(points), tuple(continua), True,
                     "exact: sympy's families, real points by their imaginary parts, coverage by radical membership")


def _on_family(point, symbols, continuum) -> bool:
    """Whether the exact ``point`` lies on the family ``continuum`` (its free coordinates are its parameters)."""
    substitution = {s: v for s, v in zip(symbols, point) if str(s) in continuum.free}
    return all(sympy.expand(continuum.parametrization[s].xreplace(substitution) - v) == 0
               for s, v in zip(symbols, point))


def _real_point_on(p, symbols):
    """An exact real point of {p = 0}: all but one coordinate at small integers, a real root in the last."""
    for fixed in itertools.product((0, 1, -1, 2), repeat=len(symbols) - 1):
        for k, s in enumerate(symbols):
            others = [t for t in symbols if t != s]
            univariate = sympy.expand(p.xreplace(dict(zip(others, map(sympy.Integer, fixed)))))
            if not univariate.free_symbols:
                continue
            roots = sympy.Poly(univariate, s).real_roots()
            if roots:
                values = dict(zip(others, map(sympy.Integer, fixed)))
                values[s] = roots[0]
                return tuple(values[t] for t in symbols)
    return None


def _positive_quadratic(p, symbols) -> bool:
    """Whether p is a quadratic polynomial > 0 everywhere (positive definite Hessian, positive minimum), exactly."""
    from bcast.theory.conditions.exact import definiteness

    poly = sympy.Poly(p, *symbols)
    if poly.total_degree() != 2:
        return False
    hessian = [[sympy.diff(p, a, b) for b in symbols] for a in symbols]
    if not definiteness(hessian).positive_definite:
        return False
    (centre,) = list(sympy.linsolve([sympy.diff(p, s) for s in symbols], list(symbols)))
    return exact_sign(p.xreplace(dict(zip(symbols, centre)))) == 1


def _common_factor(polys, symbols, depth) -> RealZeros | None:
    p = polys[0]
    for q in polys[1:]:
        p = sympy.gcd(p, q)
    p = sympy.Poly(p, *symbols)
    if p.total_degree() < 1:
        return None
    p = sympy.Poly(sympy.sqf_part(p.as_expr()), *symbols).as_expr()
    if _positive_quadratic(p, symbols):
        rest = real_zeros([sympy.cancel(q / p) for q in polys], symbols, depth=depth + 1)
        if not rest.complete:
            return None
        return RealZeros(rest.points, rest.continua, True, "exact: a common factor with no real zero (a quadratic "
                         "with positive minimum) and the real zeros of the cofactors")
    cofactors = [sympy.cancel(q / p) for q in polys]
    rest = real_zeros(cofactors, symbols, depth=depth + 1)
    if not rest.complete or rest.continua:
        return None
    singular = real_zeros([p] + [sympy.diff(p, s) for s in symbols], symbols, depth=depth + 1)
    if not singular.complete or singular.points or singular.continua:
        return None  # a singular real point of {p = 0} may be isolated
    point = _real_point_on(p, symbols)
    continua = ()
    if point is not None and len(symbols) >= 2:
        continua = (Continuum("hypersurface", f"{sympy.sstr(p)} = 0", point, polynomial=p),)
    elif point is not None:
        return None
    # With no real point found, {p = 0} may still have real points: only a proof of emptiness would do.
    if point is None:
        return None
    return RealZeros(rest.points, continua, True,
                     "exact: common factor p of the equations (a smooth real hypersurface p = 0) and the real "
                     "zeros of the cofactors")


def real_zeros(polys, symbols, *, depth: int = 0) -> RealZeros:
    """The real solutions of ``polys = 0`` (rational coefficients) over ``symbols``; see the module docstring."""
    symbols = tuple(symbols)
    polys = _expanded(polys, symbols)
    if depth > _MAX_DEPTH:
        return INCOMPLETE("recursion too deep")
    if not polys:
        point = tuple(sympy.Integer(0) for _ in symbols)
        family = {s: s for s in symbols}
        return RealZeros((), (Continuum("family", "every point", point, tuple(map(str, symbols)), family),), True,
                         "exact: every equation is 0")
    if any(p.is_number for p in polys):
        return RealZeros((), (), True, "exact: a nonzero constant equation")
    if len(symbols) == 1:
        result, error = guarded(_univariate, polys, symbols[0])
        return result if result is not None else INCOMPLETE(error)
    degrees = [sympy.Poly(p, *symbols).total_degree() for p in polys]
    if max(degrees) <= 1:
        result, error = guarded(_linear, polys, symbols)
        return result if result is not None else INCOMPLETE(error)
    basis, error = guarded(lambda: _lex_basis(tuple(polys), tuple(symbols)))
    if basis is None:
        return INCOMPLETE(f"Groebner basis: {error}")
    if list(basis.exprs) == [1]:
        return RealZeros((), (), True, "exact: the Groebner basis is [1] (no complex solution)")
    if basis.is_zero_dimensional:
        found = _zero_dimensional(polys, symbols, depth)
        if found is not None:
            return found
    found = _families(polys, symbols, depth)
    if found is not None:
        return found
    found = _common_factor(polys, symbols, depth)
    if found is not None:
        return found
    return INCOMPLETE("the real zero set was not decided exactly (no certified decomposition)")
