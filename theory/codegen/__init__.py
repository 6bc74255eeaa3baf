"""The only place sympy becomes numerical code.

Every compiled function takes a batch ``X`` with ``X.shape == (..., len(symbols))``
(the symbols in their fixed, robot-major order).  Backends, registered by name in
:data:`BACKENDS` (``backend=`` of :func:`compile_expression` and :func:`compile_vector`):

- ``numpy`` (default): ``sympy.lambdify(symbols, exprs, modules="numpy", cse=True)``.
  Constant entries (which lambdify returns as Python scalars) are broadcast to the
  batch shape, and evaluation runs under ``np.errstate(all="ignore")``: overflow
  gives inf/nan as data, never a RuntimeWarning.
- ``numba``: the same ``sympy.cse`` of the same expressions, printed as a scalar
  Python function of one flat state vector ``x`` (``x_<i>_<d> = x[k]`` in the fixed
  symbol order, then one line per cse subexpression, :func:`numba_source`) and
  compiled by ``numba.njit`` with ``error_model="numpy"`` (division by zero gives
  inf/nan, as numpy).  The compiled scalar function is the evaluator's ``scalar``
  attribute: the simulation kernels call it (:mod:`bcast.sim.compiled`).  numba is
  imported only when this backend is used.

Both backends are tested against the same hand-derived values and ``expr.subs``.

Derivatives (:func:`compile_task`) are not built by ``sympy.diff`` on the whole
expression, whose product rule blows up on eq. (6)'s products of 15 distances.
Instead the expression becomes a straight-line program, one short line per
subexpression (:func:`program_of`), and the chain rule runs line by line
(:func:`differentiate_program`, forward mode, applied twice for the Hessian).  The
program's lines are handed to lambdify as its cse block, so the symbol order stays
fixed and every line is computed once.  :func:`gradient_exprs` and
:func:`hessian_matrix` give the plain sympy derivatives for symbolic use and tests.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
import sympy

from bcast.registry import Registry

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


def gradient_exprs(expr: sympy.Expr, symbols: Sequence[sympy.Symbol]) -> list[sympy.Expr]:
    """The partial derivatives of ``expr`` in symbol order, as plain sympy expressions."""
    return [sympy.diff(expr, s) for s in symbols]


def sparse_hessian(gradient: Sequence[sympy.Expr], symbols: Sequence[sympy.Symbol]) -> dict:
    """``{(r, c): d^2J/dx_r dx_c}`` for r <= c, nonzero entries only, from an already computed gradient.

    Each gradient entry is differentiated only by the symbols it contains (cheap for sums of
    few-variable terms).
    """
    index = {s: k for k, s in enumerate(symbols)}
    entries = {}
    for r, first in enumerate(gradient):
        for t in sorted(first.free_symbols, key=lambda s: index.get(s, -1)):
            c = index.get(t)
            if c is not None and c >= r:
                second = sympy.diff(first, t)
                if second != 0:
                    entries[(r, c)] = second
    return entries


def hessian_matrix(gradient: Sequence[sympy.Expr], symbols: Sequence[sympy.Symbol]) -> sympy.Matrix:
    """The dense symmetric Hessian from an already computed gradient (see :func:`sparse_hessian`)."""
    m = len(symbols)
    H = sympy.zeros(m, m)
    for (r, c), entry in sparse_hessian(gradient, symbols).items():
        H[r, c] = H[c, r] = entry
    return H


class Program(NamedTuple):
    """A straight-line program: ``assignments`` ``(w, value)`` in order, then ``outputs``.

    Each value and output is a sympy expression over the input symbols and earlier ``w``.
    This is the form ``sympy.cse`` produces and ``lambdify(cse=...)`` prints.
    """

    assignments: tuple[tuple[sympy.Symbol, sympy.Expr], ...]
    outputs: tuple[sympy.Expr, ...]


def program_of(exprs: Sequence[sympy.Expr]) -> Program:
    """``exprs`` as a program with one line per compound subexpression (shared ones once).

    Every node whose arguments are not all atoms gets its own line, so each line is
    small and :func:`differentiate_program` differentiates it cheaply.
    """
    names = sympy.numbered_symbols("w", cls=sympy.Dummy, real=True)
    memo: dict[sympy.Expr, sympy.Expr] = {}
    lines: list[tuple[sympy.Symbol, sympy.Expr]] = []

    def line(value: sympy.Expr) -> sympy.Expr:
        if value.is_Atom:
            return value
        name = next(names)
        lines.append((name, value))
        return name

    def visit(node: sympy.Expr) -> sympy.Expr:
        if node.is_Atom:
            return node
        if node in memo:
            return memo[node]
        args = [visit(a) for a in node.args]
        if node.is_Mul and len(args) > 2:
            # A long product as a chain of two-factor lines: its derivative lines stay short.
            product = args[0]
            for factor in args[1:-1]:
                product = line(sympy.Mul(product, factor))
            args = [product, args[-1]]
        rebuilt = node.func(*args) if any(a is not b for a, b in zip(args, node.args)) else node
        if rebuilt.is_Atom:
            memo[node] = rebuilt
            return rebuilt
        memo[node] = line(rebuilt)
        return memo[node]

    outputs = tuple(visit(e if isinstance(e, sympy.Basic) else sympy.Float(e)) for e in exprs)
    return Program(tuple(lines), outputs)


def _almost_everywhere(derivative: sympy.Expr) -> sympy.Expr:
    """Derivatives of the parser's non-smooth functions, taken where they exist.

    d floor(u)/du and d sign(u)/du (from Abs) are 0 away from the jumps; sympy writes
    them as an unevaluated Derivative and DiracDelta, which numpy cannot evaluate.  At a
    jump or kink the compiled value is this almost-everywhere value, not a subgradient.
    """
    if derivative.has(sympy.Derivative):
        derivative = derivative.replace(
            lambda e: isinstance(e, sympy.Derivative) and isinstance(e.expr, sympy.floor),
            lambda e: sympy.Integer(0),
        )
    if derivative.has(sympy.DiracDelta):
        derivative = derivative.replace(sympy.DiracDelta, lambda *args: sympy.Integer(0))
    if derivative.has(sympy.Derivative):
        raise ValueError(f"cannot differentiate {derivative}")
    return derivative


def differentiate_program(
    program: Program, symbols: Sequence[sympy.Symbol], *, upper: bool = False
) -> tuple[Program, list[list[sympy.Expr]]]:
    """Forward-mode chain rule through a program: the Jacobian of its outputs.

    Returns the program extended by the assignments dw/dx_j (only the nonzero ones,
    each differentiated once from its defining line) and ``jac[o][j]`` =
    d outputs[o] / d symbols[j] over it (``upper=True``: only j >= o, the rest 0).
    Differentiating line by line keeps the work linear in the program size instead
    of expanding the product rule over whole expressions (for eq. (6) at N = 6 the
    Hessian builds in well under a second instead of several seconds).
    """
    symbols = tuple(symbols)
    position = {s: j for j, s in enumerate(symbols)}
    names = sympy.numbered_symbols("d", cls=sympy.Dummy, real=True)
    depends: dict[sympy.Symbol, set[int]] = {}  # line symbol -> inputs it depends on
    derivative: dict[tuple[sympy.Symbol, int], sympy.Expr] = {}
    lines = list(program.assignments)

    def dependencies(value: sympy.Expr) -> tuple[set[int], list[sympy.Symbol]]:
        inputs: set[int] = set()
        inner = []
        for atom in value.free_symbols:
            if atom in position:
                inputs.add(position[atom])
            elif atom in depends:
                inputs |= depends[atom]
                inner.append(atom)
        return inputs, inner

    def total_derivative(value, inner, partials, j):
        terms = []
        x_j = symbols[j]
        if value.has(x_j):
            terms.append(_almost_everywhere(sympy.diff(value, x_j)))
        for w in inner:
            dw = derivative.get((w, j))
            if dw is not None:
                if w not in partials:
                    partials[w] = _almost_everywhere(sympy.diff(value, w))
                terms.append(partials[w] * dw)
        return sympy.Add(*terms)

    for w, value in program.assignments:
        inputs, inner = dependencies(value)
        depends[w] = inputs
        partials: dict = {}
        for j in sorted(inputs):
            dw = total_derivative(value, inner, partials, j)
            if dw == 0:
                continue
            if not (dw.is_Atom):
                name = next(names)
                lines.append((name, dw))
                dw = name
            derivative[(w, j)] = dw

    jacobian = []
    for o, value in enumerate(program.outputs):
        inputs, inner = dependencies(value)
        partials = {}
        row = []
        for j in range(len(symbols)):
            if j in inputs and (not upper or j >= o):
                row.append(total_derivative(value, inner, partials, j))
            else:
                row.append(sympy.Integer(0))
        jacobian.append(row)
    return Program(tuple(lines), program.outputs), jacobian


def compile_program(program: Program, symbols: Sequence[sympy.Symbol]) -> Callable:
    """lambdify a program as is (its lines become the cse block): returns the raw list."""
    assignments = [(name, _float_safe(value)) for name, value in program.assignments]
    return sympy.lambdify(
        tuple(symbols), _float_safe(list(program.outputs)), modules="numpy", cse=lambda exprs: (assignments, exprs)
    )


class CompiledTask(NamedTuple):
    """Compiled cost, gradient and Hessian of a task cost over ``(..., N, n)`` batches.

    ``cost(x) -> (...)``, ``gradient(x) -> (..., N, n)``, ``hessian(x) -> (..., N*n, N*n)``
    (robot-major flattening, DESIGN.md).  The cost and the Hessian are compiled only on
    their first call.
    """

    cost: Callable[[Array], Array]
    gradient: Callable[[Array], Array]
    hessian: Callable[[Array], Array]


def compile_task(expr: sympy.Expr, symbols: Sequence[sympy.Symbol], N: int, n: int) -> CompiledTask:
    """Compile ``expr`` over the robot-major ``symbols`` (``x_<i>_<d>``) into a CompiledTask."""
    symbols = tuple(symbols)
    if len(symbols) != N * n:
        raise ValueError(f"expected N*n = {N * n} symbols, got {len(symbols)}")
    m = N * n
    cost_cache: list[Callable] = []  # built-in tasks have their own numpy cost: compile lazily
    base = program_of([expr])
    gradient_program, jacobian = differentiate_program(base, symbols)
    gradient_program = Program(gradient_program.assignments, tuple(jacobian[0]))
    gradient_flat = _vector_from(compile_program(gradient_program, symbols), m, len(symbols))
    hessian_cache: list[Callable] = []

    def compile_hessian() -> Callable:
        hessian_program, rows = differentiate_program(gradient_program, symbols, upper=True)
        index = [(r, c) for r in range(m) for c in range(r, m)]
        program = Program(hessian_program.assignments, tuple(rows[r][c] for r, c in index))
        entries = _vector_from(compile_program(program, symbols), len(index), len(symbols))
        upper_r = np.array([r for r, _ in index], dtype=int)
        upper_c = np.array([c for _, c in index], dtype=int)

        def evaluate(X: Array) -> Array:
            flat_entries = entries(X)
            out = np.empty(flat_entries.shape[:-1] + (m, m), dtype=float)
            out[..., upper_r, upper_c] = flat_entries
            out[..., upper_c, upper_r] = flat_entries
            return out

        return evaluate

    def flat(x: Array) -> Array:
        x = np.asarray(x, dtype=float)
        if x.ndim < 2 or x.shape[-2:] != (N, n):
            raise ValueError(f"expected an array of shape (..., {N}, {n}), got shape {x.shape}")
        return x.reshape(x.shape[:-2] + (m,))

    def cost(x: Array) -> Array:
        if not cost_cache:
            cost_cache.append(compile_expression(expr, symbols))
        return cost_cache[0](flat(x))

    def gradient(x: Array) -> Array:
        g = gradient_flat(flat(x))
        return g.reshape(g.shape[:-1] + (N, n))

    def hessian(x: Array) -> Array:
        if not hessian_cache:
            hessian_cache.append(compile_hessian())
        return hessian_cache[0](flat(x))

    return CompiledTask(cost, gradient, hessian)


# ---------------------------------------------------------------- templates of structured tasks
#
# A structured task (:mod:`bcast.theory.tasks.structure`) is a sum of small templates, each over
# an index set (robots i; pairs i < j) or a plain term.  Each template is one small sympy
# expression in local symbols (the coordinates of the robots it touches, then the bound robots'
# targets as parameters), compiled here once: its value as one straight-line source
# (:func:`template_lines`) that both backends run, over numpy arrays (a block of assignments at
# once) and as numba scalar code inside the simulation kernel's fused loop, so the two agree to
# the last bit wherever the operations are correctly rounded (:data:`EXACT_FUNCTIONS`); its
# gradient and Hessian entries by lambdify (numpy, cse), for the searchers.

#: Functions whose numpy and libm results are both correctly rounded (or exact), so numpy and numba
#: evaluate them to the same bits; numpy's SIMD exp, log, sin, ... and libm's may differ by an ulp.
EXACT_FUNCTIONS = frozenset({"sqrt", "abs", "floor", "minimum", "maximum", "sign"})
#: |integer exponent| up to which a power is printed as a product (both backends multiply alike).
PRODUCT_POWER_LIMIT = 64


class TemplateLines(NamedTuple):
    """A template's value as straight-line code: ``lines`` ``(name, text)`` in order, then ``result``.

    The texts use ``np.<function>`` names only (numpy's on arrays, numba's on scalars) and name the
    template's local symbols; ``exact`` says whether every operation is correctly rounded (so numpy
    and numba give the same bits)."""

    lines: tuple
    result: str
    exact: bool


class _LinePrinter:
    """sympy's Python printer, with integer powers as products, functions as ``np.<name>`` and every
    number as its float literal: the one text both backends run."""

    _FUNCTIONS = {"sqrt": "sqrt", "exp": "exp", "log": "log", "sin": "sin", "cos": "cos", "tan": "tan",
                  "atan": "arctan", "tanh": "tanh", "sinh": "sinh", "cosh": "cosh", "Abs": "abs", "floor": "floor",
                  "sign": "sign"}

    def __init__(self):
        from sympy.printing.pycode import PythonCodePrinter

        owner = self

        class Printer(PythonCodePrinter):
            def _print_Function(self, expr):
                name = type(expr).__name__
                if name not in owner._FUNCTIONS:
                    raise ValueError(f"no template code for the function {name}")
                return owner.call(owner._FUNCTIONS[name], [self._print(a) for a in expr.args])

            _print_exp = _print_sqrt = _print_log = _print_sin = _print_cos = _print_tan = _print_Function
            _print_atan = _print_tanh = _print_sinh = _print_cosh = _print_Abs = _print_floor = _print_Function
            _print_sign = _print_Function

            def _print_Min(self, expr):
                return owner.fold("minimum", [self._print(a) for a in expr.args])

            def _print_Max(self, expr):
                return owner.fold("maximum", [self._print(a) for a in expr.args])

            def _print_Pow(self, expr, rational=False):
                base, exponent = expr.args
                text = self.parenthesize(base, 1000)
                if exponent == sympy.Rational(1, 2):
                    return owner.call("sqrt", [self._print(base)])
                if exponent == sympy.Rational(-1, 2):
                    return f"(1.0/{owner.call('sqrt', [self._print(base)])})"
                if exponent.is_Integer and 0 < abs(int(exponent)) <= PRODUCT_POWER_LIMIT:
                    product = "*".join([text] * abs(int(exponent)))
                    return f"({product})" if exponent > 0 else f"(1.0/({product}))"
                return owner.call("power", [self._print(base), self._print(exponent)])

            def _print_Rational(self, expr):
                return owner.number(expr)

            _print_Integer = _print_Rational

            def _print_Float(self, expr):
                return owner.number(expr)

            def _print_NumberSymbol(self, expr):
                return owner.number(expr)

            _print_Pi = _print_Exp1 = _print_NumberSymbol

        self.printer = Printer({"fully_qualified_modules": False, "inline": True, "allow_unknown_functions": False})
        self.used: set = set()

    def call(self, name: str, args) -> str:
        self.used.add(name)
        return f"np.{name}({', '.join(args)})"

    def fold(self, name: str, args) -> str:
        text = args[0]
        for arg in args[1:]:
            text = self.call(name, [text, arg])
        return text

    @staticmethod
    def number(value) -> str:
        number = float(value)
        if math.isinf(number):
            return "np.inf" if number > 0 else "(-np.inf)"
        return f"({number!r})" if number < 0 else repr(number)

    def __call__(self, expr) -> str:
        return self.printer.doprint(expr)


def template_lines(expr: sympy.Expr) -> TemplateLines:
    """``expr`` (a template's value over its local symbols) as :class:`TemplateLines`: sympy's cse,
    each line printed by one printer, so numpy and numba run the same operations in the same order."""
    printer = _LinePrinter()
    replacements, (reduced,) = sympy.cse([_float_safe(expr)], symbols=sympy.numbered_symbols("_w"), list=True)
    lines = tuple((name.name, printer(value)) for name, value in replacements)
    result = printer(reduced)
    exact = printer.used <= EXACT_FUNCTIONS
    return TemplateLines(lines, result, exact)


def _template_source(name: str, lines: TemplateLines, arguments) -> str:
    body = [f"def {name}({', '.join(arguments)}):"]
    body += [f"    {target} = {text}" for target, text in lines.lines]
    body.append(f"    return {lines.result}")
    return "\n".join(body) + "\n"


class CompiledTemplate(NamedTuple):
    """One template compiled: ``value(*variables, *parameters)`` over numpy arrays (broadcasting;
    the straight-line code of ``lines``), ``gradient(...)`` (the list of d value / d variable, in
    variable order) and ``hessian(...)`` (the upper entries r <= c, row-major), each compiled on first
    use; ``lines`` the value's code (:func:`template_lines`)."""

    value: Callable
    gradient: Callable
    hessian: Callable
    lines: TemplateLines


def compile_template(expr: sympy.Expr, variables: Sequence[sympy.Symbol],
                     parameters: Sequence[sympy.Symbol] = ()) -> CompiledTemplate:
    """A template's value, gradient and Hessian over numpy arrays (see :class:`CompiledTemplate`).

    The value runs the straight-line code of :func:`template_lines` (the code the numba kernel runs
    too); the derivatives are sympy's, of this one small expression, taken once and lambdified with
    cse in the fixed order ``variables`` then ``parameters``.
    """
    variables, parameters = tuple(variables), tuple(parameters)
    arguments = [s.name for s in variables + parameters]
    lines = template_lines(expr)
    namespace = {"np": np}
    exec(compile(_template_source("value", lines, arguments), "<bcast template>", "exec"), namespace)  # noqa: S102
    value = namespace["value"]
    cache: dict = {}

    def derivatives():
        if not cache:
            gradient = [_almost_everywhere(sympy.diff(expr, v)) for v in variables]
            upper = [_almost_everywhere(sympy.diff(gradient[r], variables[c]))
                     for r in range(len(variables)) for c in range(r, len(variables))]
            cache["gradient"] = _lambdify(variables + parameters, gradient)
            cache["hessian"] = _lambdify(variables + parameters, upper)
        return cache

    def gradient(*columns):
        return derivatives()["gradient"](*columns)

    def hessian(*columns):
        return derivatives()["hessian"](*columns)

    return CompiledTemplate(value, gradient, hessian, lines)


class StructuredCostTerm(NamedTuple):
    """What the numba cost of a structured task needs of one term: its ``weight`` (the float factor of
    the summand as written: 1.0, -1.0, 0.5, ...), its
    index set's ``kind`` ("robots", "pairs", or None for a plain term), the bound slots' count
    ``bound`` (1 or 2; 0 for a plain term), the ``literal`` robots (0-based) of its other slots, and
    its value's :class:`TemplateLines` over the local symbols ``variables`` then ``parameters``; ``slots``
    the term's slots (bound index names first), which the parameters ``p_<index>_<d>`` name."""

    weight: float
    kind: str | None
    bound: int
    slots: tuple
    literal: tuple
    variables: tuple
    parameters: tuple
    lines: TemplateLines


def structured_cost_source(terms: Sequence[StructuredCostTerm], n: int) -> str:
    """Source of a module defining ``cost(x, targets, params) -> J``, the kernel cost of a structured
    task: one njit function per term (its straight-line code, reading x and the targets at its
    robots), and ``cost``, a fused loop over each term's index set (i-major for pairs) summing the
    values in order (the first, then each next added), then the terms in order, each times its weight: the
    order of :meth:`bcast.theory.tasks.structure.Structure.cost`.  N is read from ``x`` (N n values)."""
    head = ["import numpy as np", "from numba import njit, types", "",
            "_OPTS = dict(cache=True, nogil=True, error_model='numpy')",
            "_SIGNATURE = types.float64(types.float64[::1], types.float64[::1], types.float64[::1])", ""]
    parts = []
    for t, term in enumerate(terms):
        loop = [f"a{s}" for s in range(term.bound)]  # the loop's robot of each bound slot
        reads = []
        robots = loop + [str(r) for r in term.literal]
        for k, symbol in enumerate(term.variables):
            reads.append(f"    {symbol} = x[{robots[k // n]} * {n} + {k % n}]")
        for symbol in term.parameters:  # p_<index>_<d> of a bound slot
            _, index, d = symbol.split("_")
            reads.append(f"    {symbol} = targets[{loop[term.slots.index(index)]} * {n} + {int(d) - 1}]")
        body = ["@njit(inline='always', **_OPTS)", f"def term_{t}(x, targets{''.join(', ' + a for a in loop)}):"]
        body += reads + [f"    {target} = {text}" for target, text in term.lines.lines]
        body.append(f"    return float({term.lines.result})")
        parts.append("\n".join(body) + "\n")
    fused = ["@njit(_SIGNATURE, **_OPTS)", "def cost(x, targets, params):", f"    N = x.size // {n}", "    total = 0.0"]
    for t, term in enumerate(terms):
        fused.append(f"    # term {t}: {term.kind or 'plain'}")
        if term.kind is None:
            fused.append(f"    acc = term_{t}(x, targets)")
        elif term.kind == "robots":
            fused += ["    acc = 0.0", "    for a0 in range(N):", f"        value = term_{t}(x, targets, a0)",
                     "        acc = value if a0 == 0 else acc + value"]
        else:
            fused += ["    acc = 0.0", "    first = True", "    for a0 in range(N):", "        for a1 in range(a0 + 1, N):",
                     f"            value = term_{t}(x, targets, a0, a1)",
                     "            acc = value if first else acc + value", "            first = False"]
        if t == 0:
            fused.append(f"    total = {term.weight!r} * acc")
        else:
            fused.append(f"    total = total + {term.weight!r} * acc")
    fused.append("    return total")
    return "\n".join(head) + "\n\n" + "\n\n".join(parts) + "\n\n" + "\n".join(fused) + "\n"


def generated_dir() -> str:
    """Where the generated numba modules live (numba caches a function only when its source is a file):
    ``$NUMBA_CACHE_DIR/bcast-generated`` when that is set (so an empty numba cache is a cold start for
    these too), else ``$XDG_CACHE_HOME/bcast/generated`` (default ``~/.cache``)."""
    import os

    override = os.environ.get("NUMBA_CACHE_DIR", "")
    if override:
        return os.path.join(override, "bcast-generated")
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(root, "bcast", "generated")


_GENERATED: dict = {}


def _generated_name(source: str, stem: str) -> str:
    import hashlib

    return f"{stem}_{hashlib.sha256(source.encode()).hexdigest()[:24]}"


def generated_loaded(source: str, stem: str = "bcast_cost") -> bool:
    """Whether this process has imported the module of ``source`` (:func:`load_generated`)."""
    return _generated_name(source, stem) in _GENERATED


def load_generated(source: str, stem: str = "bcast_cost"):
    """The module of ``source``, written once (content-addressed: ``<stem>_<sha256>.py`` in
    :func:`generated_dir`, else the temporary directory when that is not writable; atomically) and
    imported from that file, so numba caches its functions (``cache=True``); one import per process."""
    import importlib.util
    import os
    import sys
    import tempfile

    name = _generated_name(source, stem)
    if name in _GENERATED:
        return _GENERATED[name]
    for directory in (generated_dir(), os.path.join(tempfile.gettempdir(), f"bcast-generated-{os.getuid()}")):
        path = os.path.join(directory, name + ".py")
        try:
            with open(path, encoding="utf-8") as handle:
                if handle.read() == source:
                    break
        except OSError:
            pass
        try:  # written whole or not at all: another process may be importing it
            os.makedirs(directory, exist_ok=True)
            handle, staging = tempfile.mkstemp(dir=directory, suffix=".tmp")
            with os.fdopen(handle, "w", encoding="utf-8") as stream:
                stream.write(source)
            os.replace(staging, path)
            break
        except OSError:  # not writable here (a read-only home): the next place
            continue
    else:
        raise OSError(f"no writable directory for the generated module {name}")
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # numba's cache rebuilds a function's environment by importing its module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    _GENERATED[name] = module
    return module
