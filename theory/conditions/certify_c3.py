"""The certifier of C3: kernel proofs that J's minimiser x* is an asymptotically stable equilibrium, or not.

Proposals (each checked by the kernel as it is made):

1. an invariant direction (``c3.invariant-direction``): a coordinate the written J never
   mentions, or a rational null vector of the Hessian at sampled points along which every
   polynomial part of J is constant;
2. a quadratic J (``c3.quadratic``): its exact Hessian H and gradient from the written terms, x*
   solved exactly, a minimum-degree elimination order; if H is not positive definite, a direction
   of negative curvature or a null direction with a slope (``c3.quadratic-direction``);
3. J - J* a sum of powers of PSD forms (``c3.forms``) at the x* the search found (:mod:`.forms`);
4. the proposers of :data:`C3_PROPOSERS` (interval Newton / Krawczyk and the global sub-checks);
   those of :data:`PREPASS_PROPOSERS` (exact rules that need no search) also run in the prepass,
   before the search.
"""
from __future__ import annotations

import heapq
from fractions import Fraction

import numpy as np
from flint import fmpq

from bcast.kernel import Rejected
from bcast.kernel.rules_c3 import quadratic_parts
from bcast.theory.conditions.certify import reconcile, session

__all__ = ["certify_c3", "certify_c3_expanded", "finish_c3", "prepass_c3", "minimum_degree_order", "C3_PROPOSERS",
           "PREPASS_PROPOSERS", "C3_EXPLAINERS"]

#: Further proposers: ``f(session, task, verdict) -> None`` (they call ``session.prove``).
C3_PROPOSERS: list = []
#: Proposers that need no search (run in the prepass too): the same signature, the verdict has no data.
PREPASS_PROPOSERS: list = []
#: Rewriters of the reconciled verdict: ``f(verdict, session) -> Verdict`` (e.g. saying which part was proven).
C3_EXPLAINERS: list = []


def _text(q) -> str:
    q = Fraction(int(q.p), int(q.q)) if hasattr(q, "p") else Fraction(q)
    return str(q.numerator) if q.denominator == 1 else f"{q.numerator}/{q.denominator}"


def minimum_degree_order(names, H) -> list:
    """An elimination order by least degree in the sparsity graph of H (fill-in simulated)."""
    neighbours = {name: set() for name in names}
    for (a, b) in H:
        if a != b:
            neighbours[a].add(b)
            neighbours[b].add(a)
    heap = [(len(neighbours[n]), k, n) for k, n in enumerate(names)]
    heapq.heapify(heap)
    done, order, position = set(), [], {n: k for k, n in enumerate(names)}
    while heap:
        degree, _, name = heapq.heappop(heap)
        if name in done or degree != len(neighbours[name]):
            if name not in done:
                heapq.heappush(heap, (len(neighbours[name]), position[name], name))
            continue
        done.add(name)
        order.append(name)
        around = neighbours.pop(name)
        for a in around:
            neighbours[a].discard(name)
            neighbours[a] |= around - {a}
            heapq.heappush(heap, (len(neighbours[a]), position[a], a))
    return order


def _solve(H, g, order):
    """x with H x = -g, exactly, by elimination in ``order`` (None when a pivot is 0)."""
    rows = {n: {} for n in order}
    for (a, b), v in H.items():
        rows[a][b] = rows[a].get(b, fmpq(0)) + v
        if a != b:
            rows[b][a] = rows[b].get(a, fmpq(0)) + v
    rhs = {n: -g.get(n, fmpq(0)) for n in order}
    eliminated, done = [], set()
    for p in order:
        row = rows[p]
        d = row.get(p, fmpq(0))
        if d == 0:
            return None
        done.add(p)
        for i in [i for i in row if i not in done]:
            factor = rows[i].get(p, fmpq(0)) / d
            if factor == 0:
                continue
            for j, v in row.items():
                rows[i][j] = rows[i].get(j, fmpq(0)) - factor * v
            rhs[i] -= factor * rhs[p]
        eliminated.append((p, None))
    x = {}
    for p, _ in reversed(eliminated):
        row = rows[p]
        total = rhs[p] - sum((v * x[j] for j, v in row.items() if j != p and j in x), fmpq(0))
        x[p] = total / row[p]
    return x


def _quadratic(s, names):
    try:
        H, g, _ = quadratic_parts(s.ctx)
    except Rejected:
        return False
    order = minimum_degree_order(names, H)
    x = _solve(H, g, order)
    if x is not None and s.prove("c3.quadratic", {"x_star": [_text(x[n]) for n in names], "order": order},
                                 aim=("asymptotically_stable", "minimiser_global")):
        return True
    # not positive definite: a direction of negative curvature, or a null direction with a slope
    m = len(names)
    if m > 400:
        return False
    index = {n: k for k, n in enumerate(names)}
    dense = np.zeros((m, m))
    for (a, b), v in H.items():
        dense[index[a], index[b]] = dense[index[b], index[a]] = float(Fraction(int(v.p), int(v.q)))
    values, vectors = np.linalg.eigh(dense)
    for k in range(m):
        v = vectors[:, k] / np.max(np.abs(vectors[:, k]))
        direction = [_text(Fraction(x).limit_denominator(1000)) for x in v]
        if s.prove("c3.quadratic-direction", {"direction": direction}, aim=("minimiser_global",)):
            return True
    return False


