"""Theorem 1's C2: ||x(k)|| < inf for all k -- a property of the closed loop, not of J.

A finite simulation proves neither sup_k ||x(k)|| < oo nor its failure: a run that
crosses the simulator's divergence bound has left a ball, not reached infinity
(a run started at 2e8 with bound 1e8 "diverges" at step 0).  So simulation
evidence always gives ``unknown``, stated plainly ("left |x| <= 1e+08 by step 4
in 20 of 20 runs"); ``fails`` would need a proof of unboundedness, which no
method here provides.  The evidence is a plain
dict whose keys :func:`check_c2` documents; :func:`bcast.evidence.c2_evidence_from_simulation`
builds it from a simulation (the layer above theory and sim).
"""
from __future__ import annotations

import numpy as np

from bcast.errors import InputError
from bcast.theory.conditions.common import fmt
from bcast.theory.conditions.spec import Condition
from bcast.theory.verdicts import Verdict

__all__ = ["check_c2", "CONDITION"]


def check_c2(c2_evidence=None) -> Verdict:
    """C2: ||x(k)|| < inf for all k -- a closed-loop property, never proven by J alone or by samples.

    Parameters
    ----------
    c2_evidence : dict or None
        Simulation evidence (built by :func:`bcast.evidence.c2_evidence_from_simulation`),
        the one place its keys are documented:

        - ``diverged`` (required): list of bool, one per run;
        - ``divergence_step`` (required with ``diverged``): list of int, the step
          each run diverged at, ``-1`` (:data:`bcast.jsonio.NEVER`) if it did not;
        - ``controller``: the simulated controller's name;
        - ``runs``, ``iters``, ``seed``: the simulation's size and seed;
        - ``bound``: the divergence bound on ``|x|`` the simulation used;
        - ``max_abs_state``: the largest finite ``|x_ij(k)|`` seen, or None;
        - ``max_abs_state_over``: what ``max_abs_state`` was taken over (all
          recorded steps, or final positions only).

    Returns
    -------
    Verdict
        Always ``unknown`` (samples cannot prove or refute C2 for all k), with the
        evidence in words and in ``data`` (the runs that left the bound, their
        steps, the evidence's summary keys).
    """
    if c2_evidence is None:
        return Verdict(
            "C2", "unknown", "not decidable from J",
            "C2 (||x(k)|| < inf for all k) is a property of the closed-loop trajectories, not of J alone; "
            "no simulation evidence given (bcast check --c2-controller ...)",
        )
    evidence = c2_evidence
    try:
        diverged = np.asarray(evidence["diverged"], dtype=bool).ravel()
        steps = np.asarray(evidence.get("divergence_step", [-1] * diverged.size), dtype=int).ravel()
    except (KeyError, TypeError, ValueError):
        raise InputError("C2 evidence needs 'diverged' (list of bool) and 'divergence_step'") from None
    runs = int(evidence.get("runs", diverged.size))
    iters = evidence.get("iters")
    controller = evidence.get("controller")
    method = f"simulation ({controller} controller, {runs} runs of {iters} steps)"
    data = {key: evidence.get(key) for key in ("controller", "runs", "iters", "seed", "max_abs_state",
                                               "max_abs_state_over", "bound")}
    if diverged.any():
        left = np.flatnonzero(diverged)
        left_steps = [int(steps[r]) for r in left if r < steps.size]
        bound = evidence.get("bound")
        bound_text = fmt(bound) if isinstance(bound, (int, float)) else "the divergence bound"
        data.update({"runs_left_bound": [int(r) for r in left], "steps_left_bound": left_steps})
        latest = max(left_steps, default=-1)
        detail = (f"left |x| <= {bound_text} by step {latest} in {left.size} of {runs} runs (first: run {int(left[0])} "
                  f"at step {left_steps[0] if left_steps else -1}); a finite simulation cannot show "
                  "sup_k ||x(k)|| = oo, so C2 is not refuted")
        return Verdict("C2", "unknown", method, detail, data=data)
    biggest = evidence.get("max_abs_state")
    over = evidence.get("max_abs_state_over")
    detail = (f"bounded in {runs} runs of {iters} steps (max |x| = "
              f"{fmt(biggest) if biggest is not None else 'n/a'}{', ' + over if over else ''}); "
              "samples cannot prove C2 for all k")
    return Verdict("C2", "unknown", method, detail, data=data)


CONDITION = Condition(
    name="C2",
    title="||x(k)|| < oo for all k",
    needs=("c2_evidence",),
    check=check_c2,
    paper="||x(k)|| < oo for all k in Z_{0+}.",
    reading="a property of the closed-loop trajectories, not of J: no check of J decides it, and a finite "
    "simulation (--c2-controller) is evidence, never a proof, so C2 is always unknown.",
    reading_name="c2-closed-loop",
    decidable=False,
)
