"""``bcast bench`` (o): simulating a structured task at swarm size against a plain numpy baseline.

The task is issue 26's pairwise task written with sums, J = sum(i, norm2(x_i - p_i)) +
sum(i<j, exp(-norm2(x_i - x_j))), N = 100 robots in the plane (4,950 pairs), targets 6 apart on a
circle, started at the expression's default x0 (the origin); 20 runs x 1,000 steps of the modified
controller with the expression's default gains and e.  Timed in one run, medians of ``repeats``:

- the engine (numba where it runs) in this process, after a warm-up call that loads its kernel;
- the baseline, :mod:`bcast.sim.plain_numpy` (a numpy vectorisation over runs of the same
  controller on the same J, written apart from the engine): the ratio baseline / engine is judged
  (target > 1: the engine is faster);
- the whole ``bcast simulate --task-expr ... --targets ...`` process, warm (numba's cache holds the
  kernel and the generated cost) and cold (an empty ``NUMBA_CACHE_DIR``: the first run compiles).
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

PAIRWISE = "sum(i, norm2(x_i - p_i)) + sum(i<j, exp(-norm2(x_i - x_j)))"
#: The judged target: the baseline's time over the engine's (the engine is faster above 1).
TARGET_KEY = "structured_simulate_ratio"
TARGET = 1.0


def positions_text(points) -> str:
    """``--targets`` text of an (N, n) array."""
    return ";".join(",".join(repr(float(v)) for v in row) for row in points)


def _median(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def structured_simulate_bench(*, quick: bool = False, repeats: int = 3) -> dict:
    """The measurements of (o) (see the module docstring); ``quick``: N = 30, 5 runs x 200 steps."""
    from bcast.sim import engine, plain_numpy
    from bcast.theory.tasks import task_from_expression
    from bcast.theory.tasks.base import circle_targets
    from bcast.theory.tasks.expression import EXPRESSION_E, EXPRESSION_GAINS

    N, runs, iters = (30, 5, 200) if quick else (100, 20, 1000)
    targets = circle_targets(N)
    task = task_from_expression(PAIRWISE, N=N, n=2, targets=targets)
    backend = "numba" if engine.compiled_backend_missing() is None else "numpy"
    keywords = dict(controller="modified", runs=runs, iters=iters, seed=0, record_cost=False, record_ahat=False,
                    backend=backend)
    engine.simulate(task, **{**keywords, "runs": 1, "iters": 2})  # load (or compile) the kernel outside the timing
    t_engine = _median(lambda: engine.simulate(task, **keywords), repeats)
    x0 = np.zeros((N, 2))
    t_baseline = _median(lambda: plain_numpy.pairwise_runs(x0, targets, EXPRESSION_GAINS, EXPRESSION_E, iters, runs),
                         repeats)
    command = [sys.executable, "-m", "bcast.cli", "simulate", "--task-expr", PAIRWISE, "--targets",
               positions_text(targets), "--runs", str(runs), "--iters", str(iters), "--json", "--quiet"]
    subprocess.run(command, check=True, capture_output=True)  # the warm figure's cache holds the kernel
    warm = _median(lambda: subprocess.run(command, check=True, capture_output=True), repeats)
    cold_times = []
    for _ in range(1 if quick else repeats):
        with tempfile.TemporaryDirectory(prefix="bcast-cold-numba-") as cache:
            env = {**os.environ, "NUMBA_CACHE_DIR": cache}
            t0 = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True, env=env)
            cold_times.append(time.perf_counter() - t0)
    cold = statistics.median(cold_times)
    return {"N": N, "pairs": N * (N - 1) // 2, "runs": runs, "iters": iters, "backend": backend,
            "engine_seconds": t_engine, "baseline_seconds": t_baseline, "ratio": t_baseline / t_engine,
            "process_warm_seconds": warm, "process_cold_seconds": cold, "cold_over_warm": cold / warm}


def structured_simulate_rows(results: dict, mark, target_text) -> list:
    """The table rows of (o): (label, measurement, target, mark)."""
    m = results["structured_simulate"]
    size = f"N={m['N']}, {m['pairs']} pairs, {m['runs']} runs x {m['iters']} steps"
    return [
        ("(o) simulate, pairwise task with sums", f"{m['ratio']:.2f}x the plain numpy baseline ({m['engine_seconds']:.2f} s "
         f"vs {m['baseline_seconds']:.2f} s; {m['backend']} engine, {size})", target_text(TARGET_KEY),
         mark(results["verdicts"][TARGET_KEY])),
        ("    whole bcast simulate process", f"{m['process_warm_seconds']:.2f} s warm, {m['process_cold_seconds']:.2f} s "
         f"with a cold numba cache ({m['cold_over_warm']:.1f}x)", "", ""),
    ]
