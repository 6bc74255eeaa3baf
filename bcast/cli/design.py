"""``bcast design``: recommend a power-law gain schedule that provably meets C4 and converges fastest.

The method is :mod:`bcast.sim.design`'s (Spall's calibration, a coarse grid,
successive halving, a final evaluation on fresh common runs).  Prints a
readable report (``--json``: one JSON object); ``--out DIR`` writes
``design.json`` and ``design.<format>`` (the search) there, keeping the finished
chunks in ``DIR/chunks/`` so that an interrupted design resumes.  The work is one
call, :func:`bcast.api.design`.
"""
from __future__ import annotations

import json

from bcast.api import parameters
from bcast.api.rendering import short_label
from bcast.cli.options import (
    add_budget_option,
    add_controller_options,
    add_feedback_options,
    add_format_option,
    add_out_option,
    add_perturbation_option,
    add_run_options,
    add_task_options,
    add_threshold_option,
    component_options_from_args,
    number,
    positive_int,
    task_from_args,
)
from bcast.cli.sweep import add_execution_options, execution_from_args

NEVER_NOTE = ("Never recommends a gain set whose C4 verdict from bcast.theory is not 'holds': every candidate "
              "is checked by check_c4 and only 'holds' ones are simulated or recommended.")


NAME = "design"
HELP = "recommend power-law gains that provably meet C4 and converge fastest (never a set failing C4)"


def register(subparsers) -> None:
    d = parameters.design_defaults()
    p = subparsers.add_parser(
        "design",
        help=HELP,
        description="Search a(k) = a0/(k//2+1+av)^ap, c(k) = c0/(k//2+1)^cp over 0 < cp, 1/2 + cp < ap <= 1 "
        "(C4 holds by construction), with a0, c0, av calibrated as Spall recommends (section 7.5: a0 from the "
        "first deterministic step's target size and gradient-estimate samples at x0, c0 from the measurement "
        "noise or 1% of the state scale, av a tenth of the iterations): a coarse grid, then successive halving "
        "on common random numbers, within a budget of runs. Reports the best set with its C4 proof, and its "
        "median convergence time beside the task's own gains (the paper's) and Spall's usual 0.602/0.101 "
        "schedule on the same fresh runs. " + NEVER_NOTE,
    )
    add_task_options(p)
    add_controller_options(p, default=parameters.simulation_defaults()["controller"])
    add_feedback_options(p)
    add_perturbation_option(p)
    add_threshold_option(p, required=True)
    p.add_argument("--run-budget", type=positive_int, default=d["run_budget"],
                   help=f"total simulated runs, search and final evaluation (default {d['run_budget']}; "
                   f"{int(d['final_share'] * 100)}%% go to the final evaluation)")
    add_run_options(p, d, iters="steps K per run", seed="base seed")
    p.add_argument("--first-step", type=number, default=None, metavar="D",
                   help="target size of the first deterministic step for calibrating a0 (> 0; default e for the "
                   "modified controller, else 1/20 of the state scale)")
    p.add_argument("--ap", default=",".join(d["ap"]), metavar="LIST",
                   help=f"exponents ap searched (default {','.join(d['ap'])}); pairs outside "
                   "1/2 + cp < ap <= 1 are left out")
    p.add_argument("--cp", default=",".join(d["cp"]), metavar="LIST",
                   help=f"exponents cp searched (default {','.join(d['cp'])})")
    p.add_argument("--a-scales", default=",".join(d["a_scales"]), metavar="LIST",
                   help=f"multipliers of the calibrated a(1) (default {','.join(d['a_scales'])})")
    p.add_argument("--c-scales", default=",".join(d["c_scales"]), metavar="LIST",
                   help=f"multipliers of the calibrated c0 (default {','.join(d['c_scales'])})")
    p.add_argument("--min-margin", default=d["min_margin"], metavar="M",
                   help="search only 2(ap - cp) - 1 >= M (default 0: every set C4 admits)")
    add_execution_options(p)
    add_out_option(p, "design.json and design.<format> (the search)")
    add_format_option(p, "the figure")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_budget_option(p, "the search's rungs stop while the final evaluation's time is left; the report says "
                      "what the budget cut")
    p.set_defaults(func=run)


def run(args) -> int:
    from bcast.cli import started
    from bcast.api import budget, design

    with budget(args.budget, started=started()):  # parsing the expression is within the budget too
        task = task_from_args(args)
        result = design(task, threshold=args.threshold, run_budget=args.run_budget, iters=args.iters, seed=args.seed,
                        budget=args.budget, controller=args.controller, perturbation=args.perturbation,
                        feedback=args.feedback,
                        first_step=args.first_step, ap=args.ap, cp=args.cp, a_scales=args.a_scales,
                        c_scales=args.c_scales, min_margin=args.min_margin, out=args.out, format=args.format,
                        progress=not args.quiet, **execution_from_args(args), **component_options_from_args(args))
    if args.json:
        print(json.dumps(result.to_dict(), allow_nan=False))
    else:
        print(report_text(result, out=args.out, files=(f"design.{args.format}", "design.json")))
    return 0


