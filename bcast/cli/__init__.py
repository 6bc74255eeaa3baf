"""The ``bcast`` console command: one entry point, one subcommand per job.

The command-line layer sits on top of every package.  Each subcommand is one
module of :mod:`bcast.cli` listed in :data:`SUBCOMMAND_MODULES`, with a
``register(subparsers)`` function; ``main`` only dispatches and turns
:class:`bcast.errors.InputError` into one line on stderr and exit code 2.  A
subcommand module that fails to import is an internal error (exit 1, one
line), never a quietly missing subcommand.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings

from bcast.errors import EXIT_BAD_INPUT, InputError

EXIT_INTERNAL_ERROR = 1

#: The subcommand modules, in the order ``bcast --help`` lists them; each defines register(subparsers).
SUBCOMMAND_MODULES = (
    "bcast.cli.check",
    "bcast.cli.simulate",
    "bcast.cli.bench",
    "bcast.cli.proofs",
    "bcast.cli.repro",
    "bcast.cli.sweep",
    "bcast.cli.design",
)


class OneLineParser(argparse.ArgumentParser):
    """argparse that reports bad usage as one line and exit code 2."""

    def error(self, message):  # noqa: D401 - argparse API
        raise InputError(message)


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="bcast",
        description="Broadcast control of multi-robot systems: check Theorem 1's "
        "conditions, simulate, check the proof, reproduce the paper.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    sub.required = True
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        with warnings.catch_warnings():
            # Divergence is a result: numeric warnings never reach the user.
            warnings.simplefilter("ignore", RuntimeWarning)
            code = args.func(args)
    except InputError as exc:
        print(f"bcast: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("bcast: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug, not bad input: still one line, unless debugging
        if os.environ.get("BCAST_DEBUG"):
            raise
        message = " ".join(str(exc).split())[:300]
        print(
            f"bcast: internal error: {type(exc).__name__}: {message} "
            "(a bug; rerun with BCAST_DEBUG=1 for the traceback)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL_ERROR
    return int(code or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
