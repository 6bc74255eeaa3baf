"""The norm limit of the modified controller: ||gamma(d_i)||_inf <= e, so the deterministic step is limited.

Checked on the controller's own outputs u(2k+1) and on the trajectory's
x(2k+2) - x(2k+1), besides gamma(d) recomputed from d.
"""
from __future__ import annotations

import math

import numpy as np

from bcast.proofs_checks.claims.common import BOUND_RTOL, Claim, element_witness, sampled, search
from bcast.sim.controllers import gamma
from bcast.theory.verdicts import Verdict

NAME = "saturation_bound"
WHERE = "eq. (7) with the saturation gamma of the Notation; Introduction (the norm-limited update vector)"
STATEMENT = ("the modified local controller (eq. (7)) 'can limit the amount of the deterministic input in updating "
             "the robots' position': gamma(d) = min(|d|, e) sgn(d) elementwise, so ||gamma(d_i)||_inf <= e")

#: x(2k+2) - x(2k+1) loses up to a few ulps of |x|: absolute slack, in units of eps * max|x|.
POSITION_ULPS = 8.0


def check(evidence) -> Verdict:
    """||gamma(d_i)||_inf <= e (so ||gamma(d_i)||_2 <= e sqrt(n)); ||u_i(2k+1)||_inf <= c ||beta_i||_inf + e."""
    samples, e, n = evidence.samples, evidence.e, evidence.task.n
    eps = np.finfo(float).eps

    def violation(sample):
        with np.errstate(all="ignore"):
            g = gamma(sample.d, e)
            bad = ~(np.abs(g) <= e)  # NaN counts as a violation
            bad |= ~(np.sqrt((g * g).sum(axis=-1, keepdims=True)) <= e * math.sqrt(n) * (1 + BOUND_RTOL))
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
        return np.broadcast_to(bad, sample.d.shape)

    found, checked, violated, counts = search(samples, violation)
    data = {"sampled": counts}
    if found:
        sample, m, el = found
        return Verdict(NAME, "fails", "sampled counterexample",
                       f"{violated} of {checked} pairs violate the bound (non-finite d?)",
                       witness=element_witness(sample, m, el, u_odd=None if sample.u_odd is None else sample.u_odd[m],
                                               gamma_d=gamma(sample.d[m], e)),
                       statement=STATEMENT, data=data)
    return Verdict(
        NAME, "holds", "proof from the definition of gamma; checked on the samples",
        "each element of gamma(d) is sign(d_ij) min(|d_ij|, e), of size <= e (for real d), so "
        "||gamma(d_i)||_inf <= e and ||gamma(d_i)||_2 <= e sqrt(n); u_i(2k+1) = -xi_i2 - gamma(d_i) = "
        "-c beta_i - gamma(d_i) gives ||u_i||_inf <= c ||beta_i||_inf + e (triangle inequality). "
        f"No violation among {sampled(counts)} (controller outputs and x(2k+2) - x(2k+1) of the trajectory)",
        statement=STATEMENT, data=data)


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
