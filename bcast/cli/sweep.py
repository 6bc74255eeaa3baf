"""``bcast sweep``: a grid (or a file) of gain sets x runs, with C4 from theory and convergence statistics.

Prints a readable table (``--json``: one JSON object; ``--csv``: the CSV table)
and with ``--out DIR`` writes ``sweep.csv``, ``sweep.json`` and ``heatmap.<format>``
there (published together), keeping the finished chunks in ``DIR/chunks/`` so
that an interrupted sweep re-run with the same arguments computes only what is
missing.  The execution options (``--workers``, ``--scheduler``, ``--cache``,
``--chunk-runs``) are shared with ``bcast design``.  The work is one call,
:func:`bcast.api.sweep`, which checks every destination before running.
"""
from __future__ import annotations

import json
import sys

from bcast.api import parameters
from bcast.api.rendering import short_label
from bcast.cli.options import (
    number,
    add_bound_option,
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
    positive_int,
    task_from_args,
)

STORE_DIR = "chunks"
#: Above this many estimated core-seconds the size is said before the sweep starts.
LONG_SECONDS = 60.0

GRID_HELP = (
    "axes, comma-separated: KEY=START:STOP:COUNT (COUNT values, both ends included) or KEY=V1|V2|...; "
    "keys a0, av, ap, c0, cp (a(k) = a0/(k//2+1+av)^ap, c(k) = c0/(k//2+1)^cp), e, limit, c_bar, controller, "
    "perturbation; e.g. 'ap=0.6:1.0:9,cp=0.05:0.4:8'. Cells are numbered row-major over the axes in the fixed "
    "order controller, perturbation, e, limit, c_bar, gains (file), a0, av, ap, c0, cp (last fastest), whatever "
    "the order written; cell c's run r draws from SeedSequence(seed, spawn_key=(c, r))"
)
GAIN_SETS_HELP = (
    "gain sets from a file, one axis 'gains': JSON, a list of objects {\"name\": ..., \"a0\": ..., \"av\": ..., "
    "\"ap\": ..., \"c0\": ..., \"cp\": ...} (or {\"gain_sets\": [...]}), or CSV with a header row of those "
    "columns; keys left out come from --fixed, then the task's own gains"
)


def add_execution_options(parser) -> None:
    """--workers / --scheduler, --cache, --chunk-runs (sweep and design)."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=positive_int, default=1,
                       help="local processes (default 1: in this process; standard-library process pool above 1)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run the chunks on an existing Dask cluster, e.g. tcp://10.0.0.5:8786 "
                       "(needs pip install -e '.[dask]'); results are bit-identical to local runs")
    parser.add_argument("--cache", metavar="DIR",
                        help=f"keep finished chunks in DIR (default: OUT/{STORE_DIR} with --out, none without); "
                        "a re-run with the same arguments computes only the missing chunks")
    parser.add_argument("--chunk-runs", type=positive_int, default=None, metavar="R",
                        help="runs per chunk (default: the rule aiming at ~0.3 s per chunk, see bcast.sim.sweep)")


def execution_from_args(args) -> dict:
    """The facade's keywords of the execution options."""
    return {"workers": args.workers, "scheduler": args.scheduler, "cache": args.cache, "chunk_runs": args.chunk_runs}


