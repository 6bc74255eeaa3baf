"""Plain-JSON conversion shared by every ``--json`` output and ``tables.json``.

numpy scalars and arrays become Python numbers and lists, so ``json.dumps``
never meets a numpy type.  Non-finite floats are not valid JSON; how they are
written is the caller's choice (one keyword, ``nonfinite``):

- ``"string"``: ``"nan"``, ``"inf"``, ``"-inf"`` (the value stays visible);
- ``"null"``: ``null`` for all of them;
- ``"nan-null"``: ``null`` for NaN, ``"inf"``/``"-inf"`` strings for overflow.
"""
from __future__ import annotations

import math

import numpy as np

NONFINITE_STYLES = ("string", "null", "nan-null")


def _nonfinite(value: float, style: str):
    if style == "null" or (style == "nan-null" and math.isnan(value)):
        return None
    return str(value)  # 'nan', 'inf', '-inf'


def to_jsonable(value, *, nonfinite: str = "string"):
    """``value`` as plain JSON types; see the module docstring for ``nonfinite``."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v, nonfinite=nonfinite) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v, nonfinite=nonfinite) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist(), nonfinite=nonfinite)
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else _nonfinite(v, nonfinite)
    if value is None or isinstance(value, str):
        return value
    return str(value)
