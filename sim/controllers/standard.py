"""The standard broadcast controller, eqs. (3)-(4): the deterministic step is not limited."""
from __future__ import annotations

from bcast.sim.controllers.base import ControllerSpec, identity, local_controller


def standard(gains):
    """The standard broadcast controller, eqs. (3)-(4): ``u = -xi2 - d`` at odd k, d of eq. (8)."""
    return local_controller(gains.a, gains.c, identity())


SPEC = ControllerSpec(
    name="standard",
    label="Standard",
    help="the standard controller of eqs. (3)-(4): the deterministic step d of eq. (8) is not limited",
    keywords=(),
    build=standard,
)
