"""The modified controller of eqs. (3), (7)-(8): the deterministic step is limited at level e."""
from __future__ import annotations

from bcast.errors import InputError, require_positive
from bcast.sim.controllers.base import LIMITS, ControllerSpec, Keyword, local_controller, make_limit


def modified(gains, e, limit="elementwise"):
    """The modified controller, eqs. (3), (7)-(8): ``u = -xi2 - gamma(d)`` at odd k.

    ``limit="elementwise"`` is the paper's gamma (each element clipped to [-e, e]);
    ``"euclidean"`` projects each robot's d onto the ball of radius e (beyond the paper).
    """
    if e is None:
        raise InputError("the modified controller needs e (the saturation level), e.g. e=0.5")
    return local_controller(gains.a, gains.c, make_limit(limit, e))


def _limit(value):
    if value not in LIMITS:
        raise InputError(f"limit must be one of {', '.join(LIMITS.names)}, got {value!r}")
    return value


def _task_default_e(context):
    return context.task.family.default_e


SPEC = ControllerSpec(
    name="modified",
    label="Modified",
    help="the paper's modified controller, eqs. (7)-(8): the deterministic step is limited by gamma at level e",
    keywords=(
        Keyword("e", "saturation level e of gamma, eq. (7) (> 0)", lambda v: require_positive("e", v),
                _task_default_e, "the task's: the paper's 1 for consensus, Table 1's 0.5 for role assignment",
                cli_type=float, metavar="E", default_source=lambda context: "the task's"),
        Keyword("limit", "how the deterministic step is limited: " + "; ".join(
                    f"{spec.name} = {spec.help}" for spec in LIMITS.values()),
                _limit, lambda context: "elementwise", "elementwise (the paper's)", cli_type=str,
                choices=LIMITS.names),
    ),
    build=modified,
    limits_step=True,
)
