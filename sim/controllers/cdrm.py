"""CDRM, constant-distance random movement (the paper's ref. 12): an interpretation (docs/readings.md).

The paper does not define CDRM.  Reading: the random (even-k) movement has the
constant length c_bar (c(k) replaced by c_bar), and the deterministic (odd-k) step
is the standard eq. (4) with that c_bar; a(k) is unchanged.
"""
from __future__ import annotations

import numpy as np

from bcast.errors import require_positive
from bcast.sim.controllers.base import ControllerSpec, Keyword, identity, local_controller

READING = (
    "CDRM is an interpretation (docs/readings.md: cdrm): the random movement has constant "
    "length c_bar (c(k) replaced by c_bar), the deterministic step is the "
    "standard eq. (4) with that c_bar"
)


def constant_c(gains, options):
    """CDRM's perturbation gain: the constant c_bar at every k (reading)."""
    c_bar = require_positive("c_bar", options["c_bar"])
    return lambda k: c_bar


def cdrm(gains, c_bar):
    """CDRM (interpretation): ``c(k)`` replaced by the constant ``c_bar``, deterministic step of eq. (4)."""
    return local_controller(gains.a, constant_c(gains, {"c_bar": c_bar}), identity())


def _c_zero(context):
    # Reading: c_bar = c(0), which is c0 for the paired power law.
    return float(np.asarray(context.gains.c(0), dtype=float))


SPEC = ControllerSpec(
    name="cdrm",
    label="CDRM",
    help="constant-distance random movement (an interpretation, docs/readings.md: cdrm): random steps of constant "
    "length c_bar, standard deterministic step",
    keywords=(
        Keyword("c_bar", "CDRM's constant length of the random movement (> 0; an interpretation)",
                lambda v: require_positive("c_bar", v), _c_zero, "c(0), i.e. c0", cli_type=float, metavar="C"),
    ),
    build=cdrm,
    note=READING,
    c_schedule=constant_c,
)
