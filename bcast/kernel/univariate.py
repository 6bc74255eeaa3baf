"""Bounds on a function of one variable over a line or a half-line: g, g', g'' of a written tree in ``s``.

Part of the trusted kernel (flint and the stdlib only).  The tree is a *profile* built by
:mod:`.profiles` from a term of J; here it is just a tree whose only variable is ``s``.

- **Core** ``[a, b]`` (bounded): cut into equal pieces, each bisected further when the interval
  jets (:func:`.evaluate.jets`) fail on it; on every piece the jets enclose g, g', g'' and prove
  that g is C^2 on an open set around it.
- **Tails** ``s >= T`` or ``s <= -T`` (T >= 1): with ``s = +-u``, every node's value and its first
  two derivatives in u are enclosed by *envelopes* ``c * u^p * e^(lam u)``: for every u >= T
  the value lies in the interval c times u^p e^(lam u) (p, lam exact rationals, c a finite
  interval).  The rules are elementary inequalities valid for u >= T >= 1:

  - a sum takes the larger scale (lam first, then p); the smaller one's ratio
    u^a e^(-b u) (b > 0, or b = 0 and a <= 0) lies in [0, sup], the sup at u = T or at a/b;
  - products add the scales; a power r multiplies them (c^r; c > 0 unless r is an integer,
    c excludes 0 when r < 0); an exact polynomial sum_k a_k u^k is u^d (a_d + sum a_k [0, T^(k-d)]);
  - exp of an exact a u + b is e^b e^(a u); exp(v) <= e^(-kappa u) when -v >= kappa u;
  - ``kappa``: v >= kappa u follows from v >= m u^p (p >= 1: kappa = m T^(p-1)) or from
    v >= m u^p e^(lam u) (lam > 0, p >= 0: e^x >= e x gives kappa = m T^p e lam);
  - log v = u (lam + p log(u)/u + log(c)/u) with log(u)/u in [0, max(log T / T, 1/e) if T < e]
    (the max of log(u)/u over u >= T) and log(c)/u between 0 and log(c)/T;
  - atan' = 1/(1+v^2) <= 1/v^2 and |atan''| <= 2/|v|^3; tanh' = sech^2 v <= 4 e^(-2|v|),
    |tanh''| <= 2 sech^2; softplus v = v + log1p(e^-v) in v + [0, log 2] for v >= 0, softplus'' =
    s(1-s) <= e^(-|v|), softplus v <= e^v for v <= 0; cosh, sinh of an exact a u + b as sums of
    exponentials; any other smooth atom by its range over the argument's range (a finite range);
  - the chain rule (f(v))'' = f''(v) v'^2 + f'(v) v'' and the product rule, on envelopes; a quotient
    P/Q of exact polynomials in u by its derivatives' exact numerators (P'Q - PQ' over Q^2, ...).

  Every atom is applied only where it is C^2 on an open set containing the argument's values
  (c > 0 for log, sqrt and non-integer powers: the values are then positive), so the tails
  also prove g is C^2 there.  A tail on which a quantity grows is refused (NotCertain).

:func:`sweep` returns the enclosures region by region (:class:`Sweep`).
"""
from __future__ import annotations

from fractions import Fraction

from flint import arb, fmpq, fmpq_poly

from bcast.kernel.evaluate import constant, exact_exponent, jets
from bcast.kernel.reals import ATOMS, POS, Iv, NotCertain, power_range, to_fmpq

__all__ = ["Env", "Tail", "Region", "Sweep", "sweep", "tail_jets", "MAX_PIECES", "MAX_DEPTH"]

#: Core pieces of one sweep (after bisection), and how deep a piece may be bisected.
MAX_PIECES = 4096
MAX_DEPTH = 10
#: Largest tail start and core piece count a certificate may ask for.
MAX_T = fmpq(10**6)
_ZERO = Iv(arb(0), arb(0))
_LOG2 = arb(2).log()


