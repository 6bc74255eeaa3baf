"""Eqs. (12)-(13): the saturated step gamma(d) is the SPSA step with the scalar gain ahat of eq. (13).

Holds exactly for |beta_ij| = 1 (a sympy case analysis); for other perturbations the
elements of d saturate at different |Delta J| and one scalar ahat cannot reproduce
gamma(d).  The corrected statement uses elementwise gains ahat_ij.
"""
from __future__ import annotations

import numpy as np

from bcast.proofs_checks import symbolic
from bcast.proofs_checks.claims.common import (
    EQUALITY_RTOL, Claim, col, corrected, element_witness, finite_rows, inv, is_unit, rel_diff, sampled, search,
)
from bcast.sim.controllers import gamma
from bcast.theory.verdicts import Verdict

NAME = "eq13"
WHERE = "proof of Theorem 1, fact (i): eqs. (11)-(13)"
STATEMENT = ("x_i(2k+2) = x_i(2k+1) - xi_i2(2k+1) - ahat (Delta J / c(2k+1)) xi_i1^(-1)(2k+1) (eq. (12)), i.e. "
             "gamma(d) = ahat (Delta J / c) xi_i1^(-1), where ahat(2k) = ahat(2k+1) := e c(2k+1)/|Delta J| if "
             "|Delta J| > c(2k+1) e / a(2k+1), a(2k+1) otherwise (eq. (13))")


def eq13_rhs(sample, e):
    """ahat (Delta J / c) beta^{-1} with eq. (13)'s scalar ahat, per element."""
    with np.errstate(all="ignore"):
        return col(sample.ahat) * (col(sample.delta_J / sample.c) * inv(sample.beta))


def elementwise_ahat(sample, e):
    """The corrected gains ahat_ij = min(a, e c / (|Delta J| |beta_ij^{-1}|)), (M, N, n)."""
    with np.errstate(all="ignore"):
        bound = col(e * sample.c) / (col(np.abs(sample.delta_J)) * np.abs(inv(sample.beta)))
        return np.minimum(col(sample.a), np.where(np.isnan(bound), np.inf, bound))


def check(evidence) -> Verdict:
    """Eqs. (12)-(13): gamma(d) = ahat (Delta J / c) xi_1^{-1} with eq. (13)'s ahat."""
    samples, e, perturbation = evidence.samples, evidence.e, evidence.perturbation

    def violation(sample):
        ok = finite_rows(sample)[:, None, None]
        lhs, rhs = gamma(sample.d, e), eq13_rhs(sample, e)
        return ok & (rel_diff(lhs, rhs) > EQUALITY_RTOL)

    found, checked, violated, counts = search(samples, violation)
    proof = symbolic.prove_eq13(True)
    holds_when = "exactly the perturbations with |beta_ij| = 1 (values +-1 with any probabilities; Bernoulli, eq. (9))"

    def corrected_violation(sample):
        ok = finite_rows(sample)[:, None, None]
        with np.errstate(all="ignore"):
            rhs = elementwise_ahat(sample, e) * (col(sample.delta_J / sample.c) * inv(sample.beta))
        return ok & (rel_diff(gamma(sample.d, e), rhs) > EQUALITY_RTOL)

    c_found, _, c_violated, _ = search(samples, corrected_violation)
    c_proof = symbolic.prove_eq13(False, elementwise=True)
    fixed = corrected(
        NAME,
        "gamma(d)_ij = ahat_ij (Delta J / c) beta_ij^{-1} with elementwise gains "
        "ahat_ij = min(a, e c / (|Delta J| |beta_ij^{-1}|)) (= a when Delta J = 0), for every beta_ij != 0",
        "holds" if c_proof and not c_found else ("fails" if c_found else "unknown"),
        "sympy case analysis for a free |beta_ij| = b > 0; checked on the same samples",
        f"proved for every perturbation with beta_ij != 0; {c_violated} of {checked} sampled pairs violate it",
        witness=None if not c_found else element_witness(*c_found),
        certificate=c_proof,
    )
    data = {"sampled": counts, "equality_holds_for": holds_when}
    if is_unit(perturbation):
        if found:
            sample, m, el = found
            lhs, rhs = gamma(sample.d, e)[m], eq13_rhs(sample, e)[m]
            return Verdict(NAME, "fails", "sampled counterexample (contradicts the case proof: rounding?)",
                           "gamma(d) differs from ahat (Delta J/c) beta^{-1} at a sampled pair",
                           witness=element_witness(sample, m, el, gamma_d=lhs, ahat_step=rhs), corrected=fixed,
                           statement=STATEMENT, data=data)
        return Verdict(
            NAME, "holds", "sympy case analysis (exhaustive) for |beta_ij| = 1",
            "for beta_ij = +-1, |d_ij| = a|Delta J|/c is the same for every element, so |d_ij| > e iff "
            "|Delta J| > c e / a; then gamma(d)_ij = e sgn(Delta J beta_ij) = (e c/|Delta J|)(Delta J/c) beta_ij^{-1}, "
            f"else gamma(d) = d = a (Delta J/c) beta^{{-1}}; all cases simplify to 0; {checked} sampled pairs agree "
            f"(relative {EQUALITY_RTOL:g}). Equality holds for {holds_when}.",
            witness={"certificate": proof}, statement=STATEMENT, data=data,
        )
    if found:
        sample, m, el = found
        i, j = el
        lhs, rhs = gamma(sample.d, e)[m], eq13_rhs(sample, e)[m]
        return Verdict(
            NAME, "fails", "sampled counterexample",
            f"with {perturbation.name} perturbations |beta_ij| != 1, so the elements of d saturate at different "
            f"|Delta J| and one scalar ahat cannot reproduce gamma(d): {violated} of {checked} sampled pairs differ. "
            f"Equality holds for {holds_when}.",
            witness=element_witness(sample, m, el, gamma_d_ij=lhs[i, j], ahat_step_ij=rhs[i, j],
                                    gamma_d=lhs, ahat_step=rhs),
            corrected=fixed, statement=STATEMENT, data=data,
        )
    return Verdict(
        NAME, "unknown", "sampling",
        f"no difference among {sampled(counts)}; the case proof needs |beta_ij| = 1, which {perturbation.name} "
        f"does not guarantee. Equality holds for {holds_when}.",
        corrected=fixed, statement=STATEMENT, data=data,
    )


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
