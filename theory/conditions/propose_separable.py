"""C3 proposals for a J whose written terms fall into groups of disjoint variables (``c3.separable``).

A searcher (:data:`.certify_c3.C3_PROPOSERS`): the written terms are grouped by shared variables
(union-find); each group is a task of its own (:class:`bcast.kernel.rules_separable.Part`) with its
own kernel session, fed the same proposals as a whole J (invariance, quadratics, and every other
registered C3 proposer) on the search's points projected onto the group's coordinates, unless it
is a translate of a group decided before (by the offset of the robots' targets, or by 0: the
kernel checks it).  A group that fails makes J fail; otherwise every group must be decided.
"""
from __future__ import annotations

from fractions import Fraction
from types import SimpleNamespace

import numpy as np
from flint import fmpq

from bcast.kernel import Session, algebra
from bcast.kernel.reals import precision
from bcast.kernel.rules_separable import part_of
from bcast.theory.verdicts import Verdict

__all__ = ["propose_separable", "groups_of", "MAX_GROUPS"]

#: Groups tried (beyond this the proposal is left to per-template rules).
MAX_GROUPS = 400


def groups_of(ctx) -> list:
    """``[(term indices, names)]``: the written terms grouped by shared variables (constant terms left out)."""
    written = algebra.terms(ctx.tree.root)
    parent = {}

    def find(x):
        while parent.setdefault(x, x) != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for k, (_, node) in enumerate(written):
        names = sorted(node.variables())
        for name in names[1:]:
            parent[find(name)] = find(names[0])
    groups: dict = {}
    for k, (_, node) in enumerate(written):
        names = node.variables()
        if names:
            groups.setdefault(find(next(iter(names))), []).append(k)
    out = []
    for indices in groups.values():
        names = sorted(set().union(*(written[k][1].variables() for k in indices)), key=ctx.order.__getitem__)
        out.append((indices, names))
    out.sort(key=lambda g: ctx.order[g[1][0]])
    return out


def _points(verdict, task) -> list:
    """The search's points (full vectors); a short numerical search of its own when the verdict has none."""
    data = verdict.data or {}
    points = [r.get("point") for r in data.get("minimisers") or []]
    points += [p for _, p in data.get("best_points") or []]
    points += [data.get(key) for key in ("x_star", "x_star_approx")]
    points = [p for p in points if p is not None and len(p) == task.N * task.n]
    if not points:
        from bcast.theory.conditions.c3_search import best_points, minimise

        points = [p for _, p in best_points(task, minimise(task, budget=5.0)[0])]
    return points


def _projected(points, columns, names, tree):
    """The points on the group's coordinates, each with the group's J (floats, for ordering)."""
    from bcast.theory.conditions.float_jets import derivatives

    best = []
    for p in points:
        x = np.asarray(p, float)[columns]
        found = derivatives(tree, names, x)
        if found is not None and np.isfinite(found[0]):
            best.append((float(found[0]), [float(v) for v in x]))
    if not best:
        best = [(np.inf, [0.0] * len(columns))]
    return Verdict("C3", "unknown", "search", "the search's points, projected", data={"best_points": best})


def _robot_targets(names, targets):
    """The targets of the coordinates ``names`` (x_i_d: p_i_d), or None."""
    if targets is None:
        return None
    out = []
    for name in names:
        _, i, d = name.split("_")
        out.append(Fraction(str(targets[int(i) - 1][int(d) - 1])))
    return out


def _translate_of(part, decided, targets):
    """(index, shift texts) of an earlier decided group that this one is a translate of (by the targets' offset
    or by 0), or None; the kernel's own test decides."""
    from bcast.kernel.rules_separable import translate

    mine = _robot_targets(part.names, targets)
    for index, earlier in decided:
        if len(earlier.names) != len(part.names):
            continue
        theirs = _robot_targets(earlier.names, targets)
        shifts = [[Fraction(0)] * len(part.names)]
        if mine is not None:
            shifts.insert(0, [a - b for a, b in zip(mine, theirs)])
        for shift in shifts:
            with precision():
                if translate(part, earlier, [fmpq(v.numerator, v.denominator) for v in shift]):
                    return index, [str(v) for v in shift]
    return None


def propose_separable(s, task, verdict) -> None:
    """``c3.separable`` over the groups of the written terms (see the module docstring)."""
    from bcast.theory.conditions.certify_c3 import C3_PROPOSERS, _invariant, _quadratic

    ctx = s.ctx
    if s.verdict is not None or s.base["task"].get("box") is not None:
        return
    groups = groups_of(ctx)
    if not 2 <= len(groups) <= MAX_GROUPS:
        return
    position = {n: k for k, n in enumerate(ctx.names)}
    x0 = np.asarray(task.x0, float).ravel()
    proposers = [p for p in C3_PROPOSERS if p is not propose_separable]
    out, points, decided = [], None, []  # decided: (index in out, part, names) of groups with their own proofs
    for indices, names in groups:
        part = part_of(ctx, indices)
        moved = _translate_of(part, decided, s.base["task"].get("targets"))
        if moved is not None:
            out.append({"terms": indices, "translate_of": moved[0], "shift": moved[1]})
            continue
        g = Session(s.base, ctx=part)
        columns = [position[n] for n in names]
        sub_task = SimpleNamespace(x0=x0[columns].reshape(1, -1), N=1, n=len(names))
        if not _invariant(g, sub_task, names) and not _quadratic(g, names):
            points = _points(verdict, task) if points is None else points
            sub_verdict = _projected(points, columns, names, part.tree)
            for propose in proposers:
                if g.verdict is not None:
                    break
                propose(g, sub_task, sub_verdict)
        if g.verdict == "fails":  # J fails: the other groups are listed without proofs
            done = {k for group in out for k in group["terms"]} | set(indices)
            out = [{"terms": group["terms"], "proofs": []} for group in out]
            out.append({"terms": indices, "proofs": g.proofs})
            out += [{"terms": i, "proofs": []} for i, _ in groups if not done & set(i)]
            break
        if g.verdict is None:
            return
        decided.append((len(out), part))
        out.append({"terms": indices, "proofs": g.proofs})
    s.prove("c3.separable", {"groups": out}, aim=("asymptotically_stable", "minimiser_global"))
