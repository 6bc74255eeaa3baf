"""A user's sympy expression as text in the parser's grammar (the one printer; sympy in, text out).

``bcast.check`` and ``bcast.simulate`` accept a J built with sympy from the symbols
of :func:`bcast.symbols` (``x_<i>_<d>``).  Such an expression is never used as it
is: :func:`expression_text` walks its tree, refuses (one-line InputError) every
node outside the whitelist below, and prints it in the grammar of
:mod:`bcast.theory.parser`; the task is then built from that text through the
parser, exactly as from ``--task-expr``, so the text is what every report shows
and what every certificate carries.

The whitelist (:data:`NODES`, :data:`FUNCTIONS`): ``Add``, ``Mul``, ``Pow``,
integers, rationals and floats (a float printed as its shortest decimal, which the
parser reads as that exact decimal), the symbols ``x_<i>_<d>``, ``pi``, ``E``, and
the functions sqrt (a power), exp, log, Abs, sin, cos, tan, atan, tanh, floor,
cosh, sinh, Min and Max.  sympy has no softplus or log1p classes: ``log(1 + x)``
prints as ``log(x + 1)``.
"""
from __future__ import annotations

import math
import re

from bcast.errors import InputError

__all__ = ["FUNCTIONS", "SYMBOL_NAME", "expression_text", "is_sympy"]

#: The names of the symbols a user's J may use: robot i, coordinate d, both from 1.
SYMBOL_NAME = re.compile(r"x_[1-9][0-9]*_[1-9][0-9]*")

#: sympy function classes by the name the parser knows them by.
FUNCTIONS = ("exp", "log", "Abs", "sin", "cos", "tan", "atan", "tanh", "floor", "cosh", "sinh", "Min", "Max")


def is_sympy(value) -> bool:
    """Whether ``value`` is a sympy object (without importing sympy when it is not loaded)."""
    import sys

    sympy = sys.modules.get("sympy")
    return sympy is not None and isinstance(value, sympy.Basic)


def _allowed_functions() -> dict:
    import sympy

    return {getattr(sympy, name): name for name in FUNCTIONS}


def _refuse(node, why: str) -> InputError:
    shown = " ".join(str(node).split())
    shown = shown if len(shown) <= 60 else shown[:57] + "..."
    return InputError(f"sympy expression: {why} ({shown!r}); allowed: +, -, *, /, **, numbers, the symbols "
                      f"x_<i>_<d> (bcast.symbols(N, n)), pi, E and the functions sqrt, {', '.join(FUNCTIONS)}")


def _check(expr) -> None:
    """InputError for the first node of ``expr`` outside the whitelist (a walk of the whole tree)."""
    import sympy

    functions = _allowed_functions()
    for node in sympy.preorder_traversal(expr):
        if isinstance(node, (sympy.Add, sympy.Mul, sympy.Pow)):
            continue
        if isinstance(node, sympy.Float):
            if not math.isfinite(float(node)):
                raise _refuse(node, "a non-finite float")
            continue
        if isinstance(node, sympy.Rational):  # Integer, Rational, and their singletons (0, 1, -1, 1/2)
            continue
        if node is sympy.pi or node is sympy.E:
            continue
        if isinstance(node, sympy.Symbol):
            if type(node) is not sympy.Symbol:
                raise _refuse(node, f"a {type(node).__name__} is not a plain Symbol x_<i>_<d> (bcast.symbols)")
            if not SYMBOL_NAME.fullmatch(node.name):
                raise _refuse(node, f"the symbol {node.name!r} is not one of x_<i>_<d>")
            continue
        if type(node) in functions:
            continue
        if isinstance(node, sympy.Function) or isinstance(node, sympy.core.function.FunctionClass):
            raise _refuse(node, f"the function {type(node).__name__} is not allowed")
        raise _refuse(node, f"{type(node).__name__} is not allowed")


def _printer():
    import sympy
    from sympy.printing.str import StrPrinter

    class ParserGrammar(StrPrinter):
        """sympy's str printer (Python syntax: ``**``, ``Abs``, ``floor``), floats as their shortest decimal."""

        def _print_Float(self, expr):
            return repr(float(expr))

        def _print_Exp1(self, expr):
            return "E"

        def _print_Pi(self, expr):
            return "pi"

    return ParserGrammar()


def expression_text(expr) -> str:
    """The text of a whitelisted sympy expression in the parser's grammar; InputError for any other node.

    Parameters
    ----------
    expr : sympy.Basic
        J over the symbols ``x_<i>_<d>`` (e.g. built from :func:`bcast.symbols`).

    Returns
    -------
    str
        Text that :func:`bcast.theory.parser.parse_expression` reads back to the same J (floats as the
        exact decimals they print as).
    """
    import sympy

    if not isinstance(expr, sympy.Expr):
        raise InputError(f"sympy expression: J must be a sympy expression, got {type(expr).__name__}")
    _check(expr)
    return _printer().doprint(expr)
