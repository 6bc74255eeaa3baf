"""Eq. (20): sum ahat(2k) >= sum c e / |Delta J| >= sum e (n delta_0 + c n^2 omega_0^2 / 2)^{-1} = oo.

The proof compares the sums term by term, and that step is false at unsaturated steps
(ahat = min(a, c e / |Delta J|) < c e / |Delta J|): a failing sub-check with a re-verified
witness.  The printed inequality is one of infinite sums, though, which both sides being
infinite satisfies, so a termwise reversal alone leaves the claim ``unknown``; the claim
fails outright when sum a < oo (C4), since ahat <= a.
"""
from __future__ import annotations

import numpy as np

from bcast.proofs_checks.certify import lt, verification
from bcast.proofs_checks.claims.common import (
    BOUND_RTOL, Claim, certified_search, corrected, derived_sum_verification, element_witness, sampled,
    sum_a_closed_form, sum_a_finite_for_ahat,
)
from bcast.theory.verdicts import Verdict

NAME = "eq20"
WHERE = "proof of Theorem 1, fact (iv): eq. (20)"
STATEMENT = ("from equations (13) and (18), e > 0, n > 0, delta_0 > 0 and omega_0 > 0: sum_k ahat(2k) >= "
             "sum_k c(2k) e / |Delta J| >= sum_k e (n delta_0 + c(2k) n^2 omega_0^2 / 2)^(-1) = oo w.p.1 (eq. (20))")


def verify_reversed(pair, _element):
    """ahat(2k) < c(2k) e / |Delta J| at exact inputs (eq. (20)'s first inequality reversed)."""
    bound = pair.c_even * pair.e / pair.abs_delta_J
    if not lt(pair.ahat, bound):
        return None
    branch = "eq. (13)'s 'otherwise' branch, ahat = a" if not pair.saturated else "saturated branch"
    return verification(pair, f"ahat(2k) < c(2k) e / |Delta J| at this k ({branch}): the first inequality of "
                        "eq. (20) read termwise, as the proof compares the sums", ahat=pair.ahat,
                        rhs_c_e_over_abs_Delta_J=bound)


