"""The oracle: a literal, slow transcription of the paper's system.

One run at a time, one step at a time, one robot at a time.  Each robot i
holds its memory xi_i explicitly as a vector of length 2n+1,
``[xi_i1 (n), xi_i2 (n), xi_i3]`` (eq. (3)).  Arithmetic is on numpy float64
scalars so that overflow and division by zero give inf/NaN (as data) instead
of Python exceptions.  Nothing here is shared with :mod:`bcast.sim.controllers`;
only the configuration checks and the random streams are shared with
:mod:`bcast.sim.engine` (:mod:`bcast.sim.config`), so that both see the same draws,
and the assembly of the result from the runs' arrays
(:meth:`bcast.sim.result.SimulationResult.from_runs`, the success count among it):

- at even k the step's block beta(k) (N, n) is drawn once,
  ``perturbation.sample(rng, (N, n))`` (the unit of the stream contract,
  :mod:`bcast.theory.perturbations`: a fixed number of 64-bit words per step),
  and robot i, in turn, takes its row beta_i(k);
- the measurement noise (``feedback="noise"``) is one draw per step k < K.

``simulate`` takes exactly the keywords of :func:`bcast.sim.engine.simulate` and
returns the same :class:`SimulationResult`.
"""
from __future__ import annotations

import math

import numpy as np

from bcast.errors import InputError
from bcast.sim.config import simulator
from bcast.sim.result import SimulationResult


