"""The whitelist parser's sympy side: the written tree (:mod:`bcast.kernel.syntax`) as a sympy expression.

Text is parsed once, by the kernel's whitelist parser :func:`bcast.kernel.syntax.parse` (grammar,
sums over robots and pairs, targets, the functions, the text and tree-size limits: see there).
This module turns that tree into the sympy expression the searchers work on, node by node with
sympy's own constructors (``Integer``, ``Rational``, ``Add``, ``Mul``, ``Pow``, ``floor`` for ``//``
and the whitelisted function classes); the text is never passed to ``eval``, ``exec``,
``sympify``, ``parse_expr`` or ``S(str)``.  sympy folds as it builds (``sqrt(x)**2`` becomes
``x``): the sympy expression may be defined where the written J is not, which is why no verdict
rests on it (the kernel, :mod:`bcast.kernel`, re-checks every certificate on the written tree).

NUMBER literals become exact ``sympy.Rational`` s of their decimal value (``0.5 -> 1/2``,
``1e30 -> 10**30``).  ``a // b`` is ``sympy.floor(a/b)``.  ``log1p(u)`` becomes ``log(1 + u)``,
``softplus(u)`` ``log(1 + exp(u))``, ``norm(v)`` ``sqrt(norm2(v))``.

Limits on the folded result, each a named constant, checked on every node as it is built
(sympy folds ``(x**64)**64`` to ``x**4096`` and ``(1e70*x)**64`` to ``10**4480*x**64``):
:data:`MAX_EXPONENT` for the magnitude of any numeric exponent, :data:`MAX_DEGREE` for the total
degree of any polynomial part, :data:`MAX_RESULT_BITS` for the numerator and denominator of any
exact number (checked before a literal power is computed, so ``((9**64)**64)**64`` is refused
cheaply), :data:`MAX_MAGNITUDE_BITS` for the size of any constant (``1e308*x`` is refused:
derivatives and sums of such numbers would overflow floats), :data:`MAX_NODES` for the size of the
tree and :data:`MAX_EXPANDED_TERMS` for the number of monomials its polynomial expansion could
have (``(x_1_1 + ... + x_8_1)**64`` is refused).  The whole parse runs within the ambient budget's
``parse`` step (:mod:`bcast.theory.budget`).

Constants are decided exactly (:mod:`bcast.theory.constants`), never by a float: each constant
node must be provably real (``sqrt(-1)``, ``log(-1)``, ``(-8)**(1/3)`` and
``sqrt(atan(1e300) - pi/2)`` are refused: J and the gains are real-valued) and provably nonzero
or provably zero.  A provably zero constant becomes the exact 0 (``sin(1)**2 + cos(1)**2 - 1``
parses to 0, so ``x_1_1/(sin(1)**2 + cos(1)**2 - 1)`` is a division by zero), and so does a sum
of terms whose constant coefficients of one symbolic part cancel.  ``floor`` of a constant is
folded to its exact integer from a rigorous enclosure (``floor(exp(1e10))`` is refused as too
large instead of being evaluated to 4e9 digits).  A constant that cannot be decided within
:data:`bcast.theory.constants.MAX_PRECISION_BITS` bits and an exact proof is refused.

Every rejection raises :class:`bcast.errors.InputError` with one line naming the offending token
or part and its 0-based character position.
"""
from __future__ import annotations

import contextlib
import math
from collections.abc import Mapping
from typing import NamedTuple

import sympy

from bcast.errors import InputError
from bcast.kernel import syntax
from bcast.kernel.syntax import MAX_DEPTH, MAX_LENGTH, MAX_TREE_NODES
from bcast.theory import constants
from bcast.theory.budget import Timeout, time_limit

__all__ = ["parse_expression", "parse_tree", "written_tree", "to_sympy", "template_to_sympy", "FUNCTIONS",
           "MAX_LENGTH", "MAX_DEPTH", "MAX_EXPONENT", "MAX_DEGREE", "MAX_NODES", "MAX_TREE_NODES"]

