"""What a leaf of a branch and bound may show: J above a level, or no critical point, by centred forms too.

Part of the trusted kernel (the leaf tests of :mod:`.rules_global`'s ``c3.global-branch-bound`` and
:mod:`.rules_c3_critical`).  On a box X with centre c, from the interval jets:

- the natural enclosures: J(X) (order 0), each dJ/dx_k over X (order 1);
- the mean value forms (J C^2 on an open set around X, which the order-2 jets prove): for x in X,
  J(x) = J(c) + grad J(xi) . (x - c) and dJ/dx_k(x) = dJ/dx_k(c) + sum_j H_kj(xi) (x_j - c_j), xi on
  the segment [c, x], which lies in X; so J(X) is in J(c) + grad J(X) . (X - c) and dJ/dx_k(X) in
  dJ/dx_k(c) + sum_j H_kj(X) (X_j - c_j).  On a small box these are much tighter than the natural ones.

:func:`excluded` is True when J > level on X or some dJ/dx_k excludes 0 on X.
"""
from __future__ import annotations

from flint import fmpq

from bcast.kernel.evaluate import jets
from bcast.kernel.reals import Iv, NotCertain, to_fmpq

__all__ = ["excluded"]

_ZERO = Iv.point(fmpq(0))


def _centre(box):
    if not all(iv.bounded for iv in box.values()):
        return None
    return {n: (to_fmpq(iv.lo) + to_fmpq(iv.hi)) / 2 for n, iv in box.items()}


def excluded(root, box, level: Iv) -> bool:
    """J > level on the box, or some dJ/dx_k excludes 0 there (natural enclosures, then the mean value
    forms); two jets: order 2 over the box, order 1 at its centre.  NotCertain where J is not enclosed."""
    jet = jets(root, box, 2)
    if jet.value.lo > level.hi or any(g.excludes_zero() for g in jet.grad.values()):
        return True
    c = _centre(box)
    if c is None:
        return False
    at = jets(root, {n: Iv.point(v) for n, v in c.items()}, 1)
    offset = {n: box[n] - Iv.point(c[n]) for n in box}
    value = at.value
    for n, g in jet.grad.items():
        value = value + g * offset[n]
    if value.lo > level.hi:
        return True
    for k, g in at.grad.items():
        total = g
        for j in box:
            h = jet.hess.get((k, j) if k <= j else (j, k))
            if h is not None:
                total = total + h * offset[j]
        if total.excludes_zero():
            return True
    return False
