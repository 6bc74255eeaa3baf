"""Theorem 1's C3: x* is an asymptotically stable equilibrium of the gradient flow z' = -nabla J(z).

The paper's sufficient condition ("the Hessian must be nonsingular at each x
with nabla J(x) = 0") is reported as the sub-check ``hessian_nonsingular``.
Sub-checks of the exact path: ``critical_points_found``, ``gradient_zero``,
``hessian_nonsingular``, ``minimiser_positive_definite``, ``minimiser_global``;
the numerical search reports ``critical_points_found``, ``gradient_zero``,
``minimiser_positive_definite`` (or ``minimiser_differentiable`` at a cone).
"""
from __future__ import annotations

import math
import time

import numpy as np
import sympy

from bcast.theory import codegen
from bcast.theory.conditions.common import SEED, floats, fmt, is_polynomial, point_text
from bcast.theory.conditions.singular import singular_bases, zero_point
from bcast.theory.conditions.spec import Condition
from bcast.theory.verdicts import Verdict

__all__ = ["check_c3", "CONDITION"]

_C3_TIME_BUDGET = 20.0  # seconds: safety cap on the numerical search (normally never reached)
_MAX_ITERATIONS = 300  # BFGS iterations per start of the search for minimisers
_STATIONARY = 1e-4  # |grad of the scaled objective| * max(1, |x|) below which a local minimiser counts as found


def _exact_eigen_summary(matrix: sympy.Matrix):
    """(eigenvalues as floats, positive_definite, singular, exact) for a constant symmetric matrix."""
    m = matrix.shape[0]
    if matrix.is_diagonal():
        diag = [matrix[k, k] for k in range(m)]
        return [float(d) for d in diag], all(d > 0 for d in diag), any(d == 0 for d in diag), True
    numeric = np.linalg.eigvalsh(np.array(matrix.evalf(), dtype=float))
    if m <= 12:
        singular = matrix.det() == 0
        pd = bool(matrix.is_positive_definite)
        return [float(v) for v in numeric], pd, singular, True
    return [float(v) for v in numeric], bool(numeric.min() > 0), False, False


def _critical_points_exact(task):
    """Exact real critical points of a polynomial J: (points, continuum_witness) or None (not attempted)."""
    expr, symbols = task.expr, list(task.symbols)
    gradient = list(task.symbolic_gradient)
    degrees = [sympy.Poly(g, *symbols).total_degree() if g != 0 else 0 for g in gradient]
    if max(degrees, default=0) <= 1:
        solutions = sympy.linsolve(gradient, symbols)
        solutions = list(solutions)
        if not solutions:
            return [], None
        (solution,) = solutions
        free = sorted(set().union(*[v.free_symbols for v in solution]), key=str)
        if free:
            a = [v.xreplace({f: 0 for f in free}) for v in solution]
            b = [v.xreplace({f: 1 for f in free}) for v in solution]
            return [a], {"critical_set": [sympy.sstr(v) for v in solution], "free": [str(f) for f in free],
                         "point_a": [float(v) for v in a], "point_b": [float(v) for v in b]}
        return [list(solution)], None
    if len(symbols) == 1:  # univariate: exact real roots, complete
        roots = sympy.Poly(gradient[0], symbols[0]).real_roots()
        return [[r] for r in dict.fromkeys(roots)], None
    if len(symbols) > 2 or max(degrees) > 4:
        return None
    try:
        solutions = sympy.solve(gradient, symbols, dict=True)
    except (NotImplementedError, ValueError, TypeError):
        return None
    points, continua = [], []
    for solution in solutions:
        if len(solution) < len(symbols) or any(v.free_symbols for v in solution.values()):
            missing = [s for s in symbols if s not in solution]  # the family's free parameters
            # A real point of the family (free variables at 0): else it may be a complex-only family.
            at_zero = [sympy.sympify(solution.get(s, s)).xreplace({f: sympy.Integer(0) for f in missing}) for s in symbols]
            if not all(v.is_real for v in at_zero):
                return None
            continua.append({"critical_set": {str(k): sympy.sstr(v) for k, v in solution.items()},
                             "free": [str(s) for s in missing], "exact_point": at_zero})
            continue
        values = [solution[s] for s in symbols]
        real = [v.is_real for v in values]
        if all(real):
            points.append(values)
        elif any(r is None for r in real):
            return None  # realness undecided: leave it to the numerical search
    if continua:
        # Exact only when the least critical value is taken on a continuum (and at no isolated
        # critical point): then every candidate x* has other equilibria arbitrarily close.
        # Otherwise (an isolated critical point as low as any continuum) leave it to the search.
        def value(point):
            return sympy.simplify(expr.xreplace(dict(zip(symbols, point))))

        lowest = min(continua, key=lambda c: float(sympy.N(value(c["exact_point"]))))
        level = value(lowest["exact_point"])
        if all((level - value(p)).is_negative is True for p in points):
            witness = {k: v for k, v in lowest.items() if k != "exact_point"}
            witness["point_on_continuum"] = [float(v) for v in lowest["exact_point"]]
            witness["J_on_continuum"] = float(sympy.N(level))
            return points, witness
        return None
    return points, None


