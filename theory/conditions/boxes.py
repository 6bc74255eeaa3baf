"""C1's domain: R^{nN} (``box=None``) or a box ``[lower, upper]`` given by the user."""
from __future__ import annotations

import numpy as np

from bcast.errors import InputError
from bcast.theory.conditions.common import fmt

__all__ = ["normalise_box", "in_box", "domain_text"]


def normalise_box(box, m: int):
    """``None`` or ``(lower, upper)`` float arrays of length ``m``.

    ``box`` is ``"LO,HI"``, a pair of scalars (the same interval for every
    coordinate) or a pair ``(lower, upper)`` of length-``m`` sequences
    (robot-major).  Bad boxes raise InputError.
    """
    if box is None:
        return None
    if isinstance(box, str):
        parts = box.split(",")
        if len(parts) != 2:
            raise InputError(f"box must be LO,HI, got {box!r}")
        box = parts
    try:
        lower, upper = box
        lower = np.array(lower, dtype=float)
        upper = np.array(upper, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"box must be LO,HI or a pair (lower, upper), got {box!r}") from None
    lower = np.broadcast_to(lower, (m,)).copy() if lower.ndim == 0 else lower
    upper = np.broadcast_to(upper, (m,)).copy() if upper.ndim == 0 else upper
    if lower.shape != (m,) or upper.shape != (m,):
        raise InputError(f"box bounds must be scalars or have length N*n = {m}")
    if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
        raise InputError("box bounds must be finite numbers")
    if np.any(lower >= upper):
        raise InputError("box needs LO < HI in every coordinate")
    return lower, upper


def in_box(point, box) -> bool:
    """Whether ``point`` lies in ``box`` (always, for ``box=None``: R^{nN})."""
    return box is None or bool(np.all(point >= box[0]) and np.all(point <= box[1]))


def domain_text(box) -> str:
    """The domain in a detail text: ``R^{nN}``, ``the box [LO, HI]^m`` or ``the given box``."""
    if box is None:
        return "R^{nN}"
    lo, hi = box
    if np.all(lo == lo[0]) and np.all(hi == hi[0]):
        return f"the box [{fmt(lo[0])}, {fmt(hi[0])}]^{lo.size}"
    return "the given box"
