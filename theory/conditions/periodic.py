"""C3 for separable J = sum_i f_i(x_i) with periodic (or coercive polynomial) parts: exact families of critical points.

For each coordinate, f_i is either a univariate polynomial (critical points: the
exact real roots of f_i'; its minimum exists when f_i has even degree and a
positive leading coefficient) or periodic with an exact period T (``sympy.periodicity``,
confirmed by simplifying f_i(x + T) - f_i(x) to 0), whose critical points are
sympy's ``solveset`` of f_i' = 0 on one period [0, T) -- accepted only as a
finite set that interval bisection certifies complete on [0, T] (every piece of
the period either has an enclosure of f_i' excluding 0, or holds exactly one of
the points with an enclosure of f_i'' excluding 0), so the critical set is the
complete periodic family {c + k T}.  The
values of f_i at the critical points are compared exactly; the minimisers of J
are the products of the coordinates' minimisers.

Each global minimiser is an isolated critical point (finitely many per period)
and a strict minimiser (the level set meets the critical set in isolated
points), so V = J - J* proves it asymptotically stable (Lyapunov's direct
method) -- even where f_i'' = 0.  With a periodic part there are infinitely many
global minimisers: x* is not unique, and C3 holds for each of them.
"""
from __future__ import annotations

import numpy as np
import sympy

from bcast.theory.conditions.common import SEVERAL_MINIMISERS, fmt
from bcast.theory.conditions.exact import compare, exact_sign
from bcast.theory.conditions.sympy_guard import guarded
from bcast.theory.verdicts import Verdict

__all__ = ["c3_periodic", "separable_parts"]


def separable_parts(expr, symbols):
    """``{symbol: f_i}`` and the constant when J = const + sum_i f_i(x_i), else None."""
    parts = {s: sympy.Integer(0) for s in symbols}
    constant = sympy.Integer(0)
    for term in sympy.Add.make_args(expr):
        used = term.free_symbols & set(symbols)
        if not used:
            constant += term
        elif len(used) == 1:
            parts[used.pop()] += term
        else:
            return None
    return parts, constant


def _coordinate(f, x):
    """(kind, [(critical point, value)], period or None) for one coordinate, or None if undecided."""
    derivative = sympy.diff(f, x)
    if f.is_polynomial(x):
        poly = sympy.Poly(f, x)
        if poly.degree() < 2 or poly.degree() % 2 or poly.LC() <= 0:
            return None  # no minimum, or not the polynomial case this method covers
        roots = sympy.Poly(derivative, x).real_roots()
        return "polynomial", [(r, sympy.expand(f.xreplace({x: r}))) for r in dict.fromkeys(roots)], None
    period, _ = guarded(lambda: sympy.periodicity(f, x))
    if period is None or period == 0 or not period.is_positive:
        return None
    same, _ = guarded(lambda: sympy.simplify(f.xreplace({x: x + period}) - f))
    if same != 0:
        return None
    found, _ = guarded(lambda: sympy.solveset(derivative, x, sympy.Interval.Ropen(0, period)))
    if not isinstance(found, sympy.FiniteSet) or not found:
        return None
    points = sorted(found, key=lambda v: float(v))
    if not _certified_complete(derivative, x, points, period):
        return None
    values, _ = guarded(lambda: [sympy.simplify(f.xreplace({x: p})) for p in points])
    if values is None:
        return None
    return "periodic", list(zip(points, values)), period


