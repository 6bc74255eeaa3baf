"""Fact (iv): 0 < ahat(k) < a(k) for all k, as printed; the corrected bound is 0 < ahat <= a."""
from __future__ import annotations

import numpy as np

from bcast.proofs_checks.certify import gt, le, lt, verification
from bcast.proofs_checks.claims.common import (
    BOUND_RTOL, Claim, certified_search, corrected, element_witness, sampled,
)
from bcast.theory.verdicts import Verdict

NAME = "ahat_bounds"
WHERE = "proof of Theorem 1, fact (iv)"
STATEMENT = "0 < ahat(k) < a(k) for all k in Z_0+ holds from equation (13) and C4"


def verify_strict(pair, element):
    """0 < ahat < a fails at exact inputs: eq. (13)'s 'otherwise' branch (ahat = a), or a saturated ahat outside."""
    if not pair.saturated:
        return verification(pair, "|Delta J| <= c e / a: eq. (13)'s 'otherwise' branch sets ahat = a, so ahat < a "
                            "is false", lhs_abs_Delta_J=pair.abs_delta_J, rhs_c_e_over_a=pair.threshold,
                            ahat=pair.ahat, a=pair.a)
    if gt(pair.ahat, 0) and lt(pair.ahat, pair.a):
        return None
    return verification(pair, "saturated ahat = e c / |Delta J| is not in (0, a)", ahat=pair.ahat, a=pair.a)


def verify_weak(pair, element):
    """0 < ahat <= a fails at exact inputs."""
    if gt(pair.ahat, 0) and le(pair.ahat, pair.a):
        return None
    return verification(pair, "ahat is not in (0, a]", ahat=pair.ahat, a=pair.a)


def check(evidence) -> Verdict:
    """Step (iv): the printed 0 < ahat(k) < a(k); the corrected 0 < ahat <= a."""
    samples, e, model = evidence.samples, evidence.e, evidence.exact

    def strict(sample):
        ok = np.isfinite(sample.delta_J)
        return ok & ~((sample.ahat > 0) & (sample.ahat < sample.a))

    def weak(sample):
        ok = np.isfinite(sample.delta_J)
        return ok & ~((sample.ahat > 0) & (sample.ahat <= sample.a * (1 + BOUND_RTOL)))

    printed = certified_search(samples, strict, verify_strict, model)
    weak_search = certified_search(samples, weak, verify_weak, model)
    checked, w_found = printed.checked, weak_search.found
    nonfinite = sum(int((~np.isfinite(s.delta_J)).sum()) for s in samples)
    positive = [getattr(evidence.c4.sub(name), "verdict", "not reported") for name in ("a_positive", "c_positive")]
    proved = positive == ["holds", "holds"]
    fixed = corrected(
        NAME,
        "0 < ahat(k) <= a(k), indeed ahat = min(a, e c / |Delta J|), with ahat = a exactly in eq. (13)'s "
        "'otherwise' branch |Delta J| <= c e / a",
        "fails" if w_found else ("holds" if proved else "unknown"),
        "proof from eq. (13) and a, c > 0 (C4: a_positive, c_positive); checked on the same samples"
        + ("" if proved else f"; C4's a_positive is {positive[0]}, c_positive {positive[1]}: the proof needs both"),
        "if |Delta J| > c e / a then 0 < e c / |Delta J| < a; otherwise ahat = a > 0 (needs Delta J finite, "
        f"i.e. J finite along the trajectory); {weak_search.violated} of {checked} sampled pairs violate it"
        + ("" if not weak_search.violated else f" in floating point ({weak_search.float_note()})")
        + (f"; {nonfinite} pairs with non-finite Delta J skipped" if nonfinite else ""),
        witness=None if not w_found else {**element_witness(*w_found[:3]), "verification": w_found[3]},
    )
    data = {"sampled": printed.counts}
    if printed.found:
        sample, m, _, check_ = printed.found
        w = element_witness(sample, m, None, threshold_c_e_over_a=e * sample.c[m] / sample.a[m])
        w["verification"] = check_
        where = "a visited step of the trajectory" if sample.source == "trajectory" else (
            "a drawn state (not visited by the simulated trajectory; the claim is for all k)")
        return Verdict(
            NAME, "fails", "counterexample, re-verified at exact inputs",
            f"eq. (13) sets ahat = a whenever |Delta J| <= c e / a, so the strict ahat < a fails at every such step; "
            f"witness at {where}; {printed.violated} of {checked} sampled pairs have ahat = a in floating point, "
            "the witness re-verified at exact inputs",
            witness=w, corrected=fixed, statement=STATEMENT, data=data,
        )
    if printed.violated:
        return Verdict(
            NAME, "unknown", "sampling; float candidates not confirmed at exact inputs",
            f"{printed.float_note('have ahat = a')}; the strict bound fails exactly at steps with "
            "|Delta J| <= c e / a, none of which was confirmed", corrected=fixed, statement=STATEMENT, data=data,
        )
    return Verdict(
        NAME, "unknown", "sampling",
        f"every one of {sampled(printed.counts)} is saturated (|Delta J| > c e / a), where ahat < a strictly; the "
        "strict bound fails exactly at steps with |Delta J| <= c e / a, none of which was sampled",
        corrected=fixed, statement=STATEMENT, data=data,
    )


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
