"""Proposals for ``c3.critical-points`` (a coercive polynomial J in a few coordinates) and for
``c3.unbounded-below`` along lines on which a polynomial J falls (the kernel decides).

A searcher (:data:`.certify_c3.C3_PROPOSERS`): floats search here.

- A polynomial J restricted to a line t v (v: the axes, the diagonals, their signs) is a polynomial
  in t (exact); odd degree or a negative leading coefficient gives ``c3.unbounded-below``.
- Otherwise, for a polynomial J of even degree: R from the kernel's own coercivity test
  (:func:`bcast.kernel.rules_c3_critical.coercive_radius`, rising face cuts and R = 1, 2, 4, ...);
  the critical points in [-R, R]^m by Newton's method from a grid of starts (float jets); around
  each, the widest Krawczyk box the kernel accepts, classified as a minimum or by a float
  eigenvector of negative curvature; the tree by bisection with the kernel's leaf tests, cutting
  the boxes' faces first so that each box becomes a leaf.
"""
from __future__ import annotations

import itertools
import time
from fractions import Fraction

import numpy as np
from flint import fmpq

from bcast.kernel import Rejected, algebra
from bcast.kernel.evaluate import at_point
from bcast.kernel.leaf_tests import excluded
from bcast.kernel.reals import Iv, NotCertain, precision, to_fmpq
from bcast.kernel.rules_c3_critical import MAX_DIMENSION, coercive_radius
from bcast.kernel.rules_krawczyk import hessian_positive_definite, one_zero
from bcast.theory.conditions.float_jets import derivatives

__all__ = ["propose_critical", "SECONDS"]

#: Seconds the proposer may spend; starts per side of the grid by dimension; leaves of the tree.
SECONDS = 20.0
_STARTS = {1: 40, 2: 14, 3: 7, 4: 5}
_MAX_LEAVES = 20_000
_RADII = (1e-2, 1e-3, 1e-4, 1e-6, 1e-9)


def _q(value: float) -> fmpq:
    f = Fraction(repr(float(value)))
    return fmpq(f.numerator, f.denominator)


def _text(q) -> str:
    return str(Fraction(int(q.p), int(q.q)))


def _lines(m):
    for k in range(m):
        for sign in (1, -1):
            yield [sign if j == k else 0 for j in range(m)]
    for signs in itertools.product((1, -1), repeat=min(m, 4)):
        yield list(signs) + [0] * (m - len(signs))


def _falls(s, poly, names) -> bool:
    """``c3.unbounded-below`` along a line t v on which the polynomial falls to -oo."""
    line = algebra.context(("t",))
    (t,) = line.gens()
    for v in _lines(len(names)):
        restricted = poly.compose(*[line.constant(0) + c * t for c in v], ctx=line)
        d = restricted.total_degree()
        if d < 1:
            continue
        lead = restricted.to_dict().get((d,), fmpq(0))
        if d % 2 == 1 or lead < 0:
            direction = [str(c if (d % 2 == 0 or lead < 0) else -c) for c in v]
            data = {"point": [["0"]] * len(names), "direction": [[c] for c in direction]}
            if s.prove("c3.unbounded-below", data, aim=("minimiser_global",)):
                return True
    return False


def _radius(ctx, level):
    for faces in (4, 8, 16, 32):
        for k in range(21):
            try:
                with precision():
                    return coercive_radius(ctx, {"R": str(2 ** k), "faces": faces}, level), faces
            except (Rejected, NotCertain, ArithmeticError, ValueError) as why:
                if "leading form" in str(why):
                    break
    return None


def _newton(tree, names, x, steps=50):
    for _ in range(steps):
        found = derivatives(tree, names, x)
        if found is None:
            return None
        _, g, H = found
        try:
            step = np.linalg.solve(H, g)
        except np.linalg.LinAlgError:
            return None
        x = x - step
        if not np.all(np.isfinite(x)):
            return None
        if np.max(np.abs(step)) <= 1e-14 * max(1.0, float(np.max(np.abs(x)))):
            return x
    return None


def _critical_points(ctx, R, deadline):
    names, tree = list(ctx.names), ctx.tree
    m = len(names)
    side = np.linspace(-float(R), float(R), _STARTS.get(m, 4))
    found = []
    for start in itertools.product(side, repeat=m):
        if time.monotonic() > deadline:
            return None
        x = _newton(tree, names, np.array(start, float) + 1e-3)
        if x is None or np.max(np.abs(x)) > float(R):
            continue
        if not any(np.allclose(x, y, atol=1e-8, rtol=1e-8) for y in found):
            found.append(x)
    return found