def _time(entry) -> str:
    centre, interval = entry["median_time"], entry["median_interval"]
    if centre is None:
        return "no median (most runs never converged)"
    text = f"{centre:g}"
    if interval is None:
        return text + " [n/a]"
    hi = "never" if interval[1] is None else f"{interval[1]:g}"
    return f"{text} [{interval[0]:g}, {hi}]"


def report_text(result, *, out=None, files=("design.png", "design.json")) -> str:
    """The readable report of ``bcast design``."""
    data = result.to_dict()
    cal, space, budget = data["calibration"], data["search_space"], data["budget"]
    task, settings = data["task"], data["settings"]
    opts = ", ".join(f"{k}={v}" for k, v in settings["options"].items())
    lines = [
        f"design: task {short_label(task.get('label', task['name']))} (N={task['N']}, n={task['n']}), controller {settings['controller']} ({opts}), "
        f"{settings['iters']} steps, convergence J <= {settings['threshold']:g}, seed {settings['seed']}",
        "calibration (Spall, section 7.5):",
        f"  state scale s = {cal['state_scale']:.6g} (RMS distance of x0 from its centroid)",
        f"  c0 = {cal['c0']:g}: {cal['c0_rule']}",
        f"  av = {cal['av']:g}: {cal['av_rule']}",
        f"  first deterministic step target = {cal['first_step']:g}: {cal['first_step_rule']}",
        f"  gradient estimate at x0, mean |g_ij| over {len(cal['gradient_samples'])} samples = "
        f"{cal['gradient_size']:.6g} (samples {min(cal['gradient_samples']):.4g} .. {max(cal['gradient_samples']):.4g})",
        f"  a(1) = target / mean |g| = {cal['a1']:.6g}; a0 = multiplier * a(1) * (1 + av)^ap",
        f"search space: {space['rule']}",
        f"  ap {','.join(space['ap'])} x cp {','.join(space['cp'])} x a-multipliers {','.join(space['a_scales'])} "
        f"x c-multipliers {','.join(space['c_scales'])}: {space['candidates']} candidates"
        + (f" (pairs left out: {'; '.join(space['pairs_left_out'])})" if space["pairs_left_out"] else ""),
        f"  excluded by C4 (verdict not 'holds'): {len(space['excluded_by_c4'])}",
        "successive halving (common random numbers):",
    ]
    for rung in data["rungs"]:
        top = rung["ranking"][0]
        median = "-" if top["median_time"] is None else f"{top['median_time']:g}"
        lines.append(f"  rung {rung['rung']}: {rung['candidates']} candidates x {rung['runs_each']} runs; "
                     f"best {top['name']} (median {median})")
    best = data["best"]
    lines.append(f"recommended: {best['gains_text']}  ({best['name']})")
    verdict = best["c4"]
    lines.append(f"C4: {verdict['verdict']} ({verdict['method']}); margin 2(ap - cp) - 1 = {best['c4_margin']:.6g}")
    for sub in verdict["checks"]:
        lines.append(f"    - {sub['name']}: {sub['verdict']}: {sub['detail']}")
    for edge in space["edges"]:
        lines.append(f"note: {edge} (the optimum may lie beyond the grid)")
    lines.append(f"final evaluation on {budget['final_runs_per_set']} fresh runs, the same for each set "
                 "(median convergence time over all runs [95% interval]; never-converged runs count as later "
                 "than any step):")
    names = {"design": "recommended", "task": "task's own", "spall": "Spall 0.602/0.101"}
    for entry in data["comparison"]:
        g = entry["gains"]
        text = ",".join(f"{k}={g[k]:g}" for k in ("a0", "av", "ap", "c0", "cp"))
        mean = "-" if entry["mean_time_converged"] is None else f"{entry['mean_time_converged']:.1f}"
        lines.append(f"  {names[entry['name']]:18s} {text:42s} C4 {entry['c4']:5s} margin {entry['c4_margin']:<7.4g} "
                     f"median {_time(entry)}, mean (converged) {mean}, converged {entry['converged']}/"
                     f"{entry['runs']}, diverged {entry['diverged']}")
    paired = budget["paired"]
    lines.append(f"  paired: the recommended set converged earlier than the task's own in "
                 f"{paired['design_earlier_than_task']}/{paired['runs']} runs (later in "
                 f"{paired['design_later_than_task']}), than Spall's in {paired['design_earlier_than_spall']}/"
                 f"{paired['runs']} (later in {paired['design_later_than_spall']}); exact sign test p = "
                 + ", ".join(f"{entry['paired_with_design']['sign_test']['p_value']:.2g}"
                             for entry in data["comparison"] if "paired_with_design" in entry))
    ex = data["execution"]
    if budget.get("time_budget", {}).get("note"):
        lines.append(f"time budget ({budget['time_budget']['seconds']:g} s): {budget['time_budget']['note']}")
    lines.append(f"budget: {budget['used']} of {budget['run_budget']} runs ({budget['search']} search, "
                 f"{3 * budget['final_runs_per_set']} final); {ex['chunks']} chunks ({ex['computed']} computed, "
                 f"{ex['from_store']} from the store); {ex['seconds']:.1f} s ({ex['executor']})")
    lines.append("note: " + NEVER_NOTE)
    if out:
        lines.append(f"wrote {', '.join(files)} to {out}")
    return "\n".join(lines)


__all__ = ["register", "run", "report_text"]
