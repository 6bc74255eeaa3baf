"""``check_proofs``: every claim of the proof of Theorem 1 for one task, gains, e, perturbation.

Builds one :class:`bcast.proofs_checks.evidence.ProofEvidence` (trajectories,
drawn pairs, Taylor data, C4, ... computed on first use) and runs every claim of
:data:`bcast.proofs_checks.claims.CLAIMS` on it, in the registry's order.
"""
from __future__ import annotations

from bcast.proofs_checks.claims import CLAIMS
from bcast.proofs_checks.evidence import PROOF_DEFAULTS, ProofEvidence

__all__ = ["PROOF_DEFAULTS", "check_proofs"]


def check_proofs(task, gains, e, perturbation=None, *, runs=PROOF_DEFAULTS["runs"],
                 iters=PROOF_DEFAULTS["iters"], seed=PROOF_DEFAULTS["seed"]) -> dict:
    """``{claim name: Verdict}`` for every claim of :data:`bcast.proofs_checks.claims.CLAIMS`, in its order.

    Every ``fails`` rests on a kernel certificate (:mod:`bcast.proofs_checks.claim_certificates`).

    ``e`` and ``gains`` are taken as resolved (:func:`bcast.proofs` resolves and validates them once);
    ``perturbation`` None is eq. (9)'s Bernoulli.  Bad sizes (iters < 2) or a bad perturbation raise
    :class:`bcast.errors.InputError`.
    """
    evidence = ProofEvidence(task, gains, e, perturbation, runs=runs, iters=iters, seed=seed)
    return {claim.name: _checked(claim, evidence) for claim in CLAIMS.values()}


def _checked(claim, evidence):
    """The claim's certified verdict; under a command budget (``--budget``) within what is left of it, else
    ``unknown (budget: ...)`` (the evidence a claim left half-computed is computed again by the next)."""
    from bcast.proofs_checks.claim_certificates import certify
    from bcast.theory.budget import Timeout, remaining, time_limit
    from bcast.theory.verdicts import Verdict

    if remaining() is None:
        return certify(claim.check(evidence), evidence)
    limit = time_limit(float("inf"), label=claim.name)
    try:
        with limit:
            return certify(claim.check(evidence), evidence)
    except Timeout as timeout:
        if timeout.token is not limit:
            raise
        return Verdict(claim.name, "unknown", "budget", f"unknown ({timeout.reason}); raise the budget "
                       "(--budget SECONDS) for a longer attempt", statement=claim.statement)
