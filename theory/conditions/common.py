"""Small helpers shared by the condition modules: the fixed search seed and number formatting."""
from __future__ import annotations

import numpy as np

__all__ = ["SEED", "fmt", "floats", "point_text", "is_polynomial"]

#: Fixed seed of every sampled search in C1 and C3, so each verdict is reproducible.
SEED = 20240501


def floats(values) -> list:
    """``values`` as a flat list of Python floats (JSON-friendly witness coordinates)."""
    return [float(v) for v in np.ravel(values)]


def fmt(value: float) -> str:
    """Six significant digits: every number in a detail text."""
    return f"{value:.6g}"


def point_text(task, point) -> str:
    """A flat state as 'x_1=(..), x_2=(..)' (robot-major)."""
    x = np.asarray(point, dtype=float).reshape(task.N, task.n)
    return ", ".join(f"x_{i + 1}=(" + ", ".join(fmt(v) for v in row) + ")" for i, row in enumerate(x))


def is_polynomial(expr, symbols) -> bool:
    """Whether ``expr`` is a polynomial in ``symbols`` (the exact paths of C1 and C3)."""
    return bool(expr.is_polynomial(*symbols))
