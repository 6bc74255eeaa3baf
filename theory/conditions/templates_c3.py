"""C3 of a structured task, per template: the search and the proposals (the kernel decides).

A searcher (floats search here; nothing is decided): J is read per template by the kernel
(:mod:`bcast.kernel.templates`) and evaluated by the task's vectorised numerics
(``task.structure``: cost, gradient, Hessian blocks and the sparse Hessian), never as the
expanded tree or the sympy J.

- Prepass (no search): a joint translation of every robot along a coordinate that leaves every
  template unchanged (``c3.templates-translation``: C3 fails), and a J whose terms are all
  quadratic, solved exactly for ``c3.templates-quadratic`` (the N x N matrix A of H = A (x) I_n, or
  H: flint's dense exact solve up to :data:`DENSE_SOLVE` rows, else a sparse LDL^T in minimum-degree
  order, :func:`.sums.sparse_ldl_solve`).
- Search (:func:`check_c3_templates`): from the targets and x0, L-BFGS with the gradient, then
  Newton steps with the sparse Hessian; the local minimisers found are evidence ("unknown").
- Certificate: around a found minimiser c (its floats written exactly), the float block
  Gershgorin bound mu~ and gradient g~ at c and the kernel's own sublevel box B (exact, cheap:
  per robot) choose the radius r of the box X so that 2 |g| / mu < r and B lies in X; then
  ``c3.templates-region`` (J strongly convex on X, one critical point x* there) and, for the
  global part, ``c3.templates-nonnegative`` (J(z) reaches the sum of the templates' lower bounds,
  z the targets or a short rational near c) or ``c3.templates-sublevel`` ({J <= J(c)} lies in X).

Else, robot 1 turned about its target leaving J unchanged (``c3.template-rotation``, :mod:`.templates_fails`:
C3 fails).  An undecided C3 says which step the kernel rejected and what would settle it.  A structured task
that this leaves undecided takes the expanded path when that is small
(:func:`.structured.expansion_affordable`).
"""
from __future__ import annotations

import time
import warnings
from fractions import Fraction
from typing import NamedTuple

import numpy as np
from flint import fmpq

from bcast.kernel import Rejected
from bcast.kernel.reals import NotCertain, precision
from bcast.theory.conditions.structured import (expansion_affordable, is_structured, placeholder, reading,
                                                 seconds_left, session_for)
from bcast.theory.verdicts import Verdict

__all__ = ["prepass_c3_templates", "certify_c3_templates", "certify_c3_terms", "check_c3_templates", "float_convexity",
           "dense_convexity", "numerics", "Numerics", "SEARCH_SECONDS"]

#: Seconds the search may spend (and at most a third of the ambient budget's limit for a condition).
SEARCH_SECONDS = 20.0
#: Newton steps of the polish.
_NEWTON_STEPS = 8


def _text(q) -> str:
    q = Fraction(int(q.p), int(q.q)) if hasattr(q, "p") else Fraction(q)
    return str(q.numerator) if q.denominator == 1 else f"{q.numerator}/{q.denominator}"


# ------------------------------------------------------------------ prepass: translations, quadratics


def _translation(s, w) -> bool:
    for d in range(w.n):
        u = ["1" if e == d else "0" for e in range(w.n)]
        if s.prove("c3.templates-translation", {"translation": u}, aim=("asymptotically_stable", "translation")):
            return True
    return False


#: Rows up to which the exact solve is dense (flint's fmpq_mat); beyond, the sparse LDL^T of :mod:`.sums`.
DENSE_SOLVE = 500


