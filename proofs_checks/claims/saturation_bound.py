"""The norm limit of the modified controller: ||gamma(d_i)||_inf <= e, so the deterministic step is limited.

A consequence of the definition of gamma for every real d (the verdict's proof).  The
samples are searched in floating point for gamma(d) recomputed from d; a candidate would be
a counterexample only if re-verified at exact inputs (:mod:`bcast.proofs_checks.certify`),
which the proof rules out.  The traced controller's own outputs u(2k+1) and the
trajectory's x(2k+2) - x(2k+1) are checked too, with rounding slack: that is a check of
the simulation against eq. (7), reported in ``data["simulated_outputs"]``, not a
counterexample to the claim (which is about eq. (7) itself).
"""
from __future__ import annotations

import math

import numpy as np

from bcast.proofs_checks.certify import Real, gt, verification
from bcast.proofs_checks.claims.common import BOUND_RTOL, Claim, certified_search, element_witness, sampled, search
from bcast.sim.controllers import gamma
from bcast.theory.verdicts import Verdict

NAME = "saturation_bound"
WHERE = "eq. (7) with the saturation gamma of the Notation; Introduction (the norm-limited update vector)"
STATEMENT = ("the modified local controller (eq. (7)) 'can limit the amount of the deterministic input in updating "
             "the robots' position': gamma(d) = min(|d|, e) sgn(d) elementwise, so ||gamma(d_i)||_inf <= e")

#: x(2k+2) - x(2k+1) loses up to a few ulps of |x|: absolute slack, in units of eps * max|x|.
POSITION_ULPS = 8.0


def verify(pair, element):
    """|gamma(d)_ij| > e, or ||gamma(d_i)||_2 > e sqrt(n), at exact inputs."""
    i, j = element
    g = pair.gamma(element)
    if gt(abs(g), pair.e):
        return verification(pair, "|gamma(d)_ij| > e", abs_gamma_d_ij=abs(g), e=pair.e)
    n = pair.shape[1]
    norm_sq = sum((pair.gamma((i, col)) * pair.gamma((i, col)) for col in range(n)), Real.of(0))
    if gt(norm_sq, pair.e * pair.e * n):
        return verification(pair, "||gamma(d_i)||_2^2 > e^2 n", norm_sq=norm_sq, rhs=pair.e * pair.e * n)
    return None


def check(evidence) -> Verdict:
    """||gamma(d_i)||_inf <= e (so ||gamma(d_i)||_2 <= e sqrt(n)); ||u_i(2k+1)||_inf <= c ||beta_i||_inf + e."""
    samples, e, n = evidence.samples, evidence.e, evidence.task.n
    eps = np.finfo(float).eps

    def violation(sample):
        with np.errstate(all="ignore"):
            g = gamma(sample.d, e)
            bad = ~(np.abs(g) <= e)  # NaN counts as a candidate
            bad |= ~(np.sqrt((g * g).sum(axis=-1, keepdims=True)) <= e * math.sqrt(n) * (1 + BOUND_RTOL))
        return np.broadcast_to(bad, sample.d.shape)

    def output_violation(sample):
        bad = np.zeros(sample.d.shape, dtype=bool)
        with np.errstate(all="ignore"):
            if sample.u_odd is not None:
                limit = sample.c_even[:, None, None] * np.abs(sample.beta).max(axis=-1, keepdims=True) + e
                slack = 4 * eps * (limit + np.abs(sample.c_even[:, None, None] * sample.beta))
                applied = -(sample.u_odd + sample.c_even[:, None, None] * sample.beta)
                bad |= ~(np.abs(applied) <= e + slack)
                bad |= ~(np.abs(sample.u_odd).max(axis=-1, keepdims=True) <= limit + slack)
            if sample.x_next is not None and sample.x_odd is not None:
                step = sample.x_next - sample.x_odd
                limit = sample.c_even[:, None, None] * np.abs(sample.beta).max(axis=-1, keepdims=True) + e
                slack = POSITION_ULPS * eps * np.maximum(np.abs(sample.x_next), np.abs(sample.x_odd))
                bad |= ~(np.abs(step) <= limit + slack)
        return bad & np.isfinite(sample.d)  # a non-finite d is not a real d: outside the claim

    result = certified_search(samples, violation, verify, evidence.exact)
    out_found, out_checked, out_violated, _ = search(samples, output_violation)
    outputs = {"checked": out_checked, "exceeding": out_violated,
               "what": "the traced controller's u(2k+1) and x(2k+2) - x(2k+1) against eq. (7)'s limits, in floating "
                       "point with rounding slack (a check of the simulation, not of the claim)"}
    if out_found:
        sample, m, el = out_found
        outputs["first"] = element_witness(sample, m, el, u_odd=None if sample.u_odd is None else sample.u_odd[m],
                                           gamma_d=gamma(sample.d[m], e))
    data = {"sampled": result.counts, "simulated_outputs": outputs}
    if result.found:
        sample, m, el, check_ = result.found
        return Verdict(NAME, "fails", "counterexample, re-verified at exact inputs (contradicts the definition)",
                       result.float_note(), witness={**element_witness(sample, m, el, gamma_d=gamma(sample.d[m], e)),
                                                     "verification": check_},
                       statement=STATEMENT, data=data)
    if result.first is not None:
        sample, m, el = result.first
        data["float_candidate"] = element_witness(sample, m, el, gamma_d=gamma(sample.d[m], e))
    seen = (f"No violation among {sampled(result.counts)}" if not result.violated else
            f"Floating point: {result.float_note('look violated (a non-finite d: J not finite there)')}; a real d "
            "never violates it")
    mismatch = ("" if not out_violated else
                f". The traced controller's outputs exceed eq. (7)'s limits at {out_violated} of {out_checked} pairs "
                "(a mismatch of the simulation with eq. (7), not a counterexample; data['simulated_outputs'])")
    return Verdict(
        NAME, "holds", "proof from the definition of gamma; checked on the samples",
        "each element of gamma(d) is sign(d_ij) min(|d_ij|, e), of size <= e (for real d), so "
        "||gamma(d_i)||_inf <= e and ||gamma(d_i)||_2 <= e sqrt(n); u_i(2k+1) = -xi_i2 - gamma(d_i) = "
        "-c beta_i - gamma(d_i) gives ||u_i||_inf <= c ||beta_i||_inf + e (triangle inequality). "
        f"{seen} (controller outputs and x(2k+2) - x(2k+1) of the trajectory){mismatch}",
        statement=STATEMENT, data=data)


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