def _iv(x) -> Iv:
    return x if isinstance(x, Iv) else Iv.point(x)


def _is_zero(iv: Iv) -> bool:
    return iv.lo == 0 and iv.hi == 0


class Env:
    """Values in ``c * u^p * e^(lam u)`` for every u >= T; ``poly``: the exact polynomial in u, if known."""

    __slots__ = ("lam", "p", "c", "poly")

    def __init__(self, lam, p, c: Iv, poly=None):
        if not c.bounded:
            raise NotCertain("an envelope coefficient is unbounded")
        self.lam, self.p, self.c, self.poly = fmpq(lam), fmpq(p), c, poly

    @property
    def zero(self) -> bool:
        return _is_zero(self.c)

    @property
    def key(self):
        return (self.lam, self.p)

    def __repr__(self):
        return f"Env({self.c} u^{self.p} e^({self.lam} u))"


class Tail:
    """Envelope arithmetic for u >= T (see the module docstring)."""

    def __init__(self, T: fmpq):
        if not (fmpq(1) <= T <= MAX_T):
            raise NotCertain("a tail must start at 1 <= T <= 10^6")
        self.T = T
        self.Ta = arb(T)

    # -- numbers
    def tpow(self, a: fmpq) -> arb:
        return self.Ta ** arb(a) if a.q != 1 else self.Ta ** int(a.p)

    def sup_factor(self, a: fmpq, b: fmpq) -> arb:
        """sup over u >= T of u^a e^(-b u) (b > 0, or b = 0 and a <= 0)."""
        if b == 0:
            if a > 0:
                raise NotCertain("an envelope ratio grows")
            return self.tpow(a)
        if a <= 0 or a / b <= self.T:
            return self.tpow(a) * (-arb(b) * self.Ta).exp()
        return (arb(a) / arb(b)) ** arb(a) * (-arb(a)).exp()

    def rescale(self, e: Env, lam, p) -> Iv:
        """The coefficient of ``e`` at the larger scale (lam, p)."""
        if e.zero:
            return _ZERO
        a, b = e.p - p, lam - e.lam
        if a == 0 and b == 0:
            return e.c
        if b < 0 or (b == 0 and a > 0):
            raise NotCertain("rescaling to a smaller scale")
        return e.c * Iv.of(arb(0), self.sup_factor(a, b))

    # -- construction
    def const(self, value) -> Env:
        iv = _iv(value)
        poly = fmpq_poly([value]) if isinstance(value, fmpq) else None
        return Env(0, 0, iv, poly)

    def zero(self) -> Env:
        return Env(0, 0, _ZERO, fmpq_poly([]))

    def from_poly(self, poly) -> Env:
        if poly.degree() < 0:
            return self.zero()
        d = poly.degree()
        coeffs = poly.coeffs()
        c = Iv.point(coeffs[d])
        for k in range(d):
            if coeffs[k] != 0:
                c = c + Iv.point(coeffs[k]) * Iv.of(arb(0), self.tpow(fmpq(k - d)))
        return Env(0, d, c, poly)

    # -- arithmetic
    def add(self, a: Env, b: Env) -> Env:
        if a.poly is not None and b.poly is not None:
            return self.from_poly(a.poly + b.poly)
        if a.zero:
            return b
        if b.zero:
            return a
        lam, p = max(a.key, b.key)
        return Env(lam, p, self.rescale(a, lam, p) + self.rescale(b, lam, p))

    def neg(self, a: Env) -> Env:
        return Env(a.lam, a.p, -a.c, None if a.poly is None else -a.poly)

    def mul(self, a: Env, b: Env) -> Env:
        if a.poly is not None and b.poly is not None:
            return self.from_poly(a.poly * b.poly)
        if a.zero or b.zero:
            return self.zero()
        return Env(a.lam + b.lam, a.p + b.p, a.c * b.c)

    def scale(self, a: Env, factor) -> Env:
        return self.mul(a, self.const(factor))

    def power(self, a: Env, r: fmpq) -> Env:
        if r == 0:
            return self.const(fmpq(1))
        if a.zero:
            if r > 0:
                return self.zero()
            raise NotCertain("a negative power of 0")
        integer = r.q == 1
        if integer and r > 0 and a.poly is not None:
            return self.from_poly(a.poly ** int(r.p))
        if (not integer and not a.c.lo > 0) or (r < 0 and not a.c.excludes_zero()):
            raise NotCertain("a power of a quantity that may be 0 or negative on the tail")
        return Env(a.lam * r, a.p * r, power_range(a.c, r, 0))

    # -- reading
    def range(self, e: Env) -> Iv:
        """The values over u >= T."""
        if e.zero:
            return _ZERO
        if e.key == (0, 0):
            return e.c
        if e.lam < 0 or (e.lam == 0 and e.p < 0):
            return e.c * Iv.of(arb(0), self.sup_factor(e.p, -e.lam))
        if e.lam == 0:
            low = self.tpow(e.p)
        else:
            low = self.tpow(e.p) * (arb(e.lam) * self.Ta).exp() if e.p >= 0 else arb(0)
        return e.c * Iv(Iv.point(low).lo, POS)

    def growing(self, e: Env) -> bool:
        return not e.zero and e.key > (0, 0)

    def kappa(self, e: Env):
        """``(sign, kappa)``: sign * v >= kappa u on the tail with a rational kappa > 0, or None."""
        if e.c.lo > 0:
            sign, m = 1, e.c.lo
        elif e.c.hi < 0:
            sign, m = -1, -e.c.hi
        else:
            return None
        if e.lam == 0 and e.p >= 1:
            k = m * self.tpow(e.p - 1)
        elif e.lam > 0 and e.p >= 0:
            k = m * self.tpow(e.p) * arb(1).exp() * arb(e.lam)
        else:
            return None
        low = k.lower()
        if not low > 0:
            return None
        return sign, to_fmpq(low)


