"""The only way user text becomes sympy: a whitelist tokenizer and recursive-descent parser.

Grammar (Python precedence; ``**`` is right-associative and binds tighter than
unary minus, so ``-x**2 == -(x**2)`` and ``2**-1`` is allowed)::

    expr    := term (("+" | "-") term)*
    term    := unary (("*" | "/" | "//") unary)*
    unary   := ("+" | "-") unary | power
    power   := primary ("**" unary)?
    primary := NUMBER | NAME | FUNCTION "(" expr ")" | "(" expr ")"

``a // b`` is floor division (Python's, and READING.md's integer division ``k/2``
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

Limits against resource exhaustion: :data:`MAX_LENGTH` characters,
:data:`MAX_DEPTH` nesting (parentheses, unary signs, powers),
:data:`MAX_NUMBER_DIGITS` mantissa digits and :data:`MAX_DECIMAL_EXPONENT` for the
``e`` part of a literal, :data:`MAX_EXPONENT` for the magnitude of any numeric
exponent after folding (so ``2**1000`` and ``2**64**64`` are refused), and
:data:`MAX_RESULT_BITS` for any exact number the folding produces (so
``((9**64)**64)**64`` is refused before it is computed).  Constants must be real:
``sqrt(-1)``, ``log(-1)`` and ``(-8)**(1/3)`` are refused (J and the gains are
real-valued).

Every rejection raises :class:`bcast.errors.InputError` with one line naming the
offending token or part and its 0-based character position.
"""
from __future__ import annotations

import re
from collections.abc import Mapping
from typing import NamedTuple

import sympy

from bcast.errors import InputError

MAX_LENGTH = 2000
MAX_DEPTH = 50
MAX_EXPONENT = 64
MAX_NUMBER_DIGITS = 60
MAX_DECIMAL_EXPONENT = 330
MAX_RESULT_BITS = 1200  # a little above float range (2**1024), so folding stays cheap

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
    if scale >= 0:
        return sympy.Integer(value * 10**scale)
    return sympy.Rational(value, 10**-scale)


def _exact_bits(value: sympy.Expr) -> int:
    if isinstance(value, sympy.Rational):
        return max(int(value.p).bit_length(), int(value.q).bit_length())
    return 0


def _is_real_number(value: sympy.Expr) -> bool:
    """A constant is accepted only when it is real (``sqrt(-1)``, ``log(-1)`` are refused)."""
    real = value.is_extended_real
    if real is None:  # undecided by the assumptions: decide from a 30-digit evaluation
        number = value.evalf(30)
        real = number.is_extended_real if number.is_Number else None
    return real is True


class _Parser:
    def __init__(self, text: str, symbols: Mapping[str, sympy.Symbol], functions: Mapping[str, object]):
        self.tokens = _tokenize(text)
        self.index = 0
        self.depth = 0
        self.symbols = symbols
        self.functions = functions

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

    @staticmethod
    def checked(value: sympy.Expr, token: Token, what: str) -> sympy.Expr:
        if value in _UNDEFINED:
            raise InputError(f"{what} is undefined (division by zero or similar) at position {token.pos}")
        if _exact_bits(value) > MAX_RESULT_BITS:
            raise InputError(f"{what} at position {token.pos} gives a number larger than {MAX_RESULT_BITS} bits")
        if value.is_number and not _is_real_number(value):
            raise InputError(f"{what} at position {token.pos} is not a real number ({sympy.sstr(value)[:40]})")
        return value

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
            terms.append(right if op.text == "+" else -right)
            self.checked(terms[-1], op, f"'{op.text}'")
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
                value = self.checked(sympy.floor(value), op, "'//'")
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
        return self.checked(self.functions[name.text](argument), name, f"{name.text}(...)")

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
    token and its position.
    """
    if not isinstance(text, str):
        raise InputError(f"expression must be text, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise InputError(f"expression longer than {MAX_LENGTH} characters ({len(text)})")
    value = _Parser(text, symbols, functions).parse()
    if value.has(*_UNDEFINED):
        raise InputError("expression is undefined (it contains a division by zero or an infinity)")
    return value
