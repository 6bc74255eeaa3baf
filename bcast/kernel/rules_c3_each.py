"""C3 when J may have several global minimisers: every one of them shown nondegenerate.

Part of the trusted kernel.  ``c3.each-nondegenerate`` (``each_minimiser_stable`` holds): a point
z (rational coordinates, ``z``, or r + s pi, ``z_pi``: J(z) exact in Q[pi], :mod:`.pi_values`)
gives U >= J(z) >= min J.  Every leaf of a bisection ``tree`` of R^{nN} (leaves may be unbounded)
either has J > U on it (order-0 jets, which also show J defined there), so it holds no global
minimiser, or an interval Hessian that is positive definite on it (:func:`.rules_krawczyk.
hessian_positive_definite`; the jets prove J C^2 around the leaf).  A global minimiser is a
critical point; every one lies in a leaf of the second kind, so its Hessian is positive
definite: it is a strict local minimiser and an isolated critical point, an asymptotically
stable equilibrium of z' = -nabla J(z) (Lyapunov's indirect method).  That J attains its minimum
at all is another rule's business (e.g. ``c3.global-nonnegative``, whose x* it then completes).
"""
from __future__ import annotations

from flint import fmpq

from bcast.kernel import pi_values
from bcast.kernel.core import Conclusion, Rejected, rule
from bcast.kernel.evaluate import at_point, jets
from bcast.kernel.reals import Iv, NotCertain
from bcast.kernel.rules_c1 import _leaves
from bcast.kernel.rules_krawczyk import hessian_positive_definite

__all__ = ["upper_level", "MAX_LEAVES"]

#: Leaves of one cover.
MAX_LEAVES = 4096


def upper_level(ctx, data):
    """U >= J(z) for the certificate's z (rational) or z_pi (r + s pi), an exact arb."""
    if "z_pi" in data:
        pairs = data["z_pi"]
        if not (isinstance(pairs, list) and len(pairs) == len(ctx.names)):
            raise Rejected("z_pi must have one pair [r, s] per variable")
        z = dict(zip(ctx.names, (pi_values.coordinate(pair) for pair in pairs)))
        try:
            return Iv.point(pi_values.ball(pi_values.value_at(ctx.tree.root, z), 256)).hi
        except NotCertain as doubt:
            raise Rejected(f"J(z) is not exact in Q[pi]: {doubt}") from None
    z = ctx.point(data.get("z"), "z")
    return Iv.point(at_point(ctx.tree.root, z)).hi


@rule("c3.each-nondegenerate", "C3", "every leaf of a cover of R^nN has J > J(z) or a positive definite Hessian")
def c3_each_nondegenerate(data, ctx):
    if ctx.task.get("box") is not None:
        raise Rejected("C3 is decided on R^{nN}")
    level = upper_level(ctx, data)
    names = list(ctx.names)
    whole = {n: Iv.whole() for n in names}
    positive = 0
    for leaf in _leaves(data.get("tree"), whole, names, ctx, MAX_LEAVES):
        try:
            if jets(ctx.tree.root, leaf, 0).value.lo > level:
                continue
        except NotCertain as doubt:
            raise Rejected(f"J is not enclosed on a leaf: {doubt}") from None
        hessian_positive_definite(ctx, leaf)
        positive += 1
    if not positive:
        raise Rejected("no leaf holds a point where J <= J(z)")
    return [Conclusion("each_minimiser_stable", "holds",
                       {"where": "(each has a positive definite Hessian: every point of R^nN where J <= J(z) does)"})]
