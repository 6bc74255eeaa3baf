"""Eqs. (12)-(13): the saturated step gamma(d) is the SPSA step with the scalar gain ahat of eq. (13).

Holds exactly for |beta_ij| = 1 (a sympy case analysis); for other perturbations the
elements of d saturate at different |Delta J| and one scalar ahat cannot reproduce
gamma(d).  The corrected statement uses elementwise gains ahat_ij.
"""
from __future__ import annotations

import numpy as np

from bcast.proofs_checks import symbolic
from bcast.proofs_checks.certify import minimum
from bcast.proofs_checks.claims.common import (
    EQUALITY_RTOL, Claim, certified_search, col, corrected, element_witness, equality_verifier, finite_rows, inv,
    is_unit, rel_diff, sampled,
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


def exact_printed(pair, element):
    """Eq. (13) at exact inputs: (gamma(d)_ij, ahat (Delta J / c) beta_ij^{-1}) with eq. (13)'s scalar ahat."""
    beta = pair.beta[pair.index(element)]
    return pair.gamma(element), pair.ahat * (pair.delta_J / pair.c) / beta


def exact_corrected(pair, element):
    """The corrected eq. (13) at exact inputs: ahat_ij = min(a, e c / (|Delta J| |beta_ij^{-1}|)), a at Delta J = 0."""
    beta = pair.beta[pair.index(element)]
    if pair.delta_J.exact and pair.delta_J.q == 0:
        ahat_ij = pair.a
    else:
        ahat_ij = minimum(pair.a, pair.e * pair.c / (pair.abs_delta_J * abs(1 / beta)))
    return pair.gamma(element), ahat_ij * (pair.delta_J / pair.c) / beta


def check(evidence) -> Verdict:
    """Eqs. (12)-(13): gamma(d) = ahat (Delta J / c) xi_1^{-1} with eq. (13)'s ahat."""
    samples, e, perturbation, model = evidence.samples, evidence.e, evidence.perturbation, evidence.exact

    def violation(sample):
        ok = finite_rows(sample)[:, None, None]
        lhs, rhs = gamma(sample.d, e), eq13_rhs(sample, e)
        return ok & (rel_diff(lhs, rhs) > EQUALITY_RTOL)

    printed = certified_search(samples, violation, equality_verifier(exact_printed), model)
    checked, counts = printed.checked, printed.counts
    proof = symbolic.prove_eq13(True)
    holds_when = "exactly the perturbations with |beta_ij| = 1 (values +-1 with any probabilities; Bernoulli, eq. (9))"

    def corrected_violation(sample):
        ok = finite_rows(sample)[:, None, None]
        with np.errstate(all="ignore"):
            rhs = elementwise_ahat(sample, e) * (col(sample.delta_J / sample.c) * inv(sample.beta))
        return ok & (rel_diff(gamma(sample.d, e), rhs) > EQUALITY_RTOL)

    fixed_search = certified_search(samples, corrected_violation, equality_verifier(exact_corrected), model)
    c_found = fixed_search.found
    c_proof = symbolic.prove_eq13(False, elementwise=True)
    fixed = corrected(
        NAME,
        "gamma(d)_ij = ahat_ij (Delta J / c) beta_ij^{-1} with elementwise gains "
        "ahat_ij = min(a, e c / (|Delta J| |beta_ij^{-1}|)) (= a when Delta J = 0), for every beta_ij != 0",
        "fails" if c_found else ("holds" if c_proof else "unknown"),
        "sympy case analysis for a free |beta_ij| = b > 0; checked on the same samples",
        f"proved for every perturbation with beta_ij != 0; {fixed_search.float_note()}",
        witness=None if not c_found else {**element_witness(*c_found[:3]), "verification": c_found[3]},
        certificate=c_proof,
    )
    data = {"sampled": counts, "equality_holds_for": holds_when}
    found = printed.found
    if found:
        sample, m, el, check = found
        i, j = el
        lhs, rhs = gamma(sample.d, e)[m], eq13_rhs(sample, e)[m]
        witness = {**element_witness(sample, m, el, gamma_d_ij=lhs[i, j], ahat_step_ij=rhs[i, j],
                                     gamma_d=lhs, ahat_step=rhs), "verification": check}
        if is_unit(perturbation):
            return Verdict(NAME, "fails", "counterexample, re-verified at exact inputs (contradicts the case proof)",
                           "gamma(d) differs from ahat (Delta J/c) beta^{-1} at a sampled pair, verified at exact "
                           f"inputs: {printed.float_note('differ')}",
                           witness=witness, corrected=fixed, statement=STATEMENT, data=data)
        return Verdict(
            NAME, "fails", "counterexample, re-verified at exact inputs",
            f"with {perturbation.name} perturbations |beta_ij| != 1, so the elements of d saturate at different "
            f"|Delta J| and one scalar ahat cannot reproduce gamma(d): {printed.float_note('differ')}. "
            f"Equality holds for {holds_when}.",
            witness=witness, corrected=fixed, statement=STATEMENT, data=data,
        )
    if is_unit(perturbation):
        agree = (f"{checked} sampled pairs agree (relative {EQUALITY_RTOL:g})" if not printed.violated
                 else printed.float_note("differ"))
        return Verdict(
            NAME, "holds", "sympy case analysis (exhaustive) for |beta_ij| = 1",
            "for beta_ij = +-1, |d_ij| = a|Delta J|/c is the same for every element, so |d_ij| > e iff "
            "|Delta J| > c e / a; then gamma(d)_ij = e sgn(Delta J beta_ij) = (e c/|Delta J|)(Delta J/c) beta_ij^{-1}, "
            f"else gamma(d) = d = a (Delta J/c) beta^{{-1}}; all cases simplify to 0; {agree}. "
            f"Equality holds for {holds_when}.",
            witness={"certificate": proof}, statement=STATEMENT, data=data,
        )
    seen = f"no difference among {sampled(counts)}" if not printed.violated else printed.float_note("differ")
    return Verdict(
        NAME, "unknown", "sampling",
        f"{seen}; the case proof needs |beta_ij| = 1, which {perturbation.name} "
        f"does not guarantee. Equality holds for {holds_when}.",
        corrected=fixed, statement=STATEMENT, data=data,
    )


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
