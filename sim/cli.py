"""``bcast simulate`` and ``bcast bench``.

``simulate`` runs the batched engine (:mod:`sim.engine`) and prints a readable
summary, or with ``--json`` one JSON object (full configuration, per-run
convergence times / divergence, stats).  ``--out DIR`` writes
``histories.npz``, ``cost.png`` (J(x(k)) on a log scale) and ``paths.png``
(robot paths and targets of run 0); each file is written atomically.
"""
from __future__ import annotations

import json
import os
import sys
import tempfile

import numpy as np

from bcast.errors import InputError
from bcast.options import (
    add_gain_options,
    add_perturbation_option,
    add_task_options,
    gains_from_args,
    nonnegative_int,
    perturbation_from_args,
    positive_int,
    task_from_args,
)
from sim.config import DEFAULT_BOUND, DEFAULT_RADIUS, EQ13_NOTE
from sim.controllers import CDRM_READING, CONTROLLER_NAMES, FEEDBACK_NAMES, LIMIT_NAMES

#: Bytes of positions recorded for the --out path plot (steps subsampled to fit).
PLOT_POSITION_BYTES = 128 * 2**20


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="simulate the broadcast control system (eqs. (1)-(8)), many runs at once",
        description="Simulate the standard (eq. (4)), modified (eqs. (7)-(8)) or CDRM "
        "controller. " + CDRM_READING + ". Axis order of every array: (runs, steps, robots, dims).",
    )
    add_task_options(p)
    add_gain_options(p)
    p.add_argument("--controller", choices=CONTROLLER_NAMES, default="modified",
                   help="standard = eq. (4); modified = eqs. (7)-(8), needs --e; "
                   "cdrm = constant-distance random movement (an interpretation, READING.md)")
    p.add_argument("--e", type=float, default=None, help="saturation level e of gamma, eq. (7) (> 0)")
    p.add_argument("--c-bar", dest="c_bar", type=float, default=None,
                   help="CDRM constant random-movement length (interpretation; default c(0) = c0)")
    p.add_argument("--limit", choices=LIMIT_NAMES, default="elementwise",
                   help="elementwise = the paper's gamma; euclidean = project each robot's d onto "
                   "the ball of radius e (beyond the paper)")
    p.add_argument("--feedback", choices=FEEDBACK_NAMES, default="identity",
                   help="global controller f of eq. (5): identity, log, quantize (--q), noise (--sigma)")
    p.add_argument("--q", type=float, default=None, help="quantisation step for --feedback quantize")
    p.add_argument("--sigma", type=float, default=None, help="measurement-noise std for --feedback noise")
    add_perturbation_option(p)
    p.add_argument("--runs", type=positive_int, default=1, help="independent runs (default 1)")
    p.add_argument("--iters", type=nonnegative_int, default=2000, help="steps K (default 2000)")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="seed of SeedSequence(seed).spawn(runs)")
    p.add_argument("--threshold", type=float, default=None,
                   help="convergence time = first k with J(x(k)) <= threshold (Table 3 uses 5)")
    p.add_argument("--radius", type=float, default=None,
                   help=f"role-assignment success radius (default {DEFAULT_RADIUS})")
    p.add_argument("--bound", type=float, default=DEFAULT_BOUND,
                   help=f"a run diverges when max|x| exceeds this (default {DEFAULT_BOUND:g})")
    p.add_argument("--json", action="store_true", help="print one JSON summary object")
    p.add_argument("--out", metavar="DIR", help="write histories.npz, cost.png, paths.png into DIR")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)

    b = subparsers.add_parser(
        "bench",
        help="measure engine speed and memory as ratios/medians within one run",
        description="Batch throughput vs a per-run loop, role assignment, a 10,000-robot swarm, "
        "and peak memory for 10,000 runs.",
    )
    b.add_argument("--quick", action="store_true", help="small sizes (seconds, not minutes)")
    b.add_argument("--repeats", type=positive_int, default=3, help="repeats per timing (median)")
    b.add_argument("--json", action="store_true", help="print the results as JSON")
    b.set_defaults(func=run_bench)


def _default_gains(args) -> str:
    from theory.gains import CONSENSUS_GAINS, TABLE1_GAINS, gains_spec_string

    return gains_spec_string(CONSENSUS_GAINS if getattr(args, "task", None) == "consensus" else TABLE1_GAINS)


def run(args) -> int:
    from sim.engine import simulate

    for name in ("e", "c_bar", "q", "sigma", "threshold", "radius", "bound"):
        value = getattr(args, name)
        if value is not None and np.isnan(value):
            raise InputError(f"--{name.replace('_', '-')} must be a number, got nan")
    task = task_from_args(args)
    gains = gains_from_args(args, default=_default_gains(args))
    perturbation = perturbation_from_args(args)
    record = False
    if args.out:
        steps = _plot_steps(args.runs, args.iters, task.N, task.n)
        record = list(steps)
    result = simulate(
        task, controller=args.controller, gains=gains, e=args.e, c_bar=args.c_bar, limit=args.limit,
        feedback=args.feedback, q=args.q, sigma=args.sigma, perturbation=perturbation, runs=args.runs,
        iters=args.iters, seed=args.seed, threshold=args.threshold, radius=args.radius, bound=args.bound,
        record_positions=record, progress=not (args.json or args.quiet),
    )
    if args.out:
        write_outputs(result, task, args.out)
    if args.json:
        print(result.to_json())
    else:
        print(summary_text(result))
    return 0


