"""``bcast check``: Theorem 1's conditions C1-C5 for a task, gains and perturbation.

Prints a table (condition, verdict, method, detail, sub-checks indented) or,
with ``--json``, exactly one JSON object ``{"task", "gains", "perturbation",
"box", "conditions": {name: Verdict.to_dict()}}`` (one entry per condition of
:data:`bcast.theory.conditions.CONDITIONS`, in order; schema
``bcast/schemas/check.schema.json``).  The work is one call, :func:`bcast.api.check`.

Exit codes (:mod:`bcast.errors`): 0 when every ``--require`` d condition holds
(and whenever nothing is required), 3 when one fails, 4 when one is unknown and
``--allow-unknown`` is not given, 2 for bad input, 1 for an internal error.
With ``--require``, one line per unmet condition (with its witness) comes first.
"""
from __future__ import annotations

import sys

from bcast.api import parameters
from bcast.api.rendering import short_label
from bcast.cli.options import (
    EXIT_CODES_HELP,
    ParagraphsHelpFormatter,
    add_backend_option,
    add_budget_option,
    add_controller_options,
    add_gain_options,
    add_perturbation_option,
    add_require_options,
    add_task_options,
    component_options_from_args,
    gains_from_args,
    nonnegative_int,
    positive_int,
    required_names,
    task_from_args,
)
from bcast.errors import InputError


NAME = "check"
HELP = "check Theorem 1's conditions C1-C5 (holds / fails / unknown, with method and witness)"


def conditions_text() -> str:
    """C1-C5 as the paper states them and, where bcast reads one otherwise, the reading (from the specs)."""
    lines = ["Theorem 1's conditions, as the paper states them (and as bcast reads them where the two differ):", ""]
    for spec in parameters.conditions().values():
        lines.append(f"- {spec.name}: {spec.paper}")
        if spec.reading is not None:
            lines.append(f"  bcast reads it as (docs/readings.md: {spec.reading_name}): {spec.reading}")
        if spec.meaning is not None:
            lines.append(f"  what '{spec.name} holds' promises (docs/decides/deciding.md): {spec.meaning}")
    return "\n".join(lines)


def register(subparsers) -> None:
    c2 = parameters.c2_defaults()
    conditions = parameters.conditions()
    parser = subparsers.add_parser(
        "check",
        help=HELP,
        formatter_class=ParagraphsHelpFormatter,
        description="Check Theorem 1's conditions C1-C5 for a task J, gains a(k), c(k) and the perturbation "
        "beta.  A 'holds' or 'fails' stands only on a certificate that the trusted kernel re-checks from your "
        "text (exact rationals, outward-rounded intervals); numerical samples alone give 'unknown'.  "
        "'bcast verify FILE' re-checks the certificates of a --json report.  Exit code 0 whenever the check "
        "ran, unless --require says otherwise.",
        epilog=conditions_text() + "\n\n" + EXIT_CODES_HELP,
    )
    add_task_options(parser)
    add_gain_options(parser)  # default: the paper's gains for the task
    add_perturbation_option(parser)
    parser.add_argument(
        "--box",
        metavar="LO,HI",
        help="check C1 on the box [LO, HI]^{nN} instead of R^{nN} (rigorous interval bound on the Hessian); "
        "write --box=-1,1 when LO is negative",
    )
    add_controller_options(parser, option="--c2-controller", dest="c2_controller",
                           purpose="gather C2 evidence by simulating this controller (without it C2 is unknown)")
    # None unless given: they need --c2-controller, and their defaults live in bcast.api.C2_DEFAULTS
    parser.add_argument("--runs", type=positive_int, help=f"C2 simulation runs (default {c2['runs']})")
    parser.add_argument("--iters", type=positive_int, help=f"C2 simulation steps K (default {c2['iters']})")
    parser.add_argument("--seed", type=nonnegative_int, help=f"C2 simulation seed (default {c2['seed']})")
    add_require_options(parser, conditions.names, "condition", parameters.condition_groups())
    add_budget_option(parser, "a condition it ends is 'unknown (budget: ...)'")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    add_backend_option(parser)
    parser.set_defaults(func=run)


def _sizes_note(task: dict) -> str:
    return f"; {task['sizes_from']}" if task.get("sizes_from") else ""


def _table(report: dict) -> str:
    task = report["task"]
    lines = [
        f"task: {short_label(task['label'])} (N={task['N']}, n={task['n']}{_sizes_note(task)})"
        + (f"  reading: {task['reading']}" if task.get("reading") else ""),
        f"gains: {report['gains']['spec'] or 'expressions'}"
        + (f" ({report['gains']['default']})" if report["gains"]["default"] else "")
        + (f" (a(k) = {report['gains']['a_expr']})" if "a_expr" in report["gains"] else "")
        + (f" (c(k) = {report['gains']['c_expr']})" if "c_expr" in report["gains"] else ""),
        f"perturbation: {report['perturbation']}",
        f"C1 domain: {report['domain']}",
        "",
        f"{'condition':<10} {'verdict':<8} method",
    ]
    for name, result in report["conditions"].items():
        lines.append(f"{name:<10} {result['verdict']:<8} {result['method']}")
        lines.append(f"{'':<10} {'':<8} {result['detail']}")
        data = result["data"]
        if "omega_0" in data and "omega_0" not in result["detail"]:
            lines.append(f"{'':<10} {'':<8} omega_0 = {data['omega_0']:.6g} ({data.get('omega_0_norm')})")
        for sub in result["checks"]:
            lines.append(f"    - {sub['name']}: {sub['verdict']}: {sub['detail']}")
    return "\n".join(lines)


def _c2(args) -> dict | None:
    """The C2 simulation keywords of --c2-controller and its options (None without it)."""
    simulation = {name: getattr(args, name) for name in ("runs", "iters", "seed", "backend")
                  if getattr(args, name) is not None}
    options = {**simulation, **component_options_from_args(args)}
    if args.c2_controller is None:
        if options:
            given = ", ".join("--" + name.replace("_", "-") for name in options)
            raise InputError(f"{given} needs --c2-controller")
        return None
    return {"controller": args.c2_controller, **options}


def run(args) -> int:
    from bcast.cli import started
    from bcast.api import budget, check

    names = parameters.conditions().names
    required = required_names(args, names, "condition", parameters.condition_groups())
    with budget(args.budget, started=started()):  # parsing the expression is a symbolic step too
        task = task_from_args(args)
        report = check(task, gains=gains_from_args(args, task), perturbation=args.perturbation, box=args.box,
                       c2=_c2(args), budget=args.budget)
    gate = report.gate_lines(required, allow_unknown=args.allow_unknown) if required else []
    if args.json:
        for line in gate:
            print(line, file=sys.stderr)
        print(report.to_json())
    else:
        for line in gate:
            print(line)
        if gate:
            print()
        print(_table({**report.to_dict(), "domain": report.domain}))
    return report.exit_code(required, allow_unknown=args.allow_unknown) if required else 0
