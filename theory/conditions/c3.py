"""Theorem 1's C3: x* is an asymptotically stable equilibrium of the gradient flow z' = -nabla J(z).

x* is the paper's optimal solution (a global minimiser of J).  Methods, tried in
order; every "holds" and "fails" rests on exact or rigorous facts only:

1. **sum-structured tasks** (a family's ``terms``, any N; :mod:`.sums`): an
   exact sparse LDL^T solve of the quadratic J;
2. **sum of powers of PSD forms centred at one point** (:mod:`.forms`):
   J - J* = sum_k c_k q_k(x - x*)^(e_k) >= 0, only x* is critical (Euler's
   identity), V = J - J* is a strict Lyapunov function (Lyapunov's direct
   method) -- or, with an exponent <= 1/2, J has a cone at its unique minimiser
   (exact one-sided derivatives): "fails";
3. **polynomial J**: the exact real critical set (:func:`.critical.real_zeros`,
   complete or not used); J values compared exactly; the Hessian at the least-J
   points classified by an exact LDL^T; Lyapunov's indirect method (positive
   definite Hessian) or direct method (J proved coercive, so the least critical
   level is J's minimum and, the critical set being finite, each point at that
   level is an isolated strict minimiser);
4. **separable periodic J** (:mod:`.periodic`): sympy's complete periodic
   families of critical points per coordinate;
5. **strongly convex J**: a rigorous interval enclosure of the Hessian on all of
   R^{nN} whose Gershgorin discs lie in (0, oo): J has exactly one critical
   point, its global minimiser, with a positive definite Hessian;
6. otherwise a numerical search (:mod:`.c3_search`): "unknown", with evidence.

Sub-checks (as applicable): ``critical_points_found``, ``gradient_zero``,
``hessian_nonsingular`` (the paper's sufficient condition, reported, not
required), ``minimiser_positive_definite``, ``asymptotically_stable`` (the
Lyapunov argument), ``minimiser_global``; ``minimiser_differentiable`` at a cone.
"""
from __future__ import annotations

import numpy as np
import sympy

from bcast.theory.conditions.c3_search import minimise, numeric_search
from bcast.theory.conditions.coercive import coercivity
from bcast.theory.conditions.common import SEVERAL_MINIMISERS, fmt, is_polynomial, point_text, simplified_task
from bcast.theory.conditions.critical import real_zeros
from bcast.theory.conditions.exact import compare, definiteness, is_zero, nonsingular
from bcast.theory.conditions.forms import form_sum
from bcast.theory.conditions.onesided import kink_at
from bcast.theory.conditions.periodic import c3_periodic
from bcast.theory.conditions.certify_c3 import certify_c3, prepass_c3
from bcast.theory.conditions.spec import Condition
from bcast.theory.conditions.sympy_guard import guarded
from bcast.theory.verdicts import Verdict

__all__ = ["check_c3", "check_c3_expanded", "CONDITION"]

#: Largest N*n for which C3 reports the float eigenvalues of the exact Hessian (information only).
EIGENVALUE_REPORT_LIMIT = 400


def _floats(values):
    return [float(sympy.N(v, 30)) if isinstance(v, sympy.Basic) else float(v) for v in values]


def _eigenvalues(matrix):
    """Eigenvalues of an exact symmetric matrix as floats: information only, never a decision.

    Exact (sympy's eigenvalues, then rounded) up to 3 x 3 with rational entries, so an exactly
    singular Hessian reports 0 and never a rounding residue such as -2.2e-16; numpy beyond.
    """
    if len(matrix) > EIGENVALUE_REPORT_LIMIT:
        return None
    array = np.array([[float(sympy.N(v, 20)) if isinstance(v, sympy.Basic) else float(v) for v in row]
                      for row in matrix], dtype=float)
    if array.size and np.allclose(array, np.diag(np.diag(array)), rtol=0, atol=0):
        return [float(v) for v in np.diag(array)]
    if len(matrix) <= 3 and all(isinstance(v, (int, sympy.Rational)) or getattr(v, "is_Rational", False)
                                for row in matrix for v in row):
        exact, _ = guarded(lambda: sympy.Matrix(matrix).eigenvals(multiple=True))
        if exact is not None:
            return sorted(float(sympy.re(sympy.N(v, 30))) for v in exact)
    return [float(v) for v in np.linalg.eigvalsh(array)]


