"""The written tree at a point whose coordinates lie in Q + Q pi, exactly: values in Q[pi].

Part of the trusted kernel.  An element of Q[pi] is an ``fmpq_poly`` p, read as p(pi).  pi is
transcendental, so p(pi) = 0 iff p is the zero polynomial, and the sign of a nonzero p(pi) is
decided by arb enclosures of pi at rising precision (:func:`sign`).  Supported, exactly: numbers,
pi, the variables, +, -, *, division by a nonzero rational, integer powers >= 0, and sin and cos
of s pi with 2 s an integer (values 0, 1, -1).  Anything else raises NotCertain: the caller then
has no exact value (periodic tasks' minimisers, such as x = 3 pi / 2 of sin(x), are what this
serves).
"""
from __future__ import annotations

from flint import arb, fmpq, fmpq_poly

from bcast.kernel.evaluate import fold
from bcast.kernel.reals import NotCertain, precision

__all__ = ["PI", "value_at", "sign", "coordinate", "ball"]

#: pi as an element of Q[pi].
PI = fmpq_poly([0, 1])
_BITS = (128, 512, 2048)


def coordinate(pair) -> fmpq_poly:
    """A coordinate given as [r, s] (exact rationals): r + s pi."""
    from bcast.kernel.core import Rejected, number

    if not (isinstance(pair, list) and len(pair) == 2):
        raise Rejected("a coordinate in Q + Q pi is a pair [r, s] of rationals: r + s pi")
    r, s = (number(v) for v in pair)
    return fmpq_poly([r, s])


def _rational(p: fmpq_poly):
    return p[0] if p.degree() <= 0 else None


def _multiple_of_half_pi(p: fmpq_poly):
    """s with p = s pi and 2 s an integer, else None."""
    if p.degree() > 1 or p[0] != 0:
        return None
    s = p[1]
    return s if (2 * s).q == 1 else None


def _trig(name: str, p: fmpq_poly) -> fmpq_poly:
    s = _multiple_of_half_pi(p)
    if s is None:
        raise NotCertain(f"{name} of an element of Q[pi] other than a multiple of pi/2")
    quarter = int((2 * s).p) % 4  # the argument is quarter * pi/2 modulo 2 pi
    table = {"sin": (0, 1, 0, -1), "cos": (1, 0, -1, 0)}[name]
    return fmpq_poly([table[quarter]])


def _eval(node, values) -> fmpq_poly:
    op = node.op
    if op == "num":
        return fmpq_poly([fmpq(node.value.numerator, node.value.denominator)])
    if op == "const":
        if node.value == "pi":
            return PI
        raise NotCertain(f"the constant {node.value} in Q[pi]")
    if op == "var":
        return values[node.value]
    args = [values[id(child)] if child.op != "var" else values[child.value] for child in node.args]
    if op == "add":
        return sum(args[1:], args[0])
    if op == "mul":
        total = args[0]
        for v in args[1:]:
            total = total * v
        return total
    if op == "neg":
        return -args[0]
    if op == "div":
        d = _rational(args[1])
        if d is None or d == 0:
            raise NotCertain("division by an element of Q[pi] that is not a nonzero rational")
        return args[0] * fmpq_poly([1 / d])
    if op == "pow":
        e = _rational(args[1])
        if e is None or e.q != 1 or e < 0 or e > 64:
            raise NotCertain("a power in Q[pi] other than an integer 0..64")
        return args[0] ** int(e.p)
    if op == "call" and node.value in ("sin", "cos") and len(args) == 1:
        return _trig(node.value, args[0])
    raise NotCertain(f"{node.value if op == 'call' else op} in Q[pi]")


def value_at(root, point: dict) -> fmpq_poly:
    """The tree at ``point`` (name -> fmpq_poly in pi), exactly; NotCertain where unsupported."""
    return fold(root, point, _eval)


def ball(p: fmpq_poly, bits: int = 128) -> arb:
    """An arb enclosure of p(pi)."""
    with precision(bits):
        pi = arb.pi()
        total = arb(0)
        for k in range(p.degree(), -1, -1):  # Horner
            total = total * pi + arb(p[k])
        return total


def sign(p: fmpq_poly) -> int:
    """The sign of p(pi), certain (pi is transcendental: a nonzero p has p(pi) != 0)."""
    if p == 0:
        return 0
    for bits in _BITS:
        enclosure = ball(p, bits)
        if enclosure > 0:
            return 1
        if enclosure < 0:
            return -1
    raise NotCertain("the sign of an element of Q[pi] at 2048 bits")  # pragma: no cover - coefficients of ~600 digits