def _c3_exact(task, found) -> Verdict:
    expr, symbols = task.expr, list(task.symbols)
    points, continuum = found
    method = "exact: sympy solve of nabla J = 0 (polynomial J)"
    if continuum is not None:
        witness = continuum
        level = continuum.get("J_on_continuum")
        detail = ("the critical points form a continuum (free " + ", ".join(continuum["free"])
                  + ("" if level is None else f"; the least critical value J = {fmt(level)} is taken on it")
                  + "): every candidate x* has other equilibria of z' = -nabla J(z) arbitrarily close, "
                  "so none is asymptotically stable")
        checks = (Verdict("critical_points_found", "fails", method, detail, witness=witness),)
        return Verdict("C3", "fails", method, detail, checks=checks, witness=witness)
    if not points:
        detail = "nabla J = 0 has no real solution: the gradient flow has no equilibrium x*"
        checks = (Verdict("critical_points_found", "fails", method, detail),)
        return Verdict("C3", "fails", method, detail, checks=checks)
    entries = task.symbolic_hessian
    m = len(symbols)

    def hessian_at(point):
        values = dict(zip(symbols, point))
        H = sympy.zeros(m, m)
        for (r, c), e in entries.items():
            H[r, c] = H[c, r] = sympy.nsimplify(e.xreplace(values)) if e.free_symbols else e
        return H

    costs = [expr.xreplace(dict(zip(symbols, p))) for p in points]
    best = min(range(len(points)), key=lambda k: float(sympy.N(costs[k])))
    x_star = points[best]
    grad_values = [sympy.simplify(g.xreplace(dict(zip(symbols, x_star)))) for g in task.symbolic_gradient]
    eig, pd, singular, exact = _exact_eigen_summary(hessian_at(x_star))
    star = [float(sympy.N(v)) for v in x_star]
    info = {"x_star": star, "J_at_x_star": float(sympy.N(costs[best])), "hessian_eigenvalues": eig,
            "critical_points": [[float(sympy.N(v)) for v in p] for p in points]}
    found = Verdict("critical_points_found", "holds", method,
                 f"{len(points)} real critical point(s), all of nabla J = 0; x* = the one with least J "
                 f"({point_text(task, star)})")
    zero = Verdict("gradient_zero", "holds" if all(g == 0 for g in grad_values) else "fails",
                "exact substitution", "nabla J(x*) = 0 exactly" if all(g == 0 for g in grad_values)
                else "nabla J(x*) != 0")
    eig_text = ", ".join(fmt(v) for v in sorted(set(round(v, 12) for v in eig)))
    how = "exact" if exact else "floating-point eigenvalues"
    nonsingular = Verdict("hessian_nonsingular", "fails" if singular else ("holds" if exact else "unknown"), how,
                       f"Hessian at x* is {'singular' if singular else 'nonsingular'} (eigenvalues {eig_text}); "
                       "the paper's sufficient condition", witness={"x_star": star, "eigenvalues": eig}
                       if singular else None)
    if pd and exact:
        positive = Verdict("minimiser_positive_definite", "holds", how, f"Hessian at x* positive definite "
                        f"(eigenvalues {eig_text}): -nabla^2 J(x*) is Hurwitz, x* is asymptotically stable "
                        "(Lyapunov's indirect method)")
    elif min(eig) < 0 and exact:
        positive = Verdict("minimiser_positive_definite", "fails", how,
                        f"Hessian at x* has a negative eigenvalue ({fmt(min(eig))}): x* is an unstable equilibrium",
                        witness={"x_star": star, "eigenvalues": eig})
    else:
        positive = Verdict("minimiser_positive_definite", "unknown", how,
                        f"Hessian at x* positive semidefinite with eigenvalue 0 (eigenvalues {eig_text}): the "
                        "second-order test is inconclusive for asymptotic stability")
    minimal = _global_minimum_check(expr, symbols, linear=continuum is None and _gradient_is_linear(expr, symbols),
                                    pd=pd and exact)
    checks = (found, zero, nonsingular, positive, minimal)
    if any(c.verdict == "fails" for c in (found, zero, positive)):
        verdict = "fails"
        detail = next(c.detail for c in (found, zero, positive) if c.verdict == "fails")
    elif all(c.verdict == "holds" for c in checks):
        verdict = "holds"
        detail = (f"unique minimal critical point x* ({point_text(task, star)}), Hessian eigenvalues {eig_text} "
                  "> 0: asymptotically stable for z' = -nabla J(z)")
        if len(points) > 1:
            detail = f"{len(points)} critical points; least-J " + detail[7:]
    else:
        verdict = "unknown"
        cause = next(c for c in (positive, nonsingular, minimal) if c.verdict != "holds")
        detail = "x* = " + point_text(task, star) + ": " + cause.detail
    return Verdict("C3", verdict, method, detail, checks=checks, data=info)


