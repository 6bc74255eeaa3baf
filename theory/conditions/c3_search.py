"""C3's numerical search for minimisers: evidence only, so its verdict is always "unknown".

Multi-start BFGS (deterministic starts, seed :data:`~bcast.theory.conditions.common.SEED`,
time-capped) on asinh(J / s) -- increasing in J, so the same minimisers from every start whatever
the sign of J, ~log J where J spans decades -- finds local minimisers (the least-J end points,
converged or not, are kept as ``best_points`` for the certifier); each is reported with its float gradient
norm and central-difference Hessian eigenvalues -- as evidence, never as a
proof.  A minimiser found on a branch set of J (a fractional power or log
argument = 0) is snapped to an exact point there and tested for a kink by
:func:`~bcast.theory.conditions.onesided.kink_at` (exact one-sided
derivatives): a verified kink is reported, but the point is only the best
minimiser *found*, not a proven global minimiser x*, so C3 stays "unknown".
"""
from __future__ import annotations

import math
import time
import warnings

import numpy as np
import sympy

from bcast.theory import codegen
from bcast.theory.conditions.common import SEED, floats, fmt
from bcast.theory.conditions.onesided import kink_at
from bcast.theory.conditions.singular import singular_bases, zero_point
from bcast.theory.verdicts import Verdict

__all__ = ["numeric_search", "fd_hessian", "minimise"]

_C3_TIME_BUDGET = 20.0  # seconds: safety cap on the numerical search (normally never reached)
_MAX_ITERATIONS = 300  # BFGS iterations per start of the search for minimisers
_STATIONARY = 1e-4  # |grad of the scaled objective| * max(1, |x|) below which a local minimiser counts as found


def fd_hessian(task, x, step):
    """Central-difference Hessian of the compiled gradient at x (floats: evidence only)."""
    m = x.size
    eye = np.eye(m)
    X = np.concatenate([x + step * eye, x - step * eye]).reshape(2 * m, task.N, task.n)
    with np.errstate(all="ignore"):
        G = np.asarray(task.gradient(X), dtype=float).reshape(2, m, m)
        H = (G[0] - G[1]) / (2 * step)
    return 0.5 * (H + H.T)


def _exact_kink(task, bases, x, compiled_bases):
    """If x lies (to float accuracy) on a branch set {u = 0}, a kink verified exactly at a snapped point; else None.

    The snapped point has rational coordinates with u = 0 exactly; one-sided
    derivatives along a unit direction in u's variables are exact (kink_at).
    """
    symbols = task.symbols
    scale = max(1.0, float(np.max(np.abs(x))))
    for (u, kind), value in zip(bases, compiled_bases):
        if kind != "branch":
            continue
        if abs(float(value(x[None, :])[0])) > (1e-6 * scale) ** 2:
            continue
        found = zero_point(u, symbols, x, None)
        if found is None or not found[1]:
            continue  # only an exact (rational) point can carry an exact certificate
        x_s, _ = found
        # short rationals off the branch set keep the exact line restriction small (the point is a sample anyway)
        point = [sympy.Rational(repr(float(v))) if k in _used(u, symbols) else sympy.Rational(round(float(v) * 1000), 1000)
                 for k, v in enumerate(x_s)]
        if u.xreplace(dict(zip(symbols, point))) != 0:
            continue
        coords = [k for k, s in enumerate(symbols) if s in u.free_symbols]
        direction = [1 if k == coords[0] else 0 for k in range(len(symbols))]
        kink = kink_at(task.expr, symbols, point, [direction])
        if kink is not None:
            certificate = kink.certificate()
            certificate["singular_set"] = f"{sympy.sstr(u)} = 0"
            return certificate
    return None


def _used(u, symbols):
    return {k for k, s in enumerate(symbols) if s in u.free_symbols}


def _near_branch(x, compiled_bases) -> bool:
    """Whether x is (in floating point) on a branch set: a minimiser there need not be stationary."""
    scale = max(1.0, float(np.max(np.abs(x))))
    return any(abs(float(value(x[None, :])[0])) <= (1e-6 * scale) ** 2 for value in compiled_bases)


def _start_count(m: int) -> int:
    """Deterministic number of starts for m variables: many for small problems, few for large."""
    return 64 if m <= 4 else 24 if m <= 8 else 8 if m <= 16 else 4


