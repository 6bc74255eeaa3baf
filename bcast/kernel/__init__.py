"""The trusted kernel: a small checker that re-verifies every decided verdict of ``bcast check``.

The searchers (:mod:`bcast.theory.conditions`: sympy, scipy, numerics, heuristics) may do
anything and decide nothing.  A ``holds`` or ``fails`` of C1, C3, C4 or C5 stands only on a
certificate (:mod:`.core`) that this package re-checks from the user's own text, parsed by its
own whitelist parser (:mod:`.syntax`), with exact rationals and outward-rounded intervals
(python-flint's ``fmpq``, ``fmpq_mpoly`` and ``arb``; :mod:`.reals`, :mod:`.evaluate`,
:mod:`.algebra`, :mod:`.series`).  The rules are one module per condition (:mod:`.rules_c1` ...
:mod:`.rules_c5`); for smooth non-polynomial costs (issue 19): :mod:`.univariate` (bounds of a
function of one variable over a line or half-line, tails by envelopes), :mod:`.profiles` (C1 term
methods for a function of one affine or one PSD quadratic form), :mod:`.sequences` and
:mod:`.rules_growth` (growth along x_m = q + m v), :mod:`.rules_krawczyk` and :mod:`.rules_global`
(C3 by Krawczyk boxes, then the global sub-checks); for swarm-sized tasks (issue 26), J read per template
over its index sets (:mod:`.templates`) and the rules that work that way (:mod:`.rules_templates_c1`,
:mod:`.rules_templates_c3`, :mod:`.rules_templates_fails`).  Nothing here imports sympy, numpy or any other part of bcast but
:mod:`bcast.errors` (``tests/test_layers.py`` and ``tests/test_kernel.py`` check it).

- :func:`check_bundle` checks one condition's certificate and returns its conclusions;
- :func:`verify` checks every certificate of a ``bcast check --json`` report (``bcast verify``).
"""
from bcast.kernel import rules_c1, rules_c3, rules_c4, rules_c5, rules_claims, rules_claims_laws  # noqa: F401  (they register)
from bcast.kernel import profiles, rules_global, rules_growth, rules_krawczyk  # noqa: F401  (profiles, growth, C3 boxes)
from bcast.kernel import rules_templates_c1, rules_templates_c3, rules_templates_fails  # noqa: F401  (issue 26)
from bcast.kernel import rules_templates_separable  # noqa: F401  (C3 of sum_i F(x_i - p_i) from C3 of F)
from bcast.kernel import rules_c3_critical, rules_c3_each, rules_c3_kink  # noqa: F401  (issue 27's C3)
from bcast.kernel import rules_c3_line, rules_c3_profile, rules_c3_unique  # noqa: F401  (issue 27's C3)
from bcast.kernel import rules_c4_families, rules_separable, rules_symmetry  # noqa: F401  (C4 comparison, parts, continua)
from bcast.kernel.core import (CONDITIONS, KERNEL_VERSION, RULES, Conclusion, Rejected, Session, check_bundle, decided,
                               rational_text, statement)
from bcast.kernel.verify import Finding, verify

__all__ = ["CONDITIONS", "KERNEL_VERSION", "RULES", "Conclusion", "Rejected", "Session", "check_bundle", "decided",
           "statement", "rational_text", "verify", "Finding"]
