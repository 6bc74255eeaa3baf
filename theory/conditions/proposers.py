"""The one place where the issue-19 proposers join the certifiers' registries.

- :data:`.certify_c1.TERM_PROPOSERS`: :func:`.propose_c1.propose_profile` (affine and quadratic
  profiles of one written term);
- :data:`.certify_c1.FAILURE_PROPOSERS`: :func:`.propose_growth.propose_growth` (a certified
  sequence along which a Hessian entry grows);
- :data:`.certify_c3.C3_PROPOSERS`, in this order: :func:`.propose_separable.propose_separable`
  (parts of J in disjoint variables, each decided with all the others), :func:`.propose_line.propose_line` (a J of one
  variable), :func:`.propose_form.propose_form` (J = g(Q)), :func:`.propose_symmetry.propose_flow`
  (invariance along a linear flow),
  :func:`.propose_c3.propose_c3` (Krawczyk boxes and the global sub-checks),
  :func:`.propose_unique.propose_unique` (the lower bound attained only in the box),
  :func:`.propose_each.propose_each` (every global minimiser nondegenerate),
  :func:`.propose_critical.propose_critical` (a polynomial's critical points, or a line where it
  falls), :func:`.propose_symmetry.propose_curve` (a curve of global minimisers),
  :func:`.propose_kink.propose_convex_c1` and :func:`.propose_kink.propose_kink_minimiser` (J not C^2);
  :data:`.certify_c3.PREPASS_PROPOSERS`: those of them that need no search (all but the
  Krawczyk and each-nondegenerate proposals), tried before the search; :data:`.certify_c3.C3_EXPLAINERS`: :func:`.explain_c3.explain` (an undecided
  C3 says which part was proven); :data:`.certify_c1.C1_EXPLAINERS`: :func:`.why.explain_c1` and
  :func:`.templates_c1.explain_templates` (the rule tree of a certified C1, per term or per template).

Imported once by :mod:`bcast.theory.conditions`; registering twice is a no-op.
"""
from __future__ import annotations

from bcast.theory.conditions.certify_c1 import C1_EXPLAINERS, FAILURE_PROPOSERS, TERM_PROPOSERS
from bcast.theory.conditions.certify_c3 import C3_EXPLAINERS, C3_PROPOSERS, PREPASS_PROPOSERS
from bcast.theory.conditions.propose_c1 import propose_profile
from bcast.theory.conditions.explain_c3 import explain
from bcast.theory.conditions.propose_c3 import propose_c3
from bcast.theory.conditions.propose_critical import propose_critical
from bcast.theory.conditions.propose_each import propose_each
from bcast.theory.conditions.propose_form import propose_form
from bcast.theory.conditions.propose_kink import propose_convex_c1, propose_kink_minimiser
from bcast.theory.conditions.propose_growth import propose_growth
from bcast.theory.conditions.templates_c1 import explain_templates
from bcast.theory.conditions.propose_line import propose_line
from bcast.theory.conditions.propose_separable import propose_separable
from bcast.theory.conditions.propose_symmetry import propose_curve, propose_flow
from bcast.theory.conditions.propose_unique import propose_unique
from bcast.theory.conditions.why import explain_c1

__all__ = ["register"]


def register() -> None:
    """Add the proposers to the registries (idempotent)."""
    exact = [propose_separable, propose_line, propose_form, propose_flow, propose_critical,
             propose_convex_c1]  # issue 27: these need no search
    c3 = exact[:4] + [propose_c3, propose_unique, propose_each, propose_critical, propose_curve, propose_convex_c1,
                      propose_kink_minimiser]
    for registry, proposer in ((TERM_PROPOSERS, propose_profile), (FAILURE_PROPOSERS, propose_growth),
                               *((C3_PROPOSERS, p) for p in c3), *((PREPASS_PROPOSERS, p) for p in exact),
                               (C3_EXPLAINERS, explain), (C1_EXPLAINERS, explain_c1),
                               (C1_EXPLAINERS, explain_templates)):
        if proposer not in registry:
            registry.append(proposer)


register()
