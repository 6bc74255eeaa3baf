"""Values of the written tree along a sequence x_m = q + m^r v, m = 1, 2, ..., exactly in m (r = 1: arithmetic).

Part of the trusted kernel.  The coordinates of q and v lie in Q[sigma], sigma = sqrt(pi) (an
element is a list of rationals c_0, c_1, ...: sum_j c_j sigma^j; sigma is transcendental, so an
element is 0 iff all its c_j are).  Along the sequence every node of the supported kinds is an
**exp-polynomial in m**: a finite sum of c * m^k * e^(beta m) (k rational, beta in Q[sigma],
c in Q[sigma] exactly or a ball), equal to the node's value at x_m for *every* integer m >= 1:

- a polynomial node is a polynomial in m^r with coefficients in Q[sigma] (exact; r is a rational
  0 < r <= 1, so that exp(x^2) along x_m = m^(1/2) is e^m);
- exp(w) for w = w0 + w1 m with w1 exact is e^(w0) e^(w1 m);
  cosh, sinh of such a w are sums of two exponentials;
- sin(w), cos(w) for an exact polynomial w(m) = w0 + sum_k c_k m^k whose c_k (k >= 1) are all
  integer multiples of 2 pi = 2 sigma^2: then w(m) - w0 is in 2 pi Z, so sin(w(m)) = sin(w0);
- products and sums; the reciprocal and the rational powers of a single term c m^k e^(beta m)
  with c != 0 (c > 0 for a non-integer power): it never vanishes for m >= 1;
- any other atom of an argument that does not depend on m, by its ball (where it is C^2).

Every operation is C^infinity where it is applied (a divisor and a non-integer power's base never
vanish on the sequence), so J's terms computed this way are C^2 around every x_m, and the
forward-mode derivatives give their Hessian entries at x_m, also exp-polynomials in m.
:func:`dominant` names the term that dominates as m -> oo, when the comparison is certain.
"""
from __future__ import annotations

from flint import arb, fmpq, fmpq_poly

from bcast.kernel.core import Rejected, number
from bcast.kernel.evaluate import constant, exact_exponent
from bcast.kernel.reals import ATOMS, Iv, NotCertain

__all__ = ["Seq", "along_sequence", "dominant", "grows", "qs", "qs_text"]

#: Terms of one exp-polynomial.
MAX_TERMS = 2000


def _sigma() -> arb:
    return arb.pi().sqrt()



def qs(values) -> fmpq_poly:
    """An element of Q[sigma] from its list of rational texts (or one text)."""
    if isinstance(values, str):
        values = [values]
    if not (isinstance(values, list) and 1 <= len(values) <= 8):
        raise Rejected("an element of Q[sqrt(pi)] is a list of 1..8 rationals")
    return fmpq_poly([number(v) for v in values])


def qs_text(p: fmpq_poly) -> str:
    words = {0: "", 1: "*sqrt(pi)", 2: "*pi"}
    parts = []
    for j, c in enumerate(p.coeffs()):
        if c != 0:
            parts.append(f"{c}{words.get(j, f'*pi^({j}/2)')}")
    return " + ".join(parts) or "0"


def _ball(c) -> arb:
    if isinstance(c, arb):
        return c
    total = arb(0)
    s = _sigma()
    for coefficient in reversed(c.coeffs()):
        total = total * s + arb(coefficient)
    return total


def _c_add(x, y):
    return x + y if isinstance(x, fmpq_poly) and isinstance(y, fmpq_poly) else _ball(x) + _ball(y)


def _c_mul(x, y):
    return x * y if isinstance(x, fmpq_poly) and isinstance(y, fmpq_poly) else _ball(x) * _ball(y)


def _c_zero(x) -> bool:
    return x == 0 if isinstance(x, fmpq_poly) else (x.is_exact() and x == 0)


def _c_sign(x) -> int:
    """The sign of a coefficient, decided (exact elements through their ball), else NotCertain."""
    if isinstance(x, fmpq_poly) and x == 0:
        return 0
    b = _ball(x)
    if b > 0:
        return 1
    if b < 0:
        return -1
    raise NotCertain("a coefficient's sign is not decided")


def _key(beta: fmpq_poly, k: fmpq):
    return (tuple(beta.coeffs()), k)


