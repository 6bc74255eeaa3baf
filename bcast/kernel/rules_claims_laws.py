"""The failures of the proof's claims for any law of beta: one element of d, eq. (13)'s own branch, (3A)'s mean.

Part of the trusted kernel; the pair's quantities are :func:`.rules_claims.pair`'s (x(2k),
beta(2k), k, e exact; c = c(2k) = c(2k+1), a = a(2k+1) from the written schedules; Delta J,
d_ij = a (Delta J / c) / beta_ij exactly or in balls).  Eq. (13) defines one scalar for every
element, whatever the law: ahat = e c / |Delta J| when |Delta J| > c e / a, and ahat = a otherwise.
``element`` names the coordinate x_i_j of d_ij.  Every comparison is decided (exactly, or by
disjoint balls), else the proof is rejected.

- ``claim.eq13-element`` (``eq13``: gamma(d) = ahat (Delta J / c) beta^-1): at the element,
  gamma(d)_ij != ahat (Delta J / c) / beta_ij.
- ``claim.eq15-element`` (``eq15``: gamma(d) = e sgn(Delta J beta^-1) if |Delta J| > e c / a, else
  d): at the element, gamma(d)_ij differs from that right-hand side.
- ``claim.eq16-element`` (``eq16``, claimed on the branch |Delta J| > c e / a, which must hold):
  e sgn(Delta J / beta_ij) != (e c / |Delta J|) (Delta J / c) / beta_ij.
- ``claim.otherwise-branch`` (``ahat_bounds``: 0 < ahat < a): |Delta J| <= c e / a, so eq. (13)'s
  'otherwise' branch sets ahat = a, and ahat < a is false.
- ``claim.otherwise-termwise`` (``eq20``'s first inequality read termwise, ahat(2k) >= c e /
  |Delta J|): |Delta J| < c e / a, so ahat = a < c e / |Delta J|.
- ``claim.mean-undefined`` (``eq3A``: E(d | x) = grad J(x) + O(c)): the law has a density
  bounded below near 0 (uniform on (-1, 1): 1/2 on it; the normal law: positive everywhere;
  i.i.d. coordinates, the C5 axiom), so E[1/|beta_ij|; beta_ij in I] = oo for an interval I
  around 0.  Data: a state ``x``, ``c0`` > 0, a box B (``centre``, half-width ``half``) whose
  ``element`` side has 0 inside, every side of positive probability.  The gradient jets over
  Y = {x + s b : s in [0, c0], b in B} (which prove J C^1 there) give S, an interval holding
  grad J(y) . b for every y in Y, b in B.  If 0 is not in S, then for every c in (0, c0] and b in
  B, Delta J / c = int_0^1 grad J(x + t c b) . b dt lies in S, so |Delta J| >= c m with m > 0, and
  E|d_ij| >= (a m) E[1/|beta_ij|; beta in B] = oo: E(d | x) is not a finite vector, for every such c.
"""
from __future__ import annotations

from flint import arb, fmpq

from bcast.kernel.core import CONDITIONS, Conclusion, Rejected, number, rule
from bcast.kernel.evaluate import jets
from bcast.kernel.reals import Iv, NotCertain
from bcast.kernel.rules_claims import _b, _gamma, _le, _lt, pair

__all__ = ["eq13_ahat", "DENSITY_AT_ZERO"]

#: The laws whose density is bounded below near 0, and their open support (None: all of R).
DENSITY_AT_ZERO = {"uniform": (fmpq(-1), fmpq(1)), "normal": None}

for _claim in ("eq13", "eq15", "eq16", "eq3A"):
    CONDITIONS[_claim] = {"holds": lambda pairs: False,
                          "fails": (lambda part: lambda pairs: (part, "fails") in pairs)(_claim)}


def _element(p, data) -> str:
    name = data.get("element")
    if name not in p.names:
        raise Rejected("the element must name a coordinate x_i_j of the task")
    return name


def _differ(u, v) -> bool:
    return _lt(u, v) or _lt(v, u)


def _mul(u, v):
    return u * v if isinstance(u, fmpq) and isinstance(v, fmpq) else _b(u) * _b(v)


def _div(u, v):
    return u / v if isinstance(u, fmpq) and isinstance(v, fmpq) else _b(u) / _b(v)


def _threshold(p):
    """c e / a, exactly when it can be."""
    return _div(_mul(p.c, p.e), p.a)


def eq13_ahat(p):
    """Eq. (13)'s scalar ahat at the pair: e c / |Delta J| if |Delta J| > c e / a (decided), else a."""
    if _lt(_threshold(p), p.abs_delta_J):
        return _div(_mul(p.e, p.c), p.abs_delta_J)
    if _le(p.abs_delta_J, _threshold(p)):
        return p.a
    raise Rejected("the branch of eq. (13) is not decided at the pair")


def _sat_sign(p, name) -> int:
    """sgn(Delta J / beta_ij) (both nonzero, so decided)."""
    sign = 1 if _b(p.delta_J) > 0 else -1
    return sign if p.beta[name] > 0 else -sign


def _failed(part, p, name, relation):
    return [Conclusion(part, "fails", {"where": f"(at k = {p.k}, element {name}: {relation})"})]


