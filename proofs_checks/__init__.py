"""Checks of the proof of Theorem 1, claim by claim, literally as printed.

- :mod:`proofs_checks.trace`: per-step internals (beta, Delta J, d, ahat) of
  trajectories equal to :mod:`sim.reference`'s, and drawn pairs;
- :mod:`proofs_checks.symbolic`: exhaustive sympy case proofs of eqs. (12)-(16);
- :mod:`proofs_checks.taylor`: delta_0 (eq. (17)) and omega_0 (C1) for eq. (18);
- :mod:`proofs_checks.claims`: one check per claim -> ``ClaimResult``;
- :mod:`proofs_checks.run`: ``check_proofs(task, gains, e, perturbation, ...)``;
- :mod:`proofs_checks.cli`: ``bcast proofs``.
"""
