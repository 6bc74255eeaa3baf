"""C3 proposals: a Krawczyk box around a polished minimiser, then a global sub-check (the kernel decides).

A searcher (:data:`.certify_c3.C3_PROPOSERS`): floats search here, nothing is decided.

1. Candidates: the search's local minimisers, least J first (:mod:`.c3_search`, ``data``'s
   ``minimisers`` and ``best_points``).
2. Newton's method on nabla J = 0 from each, with the gradient and Hessian from the kernel's
   own jets at the point (128-bit balls, so the polished point is accurate to ~1e-16 even at
   20 robots, without a sympy Hessian).
3. ``c3.krawczyk``: the box |x - c|_oo <= r around the rounded point c, Y = H(c)^-1 in floats
   written exactly; a few radii are tried.
4. The global sub-check for the same box: ``c3.global-nonnegative`` when J(c) is ~0 (a short
   rational z near c, and per-term bisections at 0 for lower bounds such as x atan(x) >= 0),
   else ``c3.global-sublevel`` (the sublevel box of the quadratic part, bisected along its
   widest sides until the interval Hessian is positive definite on every leaf, within a budget).

:mod:`.explain_c3` says, for an undecided C3, which part the kernel proved and what would settle
the other.
"""
from __future__ import annotations

import time
from fractions import Fraction

import numpy as np
from flint import fmpq

from bcast.kernel import Rejected, algebra
from bcast.kernel.evaluate import at_point, jets
from bcast.kernel.leaf_tests import excluded
from bcast.kernel.reals import Iv, NotCertain, precision
from bcast.kernel.rules_c1 import canonical
from bcast.kernel.reals import to_fmpq
from bcast.kernel.rules_global import sublevel_region, term_lower_bound
from bcast.kernel.rules_krawczyk import MAX_DIMENSION, hessian_positive_definite, krawczyk
from bcast.theory.conditions.propose_c1 import _parts, affine_candidate, quadratic_candidate
from bcast.theory.conditions.propose_growth import propose_unbounded_below

__all__ = ["propose_c3", "polish", "derivatives", "SECONDS"]

#: Seconds the proposer may spend (the kernel's own re-check is extra).
SECONDS = 40.0
_RADII = (1e-9, 1e-6, 1e-12)
_MAX_SUBLEVEL_LEAVES = 16
_MAX_TERM_LEAVES = 64
_MAX_BRANCH_LEAVES = 3000


def _q(value: float) -> fmpq:
    f = Fraction(repr(float(value)))
    return fmpq(f.numerator, f.denominator)


def _point_box(names, x):
    return {n: Iv.point(_q(v)) for n, v in zip(names, x)}


def derivatives(tree, names, x):
    """(J, gradient, Hessian) at the float point x, by float forward-mode jets of the written tree, or None."""
    from bcast.theory.conditions.float_jets import derivatives as float_derivatives

    return float_derivatives(tree, names, x)


def polish(tree, names, x, steps: int = 40):
    """Newton's method on nabla J = 0 from x (a float point), damped while J does not decrease; None if it fails."""
    x = np.asarray(x, float).copy()
    found = derivatives(tree, names, x)
    for _ in range(steps):
        if found is None:
            return None
        J, g, H = found
        if not (np.all(np.isfinite(g)) and np.all(np.isfinite(H)) and np.isfinite(J)):
            return None
        try:
            step = np.linalg.solve(H, g)
        except np.linalg.LinAlgError:
            return None
        if np.max(np.abs(step)) <= 1e-15 * max(1.0, float(np.max(np.abs(x)))):
            return x - step
        scale = 1.0
        for _ in range(40):  # backtrack: a full step far from the minimiser may overshoot
            trial = derivatives(tree, names, x - scale * step)
            if trial is not None and np.isfinite(trial[0]) and trial[0] <= J + 1e-12 * abs(J):
                break
            scale /= 2
        else:
            return None
        x, found = x - scale * step, trial
    return x


def _candidates(task, verdict) -> list:
    data = verdict.data or {}
    found = [(r.get("J", np.inf), r.get("point")) for r in data.get("minimisers") or []]
    found += [(J, point) for J, point in data.get("best_points") or []]
    found += [(data.get("J_at_x_star"), data.get(key)) for key in ("x_star", "x_star_approx") if data.get(key)]
    if not found:  # the search took an exact path without points: search now
        from bcast.theory.conditions.c3_search import best_points, minimise

        found = best_points(task, minimise(task, budget=5.0)[0])
    found = [(J if J is not None else np.inf, p) for J, p in found if p is not None]
    found.sort(key=lambda item: item[0])
    out = []
    for _, p in found:
        if not any(np.allclose(p, q, rtol=1e-6, atol=1e-9) for q in out):
            out.append(p)
    return out[:3]


