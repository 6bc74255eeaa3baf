"""The claims of the proof of Theorem 1, one module each, in one registry (:data:`CLAIMS`).

Each module defines ``CLAIM = Claim(name, where, statement, check)``
(:class:`bcast.proofs_checks.claims.common.Claim`): the claim as printed and
``check(evidence) -> Verdict``, which reads the one
:class:`bcast.proofs_checks.evidence.ProofEvidence` and returns a
:class:`bcast.theory.verdicts.Verdict`:

- ``holds`` only with a proof: an exhaustive sympy case analysis
  (:mod:`bcast.proofs_checks.symbolic`), a closed form (C4's p-series rules,
  :func:`bcast.theory.conditions.check_c4`), a rigorous interval computation or a
  short argument from a definition, stated in ``detail``;
- ``fails`` with a concrete witness (the step k, the state x(2k), beta(2k),
  the numbers on both sides) or a proof of the negation.  Floats only search:
  a float violation is a *candidate*, reported as a witness only after the
  claim's two sides are evaluated again at the pair taken as exact inputs
  (:mod:`bcast.proofs_checks.certify`; exact Fractions, or outward-rounded
  intervals with disjoint enclosures), and the witness then carries that
  re-verification as ``witness["verification"]``; a derived ``fails`` (from
  C4's proofs) carries the derivation there;
- ``unknown`` otherwise, saying what was sampled (a float candidate that could
  not be verified is reported in ``data``, e.g. ``data["float_candidate"]``).
  A claim with a proof (the case analyses, the definition of gamma) stays
  ``holds`` when its float candidates turn out to be rounding artefacts.

Where the printed claim fails, ``corrected`` is the corrected statement's own
Verdict (``name + "_corrected"``, with ``statement``), checked on the same samples.
C4prime's parts and instability's modified-controller contrast are sub-Verdicts
in ``checks``.

A new claim is one module here plus one line in the list below.
"""
from __future__ import annotations

from bcast.proofs_checks.claims import (
    ahat_bounds,
    ahat_sum_diverges,
    c4prime,
    eq3a,
    eq13,
    eq14,
    eq15,
    eq16,
    eq18,
    eq19,
    eq20,
    instability,
    rescaling,
    saturation_bound,
)
from bcast.proofs_checks.claims.common import Claim
from bcast.registry import Registry

#: Every claim, in the order of the proof (the order of ``bcast proofs``' output).
CLAIMS = Registry("claim", [
    eq13.CLAIM,
    rescaling.CLAIM,
    eq14.CLAIM,
    eq15.CLAIM,
    eq16.CLAIM,
    ahat_bounds.CLAIM,
    eq18.CLAIM,
    eq19.CLAIM,
    eq20.CLAIM,
    c4prime.CLAIM,
    eq3a.CLAIM,
    saturation_bound.CLAIM,
    ahat_sum_diverges.CLAIM,
    instability.CLAIM,
])

#: The claim names, in order (``CLAIMS.names``).
CLAIM_NAMES = CLAIMS.names

__all__ = ["CLAIMS", "CLAIM_NAMES", "Claim"]
