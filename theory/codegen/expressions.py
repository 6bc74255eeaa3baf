"""Whole expressions to code, by the backends of :data:`BACKENDS` (numpy: lambdify; numba: the same cse
printed as a scalar function), and :func:`bit_identical`: where the two give the same bits."""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
import sympy

from bcast.registry import Registry
from bcast.theory.codegen.common import Array, _columns, _float_safe, _lambdify, _vector_from

def compile_expression(expr: sympy.Expr, symbols: Sequence[sympy.Symbol], backend: str = "numpy") -> Callable[[Array], Array]:
    """``f(X) -> (...)``: ``expr`` evaluated at each row ``X[..., :]`` (symbol order fixed), by ``backend``."""
    return BACKENDS[backend].compile_expression(expr, symbols)


def compile_vector(exprs: Sequence[sympy.Expr], symbols: Sequence[sympy.Symbol], backend: str = "numpy") -> Callable[[Array], Array]:
    """``f(X) -> (..., len(exprs))``; one cse over all entries, so shared subexpressions are computed once."""
    return BACKENDS[backend].compile_vector(exprs, symbols)


def _numpy_expression(expr: sympy.Expr, symbols: Sequence[sympy.Symbol]) -> Callable[[Array], Array]:
    symbols = tuple(symbols)
    function = _lambdify(symbols, expr)

    def evaluate(X: Array) -> Array:
        columns, batch = _columns(X, len(symbols))
        with np.errstate(all="ignore"):
            value = function(*columns)
            return np.broadcast_to(np.asarray(value, dtype=float), batch).copy()

    evaluate.expr = expr
    evaluate.symbols = symbols
    return evaluate


def _numpy_vector(exprs: Sequence[sympy.Expr], symbols: Sequence[sympy.Symbol]) -> Callable[[Array], Array]:
    symbols = tuple(symbols)
    exprs = list(exprs)
    evaluate = _vector_from(_lambdify(symbols, exprs), len(exprs), len(symbols))
    evaluate.exprs = exprs
    evaluate.symbols = symbols
    return evaluate


# ---------------------------------------------------------------- the numba backend


class _NumbaPrinter:
    """sympy's Python printer (``math`` functions), with floor as ``np.floor`` (a float, as numpy's)."""

    def __init__(self):
        from sympy.printing.pycode import PythonCodePrinter

        class Printer(PythonCodePrinter):
            def _print_floor(self, expr):
                return f"np.floor({self._print(expr.args[0])})"

        self.printer = Printer({"fully_qualified_modules": True, "inline": True, "allow_unknown_functions": False})

    def __call__(self, expr) -> str:
        return self.printer.doprint(expr)


def numba_source(exprs: Sequence[sympy.Expr], symbols: Sequence[sympy.Symbol], name: str = "f") -> str:
    """Source of ``def name(_state[, _out])``: the scalar function numba compiles.

    One expression: ``name(_state) -> value``; several: ``name(_state, _out)`` fills
    ``_out``.  ``_state`` is the flat state in symbol order, unpacked into the
    symbols' own names; the lines are ``sympy.cse(..., list=False)`` of the same
    (float-safe) expressions that lambdify gets, so the cse is the numpy backend's.
    """
    exprs = [e if isinstance(e, sympy.Basic) else sympy.Float(e) for e in exprs]
    for s in symbols:
        if not s.name.isidentifier() or s.name.startswith("_") or s.name in ("math", "np"):
            raise ValueError(f"symbol name {s.name!r} cannot be a variable of the generated code")
    printer = _NumbaPrinter()
    single = len(exprs) == 1
    lines, reduced = sympy.cse(_float_safe(exprs[0] if single else exprs), list=False)
    body = [f"def {name}(_state):" if single else f"def {name}(_state, _out):"]
    body += [f"    {s.name} = _state[{k}]" for k, s in enumerate(symbols)]
    body += [f"    {printer(w)} = {printer(value)}" for w, value in lines]
    if single:
        body.append(f"    return float({printer(reduced)})")
    else:
        body += [f"    _out[{k}] = {printer(value)}" for k, value in enumerate(reduced)]
    return "\n".join(body) + "\n"


def _numba_function(exprs, symbols):
    """(the njit scalar function, its source) of :func:`numba_source`."""
    import linecache
    import math

    import numba
    from numba import types

    source = numba_source(exprs, symbols)
    filename = f"<bcast.theory.codegen numba {abs(hash(source)):x}>"
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)  # for tracebacks
    namespace = {"math": math, "np": np}
    exec(compile(source, filename, "exec"), namespace)
    vector = types.float64[::1]
    signature = types.float64(vector) if len(exprs) == 1 else types.void(vector, vector)
    return numba.njit(signature, nogil=True, error_model="numpy")(namespace["f"]), source


_NUMBA_BATCH: list = []


