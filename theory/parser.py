"""The only way user text becomes sympy: a whitelist tokenizer and recursive-descent parser.

Grammar (Python precedence; ``**`` is right-associative and binds tighter than
unary minus, so ``-x**2 == -(x**2)`` and ``2**-1`` is allowed)::

    expr    := term (("+" | "-") term)*
    term    := unary (("*" | "/" | "//") unary)*
    unary   := ("+" | "-") unary | power
    power   := primary ("**" unary)?
    primary := NUMBER | NAME | FUNCTION "(" expr ")" | "(" expr ")"

``a // b`` is floor division (Python's, and docs/readings.md's integer division ``k/2``
for even k): it becomes ``sympy.floor(a/b)``, left-associative at the level of
``*`` and ``/`` (``a*b//c == floor(a*b/c)``, ``a//b//c == floor(floor(a/b)/c)``).

NUMBER is an integer, a decimal or exponent notation (``12``, ``0.5``, ``.5``,
``1e30``, ``2.5E-3``).  It becomes an exact ``sympy.Rational`` of its decimal
value (``0.5 -> 1/2``, ``1e30 -> 10**30``), so later symbolic checks see exact
numbers.  NAME is a key of ``symbols`` or one of the constants ``pi`` and ``E``;
FUNCTION is a key of ``functions`` (default :data:`FUNCTIONS`).

The sympy tree is built directly from ``sympy.Integer``, ``Rational``, ``Add``,
``Mul``, ``Pow``, ``floor`` (for ``//``) and the whitelisted function classes; the text is never passed
to ``eval``, ``exec``, ``sympify``, ``parse_expr`` or ``S(str)``.

Limits against resource exhaustion, each a named constant, checked on the text and
on every node as it is built, i.e. on the *folded* result (sympy folds
``(x**64)**64`` to ``x**4096`` and ``(1e70*x)**64`` to ``10**4480*x**64``):

- on the text: :data:`MAX_LENGTH` characters, :data:`MAX_DEPTH` nesting
  (parentheses, unary signs, powers), :data:`MAX_NUMBER_DIGITS` mantissa digits
  and :data:`MAX_DECIMAL_EXPONENT` for the ``e`` part of a literal;
- on the folded result: :data:`MAX_EXPONENT` for the magnitude of any numeric
  exponent, :data:`MAX_DEGREE` for the total degree of any polynomial part,
  :data:`MAX_RESULT_BITS` for the numerator and denominator of any exact number
  (checked before a literal power is computed, so ``((9**64)**64)**64`` is
  refused cheaply), :data:`MAX_MAGNITUDE_BITS` for the size of any constant
  (``1e308*x`` is refused: derivatives and sums of such numbers would overflow
  floats), :data:`MAX_NODES` for the size of the tree and
  :data:`MAX_EXPANDED_TERMS` for the number of monomials its polynomial
  expansion could have (``(x_1_1 + ... + x_8_1)**64`` is refused);
- the whole parse runs within the ambient budget's ``parse`` step
  (:mod:`bcast.theory.budget`).

Constants are decided exactly (:mod:`bcast.theory.constants`), never by a
float: each constant node must be provably real (``sqrt(-1)``, ``log(-1)``,
``(-8)**(1/3)`` and ``sqrt(atan(1e300) - pi/2)`` are refused: J and the gains
are real-valued) and provably nonzero or provably zero.  A provably zero
constant becomes the exact 0 (``sin(1)**2 + cos(1)**2 - 1`` parses to 0, so
``x_1_1/(sin(1)**2 + cos(1)**2 - 1)`` is a division by zero), and so does a
sum of terms whose constant coefficients of one symbolic part cancel
(``sin(1)**2*x_1_1 + cos(1)**2*x_1_1 - x_1_1`` parses to 0).  ``floor`` of a
constant is folded to its exact integer from a rigorous enclosure
(``floor(exp(1e10))`` is refused as too large instead of being evaluated to
4e9 digits).  A constant that cannot be decided within
:data:`bcast.theory.constants.MAX_PRECISION_BITS` bits and an exact proof is
refused.

Every rejection raises :class:`bcast.errors.InputError` with one line naming the
offending token or part and its 0-based character position.
"""
from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import NamedTuple

import sympy

from bcast.errors import InputError
from bcast.theory import constants
from bcast.theory.budget import Timeout, time_limit