@rule("claim.eq13-element", "eq13", "one element of d where gamma(d) differs from eq. (13)'s scalar ahat step")
def eq13_element(data, ctx):
    p = pair(ctx, data)
    name = _element(p, data)
    rhs = _div(_mul(eq13_ahat(p), _div(p.delta_J, p.c)), p.beta[name])
    if not _differ(_gamma(p, name), rhs):
        raise Rejected("gamma(d)_ij = ahat (Delta J / c) / beta_ij is not refuted at the element")
    return _failed("eq13", p, name, "gamma(d)_ij != ahat (Delta J / c) / beta_ij with eq. (13)'s scalar ahat")


@rule("claim.eq15-element", "eq15", "one element of d where gamma(d) differs from eq. (15)'s one-threshold split")
def eq15_element(data, ctx):
    p = pair(ctx, data)
    name = _element(p, data)
    saturated = _lt(_threshold(p), p.abs_delta_J)
    if not saturated and not _le(p.abs_delta_J, _threshold(p)):
        raise Rejected("the case of eq. (15) is not decided at the pair")
    rhs = _mul(p.e, fmpq(_sat_sign(p, name))) if saturated else p.d[name]
    if not _differ(_gamma(p, name), rhs):
        raise Rejected("gamma(d)_ij equals eq. (15)'s right-hand side at the element")
    return _failed("eq15", p, name, "gamma(d)_ij differs from eq. (15)'s right-hand side")


@rule("claim.eq16-element", "eq16", "one element on eq. (16)'s saturated branch where its two sides differ")
def eq16_element(data, ctx):
    p = pair(ctx, data)
    name = _element(p, data)
    if not _lt(_threshold(p), p.abs_delta_J):
        raise Rejected("eq. (16) is claimed on the branch |Delta J| > c e / a, which is not shown at the pair")
    lhs = _mul(p.e, fmpq(_sat_sign(p, name)))
    rhs = _div(_mul(_div(_mul(p.e, p.c), p.abs_delta_J), _div(p.delta_J, p.c)), p.beta[name])
    if not _differ(lhs, rhs):
        raise Rejected("the two sides of eq. (16) agree at the element")
    return _failed("eq16", p, name, "e sgn(Delta J / beta_ij) != (e c / |Delta J|) (Delta J / c) / beta_ij")


@rule("claim.otherwise-branch", "ahat_bounds", "|Delta J| <= c e / a at exact inputs: eq. (13) sets ahat = a")
def otherwise_branch(data, ctx):
    p = pair(ctx, data)
    if not _le(p.abs_delta_J, _threshold(p)):
        raise Rejected("|Delta J| <= c e / a is not shown at the pair")
    return [Conclusion("ahat_bounds", "fails", {"where": f"(at k = {p.k}: |Delta J| <= c e / a, so eq. (13) sets "
                                                         "ahat = a)"})]


@rule("claim.otherwise-termwise", "eq20", "|Delta J| < c e / a at exact inputs: ahat = a < c e / |Delta J|")
def otherwise_termwise(data, ctx):
    p = pair(ctx, data)
    if not _lt(p.abs_delta_J, _threshold(p)):
        raise Rejected("|Delta J| < c e / a is not shown at the pair")
    return [Conclusion("termwise_first_inequality", "fails",
                       {"where": f"(at k = {p.k}: |Delta J| < c e / a, so ahat = a < c e / |Delta J|)"})]


@rule("claim.mean-undefined", "eq3A", "a density at 0 and |Delta J| >= c m > 0 on a box of beta: E|d_ij| = oo")
def mean_undefined(data, ctx):
    law = ctx.bundle.get("perturbation")
    name = law.get("law") if isinstance(law, dict) else None
    if name not in DENSITY_AT_ZERO:
        raise Rejected("the law of beta has no density bounded below near 0 (E|1/beta| may be finite)")
    support = DENSITY_AT_ZERO[name]
    x = ctx.point(data.get("x"), "x")
    centre = ctx.point(data.get("centre"), "centre")
    half, c0 = number(data.get("half")), number(data.get("c0"))
    element = data.get("element")
    if element not in ctx.names:
        raise Rejected("the element must name a coordinate x_i_j of the task")
    if not (half > 0 and c0 > 0):
        raise Rejected("the half-width and c0 must be > 0")
    box = {n: (centre[n] - half, centre[n] + half) for n in ctx.names}
    lo, hi = box[element]
    if not lo < 0 < hi:
        raise Rejected("the box's side for the element must hold 0 inside")
    if support is not None and not all(support[0] < a and b < support[1] for a, b in box.values()):
        raise Rejected("the box must lie inside the support of the law")
    sides = {n: Iv.of(a, b) for n, (a, b) in box.items()}
    reach = {n: Iv.point(x[n]) + Iv.of(fmpq(0), c0) * sides[n] for n in ctx.names}
    try:
        gradient = jets(ctx.tree.root, reach, 1).grad
    except NotCertain as doubt:
        raise Rejected(f"grad J is not enclosed near x: {doubt}") from None
    total = Iv.point(fmpq(0))
    for n in ctx.names:
        if n in gradient:
            total = total + gradient[n] * sides[n]
    if not total.excludes_zero():
        raise Rejected("grad J(y) . b is not shown away from 0 on the box")
    m = total.lo if total.lo > 0 else -total.hi
    where = (f"(at the given x, for every c in (0, {c0}]: |Delta J| / c >= {arb(m).str(5, radius=False)} for beta "
             f"in a box of positive probability around beta_{element[2:]} = 0, and {name} beta has a density "
             f"bounded below near 0, so E|d_{element[2:]}| = oo: E(d | x) is not a finite vector)")
    return [Conclusion("eq3A", "fails", {"where": where})]
