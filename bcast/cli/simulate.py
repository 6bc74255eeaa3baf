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


import numpy as np

from bcast.errors import InputError
from bcast.files import check_out_dir
from bcast.cli.options import (
    add_run_options,
    add_bound_option,
    add_backend_option,
    add_controller_options,
    add_feedback_options,
    add_gain_options,
    add_perturbation_option,
    add_task_options,
    component_options_from_args,
    defaulted_notes,
    finite_float,
    gains_from_args,
    gains_note,
    perturbation_from_args,
    task_from_args,
)
from bcast.sim.config import DEFAULT_BOUND, DEFAULT_RADIUS, DEFAULTS
from bcast.sim.outputs import OUTPUT_FILES

#: Bytes of positions recorded for the --out path plot (steps subsampled to fit).
PLOT_POSITION_BYTES = 128 * 2**20


NAME = "simulate"
HELP = "simulate the broadcast control system (eqs. (1)-(8)), many runs at once"


def register(subparsers) -> None:
    from bcast.sim.controllers import CDRM_READING

    p = subparsers.add_parser(
        "simulate",
        help=HELP,
        description="Simulate the standard (eq. (4)), modified (eqs. (7)-(8)) or CDRM "
        "controller. " + CDRM_READING + ". Axis order of every array: (runs, steps, robots, dims).",
    )
    add_task_options(p)
    add_gain_options(p)
    add_controller_options(p, default=DEFAULTS["controller"])
    add_feedback_options(p)
    add_perturbation_option(p)
    add_run_options(p, DEFAULTS, runs="independent runs", iters="steps K",
                    seed="run r draws from SeedSequence(seed).spawn(runs)[r]")
    p.add_argument("--threshold", type=finite_float, default=None,
                   help="convergence time = first k with J(x(k)) <= threshold (Table 3 uses 5); the summary "
                   "gives min, median, mean, std (sample, ddof=1; n/a below 2 converged runs) and max")
    p.add_argument("--radius", type=finite_float, default=None,
                   help=f"role-assignment success radius (default {DEFAULT_RADIUS}); only for tasks with "
                   "targets (refused for --task-expr)")
    add_bound_option(p, DEFAULT_BOUND)
    p.add_argument("--json", action="store_true",
                   help="print one JSON summary object (stats.std is the sample std, ddof=1; null below 2 "
                   "converged runs)")
    p.add_argument("--out", metavar="DIR",
                   help="write histories.npz, cost.png (J at even k, every k faintly), paths.png (run 0) into DIR")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_backend_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from bcast.sim.config import MAX_RECORD_BYTES, make_config
    from bcast.sim.engine import run_config

    task = task_from_args(args)
    gains = gains_from_args(args, task)
    perturbation = perturbation_from_args(args)
    options = component_options_from_args(args)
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
    config = make_config(
        task, controller=args.controller, gains=gains, feedback=args.feedback, perturbation=perturbation,
        runs=args.runs, iters=args.iters, seed=args.seed, threshold=args.threshold, radius=args.radius,
        bound=args.bound, record_positions=record, record_cost=bool(args.out), record_ahat=bool(args.out),
        progress=not (args.json or args.quiet), backend=args.backend, **options,
    )
    result = run_config(config)
    if args.out:
        from bcast.sim.outputs import write_outputs

        write_outputs(result, task, args.out)
    if args.json:
        print(result.to_json())
    else:
        print(summary_text(result, gains_note=gains_note(args, task), notes=defaulted_notes(config, options)))
    return 0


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


def summary_text(result, gains_note=None, notes=None) -> str:
    """The readable summary of ``bcast simulate``; ``notes`` ``{keyword: "default: ..."}`` say where
    defaulted controller keywords came from (``e`` only: the others' defaults are not worth a note)."""
    from bcast.sim.controllers import CONTROLLERS

    cfg = result.config
    spec = CONTROLLERS[cfg["controller"]]
    st = result.stats()
    notes = notes or {}
    shown = "".join(f", {kw.name}={cfg[kw.name]}" + (f" ({notes[kw.name]})" if kw.name in notes and kw.name == "e"
                                                     else "") for kw in spec.keywords)
    lines = [
        f"task {cfg['task']['name']} (N={cfg['task']['N']}, n={cfg['task']['n']}), controller "
        f"{cfg['controller']}" + shown,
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
    if sat.size and spec.limits_step:
        lines.append(f"saturation active on {100 * sat.mean():.1f}% of deterministic steps (mean over runs)")
    finite = result.final_cost[np.isfinite(result.final_cost)]
    if finite.size:
        lines.append(f"final J: median {np.median(finite):.6g} (over {finite.size} "
                     f"run{'s' if finite.size != 1 else ''} with finite J)")
    if spec.note:
        lines.append("note: " + spec.note)
    return "\n".join(lines)


__all__ = ["register", "run", "summary_text"]
