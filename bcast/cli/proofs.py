"""``bcast proofs``: check every claim of the proof of Theorem 1 for one task and gains.

    bcast proofs (--task NAME | --task-expr EXPR) [--gains ...] [--e E] [--perturbation NAME]
                 [--runs R] [--iters K] [--seed S] [--budget SECONDS] [--require CLAIMS] [--json]

The claims are checked on trajectories of the modified controller (eqs. (3),
(7), (8)), the one Theorem 1 is about, so there is no ``--controller``.
``--json`` prints exactly one object ``{"claims": {name: Verdict.to_dict()}}``
(name, verdict, method, detail, statement, checks, witness, corrected, data; see
:mod:`bcast.theory.verdicts`), the claims in the order of
:data:`bcast.proofs_checks.claims.CLAIMS`; the default is a readable table after
a line naming the task as written.  ``--require CLAIM,...`` is a CI gate with the
exit codes of ``bcast check``.  The work is one call, :func:`bcast.api.proofs`.
"""
from __future__ import annotations

import sys
import textwrap

from bcast.api import parameters
from bcast.api.rendering import short_label
from bcast.cli.options import (
    EXIT_CODES_HELP,
    add_budget_option,
    add_controller_options,
    add_gain_options,
    add_perturbation_option,
    add_require_options,
    add_run_options,
    add_task_options,
    gains_from_args,
    required_names,
    task_from_args,
)

DETAIL_WIDTH = 100


NAME = "proofs"
HELP = "check each claim of the proof of Theorem 1 (eqs. (13)-(20), (3A)) on trajectories and drawn states"


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "proofs",
        help=HELP,
        description="Check the proof of Theorem 1 claim by claim, literally as printed: holds (proof), "
        "fails (witness) or unknown (sampled only), with corrected statements where a claim fails.  The "
        "trajectories are of Theorem 1's modified controller (the standard one is run for 'instability').",
        epilog=EXIT_CODES_HELP,
    )
    add_task_options(p)
    add_gain_options(p)
    # --e: the modified controller's keyword e, declared (default, validation, help) once in its spec
    add_controller_options(p, option=None, only=("e",))
    add_perturbation_option(p)
    add_run_options(p, parameters.proof_defaults(), runs="simulated runs", iters="steps K per run",
                    seed="seed of the random streams", min_iters=1)
    add_require_options(p, parameters.claim_names(), "claim")
    add_budget_option(p, "a claim it ends is 'unknown (budget: ...)'")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.set_defaults(func=run)


def run(args) -> int:
    from bcast.cli import started
    from bcast.api import budget, proofs

    names = parameters.claim_names()
    required = required_names(args, names, "claim")
    with budget(args.budget, started=started()):  # parsing the expression is a symbolic step too
        task = task_from_args(args)
        report = proofs(task, gains=gains_from_args(args, task), e=args.e, perturbation=args.perturbation,
                        runs=args.runs, iters=args.iters, seed=args.seed, budget=args.budget)
    gate = report.gate_lines(required, allow_unknown=args.allow_unknown) if required else []
    for line in gate:
        print(line, file=sys.stderr if args.json else sys.stdout)
    if args.json:
        print(report.to_json())
    else:
        if gate:
            print()
        print(f"task: {short_label(task.label)} (N={task.N}, n={task.n}{f'; {task.sizes_from}' if task.sizes_from else ''}), "
              f"the modified controller, {args.runs} runs of {args.iters} steps, seed {args.seed}")
        print(render_table(report.verdicts))
    return report.exit_code(required, allow_unknown=args.allow_unknown) if required else 0


def render_table(results) -> str:
    """One block per claim: name, verdict, method, wrapped detail, sub-checks, corrected statement."""
    lines = [f"{'claim':<18} {'verdict':<8} method", "-" * 78]
    for name, result in results.items():
        lines.append(f"{name:<18} {result.verdict:<8} {result.method}")
        for chunk in textwrap.wrap(result.detail, DETAIL_WIDTH):
            lines.append(f"    {chunk}")
        for sub in result.checks:
            lines += textwrap.wrap(f"{sub.name} [{sub.verdict}]: {sub.detail}", DETAIL_WIDTH + 4,
                                   initial_indent="    - ", subsequent_indent="      ")
        if result.corrected is not None:
            text = f"corrected [{result.corrected.verdict}]: {result.corrected.statement}"
            for chunk in textwrap.wrap(text, DETAIL_WIDTH):
                lines.append(f"    {chunk}")
    return "\n".join(lines)
