"""``bcast bench``: speed and memory of the engines, measured within one run (:mod:`bcast.sim.bench`)."""
from __future__ import annotations

import json
import sys

from bcast.cli.options import positive_int, require_memory

#: Peak memory of ``bench --quick`` and of the full bench, rounded up from the measured peak
#: resident sizes (165 MiB and 717 MiB on the 2-core reference machine): checked upfront.
BENCH_PEAK_BYTES = {True: 256 * 2**20, False: 1024 * 2**20}


NAME = "bench"
HELP = "measure engine speed and memory as ratios/medians within one run"


def register(subparsers) -> None:
    b = subparsers.add_parser(
        "bench",
        help=HELP,
        description="Every throughput figure is a ratio to a plain scalar Python loop timed in the same run: "
        "the engine alone and the whole bcast simulate process (start-up and JIT included), start-up time, "
        "role assignment, a 10,000-robot swarm, peak memory for 10,000 runs, bcast repro and bcast check.",
    )
    b.add_argument("--quick", action="store_true",
                   help="small sizes (seconds, not minutes); the full-size targets are then not judged")
    b.add_argument("--repeats", type=positive_int, default=3, help="repeats per timing (median)")
    b.add_argument("--json", action="store_true", help="print the results as JSON")
    b.set_defaults(func=run_bench)


def run_bench(args) -> int:
    require_memory(BENCH_PEAK_BYTES[bool(args.quick)], "bcast bench" + (" --quick" if args.quick else ""),
                   "free some memory" + ("" if args.quick else ", or run bench --quick"))
    from bcast.sim.bench import STEPS, format_table, run_all
    from bcast.sim.progress import StepProgress

    with StepProgress(STEPS, "bench", lines=not args.json) as progress:  # a bar only on a terminal
        results = run_all(quick=args.quick, repeats=args.repeats, progress=progress)
    if args.json:
        print(json.dumps(results))
    else:
        print(format_table(results))
    return 0


