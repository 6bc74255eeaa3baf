"""A structured task (:mod:`bcast.theory.tasks.structure`) is a sum of small templates, each over
an index set (robots i; pairs i < j) or a plain term.  Each template is one small sympy
expression in local symbols (the coordinates of the robots it touches, then the bound robots'
targets as parameters), compiled here once: its value as one straight-line source
(:func:`template_lines`) that both backends run, over numpy arrays (a block of assignments at
once) and as numba scalar code inside the simulation kernel's fused loop, so the two agree to
the last bit wherever the operations are correctly rounded (:data:`EXACT_FUNCTIONS`); its
gradient and Hessian entries by lambdify (numpy, cse), for the searchers."""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
import sympy

from bcast.theory.codegen.common import _float_safe, _lambdify
from bcast.theory.codegen.derivatives import _almost_everywhere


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
