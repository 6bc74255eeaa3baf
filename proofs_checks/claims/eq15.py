"""Eq. (15): gamma(d) = e sgn(Delta J xi_1^{-1}) if |Delta J| > e c / a, else d.

As printed the case split is one threshold for all elements, true for |beta_ij| = 1;
the corrected split is per element, |Delta J| > e c |beta_ij| / a.
"""
from __future__ import annotations

import numpy as np

from bcast.proofs_checks import symbolic
from bcast.proofs_checks.certify import gt
from bcast.proofs_checks.claims.common import Claim, col, inv, pointwise_claim
from bcast.sim.controllers import gamma
from bcast.theory.verdicts import Verdict

NAME = "eq15"
WHERE = "proof of Theorem 1, fact (iii): eq. (15)"
STATEMENT = ("gamma(d((2k+1), xi_i(2k+1), y(2k+1))) = e sgn(Delta J xi_i1^(-1)(2k+1)) if |Delta J| > e c(2k+1) / "
             "a(2k+1), a(2k+1) (Delta J / c(2k+1)) xi_i1^(-1)(2k+1) otherwise (eq. (15))")


def printed_rhs(sample, e):
    """Eq. (15)'s right-hand side as printed: one threshold e c / a for every element."""
    with np.errstate(all="ignore"):
        above = col(np.abs(sample.delta_J) > e * sample.c / sample.a).astype(bool)
        sat = e * np.sign(col(sample.delta_J) * inv(sample.beta))
        return np.where(above, sat, sample.d)


def corrected_rhs(sample, e):
    """The elementwise split: element (i, j) saturates iff |Delta J| > e c |beta_ij| / a."""
    with np.errstate(all="ignore"):
        above = col(np.abs(sample.delta_J)) > e * col(sample.c / sample.a) * np.abs(sample.beta)
        sat = e * np.sign(col(sample.delta_J) * inv(sample.beta))
        return np.where(above, sat, sample.d)


def exact_printed(pair, element):
    """Eq. (15) at exact inputs: (gamma(d)_ij, e sgn(Delta J beta_ij^{-1}) if |Delta J| > e c / a else d_ij)."""
    rhs = pair.e * pair.sat_sign(element) if pair.saturated else pair.d(element)
    return pair.gamma(element), rhs


def exact_corrected(pair, element):
    """The elementwise split at exact inputs: saturated iff |Delta J| > e c |beta_ij| / a."""
    beta = pair.beta[pair.index(element)]
    above = gt(pair.abs_delta_J, pair.e * pair.c * abs(beta) / pair.a)
    return pair.gamma(element), (pair.e * pair.sat_sign(element) if above else pair.d(element))


def check(evidence) -> Verdict:
    """Eq. (15): gamma(d) = e sgn(Delta J xi_1^{-1}) if |Delta J| > e c / a, else d."""
    e = evidence.e
    return pointwise_claim(
        NAME, STATEMENT, evidence,
        printed=lambda s: (gamma(s.d, e), printed_rhs(s, e)),
        corrected_fn=lambda s: (gamma(s.d, e), corrected_rhs(s, e)),
        exact_printed=exact_printed, exact_corrected=exact_corrected,
        proof_unit=symbolic.prove_eq15(True),
        proof_general=symbolic.prove_eq15(False, elementwise=True),
        corrected_statement="gamma(d)_ij = e sgn(Delta J beta_ij^{-1}) if |Delta J| > e c |beta_ij| / a, "
        "else d_ij (the case split is per element: |d_ij| > e iff |Delta J| > e c |beta_ij| / a)",
        why_fails="|d_ij| = a |Delta J| / (c |beta_ij|), so an element saturates iff |Delta J| > e c |beta_ij| / a, "
        "not at the common threshold e c / a when |beta_ij| != 1",
        what="for beta_ij = +-1 every element has |d_ij| = a|Delta J|/c, so |d_ij| > e iff |Delta J| > e c / a",
    )


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
