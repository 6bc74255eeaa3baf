"""``bcast simulate`` and ``bcast bench``.

``simulate`` runs the batched engine (:mod:`bcast.sim.engine`) and prints a readable
summary (the gains and e in force, defaults labelled; convergence-time stats
with the sample std, ddof=1), or with ``--json`` one JSON object (full
configuration, per-run convergence times / divergence, stats).  ``--out DIR``
writes ``histories.npz``, ``cost.png`` (J(x(k)) on a log scale: the even-k,
unperturbed states x(2j) as the line, every k faintly behind) and ``paths.png``
(run 0's robot paths with a legend, start circles, end squares and the targets
as stars); each file is written atomically.
"""
from __future__ import annotations

import json
import os
import sys

import numpy as np

from bcast.errors import InputError
from bcast.files import check_out_dir
from bcast.cli.options import (
    add_gain_options,
    add_perturbation_option,
    add_task_options,
    default_e,
    gains_from_args,
    nonnegative_int,
    perturbation_from_args,
    positive_int,
    task_from_args,
)
from bcast.sim.config import DEFAULT_BOUND, DEFAULT_RADIUS
from bcast.sim.outputs import OUTPUT_FILES
from bcast.sim.controllers import CDRM_READING, CONTROLLER_NAMES, FEEDBACK_NAMES, LIMIT_NAMES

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
    p.add_argument("--e", type=float, default=None,
                   help="saturation level e of gamma, eq. (7) (> 0; modified only; default: the task's, "
                   "e.g. 1 for consensus, Table 1's 0.5 for role assignment)")
    p.add_argument("--c-bar", dest="c_bar", type=float, default=None,
                   help="CDRM constant random-movement length (cdrm only; interpretation; default c(0) = c0)")
    p.add_argument("--limit", choices=LIMIT_NAMES, default=None,
                   help="modified only: elementwise (default) = the paper's gamma; euclidean = project each "
                   "robot's d onto the ball of radius e (beyond the paper)")
    p.add_argument("--feedback", choices=FEEDBACK_NAMES, default="identity",
                   help="global controller f of eq. (5): identity, log, quantize (--q), noise (--sigma)")
    p.add_argument("--q", type=float, default=None, help="quantisation step (> 0), --feedback quantize only")
    p.add_argument("--sigma", type=float, default=None, help="measurement-noise std (>= 0), --feedback noise only")
    add_perturbation_option(p)
    p.add_argument("--runs", type=positive_int, default=1, help="independent runs (default 1)")
    p.add_argument("--iters", type=nonnegative_int, default=2000, help="steps K (default 2000)")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="seed of SeedSequence(seed).spawn(runs)")
    p.add_argument("--threshold", type=float, default=None,
                   help="convergence time = first k with J(x(k)) <= threshold (Table 3 uses 5); the summary "
                   "gives min, median, mean, std (sample, ddof=1; n/a below 2 converged runs) and max")
    p.add_argument("--radius", type=float, default=None,
                   help=f"role-assignment success radius (default {DEFAULT_RADIUS}); only for tasks with "
                   "targets (refused for --task-expr)")
    p.add_argument("--bound", type=float, default=DEFAULT_BOUND,
                   help=f"a run diverges when max|x| exceeds this (default {DEFAULT_BOUND:g})")
    p.add_argument("--json", action="store_true",
                   help="print one JSON summary object (stats.std is the sample std, ddof=1; null below 2 "
                   "converged runs)")
    p.add_argument("--out", metavar="DIR",
                   help="write histories.npz, cost.png (J at even k, every k faintly), paths.png (run 0) into DIR")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)



def _default_e(args, task):
    """The task's default e when --controller modified has no --e (bcast.cli.options.default_e)."""
    if args.e is not None or args.controller != "modified":
        return args.e
    return default_e(task)