# ------------------------------------------------------------------ atoms on envelopes


def _generic(tail: Tail, name: str, v: Env, k: int):
    atom = ATOMS[name]
    rng = tail.range(v)
    if not (atom.domain(rng) and atom.smooth(rng)):
        raise NotCertain(f"{name} may not be C^2 on the tail")
    value = atom.ranges[k](rng)
    return Env(0, 0, value) if value.bounded else None


def _exp_env(tail: Tail, v: Env):
    if v.poly is not None and v.poly.degree() <= 1:
        coeffs = v.poly.coeffs() + [fmpq(0), fmpq(0)]
        return Env(coeffs[1], 0, Iv.point(arb(coeffs[0]).exp()))
    kappa = tail.kappa(v)
    if kappa is not None and kappa[0] < 0:
        return Env(-kappa[1], 0, Iv.of(arb(0), arb(1)))
    return None


def _log_env(tail: Tail, v: Env):
    if not v.c.lo > 0:
        raise NotCertain("log of a quantity that may be <= 0 on the tail")
    if v.key == (0, 0):
        return Env(0, 0, _ATOM_RANGE("log", v.c, 0))
    T = tail.Ta
    L = T.log() / T if tail.T >= 3 else 1 / arb(1).exp()  # max of log(u)/u over u >= T (e < 3)
    spread = _ZERO
    for end in (v.c.lo, v.c.hi):
        spread = spread.hull(Iv.point(end.log() / T))
    coefficient = Iv.point(v.lam) + Iv.point(v.p) * Iv.of(arb(0), L) + spread
    return Env(0, 1, coefficient)


def _ATOM_RANGE(name, iv, k):
    value = ATOMS[name].ranges[k](iv)
    if not value.bounded:
        raise NotCertain(f"{name} unbounded on the tail")
    return value


