"""Where theory meets sim: simulation results turned into evidence for Theorem 1's conditions.

``bcast.theory`` imports nothing from ``bcast.sim`` (the checks must not depend
on the simulator they judge); this module sits in the layer above both, below
``bcast.paper_repro`` and ``bcast.cli``, which use it.  It reads a
``bcast.sim.result.SimulationResult`` by its attributes only, so it needs no
import of ``bcast.sim`` itself.
"""
from __future__ import annotations

import numpy as np

__all__ = ["c2_evidence_from_simulation"]


def c2_evidence_from_simulation(result) -> dict:
    """The C2 evidence dict (keys: :func:`bcast.theory.conditions.c2.check_c2`) of one simulation.

    Parameters
    ----------
    result : bcast.sim.result.SimulationResult
        Its ``config`` (controller, runs, iters, seed, bound), ``diverged``,
        ``divergence_step``, ``final_positions`` and, when recorded,
        ``positions`` are read.

    Returns
    -------
    dict
        ``max_abs_state`` is the largest finite ``|x_ij(k)|`` over every recorded
        step (or over the final positions only, when positions were not
        recorded; ``max_abs_state_over`` says which).
    """
    config = dict(result.config or {})
    diverged = [bool(v) for v in np.asarray(result.diverged).ravel()]
    steps = [int(v) for v in np.asarray(result.divergence_step).ravel()]
    evidence = {
        "controller": config.get("controller"),
        "runs": int(config.get("runs", len(diverged))),
        "iters": config.get("iters"),
        "seed": config.get("seed"),
        "diverged": diverged,
        "divergence_step": steps,
        "bound": config.get("bound"),
    }
    arrays = [np.asarray(result.final_positions, dtype=float)]
    if result.positions is not None:
        arrays.append(np.asarray(result.positions, dtype=float))
    finite = [np.abs(a[np.isfinite(a)]) for a in arrays]
    finite = [a for a in finite if a.size]
    evidence["max_abs_state"] = float(max(a.max() for a in finite)) if finite else None
    evidence["max_abs_state_over"] = "over all recorded steps" if result.positions is not None \
        else "over final positions only"
    return evidence
