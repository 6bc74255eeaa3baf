"""Guesses about how the paper's code might have differed from its equations: never readings.

A *reading* resolves what the printed text leaves open (docs/readings.md).  A
*guess* contradicts the printed text: it is run only to ask whether a plausible
slip in an implementation would produce the paper's printed numbers, and it is
labelled as a guess wherever it appears.  None of them is a registered
controller (:data:`bcast.sim.controllers.CONTROLLERS`): a user never runs one
by accident, and the engines stay the equations' own.

The one guess here: **the perturbation is not undone**.  Eq. (4)'s odd branch
is ``u_i = -xi_i2 - a (Delta J / c) xi_i1^{-1}``, whose ``-xi_i2 = -c beta_i``
takes back the random movement of the even step, so x(2k+2) = x(2k) - d
(eq. (2A)).  Without that term, x(2k+2) = x(2k) + c(2k) beta(2k) - d: the
random movements accumulate as a random walk of step c(k).
:func:`without_undo` turns a controller into that variant (at odd k, ``u =
-limit(d)``); :func:`simulate` runs it.

:func:`simulate` is a small batched loop of its own (the engine runs only
registered controllers), following the engine's conventions exactly: the same
streams and draws (run r from ``SeedSequence(seed).spawn(runs)[r]``, so run r
shares its beta(k) with run r of Table 3: the runs are paired), the same gain
tables, the same order of operations, the same divergence rule and the same
first k with J <= threshold.  A test checks that with the undo kept it gives
the engine's standard and modified results bit for bit.
"""
from __future__ import annotations

import numpy as np

from bcast.sim.config import make_config
from bcast.sim.controllers import CONTROLLERS, Controller, make_limit
from bcast.sim.controllers.base import identity

#: Said wherever a result of a guess is shown.
GUESS_NOTE = ("a guess, not a reading: it contradicts eq. (4) (and eq. (7)), whose odd step -xi_i2 takes back "
              "the random movement c(k) beta(k); run only to ask whether such a slip in the paper's code would give "
              "its printed numbers")

#: Even steps of perturbations drawn per run at once (the stream contract makes any chunking equal).
DRAW_CHUNK = 256


class _Gains:
    """a(k), c(k) looked up in a config's precomputed tables, as the engine does."""

    def __init__(self, cfg):
        a, c = cfg.a_table.tolist(), cfg.c_table.tolist()
        self.a, self.c = a.__getitem__, c.__getitem__


def _limit_of(cfg):
    """The deterministic-step limit the configured controller applies (identity for the standard one)."""
    return identity() if cfg.limit is None else make_limit(cfg.limit, cfg.e)


def without_undo(controller: Controller, limit) -> Controller:
    """``controller`` with eq. (4)/(7)'s ``-xi_i2`` left out of the odd step: ``u = -limit(d)`` (a guess).

    ``limit`` is the controller's own deterministic-step limit (applied again to the
    recorded d, so the limited step is the controller's to the bit); even steps and the
    memory (eq. (3)) are unchanged.
    """

    def step(k, state, y, beta):
        u, new_state, info = controller.step(k, state, y, beta)
        if k % 2 == 1:
            limited, _ = limit.apply(info["d"])
            u = np.negative(limited)
        return u, new_state, info

    return Controller(controller.init, step)


def simulate(task, *, controller: str, gains, perturbation, runs: int, iters: int, seed: int, threshold: float,
             undo: bool = False, **options) -> dict:
    """Run ``controller`` (a registered name, with its keywords) without the undo (``undo=False``, the
    guess) or with it (``undo=True``: the registered controller itself, for the test against the engine).

    Returns ``{"convergence_time", "divergence_step", "final_positions", "final_cost"}`` (NEVER = -1),
    per run, computed as the engine computes them (module docstring).
    """
    cfg = make_config(task, controller=controller, gains=gains, perturbation=perturbation, runs=runs, iters=iters,
                      seed=seed, threshold=threshold, record_cost=False, record_ahat=False, **options)
    ctrl = CONTROLLERS[controller].build(_Gains(cfg), **cfg.options)
    if not undo:
        ctrl = without_undo(ctrl, _limit_of(cfg))
    N, n, R, K = task.N, task.n, cfg.runs, cfg.iters
    streams = [cfg.streams(r)[0] for r in range(R)]
    x = np.empty((R, N, n))
    x[:] = np.asarray(task.x0, dtype=float)
    state = ctrl.init(x)
    conv = np.full(R, -1, dtype=np.int64)
    div = np.full(R, -1, dtype=np.int64)
    final_x, final_J = np.empty((R, N, n)), np.empty(R)
    live = np.ones(R, dtype=bool)
    betas, start = None, 0
    waiting = True
    with np.errstate(all="ignore"):
        for k in range(K + 1):
            J = np.asarray(task.cost(x), dtype=float).reshape(R)
            # One global reduction per step; per run only when it trips (as the engine does).
            size = np.abs(x[live]).max() if live.any() else 0.0
            if size <= cfg.bound and np.isfinite(J[live]).all():
                bad = None
            else:
                per_run = np.abs(x).reshape(R, -1).max(axis=1)
                bad = live & (~(per_run <= cfg.bound) | ~np.isfinite(J))
            if waiting:
                hit = live & (conv < 0) & (J <= cfg.threshold)
                if bad is not None:
                    hit &= ~bad
                conv[hit] = k
                waiting = bool((live & (conv < 0)).any())
            if bad is not None and bad.any():  # a diverged run keeps its last state; it is no longer followed
                div[bad], final_x[bad], final_J[bad] = k, x[bad], J[bad]
                live &= ~bad
            if k == K or not live.any():
                break
            y = cfg.feedback.apply(J)
            if k % 2 == 0:
                j = k // 2
                if betas is None or j - start >= betas.shape[0]:
                    start, count = j, min(DRAW_CHUNK, (K + 1) // 2 - j)
                    betas = np.empty((count, R, N, n))
                    for r, rng in enumerate(streams):
                        betas[:, r] = cfg.perturbation.sample(rng, (count, N, n))
                u, state, _ = ctrl.step(k, state, y, betas[j - start])
            else:
                u, state, _ = ctrl.step(k, state, y, None)
            x += u  # eq. (1)
    final_x[live], final_J[live] = x[live], J[live]
    return {"convergence_time": conv, "divergence_step": div, "final_positions": final_x, "final_cost": final_J,
            "config": cfg.to_dict("guess: " + ("with" if undo else "without") + " the undo", backend="numpy")}


__all__ = ["GUESS_NOTE", "simulate", "without_undo"]
