"""What both whole-expression backends and the templates share: float-safe numbers, lambdify, batches."""
from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import sympy


Array = np.ndarray


_INT64_SAFE = 2**53  # larger integer literals would reach numpy ufuncs as Python ints (object loops)
_FLOAT_MAX = 2**1023  # a rational printed as p/q beyond this raises OverflowError when the code runs


def _float_safe(expr):
    """``expr`` with integer literals beyond 2**53 as Floats (``log(64000000000000000002)`` would
    otherwise be printed as a Python int that numpy's ufuncs cannot take), and rationals beyond the
    float range as Floats too (printed ``p/q``, they would raise OverflowError; as a Float they are
    inf, which the engines treat as data)."""
    if isinstance(expr, (list, tuple)):
        return type(expr)(_float_safe(e) for e in expr)
    if not isinstance(expr, sympy.Basic):
        return expr
    big = {i: sympy.Float(i, 30) for i in expr.atoms(sympy.Integer) if abs(i) > _INT64_SAFE}
    big.update({r: sympy.Float(r, 30) for r in expr.atoms(sympy.Rational)
                if not r.is_Integer and abs(r.p) > _FLOAT_MAX * r.q})
    return expr.xreplace(big) if big else expr


def _lambdify(symbols: Sequence[sympy.Symbol], exprs) -> Callable:
    return sympy.lambdify(tuple(symbols), _float_safe(exprs), modules="numpy", cse=True)


def _columns(X: Array, count: int) -> tuple[tuple[Array, ...], tuple[int, ...]]:
    X = np.asarray(X, dtype=float)
    if X.ndim == 0 or X.shape[-1] != count:
        raise ValueError(f"expected an array of shape (..., {count}), got shape {X.shape}")
    return tuple(X[..., k] for k in range(count)), X.shape[:-1]


def _vector_from(function: Callable, count: int, n_symbols: int) -> Callable[[Array], Array]:
    """Wrap a lambdified list-valued function as ``f(X) -> (..., count)``."""

    def evaluate(X: Array) -> Array:
        columns, batch = _columns(X, n_symbols)
        out = np.empty(batch + (count,), dtype=float)
        with np.errstate(all="ignore"):
            for k, value in enumerate(function(*columns)):
                out[..., k] = value
        return out

    return evaluate
