"""Theorem 1's conditions C1-C5, each checked to a three-valued :class:`~bcast.theory.verdicts.Verdict`.

One module per condition, each ending with its ``CONDITION`` spec
(:class:`~bcast.theory.conditions.spec.Condition`: name, title, needs, check):

- :mod:`~bcast.theory.conditions.c1`: J is C^2 with bounded Hessian (on R^{nN} or a box);
- :mod:`~bcast.theory.conditions.c2`: ||x(k)|| < inf (closed loop; simulation evidence is reported, never decisive);
- :mod:`~bcast.theory.conditions.c3`: x* is an asymptotically stable equilibrium of z' = -nabla J(z);
- :mod:`~bcast.theory.conditions.c4`: the gain schedules a(k), c(k);
- :mod:`~bcast.theory.conditions.c5`: the perturbation law of beta.

Shared helpers: :mod:`.boxes` (C1's domain), :mod:`.common` (seed, formatting,
exact simplification), :mod:`.singular` (the singular-set search),
:mod:`.sympy_guard` (time limit for sympy calls); the exact machinery:
:mod:`.exact` (signs, comparisons, LDL^T definiteness), :mod:`.critical` (real
critical sets), :mod:`.forms` and :mod:`.coercive` (Lyapunov's direct method),
:mod:`.onesided` (kinks), :mod:`.c1_witness` (certified C1 counterexamples),
:mod:`.hessian_terms` (Hessian bounds on R^{nN}), :mod:`.periodic` (periodic
families), :mod:`.sums` (sum-structured tasks at swarm size), :mod:`.series`
(C4's asymptotic comparisons); :mod:`.c3_search` is C3's numerical search.

:data:`CONDITIONS` is the one list of the conditions: a new condition is one
module plus one entry there.  :func:`check_all` runs them in order, passing
each check only the inputs its spec ``needs``.

Verdicts (CONTRIBUTING.md): ``holds`` only with a proof (exact symbolic fact,
rigorous interval bound, exhaustive argument); ``fails`` only with a witness
re-verified exactly (sympy, rationals) or rigorously (outward-rounded
intervals) -- floating point may search for a witness, never decide; samples
alone give ``unknown``, saying what was seen.
"""
from __future__ import annotations

from bcast.registry import Registry
from bcast.theory.conditions import c1, c2, c3, c4, c5
from bcast.theory.conditions import proposers  # noqa: F401  (fills the certifiers' proposer registries)
from bcast.theory.conditions.boxes import normalise_box
from bcast.theory.conditions.c1 import check_c1
from bcast.theory.conditions.c2 import check_c2
from bcast.theory.conditions.c3 import check_c3
from bcast.theory.conditions.c4 import check_c4
from bcast.theory.conditions.c5 import check_c5
from bcast.theory.conditions.spec import INPUTS, Condition
from bcast.theory.conditions.sums import require_checkable
from bcast.theory.verdicts import Verdict

__all__ = [
    "CONDITIONS",
    "Condition",
    "INPUTS",
    "check_all",
    "check_c1",
    "check_c2",
    "check_c3",
    "check_c4",
    "check_c5",
    "normalise_box",
    "require_checkable",
]

#: Theorem 1's conditions, in the paper's order.
CONDITIONS: Registry[Condition] = Registry("condition", [c1.CONDITION, c2.CONDITION, c3.CONDITION,
                                                         c4.CONDITION, c5.CONDITION])


def check_all(task, gains, perturbation, *, box=None, c2_evidence=None) -> dict[str, Verdict]:
    """``{name: Verdict}`` for every condition of :data:`CONDITIONS`, in order.

    Each check gets only the inputs its spec ``needs`` (see
    :data:`~bcast.theory.conditions.spec.INPUTS`); ``box`` is C1's domain
    (None: R^{nN}), ``c2_evidence`` the C2 simulation evidence (None: C2 is
    unknown).
    """
    inputs = {"task": task, "box": box, "gains": gains, "perturbation": perturbation, "c2_evidence": c2_evidence}
    from bcast.theory.budget import command_budget, remaining, use_budget

    if remaining() is None:
        return {name: condition.run(inputs) for name, condition in CONDITIONS.items()}
    # Under a command budget (--budget): the conditions that do not read J first (they are quick), then each
    # of the others gets a fair share of what is left (the first one's unused time goes to the next).
    order = sorted(CONDITIONS.items(), key=lambda item: "task" in item[1].needs)
    heavy = sum("task" in condition.needs for _, condition in order)
    results = {}
    for name, condition in order:
        share = max(remaining(), 0.0) / max(heavy, 1) if "task" in condition.needs else None
        heavy -= "task" in condition.needs
        with use_budget(command_budget(max(share, 1e-3))) if share is not None else _nothing():
            results[name] = condition.run(inputs)
    return {name: results[name] for name in CONDITIONS}


def _nothing():
    import contextlib

    return contextlib.nullcontext()
