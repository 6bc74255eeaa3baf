"""Growth proposals: sequences x_m = q + m v along which a Hessian entry, or -J, grows (the kernel decides).

A searcher for ``c1.growth`` and ``c3.unbounded-below`` (:mod:`bcast.kernel.rules_growth`).  Only
written terms that can grow are tried (those with sin, cos, exp, sinh or cosh, and polynomials of degree
>= 3 beside other terms, e.g. a quartic coupling added to a robust loss); for each term
shape and each of its first variables, a small fixed set of sequences moving that one coordinate
is followed on the term alone, with steps that keep sines periodic (1, 2 pi, 2 sqrt(pi)) and
starting points 0, +-1, 1/2, sqrt(pi)/2, and x_m = +-m^r (r = 1/2, 1/3, 1/4) for exp of a power.  When the term's own entry (or value) grows, the whole J
is proposed: the terms that cannot be followed are bounded by a profile
(:func:`.propose_c1.propose_profile`) for C1, or by their interval enclosure for C3.
"""
from __future__ import annotations

import time
from fractions import Fraction

from flint import fmpq

from bcast.kernel import algebra
from bcast.kernel.reals import NotCertain, precision
from bcast.kernel.rules_c1 import canonical
from bcast.kernel.sequences import along_sequence, dominant, grows, qs
from bcast.theory.conditions.propose_c1 import propose_profile

__all__ = ["propose_growth", "propose_unbounded_below", "SECONDS"]

#: Seconds one proposer may spend.
SECONDS = 10.0
_STARTS = (["0"], ["1"], ["-1"], ["1/2"], ["0", "1/2"])
_STEPS = (["1"], ["-1"], ["0", "0", "2"], ["0", "0", "-2"], ["0", "2"], ["0", "-2"])
_GROWING = ("sin", "cos", "exp", "sinh", "cosh")
_ROOTS = ("1/2", "1/3", "1/4")


def _suspect(node) -> bool:
    """A term that may grow: one with sin, cos, exp, sinh or cosh, or a polynomial of degree >= 3 (its Hessian
    grows along a line; a J of polynomials alone has its own rule, c1.polynomial-growth)."""
    if any(child.op == "call" and child.value in _GROWING for child in node.walk()):
        return True
    try:
        return algebra.polynomial(node, algebra.context(sorted(node.variables()) or ("z",))).total_degree() >= 3
    except algebra.NotPolynomial:
        return False


def _sequences(ctx, node):
    """(name, q, v, start, step, power) candidates moving one coordinate of the term (others at 0): x_m = q + m v,
    and x_m = m^r v (r = 1/2, 1/3, 1/4: exp of a square, cube or fourth power grows like e^m along it)."""
    names = sorted(node.variables(), key=ctx.order.__getitem__)[:2]
    for name in names:
        for power, starts, steps in (("1", _STARTS, _STEPS),) + tuple((r, (["0"],), (["1"], ["-1"]))
                                                                       for r in _ROOTS):
            for start in starts:
                for step in steps:
                    q = {n: qs(start if n == name else ["0"]) for n in ctx.names}
                    v = {n: qs(step if n == name else ["0"]) for n in ctx.names}
                    yield name, q, v, start, step, power


def _grows(seq, negative: bool) -> bool:
    try:
        top = dominant(seq)
        return top is not None and grows(top[0], top[1]) and (top[3] < 0 if negative else top[3] != 0)
    except NotCertain:
        return False


def _follow(node, q, v, tracked, ctx, power="1"):
    try:
        with precision():
            return along_sequence(node, q, v, tracked, rate=fmpq(*Fraction(power).as_integer_ratio()))
    except (NotCertain, ArithmeticError, ValueError):
        return None


def _written(start, step, name, names):
    return ([start if n == name else ["0"] for n in names], [step if n == name else ["0"] for n in names])


def propose_growth(s, task, verdict) -> bool:
    """Propose ``c1.growth`` for a term that grows; True once the kernel accepts one."""
    ctx = s.ctx
    if s.base["task"].get("box") is not None:
        return False
    deadline = time.monotonic() + SECONDS
    written = algebra.terms(ctx.tree.root)
    seen = set()
    for sign, node in written:
        if not _suspect(node):
            continue
        key = canonical(node, ctx.order)[0]
        if key in seen:
            continue
        seen.add(key)
        for name, q, v, start, step, power in _sequences(ctx, node):
            if time.monotonic() > deadline:
                return False
            jet = _follow(node, q, v, (name,), ctx, power)
            if jet is None or not _grows(jet.hess[(name, name)], False):
                continue
            bounded = []
            for _, other in written:
                if name not in other.variables() or _follow(other, q, v, (name,), ctx, power) is not None:
                    bounded.append(None)
                    continue
                method = propose_profile(other, None, ctx.box, ctx)
                if method is None:
                    break
                bounded.append(method)
            else:
                point, direction = _written(start, step, name, ctx.names)
                data = {"entry": [name, name], "point": point, "direction": direction,
                        **({"power": power} if power != "1" else {})}
                if any(b is not None for b in bounded):
                    data["bounded"] = bounded
                if s.prove("c1.growth", data, aim=("hessian_bounded",)):
                    return True
    return False


def _polynomial_term(node) -> bool:
    try:
        return algebra.polynomial(node, algebra.context(sorted(node.variables()) or ("z",))).total_degree() >= 1
    except algebra.NotPolynomial:
        return False


def propose_unbounded_below(s, task, falling: bool = False) -> bool:
    """Propose ``c3.unbounded-below`` for a term whose value tends to -oo; True once accepted.  ``falling``: the
    search saw J fall far (then polynomial terms are followed too, e.g. the 2x of 2x + cos 2x)."""
    ctx = s.ctx
    deadline = time.monotonic() + SECONDS
    written = algebra.terms(ctx.tree.root)
    seen = set()
    for sign, node in written:
        if not (_suspect(node) or (falling and _polynomial_term(node))):
            continue
        key = (canonical(node, ctx.order)[0], sign)
        if key in seen:
            continue
        seen.add(key)
        for name, q, v, start, step, power in _sequences(ctx, node):
            if time.monotonic() > deadline:
                return False
            jet = _follow(node, q, v, (), ctx, power)
            if jet is None or not _grows(jet.value if sign > 0 else -jet.value, True):
                continue
            bounded = [name in other.variables() and _follow(other, q, v, (), ctx, power) is None
                       for _, other in written]
            point, direction = _written(start, step, name, ctx.names)
            data = {"point": point, "direction": direction, **({"power": power} if power != "1" else {})}
            if any(bounded):
                data["bounded"] = bounded
            if s.prove("c3.unbounded-below", data, aim=("minimiser_global",)):
                return True
    return False
