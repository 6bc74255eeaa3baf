"""C3 proposals for a J of one variable (or a part of J in one variable): the kernel's line rules.

A searcher (:data:`.certify_c3.C3_PROPOSERS`); nothing is decided here.  In order:
``c3.polynomial-line`` and ``c3.periodic-composition`` need no data; ``c3.line`` needs cuts,
found by bisection: tails from s = +-1, +-2, +-4, ... until the kernel's tail envelopes show J'
of one sign there, and the core cut into pieces that the kernel's own piece test
(:func:`bcast.kernel.rules_c3_line._piece`) accepts, each piece halved where it does not (off
the midpoint, so that no cut falls on a symmetric critical point); for a J that is 2 pi-periodic
in the tree, one period instead of tails.
"""
from __future__ import annotations

import time

from flint import arb, fmpq

from bcast.kernel import Rejected
from bcast.kernel.reals import Iv, NotCertain, precision
from bcast.kernel.rules_c3_line import Tail, _piece, periodic

__all__ = ["propose_line", "line_cuts", "SECONDS"]

#: Seconds the cover search may spend; pieces it may make; tail starts tried.
SECONDS = 10.0
MAX_PIECES = 2000
TAILS = tuple(fmpq(2**k) for k in range(11))
#: The cover of [-T, T] is of [-T, T + 1/8]: its dyadic cuts never fall on 0 (nor on +-1, where wells sit).
_OFF_CENTRE = fmpq(1, 8)


def _accepted(root, name, lo, hi) -> bool:
    try:
        with precision():
            _piece(root, name, lo, hi)
        return True
    except (Rejected, NotCertain, ArithmeticError, ValueError):
        return False


def _dyadic_below(end) -> fmpq:
    """A dyadic rational with 20 bits below an arb end (the top of a period)."""
    return fmpq(int((end * 2**20).floor().unique_fmpz()) - 1, 2**20)


def _cover(root, name, lo, hi, deadline):
    """Cuts lo = c_0 < ... < c_K = hi whose pieces the kernel accepts (hi may be an Iv), or None.

    Pieces are halved at their dyadic midpoints; the cover starts off-centre (see :func:`line_cuts`)."""
    cuts, stack = [lo], [(lo, hi, 0)]
    while stack:
        a, b, depth = stack.pop()
        if time.monotonic() > deadline or len(cuts) > MAX_PIECES:
            return None
        if _accepted(root, name, a, b):
            cuts.append(b)
            continue
        if depth >= 40:
            return None
        mid = (a + (b if not isinstance(b, Iv) else _dyadic_below(b.lo))) / 2
        stack.append((mid, b, depth + 1))
        stack.append((a, mid, depth + 1))
    return cuts


def _tail_start(root, name, sign):
    """The least tail start where J' increases outwards strictly, or J -> -oo; else the least that the
    envelopes read at all (the kernel may still exclude the tail by J's values), else 4."""
    first = None
    for T in TAILS:
        try:
            with precision():
                tail = Tail(root, name, T, sign)
        except (Rejected, NotCertain, ArithmeticError, ValueError):
            continue
        if (tail.strict and tail.slope * sign > 0) or tail.down:
            return T
        first = first if first is not None else T
    return first if first is not None else TAILS[2]


def line_cuts(root, name, deadline):
    """``{"cuts": [...]}`` or ``{"cuts": [...], "period": True}`` for ``c3.line``, or None."""
    if periodic(root, name):
        start = -_OFF_CENTRE
        with precision():
            top = Iv.point(arb(start) + 2 * arb.pi())
        cuts = _cover(root, name, start, top, deadline)
        if cuts is None:
            return None
        return {"cuts": [str(c) for c in cuts[:-1]], "period": True}
    left, right = _tail_start(root, name, -1), _tail_start(root, name, 1)
    if left is None or right is None:
        return None
    cuts = _cover(root, name, -left, right + _OFF_CENTRE, deadline)
    return None if cuts is None else {"cuts": [str(c) for c in cuts]}


def propose_line(s, task, verdict) -> None:
    """The line rules for a J of one variable (see the module docstring)."""
    ctx = s.ctx
    if len(ctx.names) != 1 or s.base["task"].get("box") is not None:
        return
    for name in ("c3.polynomial-line", "c3.periodic-composition"):
        if s.prove(name, {}, aim=("asymptotically_stable", "minimiser_global")) and s.verdict is not None:
            return
    data = line_cuts(ctx.tree.root, ctx.names[0], time.monotonic() + SECONDS)
    if data is not None:
        s.prove("c3.line", data, aim=("asymptotically_stable", "minimiser_global"))
