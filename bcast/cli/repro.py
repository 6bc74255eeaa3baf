"""``bcast repro --out DIR [--quick] [--seed S] [--format F]``: reproduce the paper's numbers.

Writes DIR/report.md (readable on its own, figures embedded), DIR/tables.json
(the same numbers for machines) and DIR/fig4.<format> .. fig9.<format>.  The same
seed gives an identical tables.json.  The work is one call, :func:`bcast.api.repro`,
which checks the destination and the memory before computing.
"""
from __future__ import annotations

import time

from bcast.cli.options import add_format_option, add_out_option, nonnegative_int

NAME = "repro"
HELP = "regenerate the paper's figures and tables beside its printed values"


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "repro",
        help=HELP,
        description="Regenerate every numerical result of the paper (Figs 4-9, Tables 2-3), the "
        "conditions C1-C5 of every printed gain set and the proof checks, each beside the paper's "
        "printed value with a verdict on agreement.",
    )
    add_out_option(parser, "report.md, tables.json and fig4-fig9", required=True)
    parser.add_argument("--quick", action="store_true",
                        help="small run counts (seconds; for tests), same experiments")
    parser.add_argument("--seed", type=nonnegative_int, default=0, help="base seed (default 0)")
    add_format_option(parser, "fig4-fig9")
    parser.set_defaults(func=run)


def run(args) -> int:
    from bcast.api import repro
    from bcast.api.rendering import table2_counts

    start = time.perf_counter()
    results = repro(args.out, quick=args.quick, seed=args.seed, format=args.format, progress=True)
    counts = table2_counts(results["table2"])
    print(f"wrote {args.out}/report.md, tables.json, fig4-fig9.{args.format} in {time.perf_counter() - start:.1f} s; "
          f"Table 2: {counts['cost_curve']} of {counts['cells']} cells agree with the paper by the cost curve "
          f"({counts['role_assignment']} by the role assignment)")
    return 0
