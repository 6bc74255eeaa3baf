"""Proposals that make a lower-bound proof of C3 say its x* is the only global minimiser (the kernel decides).

A searcher: after ``c3.global-nonnegative`` (:data:`.certify_c3.C3_PROPOSERS`) or
``c3.templates-nonnegative`` (:mod:`.templates_c3`) proved x* global, ``c3.global-unique`` /
``c3.templates-unique`` (:mod:`bcast.kernel.rules_c3_unique`) need each term's lower bound shown by a
method that also bounds where the term attains it.  A plain bound (no cover) says nothing of that, so
the same data is tried first, then with ``attaining``: each such term's attaining set read from an
affine or quadratic profile (:func:`.propose_c1.affine_candidate`, :func:`.propose_c1.quadratic_candidate`;
its lower bound still the plain one): g strictly monotone or convex near its lower end pins u
(resp. Q) to its value at z.
"""
from __future__ import annotations

from bcast.kernel import Rejected, algebra
from bcast.kernel.reals import NotCertain, precision
from bcast.kernel.rules_c1 import canonical
from bcast.kernel.rules_global import term_pieces
from bcast.theory.conditions.propose_c1 import _parts, affine_candidate, quadratic_candidate

__all__ = ["propose_unique", "templates_unique", "attaining"]


def _profile(ctx, sign, node):
    """A profile of the term whose sweep the kernel reads (tried here with its own reader), or None."""
    names = canonical(node, ctx.order)[1]
    ring, parts = _parts(node, names)
    for candidate in (quadratic_candidate, affine_candidate):
        data = candidate(parts, names, ring) if parts else None
        if data is None:
            continue
        try:
            with precision():
                term_pieces(ctx, sign, node, data)
            return data
        except (Rejected, NotCertain, ArithmeticError, ValueError):
            continue
    return None


def attaining(ctx, pairs, covers) -> list | None:
    """Per written term (``pairs``: (sign, node)), a profile where its cover is plain (None) and one is found, else
    None; None when there is none at all."""
    out = [_profile(ctx, sign, node) if cover is None and node.variables() else None
           for (sign, node), cover in zip(pairs, covers)]
    return out if any(m is not None for m in out) else None


def propose_unique(s, task, verdict) -> None:
    """``c3.global-unique`` on the data of a ``c3.global-nonnegative`` proof (see the module docstring)."""
    if s.verdict is not None:
        return
    proof = next((p for p in s.proofs if p["rule"] == "c3.global-nonnegative"), None)
    if proof is None:
        return
    data = proof["data"]
    if s.prove("c3.global-unique", data, aim=("minimiser_global",)):
        return
    pairs = algebra.terms(s.ctx.tree.root)
    methods = attaining(s.ctx, pairs, data.get("covers") or [None] * len(pairs))
    if methods is not None:
        s.prove("c3.global-unique", {**data, "attaining": methods}, aim=("minimiser_global",))


def templates_unique(s, w, data) -> bool:
    """``c3.templates-unique`` on the data of a ``c3.templates-nonnegative`` proof, per template (``w``: J as
    written, :func:`bcast.kernel.templates.written`)."""
    if s.prove("c3.templates-unique", data, aim=("minimiser_global",)):
        return True
    pairs = [(1 if term.weight > 0 else -1, term.node) for term in w.terms]
    methods = attaining(s.ctx, pairs, data.get("covers") or [None] * len(pairs))
    return methods is not None and bool(s.prove("c3.templates-unique", {**data, "attaining": methods},
                                                aim=("minimiser_global",)))
