"""C1 and C3 for sum-structured tasks at swarm size: J = sum of terms that each touch one or two robots.

A family that declares ``terms`` (:class:`bcast.theory.tasks.base.QuadraticTerm`:
``w || sum_k c_k x_{r_k} - b ||^2``) has the constant Hessian H = 2 A (x) I_n with
the sparse N x N matrix A = sum_t w_t c_t c_t^T, assembled here exactly in
:class:`fractions.Fraction` -- no sympy, no (N n)^2 array:

- **C1**: omega_0 = max_i sum_j |H_ij| = 2 max_i sum_j |A_ij| (exact, rounded up to
  a float), a bound on the spectral norm (block Gershgorin with I_n blocks; exact
  for a diagonal A);
- **C3**: the gradient 2 (A x_d - g_d) (one right-hand side g_d per coordinate d)
  vanishes where A x_d = g_d; an exact sparse LDL^T of A (minimum-degree order)
  decides positive definiteness by its pivots (Sylvester) and solves for the
  unique critical point x*, the unique global minimiser of the strictly convex
  J; A x* = g is re-verified exactly.

:func:`require_checkable` is the size gate of ``bcast check``: tasks without
``terms`` keep the symbolic limits (:meth:`~bcast.theory.tasks.base.Task.require_symbolic`).
"""
from __future__ import annotations

import heapq
import math
from fractions import Fraction
from typing import NamedTuple

import numpy as np

from bcast.theory.conditions.boxes import domain_text
from bcast.theory.conditions.common import fmt, point_text
from bcast.theory.verdicts import Verdict

__all__ = ["SumStructure", "structure", "require_checkable", "c1_from_terms", "c3_from_terms",
           "sparse_ldl_solve", "time_swarm_check", "swarm_check_bench", "swarm_check_rows", "SWARM_CHECK"]

#: Largest N*n whose float Hessian eigenvalues C3 reports (information only).
EIGENVALUE_REPORT_LIMIT = 400


def _exact(value) -> Fraction:
    return value if isinstance(value, Fraction) else Fraction(repr(float(value))) if isinstance(value, float) \
        else Fraction(value)


class SumStructure(NamedTuple):
    """A = sum_t w_t c_t c_t^T (sparse rows: {i: {j: A_ij}}) and g_d = sum_t w_t c_t b_{t,d}; J's constant part."""

    N: int
    n: int
    A: dict
    g: list
    constant: Fraction
    terms: int


def structure(task) -> SumStructure | None:
    """The sparse exact structure of a task whose family declares ``terms``, else None."""
    make = getattr(task.family, "terms", None)
    if make is None:
        return None
    N, n = task.N, task.n
    A = {i: {} for i in range(N)}
    g = [[Fraction(0)] * n for _ in range(N)]
    constant = Fraction(0)
    count = 0
    for term in make(task):
        count += 1
        w = Fraction(term.weight)
        b = [_exact(v) for v in term.offset]
        for r, cr in zip(term.robots, term.coefficients):
            for s, cs in zip(term.robots, term.coefficients):
                A[r][s] = A[r].get(s, Fraction(0)) + w * cr * cs
            for d in range(n):
                g[r][d] += w * cr * b[d]
        constant += w * sum(v * v for v in b)
    return SumStructure(N, n, A, g, constant, count)


def require_checkable(task) -> None:
    """Raise InputError (one line) if ``bcast check`` cannot check ``task`` at its size.

    Sum-structured tasks (a family with ``terms``) and structured expression tasks (``task.structure``:
    sums kept as templates, checked per template, :mod:`.structured`) are checked at any N; others
    need their symbolic J (:meth:`~bcast.theory.tasks.base.Task.require_symbolic`).
    """
    if getattr(task.family, "terms", None) is None and getattr(task, "structure", None) is None:
        task.require_symbolic()


def _round_up(value: Fraction) -> float:
    result = float(value)
    return math.nextafter(result, math.inf) if Fraction(result) < value else result


# ------------------------------------------------------------------ C1


