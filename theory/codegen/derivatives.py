"""Derivatives as straight-line programs (:func:`program_of`, :func:`differentiate_program`) and a
whole task compiled (:func:`compile_task`): cost, gradient, Hessian."""
from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
import sympy

from bcast.theory.codegen.common import Array, _float_safe, _vector_from
from bcast.theory.codegen.expressions import compile_expression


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
