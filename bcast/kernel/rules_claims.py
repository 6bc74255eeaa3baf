"""The kernel's rules for the failures of the proof's claims (``bcast proofs``).

A claim of the proof is about one pair of steps (2k, 2k+1) of the modified controller, eqs.
(7)-(8), (13): with beta = beta(2k), c = c(2k) = c(2k+1), a = a(2k+1),

    Delta J = J(x + c beta) - J(x),  d_ij = a (Delta J / c) / beta_ij,  gamma(d)_ij = d_ij if |d_ij| <= e
    else e sgn(d_ij),  and for |beta_ij| = 1 (eq. (13)) ahat = a, or e c / |Delta J| when saturated.

:func:`pair` computes these at the certificate's exact inputs (x(2k), beta(2k) as the exact
rationals the simulated floats are, k, e) from the written J and schedules, exactly or in balls.
The rules, each refuting one printed claim at such a pair (or for every realisation):

- ``claim.unsaturated-pair`` (``ahat_bounds``: 0 < ahat < a): |beta_ij| = 1 and no element is
  saturated (|d_ij| <= e for all ij, decided), so eq. (13) gives ahat = a and ahat < a is false.
- ``claim.termwise-pair`` (``eq20``'s first inequality read termwise, ahat >= c e / |Delta J|): at an
  unsaturated pair ahat = a < c e / |Delta J|.
- ``claim.eq18-pair`` / ``claim.eq19-pair``: J quadratic (its Hessian H exact and constant), so
  omega_0 can be taken as any U >= ||H||_2: the smaller of the exact largest absolute row sum and
  the Frobenius norm (U^2 = sum_ab H_ab^2, exact; both bound the spectral norm); delta_0 as
  ||grad J(x)||_inf <= D, D an outward-rounded bound.  With n the dimension per robot (as printed),
  eq. (18) says |Delta J| <= c n delta_0 + (c^2/2) n^2 omega_0^2 and eq. (19) says
  c e / |Delta J| >= e (n delta_0 + c n^2 omega_0^2 / 2)^-1.  The first right-hand side grows and the
  second shrinks with delta_0 and omega_0, so |Delta J| > c n D + (c^2/2) n^2 U^2, resp.
  c e / |Delta J| < e (n D + c n^2 U^2 / 2)^-1, refutes them for the least admissible constants
  (and every larger one up to D and U).
- ``claim.turned-pair`` (``rescaling``: gamma(d) = (ahat/a) d, one scalar): two elements with
  gamma(d)_ij d_kl != gamma(d)_kl d_ij (decided), so no scalar s has gamma(d) = s d.
- ``claim.sum-ahat-finite`` (``eq20``, ``ahat_sum_diverges``, ``C4prime``: sum ahat = oo): a, c > 0
  for every k and sum a < oo (:mod:`.rules_c4`'s sign rules and Bertrand shapes); since ahat <= a
  (eq. (13): the saturated ahat = e c / |Delta J| < a), sum ahat <= sum a < oo for every realisation.
- ``claim.c-part`` (``C4prime``): C4' repeats C4's conditions on c(k); a c part that fails in
  :mod:`.rules_c4` fails in C4' too.
"""
from __future__ import annotations

from flint import arb, fmpq

from bcast.kernel.core import CONDITIONS, Conclusion, Rejected, number, rule
from bcast.kernel.evaluate import at_point, jets
from bcast.kernel.reals import Iv, exact_arb

__all__ = ["pair", "CLAIM_FAILURES"]

#: claim -> the parts whose failure refutes it (registered into core.CONDITIONS).
CLAIM_FAILURES = {
    "ahat_bounds": ("ahat_bounds",),
    "eq18": ("eq18",),
    "eq19": ("eq19",),
    "eq20": ("sum_ahat_diverges",),
    "ahat_sum_diverges": ("sum_ahat_diverges",),
    "C4prime": ("sum_ahat_diverges", "c_paired_positive", "c_to_zero"),
    "rescaling": ("rescaling",),
}
for _claim, _parts in CLAIM_FAILURES.items():
    CONDITIONS[_claim] = {"holds": lambda pairs: False,
                          "fails": (lambda parts: lambda pairs: any((p, "fails") in pairs for p in parts))(_parts)}


def _b(v) -> arb:
    return exact_arb(v)


def _lt(u, v) -> bool:
    """u < v, decided exactly or by disjoint balls."""
    if isinstance(u, fmpq) and isinstance(v, fmpq):
        return u < v
    return bool((_b(v) - _b(u)) > 0)


def _le(u, v) -> bool:
    if isinstance(u, fmpq) and isinstance(v, fmpq):
        return u <= v
    return bool((_b(v) - _b(u)) > 0)


def _schedule(ctx, which, k):
    return at_point(ctx.schedule(which).root, {"k": fmpq(k)})


