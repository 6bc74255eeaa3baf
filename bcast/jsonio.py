"""Plain-JSON conversion shared by every ``--json`` output and ``tables.json`` (foundation layer).

numpy scalars and arrays become Python numbers and lists, tuples become lists,
so ``json.dumps(..., allow_nan=False)`` never meets a numpy type.

The one policy for non-finite numbers: NaN, +inf and -inf become ``null``
(JSON has no such numbers).  Where an infinity *is* the result (a divergent
series, an infinite moment), the producer writes it as the string ``"oo"``
itself, so the meaning never depends on a float.  "Never" (a run that did not
converge or did not diverge) is :data:`NEVER` = -1, the same in Python arrays
and in JSON.
"""
from __future__ import annotations

import math

import numpy as np

#: The step recorded for "never" (not converged, not diverged), in Python and in JSON.
NEVER = -1

__all__ = ["NEVER", "to_jsonable"]


def to_jsonable(value):
    """``value`` as plain JSON types: dicts (str keys), lists, str, int, float, bool, None."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    if value is None or isinstance(value, str):
        return value
    return str(value)
