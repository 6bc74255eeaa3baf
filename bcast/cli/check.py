"""``bcast check``: Theorem 1's conditions C1-C5 for a task, gains and perturbation.

Prints a table (condition, verdict, method, detail, sub-checks indented) or,
with ``--json``, exactly one JSON object ``{"task", "gains", "perturbation",
"box", "conditions": {name: Verdict.to_dict()}}`` (one entry per condition of
:data:`bcast.theory.conditions.CONDITIONS`, in order).  Exit code 0 whenever
the check ran, whatever the verdicts; bad input raises InputError (exit 2 via
:mod:`bcast.cli`).
"""
from __future__ import annotations

import json
import warnings

import numpy as np

from bcast.jsonio import to_jsonable
from bcast.errors import InputError
from bcast.cli.options import (
    add_controller_options,
    add_gain_options,
    add_perturbation_option,
    add_task_options,
    component_options_from_args,
    gains_from_args,
    gains_note,
    gains_spec_from_args,
    nonnegative_int,
    perturbation_from_args,
    positive_int,
    task_from_args,
)

C2_DEFAULT_RUNS = 10
C2_DEFAULT_ITERS = 2000
C2_MAX_RECORDED = 2**23  # recorded position elements (64 MiB) above which only final positions are kept


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "check",
        help="check Theorem 1's conditions C1-C5 (holds / fails / unknown, with method and witness)",
        description="Check Theorem 1's conditions C1-C5 for a task J, gains a(k), c(k) and the perturbation "
        "beta.  'holds' only with a proof; numerical samples alone give 'unknown'; a counterexample gives "
        "'fails' with a witness.  Exit code 0 whenever the check ran.",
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
    parser.add_argument("--runs", type=positive_int, default=C2_DEFAULT_RUNS,
                        help=f"C2 simulation runs (default {C2_DEFAULT_RUNS})")
    parser.add_argument("--iters", type=positive_int, default=C2_DEFAULT_ITERS,
                        help=f"C2 simulation steps K (default {C2_DEFAULT_ITERS})")
    parser.add_argument("--seed", type=nonnegative_int, default=0, help="C2 simulation seed (default 0)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    parser.set_defaults(func=run)


def _c2_evidence(args, task, gains, perturbation):
    """Simulate the chosen controller and turn the result into C2 evidence (or None)."""
    options = component_options_from_args(args)
    if args.c2_controller is None:
        if options:
            given = ", ".join("--" + name.replace("_", "-") for name in options)
            raise InputError(f"{given} needs --c2-controller")
        return None
    from bcast.evidence import c2_evidence_from_simulation
    from bcast.sim.engine import simulate
    from bcast.evidence import c2_evidence_from_simulation

    result = simulate(
        task,
        controller=args.c2_controller,
        gains=gains,
        perturbation=perturbation,
        runs=args.runs,
        iters=args.iters,
        seed=args.seed,
        record_ahat=False,
        # every step's positions for max |x(k)|, unless that would be large (then final positions only)
        record_positions=args.runs * (args.iters + 1) * task.N * task.n <= C2_MAX_RECORDED,
        **options,
    )
    return c2_evidence_from_simulation(result)


def _jsonable(value):
    return to_jsonable(value)


def _gains_summary(args, gains, task) -> dict:
    overridden = args.a_expr is not None and args.c_expr is not None
    spec = None if overridden else gains_spec_from_args(args, task)
    note = gains_note(args, task)
    out = {"spec": spec, "default": note, "paper_default": note is not None and task.family.defaults_from_paper}
    for name, schedule in (("a", gains.a), ("c", gains.c)):
        out[name] = {"kind": getattr(schedule, "kind", None), **dict(getattr(schedule, "spec", {}) or {})}
    if args.a_expr is not None:
        out["a_expr"] = args.a_expr
    if args.c_expr is not None:
        out["c_expr"] = args.c_expr
    return out


def _table(report: dict) -> str:
    task = report["task"]
    lines = [
        f"task: {task['name']} (N={task['N']}, n={task['n']})"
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


def _domain(box, m: int) -> str:
    """``R^{nN}``, or the normalised box as ``[LO, HI]^m`` (one interval per coordinate otherwise)."""
    if box is None:
        return "R^{nN}"
    lower, upper = box
    if np.all(lower == lower[0]) and np.all(upper == upper[0]):
        return f"[{lower[0]:g}, {upper[0]:g}]^{m}"
    return " x ".join(f"[{lo:g}, {hi:g}]" for lo, hi in zip(lower, upper))


def run(args) -> int:
    from bcast.theory.conditions import check_all, normalise_box, require_checkable

    task = task_from_args(args)
    require_checkable(task)  # before any simulation: C1/C3 need J symbolically, or as a sum of terms
    gains = gains_from_args(args, task)
    perturbation = perturbation_from_args(args)
    box = normalise_box(args.box, task.N * task.n)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")  # numeric/sympy warnings are data here, never output
        evidence = _c2_evidence(args, task, gains, perturbation)
        results = check_all(task, gains, perturbation, box=box, c2_evidence=evidence)
    report = {
        "task": task.describe(),
        "gains": _gains_summary(args, gains, task),
        "perturbation": perturbation.name,
        "box": args.box,
        "conditions": {name: result.to_dict() for name, result in results.items()},
    }
    report = _jsonable(report)
    if args.json:
        print(json.dumps(report, allow_nan=False))
    else:
        print(_table({**report, "domain": _domain(box, task.N * task.n)}))
    return 0