NAME = "sweep"
HELP = "many gain sets x many runs: C4 verdicts, divergence, convergence times, a heatmap"


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep",
        help=HELP,
        description="Sweep gain sets (a grid or a file), optionally e, controllers and perturbations, on one task. "
        "Per cell: C4's verdict from bcast.theory and its margin 2(ap - cp) - 1, the diverged and converged "
        "fractions (Clopper-Pearson 95% intervals), the median convergence time (order-statistic 95% interval) "
        "and the mean (t interval) over the converged runs, and the median final J. Chunks of about 0.3 s run "
        "locally, in --workers processes or on a Dask cluster (--scheduler); results are bit-identical either way.",
    )
    p.add_argument("--grid", metavar="SPEC", help=GRID_HELP)
    p.add_argument("--gain-sets", metavar="FILE", help=GAIN_SETS_HELP)
    p.add_argument("--fixed", metavar="a0=..,av=..", help="gain values held fixed (keys a0, av, ap, c0, cp); "
                   "a key neither swept nor fixed takes the task's own value (the paper's)")
    add_task_options(p)
    add_controller_options(p, default=None, purpose="the local controller when it is not a --grid axis "
                           "(default modified)")
    add_feedback_options(p)
    add_perturbation_option(p)
    add_run_options(p, parameters.sweep_defaults(), runs="runs per cell", iters="steps K per run", seed="base seed")
    add_threshold_option(p, extra="; without it no convergence columns")
    p.add_argument("--decide", metavar="QUESTION", default=None,
                   help="stop each cell when its question is decided, e.g. 'converged>=0.9' (converged, diverged or "
                   "success; >= or <=; a level in (0, 1)): runs are added in batches until the anytime-valid interval "
                   "of the proportion lies on one side of the level (holds / fails), at most --runs per cell "
                   "(unknown then); each cell reports its decision and its runs")
    p.add_argument("--alpha", type=number, default=None,
                   help=f"with --decide: the level 1 - alpha (in (0, 1); default {parameters.sequential_defaults()['alpha']:g})")
    p.add_argument("--batch", type=positive_int, default=None,
                   help=f"with --decide: runs per cell per round (default {parameters.sequential_defaults()['batch']})")
    add_bound_option(p)
    add_execution_options(p)
    add_out_option(p, f"sweep.csv, sweep.json and heatmap.<format> (and keep finished chunks in DIR/{STORE_DIR})")
    add_format_option(p, "the heatmap")
    p.add_argument("--heatmap", metavar="X,Y", help="the two swept axes of the heatmap (default: the two with "
                   "the most values); one panel per value of the other swept axes")
    p.add_argument("--metric", choices=tuple(parameters.heatmap_metrics()), default=None,
                   help="the heatmap's colour (default median_time with --threshold, else diverged_fraction)")
    p.add_argument("--no-heatmap", action="store_true", help="do not draw the heatmap")
    shown = p.add_mutually_exclusive_group()
    shown.add_argument("--json", action="store_true", help="print one JSON object (inputs, methods, cells)")
    shown.add_argument("--csv", action="store_true", help="print the CSV table")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_budget_option(p, "chunks go in whole rounds of runs and stop once it has ended: the table then holds the "
                      "runs that finished, and says what was left out")
    p.set_defaults(func=run)


def run(args) -> int:
    from bcast.cli import started
    from bcast.api import budget, sweep

    with budget(args.budget, started=started()):  # parsing the expression is within the budget too
        task = task_from_args(args)
        result = sweep(task, grid=args.grid, gain_sets=args.gain_sets, fixed=args.fixed, controller=args.controller,
                       budget=args.budget, perturbation=args.perturbation, feedback=args.feedback, runs=args.runs,
                       iters=args.iters,
                       seed=args.seed, threshold=args.threshold, bound=args.bound, out=args.out, format=args.format,
                       heatmap=False if args.no_heatmap else args.heatmap, metric=args.metric,
                       progress=not args.quiet, decide=args.decide, alpha=args.alpha, batch=args.batch,
                       **execution_from_args(args), **component_options_from_args(args))
    if args.json:
        print(json.dumps(result.to_dict(), allow_nan=False))
    elif args.csv:
        sys.stdout.write(result.csv_text())
    else:
        print(summary_text(result, out=args.out, files=result.written))
    return 0


def _num(value, digits=4) -> str:
    if value is None:
        return "-"
    if isinstance(value, int):
        return str(value)
    return f"{value:.{digits}g}"


def _interval(centre, lo, hi, digits=4) -> str:
    if centre is None:
        return "-"
    if lo is None:
        return f"{_num(centre, digits)} [n/a]"
    return f"{_num(centre, digits)} [{_num(lo, digits)}, {_num(hi, digits)}]"


