"""``bcast bench``: speed and memory of the engines, measured within one run (:func:`bcast.api.bench`)."""
from __future__ import annotations

import json

from bcast.cli.options import positive_int

NAME = "bench"
HELP = "measure engine speed and memory as ratios/medians within one run"


def register(subparsers) -> None:
    b = subparsers.add_parser(
        "bench",
        help=HELP,
        description="Every throughput figure is a ratio to a plain scalar Python loop timed in the same run: "
        "the engine alone and the whole bcast simulate process (start-up and JIT included), start-up time, "
        "role assignment, a 10,000-robot swarm, peak memory for 10,000 runs, bcast repro, bcast check, and "
        "the first run with a cold numba cache beside the warm one.",
    )
    b.add_argument("--quick", action="store_true",
                   help="small sizes (seconds, not minutes); the full-size targets are then not judged")
    from bcast.api.tools import BENCH_REPEATS

    b.add_argument("--repeats", type=positive_int, default=None,
                   help=f"repeats per timing (median; default {BENCH_REPEATS})")
    b.add_argument("--json", action="store_true", help="print the results as JSON")
    b.set_defaults(func=run)


def run(args) -> int:
    from bcast.api import bench
    from bcast.api.rendering import bench_table

    results = bench(quick=args.quick, repeats=args.repeats, progress=True, lines=not args.json)
    print(json.dumps(results) if args.json else bench_table(results))
    return 0