def _eig_text(eigenvalues):
    if not eigenvalues:
        return "n/a"
    return ", ".join(dict.fromkeys(fmt(v) for v in sorted(eigenvalues)))


def _hessian_at(task, point):
    values = dict(zip(task.symbols, point))
    m = len(task.symbols)
    H = [[sympy.Integer(0)] * m for _ in range(m)]
    for (r, c), e in task.symbolic_hessian.items():
        value = sympy.expand(e.xreplace(values)) if e.free_symbols else e
        H[r][c] = H[c][r] = value
    return H


def _definiteness_verdict(definite, eigenvalues, star) -> Verdict:
    method = "exact LDL^T (Sylvester's law of inertia)"
    text = _eig_text(eigenvalues)
    if definite.kind == "positive definite":
        return Verdict("minimiser_positive_definite", "holds", method,
                       f"Hessian at x* positive definite (exact pivots > 0; float eigenvalues {text}): "
                       "-nabla^2 J(x*) is Hurwitz (Lyapunov's indirect method)",
                       data={"pivots": [sympy.sstr(p) for p in definite.pivots]})
    if definite.kind == "not positive semidefinite":
        witness = {"x_star": star, "v": [sympy.sstr(v) for v in definite.negative_vector],
                   "vHv": sympy.sstr(definite.negative_value)}
        return Verdict("minimiser_positive_definite", "fails", method,
                       f"v^T H v = {sympy.sstr(definite.negative_value)} < 0 exactly for v = "
                       f"({', '.join(sympy.sstr(v) for v in definite.negative_vector)}): a saddle, not a minimum",
                       witness=witness)
    if definite.kind == "positive semidefinite":
        return Verdict("minimiser_positive_definite", "unknown", method,
                       f"Hessian at x* positive semidefinite and singular (null vector "
                       f"({', '.join(sympy.sstr(v) for v in definite.null_vector)})): the second-order test is "
                       "inconclusive")
    return Verdict("minimiser_positive_definite", "unknown", method, "the signs of the pivots were not decided")


def _nonsingular_verdict(H, eigenvalues, star) -> Verdict:
    decided = nonsingular(H)
    text = _eig_text(eigenvalues)
    if decided is None:
        return Verdict("hessian_nonsingular", "unknown", "exact determinant", "the determinant's sign was not "
                       "decided; the paper's sufficient condition")
    if decided:
        return Verdict("hessian_nonsingular", "holds", "exact determinant",
                       f"Hessian at x* is nonsingular (eigenvalues {text}); the paper's sufficient condition")
    return Verdict("hessian_nonsingular", "fails", "exact determinant",
                   f"Hessian at x* is singular (det = 0 exactly; eigenvalues {text}); the paper's sufficient "
                   "condition -- not necessary: C3 can still hold", witness={"x_star": star, "eigenvalues": eigenvalues})


def _global_verdict(task, coercive) -> Verdict:
    name, method = "minimiser_global", "exact: coercivity of J"
    if coercive is not None:
        return Verdict(name, "holds", coercive.method,
                       "J is coercive, so its minimum is attained at a critical point: the least-J critical points "
                       "are its global minimisers", data={"certificate": coercive.certificate})
    expr, symbols = task.expr, task.symbols
    if is_polynomial(expr, symbols):
        degree = sympy.Poly(expr, *symbols).total_degree()
        if degree % 2:
            return Verdict(name, "unknown", "exact: degree of the polynomial J",
                           f"J has odd degree {degree}, so it is unbounded below: the least-J critical point is "
                           "only a local minimiser, and J has no minimiser (the paper's optimal solution x*)")
    return Verdict(name, "unknown", method, "J is not proven coercive: the least-J critical point is not proven to "
                   "be the minimiser of J (the paper's optimal solution x*)")