def _krawczyk_data(names, x, H, radius):
    try:
        Y = np.linalg.inv(H)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(Y)):
        return None
    return {"centre": [repr(float(v)) for v in x], "radius": repr(float(radius)),
            "Y": [[repr(float(v)) for v in row] for row in Y]}


def _term_cover(ctx, sign, node, target, centre=None, box=None, depth=0, budget=None):
    """A bisection tree over the term's variables on whose leaves sign*T >= target, or None.

    An unbounded side is cut at ``centre``'s coordinate (the minimiser: where terms attain their
    lower bounds), a half-line beyond its end, a bounded side at its middle.
    """
    _, names = canonical(node, ctx.order)
    box = box or {n: Iv.whole() for n in names}
    budget = budget if budget is not None else [_MAX_TERM_LEAVES]
    try:
        with precision():
            value = jets(node, box, 0).value
        end = value.lo if sign > 0 else (-value).lo
        if not isinstance(end, float) and end >= target:
            budget[0] -= 1
            return None if budget[0] >= 0 else False
    except NotCertain:
        pass
    if depth >= 6 or budget[0] <= 0:
        return False
    k, name = max(enumerate(names), key=lambda item: _width(box[item[1]]))
    mid = _split(box[name], None if centre is None else centre.get(name))
    if mid is None:
        return False
    point = Iv.point(mid)
    parts = []
    for half in (Iv(box[name].lo, point.hi), Iv(point.lo, box[name].hi)):
        tree = _term_cover(ctx, sign, node, target, centre, {**box, name: half}, depth + 1, budget)
        if tree is False:
            return False
        parts.append(tree)
    return [k, str(Fraction(int(mid.p), int(mid.q))), *parts]


def _profile_cover(ctx, sign, node, target):
    """An affine or quadratic profile of the term whose sweep bounds sign*T below by ``target``, or False."""
    names = canonical(node, ctx.order)[1]
    ring, parts = _parts(node, names)
    for candidate in (affine_candidate, quadratic_candidate):
        data = candidate(parts, names, ring) if parts else None
        if data is None:
            continue
        try:
            with precision():
                if term_lower_bound(ctx, sign, node, data) >= target:
                    return data
        except (Rejected, NotCertain, ArithmeticError, ValueError):
            continue
    return False


def _width(iv):
    if not iv.bounded:
        return float("inf")
    return float(iv.hi.mid()) - float(iv.lo.mid())


def _split(iv, centre=None):
    """Where to cut an interval: at ``centre`` (or 0) in R, beyond the finite end of a half-line, else the middle."""
    lo = None if isinstance(iv.lo, float) else float(iv.lo.mid())
    hi = None if isinstance(iv.hi, float) else float(iv.hi.mid())
    if lo is None and hi is None:
        return centre if centre is not None else fmpq(0)
    if hi is None:
        return _q(lo + max(1.0, abs(lo)))
    if lo is None:
        return _q(hi - max(1.0, abs(hi)))
    mid = (lo + hi) / 2
    return _q(mid) if lo < mid < hi else None


def _covers(ctx, pairs, targets, centre=None):
    out = []
    for (sign, node), target in zip(pairs, targets):
        if not node.variables():
            out.append(None)
            continue
        tree = _term_cover(ctx, sign, node, target, centre)
        if tree is False:
            tree = _profile_cover(ctx, sign, node, target)
        if tree is False:
            return None
        out.append(tree)
    return out


def _short_points(x, radius):
    """Short rationals within the box around x (z for the nonnegative rule), shortest first."""
    seen = set()
    for limit in (1, 12, 100, 1000, 10**4, 10**6):
        z = tuple(Fraction(float(v)).limit_denominator(limit) for v in x)
        if z not in seen and all(abs(float(a) - v) <= radius for a, v in zip(z, x)):
            seen.add(z)
            yield [str(a) for a in z]
    yield [repr(float(v)) for v in x]


def _plain_lows(ctx, pairs):
    """Each term's lower bound over R^{nN} without a cover (exact arb), or None where there is none."""
    out = []
    for sign, node in pairs:
        try:
            with precision():
                out.append(term_lower_bound(ctx, sign, node, None))
        except (Rejected, NotCertain, ArithmeticError, ValueError):
            out.append(None)
    return out


