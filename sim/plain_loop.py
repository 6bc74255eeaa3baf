"""The bench's baseline: a plain scalar Python loop of the paper's system.

Written the way a first port from MATLAB looks -- lists of lists, the standard
``random`` module, every equation spelled out, one run, one step and one robot
at a time -- and sharing no code with :mod:`bcast.sim.engine`,
:mod:`bcast.sim.compiled` or :mod:`bcast.sim.reference` (it imports nothing of
bcast).  It covers what ``bcast bench`` times: the consensus task of eq. (21)
(reading: J = sum_i ||x_i - p_i||^2), the modified controller of eqs. (7)-(8)
with the elementwise gamma, f = identity (eq. (5)), Bernoulli perturbations
(eq. (9)) and Table 1's gain form a(k) = a0/(k//2+1+av)^ap, c(k) = c0/(k//2+1)^cp.

Its random numbers are not the engines' streams (``random.Random``, seeded per
run), so it is compared with the reference by distribution, not run by run:
tests/test_plain_loop.py checks its convergence times against the engine's
(equal to the reference's, run for run, by tests/test_sim_engine.py) with a
two-sample Kolmogorov-Smirnov test, and that the test rejects a planted bug.
"""
from __future__ import annotations

import math
import random


def consensus_run(x0, targets, gains, e, iters, threshold, seed, bound=1e8, stop_at_convergence=False):
    """One run; returns (convergence time or -1, divergence step or -1, final J).

    ``x0``, ``targets``: lists of N lists of n floats; ``gains``: dict with a0, av,
    ap, c0, cp; ``e``: saturation level; ``threshold``: convergence level of J.
    Every step k = 0..iters is simulated (the bench's timing: the engines do not stop
    either), unless ``stop_at_convergence`` (the distribution test needs only the times).
    """
    rng = random.Random(seed)
    a0, av, ap, c0, cp = gains["a0"], gains["av"], gains["ap"], gains["c0"], gains["cp"]
    N = len(x0)
    n = len(x0[0])
    x = [[float(v) for v in row] for row in x0]
    p = [[float(v) for v in row] for row in targets]
    xi1 = [[1.0] * n for _ in range(N)]  # memory of robot i, eq. (3): beta_i
    xi2 = [[0.0] * n for _ in range(N)]  # c(k) beta_i
    xi3 = 0.0  # y at the last even step (the same for every robot)
    converged_at = -1
    J = 0.0
    for k in range(iters + 1):
        # J(x(k)), eq. (21)
        J = 0.0
        for i in range(N):
            for j in range(n):
                J = J + (x[i][j] - p[i][j]) ** 2
        # a run diverges when J or x is not finite or |x_ij| > bound (NaN fails the test)
        if not math.isfinite(J):
            return converged_at, k, J
        for i in range(N):
            for j in range(n):
                if not (abs(x[i][j]) <= bound and math.isfinite(x[i][j])):
                    return converged_at, k, J
        if converged_at < 0 and J <= threshold:
            converged_at = k
            if stop_at_convergence:
                break
        if k == iters:
            break
        y = J  # eq. (5), f = identity
        j2 = k // 2
        c = c0 / (j2 + 1) ** cp
        if k % 2 == 0:
            # eq. (7), k even: u_i = c(k) beta_i(k), beta_ij = +-1 with probability 1/2 (eq. (9))
            for i in range(N):
                for j in range(n):
                    if rng.random() < 0.5:
                        beta = -1.0
                    else:
                        beta = 1.0
                    u = c * beta
                    xi1[i][j] = beta
                    xi2[i][j] = u
                    x[i][j] = x[i][j] + u  # eq. (1)
            xi3 = y
        else:
            # eq. (7)-(8), k odd: d = a(k) (Delta J / c(k)) / beta, u = -c(k) beta - gamma(d)
            a = a0 / (j2 + 1 + av) ** ap
            dJ = y - xi3
            for i in range(N):
                for j in range(n):
                    d = a * (dJ / c) / xi1[i][j]
                    if d > e:
                        g = e
                    elif d < -e:
                        g = -e
                    else:
                        g = d
                    u = -xi2[i][j] - g
                    x[i][j] = x[i][j] + u  # eq. (1)
    return converged_at, -1, J


def consensus_runs(x0, targets, gains, e, iters, threshold, runs, seed=0, stop_at_convergence=False):
    """``runs`` independent runs (run r seeded with ``seed * 2**32 + r``): list of convergence times (-1: never)."""
    times = []
    for r in range(runs):
        converged_at, _, _ = consensus_run(x0, targets, gains, e, iters, threshold, seed * 2**32 + r,
                                           stop_at_convergence=stop_at_convergence)
        times.append(converged_at)
    return times
