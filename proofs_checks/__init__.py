"""Checks of the proof of Theorem 1, claim by claim, literally as printed.

- :mod:`bcast.proofs_checks.trace`: per-step internals (beta, Delta J, d, ahat) of
  trajectories equal to :mod:`bcast.sim.reference`'s, and drawn pairs;
- :mod:`bcast.proofs_checks.symbolic`: exhaustive sympy case proofs of eqs. (12)-(16);
- :mod:`bcast.proofs_checks.taylor`: delta_0 (eq. (17)) and omega_0 (C1) for eq. (18);
- :mod:`bcast.proofs_checks.certify`: the re-verification of a float candidate at exact
  inputs (exact Fractions or outward-rounded intervals) before any claim reports a witness;
- :mod:`bcast.proofs_checks.evidence`: ``ProofEvidence``, the one evidence object
  every claim reads (its costly parts computed on first use);
- :mod:`bcast.proofs_checks.claims`: one module per claim, ``CLAIMS`` (a registry of
  ``Claim(name, where, statement, check)``, ``check(evidence) -> Verdict``);
- :mod:`bcast.proofs_checks.run`: ``check_proofs(task, gains, e, perturbation, ...)``
  -> ``{name: Verdict}`` in the registry's order;
- :mod:`bcast.cli.proofs`: ``bcast proofs``.
"""
