"""C1 proposals beyond polynomials and covers: profile term methods, and growth sequences (the kernel decides).

A searcher (:data:`.certify_c1.TERM_PROPOSERS`, :data:`.certify_c1.FAILURE_PROPOSERS`): nothing
here decides.  For one written term it proposes the kernel's ``affine`` or ``quadratic`` profile
(:mod:`bcast.kernel.profiles`): the affine form u = a.x read off the gradient of a polynomial
part at a rational point, or the quadratic form Q read off the lowest-degree polynomial part
and written as q0 + sum_j w_j (L_j.x + b_j)^2 by Lagrange's completion of squares (exact
rationals).  Each proposal is tried on the kernel's own method before it is returned, so a
term that no profile fits falls through to the lead's cover search.  Growth proposals live in
:mod:`.propose_growth`.
"""
from __future__ import annotations

from flint import fmpq

from bcast.kernel import Rejected, algebra
from bcast.kernel.reals import NotCertain, precision
from bcast.kernel.rules_c1 import TERM_METHODS, canonical
from bcast.kernel.rules_c3 import maximal_polynomials

__all__ = ["propose_profile", "affine_candidate", "quadratic_candidate", "complete_squares", "text"]

_PROBES = ((1, 3), (2, 7), (-3, 5), (5, 11), (-7, 13), (11, 17))


def text(q) -> str:
    """An fmpq as exact rational text."""
    return str(q.p) if q.q == 1 else f"{q.p}/{q.q}"


def _parts(node, names):
    ring = algebra.context(names)
    out = []
    for P in maximal_polynomials(node):
        try:
            out.append(algebra.polynomial(P, ring))
        except algebra.NotPolynomial:
            return ring, None
    return ring, out


def affine_candidate(parts, names, ring):
    """``{"method": "affine", "a": ..., "b": "0"}`` from the gradient of a polynomial part, or None."""
    moving = [p for p in parts if p.total_degree() >= 1]
    if not moving:
        return None
    P = min(moving, key=lambda p: p.total_degree())
    zero = [fmpq(0)] * len(names)
    if P.total_degree() == 1:  # u = P itself (scaled): its zero is s = 0, exact in the sweep
        gradient = [P.derivative(k)(*zero) for k in range(len(names))]
        lead = next(g for g in gradient if g != 0)
        return {"method": "affine", "a": [text(g / lead) for g in gradient], "b": text(P(*zero) / lead)}
    for shift in range(len(_PROBES)):
        point = [fmpq(*_PROBES[(k + shift) % len(_PROBES)]) for k in range(len(names))]
        gradient = [P.derivative(k)(*point) for k in range(len(names))]
        lead = next((g for g in gradient if g != 0), None)
        if lead is not None:
            return {"method": "affine", "a": [text(g / lead) for g in gradient], "b": "0"}
    return None


def complete_squares(Q, names, ring):
    """``(q0, forms)`` with Q = q0 + sum_j w_j (L_j.x + b_j)^2 exactly, w_j > 0 (Lagrange), or None."""
    gens = ring.gens()
    forms, rest = [], Q
    for _ in range(len(names) + 1):
        if rest.total_degree() <= 0:
            break
        coefficients = rest.to_dict()
        if rest.total_degree() > 2:
            return None
        pivot = None
        for k in range(len(names)):
            square = tuple(2 if j == k else 0 for j in range(len(names)))
            value = coefficients.get(square, fmpq(0))
            if value < 0:
                return None
            if value > 0:
                pivot = (k, value)
                break
        if pivot is None:
            return None  # linear terms or off-diagonal ones without a square: not bounded below
        k, d = pivot
        half = rest.derivative(k) / (2 * d)  # = x_k + (sum_j A_kj x_j + l_k / 2) / d
        L = [half.derivative(j)(*([fmpq(0)] * len(names))) for j in range(len(names))]
        b = half(*([fmpq(0)] * len(names)))
        forms.append([[text(v) for v in L], text(b), text(d)])
        rest = rest - d * half * half
    if rest.total_degree() > 0:
        return None
    q0 = rest(*([fmpq(0)] * len(names))) if len(rest) else fmpq(0)
    return q0, forms


def quadratic_candidate(parts, names, ring):
    """``{"method": "quadratic", ...}`` from the lowest-degree (degree 2) polynomial part, or None."""
    moving = [p for p in parts if p.total_degree() >= 1]
    if not moving or min(p.total_degree() for p in moving) != 2:
        return None
    P = next(p for p in moving if p.total_degree() == 2)
    for Q in (P, -P):
        constant = Q(*([fmpq(0)] * len(names)))
        found = complete_squares(Q - constant, names, ring)
        if found is not None:
            q0, forms = found
            return {"method": "quadratic", "q0": text(q0 + constant), "forms": forms}
    return None


def _accepted(node, names, box, data, ctx) -> bool:
    try:
        with precision():
            TERM_METHODS[data["method"]](node, names, box, data, ctx)
    except (Rejected, NotCertain, ArithmeticError, ValueError, KeyError, TypeError, IndexError, RecursionError):
        return False
    return True


def propose_profile(node, names, box, ctx):
    """A profile method for one written term that the kernel's own method accepts, or None."""
    names = canonical(node, ctx.order)[1]
    if len(names) > 40:
        return None
    ring, parts = _parts(node, names)
    if not parts:
        return None
    for candidate in (affine_candidate, quadratic_candidate):
        data = candidate(parts, names, ring)
        if data is not None and _accepted(node, names, box, data, ctx):
            return data
    return None
