"""Kernel certificates for the failures of the proof's claims (:mod:`bcast.kernel.rules_claims`).

A claim that fails in its search (a float candidate re-verified, or a derivation from C4) gets
its kernel proof here; :func:`certify` keeps ``fails`` only when the kernel concluded it, and
the verdict carries the certificate (``bcast verify`` re-checks ``bcast proofs --json``).  The
claims' ``holds`` rest on their own exhaustive case proofs (:mod:`.symbolic`) and are left as
they are; a claim with no kernel rule keeps its ``fails`` only as ``unknown``.
"""
from __future__ import annotations

from fractions import Fraction

import numpy as np

from bcast.theory.conditions.certify import reconcile, session

__all__ = ["certify", "pair_data", "PROPOSERS"]


def _exact(values) -> list:
    return [str(Fraction(float(v))) for v in np.asarray(values, dtype=float).ravel()]


def pair_data(witness) -> dict | None:
    """The pair of a claim's witness (x(2k), beta(2k), k) as the kernel's exact inputs, or None."""
    if not isinstance(witness, dict) or not {"x(2k)", "beta(2k)", "k"} <= set(witness):
        return None
    return {"k": int(witness["k"]), "x": _exact(witness["x(2k)"]), "beta": _exact(witness["beta(2k)"])}


def _pair_rule(rule):
    def propose(s, verdict, evidence):
        data = pair_data(verdict.witness)
        if data is not None:
            s.prove(rule, data, aim=(verdict.name,))
    return propose


def _sum_ahat(s, verdict, evidence):
    s.prove(f"claim.sum-ahat-finite/{verdict.name}", {}, aim=("sum_ahat_diverges",))


def _eq20(s, verdict, evidence):
    termwise = verdict.sub("termwise_first_inequality")
    data = pair_data(termwise.witness) if termwise is not None else None
    if data is not None:
        s.prove("claim.termwise-pair", data, aim=("termwise_first_inequality",))
    _sum_ahat(s, verdict, evidence)


def _c4prime(s, verdict, evidence):
    _sum_ahat(s, verdict, evidence)
    for part in ("c_paired_positive", "c_to_zero"):
        if getattr(verdict.sub(part), "verdict", None) == "fails":
            s.prove("claim.c-part", {"part": part}, aim=(part,))


#: claim -> its proposer ``f(session, verdict, evidence)``.
PROPOSERS = {
    "ahat_bounds": _pair_rule("claim.unsaturated-pair"),
    "eq18": _pair_rule("claim.eq18-pair"),
    "eq19": _pair_rule("claim.eq19-pair"),
    "eq20": _eq20,
    "ahat_sum_diverges": _sum_ahat,
    "C4prime": _c4prime,
    "rescaling": _pair_rule("claim.turned-pair"),
}


def _keep_holds(verdict, reconciled):
    """The claims' own proofs stand for ``holds`` (and their sub-checks' holds): only failures need the kernel."""
    if verdict.verdict == "holds":
        return verdict.with_changes(certificate=reconciled.certificate)
    subs = tuple(original if original.verdict == "holds" else new
                 for original, new in zip(verdict.checks, reconciled.checks))
    return reconciled.with_changes(checks=subs)


def certify(verdict, evidence):
    """The claim's verdict with its failures certified by the kernel (or made ``unknown``)."""
    fails = verdict.verdict == "fails" or any(c.verdict == "fails" for c in verdict.checks)
    if not fails:
        return verdict
    propose = PROPOSERS.get(verdict.name)
    written = evidence.task.written()
    s = None
    if propose is not None and written is not None:
        s = session(verdict.name, task=evidence.task, gains=evidence.gains)
        if s is not None:
            s.base["e"] = repr(float(evidence.e))
            s.ctx.bundle["e"] = s.base["e"]
            propose(s, verdict, evidence)
    return _keep_holds(verdict, reconcile(verdict, s))