def _solve(matrix: dict, size: int, rhs: list):
    """x with matrix x = rhs exactly (``matrix`` the upper triangle), and an elimination order; None if singular."""
    from flint import fmpq_mat

    from bcast.theory.conditions.certify_c3 import minimum_degree_order
    from bcast.theory.conditions.sums import sparse_ldl_solve

    columns = len(rhs[0])
    if size <= DENSE_SOLVE:
        A = fmpq_mat(size, size)
        for (a, b), v in matrix.items():
            A[a, b] = v
            A[b, a] = v
        B = fmpq_mat(size, columns)
        for i, row in enumerate(rhs):
            for d, v in enumerate(row):
                B[i, d] = v
        try:
            X = A.solve(B)
        except ZeroDivisionError:
            return None
        dense = len(matrix) > size * size // 8
        order = list(range(size)) if dense else minimum_degree_order(list(range(size)), matrix)
        return [[X[i, d] for d in range(columns)] for i in range(size)], order
    rows = {i: {} for i in range(size)}
    for (a, b), v in matrix.items():
        value = Fraction(int(v.p), int(v.q))
        rows[a][b] = value
        if a != b:
            rows[b][a] = value
    solved = sparse_ldl_solve(rows, [[Fraction(int(v.p), int(v.q)) for v in row] for row in rhs])
    if not solved.positive_definite:
        return None
    return solved.solution, list(solved.order)


def _quadratic(s, w) -> bool:
    """An exact solve of a quadratic J (every term of degree <= 2), proposed to ``c3.templates-quadratic``."""
    from bcast.kernel.rules_templates_c3 import assemble, kronecker

    m = len(w.names)
    try:
        with precision():
            H, g0 = assemble(s.ctx, [fmpq(0)] * m)
    except Rejected:
        return False
    matrix, size = kronecker(H, w.N, w.n)
    columns = w.n if size == w.N else 1
    found = _solve(matrix, size, [[-g0[i * columns + d] for d in range(columns)] for i in range(size)])
    if found is None:
        return False
    solution, order = found
    x = [v for row in solution for v in row]
    return bool(s.prove("c3.templates-quadratic", {"x_star": [_text(v) for v in x], "order": order},
                        aim=("asymptotically_stable", "minimiser_global", "quadratic")))


# ------------------------------------------------------------------ the search


class _Stop(Exception):
    """The search's time ran out."""


class Numerics(NamedTuple):
    """J's float numerics at one point x (N, n), for the search: ``cost(x) -> float``, ``gradient(x) -> (N n,)``,
    ``hessian(x)`` (scipy.sparse) and ``convexity(x)`` (the float block Gershgorin bound)."""

    cost: object
    gradient: object
    hessian: object
    convexity: object


def numerics(task) -> Numerics:
    """The task's structure (vectorised per template), else float forward-mode jets of its written tree
    (:mod:`.float_jets`: a written-out J, without its sympy)."""
    from scipy.sparse import csr_matrix

    N, n = task.N, task.n
    structure = task.structure
    if structure is not None:
        return Numerics(lambda x: float(structure.cost(x.reshape(1, N, n))[0]),
                        lambda x: np.asarray(structure.gradient(x.reshape(1, N, n)), float).ravel(),
                        lambda x: structure.hessian_sparse(x.reshape(N, n)),
                        lambda x: float_convexity(structure, x))
    from bcast.theory.conditions.float_jets import derivatives
    from bcast.theory.conditions.structured import kernel_tree

    tree = kernel_tree(task)
    names = [f"x_{i}_{d}" for i in range(1, N + 1) for d in range(1, n + 1)]
    nan = (np.nan, np.full(N * n, np.nan), np.full((N * n, N * n), np.nan))
    last: dict = {}

    def at(x):
        x = np.asarray(x, float).ravel()
        key = x.tobytes()
        if key not in last:  # J, its gradient and Hessian come together: one walk per point
            found = derivatives(tree, names, x)
            last.clear()
            last[key] = nan if found is None else found
        return last[key]

    return Numerics(lambda x: float(at(x)[0]), lambda x: np.asarray(at(x)[1], float),
                    lambda x: csr_matrix(at(x)[2]), lambda x: dense_convexity(at(x)[2], N, n))