def run_config(cfg) -> SimulationResult:
    """The literal simulation of a validated configuration (progress is never shown)."""
    if cfg.backend != "auto":
        raise InputError(f"the reference simulator has no backends; drop backend={cfg.backend!r}")
    task = cfg.task
    N, n, R, K = task.N, task.n, cfg.runs, cfg.iters
    steps = cfg.position_steps
    cost = np.full((R, K + 1), np.nan) if cfg.record_cost else None
    ahat = np.full((R, K // 2), np.nan) if cfg.record_ahat else None
    positions = None if steps is None else np.full((R, steps.size, N, n), np.nan)
    final_positions = np.empty((R, N, n))
    final_cost = np.empty(R)
    convergence_time = np.full(R, -1, dtype=np.int64)
    divergence_step = np.full(R, -1, dtype=np.int64)
    saturation_fraction = np.full(R, np.nan)
    with np.errstate(all="ignore"):
        for r in range(R):
            run = _one_run(cfg, r)
            if cost is not None:
                cost[r, : len(run["cost"])] = run["cost"]
            if ahat is not None:
                ahat[r, : len(run["ahat"])] = run["ahat"]
            if positions is not None:
                for s, k in enumerate(steps):
                    if k in run["positions"]:
                        positions[r, s] = run["positions"][k]
            final_positions[r] = run["x"]
            final_cost[r] = run["cost"][-1]
            convergence_time[r] = run["convergence_time"]
            divergence_step[r] = run["divergence_step"]
            if run["odd_steps"]:
                saturation_fraction[r] = run["saturated_steps"] / run["odd_steps"]
    return SimulationResult.from_runs(
        cfg, cfg.to_dict("reference"), cost=cost, positions=positions, position_steps=steps,
        final_positions=final_positions, final_cost=final_cost, convergence_time=convergence_time,
        divergence_step=divergence_step, saturation_fraction=saturation_fraction, ahat=ahat,
    )


def _f(cfg, J, z):
    """The global controller's f, eq. (5)."""
    name = cfg.feedback.name
    if name == "identity":
        return J
    if name == "log":
        return np.log(J)
    if name == "quantize":
        q = np.float64(cfg.feedback.q)
        return q * np.round(J / q)
    return J + np.float64(cfg.feedback.sigma) * z  # noise


def _one_run(cfg, r):
    task = cfg.task
    N, n, K = task.N, task.n, cfg.iters
    f64 = np.float64
    beta_rng, noise_rng = cfg.streams(r)
    position_steps = set() if cfg.position_steps is None else {int(s) for s in cfg.position_steps}
    # Robot states x_i(k) and memories xi_i(k) (length 2n+1: xi_i1, xi_i2, xi_i3).
    x = [np.array(task.x0[i], dtype=float) for i in range(N)]
    xi = [np.concatenate([np.ones(n), np.zeros(n), np.zeros(1)]) for _ in range(N)]
    out = {"cost": [], "ahat": [], "positions": {}, "convergence_time": -1, "divergence_step": -1,
           "odd_steps": 0, "saturated_steps": 0}
    for k in range(K + 1):
        X = np.array(x)
        # J(x(k)), evaluated as a batch of one: a compiled user cost on a single state
        # works on numpy scalars, whose x**2 (pow) can differ by an ulp from the
        # array path (x*x) the engine uses; the cost itself is tested in theory/.
        J = f64(np.asarray(task.cost(X[None]), dtype=float).reshape(()))
        out["cost"].append(J)
        if k in position_steps:
            out["positions"][k] = X.copy()
        # Divergence: non-finite state or J, or a coordinate beyond the bound.
        if not math.isfinite(J) or not all(
            math.isfinite(X[i, j]) and abs(X[i, j]) <= cfg.bound for i in range(N) for j in range(n)
        ):
            out["divergence_step"] = k
            break
        if cfg.threshold is not None and out["convergence_time"] < 0 and J <= cfg.threshold:
            out["convergence_time"] = k
        if k == K:
            break
        z = None
        if cfg.feedback.needs_noise:
            z = f64(cfg.noise_sampler.sample(noise_rng, (1,))[0])
        y = _f(cfg, J, z)  # eq. (5): y(k) = f(J(x(k)))
        a_k = f64(float(np.asarray(cfg.gains.a(k))))
        c_k = cfg.c_bar if cfg.controller == "cdrm" else float(np.asarray(cfg.gains.c(k)))
        c_k = f64(c_k)  # CDRM (reading): c(k) replaced by c_bar
        limited = False
        if k % 2 == 0:
            beta_step = cfg.perturbation.sample(beta_rng, (N, n))  # C5: beta(k), one block per step
        for i in range(N):
            if k % 2 == 0:
                beta_i = beta_step[i]  # robot i's row of the step's draw
                u_i = np.array([c_k * f64(beta_i[j]) for j in range(n)])  # eq. (4)/(7), k even
                xi[i] = np.concatenate([beta_i, u_i, [y]])  # eq. (3), k even: [beta; c beta; y]
            else:
                xi_i1, xi_i2, xi_i3 = xi[i][:n], xi[i][n:2 * n], xi[i][2 * n]
                delta_J = y - xi_i3  # Delta J = y(k) - xi_i3(k)
                d = [a_k * ((delta_J / c_k) * (f64(1.0) / xi_i1[j])) for j in range(n)]  # eq. (8)
                if cfg.controller == "modified" and cfg.limit == "elementwise":
                    # gamma, eq. (7): sign(d) min(|d|, e), elementwise (reading).
                    g = [np.sign(d_j) * min(abs(d_j), f64(cfg.e)) if not math.isnan(d_j) else d_j for d_j in d]
                    limited |= any(abs(d_j) > cfg.e for d_j in d)
                elif cfg.controller == "modified":
                    # Beyond the paper: project d_i onto the Euclidean ball of radius e.
                    norm = np.sqrt(sum(d_j * d_j for d_j in d))
                    if norm > cfg.e:
                        g = [d_j * (f64(cfg.e) / norm) for d_j in d]
                        limited = True
                    else:
                        g = d
                else:
                    g = d  # standard eq. (4) (and CDRM, reading)
                u_i = np.array([-xi_i2[j] - g[j] for j in range(n)])  # eq. (4)/(7), k odd
                # eq. (3), k odd: memory held (reading).
            x[i] = x[i] + u_i  # eq. (1)
        if k % 2 == 1:
            out["odd_steps"] += 1
            out["saturated_steps"] += int(limited)
            delta_J = y - xi[0][2 * n]
            if cfg.controller == "modified":
                # eq. (13): ahat = e c / |Delta J| if |Delta J| > c e / a, else a.
                e = f64(cfg.e)
                out["ahat"].append(e * c_k / abs(delta_J) if abs(delta_J) > c_k * e / a_k else a_k)
            else:
                out["ahat"].append(a_k)
    out["x"] = np.array(x)  # x(K), or x(k_div): J at k_div is kept, later steps stay NaN
    return out


simulate = simulator(
    run_config,
    "Same keywords and result as :func:`bcast.sim.engine.simulate`, computed literally, "
    "one run, step and robot at a time (the oracle).",
)