def _nonnegative(s, base, x, radius):
    """``c3.global-nonnegative``: J(z) at a short z reaches the sum of the terms' lower bounds.

    A term without a finite plain lower bound is given the target 0 and a cover (split at z) or a
    profile that shows it.
    """
    ctx = s.ctx
    pairs = algebra.terms(ctx.tree.root)
    plain = _plain_lows(ctx, pairs)
    floor = Iv.point(fmpq(0))
    for low in plain:
        floor = floor + (Iv(low, low) if low is not None else Iv.point(fmpq(0)))
    for z in _short_points(x, radius):
        try:
            point = ctx.point(z, "z")
            with precision():
                value = at_point(ctx.tree.root, point)
        except (ArithmeticError, ValueError, Rejected):
            continue
        if not Iv.point(value).hi <= floor.lo:
            continue
        missing = [(pair, fmpq(0)) for pair, low in zip(pairs, plain) if low is None]
        found = _covers(ctx, [p for p, _ in missing], [t for _, t in missing], point)
        if found is None:
            continue
        trees = iter(found)
        covers = [next(trees) if low is None else None for low in plain]
        if s.prove("c3.global-nonnegative", {**base, "z": z, "covers": covers}, aim=("minimiser_global",)):
            return True
    z_pi = _half_pi_point(x, radius)
    if z_pi is not None and all(low is not None for low in plain):
        if s.prove("c3.global-nonnegative", {**base, "z_pi": z_pi}, aim=("minimiser_global",)):
            return True
    return False


def _half_pi_point(x, radius):
    """z in Q + Q pi near x: each coordinate a short rational or a multiple of pi/2 within the box (a
    periodic task's minimiser, where no rational z reaches the lower bound), or None."""
    out, any_pi = [], False
    for v in x:
        s = round(2 * float(v) / np.pi) / 2
        if s != 0 and abs(float(v) - s * np.pi) <= radius / 2:
            out.append(["0", str(Fraction(s))])
            any_pi = True
            continue
        r = Fraction(float(v)).limit_denominator(1000)
        if abs(float(r) - float(v)) > radius / 2:
            return None
        out.append([str(r), "0"])
    return out if any_pi else None


def _convex(s, base) -> bool:
    """``c3.global-convex`` with each term as a quadratic polynomial or a profile, when every term is one."""
    ctx = s.ctx
    methods = []
    for sign, node in algebra.terms(ctx.tree.root):
        if not node.variables():
            methods.append({"method": "polynomial"})
            continue
        local = sorted(node.variables(), key=ctx.order.__getitem__)
        try:
            if algebra.polynomial(node, algebra.context(local)).total_degree() <= 2:
                methods.append({"method": "polynomial"})
                continue
        except algebra.NotPolynomial:
            pass
        if sign < 0:
            return False
        names = canonical(node, ctx.order)[1]
        ring, parts = _parts(node, names)
        data = None
        for candidate in (affine_candidate, quadratic_candidate):
            data = candidate(parts, names, ring) if parts else None
            if data is not None:
                break
        if data is None:
            return False
        methods.append(data)
    return bool(s.prove("c3.global-convex", {**base, "methods": methods}, aim=("minimiser_global",)))


def _sublevel_box(ctx, level, others_low):
    """The float box B the kernel will derive (to plan the cover), or None."""
    names = ctx.names
    m = len(names)
    index = ctx.order
    A, l, k = np.zeros((m, m)), np.zeros(m), 0.0
    for sign, node in algebra.terms(ctx.tree.root):
        local = sorted(node.variables(), key=index.__getitem__)
        if not local:
            continue
        try:
            poly = algebra.polynomial(node, algebra.context(local))
        except algebra.NotPolynomial:
            continue
        if poly.total_degree() > 2:
            continue
        for monomial, c in poly.to_dict().items():
            c = sign * float(Fraction(int(c.p), int(c.q)))
            powers = [(index[local[v]], e) for v, e in enumerate(monomial) if e]
            if not powers:
                k += c
            elif len(powers) == 1 and powers[0][1] == 1:
                l[powers[0][0]] += c
            elif len(powers) == 1:
                A[powers[0][0], powers[0][0]] += c
            else:
                (i, _), (j, _) = powers
                A[i, j] += c / 2
                A[j, i] += c / 2
    try:
        inverse = np.linalg.inv(A)
    except np.linalg.LinAlgError:
        return None
    x_q = -inverse @ l / 2
    spread = level - others_low - (k + l @ x_q / 2)
    if not spread >= 0:
        return None
    half = np.sqrt(spread * np.clip(np.diag(inverse), 0, None)) * (1 + 1e-9) + 1e-12
    return x_q - half, x_q + half