def _gradient_is_linear(expr, symbols) -> bool:
    return sympy.Poly(expr, *symbols).total_degree() <= 2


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


def _global_minimum_check(expr, symbols, *, linear: bool, pd: bool) -> Verdict:
    """Is the least-J critical point the minimiser x* of J (the paper's "optimal solution")?

    Exact arguments only: a quadratic J with positive definite Hessian is strictly
    convex; a coercive polynomial (positive definite leading form, or a sum of
    univariate even-degree polynomials with positive leading coefficients)
    attains its minimum at a critical point, so the least-J point of a complete
    list of critical points is a global minimiser.
    """
    name, method = "minimiser_global", "exact: degree and leading form of the polynomial J"
    if linear:
        if pd:
            return Verdict(name, "holds", method, "J is quadratic with positive definite Hessian: strictly convex, "
                        "x* is its unique global minimiser")
        return Verdict(name, "unknown", method, "J is quadratic without a positive definite Hessian")
    poly = sympy.Poly(expr, *symbols)
    if poly.total_degree() % 2:
        return Verdict(name, "unknown", method, f"J has odd degree {poly.total_degree()}, so it is unbounded below: "
                    "x* is only a local minimiser, and J has no minimiser (the paper's optimal solution x*)")
    if _separable_coercive(poly, symbols) or _top_form_positive_definite(poly, symbols):
        return Verdict(name, "holds", method, "J is coercive (positive definite leading form or separable with "
                    "even-degree, positive-leading parts), so its minimum is attained at a critical point: "
                    "the least-J critical point is a global minimiser")
    return Verdict(name, "unknown", method, "J is not proven coercive: the least-J critical point is a strict local "
                "minimiser, but it is not proven to be the minimiser of J (the paper's optimal solution x*)")


def _fd_hessian(task, x, step):
    m = x.size
    eye = np.eye(m)
    X = np.concatenate([x + step * eye, x - step * eye]).reshape(2 * m, task.N, task.n)
    with np.errstate(all="ignore"):
        G = np.asarray(task.gradient(X), dtype=float).reshape(2, m, m)
        H = (G[0] - G[1]) / (2 * step)
    return 0.5 * (H + H.T)


def _kink_at(task, bases, x, compiled_bases, rng):
    """If x lies on a branch set {u = 0} where J has a cone, the snapped point and one-sided slopes; else None."""
    symbols = task.symbols
    scale = max(1.0, float(np.max(np.abs(x))))
    for (u, kind), value in zip(bases, compiled_bases):
        if kind != "branch":
            continue
        if abs(float(value(x[None, :])[0])) > (1e-6 * scale) ** 2:
            continue
        found = zero_point(u, symbols, x, None)
        if found is None:
            continue
        x_s, exact = found
        J0 = float(np.asarray(task.cost(x_s.reshape(task.N, task.n))))
        if not math.isfinite(J0):
            continue
        h = 1e-7 * scale
        coords = [k for k, s in enumerate(symbols) if s in u.free_symbols]
        slopes = []
        for _ in range(4):
            d = np.zeros(x.size)
            d[coords] = rng.standard_normal(len(coords))
            d /= np.linalg.norm(d)
            X = np.stack([x_s + h * d, x_s - h * d]).reshape(2, task.N, task.n)
            Jp, Jm = (float(v) for v in np.asarray(task.cost(X)))
            slopes.append(((Jp - J0) / h, (Jm - J0) / h))
        gap = min(a + b for a, b in slopes)  # D+(d) + D+(-d); 0 for a differentiable J
        level = max(abs(a) + abs(b) for a, b in slopes)
        cone = all(a > 0 and b > 0 for a, b in slopes)  # J rises both ways: a local minimum on the cone
        if cone and gap > 1e-3 * level:
            return {"singular_set": f"{sympy.sstr(u)} = 0", "point": floats(x_s), "point_exact": exact, "J": J0,
                    "one_sided_slopes": [[float(a), float(b)] for a, b in slopes], "step": h,
                    "min_slope_sum": float(gap)}
    return None