def _minimise(numeric, start, deadline):
    """L-BFGS from ``start`` (floats, (N, n)), then Newton steps with the sparse Hessian; (x, J, |g|) or None."""
    from scipy.optimize import minimize
    from scipy.sparse.linalg import spsolve

    shape = start.shape

    def value_and_gradient(flat):
        if time.monotonic() > deadline:
            raise _Stop
        x = flat.reshape(1, *shape)
        with np.errstate(all="ignore"):
            J, g = numeric.cost(x), numeric.gradient(x)
        if not (np.isfinite(J) and np.all(np.isfinite(g))):
            return np.inf, np.zeros_like(flat)
        return J, g

    try:
        found = minimize(value_and_gradient, start.ravel(), jac=True, method="L-BFGS-B",
                         options={"maxiter": 2000, "gtol": 1e-12, "ftol": 1e-15})
        x = found.x
        J, g = value_and_gradient(x)
        for _ in range(_NEWTON_STEPS):
            if not np.isfinite(J) or np.max(np.abs(g)) < 1e-15 * max(1.0, float(np.max(np.abs(x)))):
                break
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore")  # a singular Hessian is data here (a continuum of minimisers)
                step = spsolve(numeric.hessian(x).tocsc(), g)
            if not np.all(np.isfinite(step)):
                break
            trial = x - step
            J2, g2 = value_and_gradient(trial)
            if not (np.isfinite(J2) and np.linalg.norm(g2) < np.linalg.norm(g)):
                break
            x, J, g = trial, J2, g2
    except _Stop:
        return None
    except (ArithmeticError, ValueError, RuntimeError, np.linalg.LinAlgError):
        return None
    return x, J, float(np.linalg.norm(g))


def float_convexity(structure, x) -> float:
    """The float block Gershgorin bound mu~ of nabla^2 J at x (evidence only; the kernel's is over a box)."""
    N, n = structure.N, structure.n
    x = np.asarray(x, float).reshape(N, n)
    diagonal = np.zeros((N, n, n))
    off = np.zeros(N)
    for (robots, blocks), term in zip(structure.hessian_blocks(x), structure.terms):
        k = robots.shape[1]
        for a in range(k):
            np.add.at(diagonal, robots[:, a], blocks[:, a * n:(a + 1) * n, a * n:(a + 1) * n])
            for b in range(a + 1, k):
                norms = np.sqrt(np.sum(blocks[:, a * n:(a + 1) * n, b * n:(b + 1) * n] ** 2, axis=(1, 2)))
                same = robots[:, a] == robots[:, b]
                np.add.at(off, robots[~same, a], norms[~same])
                np.add.at(off, robots[~same, b], norms[~same])
    own = np.einsum("rdd->rd", diagonal)
    lows = own - (np.abs(diagonal).sum(axis=2) - np.abs(own)) - off[:, None]
    return float(lows.min()) if lows.size else 0.0


def dense_convexity(H, N: int, n: int) -> float:
    """The float block Gershgorin bound of a dense (N n) x (N n) Hessian, robot by robot (evidence only)."""
    blocks = np.asarray(H, float).reshape(N, n, N, n).transpose(0, 2, 1, 3)
    own = np.einsum("rrdd->rd", blocks)
    inner = np.abs(np.einsum("rrde->rde", blocks)).sum(axis=2) - np.abs(own)
    norms = np.sqrt((blocks ** 2).sum(axis=(2, 3)))
    off = norms.sum(axis=1) - np.diagonal(norms)
    return float((own - inner - off[:, None]).min()) if own.size else 0.0


def _starts(task) -> list:
    out = []
    for start in (task.targets, task.x0):
        if start is not None and not any(np.array_equal(start, s) for s in out):
            out.append(np.asarray(start, float))
    return out


def check_c3_templates(task) -> Verdict | None:
    """C3's search for a structured task, or a long written-out one (:func:`.structured.many_terms`); None for
    any other task: "unknown" with the local minimisers found (``data["minimisers"]``), for the certifier
    (which runs the expanded search too, when its proposals leave C3 undecided and the expansion is small)."""
    from bcast.theory.conditions.structured import many_terms

    if not (is_structured(task) or many_terms(task)):
        return None
    from bcast.theory.budget import current_budget

    numeric = numerics(task)
    # a third of the condition's budget at most (and within the command's): the certificate comes after it
    deadline = time.monotonic() + seconds_left(min(SEARCH_SECONDS, current_budget().condition / 3))
    found = []
    for start in _starts(task):
        if time.monotonic() > deadline:
            break
        result = _minimise(numeric, start, deadline)
        if result is not None:
            found.append(result)
    if not found:
        return Verdict("C3", "unknown", "numerical search (L-BFGS, Newton) on the per-template numerics",
                       "the search found no local minimiser within its time",
                       data={"minimisers": [], "per_template_search": True})
    found.sort(key=lambda item: item[1])
    x, J, norm = found[0]
    mu = numeric.convexity(x)
    detail = (f"the search found a local minimiser with J = {J:.6g}, |nabla J| = {norm:.3g} and a float block "
              f"Gershgorin bound {mu:.3g} of the Hessian there (floats: evidence only)")
    data = {"minimisers": [{"J": J, "point": [float(v) for v in point], "gradient_norm": norm}
                           for point, J, norm in found],
            "float_block_gershgorin": mu, "per_template_search": True}
    return Verdict("C3", "unknown", "numerical search (L-BFGS, Newton) on the per-template numerics", detail,
                   data=data)