def summary_text(result, *, out=None, files=()) -> str:
    """The readable table of ``bcast sweep``."""
    from bcast.api.rendering import decimal_text, stats_methods

    spec = result.spec
    task = spec.task
    ex = result.execution
    axes = [axis.name for axis in spec.axes]
    thr = f", convergence: J <= {spec.threshold:g}" if spec.threshold is not None else ", no --threshold"
    lines = [
        f"sweep: task {short_label(task.label)} (N={task.N}, n={task.n}), {len(spec.cells)} cells"
        + (f" ({' x '.join(f'{len(a.values)} {a.name}' for a in spec.axes)})" if spec.axes else "")
        + f", {spec.runs} runs per cell, {spec.iters} steps{thr}, seed {spec.seed}",
    ]
    lines += [f"note: {note}" for note in spec.notes]
    if ex.get("budget"):
        lines.append("budget: " + ex["budget"]["note"])
    lines.append(f"chunks: {ex['chunks']} (model estimate {spec.estimated_seconds:.1f} core-s); computed "
                 f"{ex['computed']}, from the store {ex['from_store']}; {ex['seconds']:.1f} s ({ex['executor']})")
    header = ["cell", *axes, "C4", "margin", "diverged", "converged", "median time [95%]", "mean time [95%]",
              "final J"]
    decided = result.decisions is not None
    if decided:
        header.append(f"{spec.question.text} [anytime {100 * (1 - spec.alpha):g}%]")
    table = [header]
    for row in result.rows():
        coords = dict(spec.cells[row["cell"]].coords)
        conv = "-" if row["converged"] is None else f"{row['converged']}/{row['runs']}"
        table.append([str(row["cell"]), *(coords[a] for a in axes), row["c4"], decimal_text(row["c4_margin"]),
                      f"{row['diverged']}/{row['runs']}", conv,
                      _interval(row["median_time"], row["median_lo"], row["median_hi"]),
                      _interval(row["mean_time"], row["mean_lo"], row["mean_hi"]), _num(row["final_J_median"], 3)]
                     + ([f"{row['decision']} [{_num(row['decision_lo'], 3)}, {_num(row['decision_hi'], 3)}]"]
                        if decided else []))
    widths = [max(len(r[i]) for r in table) for i in range(len(header))]
    lines += ["  ".join(cell.ljust(w) for cell, w in zip(r, widths)).rstrip() for r in table]
    first = spec.cells[0] if spec.cells else None
    if first is not None:
        fixed = [f"{k}={decimal_text(v)}" for k, v in zip(("a0", "av", "ap", "c0", "cp"), first.gains)
                 if k not in axes and "gains" not in axes]
        opts = sorted({f"{k}={v}" for options, _ in spec.resolved for k, v in options if k not in axes})
        lines.append(f"fixed: controller {first.controller if 'controller' not in axes else '(swept)'}"
                     + (f", {', '.join(opts)}" if opts else "")
                     + (f", perturbation {first.perturbation}" if "perturbation" not in axes else "")
                     + (f"; gains {', '.join(fixed)}" if fixed else ""))
    if decided:
        lines.append(f"decide {spec.question.text}: {ex['runs_total']} runs in all, against {ex['runs_fixed']} for "
                     f"{spec.runs} per cell; a cell stops when its anytime-valid interval lies on one side of "
                     f"{spec.question.level:g} (batches of {spec.batch})")
    methods = stats_methods()
    lines.append(f"median: {methods['median']}; mean: {methods['mean']}; both over the converged runs")
    lines.append("C4 from bcast.theory (closed-form p-series rules); margin = 2(ap - cp) - 1, exact: "
                 "sum (a/c)^2 < oo iff margin > 0")
    if out:
        lines.append(f"wrote {', '.join(files)} to {out}")
    return "\n".join(lines)


__all__ = ["register", "run", "summary_text", "add_execution_options", "execution_from_args"]
