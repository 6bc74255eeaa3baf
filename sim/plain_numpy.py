"""The bench's baseline at swarm size: a plain numpy vectorisation over runs of the pairwise task.

Written the way a numpy user would write the paper's system for one task, sharing no code with
:mod:`bcast.sim.engine`, :mod:`bcast.sim.compiled`, :mod:`bcast.sim.reference` or the task's
templates (it imports nothing of bcast): the modified controller of eqs. (2)-(4), (7)-(8) with the
elementwise gamma, f = identity (eq. (5)), Bernoulli perturbations (eq. (9)) and Table 1's gain form
a(k) = a0/(k//2+1+av)^ap, c(k) = c0/(k//2+1)^cp, all runs advanced together as (runs, N, n) arrays,
on the cost

    J(x) = sum_i ||x_i - p_i||^2 + sum_{i<j} exp(-||x_i - x_j||^2)

evaluated over the index arrays of the pairs i < j (one gather per step, no N x N matrix: the
faster of the two ways a numpy user writes it, so the baseline does not flatter the engine).
Its random numbers are one ``numpy.random.Generator`` for all runs, not the engines' streams, so it is
compared with the engine by distribution (tests/test_plain_loop.py), not run by run.
"""
from __future__ import annotations

import numpy as np


def pairwise_cost(x, targets, first, second):
    """J of each state of ``x`` (runs, N, n): attraction to the targets plus the pairs' Gaussian repulsion."""
    attraction = ((x - targets) ** 2).sum(axis=(1, 2))
    gaps = x[:, first, :] - x[:, second, :]
    return attraction + np.exp(-(gaps ** 2).sum(axis=2)).sum(axis=1)


def pairwise_runs(x0, targets, gains, e, iters, runs, seed=0, bound=1e8):
    """``runs`` runs of ``iters`` steps at once; returns (final J (runs,), divergence step (runs,), -1: never).

    Every step k = 0..iters is simulated (as the engines do when timed); a diverged run is frozen.
    """
    rng = np.random.default_rng(seed)
    a0, av, ap, c0, cp = (float(gains[key]) for key in ("a0", "av", "ap", "c0", "cp"))
    x0 = np.asarray(x0, dtype=float)
    p = np.asarray(targets, dtype=float)
    N, n = x0.shape
    first, second = np.triu_indices(N, 1)
    x = np.repeat(x0[None], runs, axis=0)
    beta = np.ones_like(x)  # xi1 of eq. (3)
    shift = np.zeros_like(x)  # xi2: c(k) beta
    y_even = np.zeros(runs)  # xi3: y at the last even step
    diverged = np.full(runs, -1)
    live = np.ones(runs, dtype=bool)
    J = np.zeros(runs)
    with np.errstate(all="ignore"):
        for k in range(iters + 1):
            J = np.where(live, pairwise_cost(x, p, first, second), J)
            bad = live & ~(np.isfinite(J) & (np.abs(x).max(axis=(1, 2)) <= bound))
            diverged[bad] = k
            live &= ~bad
            if k == iters or not live.any():
                break
            half = k // 2
            c = c0 / (half + 1) ** cp
            if k % 2 == 0:  # eq. (7), k even: u = c(k) beta(k)
                beta = np.where(rng.random(x.shape) < 0.5, -1.0, 1.0)
                shift = c * beta
                y_even = J
                step = shift
            else:  # eqs. (7)-(8), k odd: u = -c(k) beta - gamma(a(k) (Delta J / c(k)) / beta)
                a = a0 / (half + 1 + av) ** ap
                d = a * ((J - y_even) / c)[:, None, None] / beta
                step = -shift - np.clip(d, -e, e)
            x = np.where(live[:, None, None], x + step, x)  # eq. (1)
    return J, diverged