# ------------------------------------------------------------------ certificates around a minimiser


def _candidates(task, verdict) -> list:
    data = verdict.data or {}
    m = task.N * task.n
    points = [r.get("point") for r in data.get("minimisers") or []]
    points += [p for _, p in data.get("best_points") or []]
    points += [data.get(key) for key in ("x_star", "x_star_approx")]
    out = []
    for point in points:
        if point is None or len(point) != m or not np.all(np.isfinite(point)):
            continue
        if not any(np.allclose(point, q, rtol=0, atol=1e-12) for q in out):
            out.append(np.asarray(point, float))
    if task.targets is not None and not out:
        out.append(np.asarray(task.targets, float).ravel())
    return out[:2]


def _covers(ctx, w):
    """Per written term: None where its plain order-0 jets bound it below over R^local, else a bisection tree or
    a profile showing it >= 0 (:func:`.propose_c3._covers`, on the representative); False where neither does."""
    from bcast.kernel.rules_global import term_lower_bound
    from bcast.theory.conditions.propose_c3 import _covers as lower_covers

    out = []
    for term in w.terms:
        sign = 1 if term.weight > 0 else -1
        nodes = [term.node] if term.invariant else [instance.node for instance in w.instances(term)]
        try:
            for node in nodes:
                term_lower_bound(ctx, sign, node, None)
            out.append(None)
            continue
        except (Rejected, NotCertain, ArithmeticError, ValueError):
            pass
        found = lower_covers(ctx, [(sign, term.node)], [fmpq(0)]) if term.invariant else None
        if not found:
            return False  # a cover is checked once, on the representative: only for an invariant template
        out.append(found[0])
    return out


def _global_data(s, w, base, c, numeric):
    """A global proof for the box around c: nonnegative (J(z) at the lower bound) or sublevel; the data or None."""
    from bcast.kernel.rules_templates_c3 import lower_total, sublevel_box

    ctx = s.ctx
    with precision():
        covers = _covers(ctx, w)
        try:
            low = None if covers is False else lower_total(ctx, covers)
        except (Rejected, NotCertain, ArithmeticError, ValueError):
            low = None
        zs = []
        if ctx.task.get("targets") is not None:
            zs.append([v for row in ctx.task["targets"] for v in row])
        for limit in (1, 12, 1000, 10**6):  # short rationals near c: where such J attain their lower bound
            z = [str(Fraction(float(v)).limit_denominator(limit)) for v in c]
            if z not in zs:
                zs.append(z)
        zs.append(base["centre"])
        for z in zs if low is not None else ():
            try:
                value = w.value([fmpq(*Fraction(v).as_integer_ratio()) for v in z])
            except (ArithmeticError, ValueError, Rejected):
                continue
            upper = float(value.upper().mid()) if not isinstance(value, fmpq) else float(Fraction(int(value.p),
                                                                                                   int(value.q)))
            if upper <= float(low.lower().mid()):
                far = max(abs(float(Fraction(a)) - b) for a, b in zip(z, c))
                return "c3.templates-nonnegative", {"z": z, "covers": covers}, far
        J = numeric.cost(c)
        level = repr(J + 1e-9 * max(abs(J), 1e-300) + 1e-300)
        try:
            B = sublevel_box(ctx, fmpq(*Fraction(level).as_integer_ratio()), None)
        except (Rejected, NotCertain, ArithmeticError, ValueError) as why:
            s.rejections.append((("minimiser_global",), f"c3.templates-sublevel: {why}"))
            return None
    far = max(max(abs(float(b.hi.mid()) - v), abs(v - float(b.lo.mid()))) for b, v in zip(B, c))
    return "c3.templates-sublevel", {"level": level}, far