class Pair:
    """The quantities of one pair of steps (see the module docstring)."""

    def __init__(self, ctx, data):
        k = data.get("k")
        if not (isinstance(k, int) and 0 <= k <= 10**9):
            raise Rejected("k must be an integer >= 0")
        self.k, self.names = k, ctx.names
        self.x = ctx.point(data.get("x"), "x(2k)")
        self.beta = ctx.point(data.get("beta"), "beta(2k)")
        if any(b == 0 for b in self.beta.values()):
            raise Rejected("beta has a zero element")
        self.e = number(ctx.bundle.get("e"))
        if not self.e > 0:
            raise Rejected("e must be > 0")
        self.c, c_odd = _schedule(ctx, "c", 2 * k), _schedule(ctx, "c", 2 * k + 1)
        self.a = _schedule(ctx, "a", 2 * k + 1)
        if not (isinstance(self.c, fmpq) and isinstance(c_odd, fmpq) and self.c == c_odd) and \
                not (abs(_b(self.c) - _b(c_odd)) < arb(10) ** -30):
            raise Rejected("c(2k) = c(2k+1) is not shown")
        if not (_b(self.c) > 0 and _b(self.a) > 0):
            raise Rejected("a(2k+1) and c(2k) must be > 0 at the pair")
        c = self.c
        moved = {n: self.x[n] + c * self.beta[n] if isinstance(c, fmpq) else _b(self.x[n]) + _b(c) * _b(self.beta[n])
                 for n in self.names}
        J0, J1 = at_point(ctx.tree.root, self.x), at_point(ctx.tree.root, moved)
        self.delta_J = J1 - J0 if isinstance(J0, fmpq) and isinstance(J1, fmpq) else _b(J1) - _b(J0)
        if not (_b(self.delta_J) > 0 or _b(self.delta_J) < 0):
            raise Rejected("Delta J = 0 (or its sign is not decided)")
        self.abs_delta_J = abs(self.delta_J)
        self.d = {n: self._div(self.a * self.delta_J, c * self.beta[n]) for n in self.names}

    @staticmethod
    def _div(u, v):
        return u / v if isinstance(u, fmpq) and isinstance(v, fmpq) else _b(u) / _b(v)

    def unit(self) -> bool:
        return all(abs(b) == 1 for b in self.beta.values())

    def saturated(self, name) -> bool | None:
        """|d_ij| > e (True), <= e (False), decided; None when undecided."""
        size = abs(self.d[name])
        if _lt(self.e, size):
            return True
        if _le(size, self.e):
            return False
        return None


def pair(ctx, data) -> Pair:
    if not isinstance(ctx.bundle.get("e"), str):
        raise Rejected("the certificate has no e")
    return Pair(ctx, data)


def _where(p: Pair, relation: str) -> str:
    return f"(at k = {p.k}: {relation})"


def _unsaturated(p: Pair) -> None:
    if not p.unit():
        raise Rejected("eq. (13)'s ahat is defined for |beta_ij| = 1")
    states = [p.saturated(n) for n in p.names]
    if any(s is None for s in states) or any(states):
        raise Rejected("an element is (or may be) saturated")


@rule("claim.termwise-pair", "eq20",
       "an unsaturated pair at exact inputs")
def termwise_pair(data, ctx):
    """eq. (20)'s first inequality read termwise, ahat(2k) >= c e / |Delta J|, fails at an unsaturated pair:
    there ahat = a and |d| = a |Delta J| / c < e, i.e. a < c e / |Delta J|."""
    p = pair(ctx, data)
    _unsaturated(p)
    if not _lt(p.a * p.abs_delta_J / p.c if isinstance(p.c, fmpq) and isinstance(p.delta_J, fmpq) else
               _b(p.a) * _b(p.abs_delta_J) / _b(p.c), p.e):
        raise Rejected("a |Delta J| / c < e is not shown")
    return [Conclusion("termwise_first_inequality", "fails", {"where": _where(p, "ahat = a < c e / |Delta J|")})]


def _gamma(p: Pair, name):
    d = p.d[name]
    state = p.saturated(name)
    if state is None:
        raise Rejected("an element's saturation is not decided")
    if not state:
        return d
    return p.e if _b(d) > 0 else -p.e


@rule("claim.turned-pair", "rescaling",
      "two elements of d limited by different factors, at exact inputs")
def turned_pair(data, ctx):
    p = pair(ctx, data)
    reference = max(p.names, key=lambda n: abs(_b(p.d[n]).mid()))
    g_ref, d_ref = _gamma(p, reference), p.d[reference]
    for name in p.names:
        ctx.tick()
        if name == reference:
            continue
        lhs, rhs = _b(_gamma(p, name)) * _b(d_ref), _b(g_ref) * _b(p.d[name])
        if (lhs - rhs) > 0 or (lhs - rhs) < 0:
            return [Conclusion("rescaling", "fails", {"where": _where(p, f"gamma(d) / d differs between {name} and "
                                                                        f"{reference}: no one scalar")})]
    raise Rejected("every element is limited by the same factor at this pair")


