"""Broadcast controllers: each one a spec in :data:`CONTROLLERS` (optax-style pure functions inside).

A controller is ``Controller(init, step)`` over a :class:`LocalState` with a
leading batch axis ``runs`` (:mod:`bcast.sim.controllers.base`).  Each module of
this package defines one controller's :class:`ControllerSpec` -- its name, label,
keywords (default, validation, help) and constructor -- and the registry below
lists them; configuration checks, the CLI options, the summaries and the report
labels all read the specs.  A new controller is one module and one entry here.
"""
from __future__ import annotations

from bcast.registry import Registry
from bcast.sim.controllers import cdrm as _cdrm
from bcast.sim.controllers import modified as _modified
from bcast.sim.controllers import standard as _standard
from bcast.sim.controllers.base import (
    LIMITS,
    Controller,
    ControllerSpec,
    DefaultContext,
    Keyword,
    Limit,
    LocalState,
    effective_gain,
    gamma,
    identity,
    local_controller,
    make_limit,
    project_ball,
    saturate,
)
from bcast.sim.controllers.cdrm import READING as CDRM_READING
from bcast.sim.controllers.cdrm import cdrm
from bcast.sim.controllers.modified import modified
from bcast.sim.controllers.standard import standard

#: Every controller, in the order the CLI and the reports list them.
CONTROLLERS = Registry("controller", [_standard.SPEC, _modified.SPEC, _cdrm.SPEC])


def make_controller(controller: str, gains, **options) -> Controller:
    """The controller registered as ``controller``, built with its own keywords ``options``."""
    return CONTROLLERS[controller].build(gains, **options)


__all__ = [
    "CONTROLLERS", "CDRM_READING", "LIMITS", "Controller", "ControllerSpec", "DefaultContext", "Keyword",
    "Limit", "LocalState", "cdrm", "effective_gain", "gamma", "identity", "local_controller", "make_controller",
    "make_limit", "modified", "project_ball", "saturate", "standard",
]