#: Characters of the text.
MAX_LENGTH = 2000
#: Nesting of parentheses, unary signs and powers.
MAX_DEPTH = 50
#: |numeric exponent| of any power, after folding (``(x**64)**64 = x**4096`` is refused).
MAX_EXPONENT = 64
#: Total degree of any polynomial part of the folded result (``x**64*y**64`` has 128).
MAX_DEGREE = 128
#: Mantissa digits of a literal.
MAX_NUMBER_DIGITS = 60
#: |decimal exponent| of a literal (``1e330``).
MAX_DECIMAL_EXPONENT = 330
#: Bits of the numerator and of the denominator of any exact number (about 361 digits).
MAX_RESULT_BITS = 1200
#: |constant| <= 2**MAX_MAGNITUDE_BITS (about 1.3e154) for every constant of the folded result, so
#: Hessian entries and their sums stay far inside float range (2**1024).
MAX_MAGNITUDE_BITS = 512
#: Nodes of the folded expression tree.
MAX_NODES = 20000
#: Monomials the polynomial expansion of any part could have (``(x_1_1+...+x_400_1)**2`` has 80,200).
MAX_EXPANDED_TERMS = 100_000

FUNCTIONS: Mapping[str, object] = {
    "sqrt": sympy.sqrt,
    "exp": sympy.exp,
    "log": sympy.log,
    "Abs": sympy.Abs,
    "sin": sympy.sin,
    "cos": sympy.cos,
    "tan": sympy.tan,
    "atan": sympy.atan,
    "tanh": sympy.tanh,
    "floor": sympy.floor,
}

CONSTANTS: Mapping[str, sympy.Expr] = {"pi": sympy.pi, "E": sympy.E}