# ------------------------------------------------------------------ 2. sums of PSD forms


def _c3_forms(task, forms) -> Verdict:
    symbols = list(task.symbols)
    method = ("exact: J - J* is a sum of powers (or increasing functions) of PSD quadratic forms in x - x* "
              "(Lyapunov's direct method)")
    star = _floats(forms.x_star)
    certificate = forms.certificate(symbols)
    data = {"x_star": star, "J_at_x_star": float(sympy.N(forms.J_star, 30)), "critical_points": [star],
            "certificate": certificate}
    unique = Verdict("minimiser_global", "holds", method,
                     "J - J* >= 0 with equality only at x* (the sum of the forms is positive definite, exact "
                     "pivots): x* is the unique global minimiser")
    if not forms.differentiable:
        cones = forms.cone_terms
        directions = []
        for term in cones:
            directions += [[1 if k == r else 0 for k in range(len(symbols))] for r in range(len(symbols))
                           if term.matrix[r][r] != 0]
        kink = kink_at(task.expr, symbols, forms.x_star, directions[:3])
        if kink is None:
            detail = (f"x* ({point_text(task, star)}) is the unique global minimiser, but a term with exponent <= 1/2 "
                      f"({cones[0].text}) makes J not differentiable there; the one-sided derivatives were not decided")
            return Verdict("C3", "unknown", method, detail, checks=(unique,), data=data)
        witness = {**kink.certificate(), "structure": certificate}
        detail = (f"x* ({point_text(task, star)}) is the unique global minimiser, and J has a cone there "
                  f"(term {cones[0].text}): D+(d) = {sympy.sstr(kink.plus)}, D+(-d) = {sympy.sstr(kink.minus)} "
                  f"along d = ({', '.join(sympy.sstr(v) for v in kink.direction)}), exactly; so nabla J(x*) does not "
                  "exist and x* is not an equilibrium of z' = -nabla J(z)")
        differentiable = Verdict("minimiser_differentiable", "fails", "exact one-sided derivatives", detail,
                                 witness=witness)
        return Verdict("C3", "fails", method + "; exact one-sided derivatives at x*", detail,
                       checks=(unique, differentiable), witness=witness, data=data)
    found = Verdict("critical_points_found", "holds", method,
                    "x* is the only critical point: <nabla J(x), x - x*> = 2 (x - x*)^T A (x - x*) + "
                    "sum_k 2 c_k e_k q_k^(e_k) > 0 for x != x* (Euler's identity)")
    zero = Verdict("gradient_zero", "holds", "exact: structure", "nabla J(x*) = 0 (every term is stationary at x*)")
    stable = Verdict("asymptotically_stable", "holds", method,
                     "V = J - J* > 0 for x != x* and dV/dt = -||nabla J||^2 < 0 for x != x*: x* is (globally) "
                     "asymptotically stable for z' = -nabla J(z) (Lyapunov's direct method)")
    checks = [found, zero]
    twice = all(term.hessian_factor is not None for term in forms.terms)
    if twice:
        m = len(symbols)
        H = [[sympy.expand(2 * forms.quadratic[r][c] + sum(2 * t.hessian_factor * t.matrix[r][c] for t in forms.terms))
              for c in range(m)] for r in range(m)]
        eigenvalues = _eigenvalues(H)
        data["hessian_eigenvalues"] = eigenvalues
        checks += [_nonsingular_verdict(H, eigenvalues, star),
                   _definiteness_verdict(definiteness(H), eigenvalues, star)]
    checks += [stable, unique]
    detail = (f"unique critical point x* ({point_text(task, star)}), the unique global minimiser "
              f"(J* = {sympy.sstr(forms.J_star)}): asymptotically stable for z' = -nabla J(z) by Lyapunov's direct "
              "method with V = J - J*")
    if twice and data["hessian_eigenvalues"] and min(data["hessian_eigenvalues"]) > 0 and \
            checks[3].verdict == "holds":
        detail = (f"unique minimal critical point x* ({point_text(task, star)}), Hessian eigenvalues "
                  f"{_eig_text(data['hessian_eigenvalues'])} > 0: asymptotically stable for z' = -nabla J(z)")
    return Verdict("C3", "holds", method, detail, checks=tuple(checks), data=data)


