"""Evaluating the written tree: at a point (exactly where it can be), and over a box with derivatives.

Part of the trusted kernel.  No sympy: the tree is walked node by node (:mod:`.syntax`).

- :func:`at_point`: J at a rational point, as an exact ``fmpq`` where every operation is exact
  (rational arithmetic, integer powers, perfect-square roots, ``exp(0)``, ``log(1)``, ``sin(0)``
  ...), else as an arb ball.  A node whose argument is *provably* outside its domain (a divisor
  that is exactly 0, the log of a number <= 0, the square root of a negative number, a
  non-integer power of a negative number) raises :class:`Undefined` naming the node; a doubt
  (a ball that contains 0) raises :class:`~.reals.NotCertain`.
- :func:`jets`: J, its gradient and its Hessian enclosed over a box (a dict name -> Iv, with
  infinite ends allowed), by forward-mode differentiation on intervals: each node's jet is
  (value, {variable: d/dv}, {(v, w): d2/dvdw}) over the variables it depends on.  Every node
  must be C^2 on an open set around the box (each atom's ``smooth`` test), else NotCertain: so a
  returned jet also proves that J is C^2 on the box.  ``order=0`` encloses values only and asks
  only that each node be defined.
"""
from __future__ import annotations

from flint import arb, fmpq, fmpz

from bcast.kernel.reals import ATOMS, Iv, NotCertain, exact_arb, ipow, power_range

__all__ = ["Undefined", "at_point", "constant", "jets", "Jet", "exact_exponent"]


class Undefined(ArithmeticError):
    """The written tree is not defined at the point: ``node`` is where, ``reason`` why."""

    def __init__(self, node, reason: str):
        super().__init__(reason)
        self.node, self.reason = node, reason


# ------------------------------------------------------------------ at a point


def _is_zero(v) -> bool:
    return isinstance(v, fmpq) and v == 0


def _ball(v) -> arb:
    return exact_arb(v)


def _sign(v, node) -> int:
    """-1, 0 or 1, decided exactly or by a ball that excludes 0; else NotCertain."""
    if isinstance(v, fmpq):
        return (v > 0) - (v < 0)
    if v > 0:
        return 1
    if v < 0:
        return -1
    raise NotCertain(f"the sign of a value near {v.mid().str(5)} is not decided")


def _root(q: fmpq, k: int):
    """The exact k-th root of a rational >= 0 when it is rational, else None."""
    roots = []
    for part in (q.p, q.q):
        r = fmpz(part).root(k)
        if r ** k != part:
            return None
        roots.append(r)
    return fmpq(roots[0], roots[1])


def exact_exponent(node, env=None):
    """The exponent of a power as an exact fmpq when its subtree is a rational constant, else None."""
    if node.variables():
        return None
    value = constant(node)
    return value if isinstance(value, fmpq) else None


_EXACT_AT_ZERO = {"exp": 1, "log1p": 0, "sin": 0, "cos": 1, "tan": 0, "atan": 0, "tanh": 0, "sinh": 0, "cosh": 1}