def point_hessian(tree, names, point):
    """The Hessian of the written J at a float point (float forward-mode jets; a search), or None."""
    from bcast.theory.conditions.float_jets import derivatives

    found = derivatives(tree, names, point)
    return None if found is None else found[2]


def _invariant(s, task, names):
    tree = s.ctx.tree
    mentioned = tree.root.variables()
    for k, name in enumerate(names):
        if name not in mentioned:
            axis = ["1" if j == k else "0" for j in range(len(names))]
            if s.prove("c3.invariant-direction", {"direction": axis}, aim=("asymptotically_stable",)):
                return True
    m = len(names)
    if m > 60:
        return False
    rng = np.random.default_rng(0)
    hessians = []
    for _ in range(2):
        point = np.asarray(task.x0, float).ravel() + rng.normal(size=m)
        H = point_hessian(tree, names, point)
        if H is not None:
            hessians.append(H)
    stacked = np.vstack([h for h in hessians if np.all(np.isfinite(h))] or [np.eye(m)])
    _, singular, right = np.linalg.svd(stacked)
    if singular.size and singular[-1] < 1e-9 * max(1.0, singular[0]):
        v = right[-1] / np.max(np.abs(right[-1]))
        direction = [_text(Fraction(x).limit_denominator(100)) for x in v]
        return bool(s.prove("c3.invariant-direction", {"direction": direction}, aim=("asymptotically_stable",)))
    return False


def _forms(s, verdict, names):
    star = verdict.data.get("certificate", {}).get("x_star") if isinstance(verdict.data.get("certificate"), dict) \
        else None
    exact = verdict.data.get("x_star_exact")
    for candidate in (star, exact):
        if isinstance(candidate, list) and len(candidate) == len(names):
            try:
                point = [_text(Fraction(str(v))) for v in candidate]
            except (ValueError, ZeroDivisionError):
                continue
            if s.prove("c3.forms", {"x_star": point}, aim=("asymptotically_stable", "minimiser_global")):
                return True
    return False


def prepass_c3(task):
    """The kernel's own proposals for C3 (invariance, quadratics), before any search."""
    from bcast.theory.verdicts import Verdict

    placeholder = Verdict("C3", "unknown", "kernel", "no certificate from the kernel's own proposals")
    return certify_c3(placeholder, task, search=False)


def _certified_star(s):
    """(floats, exact texts, J there) of the certificate's x* (:func:`bcast.kernel.printed.x_star_of`), or None."""
    from bcast.kernel.evaluate import at_point
    from bcast.kernel.printed import x_star_of
    from bcast.kernel.reals import precision

    with precision():
        return x_star_of(s.proofs, s.ctx.names, lambda point: at_point(s.ctx.tree.root, point))


def certify_c3(verdict, task, search=True):
    """Kernel proofs for C3 on the written task (see the module docstring); per template for a
    structured task (:mod:`.templates_c3`).

    ``search=False``: only the proposals that need no search (invariant directions, quadratics,
    :data:`PREPASS_PROPOSERS`).
    """
    from bcast.theory.conditions.structured import is_structured, many_terms

    if is_structured(task):
        from bcast.theory.conditions.templates_c3 import certify_c3_templates

        return certify_c3_templates(verdict, task, search=search)
    if search and many_terms(task):  # a long written-out sum: its terms are templates of one instance each
        from bcast.theory.conditions.templates_c3 import certify_c3_terms

        found = certify_c3_terms(verdict, task)
        if found is not None:
            return found
        if verdict.data.get("per_template_search"):  # the expanded search's exact methods, as before
            from bcast.theory.conditions.c3 import check_c3_expanded

            verdict = check_c3_expanded(task)
    return certify_c3_expanded(verdict, task, search=search)


def certify_c3_expanded(verdict, task, search=True):
    """:func:`certify_c3` on the written tree's expansion (every term written out)."""
    s = session("C3", task=task)
    if s is None:
        return reconcile(verdict, None)
    try:
        names = s.ctx.names
        s.ctx.tree
    except Exception as error:  # noqa: BLE001 - a task the kernel cannot parse decides nothing
        s.rejections.append(((), str(error)))
        return reconcile(verdict, s)
    if not _invariant(s, task, names) and not _quadratic(s, names) and not (search and _forms(s, verdict, names)):
        for propose in C3_PROPOSERS if search else PREPASS_PROPOSERS:
            if s.verdict is not None:
                break
            propose(s, task, verdict)
    return finish_c3(verdict, s)


def finish_c3(verdict, s, explainers=None):
    """The verdict as the kernel concluded it in session ``s``: x* and J(x*) when proven, the explainers
    (:data:`C3_EXPLAINERS` unless ``explainers`` are given)."""
    result = reconcile(verdict, s)
    star = _certified_star(s) if result.verdict == "holds" else None
    if star is not None:
        floats, texts, level = star
        result = result.with_changes(data={**result.data, "x_star": floats, "x_star_exact": texts,
                                           **({"J_at_x_star": level} if level is not None else {})})
    for explain in C3_EXPLAINERS if explainers is None else explainers:
        result = explain(result, s)
    return result