def minimise(task, budget=_C3_TIME_BUDGET):
    """Local minimisers from deterministic BFGS starts: (sorted [(scaled J, x, stationarity)], tried, capped, method)."""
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
    finite = np.abs(start_costs[np.isfinite(start_costs)])
    # asinh(J / s) is increasing in J: the same minimisers, whatever the sign of J; ~log J where J >> s
    # (costs spanning many decades), ~J / s near 0 (minima at J <= 0 are found, not skipped)
    s = 1e-8 * max(1.0, float(np.median(finite))) if finite.size else 1e-8

    def objective(z):
        x = z.reshape(N, n)
        with np.errstate(all="ignore"):
            J = float(np.asarray(task.cost(x)))
            g = np.asarray(task.gradient(x), dtype=float).ravel()
        if not (math.isfinite(J) and np.all(np.isfinite(g))):
            return np.inf, np.zeros(m)
        return math.asinh(J / s), g / math.hypot(s, J)

    minimisers, tried, capped = [], 0, False
    for start in starts:
        if tried >= 2 and time.perf_counter() - start_time > budget:
            capped = True  # a safety cap only: the start count is fixed, so output is reproducible
            break
        if not math.isfinite(objective(start)[0]):
            continue
        tried += 1
        # BFGS: pure numpy (L-BFGS-B's Fortran core is slow here under load, ~ms per iteration)
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # overflow along a diverging line search is data
            result = minimize(objective, start, jac=True, method="BFGS", options={"maxiter": _MAX_ITERATIONS})
        if math.isfinite(result.fun):
            x = result.x.reshape(N, n)
            with np.errstate(all="ignore"):
                J = float(np.asarray(task.cost(x)))
                g = np.asarray(task.gradient(x), dtype=float).ravel()
            stationarity = float(np.linalg.norm(g)) * max(1.0, float(np.linalg.norm(result.x))) / max(1.0, abs(J))
            minimisers.append((float(result.fun), result.x, stationarity))
    method = f"numerical: BFGS on asinh(J / s) from {tried} deterministic starts (seed {SEED}), every start"
    minimisers.sort(key=lambda item: item[0])
    return minimisers, tried, capped, method


def best_points(task, minimisers, count: int = 3) -> list:
    """``[(J, point)]``: the least-J end points of the search, converged or not (proposals for the certifier)."""
    out = []
    for _, x, _ in minimisers[:count]:
        with np.errstate(all="ignore"):
            J = float(np.asarray(task.cost(x.reshape(task.N, task.n))))
        if math.isfinite(J):
            out.append((J, floats(x)))
    return out


def numeric_search(task, budget=_C3_TIME_BUDGET, *, reason: str = "") -> Verdict:
    """C3 from the numerical search: always "unknown", with what was found (see the module docstring)."""
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # overflow far out is data for a search, never output
        return _numeric_search(task, budget, reason)


def _numeric_search(task, budget, reason) -> Verdict:
    N, n = task.N, task.n
    minimisers, tried, capped, method = minimise(task, budget)
    bases = singular_bases(task.expr, task.symbols)
    branch = [(u, kind) for u, kind in bases if kind == "branch"]
    compiled = [codegen.compile_expression(u, task.symbols) for u, kind in branch]
    distinct = []
    for value, x, stationarity in minimisers:
        if any(np.linalg.norm(x - y) <= 1e-3 * max(1.0, np.linalg.norm(y)) for _, y in distinct):
            continue
        if stationarity <= _STATIONARY or _near_branch(x, compiled):
            distinct.append((value, x))
    prefix = f"{reason}; " if reason else ""
    if not distinct:
        data = {"starts": tried, "best_points": best_points(task, minimisers)}
        detail = (f"{prefix}no converged local minimiser found from {tried} starts (J may be unbounded below or "
                  "undefined along the way)")
        return Verdict("C3", "unknown", method, detail, data=data,
                       checks=(Verdict("critical_points_found", "unknown", method, detail),))
    reports = []
    for value, x in distinct:
        J = float(np.asarray(task.cost(x.reshape(N, n))))
        g = np.asarray(task.gradient(x.reshape(N, n)), dtype=float).ravel()
        entry = {"point": floats(x), "J": J, "gradient_norm": float(np.linalg.norm(g))}
        H = fd_hessian(task, x, 1e-5 * max(1.0, float(np.max(np.abs(x)))))
        entry["hessian_eigenvalues"] = floats(np.linalg.eigvalsh(H)) if np.all(np.isfinite(H)) else None
        reports.append(entry)
    best = reports[0]
    kink = _exact_kink(task, branch, np.array(best["point"]), compiled) if branch else None
    if kink is not None:
        best["kink"] = kink
    data = {"starts": tried, "time_cap_hit": capped, "minimisers": reports, "best_points": best_points(task, minimisers)}
    found = Verdict("critical_points_found", "unknown", method,
                    f"found {len(distinct)} distinct local minimiser(s) from {tried} starts (numerical)")
    if kink is not None:
        detail = (f"{prefix}the least-J local minimiser found (J = {fmt(best['J'])}) sits on {kink['singular_set']}, "
                  f"where J has a kink (exact one-sided derivatives at {kink['point_float']} along "
                  f"{kink['direction']}: D+(d) = {kink['D_plus_d'][:40]}, D+(-d) = {kink['D_plus_minus_d'][:40]}, "
                  "their sum is not 0): that point is not an equilibrium of z' = -nabla J(z); but it is only the "
                  "best minimiser found by sampling, not a proven global minimiser x*")
        differentiable = Verdict("minimiser_differentiable", "unknown",
                                 "exact one-sided derivatives at the snapped point (the point found by sampling)",
                                 detail, data={"kink": kink})
        return Verdict("C3", "unknown", method + "; exact kink test at the best minimiser found", detail,
                       checks=(found, differentiable), data=data)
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
    detail = (f"{prefix}found {len(distinct)} local minimiser(s) from {tried} starts"
              + (", all with positive definite numerical Hessian" if pd_count == len(reports) else
                 f", {pd_count} of them with positive definite numerical Hessian")
              + f"; least J = {fmt(best['J'])}, relative ||nabla J|| = {fmt(grad_rel)}; numerical evidence "
              "only, not a proof")
    return Verdict("C3", "unknown", method, detail, checks=(found, zero, positive), data=data)