def _certified_complete(derivative, x, points, period, budget=4096) -> bool:
    """Rigorously: f' has no zero on [0, T] other than ``points`` (interval bisection, mpmath.iv).

    A piece is cleared when the enclosure of f' excludes 0, or when it meets exactly
    one listed point and the enclosure of f'' on the hull of both excludes 0 (f'
    strictly monotone there: the point is its only zero).  Any piece left after the budget means "not certified".
    """
    from bcast.theory.intervals import IntervalProgram, Unresolved, enclose_constant

    program = IntervalProgram([derivative, sympy.diff(derivative, x)], [x])
    try:
        # the points of [0, T) and the copy at T of a point at 0
        copies = list(points) + ([period] if any(p == 0 for p in points) else [])
        enclosures = [enclose_constant(p) for p in copies]
        top = float(enclose_constant(period).b)
    except (Unresolved, ValueError, TypeError):
        return False
    queue, evaluated = [(0.0, top)], 0
    while queue:
        lo, hi = queue.pop()
        evaluated += 1
        if evaluated > budget or not hi > lo:
            return False
        try:
            first, _ = program(np.array([lo]), np.array([hi]))
        except Unresolved:
            first = None
        if first is not None and (first.a > 0 or first.b < 0):
            continue
        touching = [e for e in enclosures if not (e.b < lo or e.a > hi)]
        if len(touching) == 1:
            # f'' of one sign on the hull of the piece and the point: f' is monotone there, its one zero is the point's
            hull_lo, hull_hi = min(lo, float(touching[0].a)), max(hi, float(touching[0].b))
            try:
                _, curvature = program(np.array([np.nextafter(hull_lo, -np.inf)]),
                                       np.array([np.nextafter(hull_hi, np.inf)]))
                if curvature.a > 0 or curvature.b < 0:
                    continue
            except Unresolved:
                pass
        middle = (lo + hi) / 2
        queue += [(lo, middle), (middle, hi)]
    return True


def c3_periodic(task) -> Verdict | None:
    """C3 by the exact families of critical points of a separable J with a periodic part, or None."""
    symbols = list(task.symbols)
    found = separable_parts(task.expr, symbols)
    if found is None:
        return None
    parts, constant = found
    coordinates, periodic = [], False
    for s in symbols:
        described = _coordinate(parts[s], s)
        if described is None:
            return None
        kind, critical, period = described
        if not critical:
            return None
        periodic |= kind == "periodic"
        least = [critical[0]]
        for point, value in critical[1:]:
            sign = compare(value, least[0][1])
            if sign is None:
                return None
            if sign < 0:
                least = [(point, value)]
            elif sign == 0:
                least.append((point, value))
        coordinates.append((s, kind, critical, least, period))
    if not periodic:
        return None  # purely polynomial: the polynomial path decides it
    J_star = constant + sum(least[0][1] for _, _, _, least, _ in coordinates)
    x_star = [least[0][0] for _, _, _, least, _ in coordinates]
    method = "exact: separable J, complete periodic families of critical points (sympy periodicity and solveset)"
    families = []
    for s, kind, critical, least, period in coordinates:
        text = ", ".join(sympy.sstr(p) for p, _ in least)
        families.append({"variable": str(s), "kind": kind, "period": None if period is None else sympy.sstr(period),
                         "critical_points_per_period": [sympy.sstr(p) for p, _ in critical],
                         "minimisers_per_period": [sympy.sstr(p) for p, _ in least],
                         "least_value": sympy.sstr(least[0][1])})
        if period is not None:
            text = f"{{{text}}} + {sympy.sstr(period)} k"
    star = [float(sympy.N(v, 30)) for v in x_star]
    data = {"x_star": star, "x_star_exact": [sympy.sstr(v) for v in x_star],
            "J_at_x_star": float(sympy.N(J_star, 30)), "J_at_x_star_exact": sympy.sstr(J_star),
            "x_star_unique": False, "certificate": {"families": families}}
    described = "; ".join(
        f"{f['variable']} in {{{', '.join(f['critical_points_per_period'])}}}" + (f" + {f['period']} Z" if f["period"] else "")
        for f in families)
    value = sympy.sstr(J_star) + ("" if J_star.is_Rational else f" = {fmt(float(sympy.N(J_star)))}")
    detail = (f"J is separable with a periodic part: its critical points are exactly {described}; "
              f"the global minimisers (J* = {value}) are infinitely many "
              "isolated strict minimisers, each asymptotically stable (Lyapunov's direct method with V = J - J*): "
              f"x* is not unique, C3 holds for each choice; {SEVERAL_MINIMISERS}")
    checks = (
        Verdict("critical_points_found", "holds", method, "complete: finitely many critical points per period"),
        Verdict("asymptotically_stable", "holds", "Lyapunov's direct method (exact)",
                "each global minimiser is an isolated critical point and a strict minimiser"),
        Verdict("minimiser_global", "holds", method, "a continuous periodic (or coercive polynomial) part attains "
                "its minimum at a critical point; values compared exactly"),
    )
    if exact_sign(J_star) is None:
        return None
    return Verdict("C3", "holds", method, detail, checks=checks, data=data)
