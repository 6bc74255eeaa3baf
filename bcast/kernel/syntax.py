"""The whitelist parser: text becomes the tree of J *as written*, and nothing else.

Part of the trusted kernel (:mod:`bcast.kernel`): the only way user text becomes a tree, for the
kernel itself and (through :mod:`bcast.theory.parser`) for the searchers.  The tree is never
simplified: ``sqrt(x)**2`` stays a square of a square root, ``((x-1)**3-(x-1))/(x-1)`` stays a
quotient, so the kernel sees J's domain as written.

Grammar (Python precedence; ``**`` is right-associative and binds tighter than unary minus)::

    expr    := term (("+" | "-") term)*
    term    := unary (("*" | "/" | "//") unary)*
    unary   := ("+" | "-") unary | power
    power   := primary ("**" unary)?
    primary := NUMBER | NAME | NAME "(" args ")" | "(" expr ")"
    args    := expr ("," expr)*  |  INDEX "," expr  |  INDEX "<" INDEX "," expr   (sum, prod)

- NUMBER: an integer, decimal or exponent literal, kept as the exact Fraction of its decimal.
- NAME: a plain variable (``k`` of a gain schedule), ``pi``, ``E``; with robots (N, n):
  ``x_<i>_<d>`` (robot i's coordinate d), ``x_<i>`` (robot i's position, a vector of n
  coordinates), and with targets ``p_<i>_<d>``, ``p_<i>`` (numbers).  ``<i>`` is a literal
  1..N or an index bound by an enclosing ``sum``/``prod``.
- ``sum(i, BODY)``: BODY summed over i = 1..N; ``sum(i<j, BODY)`` over the pairs i < j;
  ``prod`` alike.  They are kept as written: the body is parsed **once**, as a *template* in which
  the bound robot's coordinates and target are the nodes ``xref`` / ``pref`` (``value`` =
  ``(index, d)``), under one ``sum`` / ``prod`` node whose ``value`` is its :class:`IndexSet`.  The
  parse is linear in the text and never expands N^2 terms.  :attr:`Tree.template` is that tree;
  :attr:`Tree.root` is its expansion term by term (computed on first use, exactly the tree the
  sum written out by hand gives, within :data:`MAX_TREE_NODES`), for the rules that read the whole
  tree; :func:`bcast.kernel.templates.written_sum` reads the written top-level sum, binders kept,
  for the rules that work per template.
- Vectors (``x_i``, ``p_i``, their sums, differences and scalar multiples) appear only inside
  ``norm2(v)`` = sum_d v_d**2 and ``norm(v)`` = sqrt(norm2(v)).
- Functions: :data:`FUNCTIONS` (``Abs``, ``Min``, ``Max`` are accepted for ``abs``, ``min``,
  ``max``; min and max take two or more arguments).

Nodes (:class:`Node`) are interned per parse: equal subtrees are one object.  ``op`` is one of
``num`` (``value`` a Fraction), ``const`` (``"pi"``/``"E"``), ``var`` (``value`` the name),
``add``, ``mul`` (n-ary), ``neg``, ``div``, ``floordiv`` (``a // b`` = floor(a / b)), ``pow``,
``call`` (``value`` the function); in templates also ``sum``/``prod`` (``args`` = the body),
``xref`` and ``pref``.  Limits (text length, nesting, literal digits and exponent, and the size of
the *expanded* tree, estimated before a sum is expanded) give one-line InputErrors naming the
position.
"""
from __future__ import annotations

import re
from fractions import Fraction
from functools import lru_cache
from typing import NamedTuple

from bcast.errors import InputError

__all__ = ["Node", "Tree", "IndexSet", "parse", "expand", "FUNCTIONS", "MAX_LENGTH", "MAX_DEPTH",
           "MAX_TREE_NODES"]