def _sublevel(s, base, x, deadline):
    ctx = s.ctx
    pairs = algebra.terms(ctx.tree.root)
    others = []
    for sign, node in pairs:
        local = sorted(node.variables(), key=ctx.order.__getitem__)
        try:
            quadratic = bool(local) and algebra.polynomial(node, algebra.context(local)).total_degree() <= 2
        except algebra.NotPolynomial:
            quadratic = False
        if not quadratic:
            others.append((sign, node))
    lows = []
    for sign, node in others:
        try:
            with precision():
                lows.append(float(term_lower_bound(ctx, sign, node, None)))
        except (Rejected, NotCertain, ArithmeticError, ValueError):
            return False
    found = derivatives(ctx.tree, ctx.names, x)
    if found is None or not np.isfinite(found[0]):
        return False
    level = found[0] + 1e-9 * max(1.0, abs(found[0]))
    box = _sublevel_box(ctx, level, sum(lows))
    if box is None:
        return False
    data = {**base, "level": repr(level), "covers": [None] * len(others)}
    cover = _pd_cover(ctx, box, deadline)
    if cover is not False and s.prove("c3.global-sublevel", {**data, "cover": cover}, aim=("minimiser_global",)):
        return True
    if len(ctx.names) > 6:
        return False
    scale = max(1.0, float(np.max(np.abs(x))))
    for radius in (1e-3, 1e-2, 1e-4):  # a wider box: the leaves beside it then have J > level
        wide = _krawczyk_data(ctx.names, x, found[2], radius * scale)
        if wide is None:
            continue
        mark = (len(s.proofs), len(s.conclusions))
        if s.prove("c3.krawczyk", wide, aim=("asymptotically_stable",)):
            if _branch_bound(s, {**data, **wide}, deadline):
                _drop_small_box(s, data)
                return True
            del s.proofs[mark[0]:], s.conclusions[mark[1]:]  # the wide box alone decides nothing new
            return False
    return False


def _drop_small_box(s, data) -> None:
    """Drop the first (small) box's proof once a wider box carries both parts: one x* in the certificate."""
    for index, proof in enumerate(s.proofs):
        if proof["rule"] == "c3.krawczyk" and proof["data"].get("radius") == data.get("radius"):
            count = len(proof["proves"])
            start = sum(len(p["proves"]) for p in s.proofs[:index])
            del s.proofs[index]
            del s.conclusions[start:start + count]
            return


def _branch_bound(s, data, deadline) -> bool:
    """``c3.global-branch-bound`` over the kernel's own sublevel box (up to 6 coordinates)."""
    ctx = s.ctx
    try:
        with precision():
            X, _ = krawczyk(ctx, data)
            B = sublevel_region(ctx, data, X)
    except (Rejected, NotCertain, ArithmeticError, ValueError):
        return False
    level = fmpq(*Fraction(data["level"]).as_integer_ratio())
    with precision():  # the cut points are the kernel's exact 128-bit ends
        tree = _bb_tree(ctx, B, X, level, deadline, 0, [_MAX_BRANCH_LEAVES])
    if tree is False:
        return False
    return bool(s.prove("c3.global-branch-bound", {**data, "tree": tree}, aim=("minimiser_global",)))


def _bb_excluded(ctx, box, X, level) -> bool:
    if all(X[n].contains(box[n]) for n in ctx.names):
        return True
    try:
        with precision():
            return excluded(ctx.tree.root, box, Iv.point(level))
    except (NotCertain, ArithmeticError, ValueError):
        return False


def _bb_tree(ctx, box, X, level, deadline, depth, budget):
    """A bisection tree of ``box`` whose leaves the branch-and-bound rule accepts, or False."""
    if _bb_excluded(ctx, box, X, level):
        budget[0] -= 1
        return None if budget[0] >= 0 else False
    if depth >= 40 or budget[0] <= 0 or time.monotonic() > deadline:
        return False
    names = ctx.names
    cut = None
    for k, n in enumerate(names):  # first cut the faces of X out, so that X is a leaf
        for face in (X[n].lo, X[n].hi):
            if box[n].lo < face < box[n].hi:
                cut = (k, to_fmpq(face))
                break
        if cut:
            break
    if cut is None:
        k = max(range(len(names)), key=lambda j: _width(box[names[j]]))
        cut = (k, (to_fmpq(box[names[k]].lo) + to_fmpq(box[names[k]].hi)) / 2)
    k, mid = cut
    name = names[k]
    point = Iv.point(mid)
    parts = []
    for half in (Iv(box[name].lo, point.hi), Iv(point.lo, box[name].hi)):
        tree = _bb_tree(ctx, {**box, name: half}, X, level, deadline, depth + 1, budget)
        if tree is False:
            return False
        parts.append(tree)
    return [k, str(Fraction(int(mid.p), int(mid.q))), *parts]


