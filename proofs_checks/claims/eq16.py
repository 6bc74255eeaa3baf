"""Eq. (16): e sgn(Delta J xi_1^{-1}) = (e c / |Delta J|) (Delta J / c) xi_1^{-1} on the saturated branch.

True for |beta_ij| = 1; in general the right-hand side has size e / |beta_ij|, and the
corrected statement divides by |beta_ij^{-1}|.
"""
from __future__ import annotations

import numpy as np

from bcast.proofs_checks import symbolic
from bcast.proofs_checks.claims.common import Claim, col, inv, pointwise_claim
from bcast.theory.verdicts import Verdict

NAME = "eq16"
WHERE = "proof of Theorem 1, fact (iii): eq. (16)"
STATEMENT = ("e sgn(Delta J xi_i1^(-1)(2k+1)) = e (c(2k+1)/c(2k+1)) (|Delta J|/|Delta J|) sgn(Delta J "
             "xi_i1^(-1)(2k+1)) = e (c(2k+1)/|Delta J|) (Delta J / c(2k+1)) xi_i1^(-1)(2k+1) (eq. (16))")


def exact_printed(pair, element):
    """Eq. (16) at exact inputs: (e sgn(Delta J beta_ij^{-1}), (e c / |Delta J|) (Delta J / c) beta_ij^{-1})."""
    beta = pair.beta[pair.index(element)]
    rhs = (pair.e * pair.c / pair.abs_delta_J) * (pair.delta_J / pair.c) / beta
    return pair.e * pair.sat_sign(element), rhs


def exact_corrected(pair, element):
    """The corrected eq. (16) at exact inputs: the scale e c / (|Delta J| |beta_ij^{-1}|)."""
    beta = pair.beta[pair.index(element)]
    scale = pair.e * pair.c / (pair.abs_delta_J * abs(1 / beta))
    return pair.e * pair.sat_sign(element), scale * (pair.delta_J / pair.c) / beta


def saturated_branch_exact(pair, element):
    """Eq. (16)'s case |Delta J| > c e / a, decided at exact inputs."""
    return pair.saturated


def check(evidence) -> Verdict:
    """Eq. (16): e sgn(Delta J xi_1^{-1}) = e c/|Delta J| (Delta J / c) xi_1^{-1} (at |Delta J| > e c / a)."""
    e = evidence.e

    def printed(s):
        with np.errstate(all="ignore"):
            lhs = e * np.sign(col(s.delta_J) * inv(s.beta))
            rhs = col(e * s.c / np.abs(s.delta_J)) * (col(s.delta_J / s.c) * inv(s.beta))
        return lhs, rhs

    def corrected_fn(s):
        with np.errstate(all="ignore"):
            lhs = e * np.sign(col(s.delta_J) * inv(s.beta))
            scale = col(e * s.c / np.abs(s.delta_J)) / np.abs(inv(s.beta))
            rhs = scale * (col(s.delta_J / s.c) * inv(s.beta))
        return lhs, rhs

    def saturated_branch(s):
        with np.errstate(all="ignore"):
            return col(np.abs(s.delta_J) > e * s.c / s.a).astype(bool)

    return pointwise_claim(
        NAME, STATEMENT, evidence, printed=printed, corrected_fn=corrected_fn,
        exact_printed=exact_printed, exact_corrected=exact_corrected, exact_mask=saturated_branch_exact,
        proof_unit=symbolic.prove_eq16(True), proof_general=symbolic.prove_eq16(False, elementwise=True),
        corrected_statement="e sgn(Delta J beta_ij^{-1}) = (e c / (|Delta J| |beta_ij^{-1}|)) (Delta J / c) beta_ij^{-1} "
        "for Delta J != 0",
        why_fails="the right-hand side is e sgn(Delta J) beta_ij^{-1}, of size e / |beta_ij|, which is e only if "
        "|beta_ij^{-1}| = 1",
        what="for Delta J != 0 the right-hand side is e sgn(Delta J) beta_ij^{-1} = e sgn(Delta J beta_ij) when beta_ij = +-1",
        mask=saturated_branch,
    )


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