#: |numeric exponent| of any power, after folding (``(x**64)**64 = x**4096`` is refused).
MAX_EXPONENT = 64
#: Total degree of any polynomial part of the folded result (``x**64*y**64`` has 128).
MAX_DEGREE = 128
#: Bits of the numerator and of the denominator of any exact number (about 361 digits).
MAX_RESULT_BITS = 1200
#: |constant| <= 2**MAX_MAGNITUDE_BITS (about 1.3e154) for every constant of the folded result, so
#: Hessian entries and their sums stay far inside float range (2**1024).
MAX_MAGNITUDE_BITS = 512
#: Nodes of the folded sympy tree (a 20-robot pairwise cost has about 4,000, a 63-robot one about 45,000;
#: written with sums, each template is converted alone and the whole J never is).
MAX_NODES = 200_000
#: Characters of text the ambient ``parse`` step's limit is for; a longer text gets proportionally more
#: (the parse is linear in the text, so its budget is too).  sympy's construction of exp and the like
#: costs about 0.25 ms a character on a quiet 2-core machine (the 20-robot pairwise task written out,
#: 11,000 characters, 2.5 s); 1.25 ms a character leaves room for a loaded one.
PARSE_BUDGET_CHARACTERS = 4_000
#: Monomials the polynomial expansion of any part could have (``(x_1_1+...+x_400_1)**2`` has 80,200).
MAX_EXPANDED_TERMS = 100_000


def _log1p(u):
    return sympy.log(1 + u)


def _softplus(u):
    return sympy.log(1 + sympy.exp(u))


#: The whitelisted functions (the names of :data:`bcast.kernel.syntax.FUNCTIONS`) as sympy builders.
FUNCTIONS: Mapping[str, object] = {
    "sqrt": sympy.sqrt, "exp": sympy.exp, "log": sympy.log, "log1p": _log1p, "softplus": _softplus,
    "abs": sympy.Abs, "Abs": sympy.Abs, "sin": sympy.sin, "cos": sympy.cos, "tan": sympy.tan,
    "atan": sympy.atan, "tanh": sympy.tanh, "sinh": sympy.sinh, "cosh": sympy.cosh, "floor": sympy.floor,
    "min": sympy.Min, "Min": sympy.Min, "max": sympy.Max, "Max": sympy.Max,
}
_BUILDERS = {syntax.FUNCTIONS[name][0]: builder for name, builder in FUNCTIONS.items()}

CONSTANTS: Mapping[str, sympy.Expr] = {"pi": sympy.pi, "E": sympy.E}
_UNDEFINED = (sympy.zoo, sympy.nan, sympy.oo, -sympy.oo)


class _At(NamedTuple):
    """Where a node was written, for messages (the old token interface of the limit checks)."""

    pos: int


def _exact_bits(value: sympy.Expr) -> int:
    if isinstance(value, sympy.Rational):
        return max(int(value.p).bit_length(), int(value.q).bit_length())
    return 0


def _shown(value: sympy.Expr, width: int = 40) -> str:
    text = sympy.sstr(value)
    return text if len(text) <= width else text[: width - 3] + "..."


def _multisets(items: int, size: int) -> int:
    """C(items + size - 1, size): the monomials of (a_1 + ... + a_items)**size, capped just above the limit."""
    if items <= 1 or size <= 0:
        return 1
    count = 1
    for j in range(1, size + 1):
        count = count * (items + j - 1) // j
        if count > MAX_EXPANDED_TERMS:
            return MAX_EXPANDED_TERMS + 1
    return count


class _Shape(NamedTuple):
    """What the limits read off a node: tree size, polynomial degree, monomials of its expansion."""

    size: int
    degree: int
    terms: int




