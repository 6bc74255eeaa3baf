"""``bcast warmup [--all] [--workers N] [--json]``: compile the numba kernels ahead (:func:`bcast.api.warmup`)."""
from __future__ import annotations

import json
import sys

from bcast.cli.options import positive_int

NAME = "warmup"
HELP = "compile the numba kernels now (once per install: for CI images and containers)"


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "warmup",
        help=HELP,
        description="A kernel compiles on its first use (seconds) and numba caches it. This compiles, "
        "ahead, the kernels the cache does not hold yet: every task's cost with the Bernoulli law and "
        "the identity feedback (every controller and limit runs on these, and bcast repro needs no "
        "other), or with --all also the kernels of the other perturbation laws and feedbacks.",
    )
    parser.add_argument("--all", action="store_true", dest="everything",
                        help="also the kernels of the other perturbation laws and feedbacks (16 in all)")
    parser.add_argument("--workers", type=positive_int, default=None, metavar="N",
                        help="compile in N processes at once (default: the cores available)")
    parser.add_argument("--json", action="store_true", help="print the kernels and their times as JSON")
    parser.set_defaults(func=run)


def run(args) -> int:
    from bcast.api import warmup

    say = None if args.json else (lambda line: print(line, file=sys.stderr, flush=True))
    done = warmup(everything=args.everything, workers=args.workers, log=say)
    if args.json:
        print(json.dumps({key: done[key] for key in ("kernels", "compiled", "seconds")}))
    else:
        print(f"{len(done['kernels'])} kernels: {done['compiled']} compiled, {done['cached']} cached already, "
              f"in {done['seconds']:.1f} s")
    return 0