class Seq:
    """sum of c * m^k * e^(beta m) over ``terms``: {(beta coefficients, k): (beta, c)}."""

    __slots__ = ("terms",)

    def __init__(self, terms=None):
        self.terms = {key: value for key, value in (terms or {}).items() if not _c_zero(value[1])}
        if len(self.terms) > MAX_TERMS:
            raise NotCertain("an exp-polynomial with too many terms")

    @staticmethod
    def const(c) -> "Seq":
        if isinstance(c, fmpq):
            c = fmpq_poly([c])
        return Seq({_key(fmpq_poly([]), fmpq(0)): (fmpq_poly([]), c)})

    @staticmethod
    def affine(q: fmpq_poly, v: fmpq_poly, power: fmpq = fmpq(1)) -> "Seq":
        """q + v m^power."""
        zero = fmpq_poly([])
        return Seq({_key(zero, fmpq(0)): (zero, q), _key(zero, power): (zero, v)})

    def __add__(self, other: "Seq") -> "Seq":
        out = dict(self.terms)
        for key, (beta, c) in other.terms.items():
            out[key] = (beta, _c_add(out[key][1], c)) if key in out else (beta, c)
        return Seq(out)

    def __neg__(self) -> "Seq":
        return Seq({key: (beta, _c_mul(fmpq_poly([-1]), c)) for key, (beta, c) in self.terms.items()})

    def __mul__(self, other: "Seq") -> "Seq":
        out: dict = {}
        for (_, k1), (b1, c1) in self.terms.items():
            for (_, k2), (b2, c2) in other.terms.items():
                beta, k = b1 + b2, k1 + k2
                key = _key(beta, k)
                product = _c_mul(c1, c2)
                out[key] = (beta, _c_add(out[key][1], product)) if key in out else (beta, product)
        return Seq(out)

    # -- shape
    def constant_value(self):
        """The value when the sequence does not depend on m, else None."""
        if not self.terms:
            return fmpq_poly([])
        if len(self.terms) == 1:
            (key, (beta, c)), = self.terms.items()
            if key[1] == 0 and beta == 0:
                return c
        return None

    def polynomial(self):
        """{k: exact coefficient} when the sequence is a polynomial in m over Q[sigma], else None."""
        out = {}
        for (_, k), (beta, c) in self.terms.items():
            if beta != 0 or k.q != 1 or k < 0 or not isinstance(c, fmpq_poly):
                return None
            out[int(k.p)] = c
        return out

    def single(self):
        """(beta, k, c) when the sequence is one term, else None."""
        if len(self.terms) != 1:
            return None
        ((_, k), (beta, c)), = self.terms.items()
        return beta, k, c

    def power(self, r: fmpq) -> "Seq":
        if r.q == 1 and r >= 0:
            out = Seq.const(fmpq(1))
            for _ in range(int(r.p)):
                out = out * self
            return out
        one = self.single()
        if one is None:
            raise NotCertain("a negative or fractional power of a sum along the sequence")
        beta, k, c = one
        sign = _c_sign(c)
        if sign == 0 or (r.q != 1 and sign < 0):
            raise NotCertain("a power of a term that may vanish or be negative")
        if r.q == 1 and isinstance(c, fmpq_poly) and c.degree() == 0:
            value = fmpq_poly([c.coeffs()[0] ** int(r.p)])
        else:
            value = _ball(c) ** int(r.p) if r.q == 1 else _ball(c) ** arb(r)
        return Seq({_key(beta * r, k * r): (beta * r, value)})


def _periodic_value(w: Seq):
    """w(0) when w(m) - w(0) lies in 2 pi Z for every integer m (an exact polynomial, see the docstring)."""
    poly = w.polynomial()
    if poly is None:
        return None
    for k, c in poly.items():
        if k == 0:
            continue
        coeffs = c.coeffs()
        if len(coeffs) != 3 or coeffs[0] != 0 or coeffs[1] != 0 or (coeffs[2] / 2).q != 1:
            return None
    return _ball(poly.get(0, fmpq_poly([])))


def _atom_values(name: str, w: Seq):
    """(f(w), f'(w), f''(w)) along the sequence."""
    value = w.constant_value()
    if value is not None:
        ball = _ball(value)
        atom = ATOMS[name]
        point = Iv.point(ball)
        if not (atom.domain(point) and atom.smooth(point)):
            raise NotCertain(f"{name} is not C^2 at its value on the sequence")
        return tuple(Seq.const(atom.ranges[k](point).ball()) for k in range(3))
    if name in ("exp", "cosh", "sinh"):
        up, down = _exp(w), _exp(-w)
        if name == "exp":
            return up, up, up
        half = Seq.const(fmpq(1, 2))
        cosh, sinh = (up + down) * half, (up + (-down)) * half
        return (cosh, sinh, cosh) if name == "cosh" else (sinh, cosh, sinh)
    if name in ("sin", "cos"):
        w0 = _periodic_value(w)
        if w0 is None:
            raise NotCertain(f"{name} of an argument that is not 2 pi-periodic along the sequence")
        s, c = Seq.const(w0.sin()), Seq.const(w0.cos())
        return (s, c, -s) if name == "sin" else (c, -s, -c)
    raise NotCertain(f"{name} of an argument that depends on m")