def _plot_steps(runs, iters, N, n):
    per_step = 8 * runs * N * n
    count = int(max(2, min(iters + 1, PLOT_POSITION_BYTES // max(1, per_step))))
    return np.unique(np.linspace(0, iters, count).round().astype(int))


def summary_text(result) -> str:
    cfg = result.config
    st = result.stats()
    lines = [
        f"task {cfg['task']['name']} (N={cfg['task']['N']}, n={cfg['task']['n']}), controller "
        f"{cfg['controller']}" + (f", e={cfg['e']}" if cfg["controller"] == "modified" else "")
        + (f", limit={cfg['limit']}" if cfg["controller"] == "modified" else "")
        + (f", c_bar={cfg['c_bar']}" if cfg["controller"] == "cdrm" else ""),
        f"runs {cfg['runs']}, iters {cfg['iters']}, seed {cfg['seed']}, perturbation "
        f"{cfg['perturbation']['name']}, feedback {cfg['feedback']['name']}",
        f"diverged: {st['diverged']} of {st['runs']}"
        + (
            f" (first at k={int(result.divergence_step[result.diverged].min())})"
            if st["diverged"]
            else ""
        ),
    ]
    if st["converged"] is None:
        lines.append("convergence: no --threshold given")
    else:
        lines.append(f"converged (J <= {cfg['threshold']}): {st['converged']} of {st['runs']}")
        if st["converged"]:
            lines.append(
                f"convergence time: min {st['min']:.0f}, median {st['median']:.0f}, mean {st['mean']:.1f}, "
                f"std {st['std']:.1f}, max {st['max']:.0f}"
            )
    if result.success is not None:
        lines.append(f"success (each target has exactly one robot within {cfg['radius']}): "
                     f"{st['success']} of {st['runs']}")
    sat = result.saturation_fraction[np.isfinite(result.saturation_fraction)]
    if sat.size:
        lines.append(f"saturation active on {100 * sat.mean():.1f}% of deterministic steps (mean over runs)")
    finite = result.final_cost[np.isfinite(result.final_cost)]
    if finite.size:
        lines.append(f"final J: median {np.median(finite):.6g} (over {finite.size} runs with finite J)")
    if cfg["controller"] == "cdrm":
        lines.append("note: " + CDRM_READING)
    return "\n".join(lines)


def _atomic_write(path, write):
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=".tmp-", suffix=os.path.basename(path))
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_outputs(result, task, out_dir) -> None:
    """histories.npz, cost.png and paths.png in ``out_dir``, each written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create --out directory {out_dir!r}: {exc.strerror}") from None
    arrays = {
        "final_positions": result.final_positions,
        "final_cost": result.final_cost,
        "diverged": result.diverged,
        "divergence_step": result.divergence_step,
        "saturation_fraction": result.saturation_fraction,
        "config_json": np.array(json.dumps(result.config)),
    }
    for name in ("cost", "ahat", "positions", "position_steps", "convergence_time", "success"):
        value = getattr(result, name)
        if value is not None:
            arrays[name] = value
    _atomic_write(os.path.join(out_dir, "histories.npz"), lambda h: np.savez_compressed(h, **arrays))

    if result.cost is not None:
        fig, ax = plt.subplots(figsize=(7, 4))
        shown = min(result.cost.shape[0], 50)
        k = np.arange(result.cost.shape[1])
        with np.errstate(all="ignore"):
            for r in range(shown):
                ax.plot(k, np.where(result.cost[r] > 0, result.cost[r], np.nan), lw=0.8)
        ax.set_yscale("log")
        ax.set_xlabel("k")
        ax.set_ylabel("J(x(k))")
        ax.set_title(f"{result.config['controller']} controller, {shown} of {result.cost.shape[0]} runs")
        if result.config.get("threshold") is not None:
            ax.axhline(result.config["threshold"], color="k", ls="--", lw=0.8)
        fig.tight_layout()
        _atomic_write(os.path.join(out_dir, "cost.png"), lambda h: fig.savefig(h, format="png", dpi=120))
        plt.close(fig)

    if result.positions is not None:
        fig, ax = plt.subplots(figsize=(5.5, 5))
        pos = result.positions[0]  # run 0: (steps, robots, dims)
        dims = (0, 1) if task.n >= 2 else (0, 0)
        N = pos.shape[1]
        for i in range(min(N, 200)):
            ax.plot(pos[:, i, dims[0]], pos[:, i, dims[1]], lw=0.8)
            ax.plot(pos[0, i, dims[0]], pos[0, i, dims[1]], "o", ms=4, color="gray")
        targets = getattr(task, "targets", None)
        if targets is not None:
            t = np.asarray(targets)
            ax.plot(t[:, dims[0]], t[:, dims[1]], "s", ms=5, mfc="none", color="k", label="targets")
            ax.legend(loc="best")
        ax.set_xlabel(f"x_{dims[0] + 1}")
        ax.set_ylabel(f"x_{dims[1] + 1}")
        ax.set_title("robot paths, run 0" + (" (first 200 robots)" if N > 200 else ""))
        fig.tight_layout()
        _atomic_write(os.path.join(out_dir, "paths.png"), lambda h: fig.savefig(h, format="png", dpi=120))
        plt.close(fig)


def run_bench(args) -> int:
    from sim.bench import format_table, run_all

    results = run_all(quick=args.quick, repeats=args.repeats, stream=None if args.json else sys.stderr)
    if args.json:
        print(json.dumps(results))
    else:
        print(format_table(results))
    return 0


__all__ = ["register", "run", "run_bench", "summary_text", "write_outputs", "EQ13_NOTE"]