def _atom_envs(tail: Tail, name: str, v: Env):
    """(f(v), f'(v), f''(v)) as envelopes."""
    special = [None, None, None]
    if name == "exp":
        e = _exp_env(tail, v)
        special = [e, e, e]
    elif name in ("log", "log1p"):
        w = v if name == "log" else tail.add(v, tail.const(fmpq(1)))
        inverse = tail.power(w, fmpq(-1))
        return (_log_env(tail, w), inverse, tail.neg(tail.power(w, fmpq(-2))))
    elif name == "sqrt":
        if not v.c.lo > 0:
            raise NotCertain("sqrt of a quantity that may be 0 on the tail")
        half = fmpq(1, 2)
        return (tail.power(v, half), tail.scale(tail.power(v, -half), half),
                tail.scale(tail.power(v, fmpq(-3, 2)), fmpq(-1, 4)))
    elif name == "atan" and tail.growing(v) and v.c.excludes_zero():
        m = v.c.lo if v.c.lo > 0 else -v.c.hi
        special[1] = Env(-2 * v.lam, -2 * v.p, Iv.of(arb(0), 1 / (m * m)))
        bound = 2 / (m * m * m)
        special[2] = Env(-3 * v.lam, -3 * v.p, Iv.of(-bound, arb(0)) if v.c.lo > 0 else Iv.of(arb(0), bound))
    elif name == "tanh":
        kappa = tail.kappa(v)
        if kappa is not None:
            sign, k = kappa
            special[1] = Env(-2 * k, 0, Iv.of(arb(0), arb(4)))
            special[2] = Env(-2 * k, 0, Iv.of(arb(-8), arb(0)) if sign > 0 else Iv.of(arb(0), arb(8)))
    elif name == "softplus":
        kappa = tail.kappa(v)
        if v.c.lo > 0:
            special[0] = tail.add(v, Env(0, 0, Iv.of(arb(0), _LOG2)))
            if kappa is not None:
                special[2] = Env(-kappa[1], 0, Iv.of(arb(0), arb(1)))
        elif kappa is not None and kappa[0] < 0:
            e = Env(-kappa[1], 0, Iv.of(arb(0), arb(1)))
            special = [e, e, e]
    elif name in ("cosh", "sinh") and v.poly is not None and v.poly.degree() <= 1:
        up, down = _exp_env(tail, v), _exp_env(tail, tail.neg(v))
        half = fmpq(1, 2)
        cosh = tail.scale(tail.add(up, down), half)
        sinh = tail.scale(tail.add(up, tail.neg(down)), half)
        return (cosh, sinh, cosh) if name == "cosh" else (sinh, cosh, sinh)
    elif name == "abs" and v.c.excludes_zero():
        positive = v.c.lo > 0
        return (v if positive else tail.neg(v), tail.const(fmpq(1 if positive else -1)), tail.zero())
    out = []
    for k in range(3):
        e = special[k] if special[k] is not None else _generic(tail, name, v, k)
        if e is None:
            raise NotCertain(f"{name}: no envelope for its derivative {k} on the tail")
        out.append(e)
    return tuple(out)


def _chain(tail: Tail, arg, f):
    v, v1, v2 = arg
    f0, f1, f2 = f
    return (f0, tail.mul(f1, v1), tail.add(tail.mul(f2, tail.mul(v1, v1)), tail.mul(f1, v2)))


def _product(tail: Tail, a, b):
    a0, a1, a2 = a
    b0, b1, b2 = b
    two = tail.const(fmpq(2))
    return (tail.mul(a0, b0), tail.add(tail.mul(a1, b0), tail.mul(a0, b1)),
            tail.add(tail.add(tail.mul(a2, b0), tail.mul(two, tail.mul(a1, b1))), tail.mul(a0, b2)))


