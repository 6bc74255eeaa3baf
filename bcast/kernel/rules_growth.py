"""Certified growth along a sequence: C1's unbounded Hessian and C3's J unbounded below, for any written J.

Part of the trusted kernel.  Data: ``point`` q and ``direction`` v, one element of Q[sqrt(pi)]
per coordinate (lists of rationals, :mod:`.sequences`), defining x_m = q + m^r v, m = 1, 2, ...
(``power`` r, a rational in (0, 1], default 1: r = 1/2 follows exp(x^2) as e^m)

- ``c1.growth`` (fails): ``entry`` [a, b].  Each written term is either followed along the
  sequence (:func:`.sequences.along_sequence`: its value and Hessian entry H_ab at x_m as
  exp-polynomials in m, which also shows it C^2 around every x_m), or, when ``bounded`` gives
  it a term method of :data:`.rules_c1.TERM_METHODS`, bounded: |d^2 T / da db| <= B_T on R^{nN}
  (the method also proves T C^2 everywhere).  Then H_ab(x_m) = S(m) + R(m) with S the sum of
  the followed terms and |R(m)| <= sum B_T.  If the dominant term c m^k e^(beta m) of S has
  c != 0 and grows (beta > 0, or beta = 0 and k > 0), |H_ab(x_m)| -> oo: J is C^2 around each
  x_m and no omega_0 bounds its Hessian on R^{nN}.
- ``c3.unbounded-below`` (fails): every term followed, or (``bounded``: true) bounded above on
  R^{nN} by its interval enclosure (order-0 jets over R^{nN}).  If J's followed part has a
  dominant term with c < 0 that grows, J(x_m) -> -oo: J has no global minimiser.
"""
from __future__ import annotations

from flint import arb, fmpq

from bcast.kernel.algebra import terms
from bcast.kernel.core import Conclusion, Rejected, number, rule
from bcast.kernel.evaluate import jets
from bcast.kernel.reals import Iv, NotCertain
from bcast.kernel.rules_c1 import TERM_METHODS, canonical, decimal
from bcast.kernel.sequences import Seq, along_sequence, dominant, grows, qs, qs_text

__all__ = ["sequence_text"]


def _sequence(ctx, data):
    if ctx.task.get("box") is not None:
        raise Rejected("growth is certified on R^{nN} only")
    names = ctx.names
    point, direction = data.get("point"), data.get("direction")
    if not (isinstance(point, list) and isinstance(direction, list) and len(point) == len(direction) == len(names)):
        raise Rejected("point and direction must give one element of Q[sqrt(pi)] per coordinate")
    q = {n: qs(v) for n, v in zip(names, point)}
    v = {n: qs(w) for n, w in zip(names, direction)}
    if all(v[n] == 0 for n in names):
        raise Rejected("the direction is 0")
    power = number(data.get("power", "1"))
    if not fmpq(0) < power <= 1:
        raise Rejected("the power r of x_m = q + m^r v must be in (0, 1]")
    return q, v, power


def sequence_text(ctx, q, v, power=fmpq(1)) -> str:
    """x_m = q + m^r v in words (the coordinates that are not 0)."""
    def show(values):
        shown = [f"{n}: {qs_text(values[n])}" for n in ctx.names if values[n] != 0]
        return "(" + (", ".join(shown[:6]) + (", ..." if len(shown) > 6 else "") if shown else "0") + ")"
    step = "m" if power == 1 else f"m^({decimal(power)})"
    return f"x_m = q + {step} v, m = 1, 2, ..., q = {show(q)}, v = {show(v)}"


def _per_term(data, count):
    bounded = data.get("bounded")
    if bounded is None:
        return [None] * count
    if not (isinstance(bounded, list) and len(bounded) == count):
        raise Rejected(f"bounded must give one entry (or null) per written term ({count})")
    return bounded


def _term_text(beta, k, c) -> str:
    ball = c if isinstance(c, arb) else None
    shown = ball.str(5) if ball is not None else qs_text(c)
    rate = "" if beta == 0 else f" e^(({qs_text(beta)}) m)"
    return f"{shown} m^{decimal(k)}{rate}"


@rule("c1.growth", "C1",
       "a Hessian entry unbounded along an exact sequence of points")
def c1_growth(data, ctx):
    """C1 fails: a Hessian entry grows without bound along a certified sequence."""
    q, v, power = _sequence(ctx, data)
    entry = data.get("entry")
    order = ctx.order
    if not (isinstance(entry, list) and len(entry) == 2 and all(e in order for e in entry)):
        raise Rejected("the entry must name two coordinates")
    a, b = sorted(entry, key=order.__getitem__)
    tracked = (a,) if a == b else (a, b)
    written = terms(ctx.tree.root)
    total, rest = Seq(), arb(0)
    for (sign, node), method in zip(written, _per_term(data, len(written))):
        ctx.tick()
        if method is not None:
            name = method.get("method") if isinstance(method, dict) else None
            if name not in TERM_METHODS:
                raise Rejected(f"unknown term method {name!r}")
            bounds = TERM_METHODS[name](node, canonical(node, order)[1], ctx.box, method, ctx)
            bound = bounds.get((a, b), bounds.get((b, a), arb(0)))
            rest += bound
            continue
        try:
            jet = along_sequence(node, q, v, tracked, ctx, power)
        except NotCertain as doubt:
            raise Rejected(f"a term is not followed along the sequence: {doubt}") from None
        h = jet.hess[(a, b)]
        total = total + (h if sign > 0 else -h)
    top = dominant(total)
    if top is None or not grows(top[0], top[1]) or top[3] == 0:
        raise Rejected("the Hessian entry does not grow along the sequence")
    bounded = f", the other terms' |d^2/d{a} d{b}| <= {rest.upper().str(5)}" if rest != 0 else ""
    where = (f"(d^2 J / d{a} d{b} at {sequence_text(ctx, q, v, power)} is {_term_text(*top[:3])} + lower order{bounded}: "
             "unbounded)")
    return [Conclusion("hessian_bounded", "fails", {"where": where})]


@rule("c3.unbounded-below", "C3",
       "J -> -oo along an exact sequence of points")
def c3_unbounded_below(data, ctx):
    """C3 fails: J(x_m) -> -oo along a certified sequence, so J has no global minimiser."""
    q, v, power = _sequence(ctx, data)
    written = terms(ctx.tree.root)
    total, rest = Seq(), Iv.point(arb(0))
    for (sign, node), bounded in zip(written, _per_term(data, len(written))):
        ctx.tick()
        if bounded:
            whole = {n: Iv.whole() for n in node.variables()}
            try:
                value = jets(node, whole, 0).value
            except NotCertain as doubt:
                raise Rejected(f"a term is not enclosed on R^{{nN}}: {doubt}") from None
            value = value if sign > 0 else -value
            if isinstance(value.hi, float):
                raise Rejected("a term is not bounded above")
            rest = rest + Iv(value.hi, value.hi)
            continue
        try:
            jet = along_sequence(node, q, v, (), ctx, power)
        except NotCertain as doubt:
            raise Rejected(f"a term is not followed along the sequence: {doubt}") from None
        total = total + (jet.value if sign > 0 else -jet.value)
    top = dominant(total)
    if top is None or top[3] >= 0 or not grows(top[0], top[1]):
        raise Rejected("J does not tend to -oo along the sequence")
    where = f"(J at {sequence_text(ctx, q, v, power)} is {_term_text(*top[:3])} + lower order -> -oo)"
    return [Conclusion("minimiser_global", "fails", {"where": where})]
