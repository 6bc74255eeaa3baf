"""``bcast compare``: two configurations paired run by run until the sign is decided (:func:`bcast.api.compare`).

Prints the claim that was decided ("modified converges later than standard
(decided after 280 paired runs, anytime-valid at 95%)") and the numbers behind
it, or with ``--json`` the result object (``bcast/schemas/compare.schema.json``).
"""
from __future__ import annotations

from bcast.api import parameters
from bcast.cli.options import (
    add_backend_option,
    add_budget_option,
    add_bound_option,
    add_controller_options,
    add_feedback_options,
    add_gain_options,
    add_perturbation_option,
    add_run_options,
    add_task_options,
    add_threshold_option,
    component_options_from_args,
    gains_from_args,
    given,
    number,
    positive_int,
    task_from_args,
)

NAME = "compare"
HELP = "compare two configurations run by run until the sign of the mean difference is decided (anytime-valid)"


def add_sequential_options(parser, *, max_runs: str) -> None:
    """``--alpha``, ``--max-runs`` and ``--batch`` (validated by the facade; defaults from bcast.sim.sequential)."""
    defaults = parameters.sequential_defaults()
    parser.add_argument("--alpha", type=number, default=None,
                        help=f"the level: intervals are 1 - alpha confidence sequences, valid at every number of runs "
                        f"at once (in (0, 1); default {defaults['alpha']:g})")
    parser.add_argument("--max-runs", type=number_or_int, default=None, metavar="M",
                        help=f"{max_runs} (an integer >= 1; default {defaults['max_runs']})")
    parser.add_argument("--batch", type=positive_int, default=None,
                        help=f"runs added per batch, a look at the interval after each (default {defaults['batch']}); "
                        "run r is the same whatever the batch size")


def number_or_int(text: str):
    """An integer as typed, else the number (so that the facade refuses ``--max-runs 0`` in its own words)."""
    try:
        return int(text)
    except ValueError:
        return number(text)


def register(subparsers) -> None:
    defaults = parameters.simulation_defaults()
    sequential = parameters.sequential_defaults()
    metrics = sequential["metrics"]
    p = subparsers.add_parser(
        NAME, help=HELP,
        description="Two configurations of one task run on common random numbers (run r of both draws the same "
        "beta(k)), in batches of paired runs. After each batch the anytime-valid interval of the mean of "
        "(first - second) is read (a confidence sequence: valid at every number of runs at once, so stopping when "
        "it excludes 0 keeps the level); it stops there or at --max-runs. Verdict: first-larger, first-smaller or "
        "undecided. Construction: Waudby-Smith & Ramdas (2023), hedged-capital betting confidence sequence.",
    )
    add_task_options(p)
    p.add_argument("--controllers", required=True, metavar="A,B",
                   help="the two configurations: controller names (standard, modified, cdrm), each optionally with "
                   "its own keywords, e.g. 'modified:e=0.5,modified:e=1'; a keyword option (--e, --limit, --c-bar) "
                   "applies to each configuration whose controller takes it, and is refused if neither does")
    add_gain_options(p)
    add_controller_options(p, option=None)
    add_feedback_options(p)
    add_perturbation_option(p)
    p.add_argument("--metric", choices=metrics.names, default=None,
                   help=f"what each run contributes (default {sequential['metric']}): "
                   + "; ".join(f"{m.name}: {m.help}" for m in metrics.values()))
    add_threshold_option(p)
    add_run_options(p, defaults, iters="steps K per run", seed="run r of both configurations draws from "
                    "SeedSequence(seed).spawn(...)[r]")
    add_sequential_options(p, max_runs="the most paired runs")
    p.add_argument("--streams", choices=sequential["streams_choices"], default=None,
                   help=f"common (default): run r of both draws the same beta(k), paired; independent: the second "
                   "draws its own streams")
    add_bound_option(p)
    add_backend_option(p)
    add_budget_option(p, "the comparison stops at the batch it ends in, with the paired runs done: the interval "
                      "stays anytime-valid, so a decided sign stands")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--quiet", action="store_true", help="no line per batch on stderr")
    p.set_defaults(func=run, iters=None, seed=None)


def run(args) -> int:
    import sys

    from bcast.api import budget, compare
    from bcast.cli import started

    def progress(look):
        lo, hi = look["interval"]
        print(f"bcast compare: {look['runs']} paired runs, interval [{lo:.6g}, {hi:.6g}]", file=sys.stderr)

    with budget(args.budget, started=started()):  # parsing the expression is within the budget too
        task = task_from_args(args)
        result = compare(task, controllers=args.controllers, gains=gains_from_args(args, task),
                         progress=None if (args.quiet or args.json) else progress, budget=args.budget,
                         **component_options_from_args(args),
                         **given(args, "feedback", "perturbation", "metric", "threshold", "iters", "seed", "alpha",
                                 "max_runs", "batch", "streams", "bound", "backend"))
    print(result.to_json() if args.json else summary_text(result))
    return 0


def summary_text(result) -> str:
    """The claim decided, then the numbers it rests on, from the result alone."""
    d = result.to_dict()
    lo, hi = d["interval"]
    settings = d["settings"]
    def shown(value):
        return "n/a (no paired run finished)" if value is None else f"{value:.6g}"

    lines = [d["claim"],
             f"{d['difference']['what']}: {shown(d['difference']['mean'])}, anytime-valid "
             f"{100 * (1 - d['alpha']):g}% interval [{lo:.6g}, {hi:.6g}]",
             "means: " + ", ".join(f"{name} {shown(value)}" for name, value in d["means"].items())]
    if d["never"] is not None:
        lines.append("never reached the threshold within K (counted as K): "
                     + ", ".join(f"{name} {count}" for name, count in d["never"].items()))
    lines.append(f"verdict: {d['verdict']} ({d['runs']} paired runs; {settings['schedule']}; streams "
                 f"{settings['streams']}; seed {settings['seed']}, iters {settings['iters']})")
    lines.append(f"method: {d['method']}")
    if settings.get("ended_by_budget"):
        lines.append("budget: the command's budget (--budget) ended the comparison after "
                     f"{d['runs']} paired runs (whole batches; another machine or load may finish more)")
    return "\n".join(lines)


__all__ = ["add_sequential_options", "register", "run", "summary_text"]
