"""Fact (iv): 0 < ahat(k) < a(k) for all k, as printed; the corrected bound is 0 < ahat <= a."""
from __future__ import annotations

import numpy as np

from bcast.proofs_checks.claims.common import BOUND_RTOL, Claim, corrected, element_witness, sampled, search
from bcast.theory.verdicts import Verdict

NAME = "ahat_bounds"
WHERE = "proof of Theorem 1, fact (iv)"
STATEMENT = "0 < ahat(k) < a(k) for all k in Z_0+ holds from equation (13) and C4"


def check(evidence) -> Verdict:
    """Step (iv): the printed 0 < ahat(k) < a(k); the corrected 0 < ahat <= a."""
    samples, e = evidence.samples, evidence.e

    def strict(sample):
        ok = np.isfinite(sample.delta_J)
        return ok & ~((sample.ahat > 0) & (sample.ahat < sample.a))

    def weak(sample):
        ok = np.isfinite(sample.delta_J)
        return ok & ~((sample.ahat > 0) & (sample.ahat <= sample.a * (1 + BOUND_RTOL)))

    found, checked, violated, counts = search(samples, strict)
    w_found, _, w_violated, _ = search(samples, weak)
    nonfinite = sum(int((~np.isfinite(s.delta_J)).sum()) for s in samples)
    fixed = corrected(
        NAME,
        "0 < ahat(k) <= a(k), indeed ahat = min(a, e c / |Delta J|), with ahat = a exactly in eq. (13)'s "
        "'otherwise' branch |Delta J| <= c e / a",
        "fails" if w_found else "holds",
        "proof from eq. (13) and a > 0 (C4: a_positive); checked on the same samples",
        "if |Delta J| > c e / a then 0 < e c / |Delta J| < a; otherwise ahat = a > 0 (needs Delta J finite, "
        f"i.e. J finite along the trajectory); {w_violated} of {checked} sampled pairs violate it"
        + (f"; {nonfinite} pairs with non-finite Delta J skipped" if nonfinite else ""),
        witness=None if not w_found else element_witness(*w_found),
    )
    data = {"sampled": counts}
    if found:
        sample, m, _ = found
        w = element_witness(sample, m, None, threshold_c_e_over_a=e * sample.c[m] / sample.a[m])
        where = "a visited step of the trajectory" if sample.source == "trajectory" else (
            "a drawn state (not visited by the simulated trajectory; the claim is for all k)")
        return Verdict(
            NAME, "fails", "counterexample",
            f"eq. (13) sets ahat = a whenever |Delta J| <= c e / a, so the strict ahat < a fails at every such step; "
            f"witness at {where}; {violated} of {checked} sampled pairs have ahat = a",
            witness=w, corrected=fixed, statement=STATEMENT, data=data,
        )
    return Verdict(
        NAME, "unknown", "sampling",
        f"every one of {sampled(counts)} is saturated (|Delta J| > c e / a), where ahat < a strictly; the strict "
        "bound fails exactly at steps with |Delta J| <= c e / a, none of which was sampled",
        corrected=fixed, statement=STATEMENT, data=data,
    )


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