#: Characters of the text: a resource bound (the parse is linear in the text; a longer text also gets a
#: proportionally longer parse budget, bcast.theory.parser), far above a swarm's task written out term by
#: term (a 20-robot pairwise task is about 10,000 characters, a 63-robot one about 100,000).
MAX_LENGTH = 1_000_000
#: Nesting of parentheses, unary signs and powers.
MAX_DEPTH = 50
#: Mantissa digits of a literal, and |decimal exponent| of a literal.
MAX_NUMBER_DIGITS = 60
MAX_DECIMAL_EXPONENT = 330
#: Distinct nodes of the expanded tree (a 20-robot pairwise cost has a few thousand).
MAX_TREE_NODES = 200_000

#: Function name -> (canonical name, least arity, greatest arity or None).
FUNCTIONS = {
    "sqrt": ("sqrt", 1, 1), "exp": ("exp", 1, 1), "log": ("log", 1, 1), "log1p": ("log1p", 1, 1),
    "sin": ("sin", 1, 1), "cos": ("cos", 1, 1), "tan": ("tan", 1, 1), "atan": ("atan", 1, 1),
    "tanh": ("tanh", 1, 1), "sinh": ("sinh", 1, 1), "cosh": ("cosh", 1, 1), "softplus": ("softplus", 1, 1),
    "floor": ("floor", 1, 1), "abs": ("abs", 1, 1), "Abs": ("abs", 1, 1),
    "min": ("min", 2, None), "Min": ("min", 2, None), "max": ("max", 2, None), "Max": ("max", 2, None),
}
_VECTOR_FUNCTIONS = ("norm2", "norm")
_BINDERS = ("sum", "prod")
CONSTANTS = ("pi", "E")