def _power_envs(tail: Tail, v: Env, r: fmpq):
    f0 = tail.power(v, r)
    f1 = tail.zero() if r == 0 else tail.scale(tail.power(v, r - 1), r)
    f2 = tail.zero() if r in (0, 1) else tail.scale(tail.power(v, r - 2), r * (r - 1))
    return (f0, f1, f2)


def _rational(tail: Tail, P: fmpq_poly, Q: fmpq_poly):
    """P/Q and its derivatives with exact numerators: (P'Q - PQ')/Q^2 and
    (P''Q^2 - 2P'Q'Q - PQ''Q + 2PQ'^2)/Q^3 (no cancellation left to the envelopes)."""
    P1, P2, Q1, Q2 = P.derivative(), P.derivative().derivative(), Q.derivative(), Q.derivative().derivative()
    q = tail.from_poly(Q)
    return (tail.mul(tail.from_poly(P), tail.power(q, fmpq(-1))),
            tail.mul(tail.from_poly(P1 * Q - P * Q1), tail.power(q, fmpq(-2))),
            tail.mul(tail.from_poly(P2 * Q * Q - 2 * P1 * Q1 * Q - P * Q2 * Q + 2 * P * Q1 * Q1), tail.power(q, fmpq(-3))))


def tail_jets(root, T: fmpq, sign: int, ctx=None):
    """Envelopes of h, h', h'' for h(u) = g(sign * u) on u >= T (g the tree at ``root`` in ``s``)."""
    tail = Tail(T)
    done: dict = {}
    for node in root.walk():
        if ctx is not None:
            ctx.tick()
        done[id(node)] = _tail_node(tail, node, done, sign)
    return tail, done[id(root)]


def _tail_node(tail: Tail, node, done, sign):
    op = node.op
    if op in ("num", "const"):
        value = constant(node)
        return (tail.const(value), tail.zero(), tail.zero())
    if op == "var":
        if node.value != "s":
            raise NotCertain(f"a profile mentions {node.value}")
        return (tail.from_poly(fmpq_poly([0, sign])), tail.const(fmpq(sign)), tail.zero())
    args = [done[id(child)] for child in node.args]
    if op == "add":
        total = args[0]
        for a in args[1:]:
            total = tuple(tail.add(x, y) for x, y in zip(total, a))
        return total
    if op == "neg":
        return tuple(tail.neg(x) for x in args[0])
    if op == "mul":
        total = args[0]
        for a in args[1:]:
            total = _product(tail, total, a)
        return total
    if op == "div":
        if args[0][0].poly is not None and args[1][0].poly is not None:
            return _rational(tail, args[0][0].poly, args[1][0].poly)
        return _product(tail, args[0], _chain(tail, args[1], _power_envs(tail, args[1][0], fmpq(-1))))
    if op == "pow":
        r = exact_exponent(node.args[1])
        if r is None:
            raise NotCertain("a power with a variable or irrational exponent on a tail")
        return _chain(tail, args[0], _power_envs(tail, args[0][0], r))
    if op == "call" and node.value in ATOMS and len(args) == 1:
        return _chain(tail, args[0], _atom_envs(tail, node.value, args[0][0]))
    raise NotCertain(f"{op} {node.value or ''} has no tail rule")


# ------------------------------------------------------------------ sweeps


class Region:
    """One region of a sweep: enclosures of g, g', g'' (and of (s - w) g'') and their pointwise signs."""

    __slots__ = ("what", "values", "positive", "nonnegative")

    def __init__(self, what, values, positive, nonnegative):
        self.what, self.values, self.positive, self.nonnegative = what, values, positive, nonnegative


class Sweep:
    """The regions covering the sweep's interval."""

    def __init__(self, regions):
        self.regions = regions

    def sup_abs(self, k: int):
        """max |g^(k)| (k = 3: |(s - w) g''|) over the interval, an arb upper bound (or +inf)."""
        best = arb(0)
        for region in self.regions:
            m = region.values[k].magnitude()
            if isinstance(m, float):
                return POS
            if m > best:
                best = m
        return best

    def positive(self, k: int) -> bool:
        return all(region.positive[k] for region in self.regions)

    def nonnegative(self, k: int) -> bool:
        return all(region.nonnegative[k] for region in self.regions)