def c1_from_terms(task, box=None) -> Verdict | None:
    """C1 from the sparse constant Hessian 2 A (x) I_n (exact), or None for tasks without ``terms``."""
    found = structure(task)
    if found is None:
        return None
    A = found.A
    diagonal = all(set(row) <= {i} for i, row in A.items())
    rows = [2 * sum(abs(v) for v in row.values()) for row in A.values()]
    omega = _round_up(max(rows, default=Fraction(0)))
    if diagonal:
        norm = "spectral norm (exact: the Hessian is constant and diagonal; rounded up to a float)"
    else:
        norm = ("spectral norm, bounded by the exact max absolute row sum of the constant Hessian "
                "(block Gershgorin on 2 A (x) I_n)")
    method = f"exact: sum of {found.terms} quadratic terms (sparse, exact rationals); constant Hessian"
    smooth = Verdict("twice_differentiable", "holds", "exact: polynomial", "J is a polynomial, hence C^infinity")
    bounded = Verdict("hessian_bounded", "holds", method,
                      f"the Hessian is constant, 2 A (x) I_n; ||nabla^2 J||_2 <= omega_0 = {fmt(omega)} everywhere",
                      data={"omega_0": omega})
    data = {"domain": domain_text(box), "reading": "checked as printed: |nabla^2 J(x)| <= omega_0 for all x of the "
            "domain", "omega_0": omega, "omega_0_norm": norm,
            "structure": {"terms": found.terms, "nonzeros_of_A": sum(len(r) for r in A.values())}}
    detail = f"J is a sum of {found.terms} quadratic terms with constant Hessian: omega_0 = {fmt(omega)} ({norm})"
    return Verdict("C1", "holds", f"exact: polynomial; {method}", detail, checks=(smooth, bounded), data=data)


# ------------------------------------------------------------------ C3


class SparseSolve(NamedTuple):
    """The LDL^T result: ``positive_definite``, the pivots in elimination order, the solution (or None)."""

    positive_definite: bool
    pivots: list
    order: list
    solution: list | None
    failed_at: int | None = None


def sparse_ldl_solve(A: dict, rhs: list) -> SparseSolve:
    """Exact sparse LDL^T of the symmetric A (rows {i: {j: a}}), minimum-degree order, solving A X = rhs.

    Stops at the first pivot <= 0 (A is then not positive definite).
    """
    rows = {i: dict(row) for i, row in A.items()}
    b = {i: list(rhs[i]) for i in rows}
    heap = [(len(row), i) for i, row in rows.items()]
    heapq.heapify(heap)
    done, order, pivots, stored = set(), [], [], []
    while heap:
        degree, p = heapq.heappop(heap)
        if p in done or degree != len(rows[p]):
            continue
        d = rows[p].get(p, Fraction(0))
        if d <= 0:
            return SparseSolve(False, pivots, order, None, failed_at=p)
        neighbours = [j for j in rows[p] if j != p]
        for i in neighbours:
            factor = rows[i].pop(p) / d
            for j in neighbours:
                value = rows[i].get(j, Fraction(0)) - factor * rows[p][j]
                if value:
                    rows[i][j] = value
                else:
                    rows[i].pop(j, None)
            b[i] = [bi - factor * bp for bi, bp in zip(b[i], b[p])]
            heapq.heappush(heap, (len(rows[i]), i))
        stored.append((p, d, {j: rows[p][j] for j in neighbours}, b[p]))
        done.add(p)
        order.append(p)
        pivots.append(d)
    x = {}
    for p, d, row, bp in reversed(stored):
        x[p] = [(bp[k] - sum(a * x[j][k] for j, a in row.items())) / d for k in range(len(bp))]
    return SparseSolve(True, pivots, order, [x[i] for i in range(len(A))])


def _cost_at(found: SumStructure, x) -> Fraction:
    """J(x) = x^T (A (x) I) x - 2 g . x + constant, exactly (x per robot, per coordinate)."""
    quadratic = sum(a * sum(xi * xj for xi, xj in zip(x[i], x[j])) for i, row in found.A.items() for j, a in row.items())
    linear = sum(gi * xi for i in range(found.N) for gi, xi in zip(found.g[i], x[i]))
    return quadratic - 2 * linear + found.constant


def _float_eigenvalues(found: SumStructure):
    if found.N * found.n > EIGENVALUE_REPORT_LIMIT:
        return None
    A = np.zeros((found.N, found.N))
    for i, row in found.A.items():
        for j, a in row.items():
            A[i, j] = float(a)
    if np.count_nonzero(A - np.diag(np.diag(A))) == 0:
        return [2.0 * float(A[i, i]) for i in range(found.N) for _ in range(found.n)]
    return sorted(float(v) for v in np.repeat(2.0 * np.linalg.eigvalsh(A), found.n))