def _box(ctx, x):
    """The widest Krawczyk box around x the kernel accepts, with its kind: (data, "min" | "not-min") or None."""
    names = list(ctx.names)
    found = derivatives(ctx.tree, names, x)
    if found is None:
        return None
    H = found[2]
    try:
        Y = np.linalg.inv(H)
    except np.linalg.LinAlgError:
        return None
    values, vectors = np.linalg.eigh(H)
    scale = max(1.0, float(np.max(np.abs(x))))
    for radius in _RADII:
        data = {"centre": [repr(float(v)) for v in x], "radius": repr(radius * scale),
                "Y": [[repr(float(v)) for v in row] for row in Y]}
        try:
            with precision():
                box = one_zero(ctx, data)
                if values[0] > 0:
                    hessian_positive_definite(ctx, box)
                    return data, box
        except (Rejected, NotCertain, ArithmeticError, ValueError):
            continue
        if values[0] < 0:
            v = vectors[:, 0] / np.max(np.abs(vectors[:, 0]))
            data["direction"] = [str(Fraction(float(c)).limit_denominator(1000)) for c in v]
            return data, box
    return None


def _leaf_ok(ctx, leaf, boxes, level) -> bool:
    if any(all(box[n].contains(leaf[n]) for n in box) for box in boxes):
        return True
    try:
        with precision():
            return excluded(ctx.tree.root, leaf, Iv.point(level))
    except (NotCertain, ArithmeticError, ValueError):
        return False


def _tree(ctx, box, boxes, level, deadline, depth=0, budget=None):
    budget = budget if budget is not None else [_MAX_LEAVES]
    if _leaf_ok(ctx, box, boxes, level):
        budget[0] -= 1
        return None if budget[0] >= 0 else False
    if depth >= 60 or budget[0] <= 0 or time.monotonic() > deadline:
        return False
    names = list(ctx.names)
    cut = None
    for X in boxes:  # cut a box's face that lies inside this leaf (the box then becomes a leaf)
        if all(X[n].hi > box[n].lo and X[n].lo < box[n].hi for n in names):
            for k, n in enumerate(names):
                for face in (X[n].lo, X[n].hi):
                    if box[n].lo < face < box[n].hi:
                        cut = (k, to_fmpq(face))
                        break
                if cut:
                    break
        if cut:
            break
    if cut is None:
        k = max(range(len(names)), key=lambda j: float(box[names[j]].hi.mid()) - float(box[names[j]].lo.mid()))
        cut = (k, (to_fmpq(box[names[k]].lo) + to_fmpq(box[names[k]].hi)) / 2)
    k, mid = cut
    point = Iv.point(mid)
    parts = []
    for half in (Iv(box[names[k]].lo, point.hi), Iv(point.lo, box[names[k]].hi)):
        tree = _tree(ctx, {**box, names[k]: half}, boxes, level, deadline, depth + 1, budget)
        if tree is False:
            return False
        parts.append(tree)
    return [k, _text(mid), *parts]


def propose_critical(s, task, verdict) -> None:
    """See the module docstring."""
    from bcast.theory.conditions.propose_c3 import _candidates

    ctx = s.ctx
    names = list(ctx.names)
    if s.verdict is not None or len(names) > MAX_DIMENSION or s.base["task"].get("box") is not None:
        return
    try:
        poly = algebra.polynomial(ctx.tree.root, algebra.context(names))
    except algebra.NotPolynomial:
        return
    if _falls(s, poly, names) or poly.total_degree() % 2 or len(names) > max(_STARTS):
        return
    deadline = time.monotonic() + SECONDS
    starts = _candidates(task, verdict)
    if not starts:
        return
    z = [Fraction(float(v)).limit_denominator(10**6) for v in starts[0]]
    with precision():
        value = at_point(ctx.tree.root, {n: fmpq(v.numerator, v.denominator) for n, v in zip(names, z)})
    level = value + abs(value) / 10**6 + fmpq(1, 10**6)
    found = _radius(ctx, level)
    if found is None:
        return
    R, faces = found
    points = _critical_points(ctx, R, deadline)
    if not points:
        return
    boxes = [_box(ctx, x) for x in points]
    if any(b is None for b in boxes):
        return
    cube = {n: Iv.of(-R, R) for n in names}
    with precision():
        tree = _tree(ctx, cube, [b for _, b in boxes], level, deadline)
    if tree is False:
        return
    data = {"level": _text(level), "z": [str(v) for v in z], "region": {"kind": "coercive", "R": _text(R),
                                                                      "faces": faces},
            "boxes": [d for d, _ in boxes], "tree": tree}
    s.prove("c3.critical-points", data, aim=("asymptotically_stable", "minimiser_global"))