def _around(s, w, task, c) -> bool:
    """Propose the region and a global proof around the float point c (see the module docstring)."""
    with np.errstate(all="ignore"):
        numeric = numerics(task)
        g, mu = float(np.linalg.norm(numeric.gradient(c))), numeric.convexity(c)
    if not (np.isfinite(g) and np.isfinite(mu) and mu > 0):
        s.rejections.append((("asymptotically_stable",), f"the Hessian at the point found is not shown convex in "
                             f"floats (block Gershgorin {mu:.3g})"))
        return False
    scale = max(1.0, float(np.max(np.abs(c))))
    base = {"centre": [repr(float(v)) for v in c]}
    plan = _global_data(s, w, base, c, numeric)
    local = max(8 * g / mu, 1e-12 * scale)
    radius = local if plan is None else max(local, 1.01 * plan[2] + 1e-12 * scale)
    base["radius"] = repr(float(radius))
    if not s.prove("c3.templates-region", base, aim=("asymptotically_stable",)):
        if radius > local:  # the box the global part needs is too wide: the local part alone, on a small box
            s.rejections.append((("minimiser_global",), f"{plan[0]} needs the box of radius {radius:.3g} around the "
                                 "minimiser found (to hold the sublevel set or the point z), and J is not shown "
                                 "strongly convex on it"))
            s.prove("c3.templates-region", {**base, "radius": repr(float(local))}, aim=("asymptotically_stable",))
        return False
    if plan is None:
        return False
    rule, extra, _ = plan
    if not s.prove(rule, {**base, **extra}, aim=("minimiser_global",)):
        return False
    if rule == "c3.templates-nonnegative":  # x* global; the only one where the bounds are attained only in the box
        from bcast.theory.conditions.propose_unique import templates_unique

        templates_unique(s, w, {**base, **extra})
    return True


def _separable(s, task, candidates, search: bool) -> bool:
    """``c3.templates-separable``: J = sum_i F(x_i - s_i); F (one robot's part, n variables) gets the C3
    proposals of a whole J, on F's points: 0 and each candidate's robot 1 moved back by s_1."""
    from types import SimpleNamespace

    from bcast.kernel import Session
    from bcast.kernel.rules_templates_separable import separable_part
    from bcast.theory.conditions.certify_c3 import C3_PROPOSERS, PREPASS_PROPOSERS, _invariant
    from bcast.theory.conditions.certify_c3 import _quadratic as exact_quadratic
    from bcast.theory.conditions.propose_separable import _projected, propose_separable

    try:
        with precision():
            part, shifted = separable_part(s.ctx)
    except Rejected:
        return False
    n = task.n
    shift = np.asarray(task.targets, float)[0] if shifted and task.targets is not None else np.zeros(n)
    points = [np.zeros(n)] + [np.asarray(c, float)[:n] - shift for c in candidates]
    g = Session(s.base, ctx=part)
    sub_task = SimpleNamespace(x0=points[-1].reshape(1, -1), N=1, n=n)
    if not _invariant(g, sub_task, part.names) and not exact_quadratic(g, part.names):
        sub_verdict = _projected(points, list(range(n)), part.names, part.tree)
        for propose in (C3_PROPOSERS if search else PREPASS_PROPOSERS):
            if g.verdict is not None:
                break
            if propose is not propose_separable:
                propose(g, sub_task, sub_verdict)
    if g.verdict is None:
        return False
    return bool(s.prove("c3.templates-separable", {"proofs": g.proofs}, aim=("asymptotically_stable", "minimiser_global")))


def _templates(verdict, task, search: bool):
    s = session_for("C3", task)
    if s is None:
        return None
    w = reading(s)
    if w is None:
        return s
    if _translation(s, w) or _quadratic(s, w):
        return s
    candidates = _candidates(task, verdict) if search else []
    if _separable(s, task, candidates, search) or not search:
        return s
    from bcast.theory.conditions.templates_fails import propose_template_rotation

    for c in candidates:
        if s.verdict is not None or _around(s, w, task, c):
            break
    if s.verdict is None and candidates:
        propose_template_rotation(s, w, candidates[0])
    return s