def _pd(ctx, lower, upper) -> bool:
    box = {n: Iv.of(_q(a), _q(b)) for n, a, b in zip(ctx.names, lower, upper)}
    try:
        with precision():
            hessian_positive_definite(ctx, box)
    except (Rejected, NotCertain, ArithmeticError, ValueError):
        return False
    return True


def _pd_cover(ctx, box, deadline, depth=0, budget=None):
    """A bisection tree of the float box on whose leaves the interval Hessian is PD, or False."""
    budget = budget if budget is not None else [_MAX_SUBLEVEL_LEAVES]
    lower, upper = box
    if time.monotonic() > deadline or budget[0] <= 0:
        return False
    if _pd(ctx, lower, upper):
        budget[0] -= 1
        return None
    if depth >= 4:
        return False
    k = int(np.argmax(upper - lower))
    mid = _q((lower[k] + upper[k]) / 2)
    left_upper, right_lower = upper.copy(), lower.copy()
    left_upper[k] = right_lower[k] = float(mid)
    left = _pd_cover(ctx, (lower, left_upper), deadline, depth + 1, budget)
    if left is False:
        return False
    right = _pd_cover(ctx, (right_lower, upper), deadline, depth + 1, budget)
    if right is False:
        return False
    return [k, repr(float(mid)), left, right]


def propose_c3(s, task, verdict) -> None:
    """Propose a Krawczyk box and a global sub-check (see the module docstring)."""
    ctx = s.ctx
    names = ctx.names
    if len(names) > MAX_DIMENSION:
        return
    deadline = time.monotonic() + SECONDS
    if propose_unbounded_below(s, task, _falling(verdict)) or _no_minimiser(s, task, verdict):
        return
    for start in _candidates(task, verdict):
        if time.monotonic() > deadline:
            return
        x = polish(ctx.tree, names, start)
        if x is None:
            continue
        found = derivatives(ctx.tree, names, x)
        if found is None:
            continue
        scale = max(1.0, float(np.max(np.abs(x))))
        for radius in _RADII:
            base = _krawczyk_data(names, x, found[2], radius * scale)
            if base is not None and s.prove("c3.krawczyk", base, aim=("asymptotically_stable",)):
                break
        else:
            continue
        if _nonnegative(s, base, x, radius * scale):
            return
        if _convex(s, base) or _sublevel(s, base, x, deadline):
            return
        return


def _falling(verdict) -> bool:
    """The search's least J is far below 0 and far out (a hint that J is unbounded below; floats only propose)."""
    data = verdict.data or {}
    found = [(r.get("J"), r.get("x")) for r in data.get("minimisers") or []] + list(data.get("best_points") or [])
    return any(J is not None and np.isfinite(J) and J < -1e3 for J, _ in found)


def _rays(task, m):
    """Directions along which a positive J may tend to 0: all coordinates, single ones, robots spreading apart."""
    yield ["1"] * m
    yield ["-1"] * m
    for k in range(min(m, 4)):
        for sign in ("1", "-1"):
            yield [sign if j == k else "0" for j in range(m)]
    spread = [str(i + 1) if d == 0 else "0" for i in range(task.N) for d in range(task.n)]
    yield spread
    yield [("-" + v) if v != "0" else v for v in spread]


def _no_minimiser(s, task, verdict) -> bool:
    """``c3.no-minimiser`` when the least J the search found is ~0 (a positive J whose infimum may be 0)."""
    data = verdict.data or {}
    values = [r.get("J") for r in data.get("minimisers") or []] + [J for J, _ in data.get("best_points") or []]
    values = [v for v in values if v is not None and np.isfinite(v)]
    if values and min(values) > 1e-6:
        return False
    m = len(s.ctx.names)
    return any(s.prove("c3.no-minimiser", {"point": ["0"] * m, "direction": v}, aim=("minimiser_global",))
               for v in _rays(task, m))