# ------------------------------------------------------------------ 3. polynomial J


def _level(expr, symbols, point):
    return sympy.expand(expr.xreplace(dict(zip(symbols, point))))


def _continuum_level(expr, symbols, continuum):
    """The exact constant value of J on a continuum, or None if J is not proved constant on it."""
    if continuum.kind == "family":
        value = sympy.expand(expr.xreplace(continuum.parametrization))
        return value if not (value.free_symbols & set(symbols)) else None
    level = _level(expr, symbols, continuum.point)
    remainder, _ = guarded(lambda: sympy.reduced(sympy.expand(expr - level), [continuum.polynomial], *symbols)[1])
    return level if remainder is not None and sympy.expand(remainder) == 0 else None


def _least(values):
    """Indices of the least values (exact ties), or None if a comparison is undecided."""
    best = [0]
    for k in range(1, len(values)):
        sign = compare(values[k], values[best[0]])
        if sign is None:
            return None
        if sign < 0:
            best = [k]
        elif sign == 0:
            best.append(k)
    return best


def _c3_polynomial(task) -> Verdict | None:
    expr, symbols = task.expr, list(task.symbols)
    zeros = real_zeros(list(task.symbolic_gradient), symbols)
    if not zeros.complete:
        return None
    method = zeros.method
    points, continua = list(zeros.points), list(zeros.continua)
    if not points and not continua:
        detail = "nabla J = 0 has no real solution: the gradient flow has no equilibrium x*"
        return Verdict("C3", "fails", method, detail, checks=(Verdict("critical_points_found", "fails", method,
                                                                       detail),))
    point_levels = [_level(expr, symbols, p) for p in points]
    continuum_levels = [_continuum_level(expr, symbols, c) for c in continua]
    critical_floats = [_floats(p) for p in points]
    data = {"critical_points": critical_floats,
            "critical_points_exact": [[sympy.sstr(v) for v in p] for p in points],
            "continua": [{"set": c.description, "point": [sympy.sstr(v) for v in c.point]} for c in continua]}
    if any(level is None for level in continuum_levels):
        detail = "the critical points include a continuum on which J is not proved constant; not decided"
        return Verdict("C3", "unknown", method, detail, checks=(Verdict("critical_points_found", "holds", method,
                                                                          detail),), data=data)
    levels = point_levels + continuum_levels
    least = _least(levels)
    if least is None:
        return Verdict("C3", "unknown", method, "the least critical value was not decided exactly", data=data)
    on_continuum = [k - len(points) for k in least if k >= len(points)]
    at_points = [k for k in least if k < len(points)]
    if on_continuum and at_points:
        detail = ("the least critical value is taken both on a continuum and at isolated critical points: "
                  "not decided")
        return Verdict("C3", "unknown", method, detail, data=data)
    if on_continuum:
        continuum = continua[on_continuum[0]]
        level = continuum_levels[on_continuum[0]]
        witness = {"critical_set": continuum.description, "free": list(continuum.free),
                   "kind": continuum.kind, "point_on_continuum": _floats(continuum.point),
                   "point_on_continuum_exact": [sympy.sstr(v) for v in continuum.point],
                   "J_on_continuum": float(sympy.N(level, 30)), "J_on_continuum_exact": sympy.sstr(level),
                   "isolated_critical_levels": [sympy.sstr(v) for v in point_levels]}
        detail = (f"the critical points form a real continuum ({continuum.description}; exact point "
                  f"{point_text(task, _floats(continuum.point))}) on which J = {sympy.sstr(level)}, the least "
                  "critical value (every isolated critical point lies strictly higher, exactly): every candidate x* "
                  "has other equilibria of z' = -nabla J(z) arbitrarily close, so none is asymptotically stable")
        checks = (Verdict("critical_points_found", "fails", method, detail, witness=witness),)
        return Verdict("C3", "fails", method, detail, checks=checks, witness=witness, data=data)
    coercive = coercivity(expr, symbols)
    classes = []
    for k in at_points:
        H = _hessian_at(task, points[k])
        classes.append((k, H, definiteness(H)))
    x_index, H, definite = classes[0]
    x_star = points[x_index]
    star = critical_floats[x_index]
    eigenvalues = _eigenvalues(H)
    data.update({"x_star": star, "x_star_exact": [sympy.sstr(v) for v in x_star],
                 "J_at_x_star": float(sympy.N(point_levels[x_index], 30)),
                 "J_at_x_star_exact": sympy.sstr(point_levels[x_index]), "hessian_eigenvalues": eigenvalues,
                 "least_level_points": len(at_points)})
    found = Verdict("critical_points_found", "holds", method,
                    f"{len(points)} real critical point(s), the complete real solution set of nabla J = 0"
                    + (f" (and {len(continua)} continuum/continua at higher levels)" if continua else "")
                    + f"; x* = the one with least J, compared exactly ({point_text(task, star)})")
    gradient = [is_zero(g.xreplace(dict(zip(symbols, x_star)))) for g in task.symbolic_gradient]
    if all(g is True for g in gradient):
        zero = Verdict("gradient_zero", "holds", "exact substitution", "nabla J(x*) = 0 exactly")
    elif any(g is False for g in gradient):
        zero = Verdict("gradient_zero", "fails", "exact substitution", "nabla J(x*) != 0 (exact)")
    else:
        zero = Verdict("gradient_zero", "unknown", "exact substitution", "nabla J(x*) = 0 not decided exactly")
    nonsingular_check = _nonsingular_verdict(H, eigenvalues, star)
    positive = _definiteness_verdict(definite, eigenvalues, star)
    minimal = _global_verdict(task, coercive)
    kinds = [c[2].kind for c in classes]
    if coercive is not None:
        stable = Verdict("asymptotically_stable", "holds", "Lyapunov's direct method (exact)",
                         "J is coercive and its real critical set is finite and complete, so the least critical value "
                         "J* is J's minimum and every point at that level is an isolated strict minimiser: "
                         "V = J - J* > 0 and dV/dt = -||nabla J||^2 < 0 near x* (x* != other critical points)")
        if "not positive semidefinite" in kinds:
            stable = Verdict("asymptotically_stable", "unknown", "exact", "a least-level point has an indefinite "
                             "Hessian although J is coercive: inconsistent, not decided")
    elif all(kind == "positive definite" for kind in kinds):
        stable = Verdict("asymptotically_stable", "holds", "Lyapunov's indirect method (exact)",
                         "positive definite Hessian at every least-J critical point")
    elif all(kind == "not positive semidefinite" for kind in kinds):
        stable = Verdict("asymptotically_stable", "fails", "exact LDL^T",
                         "every critical point at the least critical value is a saddle (exact negative direction); "
                         "a global minimiser would be such a point with a positive semidefinite Hessian, so J has no "
                         "minimiser: there is no optimal x*", witness=positive.witness)
    else:
        stable = Verdict("asymptotically_stable", "unknown", "exact LDL^T",
                         "the second-order test is inconclusive and J is not proven coercive")
    checks = (found, zero, nonsingular_check, positive, stable, minimal)
    many = f" ({len(at_points)} global minimisers with the same J, exactly: x* is not unique; each is asymptotically " \
           f"stable; {SEVERAL_MINIMISERS})" if len(at_points) > 1 else ""
    if zero.verdict == "fails":  # the solver returned a non-critical point: never a verdict on J
        return Verdict("C3", "unknown", method, "internal inconsistency: " + zero.detail, checks=checks, data=data)
    if stable.verdict == "fails":
        return Verdict("C3", "fails", method, stable.detail, checks=checks, witness=positive.witness, data=data)
    if stable.verdict == "holds" and minimal.verdict == "holds" and zero.verdict == "holds":
        if definite.kind == "positive definite":
            detail = (f"unique minimal critical point x* ({point_text(task, star)}), Hessian eigenvalues "
                      f"{_eig_text(eigenvalues)} > 0: asymptotically stable for z' = -nabla J(z)")
            if len(points) > 1:
                detail = f"{len(points)} critical points; least-J " + detail[7:]
        else:
            detail = (f"x* ({point_text(task, star)}) is an isolated strict global minimiser (J coercive, finite "
                      "exact critical set): asymptotically stable by Lyapunov's direct method with V = J - J*")
        return Verdict("C3", "holds", f"{method}; {stable.method}", detail + many, checks=checks, data=data)
    cause = next(c for c in (stable, minimal) if c.verdict != "holds")
    return Verdict("C3", "unknown", method, "x* = " + point_text(task, star) + ": " + cause.detail, checks=checks,
                   data=data)


