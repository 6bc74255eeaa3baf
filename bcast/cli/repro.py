"""``bcast repro --out DIR [--quick] [--seed S]``: reproduce the paper's numbers.

Writes DIR/report.md (readable on its own, figures embedded), DIR/tables.json
(the same numbers for machines) and DIR/fig4.png .. fig9.png.  The same seed
gives an identical tables.json.
"""
from __future__ import annotations

import time

from bcast.cli.options import nonnegative_int, require_memory

#: Peak memory of ``repro --quick`` and of the full reproduction, rounded up from the measured
#: peak resident sizes (190 MiB and 353 MiB on the 2-core reference machine): checked upfront.
REPRO_PEAK_BYTES = {True: 256 * 2**20, False: 512 * 2**20}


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
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory (created if missing)")
    parser.add_argument("--quick", action="store_true",
                        help="small run counts (seconds; for tests), same experiments")
    parser.add_argument("--seed", type=nonnegative_int, default=0, help="base seed (default 0)")
    parser.set_defaults(func=run)


def run(args) -> int:
    from bcast.paper_repro.report import table2_counts
    from bcast.paper_repro.run import LOGGED_STEPS, check_out_dir, reproduce
    from bcast.sim.progress import StepProgress

    check_out_dir(args.out)  # the whole destination, before any computing
    require_memory(REPRO_PEAK_BYTES[bool(args.quick)], "bcast repro" + (" --quick" if args.quick else ""),
                   "free some memory" + ("" if args.quick else ", or run repro --quick"))

    start = time.perf_counter()
    with StepProgress(LOGGED_STEPS, "repro") as progress:  # a bar only on a terminal
        results = reproduce(args.out, quick=args.quick, seed=args.seed,
                            log=lambda message: progress(f"bcast repro: {message}"))
    counts = table2_counts(results["table2"])
    print(f"wrote {args.out}/report.md, tables.json, fig4-fig9.png in {time.perf_counter() - start:.1f} s; "
          f"Table 2: {counts['cost_curve']} of {counts['cells']} cells agree with the paper by the cost curve "
          f"({counts['role_assignment']} by the role assignment)")
    return 0