def _numba_batch():
    """A njit loop applying a compiled scalar function to the rows of a batch (built once)."""
    if not _NUMBA_BATCH:
        import numba

        @numba.njit(nogil=True)
        def rows(function, X, out):
            for r in range(X.shape[0]):
                out[r] = function(X[r])

        @numba.njit(nogil=True)
        def vector_rows(function, X, out):
            for r in range(X.shape[0]):
                function(X[r], out[r])

        _NUMBA_BATCH.extend([rows, vector_rows])
    return _NUMBA_BATCH


def _numba_expression(expr: sympy.Expr, symbols: Sequence[sympy.Symbol]) -> Callable[[Array], Array]:
    symbols = tuple(symbols)
    scalar, source = _numba_function([expr], symbols)

    def evaluate(X: Array) -> Array:
        X = np.asarray(X, dtype=float)
        if X.ndim == 0 or X.shape[-1] != len(symbols):
            raise ValueError(f"expected an array of shape (..., {len(symbols)}), got shape {X.shape}")
        flat = np.ascontiguousarray(X.reshape(-1, len(symbols)))
        out = np.empty(flat.shape[0])
        _numba_batch()[0](scalar, flat, out)
        return out.reshape(X.shape[:-1])

    evaluate.expr, evaluate.symbols, evaluate.scalar, evaluate.source = expr, symbols, scalar, source
    return evaluate


def _numba_vector(exprs: Sequence[sympy.Expr], symbols: Sequence[sympy.Symbol]) -> Callable[[Array], Array]:
    symbols, exprs = tuple(symbols), list(exprs)
    if len(exprs) == 1:  # a one-entry vector: the scalar form, wrapped
        single = _numba_expression(exprs[0], symbols)

        def evaluate(X: Array) -> Array:
            return single(X)[..., None]

        evaluate.exprs, evaluate.symbols, evaluate.source = exprs, symbols, single.source
        return evaluate
    function, source = _numba_function(exprs, symbols)

    def evaluate(X: Array) -> Array:
        X = np.asarray(X, dtype=float)
        if X.ndim == 0 or X.shape[-1] != len(symbols):
            raise ValueError(f"expected an array of shape (..., {len(symbols)}), got shape {X.shape}")
        flat = np.ascontiguousarray(X.reshape(-1, len(symbols)))
        out = np.empty((flat.shape[0], len(exprs)))
        _numba_batch()[1](function, flat, out)
        return out.reshape(X.shape[:-1] + (len(exprs),))

    evaluate.exprs, evaluate.symbols, evaluate.scalar, evaluate.source = exprs, symbols, function, source
    return evaluate


class Backend(NamedTuple):
    """A codegen backend: ``compile_expression(expr, symbols)`` and ``compile_vector(exprs, symbols)``."""

    name: str
    help: str
    compile_expression: Callable
    compile_vector: Callable


#: The codegen backends, by name (same symbol order and cse in each).
BACKENDS = Registry("codegen backend", [
    Backend("numpy", "sympy.lambdify(modules='numpy', cse=True) over batches", _numpy_expression, _numpy_vector),
    Backend("numba", "the same cse printed as a scalar function and compiled by numba.njit",
            _numba_expression, _numba_vector),
])


#: sympy functions that both backends evaluate correctly rounded (or exactly): the same bits.
_EXACT_CALLS = (sympy.Abs, sympy.floor, sympy.Min, sympy.Max, sympy.sign)
#: Exponents numpy's power computes exactly as numba does (numpy: square, reciprocal, sqrt; numba:
#: x*x, 1/x, math.sqrt). Any other integer power is pow() in numpy and repeated products in numba.
_EXACT_EXPONENTS = (sympy.Integer(2), sympy.Integer(-1), sympy.Rational(1, 2), sympy.Rational(-1, 2))


def bit_identical(expr: sympy.Expr) -> bool:
    """Whether the ``numpy`` and ``numba`` backends evaluate ``expr`` to the same bits on batches.

    True only where every operation is correctly rounded in both: +, -, *, /, the exponents of
    :data:`_EXACT_EXPONENTS`, abs, floor, min, max, sign. numpy's SIMD exp, log, sin, ... and libm's
    differ by an ulp at times, and so does numpy's pow (``x**3``) from numba's products; anything
    else is False (one walk over the distinct subexpressions)."""
    seen, stack = set(), [sympy.sympify(expr)]
    while stack:
        node = stack.pop()
        if node in seen:
            continue
        seen.add(node)
        if node.is_Symbol or node.is_Number or node.is_NumberSymbol:
            continue
        if node.is_Pow:
            if node.exp not in _EXACT_EXPONENTS:
                return False
        elif not (node.is_Add or node.is_Mul or isinstance(node, _EXACT_CALLS)):
            return False
        stack.extend(node.args)
    return True