@rule("claim.unsaturated-pair", "ahat_bounds",
       "an unsaturated pair at exact inputs: ahat = a")
def unsaturated_pair(data, ctx):
    p = pair(ctx, data)
    _unsaturated(p)
    return [Conclusion("ahat_bounds", "fails", {"where": _where(p, "no element saturates, so ahat = a")})]


def _quadratic_constants(ctx, p: Pair):
    """(D, U^2): D >= ||grad J(x)||_inf (outward rounded), U >= ||H||_2 (row sum or Frobenius norm, exact)."""
    from bcast.kernel.rules_c3 import quadratic_parts

    H, g, _ = quadratic_parts(ctx)
    rows = {n: fmpq(0) for n in p.names}
    frobenius = fmpq(0)
    for (a, b), v in H.items():
        rows[a] += abs(v)
        frobenius += v * v if a == b else 2 * v * v
        if a != b:
            rows[b] += abs(v)
    row_sum = max(rows.values(), default=fmpq(0))
    grad = jets(ctx.tree.root, {n: Iv.point(p.x[n]) for n in p.names}, 1).grad
    D = max((v.magnitude() for v in grad.values()), default=arb(0))
    return D, min(row_sum * row_sum, frobenius)


@rule("claim.eq18-pair", "eq18",
       "a pair at exact inputs, the least admissible constants")
def eq18_pair(data, ctx):
    p = pair(ctx, data)
    D, U2 = _quadratic_constants(ctx, p)
    n = ctx.size[1]
    c = _b(p.c)
    rhs = c * n * D + c * c / 2 * n * n * _b(U2)
    if not (_b(p.abs_delta_J) - rhs) > 0:
        raise Rejected("|Delta J| > c n delta_0 + c^2/2 n^2 omega_0^2 is not shown")
    return [Conclusion("eq18", "fails", {"where": _where(p, "|Delta J| > c n delta_0 + (c^2/2) n^2 omega_0^2 with "
                                                         "the least admissible delta_0 and omega_0")})]


@rule("claim.eq19-pair", "eq19",
       "a pair at exact inputs, the least admissible constants")
def eq19_pair(data, ctx):
    p = pair(ctx, data)
    D, U2 = _quadratic_constants(ctx, p)
    n = ctx.size[1]
    c, e = _b(p.c), _b(p.e)
    lhs = c * e / _b(p.abs_delta_J)
    rhs = e / (n * D + c * n * n * _b(U2) / 2)
    if not (rhs - lhs) > 0:
        raise Rejected("c e / |Delta J| < e (n delta_0 + c n^2 omega_0^2 / 2)^-1 is not shown")
    return [Conclusion("eq19", "fails", {"where": _where(p, "c e / |Delta J| < e (n delta_0 + c n^2 omega_0^2 / 2)^-1 "
                                                         "with the least admissible delta_0 and omega_0")})]


def _c4(name, data, ctx):
    from bcast.kernel.core import RULES

    return RULES[name].check(data, ctx)


def _sum_ahat_finite(data, ctx, claim):
    for which in ("a", "c"):
        (positive,) = _c4("c4.positive", {"schedule": which}, ctx)
    (sum_a,) = _c4("c4.bertrand", {"part": "sum_a_diverges"}, ctx)
    if sum_a.verdict != "fails":
        raise Rejected("sum a < oo is not shown")
    return [Conclusion("sum_ahat_diverges", "fails",
                       {"where": f"(sum ahat <= sum a < oo for every realisation; {sum_a.facts['where'].strip('()')})"})]


for _claim in ("eq20", "ahat_sum_diverges", "C4prime"):
    rule(f"claim.sum-ahat-finite/{_claim}", _claim, "ahat <= a, a, c > 0 and sum a < oo (C4's rules)")(lambda data, ctx, _c=_claim: _sum_ahat_finite(data, ctx, _c))


@rule("claim.c-part", "C4prime",
       "C4's failing condition on c")
def c_part(data, ctx):
    part = data.get("part")
    rules = {"c_paired_positive": (("c4.unpaired", "c_paired"), ("c4.value-at", "c_positive")),
             "c_to_zero": (("c4.bertrand", "c_to_zero"),)}
    if part not in rules:
        raise Rejected(f"claim.c-part does not decide {part!r}")
    for name, c4_part in rules[part]:
        inner = dict(data.get("c4") or {})
        if name == "c4.bertrand":
            inner = {"part": "c_to_zero"}
        else:
            inner["schedule"] = "c"
        try:
            (found,) = _c4(name, inner, ctx)
        except Rejected:
            continue
        if found.part == c4_part and found.verdict == "fails":
            return [Conclusion(part, "fails", {"where": f"(C4's {c4_part} fails {found.facts.get('where', '')})"})]
    raise Rejected(f"no failure of C4's c conditions behind {part}")
