"""``bcast proofs``: check every claim of the proof of Theorem 1 for one task and gains.

    bcast proofs (--task NAME | --task-expr EXPR) --controller modified --gains ... --e E
                 [--perturbation NAME] [--runs R] [--iters K] [--seed S] [--json]

``--json`` prints exactly one object ``{"claims": {name: Verdict.to_dict()}}``
(name, verdict, method, detail, statement, checks, witness, corrected, data; see
:mod:`bcast.theory.verdicts`), the claims in the order of
:data:`bcast.proofs_checks.claims.CLAIMS`; the default is a readable table.
``--require CLAIM,...`` is a CI gate with the exit codes of ``bcast check``.
"""
from __future__ import annotations

import sys
import textwrap

from bcast.cli.options import (
    add_run_options,
    EXIT_CODES_HELP,
    add_gain_options,
    add_require_options,
    required_names,
    add_budget_option,
    budget_from_args,
    add_perturbation_option,
    add_task_options,
    gains_from_args,
    perturbation_from_args,
    positive_float,
    task_from_args,
)

DETAIL_WIDTH = 100


NAME = "proofs"
HELP = "check each claim of the proof of Theorem 1 (eqs. (13)-(20), (3A)) on trajectories and drawn states"


def register(subparsers) -> None:
    from bcast.proofs_checks.claims import CLAIMS
    from bcast.proofs_checks.run import PROOF_DEFAULTS
    from bcast.theory.tasks import FAMILIES

    p = subparsers.add_parser(
        "proofs",
        help=HELP,
        description="Check the proof of Theorem 1 claim by claim, literally as printed: holds (proof), "
        "fails (witness) or unknown (sampled only), with corrected statements where a claim fails.",
        epilog=EXIT_CODES_HELP,
    )
    add_task_options(p)
    add_gain_options(p)
    defaults = ", ".join(f"{family.name} {family.default_e:g}" for family in FAMILIES.values()
                         if family.default_e is not None)
    p.add_argument("--e", type=positive_float, default=None,
                   help=f"saturation level e of gamma, eq. (7), of Theorem 1's modified controller (the standard "
                   f"one is run for 'instability'); default: the task's ({defaults})")
    add_perturbation_option(p)
    add_run_options(p, PROOF_DEFAULTS, runs="simulated runs", iters="steps K per run", seed="seed of the random "
                    "streams", min_iters=1)
    add_require_options(p, CLAIMS.names, "claim")
    add_budget_option(p)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.set_defaults(func=run)


def run(args) -> int:
    from bcast.theory.budget import use_budget

    with use_budget(budget_from_args(args)):
        return _run(args)


def _run(args) -> int:
    from bcast.api import proofs
    from bcast.proofs_checks.claims import CLAIMS

    required = required_names(args, CLAIMS.names, "claim")
    task = task_from_args(args)
    report = proofs(task, gains=gains_from_args(args, task), e=args.e, perturbation=perturbation_from_args(args),
                    runs=args.runs, iters=args.iters, seed=args.seed)
    gate = report.gate_lines(required, allow_unknown=args.allow_unknown) if required else []
    for line in gate:
        print(line, file=sys.stderr if args.json else sys.stdout)
    if args.json:
        print(report.to_json())
    else:
        if gate:
            print()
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