def check(evidence) -> Verdict:
    """Eq. (20): sum ahat(2k) >= sum c e / |Delta J| >= sum e (n delta_0 + ...)^{-1} = oo."""
    samples, taylors, e = evidence.samples, evidence.taylors, evidence.e
    c4, gains = evidence.c4, evidence.gains

    def reversed_first(sample):
        with np.errstate(all="ignore"):
            bound = sample.c_even * e / np.abs(sample.delta_J)
            return np.isfinite(sample.delta_J) & (sample.ahat * (1 + BOUND_RTOL) < bound)

    first = certified_search(samples, reversed_first, verify_reversed, evidence.exact)
    found, checked, violated, counts = first.found, first.checked, first.violated, first.counts
    sum_a = c4.sub("sum_a_diverges")
    closed = sum_a_closed_form(gains)
    data = {"sampled": counts, "partial_sums": evidence.ahat_sums}
    if closed:
        data["sum_k_a(k)"] = closed[0]
        data["sum_j_a(2j)"] = closed[1]
    # Corrected lower bound, checked on the same samples.
    c_bad = c_total = 0
    for sample, taylor in zip(samples, taylors):
        with np.errstate(all="ignore"):
            l1 = np.abs(sample.beta).sum(axis=(1, 2))
            l2sq = (sample.beta * sample.beta).sum(axis=(1, 2))
            lower = np.minimum(sample.a, e / (taylor.grad_inf * l1 + 0.5 * sample.c_even * taylor.spec * l2sq))
            ok = np.isfinite(lower) & np.isfinite(sample.delta_J)
            bad = ok & (sample.ahat * (1 + BOUND_RTOL) < lower)
        c_total += int(ok.sum())
        c_bad += int(bad.sum())
    sum_a_text = "unknown"
    if sum_a is not None:
        sum_a_text = f"C4's sum_a_diverges {sum_a.verdict}: {sum_a.detail}"
    conclusion = ("sum ahat = oo iff sum a = oo on realisations where sup_k delta_0(k) and sup_k omega_0'(k) are "
                  "finite (C2 and C1 on a neighbourhood of the trajectory, neither of which a simulation proves); "
                  + sum_a_text)
    c_pair = c4.sub("c_paired")
    paired = c_pair is not None and c_pair.verdict == "holds"
    fixed = corrected(
        NAME,
        "given c(2k+1) = c(2k) (C4's pairing) and J C^2 on each segment [x(2k), x(2k) + c beta]: "
        "ahat(2k) >= min(a(2k), e / (delta_0(k) ||beta||_1 + c(2k) omega_0'(k) ||beta||_2^2 / 2)) with "
        "delta_0(k) = ||grad J(x(2k))||_inf and omega_0'(k) the sup of the Hessian's spectral norm on the segment; "
        "hence, on a realisation with bounded trajectory (C2) along which delta_0(k) and omega_0'(k) stay bounded "
        "(C1 on a neighbourhood of it), sum ahat = oo iff sum a = oo; and always sum ahat <= sum a (ahat <= a)",
        "holds" if paired else "unknown",
        "proof: ahat = min(a, c e/|Delta J|) and the corrected eq. (19); checked on the same samples"
        + ("" if paired else f"; C4's c_paired is {getattr(c_pair, 'verdict', 'not reported')}, so the step "
           "c(2k+1) = c(2k) the proof uses is not established"),
        f"{c_bad} of {c_total} sampled pairs violate the lower bound"
        + ("" if all(t.rigorous for t in taylors) else " (omega_0' estimated, so a violation would not be proof)")
        + (" in floating point (not re-verified: the bound is proved)" if c_bad else "")
        + f". Conclusion: {conclusion}",
    )
    parts, checks = [], []
    witness = None
    verdict = "unknown"
    if found:
        sample, m, _, check_ = found
        with np.errstate(all="ignore"):  # the float Delta J may be 0 where the exact one is not
            bound = sample.c_even[m] * e / abs(sample.delta_J[m])
        termwise = element_witness(sample, m, None, c_e_over_abs_Delta_J=bound)
        termwise["verification"] = check_
        text = (f"the proof's termwise step ahat(2k) >= c e/|Delta J| is false at unsaturated steps: ahat = "
                f"min(a, c e/|Delta J|) < c e/|Delta J| when |Delta J| < c e / a ({violated} of {checked} sampled "
                "pairs in floating point; the witness re-verified at exact inputs)")
        checks.append(Verdict("termwise_first_inequality", "fails", "counterexample, re-verified at exact inputs",
                              text, witness=termwise))
        parts.append(text + "; the sums themselves may both be infinite, so that alone does not refute eq. (20)")
    elif violated:
        parts.append(f"the first inequality: {first.float_note('are reversed')}")
    else:
        parts.append(f"the first inequality holds with equality at every one of {sampled(counts)} (all saturated)")
    a_pos = c4.sub("a_positive")
    derived = sum_a_finite_for_ahat(c4)
    if derived:
        verdict = "fails"
        bound = f" = {closed[0]:.6g}" if closed else ""
        parts.append(f"the conclusion sum ahat = oo is false: ahat <= a gives sum_k ahat(k) <= sum_k a(k){bound} < oo "
                     f"for every realisation (C4: {sum_a.detail})")
        witness = {"proof": "sum_k ahat(k) <= sum_k a(k) < oo", "sum_k_a(k)": closed[0] if closed else None,
                   "c4_sum_a_diverges": sum_a.to_dict(), "verification": derived_sum_verification(*derived)}
    elif sum_a is not None and sum_a.verdict == "fails":
        parts.append(f"C4's sum a < oo ({sum_a.detail}), but ahat <= a needs a > 0, and C4's a_positive is "
                     f"{getattr(a_pos, 'verdict', 'not reported')}")
    elif sum_a is not None and sum_a.verdict == "holds":
        parts.append("sum a = oo (C4); divergence of sum ahat then follows from the corrected lower bound under C2, "
                     "which a simulation cannot prove")
    if not found and verdict != "fails":
        parts.append("eq. (19), used for the second inequality, is checked separately")
    return Verdict(NAME, verdict, "closed form (C4); the proof's termwise step by counterexample", "; ".join(parts),
                   checks=tuple(checks), witness=witness, corrected=fixed, statement=STATEMENT, data=data)


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