def certify_c3_templates(verdict, task, search=True):
    """C3 of a structured task per template; the expanded path when that is undecided and small."""
    from bcast.theory.conditions.certify import reconcile
    from bcast.theory.conditions.certify_c3 import certify_c3_expanded, finish_c3

    s = _templates(verdict, task, search)
    if (s is None or s.verdict is None) and expansion_affordable(task):
        if search:
            from bcast.theory.conditions.c3 import check_c3_expanded

            verdict = check_c3_expanded(task)
        return certify_c3_expanded(verdict, task, search=search)
    if s is None:
        return reconcile(verdict, None)
    result = finish_c3(verdict, s, explainers=(explain_templates,))
    box = next((p["data"] for p in s.proofs if p["rule"] == "c3.templates-region"), None)
    if result.verdict == "holds" and box is not None and "x_star" not in result.data:
        # the certified box: x* lies within its radius of the centre (|x* - c|_2 <= |nabla J(c)| / mu, smaller)
        result = result.with_changes(data={**result.data, "x_star": [float(Fraction(v)) for v in box["centre"]],
                                           "x_star_within": float(Fraction(box["radius"]))})
    return result


def explain_templates(result: Verdict, session) -> Verdict:
    """An undecided C3 of a structured task: which part the kernel proved, which step it rejected, what would
    settle it (presentation of the session's conclusions and rejections only)."""
    from bcast.kernel import statement

    if session is None or result.verdict != "unknown":
        return result
    stable = next((c for c in session.conclusions if (c.part, c.verdict) == ("asymptotically_stable", "holds")), None)
    reasons = [reason for aim, reason in session.rejections if not ({"translation", "quadratic", "rotation"} & set(aim))
               and (not aim or "minimiser_global" in aim or stable is None)]
    said = "; the kernel rejected: " + "; ".join(dict.fromkeys(reasons))[:400] if reasons else ""
    if stable is not None:
        box = next(c.facts["x_star"] for c in session.conclusions if c.part == "critical_point_in_box")
        detail = (f"local part proven (kernel, c3.templates-region): x* {box} is the only critical point there, a "
                  "strict local minimiser and an asymptotically stable equilibrium of z' = -nabla J(z); global part "
                  f"not proven: that x* is J's global minimiser{said}. What would settle it: the sublevel set "
                  "{J <= J(c)} inside a box on which J is strongly convex (each robot's quadratic part positive "
                  "definite, the other templates bounded below), or J reaching the sum of its templates' lower "
                  "bounds at a point of the box")
        shown = {c.name for c in result.checks}
        extra = tuple(Verdict(c.part, c.verdict, "kernel: c3.templates-region", statement([c], "R^{nN}"))
                      for c in session.conclusions if c.part not in shown)
        return result.with_changes(detail=f"{detail}; the search: {result.detail[:300]}", checks=result.checks + extra)
    detail = ("blocked at the local step: no box on which J is strongly convex around a minimiser was certified"
              f"{said}. What would settle it: a minimiser whose per-template Hessians, summed by robot, are "
              "diagonally dominant by blocks (block Gershgorin > 0) on a box around it")
    return result.with_changes(detail=f"{detail}; the search: {result.detail[:300]}")


def certify_c3_terms(verdict, task):
    """C3 of a long written-out J by the per-template rules (each term a template of one instance) around the
    search's minimisers; the verdict when the kernel decides it, else None (the expanded path follows)."""
    s = session_for("C3", task)
    w = None if s is None else reading(s)
    if w is None:
        return None
    for c in _candidates(task, verdict):
        if s.verdict is not None or _around(s, w, task, c):
            break
    if s.verdict is None:
        return None
    from bcast.theory.conditions.certify_c3 import finish_c3

    return finish_c3(verdict, s, explainers=(explain_templates,))


def prepass_c3_templates(task):
    """The kernel's own per-template proposals for C3 (translations, quadratics), before any search."""
    return certify_c3_templates(placeholder("C3"), task, search=False)
