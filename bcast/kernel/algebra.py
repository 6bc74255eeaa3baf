"""Exact algebra for the kernel: polynomials as written (python-flint's ``fmpq_mpoly``) and exact LDL^T.

- :func:`terms`: the written J as its top-level sum ``J = sum_t s_t T_t`` (signs s_t = +-1).
- :func:`polynomial`: a subtree as an exact polynomial, when it is one *as written*: numbers,
  variables, ``+``, ``-``, ``*``, powers with a constant nonnegative integer exponent and division
  by a nonzero rational constant.  Anything else (a quotient by a variable, a root, a function)
  gives None, even where it would cancel: the kernel never simplifies.
- :func:`ldl_pivots`: the pivots of an exact sparse symmetric LDL^T in a given elimination order;
  by Sylvester's law of inertia a symmetric matrix is positive definite iff all pivots are > 0,
  and positive semidefinite iff every pivot is >= 0 and a zero pivot has a zero column below it.
"""
from __future__ import annotations

from flint import fmpq, fmpq_mpoly_ctx

from bcast.kernel.evaluate import constant, exact_exponent

__all__ = ["terms", "polynomial", "context", "ldl_pivots", "NotPolynomial", "MAX_POLY_TERMS", "MAX_LDL_WORK"]

#: Monomials of any polynomial the kernel builds.
MAX_POLY_TERMS = 200_000
#: Updates of an exact elimination (its fill-in bounds the work).
MAX_LDL_WORK = 5_000_000


class NotPolynomial(ValueError):
    """The subtree is not a polynomial as written (or is too large)."""


def terms(root) -> list:
    """``[(sign, node), ...]``: the top-level sum of the tree (nested +, and - of a sum, flattened)."""
    out, stack = [], [(1, root)]
    while stack:
        sign, node = stack.pop()
        if node.op == "add":
            stack.extend((sign, child) for child in reversed(node.args))
        elif node.op == "neg":
            stack.append((-sign, node.args[0]))
        else:
            out.append((sign, node))
    return out


def context(names):
    """The polynomial ring over Q in the variables ``names`` (in that order)."""
    return fmpq_mpoly_ctx.get(tuple(names), "lex")


def polynomial(node, ring):
    """The subtree as an ``fmpq_mpoly`` of ``ring``, or raise NotPolynomial."""
    done: dict = {}
    names = set(ring.names())
    gens = dict(zip(ring.names(), ring.gens()))
    for child in node.walk():
        done[id(child)] = _poly(child, done, ring, gens, names)
    return done[id(node)]


def _poly(node, done, ring, gens, names):
    op = node.op
    if op == "num":
        return ring.constant(fmpq(node.value.numerator, node.value.denominator))
    if op == "var":
        if node.value not in names:
            raise NotPolynomial(f"{node.value} is not a variable of the ring")
        return gens[node.value]
    if op == "const":
        raise NotPolynomial("pi and E are not rational")
    args = [done[id(c)] for c in node.args]
    if op == "add":
        total = args[0]
        for a in args[1:]:
            total = total + a
        return _bounded(total)
    if op == "neg":
        return -args[0]
    if op == "mul":
        total = args[0]
        for a in args[1:]:
            total = _bounded(total * a)
        return total
    if op == "div":
        divisor = node.args[1]
        if divisor.variables():
            raise NotPolynomial("a quotient by a variable expression")
        value = constant(divisor)
        if not isinstance(value, fmpq) or value == 0:
            raise NotPolynomial("a quotient by an irrational or zero constant")
        return args[0] / value
    if op == "pow":
        e = exact_exponent(node.args[1])
        if e is None or e.q != 1 or e < 0:
            raise NotPolynomial("a power with an exponent that is not a constant nonnegative integer")
        k = int(e.p)
        if len(args[0]) ** min(k, 8) > MAX_POLY_TERMS and len(args[0]) > 1:
            raise NotPolynomial("the polynomial expansion is too large")
        return _bounded(args[0] ** k)
    raise NotPolynomial(f"{op} {node.value or ''} is not polynomial")


def _bounded(p):
    if len(p) > MAX_POLY_TERMS:
        raise NotPolynomial("the polynomial expansion is too large")
    return p


def ldl_pivots(entries: dict, order: list):
    """Pivots of the exact LDL^T of the symmetric matrix ``entries`` ({(i, j): fmpq}, i <= j keys or both).

    Eliminates in ``order`` (a permutation of the indices).  Returns ``(pivots, semidefinite_ok)``:
    the pivot of each index in order, and whether every zero pivot had a zero remaining column
    (which PSD needs).  Raises ValueError when the fill-in exceeds :data:`MAX_LDL_WORK`.
    """
    rows: dict = {i: {} for i in order}
    for (i, j), v in entries.items():
        if v != 0:
            rows[i][j] = v
            rows[j][i] = v
    pivots, psd, work = [], True, 0
    for p in order:
        row = rows.pop(p)
        d = row.pop(p, fmpq(0))
        pivots.append(d)
        neighbours = [(i, v) for i, v in row.items() if i in rows]
        if d == 0:
            if any(v != 0 for _, v in neighbours):
                psd = False
            for i, _ in neighbours:
                rows[i].pop(p, None)
            continue
        for i, vi in neighbours:
            rows[i].pop(p, None)
        for a, (i, vi) in enumerate(neighbours):
            ri = rows[i]
            for j, vj in neighbours[a:]:
                work += 1
                update = vi * vj / d
                ri[j] = ri.get(j, fmpq(0)) - update
                if i != j:
                    rows[j][i] = ri[j]
        if work > MAX_LDL_WORK:
            raise ValueError("the exact elimination exceeds its work budget")
    return pivots, psd
