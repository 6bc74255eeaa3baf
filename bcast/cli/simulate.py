"""``bcast simulate``: the broadcast control system, many runs at once, through :func:`bcast.api.simulate`.

Prints a readable summary (the task as written, the gains and e in force,
defaults labelled; convergence-time stats with the sample std, ddof=1), or with
``--json`` one JSON object (full configuration, per-run convergence times /
divergence, stats).  ``--out DIR`` writes ``histories.npz``, ``cost.<format>``
(J(x(k)) on a log scale: the even-k, unperturbed states x(2j) as the line, every
k faintly behind) and ``paths.<format>`` (run 0's robot paths on equal axes, start
circles, end squares, targets as stars, and ``--x-star`` as crosses), published
together after the destination was checked.
"""
from __future__ import annotations

import numpy as np

from bcast.api import parameters
from bcast.api.rendering import short_label
from bcast.cli.options import (
    add_backend_option,
    add_bound_option,
    add_budget_option,
    add_controller_options,
    add_feedback_options,
    add_format_option,
    add_gain_options,
    add_out_option,
    add_perturbation_option,
    add_run_options,
    add_task_options,
    add_threshold_option,
    component_options_from_args,
    gains_from_args,
    given,
    number,
    option_context,
    task_from_args,
)

NAME = "simulate"
HELP = "simulate the broadcast control system (eqs. (1)-(8)), many runs at once"


def register(subparsers) -> None:
    defaults = parameters.simulation_defaults()
    p = subparsers.add_parser(
        "simulate",
        help=HELP,
        description="Simulate the standard (eq. (4)), modified (eqs. (7)-(8)) or CDRM "
        "controller. " + parameters.cdrm_reading() + ". Axis order of every array: (runs, steps, robots, dims).",
    )
    add_task_options(p)
    add_gain_options(p)
    add_controller_options(p, default=defaults["controller"])
    add_feedback_options(p)
    add_perturbation_option(p)
    add_run_options(p, defaults, runs="independent runs (or --halfwidth)", iters="steps K",
                    seed="run r draws from SeedSequence(seed).spawn(runs)[r]")
    add_threshold_option(p, extra="; the summary gives min, median, mean, std (sample, ddof=1; n/a below 2 "
                         "converged runs) and max")
    p.add_argument("--radius", type=number, default=None,
                   help=f"role-assignment success radius (> 0; default {defaults['radius']}); only for tasks with "
                   "targets")
    add_bound_option(p)
    p.add_argument("--halfwidth", type=number, default=None, metavar="H",
                   help="instead of --runs: add runs in batches until the anytime-valid interval of the mean "
                   "convergence time (never within --iters counts as iters) has half-width <= H steps, or --max-runs "
                   "runs are done (needs --threshold; > 0); the JSON's stats.runs, stats.interval, "
                   "stats.halfwidth_met say what happened")
    from bcast.cli.compare import add_sequential_options

    add_sequential_options(p, max_runs="with --halfwidth: the most runs")
    p.add_argument("--json", action="store_true",
                   help="print one JSON summary object (stats.std is the sample std, ddof=1; null below 2 "
                   "converged runs)")
    add_out_option(p, "histories.npz, cost.<format> (J at even k, every k faintly) and paths.<format> (run 0)")
    add_format_option(p, "cost and paths")
    p.add_argument("--x-star", metavar="X", default=None,
                   help="with --out: mark x* on the paths figure, robot by robot like --x0 (e.g. the x_star of "
                   "a 'bcast check --json' whose C3 holds)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_backend_option(p)
    add_budget_option(p, "the runs go in whole batches and stop at the first batch it ends in: the summary says how "
                      "many were done (each as without a budget)")
    p.set_defaults(func=run, runs=None)  # None: not given (the facade's default, or --halfwidth's count)


def run(args) -> int:
    from bcast.cli import started
    from bcast.api import budget, parse_positions, simulate

    with budget(args.budget, started=started()):  # parsing the expression is within the budget too
        task = task_from_args(args)
        with option_context("--x-star"):
            x_star = None if args.x_star is None else parse_positions(args.x_star, "--x-star")
        options = component_options_from_args(args)
        # the summaries need no histories: they are kept only for --out (whose figures draw them)
        histories = {} if args.out else {"record_cost": False, "record_ahat": False}
        result = simulate(
            task, gains=gains_from_args(args, task), out=args.out, format=args.format, x_star=x_star,
            progress=not (args.json or args.quiet), budget=args.budget, **histories, **options,
            **given(args, "controller", "feedback", "perturbation", "runs", "iters", "seed", "threshold", "radius",
                    "bound", "backend", "halfwidth", "max_runs", "alpha", "batch"),
        )
    if args.json:
        print(result.to_json())
    else:
        print(summary_text(result))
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


def summary_text(result) -> str:
    """The readable summary of ``bcast simulate``, from the result and its configuration alone
    (``config["defaults"]`` says where the defaulted gains and e came from)."""
    from bcast.api.rendering import controller

    cfg = result.config
    spec = controller(cfg["controller"])
    st = result.stats()
    notes = cfg.get("defaults", {})
    shown = "".join(f", {kw.name}={cfg[kw.name]}" + (f" ({notes[kw.name]})" if kw.name in notes and kw.name == "e"
                                                     else "") for kw in spec.keywords)
    task = cfg["task"]
    lines = [
        f"task {short_label(task.get('label', task['name']))} (N={task['N']}, n={task['n']}"
        + (f"; {task['sizes_from']}" if task.get("sizes_from") else "") + f"), controller {cfg['controller']}" + shown,
        f"gains: {gains_text(cfg['gains'])}" + (f" ({notes['gains']})" if notes.get("gains") else ""),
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
        if st["interval"] is not None:
            lines.append(_anytime_line(cfg, st))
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
    if cfg.get("budget", {}).get("note"):
        lines.append("budget: " + cfg["budget"]["note"])
    return "\n".join(lines)


def _anytime_line(cfg, st) -> str:
    """The mean convergence time with never as K, its anytime-valid interval, and the half-width target."""
    sequential = cfg.get("sequential") or {}
    level = f"{100 * (1 - sequential.get('alpha', 0.05)):g}%"
    lo, hi = st["interval"]
    line = (f"mean convergence time, never = {cfg['iters']}: {st['capped_mean']:.1f}, anytime-valid {level} interval "
            f"[{lo:.1f}, {hi:.1f}]")
    if sequential.get("halfwidth") is not None:
        met = "met" if sequential["halfwidth_met"] else f"not met by --max-runs {sequential['max_runs']}"
        line += f"; half-width {(hi - lo) / 2:.1f} <= {sequential['halfwidth']:g}: {met} after {st['runs']} runs"
    return line


__all__ = ["register", "run", "summary_text"]