_NUMBER = re.compile(r"(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_OPERATORS = ("**", "//", "+", "-", "*", "/", "(", ")", ",")  # longest first
_UNDEFINED = (sympy.zoo, sympy.nan, sympy.oo, -sympy.oo)
# Characters people try from Python or other calculators, with a targeted hint.
_HINTS = {
    ".": "attribute access '.' is not allowed",
    "^": "'^' is not allowed (write powers as '**')",
    "[": "indexing '[' is not allowed",
    "]": "indexing ']' is not allowed",
    "'": "string quote \"'\" is not allowed",
    '"': "string quote '\"' is not allowed",
    "=": "'=' is not allowed",
    "%": "'%' is not allowed",
}


class Token(NamedTuple):
    kind: str  # "number", "name", "op", "end"
    text: str
    pos: int


def _tokenize(text: str) -> list[Token]:
    tokens: list[Token] = []
    pos = 0
    length = len(text)
    while pos < length:
        char = text[pos]
        if char.isspace():
            pos += 1
            continue
        match = _NUMBER.match(text, pos)
        if match:
            end = match.end()
            # "1.2.3", "2x" or "1e": a number glued to more number-ish text.
            if end < length and (text[end] == "." or text[end] == "_" or text[end].isalnum()):
                raise InputError(f"malformed number '{text[pos:end + 1]}' at position {pos}")
            tokens.append(Token("number", match.group(), pos))
            pos = end
            continue
        match = _NAME.match(text, pos)
        if match:
            tokens.append(Token("name", match.group(), pos))
            pos = match.end()
            continue
        for op in _OPERATORS:
            if text.startswith(op, pos):
                tokens.append(Token("op", op, pos))
                pos += len(op)
                break
        else:
            hint = _HINTS.get(char, f"character {char!r} is not allowed")
            raise InputError(f"{hint} at position {pos}")
    tokens.append(Token("end", "", length))
    return tokens


def _number(token: Token) -> sympy.Rational:
    """Exact value of a decimal literal, within the digit and exponent limits."""
    mantissa, _, exponent_text = token.text.lower().partition("e")
    whole, _, fraction = mantissa.partition(".")
    digits = (whole + fraction).lstrip("0") or "0"
    if len(digits) > MAX_NUMBER_DIGITS:
        raise InputError(
            f"number '{token.text[:20]}...' at position {token.pos} has more than "
            f"{MAX_NUMBER_DIGITS} digits"
        )
    exponent = int(exponent_text) if exponent_text else 0
    if abs(exponent) > MAX_DECIMAL_EXPONENT:
        raise InputError(
            f"number '{token.text}' at position {token.pos}: decimal exponent {exponent} "
            f"exceeds the limit {MAX_DECIMAL_EXPONENT}"
        )
    scale = exponent - len(fraction)
    value = int(digits)
    number = sympy.Integer(value * 10**scale) if scale >= 0 else sympy.Rational(value, 10**-scale)
    if abs(number.p) > (number.q << MAX_MAGNITUDE_BITS):
        raise InputError(f"number '{token.text}' at position {token.pos} exceeds the limit 2**{MAX_MAGNITUDE_BITS} "
                         "(about 1.3e154)")
    return number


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


class _Parser:
    def __init__(self, text: str, symbols: Mapping[str, sympy.Symbol], functions: Mapping[str, object]):
        self.tokens = _tokenize(text)
        self.index = 0
        self.depth = 0
        self.symbols = symbols
        self.functions = functions
        self.shapes: dict = {}  # node -> _Shape
        self.decided: dict = {}  # constant node -> its exact value (itself, or 0)

    # -- token helpers -------------------------------------------------------------
    @property
    def current(self) -> Token:
        return self.tokens[self.index]

    def advance(self) -> Token:
        token = self.tokens[self.index]
        self.index += 1
        return token

    def at_op(self, *ops: str) -> bool:
        return self.current.kind == "op" and self.current.text in ops

    def unexpected(self, expected: str) -> InputError:
        token = self.current
        if token.kind == "end":
            return InputError(f"unexpected end of expression at position {token.pos}, expected {expected}")
        if token.text == ",":
            return InputError(f"comma ',' is not allowed at position {token.pos} (functions take one argument)")
        if token.text == ")" and self.index > 0 and self.tokens[self.index - 1].text == "(":
            return InputError(f"empty parentheses '()' at position {token.pos - 1}")
        what = f"{token.kind} '{token.text}'" if token.kind != "op" else f"'{token.text}'"
        return InputError(f"unexpected {what} at position {token.pos}, expected {expected}")

    def enter(self, pos: int) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise InputError(f"nesting deeper than {MAX_DEPTH} levels at position {pos}")

    def leave(self) -> None:
        self.depth -= 1

    # -- limits and exact constants ---------------------------------------------
    def checked(self, value: sympy.Expr, token: Token, what: str) -> sympy.Expr:
        """``value`` within every limit, its constants decided; a proven-zero constant becomes 0."""
        if value in _UNDEFINED:
            raise InputError(f"{what} is undefined (division by zero or similar) at position {token.pos}")
        if value.is_Add and not value.is_number:
            value = self.cancel_zero_coefficients(value, token, what)
        if value.is_number and not value.is_Rational:
            value = self.constant(value, token, what)
        self.shape(value, token, what)
        return value

    def constant(self, value: sympy.Expr, token: Token, what: str) -> sympy.Expr:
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

    def cancel_zero_coefficients(self, value: sympy.Expr, token: Token, what: str) -> sympy.Expr:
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

    def shape(self, node: sympy.Expr, token: Token, what: str) -> _Shape:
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

    def floor(self, argument: sympy.Expr, token: Token, what: str) -> sympy.Expr:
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

    # -- grammar ---------------------------------------------------------------------
    def parse(self) -> sympy.Expr:
        if self.current.kind == "end":
            raise InputError("empty expression")
        value = self.expr()
        if self.at_op(")"):
            raise InputError(f"unbalanced parenthesis ')' at position {self.current.pos}")
        if self.current.kind != "end":
            raise self.unexpected("an operator or the end of the expression")
        return value

    def expr(self) -> sympy.Expr:
        terms = [self.term()]
        while self.at_op("+", "-"):
            op = self.advance()
            right = self.term()
            terms.append(self.checked(right if op.text == "+" else -right, op, f"'{op.text}'"))
        if len(terms) == 1:
            return terms[0]
        return self.checked(sympy.Add(*terms), self.tokens[self.index - 1], "sum")

    def term(self) -> sympy.Expr:
        value = self.unary()
        while self.at_op("*", "/", "//"):
            op = self.advance()
            right = self.unary()
            if op.text in ("/", "//"):
                if right == 0:
                    raise InputError(f"division by zero at position {op.pos}")
                right = self.checked(sympy.Pow(right, -1), op, f"'{op.text}'")
            value = self.checked(sympy.Mul(value, right), op, f"'{op.text}'")
            if op.text == "//":
                value = self.floor(value, op, "'//'")
        return value

    def unary(self) -> sympy.Expr:
        if self.at_op("+", "-"):
            op = self.advance()
            self.enter(op.pos)
            operand = self.unary()
            self.leave()
            return operand if op.text == "+" else self.checked(-operand, op, "unary '-'")
        return self.power()

    def power(self) -> sympy.Expr:
        base = self.primary()
        if not self.at_op("**"):
            return base
        op = self.advance()
        self.enter(op.pos)
        exponent = self.unary()
        self.leave()
        if exponent.is_Number:
            if abs(exponent) > MAX_EXPONENT:
                shown = str(exponent) if len(str(exponent)) <= 40 else str(exponent)[:37] + "..."
                raise InputError(f"exponent {shown} at position {op.pos} exceeds the limit {MAX_EXPONENT}")
            if base == 0 and exponent < 0:
                raise InputError(f"division by zero (0 to a negative power) at position {op.pos}")
            # Estimate the size of an exact literal power before sympy computes it.
            if isinstance(base, sympy.Rational) and _exact_bits(base) * abs(exponent) > MAX_RESULT_BITS:
                raise InputError(f"power at position {op.pos} gives a number larger than {MAX_RESULT_BITS} bits")
        return self.checked(sympy.Pow(base, exponent), op, "'**'")

    def primary(self) -> sympy.Expr:
        token = self.current
        if token.kind == "number":
            self.advance()
            return _number(token)
        if token.kind == "name":
            self.advance()
            if self.at_op("("):
                return self.call(token)
            if token.text in self.symbols:
                return self.symbols[token.text]
            if token.text in CONSTANTS:
                return CONSTANTS[token.text]
            if token.text in self.functions:
                raise InputError(f"function '{token.text}' at position {token.pos} must be called as {token.text}(...)")
            raise InputError(f"unknown name '{token.text}' at position {token.pos} in expression{self.known_names()}")
        if self.at_op("("):
            open_paren = self.advance()
            self.enter(open_paren.pos)
            value = self.expr()
            self.leave()
            if not self.at_op(")"):
                if self.current.kind == "end":
                    raise InputError(f"unbalanced parenthesis '(' at position {open_paren.pos}")
                raise self.unexpected("')'")
            self.advance()
            return value
        raise self.unexpected("a number, a name or '('")

    def call(self, name: Token) -> sympy.Expr:
        if name.text not in self.functions:
            raise InputError(
                f"unknown function '{name.text}' at position {name.pos}; allowed: {', '.join(self.functions)}"
            )
        open_paren = self.advance()
        self.enter(open_paren.pos)
        argument = self.expr()
        self.leave()
        if self.at_op(","):
            raise InputError(
                f"function '{name.text}' takes one argument, got ',' at position {self.current.pos}"
            )
        if not self.at_op(")"):
            if self.current.kind == "end":
                raise InputError(f"unbalanced parenthesis '(' at position {open_paren.pos}")
            raise self.unexpected("')'")
        self.advance()
        function = self.functions[name.text]
        if function is sympy.floor:
            return self.floor(argument, name, f"{name.text}(...)")
        return self.checked(function(argument), name, f"{name.text}(...)")

    def known_names(self) -> str:
        names = list(self.symbols)
        if not names:
            return "; no variables are defined"
        shown = ", ".join(names[:4]) + (f", ..., {names[-1]}" if len(names) > 4 else "")
        return f"; known names: {shown}, pi, E"


def parse_expression(
    text: str,
    symbols: Mapping[str, sympy.Symbol],
    *,
    functions: Mapping[str, object] = FUNCTIONS,
) -> sympy.Expr:
    """Parse ``text`` into a sympy expression over ``symbols`` (name -> Symbol).

    See the module docstring for the grammar and limits.  Raises
    :class:`~bcast.errors.InputError` with a one-line message naming the offending
    token and its position; also when the parse runs out of the ambient budget's
    ``parse`` step (:func:`bcast.theory.budget.use_budget`).
    """
    if not isinstance(text, str):
        raise InputError(f"expression must be text, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise InputError(f"expression longer than {MAX_LENGTH} characters ({len(text)})")
    try:
        with time_limit(step="parse") as limit:
            value = _Parser(text, symbols, functions).parse()
    except Timeout as timeout:
        if timeout.token is not limit:
            raise
        raise InputError(f"the expression could not be parsed within its budget ({timeout.reason}); simplify it, "
                         "or raise the budget (--budget SECONDS)") from None
    except RecursionError:
        raise InputError("the expression is nested too deeply to parse") from None
    if value.has(*_UNDEFINED):
        raise InputError("expression is undefined (it contains a division by zero or an infinity)")
    return value