_NUMBER = re.compile(r"(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_OPERATORS = ("**", "//", "+", "-", "*", "/", "(", ")", ",", "<")  # longest first
_INDEX = re.compile(r"[a-z]\Z")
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


def tokenize(text: str) -> list[Token]:
    """The tokens of ``text``; any character outside the grammar is refused with its position."""
    tokens: list[Token] = []
    pos, length = 0, len(text)
    while pos < length:
        char = text[pos]
        if char.isspace():
            pos += 1
            continue
        match = _NUMBER.match(text, pos)
        if match:
            end = match.end()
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
            raise InputError(f"{_HINTS.get(char, f'character {char!r} is not allowed')} at position {pos}")
    tokens.append(Token("end", "", length))
    return tokens


def literal(token: Token) -> Fraction:
    """The exact value of a decimal literal, within the digit and exponent limits."""
    mantissa, _, exponent_text = token.text.lower().partition("e")
    whole, _, fraction = mantissa.partition(".")
    digits = (whole + fraction).lstrip("0") or "0"
    if len(digits) > MAX_NUMBER_DIGITS:
        raise InputError(f"number '{token.text[:20]}...' at position {token.pos} has more than "
                         f"{MAX_NUMBER_DIGITS} digits")
    exponent = int(exponent_text) if exponent_text else 0
    if abs(exponent) > MAX_DECIMAL_EXPONENT:
        raise InputError(f"number '{token.text}' at position {token.pos}: decimal exponent {exponent} exceeds "
                         f"the limit {MAX_DECIMAL_EXPONENT}")
    return Fraction(int(digits)) * Fraction(10) ** (exponent - len(fraction))


class Node:
    """One node of the written tree (interned: equal subtrees are the same object)."""

    __slots__ = ("op", "args", "value", "pos", "_variables", "__weakref__")

    def __init__(self, op, args, value, pos):
        self.op, self.args, self.value, self.pos = op, args, value, pos
        self._variables = None

    def __repr__(self):
        return f"Node({self.op}, {self.value!r}, {len(self.args)} args)"

    def walk(self):
        """Every distinct node below and including this one, children before parents."""
        seen, order, stack = set(), [], [(self, False)]
        while stack:
            node, done = stack.pop()
            if done:
                order.append(node)
                continue
            if id(node) in seen:
                continue
            seen.add(id(node))
            stack.append((node, True))
            stack.extend((child, False) for child in reversed(node.args) if id(child) not in seen)
        return order

    def variables(self) -> frozenset:
        """The names of the variables the subtree mentions (computed once per node)."""
        if self._variables is None:
            for node in self.walk():
                if node._variables is None:
                    node._variables = frozenset([node.value]) if node.op == "var" else \
                        frozenset().union(*(child._variables for child in node.args))
        return self._variables


class IndexSet(NamedTuple):
    """The index set of a binder: ``kind`` "robots" (i = 1..N) or "pairs" (i < j), its bound names."""

    kind: str
    indices: tuple

    def size(self, N: int) -> int:
        """How many assignments (terms) the set has for N robots."""
        return N if self.kind == "robots" else N * (N - 1) // 2

    def assignments(self, N: int):
        """The assignments in the written order: (i,) for i = 1..N, or (i, j) for i < j, i-major."""
        if self.kind == "robots":
            return ((i,) for i in range(1, N + 1))
        return ((i, j) for i in range(1, N + 1) for j in range(i + 1, N + 1))


class Tree:
    """A parsed text: its ``template`` (sums kept), its expansion ``root``, and what it was parsed against.

    ``root`` is computed on first use (:func:`expand`) and raises InputError when the expansion
    would exceed :data:`MAX_TREE_NODES`; a text without ``sum``/``prod`` is its own expansion.
    """

    __slots__ = ("template", "text", "robots", "variables", "targets", "_root")

    def __init__(self, root, text, robots, variables, template=None, targets=None):
        self.template = root if template is None else template
        self.text, self.robots, self.variables, self.targets = text, robots, variables, targets
        self._root = root

    @property
    def root(self) -> Node:
        if self._root is None:
            self._root = expand(self.template, self.robots, self.targets)
        return self._root

    @property
    def structured(self) -> bool:
        """Whether the text keeps a sum or product over robots or pairs."""
        return any(node.op in _BINDERS for node in self.template.walk())

    def __repr__(self):
        return f"Tree({self.text[:40]!r}, robots={self.robots})"


class _Vector(tuple):
    """A robot-position-like vector of n scalar nodes (only inside norm2/norm)."""


class _Builder:
    def __init__(self):
        self.table: dict = {}

    def node(self, op, args=(), value=None, pos=0) -> Node:
        key = (op, tuple(id(a) for a in args), value if op != "num" else (value.numerator, value.denominator))
        found = self.table.get(key)
        if found is None:
            if len(self.table) >= MAX_TREE_NODES:
                raise InputError(f"the expanded expression has more than {MAX_TREE_NODES} distinct nodes "
                                 f"(at position {pos}); use fewer robots or a shorter body")
            found = self.table[key] = Node(op, tuple(args), value, pos)
        return found


class _Parser:
    def __init__(self, text, variables, robots, targets, functions):
        self.tokens = tokenize(text)
        self.index = 0
        self.depth = 0
        self.variables = frozenset(variables)
        self.robots = robots
        self.targets = targets
        self.functions = functions
        self.bound: set = set()  # the index names bound by enclosing binders
        self.build = _Builder()

    # -- tokens
    @property
    def current(self) -> Token:
        return self.tokens[self.index]

    def advance(self) -> Token:
        token = self.tokens[self.index]
        self.index += 1
        return token

    def at_op(self, *ops) -> bool:
        return self.current.kind == "op" and self.current.text in ops

    def expect(self, op: str, opened: Token | None = None) -> Token:
        if self.at_op(op):
            return self.advance()
        if opened is not None and self.current.kind == "end":
            raise InputError(f"unbalanced parenthesis '(' at position {opened.pos}")
        raise self.unexpected(f"'{op}'")

    def unexpected(self, expected: str) -> InputError:
        token = self.current
        if token.kind == "end":
            return InputError(f"unexpected end of expression at position {token.pos}, expected {expected}")
        if token.text == ")" and self.index > 0 and self.tokens[self.index - 1].text == "(":
            return InputError(f"empty parentheses '()' at position {token.pos - 1}")
        what = f"{token.kind} '{token.text}'" if token.kind != "op" else f"'{token.text}'"
        return InputError(f"unexpected {what} at position {token.pos}, expected {expected}")

    def enter(self, pos: int) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise InputError(f"nesting deeper than {MAX_DEPTH} levels at position {pos}")

    # -- values: a Node (scalar) or a _Vector
    def scalar(self, value, token: Token, what: str) -> Node:
        if isinstance(value, _Vector):
            raise InputError(f"{what} at position {token.pos} needs a number, got a vector (robot position); use "
                             "a coordinate such as x_i_1, or norm2(...)/norm(...)")
        return value

    def combine(self, op: str, left, right, token: Token):
        """``left op right`` for op in + - * /, componentwise where a vector is involved."""
        vectors = isinstance(left, _Vector), isinstance(right, _Vector)
        b = self.build
        if not any(vectors):
            if op == "+":
                return b.node("add", (left, right), pos=token.pos)
            if op == "-":
                return b.node("add", (left, b.node("neg", (right,), pos=token.pos)), pos=token.pos)
            if op == "*":
                return b.node("mul", (left, right), pos=token.pos)
            return b.node("div", (left, right), pos=token.pos)
        if op in "+-":
            if not all(vectors):
                raise InputError(f"'{op}' at position {token.pos} adds a number to a vector")
            if len(left) != len(right):
                raise InputError(f"'{op}' at position {token.pos}: vectors of different lengths")
            return _Vector(self.combine(op, u, v, token) for u, v in zip(left, right))
        if all(vectors):
            raise InputError(f"'{op}' at position {token.pos} multiplies two vectors (use norm2 for a squared length)")
        if op == "/" and vectors[1]:
            raise InputError(f"'/' at position {token.pos} divides by a vector")
        if vectors[0]:
            return _Vector(self.combine(op, u, right, token) for u in left)
        return _Vector(self.combine(op, left, v, token) for v in right)

    # -- grammar
    def parse(self) -> Node:
        if self.current.kind == "end":
            raise InputError("empty expression")
        value = self.expr()
        if self.at_op(")"):
            raise InputError(f"unbalanced parenthesis ')' at position {self.current.pos}")
        if self.current.kind != "end":
            raise self.unexpected("an operator or the end of the expression")
        return self.scalar(value, self.tokens[0], "the expression")

    def expr(self):
        value = self.term()
        while self.at_op("+", "-"):
            op = self.advance()
            value = self.combine(op.text, value, self.term(), op)
        return value

    def term(self):
        value = self.unary()
        while self.at_op("*", "/", "//"):
            op = self.advance()
            right = self.unary()
            if op.text == "//":
                value = self.build.node("floordiv", (self.scalar(value, op, "'//'"), self.scalar(right, op, "'//'")),
                                        pos=op.pos)
            else:
                value = self.combine(op.text, value, right, op)
        return value

    def unary(self):
        if self.at_op("+", "-"):
            op = self.advance()
            self.enter(op.pos)
            operand = self.unary()
            self.depth -= 1
            if op.text == "+":
                return operand
            if isinstance(operand, _Vector):
                return _Vector(self.build.node("neg", (u,), pos=op.pos) for u in operand)
            return self.build.node("neg", (operand,), pos=op.pos)
        return self.power()

    def power(self):
        base = self.primary()
        if not self.at_op("**"):
            return base
        op = self.advance()
        self.enter(op.pos)
        exponent = self.unary()
        self.depth -= 1
        return self.build.node("pow", (self.scalar(base, op, "'**'"), self.scalar(exponent, op, "'**'")), pos=op.pos)

    def primary(self):
        token = self.current
        if token.kind == "number":
            self.advance()
            return self.build.node("num", value=literal(token), pos=token.pos)
        if token.kind == "name":
            self.advance()
            if self.at_op("("):
                return self.call(token)
            return self.name(token)
        if self.at_op("("):
            opened = self.advance()
            self.enter(opened.pos)
            value = self.expr()
            self.depth -= 1
            if not self.at_op(")"):
                if self.current.kind == "end":
                    raise InputError(f"unbalanced parenthesis '(' at position {opened.pos}")
                raise self.unexpected("')'")
            self.advance()
            return value
        if token.text == ",":
            raise InputError(f"comma ',' is not allowed at position {token.pos}")
        raise self.unexpected("a number, a name or '('")

    # -- names
    def robot(self, part: str, token: Token):
        """A robot number 1..N, a bound index name (a template's robot), or None."""
        if part in self.bound:
            return part
        if part.isdigit() and part[0] != "0":
            number = int(part)
            return number if number <= self.robots[0] else None
        return None

    def name(self, token: Token):
        text = token.text
        b = self.build
        if text in self.variables:
            return b.node("var", value=text, pos=token.pos)
        if text in CONSTANTS:
            return b.node("const", value=text, pos=token.pos)
        if text in self.functions or text in _VECTOR_FUNCTIONS or text in _BINDERS:
            raise InputError(f"function '{text}' at position {token.pos} must be called as {text}(...)")
        parts = text.split("_")
        if self.robots is not None and parts[0] in ("x", "p") and len(parts) in (2, 3):
            N, n = self.robots
            i = self.robot(parts[1], token)
            d = None
            if len(parts) == 3:
                d = int(parts[2]) if parts[2].isdigit() and parts[2][0] != "0" and int(parts[2]) <= n else None
            if i is not None and (len(parts) == 2 or d is not None):
                if parts[0] == "p" and self.targets is None:
                    raise InputError(f"'{text}' at position {token.pos} is a target coordinate, but no targets were "
                                     "given (--targets, or targets= in Python)")
                coordinates = range(1, n + 1) if d is None else (d,)
                if isinstance(i, str):  # a bound index: the template's robot
                    nodes = [b.node("xref" if parts[0] == "x" else "pref", value=(i, c), pos=token.pos)
                             for c in coordinates]
                else:
                    nodes = [b.node("var", value=f"x_{i}_{c}", pos=token.pos) if parts[0] == "x" else
                             b.node("num", value=self.targets[i - 1][c - 1], pos=token.pos) for c in coordinates]
                return _Vector(nodes) if d is None else nodes[0]
        raise InputError(f"unknown name '{text}' at position {token.pos} in expression{self.known_names()}")

    def known_names(self) -> str:
        names = sorted(self.variables)
        if self.robots is not None:
            N, n = self.robots
            names = list(dict.fromkeys(["x_1_1", f"x_{N}_{n}"])) + names
            if self.targets is not None:
                names.append("p_1_1")
        if self.bound:
            names += sorted(self.bound)
        if not names:
            return "; no variables are defined"
        return f"; known names: {', '.join(names[:5])}{', ...' if len(names) > 5 else ''}, pi, E"

    # -- calls
    def arguments(self, name: Token) -> list:
        opened = self.expect("(")
        self.enter(opened.pos)
        values = [self.expr()]
        while self.at_op(","):
            self.advance()
            values.append(self.expr())
        self.depth -= 1
        self.expect(")", opened)
        return values

    def call(self, name: Token):
        text = name.text
        if text in _BINDERS:
            return self.binder(name)
        if text in _VECTOR_FUNCTIONS:
            (argument,) = self.single(name)
            vector = argument if isinstance(argument, _Vector) else _Vector((argument,))
            b = self.build
            two = b.node("num", value=Fraction(2), pos=name.pos)
            squares = [b.node("pow", (u, two), pos=name.pos) for u in vector]
            total = squares[0] if len(squares) == 1 else b.node("add", tuple(squares), pos=name.pos)
            return total if text == "norm2" else b.node("call", (total,), "sqrt", pos=name.pos)
        if text not in self.functions:
            allowed = ", ".join(sorted({v[0] for v in self.functions.values()} | set(_VECTOR_FUNCTIONS)
                                       | set(_BINDERS)))
            raise InputError(f"unknown function '{text}' at position {name.pos}; allowed: {allowed}")
        canonical, least, most = self.functions[text]
        values = self.arguments(name)
        if len(values) < least or (most is not None and len(values) > most):
            wanted = f"{least}" if least == most else f"at least {least}"
            raise InputError(f"function '{text}' at position {name.pos} takes {wanted} argument"
                             f"{'s' if least != 1 or most is None else ''}, got {len(values)}")
        args = tuple(self.scalar(v, name, f"{text}(...)") for v in values)
        return self.build.node("call", args, canonical, pos=name.pos)

    def single(self, name: Token) -> list:
        values = self.arguments(name)
        if len(values) != 1:
            raise InputError(f"function '{name.text}' at position {name.pos} takes 1 argument, got {len(values)}")
        return values

    def binder(self, name: Token):
        """sum/prod over robots (i) or pairs (i<j): the body parsed once, as a template."""
        if self.robots is None:
            raise InputError(f"'{name.text}' at position {name.pos} sums over robots; it needs a task with robots")
        opened = self.expect("(")
        self.enter(opened.pos)
        indices = [self.index_name()]
        if self.at_op("<"):
            self.advance()
            indices.append(self.index_name())
        if not self.at_op(","):
            raise self.unexpected(f"',' after the index of {name.text}(...)")
        self.advance()
        body = self.scalar(self.expr(), name, f"the body of {name.text}(...)")
        self.bound.difference_update(indices)
        self.depth -= 1
        self.expect(")", opened)
        index_set = IndexSet("robots" if len(indices) == 1 else "pairs", tuple(indices))
        return self.build.node(name.text, (body,), index_set, pos=name.pos)

    def index_name(self) -> str:
        token = self.current
        if token.kind != "name" or not _INDEX.match(token.text) or token.text in self.variables \
                or token.text in ("x", "p", "e") or token.text in CONSTANTS:
            raise InputError(f"expected an index (one lower-case letter such as i or j) at position {token.pos}")
        if token.text in self.bound:
            raise InputError(f"index '{token.text}' at position {token.pos} is already bound by an enclosing sum")
        self.advance()
        self.bound.add(token.text)
        return token.text


def _free_indices(root: Node) -> dict:
    """id(node) -> the bound index names the subtree refers to (free in it)."""
    free: dict = {}
    for node in root.walk():
        if node.op in ("xref", "pref"):
            free[id(node)] = frozenset((node.value[0],))
        elif node.op in _BINDERS:
            free[id(node)] = free[id(node.args[0])] - frozenset(node.value.indices)
        else:
            free[id(node)] = frozenset().union(*(free[id(child)] for child in node.args))
    return free


def expanded_size(root: Node, N: int) -> int:
    """An upper estimate of the nodes of the expansion of ``root`` (before anything is expanded)."""
    sizes: dict = {}
    for node in root.walk():
        own = 1 + sum(sizes[id(child)] for child in node.args)
        if node.op in _BINDERS:
            own = 1 + sizes[id(node.args[0])] * max(node.value.size(N), 1)
        sizes[id(node)] = own
    return sizes[id(root)]


def expand(template: Node, robots, targets) -> Node:
    """The template's sums and products written out term by term (the tree of the expanded text).

    The expansion is the tree the parser gives for the same sum written out by hand: a binder
    over m assignments becomes its body with the index replaced, one term per assignment in the
    written order (the term itself when m = 1; 0 for an empty sum, 1 for an empty product).
    Raises InputError (one line) when it would exceed :data:`MAX_TREE_NODES`.
    """
    if not any(node.op in _BINDERS for node in template.walk()):
        return template
    N = robots[0]
    estimate = expanded_size(template, N)
    if estimate > MAX_TREE_NODES * 8:  # interning shares subtrees, so only a large excess refuses early
        raise InputError(f"the sums would expand to about {estimate} nodes (limit {MAX_TREE_NODES}); this needs the "
                         "rules that work per template")
    free = _free_indices(template)
    build = _Builder()
    done: dict = {}

    def instance(node: Node, env: dict) -> Node:
        key = (id(node), tuple(sorted((i, env[i]) for i in free[id(node)])))
        found = done.get(key)
        if found is not None:
            return found
        op = node.op
        if op == "xref":
            result = build.node("var", value=f"x_{env[node.value[0]]}_{node.value[1]}", pos=node.pos)
        elif op == "pref":
            result = build.node("num", value=targets[env[node.value[0]] - 1][node.value[1] - 1], pos=node.pos)
        elif op in _BINDERS:
            index_set = node.value
            terms = [instance(node.args[0], {**env, **dict(zip(index_set.indices, values))})
                     for values in index_set.assignments(N)]
            kind = "add" if op == "sum" else "mul"
            if not terms:
                result = build.node("num", value=Fraction(0 if kind == "add" else 1), pos=node.pos)
            else:
                result = terms[0] if len(terms) == 1 else build.node(kind, tuple(terms), pos=node.pos)
        else:
            result = build.node(op, tuple(instance(child, env) for child in node.args), node.value, pos=node.pos)
        done[key] = result
        return result

    try:
        return instance(template, {})
    except RecursionError:
        raise InputError("the expression is nested too deeply to expand") from None


def parse(text: str, *, variables=(), robots=None, targets=None, functions=None) -> Tree:
    """The written tree of ``text`` (see :func:`_parse`); the same arguments give the same (immutable) tree."""
    key_targets = None if targets is None else tuple(tuple(Fraction(v) for v in row) for row in targets)
    key_functions = None if functions is None else tuple(sorted(set(functions)))
    return _cached(text, tuple(sorted(frozenset(variables))), None if robots is None else tuple(robots), key_targets,
                   key_functions)


@lru_cache(maxsize=32)
def _cached(text, variables, robots, targets, functions) -> Tree:
    return _parse(text, variables=variables, robots=robots, targets=targets, functions=functions)


def _parse(text: str, *, variables=(), robots=None, targets=None, functions=None) -> Tree:
    """The written tree of ``text`` (see the module docstring).

    Parameters
    ----------
    text : str
        The expression.
    variables : iterable of str
        Plain variable names (``("k",)`` for a gain schedule; the names of ``x_<i>_<d>`` when no
        ``robots`` are given).
    robots : (N, n) or None
        Enables ``x_<i>_<d>``, ``x_<i>``, ``sum``/``prod`` over robots and pairs.
    targets : sequence of N rows of n Fractions, or None
        The numbers ``p_<i>_<d>``.
    functions : iterable of str or None
        A subset of :data:`FUNCTIONS` to allow (None: all).
    """
    if not isinstance(text, str):
        raise InputError(f"expression must be text, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise InputError(f"expression longer than {MAX_LENGTH} characters ({len(text)})")
    allowed = FUNCTIONS if functions is None else {k: v for k, v in FUNCTIONS.items() if k in set(functions)}
    if targets is not None:
        targets = tuple(tuple(Fraction(v) for v in row) for row in targets)
    robots = None if robots is None else (int(robots[0]), int(robots[1]))
    parser = _Parser(text, variables, robots, targets, allowed)
    try:
        root = parser.parse()
    except RecursionError:
        raise InputError("the expression is nested too deeply to parse") from None
    return Tree(None, text, robots, tuple(sorted(frozenset(variables))), template=root, targets=targets)