def run(args) -> int:
    from bcast.sim.config import MAX_RECORD_BYTES
    from bcast.sim.engine import simulate

    for name in ("e", "c_bar", "q", "sigma", "threshold", "radius", "bound"):
        value = getattr(args, name)
        if value is not None and np.isnan(value):
            raise InputError(f"--{name.replace('_', '-')} must be a number, got nan")
    task = task_from_args(args)
    gains = gains_from_args(args, task)
    perturbation = perturbation_from_args(args)
    record = False
    if args.out:
        check_out_dir(args.out, OUTPUT_FILES)
        # Histories are kept only for --out (the summaries need none of them).
        history_bytes = 8 * args.runs * ((args.iters + 1) + args.iters // 2)
        budget = min(PLOT_POSITION_BYTES, MAX_RECORD_BYTES - history_bytes)
        if budget < 2 * 8 * args.runs * task.N * task.n:
            raise InputError(
                f"--out would record {history_bytes / 2**20:.0f} MiB of J and ahat histories "
                f"(limit {MAX_RECORD_BYTES / 2**20:.0f} MiB); use fewer --runs or --iters, or drop --out"
            )
        record = list(_plot_steps(args.runs, args.iters, task.N, task.n, budget))
    result = simulate(
        task, controller=args.controller, gains=gains, e=_default_e(args, task), c_bar=args.c_bar, limit=args.limit,
        feedback=args.feedback, q=args.q, sigma=args.sigma, perturbation=perturbation, runs=args.runs,
        iters=args.iters, seed=args.seed, threshold=args.threshold, radius=args.radius, bound=args.bound,
        record_positions=record, record_cost=bool(args.out), record_ahat=bool(args.out),
        progress=not (args.json or args.quiet),
    )
    if args.out:
        from bcast.sim.outputs import write_outputs

        write_outputs(result, task, args.out)
    if args.json:
        print(result.to_json())
    else:
        print(summary_text(result, gains_note=_gains_note(args, task),
                           e_note=_e_note(args, task)))
    return 0


def _gains_note(args, task):
    """Where the gains came from (the task family's phrase), when the user did not give them all."""
    if args.gains is not None or (args.a_expr is not None and args.c_expr is not None):
        return None
    which = "" if args.a_expr is None and args.c_expr is None else (" c" if args.a_expr is not None else " a")
    return f"default{which}: {task.family.defaults_source}"


def _e_note(args, task):
    """Where e came from (the task family's phrase), when the modified controller runs without --e."""
    if args.controller == "modified" and args.e is None:
        return f"default: {task.family.defaults_source}"
    return None


def _number(value) -> str:
    return f"{value:g}"


def _schedule_text(name, spec) -> str:
    """One schedule of the configuration's ``gains`` as a formula of k."""
    kind = spec.get("kind")
    if kind == "expression":
        return f"{name}(k) = {spec['expression']}"
    if kind == "constant":
        return f"{name}(k) = {_number(spec['value'])}"
    if kind == "paired-power-law":
        shift = f" + {_number(spec['shift'])}" if spec["shift"] else ""
        family = f" ({spec['family']})" if spec.get("family") else ""
        return f"{name}(k) = {_number(spec['scale'])}/(k//2 + 1{shift})^{_number(spec['exponent'])}{family}"
    return f"{name}(k): {kind} {dict((key, v) for key, v in spec.items() if key != 'kind')}"


def gains_text(gains: dict) -> str:
    """The configuration's gains as ``--gains`` text when they are Table 1's form, else as formulas."""
    a, c = gains["a"], gains["c"]
    if (a.get("kind") == c.get("kind") == "paired-power-law" and not a.get("family") and not c.get("family")
            and c["shift"] == 0):
        return ",".join(f"{key}={_number(value)}" for key, value in (
            ("a0", a["scale"]), ("av", a["shift"]), ("ap", a["exponent"]), ("c0", c["scale"]), ("cp", c["exponent"])))
    return f"{_schedule_text('a', a)}; {_schedule_text('c', c)}"


def _plot_steps(runs, iters, N, n, budget=PLOT_POSITION_BYTES):
    per_step = 8 * runs * N * n
    count = int(max(2, min(iters + 1, budget // max(1, per_step))))
    return np.unique(np.linspace(0, iters, count).round().astype(int))


def summary_text(result, gains_note=None, e_note=None) -> str:
    """The readable summary of ``bcast simulate``; the notes say where defaulted gains / e came from."""
    cfg = result.config
    st = result.stats()
    lines = [
        f"task {cfg['task']['name']} (N={cfg['task']['N']}, n={cfg['task']['n']}), controller "
        f"{cfg['controller']}"
        + (f", e={cfg['e']}" + (f" ({e_note})" if e_note else "") if cfg["controller"] == "modified" else "")
        + (f", limit={cfg['limit']}" if cfg["controller"] == "modified" else "")
        + (f", c_bar={cfg['c_bar']}" if cfg["controller"] == "cdrm" else ""),
        f"gains: {gains_text(cfg['gains'])}" + (f" ({gains_note})" if gains_note else ""),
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
            std = "n/a (fewer than 2 converged runs)" if st["std"] is None else f"{st['std']:.1f}"
            lines.append(
                f"convergence time: min {st['min']:.0f}, median {st['median']:.0f}, mean {st['mean']:.1f}, "
                f"std (sample, ddof=1) {std}, max {st['max']:.0f}"
            )
    if result.success is not None:
        lines.append(f"success (each target has exactly one robot within {cfg['radius']}): "
                     f"{st['success']} of {st['runs']}")
    sat = result.saturation_fraction[np.isfinite(result.saturation_fraction)]
    if sat.size and cfg["controller"] == "modified":
        lines.append(f"saturation active on {100 * sat.mean():.1f}% of deterministic steps (mean over runs)")
    finite = result.final_cost[np.isfinite(result.final_cost)]
    if finite.size:
        lines.append(f"final J: median {np.median(finite):.6g} (over {finite.size} runs with finite J)")
    if cfg["controller"] == "cdrm":
        lines.append("note: " + CDRM_READING)
    return "\n".join(lines)


__all__ = ["register", "run", "summary_text"]
