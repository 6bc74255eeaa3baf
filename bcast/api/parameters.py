"""What the facade's parameters are, for the command line to declare its options from: names, defaults, help.

Each parameter is declared, defaulted and validated once, in the layer that owns it:
the task families (default gains and e, the layout), the controller and feedback
specs (their keywords: default, validation, help), :data:`bcast.sim.config.DEFAULTS`
(the simulation), :data:`bcast.theory.perturbations.DEFAULT_PERTURBATION`, the
condition and claim registries, :mod:`bcast.sim.design` and :func:`bcast.sim.sweep.make_sweep`
(their defaults), :data:`bcast.api.C2_DEFAULTS`.  This module only reads them, so that
``bcast.cli`` never imports below the facade (``tests/test_layers.py``); nothing here
validates or defaults anything again.
"""
from __future__ import annotations

import inspect

__all__ = [
    "budget_defaults", "c2_defaults", "cdrm_reading", "claim_names", "component_keywords", "condition_groups",
    "conditions", "controllers", "default_perturbation", "design_defaults", "feedbacks", "figure_formats",
    "gains_help", "heatmap_metrics", "layout_help", "perturbation_names", "proof_defaults", "sequential_defaults", "simulation_defaults",
    "sweep_defaults", "task_names",
]


def task_names() -> tuple:
    """The registered task names (``bcast.theory.tasks.TASK_NAMES``)."""
    from bcast.theory.tasks import TASK_NAMES

    return TASK_NAMES


def gains_help() -> str:
    """The gains' form and each task family's default gains, as ``--gains`` text (read from the families)."""
    from bcast.theory.gains import gains_spec_string
    from bcast.theory.tasks import EXPRESSION_FAMILY, FAMILIES

    builtins = "; ".join(f"{family.name} {gains_spec_string(family.default_gains)}" for family in FAMILIES.values())
    user = gains_spec_string(EXPRESSION_FAMILY.default_gains)
    return ("paired power-law gains a(k) = a0/(k//2+1+av)**ap, c(k) = c0/(k//2+1)**cp (Table 1's form); keys left "
            "out keep the task's values, so --gains ap=0.9 changes only ap. "
            f"Default: the task's: {builtins}; --task-expr {user}")


def layout_help() -> str:
    """The default layout of x0 and the targets for a built-in task at any N, n (``default_layout``), in words."""
    return ("Table 1's positions at N=6, n=2; for other sizes bcast.theory.tasks.default_layout: n >= 2, robot i "
            "at angle pi*(i-1)/(N-1) on the upper half circle of radius 40 around (50, ..., 50) (numbered from the "
            "right, like Table 1) and target i at angle 2*pi*(i-1)/N + pi/2 on the circle of radius 20, the other "
            "coordinates 50; n = 1: robots evenly spaced from 90 down to 10, targets from 70 down to 30; one robot "
            "starts at (90, 50, ...) with its target at the centre")


def perturbation_names() -> tuple:
    from bcast.theory.perturbations import PERTURBATION_NAMES

    return PERTURBATION_NAMES


def default_perturbation() -> str:
    """The law of beta when none is given (eq. (9)'s Bernoulli)."""
    from bcast.theory.perturbations import DEFAULT_PERTURBATION

    return DEFAULT_PERTURBATION


def simulation_defaults() -> dict:
    """:data:`bcast.sim.config.DEFAULTS` (controller, feedback, perturbation, runs, iters, seed, bound, radius,
    backend), and ``backends``, the choices of ``backend``."""
    from bcast.sim.config import BACKENDS, DEFAULTS

    return {**DEFAULTS, "backends": BACKENDS}


def sequential_defaults() -> dict:
    """The sequential procedures' ``alpha``, ``max_runs``, ``batch`` (:data:`bcast.sim.sequential.DEFAULTS`),
    ``metrics`` (the registry of what a run contributes) and compare's own defaults and stream choices."""
    from bcast.api.compare import COMPARE_DEFAULTS
    from bcast.sim.compare import STREAMS
    from bcast.sim.sequential import DEFAULTS, METRICS

    return {**DEFAULTS, **COMPARE_DEFAULTS, "metrics": METRICS, "streams_choices": STREAMS}


def controllers():
    """The controller registry (``bcast.sim.controllers.CONTROLLERS``): names, help, keywords."""
    from bcast.sim.controllers import CONTROLLERS

    return CONTROLLERS


def feedbacks():
    """The registry of the global controller's f, eq. (5) (``bcast.sim.feedback.FEEDBACKS``)."""
    from bcast.sim.feedback import FEEDBACKS

    return FEEDBACKS


def component_keywords() -> dict:
    """``{keyword: (Keyword, [owners])}`` over every controller and feedback (each keyword declared once)."""
    from bcast.sim.config import component_keywords as keywords

    return keywords()


def cdrm_reading() -> str:
    from bcast.sim.controllers import CDRM_READING

    return CDRM_READING


def budget_defaults() -> tuple[float, float]:
    """(seconds per symbolic step, the whole condition's multiple of it) of the default budget."""
    from bcast.theory.budget import DEFAULT_BUDGET, DEFAULT_STEP_SECONDS

    return DEFAULT_STEP_SECONDS, DEFAULT_BUDGET.condition / DEFAULT_STEP_SECONDS


def budget_overhead() -> float:
    """Seconds a command may run past ``--budget SECONDS`` (start-up, output; measured, stated in --help)."""
    from bcast.theory.budget import COMMAND_OVERHEAD_SECONDS

    return COMMAND_OVERHEAD_SECONDS


def conditions():
    """The registry of Theorem 1's conditions (names, statements, readings)."""
    from bcast.theory.conditions import CONDITIONS

    return CONDITIONS


def condition_groups() -> dict:
    """The groups ``--require`` accepts for conditions (``all``, ``all-decidable``)."""
    from bcast.api.reports import ConditionReport

    return ConditionReport.groups()


def claim_names() -> tuple:
    from bcast.proofs_checks.claims import CLAIMS

    return CLAIMS.names


def proof_defaults() -> dict:
    from bcast.proofs_checks.run import PROOF_DEFAULTS

    return dict(PROOF_DEFAULTS)


def c2_defaults() -> dict:
    from bcast.api import C2_DEFAULTS

    return dict(C2_DEFAULTS)


def sweep_defaults() -> dict:
    """The defaults of :func:`bcast.sim.sweep.make_sweep`'s runs, iters and seed."""
    from bcast.sim.sweep import make_sweep

    parameters = inspect.signature(make_sweep).parameters
    return {name: parameters[name].default for name in ("runs", "iters", "seed")}


def heatmap_metrics() -> dict:
    from bcast.sim.sweep_figures import METRICS

    return dict(METRICS)


def design_defaults() -> dict:
    """The defaults of :func:`bcast.sim.design.design` (and its final-evaluation share)."""
    from bcast.sim import design

    parameters = inspect.signature(design.design).parameters
    out = {name: p.default for name, p in parameters.items() if p.default is not inspect.Parameter.empty}
    out["final_share"] = design.FINAL_SHARE
    return out


def figure_formats() -> tuple:
    from bcast.sim.outputs import FORMATS

    return FORMATS
