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
    """The pair of a claim's witness (x(2k), beta(2k) and the even step 2k) as the kernel's exact inputs
    (its ``k`` is the pair's index, half the step), or None."""
    if not isinstance(witness, dict) or not {"x(2k)", "beta(2k)", "k"} <= set(witness) or int(witness["k"]) % 2:
        return None
    data = {"k": int(witness["k"]) // 2, "x": _exact(witness["x(2k)"]), "beta": _exact(witness["beta(2k)"])}
    if {"robot_i", "coordinate_j"} <= set(witness):
        data["element"] = f"x_{int(witness['robot_i'])}_{int(witness['coordinate_j'])}"
    return data


def _pair_rule(*rules, part=None):
    """Propose the witness's pair to each rule in turn (for the claim, or its sub-check ``part``) until one checks."""
    def propose(s, verdict, evidence):
        check = verdict if part is None else verdict.sub(part)
        data = pair_data(getattr(check, "witness", None))
        if data is not None:
            any(s.prove(rule, data, aim=(check.name,)) for rule in rules)
    return propose


#: (c0, half-width) tried for eq. (3A)'s box of beta around beta_11 = 0 (the search's c first).
MEAN_BOXES = ((None, None), (2.0**-10, None), (2.0**-10, 2.0**-20))


def _mean_undefined(s, verdict, evidence):
    """(3A) for a law with a density at 0: the search's witness state and box of beta (claim.mean-undefined)."""
    witness = verdict.witness if isinstance(verdict.witness, dict) else {}
    box = (witness.get("verification") or {}).get("box_half_width")
    if not {"x", "c", "beta_with_beta_11_zero"} <= set(witness) or box is None:
        return
    for c0, half in MEAN_BOXES:
        data = {"x": _exact(witness["x"]), "centre": _exact(witness["beta_with_beta_11_zero"]), "element": "x_1_1",
                "c0": str(Fraction(c0 if c0 is not None else float(witness["c"]))),
                "half": str(Fraction(half if half is not None else float(box)))}
        if s.prove("claim.mean-undefined", data, aim=("eq3A",)):
            return


def _sum_ahat(s, verdict, evidence):
    s.prove(f"claim.sum-ahat-finite/{verdict.name}", {}, aim=("sum_ahat_diverges",))


def _eq20(s, verdict, evidence):
    _pair_rule("claim.termwise-pair", "claim.otherwise-termwise", part="termwise_first_inequality")(s, verdict, evidence)
    _sum_ahat(s, verdict, evidence)


def _c4prime(s, verdict, evidence):
    _sum_ahat(s, verdict, evidence)
    for part in ("c_paired_positive", "c_to_zero"):
        if getattr(verdict.sub(part), "verdict", None) == "fails":
            s.prove("claim.c-part", {"part": part}, aim=(part,))


#: claim -> its proposer ``f(session, verdict, evidence)``.
PROPOSERS = {
    "ahat_bounds": _pair_rule("claim.unsaturated-pair", "claim.otherwise-branch"),
    "eq13": _pair_rule("claim.eq13-element"),
    "eq15": _pair_rule("claim.eq15-element"),
    "eq16": _pair_rule("claim.eq16-element"),
    "eq3A": _mean_undefined,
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
        s = session(verdict.name, task=evidence.task, gains=evidence.gains, perturbation=evidence.perturbation)
        if s is not None:
            s.base["e"] = repr(float(evidence.e))
            s.ctx.bundle["e"] = s.base["e"]
            propose(s, verdict, evidence)
    return _keep_holds(verdict, reconcile(verdict, s))