def _call(node, args):
    name = node.value
    if name in ("min", "max"):
        best = args[0]
        for v in args[1:]:
            s = _sign(_sub(v, best), node)
            if (s > 0 and name == "max") or (s < 0 and name == "min"):
                best = v
        return best
    (u,) = args
    if name == "abs":
        return u if _sign(u, node) >= 0 else _neg(u)
    if name == "floor":
        if isinstance(u, fmpq):
            return fmpq(u.p // u.q)
        low, high = u.lower().floor(), u.upper().floor()
        if low == high and not u.upper().is_integer():
            return fmpq(int(low.unique_fmpz()))
        raise NotCertain("floor of a value near an integer")
    if name == "sqrt":
        if _sign(u, node) < 0:
            raise Undefined(node, "the square root of a negative number")
        if isinstance(u, fmpq):
            exact = _root(u, 2)
            if exact is not None:
                return exact
        return _ball(u).sqrt()
    if name in ("log", "log1p"):
        shifted = u if name == "log" else _add(u, fmpq(1))
        if _sign(shifted, node) <= 0:
            raise Undefined(node, f"{name} of a number {'<= 0' if name == 'log' else '<= -1'}")
        if isinstance(u, fmpq) and shifted == 1:
            return fmpq(0)
        return _ball(shifted).log()
    if name == "tan":
        c = _ball(u).cos()
        if isinstance(u, fmpq) and u == 0:
            return fmpq(0)
        if not (c > 0 or c < 0):
            raise NotCertain("tan near a pole")
        return _ball(u).tan()
    if isinstance(u, fmpq) and u == 0 and name in _EXACT_AT_ZERO:
        return fmpq(_EXACT_AT_ZERO[name])
    value = ATOMS[name].at(_ball(u))
    if not value.is_finite():
        raise NotCertain(f"{name} of a number too large to enclose")
    return value


def _add(a, b):
    if isinstance(a, fmpq) and isinstance(b, fmpq):
        return a + b
    return _ball(a) + _ball(b)


def _sub(a, b):
    return _add(a, _neg(b))


def _neg(a):
    return -a


def _mul(a, b):
    if isinstance(a, fmpq) and isinstance(b, fmpq):
        return a * b
    if _is_zero(a) or _is_zero(b):
        return fmpq(0)
    return _ball(a) * _ball(b)


def _div(node, a, b):
    if _is_zero(b):
        raise Undefined(node, "a division by exactly 0")
    if isinstance(a, fmpq) and isinstance(b, fmpq):
        return a / b
    _sign(b, node)  # NotCertain when the divisor's ball contains 0
    return _ball(a) / _ball(b)


def _pow(node, base, exponent):
    e = exponent if isinstance(exponent, fmpq) else None
    if e is not None and e.q == 1:
        k = int(e.p)
        if k < 0 and _is_zero(base):
            raise Undefined(node, "0 to a negative power")
        if isinstance(base, fmpq):
            return base ** k
        if k < 0:
            _sign(base, node)
        return ipow(_ball(base), k)
    s = _sign(base, node)
    if s < 0:
        raise Undefined(node, "a non-integer power of a negative number")
    if s == 0:
        positive = _sign(exponent, node)
        if positive <= 0:
            raise Undefined(node, "0 to a power <= 0")
        return fmpq(0)
    if e is not None and isinstance(base, fmpq):
        root = _root(base, int(e.q))
        if root is not None:
            return root ** int(e.p)
    value = _ball(base) ** _ball(exponent)
    if not value.is_finite():
        raise NotCertain("a power too large to enclose")
    return value


def _eval(node, value):
    op = node.op
    if op == "num":
        return fmpq(node.value.numerator, node.value.denominator)
    if op == "const":
        return arb.pi() if node.value == "pi" else arb.const_e()
    if op == "var":
        return value[node.value]
    args = [value[id(child)] if child.op != "var" else value[child.value] for child in node.args]
    if op == "add":
        total = args[0]
        for v in args[1:]:
            total = _add(total, v)
        return total
    if op == "mul":
        total = args[0]
        for v in args[1:]:
            total = _mul(total, v)
        return total
    if op == "neg":
        return _neg(args[0])
    if op == "div":
        return _div(node, args[0], args[1])
    if op == "floordiv":
        return _call(_FloorNode(node), [_div(node, args[0], args[1])])
    if op == "pow":
        return _pow(node, args[0], args[1])
    return _call(node, args)


class _FloorNode:
    """floor applied for ``a // b`` (the node for messages is the floordiv itself)."""

    value = "floor"

    def __init__(self, node):
        self.node = node


def at_point(root, point: dict):
    """J (the tree at ``root``) at ``point`` (name -> fmpq): an exact fmpq or an arb ball.

    Raises :class:`Undefined` where the written tree is provably undefined, NotCertain on a doubt.
    """
    return fold(root, point, _eval)


def fold(root, point: dict, step):
    """The tree bottom-up from the variables' values in ``point``: ``step(node, values)`` gives each
    other node's value from its children's (``values``: name -> value and id(node) -> value)."""
    values = dict(point)
    for node in root.walk():
        if node.op == "var":
            if node.value not in values:
                raise NotCertain(f"no value for {node.value}")
            continue
        values[id(node)] = step(node, values)
    return values[root.value] if root.op == "var" else values[id(root)]


_CONSTANTS: dict = {}


def constant(node):
    """The value of a subtree without variables (exact where it can be); memoised per node."""
    key = id(node)
    if key not in _CONSTANTS or _CONSTANTS[key][0] is not node:
        if len(_CONSTANTS) > 100_000:
            _CONSTANTS.clear()
        _CONSTANTS[key] = (node, at_point(node, {}))
    return _CONSTANTS[key][1]


# ------------------------------------------------------------------ over a box, with derivatives


class Jet:
    """Enclosures of a node's value, gradient and Hessian over a box (sparse, by variable name)."""

    __slots__ = ("value", "grad", "hess")

    def __init__(self, value: Iv, grad=None, hess=None):
        self.value, self.grad, self.hess = value, grad or {}, hess or {}


def _key(a, b):
    return (a, b) if a <= b else (b, a)


def _jet_add(a: Jet, b: Jet) -> Jet:
    grad, hess = dict(a.grad), dict(a.hess)
    for k, v in b.grad.items():
        grad[k] = grad[k] + v if k in grad else v
    for k, v in b.hess.items():
        hess[k] = hess[k] + v if k in hess else v
    return Jet(a.value + b.value, grad, hess)


def _jet_scale(a: Jet, c: Iv) -> Jet:
    return Jet(a.value * c, {k: v * c for k, v in a.grad.items()}, {k: v * c for k, v in a.hess.items()})


def _jet_mul(a: Jet, b: Jet, order: int) -> Jet:
    value = a.value * b.value
    if order == 0:
        return Jet(value)
    if not a.grad and not a.hess:
        return _jet_scale(b, a.value).with_value(value)
    if not b.grad and not b.hess:
        return _jet_scale(a, b.value).with_value(value)
    grad = {}
    for k, v in a.grad.items():
        grad[k] = v * b.value
    for k, v in b.grad.items():
        grad[k] = grad[k] + a.value * v if k in grad else a.value * v
    hess = {}
    if order >= 2:
        for k, v in a.hess.items():
            hess[k] = v * b.value
        for k, v in b.hess.items():
            hess[k] = hess[k] + a.value * v if k in hess else a.value * v
        for i, gi in a.grad.items():
            for j, gj in b.grad.items():
                key = _key(i, j)
                term = gi * gj if i != j else (gi * gj).scale(2)
                hess[key] = hess[key] + term if key in hess else term
    return Jet(value, grad, hess)


def _with_value(self, value):
    return Jet(value, self.grad, self.hess)


Jet.with_value = _with_value


def _chain(u: Jet, f0: Iv, f1: Iv, f2: Iv, order: int) -> Jet:
    """f(u): value f0, gradient f1 u', Hessian f2 u' u'^T + f1 u''."""
    if order == 0:
        return Jet(f0)
    grad = {k: f1 * v for k, v in u.grad.items()}
    hess = {}
    if order >= 2:
        hess = {k: f1 * v for k, v in u.hess.items()}
        items = list(u.grad.items())
        for x, (i, gi) in enumerate(items):
            for j, gj in items[x:]:
                key = _key(i, j)
                term = f2 * (gi.square() if i == j else gi * gj)
                hess[key] = hess[key] + term if key in hess else term
    return Jet(f0, grad, hess)


def _atom(name: str, u: Jet, order: int) -> Jet:
    atom = ATOMS[name]
    if not atom.domain(u.value):
        raise NotCertain(f"{name} may be undefined on the box")
    constant_arg = not u.grad and not u.hess
    if order == 0 or constant_arg:
        return Jet(atom.ranges[0](u.value))
    if not atom.smooth(u.value):
        raise NotCertain(f"{name} may not be C^2 on the box")
    return _chain(u, atom.ranges[0](u.value), atom.ranges[1](u.value), atom.ranges[2](u.value), order)


def _power(u: Jet, c: fmpq, order: int) -> Jet:
    if order == 0 or (not u.grad and not u.hess):
        return Jet(power_range(u.value, c, 0))
    if c.q != 1 and not u.value.lo > 0 and c < 2:
        raise NotCertain("a non-integer power may not be C^2 where its base is 0")
    if c.q != 1 and not u.value.lo > 0:
        raise NotCertain("a non-integer power of a base that may be 0")
    return _chain(u, power_range(u.value, c, 0), power_range(u.value, c, 1), power_range(u.value, c, 2), order)


def _minmax(name: str, jets_: list) -> Jet:
    """min/max where one argument is strictly below/above all others over the box (else a kink may lie inside)."""
    for index, candidate in enumerate(jets_):
        others = [j for k, j in enumerate(jets_) if k != index]
        if name == "max" and all(candidate.value.lo > o.value.hi for o in others):
            return candidate
        if name == "min" and all(candidate.value.hi < o.value.lo for o in others):
            return candidate
    raise NotCertain(f"{name}: no argument dominates on the box (a kink may lie inside)")


def _minmax_value(name: str, jets_: list) -> Jet:
    lo = [j.value.lo for j in jets_]
    hi = [j.value.hi for j in jets_]
    pick = (lambda xs: min(xs)) if name == "min" else (lambda xs: max(xs))
    return Jet(Iv(pick(lo), pick(hi)))


def jets(root, box: dict, order: int = 2) -> Jet:
    """The jet of the tree at ``root`` over ``box`` (name -> Iv); see the module docstring."""
    done: dict = {}
    for node in root.walk():
        done[id(node)] = _jet(node, done, box, order)
    return done[id(root)]


def _jet(node, done, box, order) -> Jet:
    op = node.op
    if op == "num" or op == "const":
        return Jet(Iv.point(constant(node)))
    if op == "var":
        if node.value not in box:
            raise NotCertain(f"no range for {node.value}")
        one = Iv(arb(1), arb(1))
        return Jet(box[node.value], {node.value: one} if order else {})
    args = [done[id(child)] for child in node.args]
    if op == "add":
        total = args[0]
        for a in args[1:]:
            total = _jet_add(total, a)
        return total
    if op == "neg":
        return _jet_scale(args[0], Iv(arb(-1), arb(-1)))
    if op == "mul":
        total = args[0]
        for a in args[1:]:
            total = _jet_mul(total, a, order)
        return total
    if op in ("div", "floordiv"):
        if not args[1].value.excludes_zero():
            raise NotCertain("a divisor's enclosure contains 0")
        quotient = _jet_mul(args[0], _power(args[1], fmpq(-1), order), order)
        return quotient if op == "div" else _atom("floor", quotient, order)
    if op == "pow":
        c = exact_exponent(node.args[1])
        if c is not None:
            return _power(args[0], c, order)
        # u**w = exp(w log u): u > 0 on the box
        return _atom("exp", _jet_mul(args[1], _atom("log", args[0], order), order), order)
    if op == "call":
        if node.value in ("min", "max"):
            return _minmax_value(node.value, args) if order == 0 else _minmax(node.value, args)
        return _atom(node.value, args[0], order)
    raise AssertionError(f"unknown node {op}")  # pragma: no cover
