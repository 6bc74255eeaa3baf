"""Checks of the proof of Theorem 1, claim by claim, literally as printed.

- :mod:`bcast.proofs_checks.trace`: per-step internals (beta, Delta J, d, ahat) of
  trajectories equal to :mod:`bcast.sim.reference`'s, and drawn pairs;
- :mod:`bcast.proofs_checks.symbolic`: exhaustive sympy case proofs of eqs. (12)-(16);
- :mod:`bcast.proofs_checks.taylor`: delta_0 (eq. (17)) and omega_0 (C1) for eq. (18);
- :mod:`bcast.proofs_checks.claims`: one check per claim -> ``ClaimResult``;
- :mod:`bcast.proofs_checks.run`: ``check_proofs(task, gains, e, perturbation, ...)``;
- :mod:`bcast.cli.proofs`: ``bcast proofs``.
"""