def _exp(w: Seq) -> Seq:
    zero = fmpq_poly([])
    w0, w1 = fmpq_poly([]), None
    for (_, k), (beta, c) in w.terms.items():
        if beta != 0 or k not in (0, 1):
            raise NotCertain("exp of an argument that is not affine in m")
        if k == 0:
            w0 = c
        else:
            w1 = c
    if w1 is not None and not isinstance(w1, fmpq_poly):
        raise NotCertain("exp of an argument whose slope in m is not exact")
    beta = w1 if w1 is not None else zero
    return Seq({_key(beta, fmpq(0)): (beta, _ball(w0).exp())})


class _Jet:
    __slots__ = ("value", "grad", "hess")

    def __init__(self, value, grad, hess):
        self.value, self.grad, self.hess = value, grad, hess


def along_sequence(root, point: dict, direction: dict, tracked: tuple, ctx=None, rate=fmpq(1)) -> _Jet:
    """Value, gradient and Hessian (for the ``tracked`` variables) of the tree along x_m = q + m^rate v."""
    pairs = [(a, b) for i, a in enumerate(tracked) for b in tracked[i:]]
    zero = Seq()
    done: dict = {}

    def chain(u: _Jet, f0, f1, f2) -> _Jet:
        grad = {a: f1 * u.grad[a] for a in tracked}
        hess = {(a, b): f2 * u.grad[a] * u.grad[b] + f1 * u.hess[(a, b)] for a, b in pairs}
        return _Jet(f0, grad, hess)

    def product(x: _Jet, y: _Jet) -> _Jet:
        grad = {a: x.grad[a] * y.value + x.value * y.grad[a] for a in tracked}
        hess = {(a, b): x.hess[(a, b)] * y.value + x.grad[a] * y.grad[b] + x.grad[b] * y.grad[a]
                + x.value * y.hess[(a, b)] for a, b in pairs}
        return _Jet(x.value * y.value, grad, hess)

    def power(u: _Jet, r: fmpq) -> _Jet:
        f0 = u.value.power(r)
        f1 = zero if r == 0 else u.value.power(r - 1) * Seq.const(r)
        f2 = zero if r in (0, 1) else u.value.power(r - 2) * Seq.const(r * (r - 1))
        return chain(u, f0, f1, f2)

    for node in root.walk():
        if ctx is not None:
            ctx.tick()
        op = node.op
        if op in ("num", "const"):
            value = constant(node)
            jet = _Jet(Seq.const(value if isinstance(value, fmpq) else value),
                       {a: zero for a in tracked}, {p: zero for p in pairs})
        elif op == "var":
            name = node.value
            jet = _Jet(Seq.affine(point[name], direction[name], rate),
                       {a: Seq.const(fmpq(1)) if a == name else zero for a in tracked}, {p: zero for p in pairs})
        else:
            args = [done[id(child)] for child in node.args]
            if op == "add":
                jet = args[0]
                for x in args[1:]:
                    jet = _Jet(jet.value + x.value, {a: jet.grad[a] + x.grad[a] for a in tracked},
                               {p: jet.hess[p] + x.hess[p] for p in pairs})
            elif op == "neg":
                x = args[0]
                jet = _Jet(-x.value, {a: -x.grad[a] for a in tracked}, {p: -x.hess[p] for p in pairs})
            elif op == "mul":
                jet = args[0]
                for x in args[1:]:
                    jet = product(jet, x)
            elif op == "div":
                jet = product(args[0], power(args[1], fmpq(-1)))
            elif op == "pow":
                r = exact_exponent(node.args[1])
                if r is None:
                    raise NotCertain("a power with a variable or irrational exponent along the sequence")
                jet = power(args[0], r)
            elif op == "call" and node.value in ATOMS and len(args) == 1:
                jet = chain(args[0], *_atom_values(node.value, args[0].value))
            else:
                raise NotCertain(f"{op} {node.value or ''} is not followed along a sequence")
        done[id(node)] = jet
    return done[id(root)]


def dominant(seq: Seq):
    """``(beta, k, c, sign)`` of the term that dominates as m -> oo (every larger term exactly 0), or None (0)."""
    if not seq.terms:
        return None
    items = [(_ball(beta), beta, k, c) for (_, k), (beta, c) in seq.terms.items()]
    best = None
    for ball, beta, k, c in items:
        if best is None:
            best = (ball, beta, k, c)
            continue
        if beta == best[1]:
            if k > best[2]:
                best = (ball, beta, k, c)
            continue
        difference = ball - best[0]
        if difference > 0:
            best = (ball, beta, k, c)
        elif not difference < 0:
            raise NotCertain("two exponential rates are not ordered")
    ball, beta, k, c = best
    return beta, k, c, _c_sign(c)


def grows(beta: fmpq_poly, k: fmpq) -> bool:
    """Whether m^k e^(beta m) -> oo (beta > 0, or beta = 0 and k > 0), decided."""
    if beta == 0:
        return k > 0
    b = _ball(beta)
    if b > 0:
        return True
    if b < 0:
        return False
    raise NotCertain("the sign of an exponential rate is not decided")