def _interior_links(order, root) -> set:
    """ids of the binary ``add`` / ``mul`` nodes that only ever appear as a link of a longer chain of the
    same operator (``a + b + c`` parses as ``(a + b) + c``): the chain is converted once, at its top, from
    its operands, so a chain of m terms costs O(m), not O(m^2) sums of its prefixes."""
    parents: dict = {}
    for node in order:
        for child in node.args:
            parents.setdefault(id(child), set()).add(node.op)
    return {id(node) for node in order if node is not root and node.op in ("add", "mul") and len(node.args) == 2
            and parents.get(id(node)) == {node.op}}


class _Converter:
    """The written tree as sympy, each node within the limits (memoised per node)."""

    def __init__(self, symbols: Mapping[str, sympy.Symbol]):
        self.symbols = symbols
        self.shapes: dict = {}  # sympy node -> _Shape
        self.decided: dict = {}  # constant sympy node -> its exact value (itself, or 0)
        self.done: dict = {}  # id(written node) -> sympy

    # -- limits and exact constants ---------------------------------------------
    def checked(self, value: sympy.Expr, token: _At, what: str) -> sympy.Expr:
        """``value`` within every limit, its constants decided; a proven-zero constant becomes 0."""
        if value in _UNDEFINED:
            raise InputError(f"{what} is undefined (division by zero or similar) at position {token.pos}")
        if value.is_Add and not value.is_number:
            value = self.cancel_zero_coefficients(value, token, what)
        if value.is_number and not value.is_Rational:
            value = self.constant(value, token, what)
        self.shape(value, token, what)
        return value

    def constant(self, value: sympy.Expr, token: _At, what: str) -> sympy.Expr:
        """A constant node, decided: real, within the size limit, and exactly 0 if it is 0."""
        if value in self.decided:
            return self.decided[value]
        try:
            decision = constants.decide(value)
        except constants.NotReal:
            raise InputError(f"{what} at position {token.pos} is not a real number ({_shown(value)})") from None
        except constants.TooLarge as reason:
            raise InputError(f"{what} at position {token.pos} gives a number too large to evaluate "
                             f"({reason}; limit 2**{MAX_MAGNITUDE_BITS})") from None
        except constants.Undecided as reason:
            raise InputError(f"{what} at position {token.pos}: cannot decide the constant {_shown(value)} exactly "
                             f"({reason})") from None
        if decision.sign != 0 and constants.magnitude_bits(decision.enclosure) > MAX_MAGNITUDE_BITS:
            raise InputError(f"{what} at position {token.pos} gives a number larger than 2**{MAX_MAGNITUDE_BITS} "
                             f"(about 1.3e154): {_shown(value)}")
        self.decided[value] = decision.value
        return decision.value

    def cancel_zero_coefficients(self, value: sympy.Expr, token: _At, what: str) -> sympy.Expr:
        """Drop the terms whose constant coefficients of one symbolic part sum to a proven 0.

        sympy combines only numeric coefficients: ``sin(1)**2*x + cos(1)**2*x - x`` stays
        three terms although it is 0, and a checker would then see a nonzero gradient.
        """
        groups: dict = {}
        symbols = tuple(value.free_symbols)
        for term in value.args:
            coefficient, rest = term.as_independent(*symbols, as_Add=False)
            groups.setdefault(rest, []).append(coefficient)
        dropped = []
        for rest, coefficients in groups.items():
            if len(coefficients) < 2 or all(c.is_Rational for c in coefficients):
                continue
            total = sympy.Add(*coefficients)
            part = "the constant part" if rest == 1 else f"the coefficient of {_shown(rest, 20)}"
            if total.is_number and self.constant(total, token, f"{part} of {what}") == 0:
                dropped.append(rest)
        if not dropped:
            return value
        return sympy.Add(*[term for term in value.args
                           if term.as_independent(*symbols, as_Add=False)[1] not in dropped])

    def shape(self, node: sympy.Expr, token: _At, what: str) -> _Shape:
        """The node's size, degree and expansion size, each within its limit (memoised per subtree)."""
        known = self.shapes.get(node)
        if known is not None:
            return known
        where = f"{what} at position {token.pos}"
        if node.is_Rational:
            if _exact_bits(node) > MAX_RESULT_BITS:
                raise InputError(f"{where} gives a number larger than {MAX_RESULT_BITS} bits")
            if abs(node.p) > (abs(node.q) << MAX_MAGNITUDE_BITS):
                raise InputError(f"{where} gives a number larger than 2**{MAX_MAGNITUDE_BITS} (about 1.3e154): "
                                 f"{_shown(node)}")
            result = _Shape(1, 0, 1)
        elif node.is_Atom:
            result = _Shape(1, 1 if node.is_Symbol else 0, 1)
        else:
            if node.is_number and not node.is_Rational and node not in self.decided:
                self.constant(node, token, what)  # a constant sympy built inside a larger node
            parts = [self.shape(arg, token, what) for arg in node.args]
            size = 1 + sum(part.size for part in parts)
            degree, terms = 0, 1
            if node.is_Add:
                degree = max(part.degree for part in parts)
                terms = min(sum(part.terms for part in parts), MAX_EXPANDED_TERMS + 1)
            elif node.is_Mul:
                degree = sum(part.degree for part in parts)
                terms = math.prod(part.terms for part in parts) if all(
                    part.terms <= MAX_EXPANDED_TERMS for part in parts) else MAX_EXPANDED_TERMS + 1
                terms = min(terms, MAX_EXPANDED_TERMS + 1)
            elif node.is_Pow:
                base, exponent = parts
                if node.exp.is_Number and abs(node.exp) > MAX_EXPONENT:
                    raise InputError(f"{where}: exponent {_shown(node.exp)} after folding exceeds the limit "
                                     f"{MAX_EXPONENT} ({_shown(node)})")
                if node.exp.is_Integer:
                    power = abs(int(node.exp))
                    degree = power * base.degree
                    expanded = _multisets(base.terms, power)
                    if expanded > MAX_EXPANDED_TERMS:
                        raise InputError(f"{where}: {_shown(node)} would expand to more than {MAX_EXPANDED_TERMS} "
                                         "terms")
                    terms = expanded if node.exp > 0 else 1
            if degree > MAX_DEGREE:
                raise InputError(f"{where}: total degree {degree} exceeds the limit {MAX_DEGREE}")
            if terms > MAX_EXPANDED_TERMS:
                raise InputError(f"{where} would expand to more than {MAX_EXPANDED_TERMS} terms")
            if size > MAX_NODES:
                raise InputError(f"{where}: the expression has more than {MAX_NODES} nodes")
            result = _Shape(size, degree, terms)
        self.shapes[node] = result
        return result

    def floor(self, argument: sympy.Expr, token: _At, what: str) -> sympy.Expr:
        """``floor(argument)``; of a constant, the exact integer from a rigorous enclosure (never sympy's
        evaluation, which computes every digit of ``floor(exp(1e10))``)."""
        if not argument.is_number:
            return self.checked(sympy.floor(argument), token, what)
        if argument.is_Rational:
            return sympy.Integer(argument.p // argument.q)
        enclosure = None
        for prec in constants.PRECISIONS:
            try:
                enclosure = constants.enclose(argument, prec)
            except constants.Undecided:
                continue
            low, high = constants.integer_ends(enclosure)
            if low == high:
                return self.checked(sympy.Integer(low), token, what)
        if enclosure is not None:
            nearest = sympy.Integer(constants.integer_ends(enclosure)[1])
            if self.constant(argument - nearest, token, what) == 0:
                return nearest
        raise InputError(f"{what} at position {token.pos}: cannot decide floor({_shown(argument)}) exactly (the "
                         "value is too close to an integer)")

    # -- the tree
    def convert(self, root) -> sympy.Expr:
        order = root.walk()
        interior = _interior_links(order, root)
        for node in order:
            if id(node) not in interior:
                self.done[id(node)] = self.node(node)
        return self.done[id(root)]

    def chain(self, node, op):
        """The operands of a chain of binary ``op`` nodes (a + b + c), converted."""
        operands, stack = [], [node]
        while stack:
            top = stack.pop()
            if top.op == op and top is not node and id(top) in self.done and len(top.args) > 2:
                operands.append(self.done[id(top)])
            elif top.op == op:
                stack.extend(reversed(top.args))
            else:
                operands.append(self.done[id(top)])
        return operands

    def node(self, node) -> sympy.Expr:
        at, op = _At(node.pos), node.op
        value = lambda child: self.done[id(child)]  # noqa: E731
        if op == "num":
            number = sympy.Rational(node.value.numerator, node.value.denominator)
            if abs(number.p) > (number.q << MAX_MAGNITUDE_BITS):
                raise InputError(f"number at position {node.pos} exceeds the limit 2**{MAX_MAGNITUDE_BITS} "
                                 "(about 1.3e154)")
            return number
        if op == "const":
            return CONSTANTS[node.value]
        if op == "var":
            return self.symbols[node.value]
        if op in ("xref", "pref"):  # a template's bound robot: its local symbol x_<index>_<d> / p_<index>_<d>
            return self.symbols[f"{'x' if op == 'xref' else 'p'}_{node.value[0]}_{node.value[1]}"]
        if op == "neg":
            return self.checked(-value(node.args[0]), at, "unary '-'")
        if op == "add":
            return self.checked(sympy.Add(*self.chain(node, "add")), at, "sum")
        if op == "mul":
            return self.checked(sympy.Mul(*self.chain(node, "mul")), at, "'*'")
        if op in ("div", "floordiv"):
            left, right = value(node.args[0]), value(node.args[1])
            what = "'/'" if op == "div" else "'//'"
            if right == 0:
                raise InputError(f"division by zero at position {node.pos}")
            quotient = self.checked(sympy.Mul(left, self.checked(sympy.Pow(right, -1), at, what)), at, what)
            return quotient if op == "div" else self.floor(quotient, at, "'//'")
        if op == "pow":
            return self.power(value(node.args[0]), value(node.args[1]), at)
        if op == "call":
            arguments = [value(child) for child in node.args]
            if node.value == "floor":
                return self.floor(arguments[0], at, "floor(...)")
            return self.checked(_BUILDERS[node.value](*arguments), at, f"{node.value}(...)")
        raise AssertionError(f"unknown node {op}")  # pragma: no cover - the grammar has no other nodes

    def power(self, base, exponent, at) -> sympy.Expr:
        if exponent.is_Number:
            if abs(exponent) > MAX_EXPONENT:
                shown = str(exponent) if len(str(exponent)) <= 40 else str(exponent)[:37] + "..."
                raise InputError(f"exponent {shown} at position {at.pos} exceeds the limit {MAX_EXPONENT}")
            if base == 0 and exponent < 0:
                raise InputError(f"division by zero (0 to a negative power) at position {at.pos}")
            # Estimate the size of an exact literal power before sympy computes it.
            if isinstance(base, sympy.Rational) and _exact_bits(base) * abs(exponent) > MAX_RESULT_BITS:
                raise InputError(f"power at position {at.pos} gives a number larger than {MAX_RESULT_BITS} bits")
        return self.checked(sympy.Pow(base, exponent), at, "'**'")


def parse_seconds(text) -> float:
    """The parse step's limit for ``text``: the ambient budget's ``parse`` seconds per
    :data:`PARSE_BUDGET_CHARACTERS` characters, at least one step's (never past the command's deadline)."""
    from bcast.theory.budget import current_budget

    length = len(text) if isinstance(text, str) else 0
    return current_budget().parse * max(1.0, length / PARSE_BUDGET_CHARACTERS)


def _variables(symbols: Mapping[str, sympy.Symbol], robots) -> tuple:
    if robots is None:
        return tuple(symbols)
    return tuple(name for name in symbols if not name.startswith(("x_", "p_")))


@contextlib.contextmanager
def _parse_limit(seconds, what: str = "the expression"):
    """The ``parse`` step's limit (``seconds``, or the ambient budget's); running out of it, or of the stack,
    is an :class:`~bcast.errors.InputError` naming ``what``."""
    limit = time_limit(seconds, step="parse")
    try:
        with limit:
            yield
    except Timeout as timeout:
        if timeout.token is not limit:
            raise
        raise InputError(f"{what} could not be parsed within its budget ({timeout.reason}); simplify it, "
                         "or raise the budget (--budget SECONDS)") from None
    except RecursionError:
        raise InputError("the expression is nested too deeply to parse") from None


def _defined(value: sympy.Expr) -> sympy.Expr:
    if value.has(*_UNDEFINED):
        raise InputError("expression is undefined (it contains a division by zero or an infinity)")
    return value


def parse_tree(text: str, symbols: Mapping[str, sympy.Symbol], *, functions: Mapping[str, object] = FUNCTIONS,
               robots=None, targets=None):
    """``(tree, expr)``: the written tree (:class:`bcast.kernel.syntax.Tree`) and its sympy expression.

    ``symbols`` maps names to sympy Symbols: plain variables (``k``), or with ``robots=(N, n)`` the
    ``x_<i>_<d>`` of :func:`bcast.theory.tasks.symbols_for`; ``targets`` (N rows of n numbers) are
    the values of ``p_<i>_<d>``.  Raises :class:`~bcast.errors.InputError` with a one-line message
    naming the offending token and its position; also when the parse runs out of the ambient
    budget's ``parse`` step (:func:`bcast.theory.budget.use_budget`).
    """
    with _parse_limit(parse_seconds(text)):
        tree = syntax.parse(text, variables=_variables(symbols, robots), robots=robots, targets=targets,
                            functions=tuple(functions))
        value = _Converter(symbols).convert(tree.root)
    return tree, _defined(value)


def written_tree(text: str, *, robots=None, targets=None, variables=(),
                 functions: Mapping[str, object] = FUNCTIONS) -> syntax.Tree:
    """The written tree of ``text`` alone (:func:`bcast.kernel.syntax.parse`, no sympy), within the ambient
    budget's ``parse`` step; for a structured task, whose templates are then converted one by one
    (:func:`template_to_sympy`)."""
    with _parse_limit(parse_seconds(text)):
        return syntax.parse(text, variables=variables, robots=robots, targets=targets, functions=tuple(functions))


def parse_expression(text: str, symbols: Mapping[str, sympy.Symbol], *, functions: Mapping[str, object] = FUNCTIONS,
                     robots=None, targets=None) -> sympy.Expr:
    """Parse ``text`` into a sympy expression over ``symbols`` (see :func:`parse_tree`)."""
    return parse_tree(text, symbols, functions=functions, robots=robots, targets=targets)[1]


def to_sympy(tree, symbols: Mapping[str, sympy.Symbol]) -> sympy.Expr:
    """The sympy expression of an already parsed written tree (within the same limits)."""
    return _Converter(symbols).convert(tree.root)


def template_to_sympy(body, symbols: Mapping[str, sympy.Symbol]) -> sympy.Expr:
    """The sympy expression of one template's body (a node of :attr:`bcast.kernel.syntax.Tree.template`
    without binders), within the same limits and exact constant decisions as :func:`parse_tree`.

    ``symbols`` maps the body's names to Symbols: literal coordinates ``x_<i>_<d>``, and the bound
    robot's coordinates and target as ``x_<index>_<d>`` / ``p_<index>_<d>`` (``x_i_1``, ``p_j_2``), the
    local symbols of :mod:`bcast.theory.tasks.structure`.  Runs within the ambient ``parse`` budget.
    """
    with _parse_limit(None, what="a term of the expression"):
        value = _Converter(symbols).convert(body)
    return _defined(value)