# ------------------------------------------------------------------ 5. strongly convex J


def _interval_hessian_whole_space(task):
    """Interval enclosures of the Hessian entries on [-oo, oo]^m (dict (r, c) -> iv), or None."""
    from bcast.theory.intervals import IntervalProgram, Unresolved

    m = len(task.symbols)
    if sympy.count_ops(task.expr) > 400:
        return None
    hessian = task.symbolic_hessian
    keys = sorted(hessian)
    try:
        values = IntervalProgram([hessian[k] for k in keys], task.symbols)(np.full(m, -np.inf), np.full(m, np.inf))
    except Unresolved:
        return None
    return dict(zip(keys, values))


def _c3_strongly_convex(task) -> Verdict | None:
    from bcast.theory.intervals import exact_ends, magnitude, round_down

    m = len(task.symbols)
    entries = _interval_hessian_whole_space(task)
    if entries is None:
        return None
    # Gershgorin on the interval matrix: lambda_min(H(x)) >= min_r (lo H_rr - sum_{c != r} max |H_rc|) for all x,
    # in exact rationals from the enclosures' exact ends (no float rounding, so no margin is needed)
    margins = []
    for r in range(m):
        diagonal = entries.get((r, r))
        if diagonal is None:
            return None
        margin = exact_ends(diagonal)[0]
        for (a, b), value in entries.items():
            if a != b and r in (a, b):
                margin -= magnitude(value)
        margins.append(margin)
    mu = min(margins)
    if not mu > 0:
        return None
    mu = round_down(mu)  # reported: a double <= the exact Gershgorin bound (> 0 unless it underflows)
    if not mu > 0:
        return None
    minimisers, tried, _, search = minimise(task)
    approx = [float(v) for v in minimisers[0][1]] if minimisers else None
    method = "rigorous interval arithmetic (mpmath.iv) on the Hessian over R^{nN}: Gershgorin discs in (0, oo)"
    certificate = {"mu_lower_bound": float(mu),
                   "hessian_enclosures": {f"{r + 1},{c + 1}": [float(v.a), float(v.b)] for (r, c), v in
                                          sorted(entries.items())}}
    where = f" (located numerically near {point_text(task, approx)})" if approx else ""
    detail = (f"J is strongly convex on R^{{nN}} (lambda_min(nabla^2 J(x)) >= mu = {fmt(float(mu))} > 0 for every x, "
              f"rigorous): it has exactly one critical point x*{where}, its unique global minimiser, with a positive "
              "definite Hessian: asymptotically stable (Lyapunov's indirect method)")
    checks = (
        Verdict("critical_points_found", "holds", method, "a strongly convex C^2 function has exactly one critical "
                "point"),
        Verdict("minimiser_positive_definite", "holds", method, f"nabla^2 J >= mu I with mu = {fmt(float(mu))} > 0 "
                "everywhere"),
        Verdict("asymptotically_stable", "holds", "Lyapunov's indirect method", "positive definite Hessian at x*"),
        Verdict("minimiser_global", "holds", method, "strongly convex: coercive, unique minimiser"),
    )
    data = {"x_star_approx": approx, "x_star_located_by": search if approx else None, "certificate": certificate}
    return Verdict("C3", "holds", method, detail, checks=checks, data=data)