def _core_piece(root, lo: fmpq, hi: fmpq, weight):
    jet = jets(root, {"s": Iv.of(lo, hi)}, 2)
    g1 = jet.grad.get("s", _ZERO)
    g2 = jet.hess.get(("s", "s"), _ZERO)
    values = [jet.value, g1, g2, (Iv.of(lo, hi) - Iv.point(weight)) * g2 if weight is not None else _ZERO]
    if not all(v.bounded for v in values):
        raise NotCertain("an unbounded enclosure on a core piece")
    return Region((lo, hi), values, [v.lo > 0 for v in values], [v.lo >= 0 for v in values])


def _core(root, lo: fmpq, hi: fmpq, pieces: int, weight, ctx) -> list:
    out = []
    width = (hi - lo) / pieces
    stack = [(lo + width * k, lo + width * (k + 1), 0) for k in reversed(range(pieces))]
    while stack:
        if ctx is not None:
            ctx.tick()
        a, b, depth = stack.pop()
        try:
            out.append(_core_piece(root, a, b, weight))
        except NotCertain as doubt:
            if depth >= MAX_DEPTH:
                raise NotCertain(f"the profile is not bounded on [{_text(a)}, {_text(b)}]: {doubt}") from None
            mid = (a + b) / 2
            stack.extend([(mid, b, depth + 1), (a, mid, depth + 1)])
        if len(out) + len(stack) > MAX_PIECES:
            raise NotCertain(f"the core needs more than {MAX_PIECES} pieces")
    return out


def _tail_region(root, T: fmpq, sign: int, weight, ctx) -> Region:
    tail, (h0, h1, h2) = tail_jets(root, T, sign, ctx)
    g1 = h1 if sign > 0 else tail.neg(h1)  # d/ds = sign * d/du
    envs = [h0, g1, h2]
    if weight is not None:
        envs.append(tail.mul(tail.from_poly(fmpq_poly([-weight, sign])), h2))
    else:
        envs.append(tail.zero())
    values = [tail.range(e) for e in envs]
    return Region(("tail", T, sign), values, [e.c.lo > 0 for e in envs], [e.c.lo >= 0 for e in envs])


def _text(q: fmpq) -> str:
    return str(Fraction(int(q.p), int(q.q)))


def sweep(root, lo=None, hi=None, *, R=fmpq(16), pieces: int = 64, weight=None, ctx=None) -> Sweep:
    """Enclosures of g, g', g'' and (s - weight) g'' over [lo, hi] (None: an infinite end).

    The core is [max(lo, -T), min(hi, T)] with T = max(1, R) beyond the finite end (for a
    half-line [lo, oo): the tail starts at T = max(1, lo + R)); the tails are the rest.
    """
    if not (isinstance(pieces, int) and 1 <= pieces <= MAX_PIECES):
        raise NotCertain("the number of core pieces must be 1..4096")
    if not (fmpq(0) < R <= MAX_T):
        raise NotCertain("R must be in (0, 10^6]")
    regions = []
    right = None if hi is not None else max(fmpq(1), R if lo is None else lo + R)
    left = None if lo is not None else max(fmpq(1), R if hi is None else R - hi)
    core_lo = lo if lo is not None else -left
    core_hi = hi if hi is not None else right
    if not core_lo < core_hi:
        raise NotCertain("an empty core")
    regions += _core(root, core_lo, core_hi, pieces, weight, ctx)
    if right is not None:
        regions.append(_tail_region(root, right, 1, weight, ctx))
    if left is not None:
        regions.append(_tail_region(root, left, -1, weight, ctx))
    return Sweep(regions)