def c3_from_terms(task) -> Verdict | None:
    """C3 from an exact sparse solve of the quadratic J, or None for tasks without ``terms``."""
    found = structure(task)
    if found is None:
        return None
    solved = sparse_ldl_solve(found.A, found.g)
    method = f"exact: sparse LDL^T of A (minimum-degree order, exact rationals) for the sum of {found.terms} terms"
    if not solved.positive_definite:
        detail = (f"the sparse Hessian 2 A (x) I_n is not positive definite (pivot {len(solved.pivots) + 1} <= 0, at "
                  f"robot {solved.failed_at + 1}): not decided by this method")
        return Verdict("C3", "unknown", method, detail)
    x = solved.solution
    residual_zero = all(sum(a * x[j][d] for j, a in row.items()) == found.g[i][d]
                        for i, row in found.A.items() for d in range(found.n))
    star = [float(v) for row in x for v in row]
    J_star = _cost_at(found, x)
    eigenvalues = _float_eigenvalues(found)
    least_pivot = min(solved.pivots)
    data = {"x_star": star, "J_at_x_star": float(J_star), "critical_points": [star],
            "certificate": {"pivots_all_positive": True, "least_pivot": str(least_pivot), "pivots": len(solved.pivots),
                            "x_star_exact": [[str(v) for v in row] for row in x] if found.N <= 50 else None}}
    if eigenvalues is not None:
        data["hessian_eigenvalues"] = eigenvalues
    if eigenvalues:
        text = "Hessian eigenvalues " + ", ".join(dict.fromkeys(fmt(v) for v in sorted(eigenvalues)))
    else:
        text = f"Hessian positive definite (least exact LDL^T pivot of A: {fmt(float(least_pivot))})"
    checks = (
        Verdict("critical_points_found", "holds", method,
                f"the unique real critical point: A x_d = g_d for each of the {found.n} coordinates, solved exactly "
                f"({point_text(task, star) if found.N <= 10 else f'{found.N} robots'})"),
        Verdict("gradient_zero", "holds" if residual_zero else "fails", "exact substitution (sparse product)",
                "nabla J(x*) = 2 (A x* - g) = 0 exactly" if residual_zero else "nabla J(x*) != 0"),
        Verdict("hessian_nonsingular", "holds", method, f"all {len(solved.pivots)} pivots of A are > 0: the Hessian "
                "is nonsingular; the paper's sufficient condition"),
        Verdict("minimiser_positive_definite", "holds", method, "Hessian 2 A (x) I_n positive definite (exact pivots "
                "> 0): -nabla^2 J(x*) is Hurwitz (Lyapunov's indirect method)"),
        Verdict("minimiser_global", "holds", method, "J is quadratic with positive definite Hessian: strictly convex, "
                "x* is its unique global minimiser"),
    )
    if not residual_zero:
        return Verdict("C3", "unknown", method, "the exact solve did not re-verify", checks=checks, data=data)
    where = point_text(task, star) if found.N <= 10 else f"{found.N} robots, J* = {fmt(float(J_star))}"
    detail = (f"unique minimal critical point x* ({where}), {text}{' > 0' if eigenvalues else ''}: "
              "asymptotically stable for z' = -nabla J(z)")
    return Verdict("C3", "holds", method, detail, checks=checks, data=data)


# ------------------------------------------------------------------ bench

#: ``bcast bench``'s swarm-check row: ``bcast check --task T --N 1000 --n 2`` for consensus and formation.
SWARM_CHECK = {"N": 1000, "n": 2, "tasks": ("consensus", "formation"), "target_s": 10.0}


def time_swarm_check(N: int = 1000, n: int = 2, tasks=("consensus", "formation"), repeats: int = 1) -> dict:
    """Wall time of ``bcast check --task T --N N --n n --json`` as a fresh process, per task (median of repeats)."""
    import statistics
    import subprocess
    import sys
    import time

    out = {}
    for name in tasks:
        command = [sys.executable, "-m", "bcast.cli", "check", "--task", name, "--N", str(N), "--n", str(n), "--json"]
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True)
            times.append(time.perf_counter() - start)
        out[name] = statistics.median(times)
    return out


def swarm_check_bench(repeats: int = 1) -> dict:
    """The measurement behind ``bcast bench``'s swarm-check row (same sizes in quick and full runs: it is cheap)."""
    seconds = time_swarm_check(SWARM_CHECK["N"], SWARM_CHECK["n"], SWARM_CHECK["tasks"], repeats)
    return {**SWARM_CHECK, "seconds": seconds, "meets": all(t <= SWARM_CHECK["target_s"] for t in seconds.values())}


def swarm_check_rows(results: dict) -> list:
    """The bench table's row(s) for :func:`swarm_check_bench`'s entry ``results["check_swarm"]`` (none if absent)."""
    entry = results.get("check_swarm")
    if not entry:
        return []
    judged = results.get("judged", not results.get("quick"))
    mark = ("meets" if entry["meets"] else "MISSES") if judged else "(quick: not judged)"
    times = ", ".join(f"{name} {t:.2f} s" for name, t in entry["seconds"].items())
    return [(f"(j) bcast check swarm N={entry['N']}, n={entry['n']}", times, f"<= {entry['target_s']:g} s", mark)]