def _start_count(m: int) -> int:
    """Deterministic number of starts for m variables: many for small problems, few for large."""
    return 64 if m <= 4 else 24 if m <= 8 else 8 if m <= 16 else 4


def _c3_numeric(task, budget=_C3_TIME_BUDGET) -> Verdict:
    from scipy.optimize import minimize

    start_time = time.perf_counter()
    N, n, m = task.N, task.n, task.N * task.n
    rng = np.random.default_rng(SEED)
    x0 = np.asarray(task.x0, float).ravel()
    spread = max(1.0, float(np.ptp(x0)) / 2)
    centre = x0.mean() if task.targets is None else np.asarray(task.targets, float).mean()
    count = _start_count(m)
    starts = [x0] + [centre + spread * rng.standard_normal(m) for _ in range(count - 1)]
    with np.errstate(all="ignore"):
        start_costs = np.asarray(task.cost(np.array(starts).reshape(-1, N, n)), dtype=float)
    use_log = bool(np.all(start_costs[np.isfinite(start_costs)] > 0))
    level = max(1.0, float(np.nanmax(np.abs(start_costs[np.isfinite(start_costs)]), initial=1.0)))

    def objective(z):
        x = z.reshape(N, n)
        with np.errstate(all="ignore"):
            J = float(np.asarray(task.cost(x)))
            g = np.asarray(task.gradient(x), dtype=float).ravel()
        if not (math.isfinite(J) and np.all(np.isfinite(g))) or (use_log and J <= 0):
            return np.inf, np.zeros(m)
        return (math.log(J), g / J) if use_log else (J / level, g / level)

    minimisers, tried, capped = [], 0, False
    for start in starts:
        if tried >= 2 and time.perf_counter() - start_time > budget:
            capped = True  # a safety cap only: the start count is fixed, so output is reproducible
            break
        if not math.isfinite(objective(start)[0]):
            continue
        tried += 1
        # BFGS: pure numpy (L-BFGS-B's Fortran core is slow here under load, ~ms per iteration)
        result = minimize(objective, start, jac=True, method="BFGS", options={"maxiter": _MAX_ITERATIONS})
        if math.isfinite(result.fun):
            stationarity = float(np.linalg.norm(result.jac)) * max(1.0, float(np.linalg.norm(result.x)))
            minimisers.append((float(result.fun), result.x, stationarity))
    scale_text = "log J" if use_log else "J / |J(start)|"
    method = f"numerical: BFGS on {scale_text} from {tried} deterministic starts (seed {SEED})"
    bases = singular_bases(task.expr, task.symbols)
    branch = [(u, kind) for u, kind in bases if kind == "branch"]
    compiled = [codegen.compile_expression(u, task.symbols) for u, kind in branch]
    kink_rng = np.random.default_rng(SEED + 1)
    minimisers.sort(key=lambda item: item[0])
    distinct = []
    for value, x, stationarity in minimisers:
        if any(np.linalg.norm(x - y) <= 1e-3 * max(1.0, np.linalg.norm(y)) for _, y, _ in distinct):
            continue
        kink = _kink_at(task, branch, x, compiled, kink_rng) if branch else None
        if kink is not None or stationarity <= _STATIONARY:
            distinct.append((value, x, kink))
    if not distinct:
        detail = (f"no converged local minimiser found from {tried} starts (J may be unbounded below or "
                  "undefined along the way)")
        return Verdict("C3", "unknown", method, detail,
                           checks=(Verdict("critical_points_found", "unknown", method, detail),))
    reports, kinks = [], 0
    for value, x, kink in distinct:
        J = float(np.asarray(task.cost(x.reshape(N, n))))
        g = np.asarray(task.gradient(x.reshape(N, n)), dtype=float).ravel()
        entry = {"point": floats(x), "J": J, "gradient_norm": float(np.linalg.norm(g))}
        if kink is not None:
            kinks += 1
            entry["kink"] = kink
        else:
            H = _fd_hessian(task, x, 1e-5 * max(1.0, float(np.max(np.abs(x)))))
            entry["hessian_eigenvalues"] = floats(np.linalg.eigvalsh(H)) if np.all(np.isfinite(H)) else None
        reports.append(entry)
    best = reports[0]
    data = {"starts": tried, "time_cap_hit": capped, "minimisers": reports}
    found = Verdict("critical_points_found", "unknown", method,
                 f"found {len(distinct)} distinct local minimiser(s) from {tried} starts (numerical)")
    if "kink" in best:
        kink = best["kink"]
        detail = (f"the least-J local minimiser found (J = {fmt(best['J'])}, {kinks} of {len(distinct)} found lie "
                  f"on such sets) sits on {kink['singular_set']}, where J has a cone and is not differentiable "
                  f"(one-sided slopes D+(d) + D+(-d) >= {fmt(kink['min_slope_sum'])} != 0): x* is not an "
                  "equilibrium of z' = -nabla J(z), so it cannot be asymptotically stable (minimiser found by "
                  "sampling, non-differentiability verified at the exact point)")
        differentiable = Verdict("minimiser_differentiable", "fails",
                              "one-sided differences of J at the snapped point", detail, witness=kink)
        checks = (found, differentiable)
        return Verdict("C3", "fails", method + "; cone test at the minimiser", detail, checks=checks,
                           witness=kink, data=data)
    eig = best.get("hessian_eigenvalues")
    grad_rel = best["gradient_norm"] / max(1.0, abs(best["J"]))
    zero = Verdict("gradient_zero", "unknown", "numerical", f"||nabla J|| = {fmt(best['gradient_norm'])} at the "
                "least-J minimiser found (floating point)")
    if eig is None:
        detail = "Hessian not finite at the least-J minimiser found"
        positive = Verdict("minimiser_positive_definite", "unknown", "central differences", detail)
    else:
        lam_min, lam_max = min(eig), max(eig)
        text = "positive definite" if lam_min > 1e-8 * max(1.0, abs(lam_max)) else (
            "near-singular" if lam_min > -1e-8 * max(1.0, abs(lam_max)) else "indefinite")
        detail = f"numerical Hessian at the least-J minimiser {text} (eigenvalues {fmt(lam_min)} .. {fmt(lam_max)})"
        positive = Verdict("minimiser_positive_definite", "unknown", "central differences (numerical)", detail)
    pd_count = sum(bool(r.get("hessian_eigenvalues")) and min(r["hessian_eigenvalues"]) > 0 for r in reports)
    detail = (f"found {len(distinct)} local minimiser(s) from {tried} starts"
              + (", all with positive definite numerical Hessian" if pd_count == len(reports) else
                 f", {pd_count} of them with positive definite numerical Hessian")
              + f"; least J = {fmt(best['J'])}, relative ||nabla J|| = {fmt(grad_rel)}; numerical evidence "
              "only, not a proof")
    return Verdict("C3", "unknown", method, detail, checks=(found, zero, positive), data=data)


def check_c3(task) -> Verdict:
    """C3: x* is an asymptotically stable equilibrium of z' = -nabla J(z).

    Exact for polynomial J whose gradient system sympy can solve (linear gradients
    always; up to 3 variables otherwise): ``holds`` when the least-J critical point
    has a positive definite Hessian; ``fails`` for a continuum of critical points,
    no critical point, or an unstable x*.  Otherwise multi-start minimisation
    (deterministic, time-bounded) gives ``unknown``, or ``fails`` when the best
    minimiser found lies on a cone of J (not differentiable, so not an equilibrium).
    """
    if is_polynomial(task.expr, task.symbols):
        found = _critical_points_exact(task)
        if found is not None:
            return _c3_exact(task, found)
    return _c3_numeric(task)


CONDITION = Condition(
    name="C3",
    title="x* is an asymptotically stable equilibrium of z' = -nabla J(z)",
    needs=("task",),
    check=check_c3,
)