# ------------------------------------------------------------------ dispatch


def check_c3(task) -> Verdict:
    """C3: x* is an asymptotically stable equilibrium of z' = -nabla J(z).

    Methods in the order of the module docstring; the first that decides (or, for
    polynomial J with a complete exact critical set, reports) gives the verdict.
    """
    from bcast.theory.conditions.templates_c3 import check_c3_templates

    templated = check_c3_templates(task)
    if templated is not None:
        return templated
    return check_c3_expanded(task)


def check_c3_expanded(task) -> Verdict:
    """:func:`check_c3` on the sympy J (the expanded path)."""
    from bcast.theory.conditions.sums import c3_from_terms

    structured = c3_from_terms(task)
    if structured is not None:
        return structured
    task, note = simplified_task(task)
    result = _check_c3_symbolic(task)
    if note:
        result = result.with_changes(detail=f"{note}; {result.detail}", data={**result.data, "simplified": note})
    return result


def _check_c3_symbolic(task) -> Verdict:
    expr, symbols = task.expr, task.symbols
    absent = [s for s in symbols if s not in expr.free_symbols]
    if absent:
        return _c3_absent(task, absent)
    forms = form_sum(expr, symbols)
    if forms is not None:
        return _c3_forms(task, forms)
    reason = ""
    if is_polynomial(expr, symbols):
        exact = _attempt(_c3_polynomial, task)
        if isinstance(exact, Verdict):
            return exact
        reason = "the exact real critical set of the polynomial was not decided" + (f" ({exact})" if exact else "")
    for method in (c3_periodic, _c3_strongly_convex):
        decided = _attempt(method, task)
        if isinstance(decided, Verdict):
            return decided
    return numeric_search(task, reason=reason)


