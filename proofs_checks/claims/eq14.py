"""Eq. (14): where an element of d exceeds e, gamma(d) is e sgn(Delta J xi_1^{-1}) there."""
from __future__ import annotations

import numpy as np

from bcast.proofs_checks import symbolic
from bcast.proofs_checks.certify import gt
from bcast.proofs_checks.claims.common import (
    EQUALITY_RTOL, Claim, certified_search, col, element_witness, equality_verifier, finite_rows, inv, rel_diff,
)
from bcast.sim.controllers import gamma
from bcast.theory.verdicts import Verdict

NAME = "eq14"
WHERE = "proof of Theorem 1, fact (iii): eq. (14)"
STATEMENT = ("gamma(d((2k+1), xi_i(2k+1), y(2k+1))) = min(|d|, e) sgn(d), since a(2k+1) (Delta J / c(2k+1)) "
             "xi_i1^(-1)(2k+1) > e is equivalent to e sgn(Delta J xi_i1^(-1)(2k+1)) (eq. (14))")


def exact_sides(pair, element):
    """(gamma(d)_ij, e sgn(Delta J beta_ij^{-1})) at exact inputs."""
    return pair.gamma(element), pair.e * pair.sat_sign(element)


def exact_premise(pair, element):
    """|d_ij| > e, decided at exact inputs."""
    return gt(abs(pair.d(element)), pair.e)


def check(evidence) -> Verdict:
    """Eq. (14): where |d_ij| > e, gamma(d)_ij = e sgn(Delta J xi_1^{-1})_ij."""
    samples, e = evidence.samples, evidence.e

    def violation(sample):
        ok = finite_rows(sample)[:, None, None] & (np.abs(sample.d) > e)
        with np.errstate(all="ignore"):
            rhs = e * np.sign(col(sample.delta_J) * inv(sample.beta))
        return ok & (rel_diff(gamma(sample.d, e), rhs) > EQUALITY_RTOL)

    search = certified_search(samples, violation, equality_verifier(exact_sides, exact_premise), evidence.exact)
    proof = symbolic.prove_eq14()
    data = {"sampled": search.counts}
    if search.found:
        sample, m, el, check_ = search.found
        return Verdict(NAME, "fails", "counterexample, re-verified at exact inputs (contradicts the case proof)",
                       search.float_note(), witness={**element_witness(sample, m, el), "verification": check_},
                       statement=STATEMENT, data=data)
    verdict = "holds" if proof else "unknown"
    agree = f"{search.checked} sampled pairs agree" if not search.violated else search.float_note()
    return Verdict(
        NAME, verdict, "sympy case analysis (exhaustive), any |beta_ij| = b > 0",
        "a, c > 0 give sgn(d_ij) = sgn(Delta J beta_ij^{-1}), and gamma(d)_ij = e sgn(d_ij) when |d_ij| > e "
        f"(definition of gamma); this holds for every perturbation; {agree}.",
        witness={"certificate": proof} if proof else None, statement=STATEMENT, data=data,
    )


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