def _attempt(method, task):
    """A method's Verdict, None (not applicable) or the text of the sympy error that stopped it."""
    try:
        return method(task)
    except Exception as error:  # noqa: BLE001 - a sympy failure makes the method inconclusive, never a verdict
        return f"{type(error).__name__}: {' '.join(str(error).split())[:120]}"


def _c3_absent(task, absent) -> Verdict:
    names = ", ".join(str(s) for s in absent)
    detail = (f"J does not depend on {names}: every critical point x lies on the line x + t e of critical points "
              f"(e the direction of {absent[0]}), so no equilibrium of z' = -nabla J(z) is isolated, none is "
              "asymptotically stable")
    witness = {"absent_variables": [str(s) for s in absent]}
    return Verdict("C3", "fails", "exact: J is constant along a coordinate", detail,
                   checks=(Verdict("critical_points_found", "fails", "exact", detail, witness=witness),),
                   witness=witness)


#: What "C3 holds" promises (``bcast check --help``, the README, docs/decides/deciding.md).
MEANING = ("J has a global minimiser, and every global minimiser is an asymptotically stable "
           "equilibrium of z' = -nabla J(z). A strict local minimiser alone is not enough: where J is unbounded "
           "below, or its infimum is not attained, J has no global minimiser and C3 fails, however stable that "
           "local minimiser is. Where J has several global minimisers, C3 holds only when each of them is "
           "asymptotically stable (a continuum of them, such as a circle of minimisers, makes it fail); Theorem 1 "
           "then promises convergence w.p. 1 to one of them, which one depending on the run, not to a chosen one.")

CONDITION = Condition(
    name="C3",
    title="x* is an asymptotically stable equilibrium of z' = -nabla J(z)",
    needs=("task",),
    check=check_c3,
    certify=certify_c3,
    prepass=prepass_c3,
    paper="x* is an asymptotically stable solution of the differential equation z'(k) = -nabla J(z(k)) where "
    "z(k) in R^{nN} and the stability is in the Lyapunov sense.",
    reading="x* is a global minimiser of J on R^{nN} (the theorem's limit, whose space it writes R^n) and an "
    "equilibrium of z' = -nabla J(z) that is asymptotically stable in the sense of Lyapunov; when J has several "
    "global minimisers, each one must be.",
    reading_name="c3-minimiser",
    meaning=MEANING,
)
