"""The ``bcast`` console command: one entry point, one subcommand per job.

The command-line layer sits on top of every package.  Each subcommand is one
module of :mod:`bcast.cli` listed in :data:`SUBCOMMAND_MODULES`, with a
``register(subparsers)`` function; ``main`` only dispatches and turns
:class:`bcast.errors.InputError` into one line on stderr and exit code 2.  A
subcommand module that fails to import is an internal error (exit 1, one
line), never a quietly missing subcommand.
"""
import _signal  # the C module: ``signal`` builds its enums first, milliseconds of an unguarded window
import os  # already loaded by the interpreter's site
import sys
import time


def _interrupted_while_starting(signum, frame):  # pragma: no cover - exercised by a subprocess test
    os.write(2, b"bcast: interrupted\n")
    os._exit(130)


def _launched_as_command() -> bool:
    """Whether this process is the bcast command: its script, or ``python -m bcast`` / ``-m bcast.cli``
    (whose package imports run while sys.argv[0] is still "-m"), never another program that imports
    bcast.cli (``python -m pytest``: its argv[0] is a __main__.py too)."""
    if os.path.basename(sys.argv[0] if sys.argv else "") == "bcast":
        return True
    launched = iter(getattr(sys, "orig_argv", [])[1:])
    for word in launched:  # the interpreter's own options come first
        if word == "-m":
            return next(launched, None) in ("bcast", "bcast.cli")
        if word in ("-X", "-W"):
            next(launched, None)  # the option's value
        elif word == "-c" or not word.startswith("-"):
            return False
    return False


# Ctrl-C while the command is still importing ends quietly, like Ctrl-C later on; only when
# this process is the bcast command (importing bcast.cli from Python changes nothing).  Nothing
# is imported before the handler is in place: the annotations below need no __future__ import.
_AS_COMMAND = _launched_as_command() and _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler
if _AS_COMMAND:
    _signal.signal(_signal.SIGINT, _interrupted_while_starting)

import signal  # noqa: E402
import argparse  # noqa: E402
import importlib  # noqa: E402
import warnings  # noqa: E402

from bcast.errors import EXIT_BAD_INPUT, EXIT_INTERNAL_ERROR, InputError  # noqa: E402

#: The subcommand modules, in the order ``bcast --help`` lists them; each defines NAME, HELP (one line)
#: and register(subparsers).  Only the chosen subcommand is registered in full, so its start-up
#: never pays for another's imports (``bcast simulate`` never imports sympy).
SUBCOMMAND_MODULES = (
    "bcast.cli.check",
    "bcast.cli.verify",
    "bcast.cli.simulate",
    "bcast.cli.compare",
    "bcast.cli.bench",
    "bcast.cli.proofs",
    "bcast.cli.repro",
    "bcast.cli.sweep",
    "bcast.cli.design",
    "bcast.cli.warmup",
)


class OneLineParser(argparse.ArgumentParser):
    """argparse that reports bad usage as one line and exit code 2."""

    def error(self, message):  # noqa: D401 - argparse API
        raise InputError(message)


def build_parser(argv=None) -> argparse.ArgumentParser:
    """The parser; with ``argv``, only the subcommand it names is registered in full (the rest as stubs)."""
    parser = OneLineParser(
        prog="bcast",
        description="Broadcast control of multi-robot systems: check Theorem 1's "
        "conditions, simulate, check the proof, reproduce the paper.",
        epilog="exit codes: 0 success; 1 internal error (a bug); 2 bad input; 3 a verdict required with "
        "--require fails; 4 a required verdict is unknown (without --allow-unknown); 130 interrupted; "
        "141 the output pipe was closed",
    )
    from bcast import __version__

    parser.add_argument("--version", action="version", version=f"bcast {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    sub.required = True
    modules = [importlib.import_module(name) for name in SUBCOMMAND_MODULES]
    chosen = next((word for word in argv if not word.startswith("-")), None) if argv is not None else None
    for module in modules:
        if argv is None or module.NAME == chosen:
            module.register(sub)
        else:
            sub.add_parser(module.NAME, help=module.HELP, add_help=False)
    return parser


_SIGINT_SEEN = []  # set by _interrupt: Ctrl-C arrived, whatever exception it became


def _interrupt(signum, frame):
    _SIGINT_SEEN.append(signum)
    raise KeyboardInterrupt


def _interrupted(exc: BaseException) -> bool:
    """Whether Ctrl-C caused ``exc``: it arrived (an import in C turns it into an ImportError with no
    trace of it, e.g. numpy's "PyCapsule_Import could not import module datetime"), or a
    KeyboardInterrupt is in the chain of causes."""
    if _SIGINT_SEEN:
        return True
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def _done(code: int) -> int:
    """The exit code.  The bcast command with numba loaded ends at once (``os._exit``) when its
    output is flushed: the interpreter's teardown of numba's compiler state takes about 0.1 s of
    every such command and writes nothing (every file is closed and every worker ended by then)."""
    if _AS_COMMAND and _ENTRY and "numba" in sys.modules:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        except (OSError, ValueError):  # a closed pipe: the ordinary exit reports it
            return code
        os._exit(code)
    return code


_ENTRY = []  # set while main runs as the program's entry (no argv given: the command line's)


def main(argv=None) -> int:
    if argv is None:
        _ENTRY.append(True)
    return _done(_main(argv))


#: ``time.monotonic()`` when the command's work began (``--budget`` counts from here: its imports too).
_STARTED: list = []


def started() -> float | None:
    """When this command's work began (``time.monotonic()``), or None outside :func:`main`."""
    return _STARTED[-1] if _STARTED else None


def _main(argv=None) -> int:
    _STARTED.append(time.monotonic())
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv == ["--version"]:  # what argparse would print, without importing any subcommand (numpy)
        from bcast import __version__

        print(f"bcast {__version__}")
        return 0
    if _AS_COMMAND:
        signal.signal(signal.SIGINT, _interrupt)  # from here on: KeyboardInterrupt below
    try:
        parser = build_parser(argv)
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
    except BrokenPipeError:
        # The reader went away (``bcast check ... | head -1``): end quietly, as standard tools do.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 128 + signal.SIGPIPE
    except Exception as exc:  # a bug, not bad input: still one line, unless debugging
        if _interrupted(exc):
            # Ctrl-C while a C extension was loading: numpy re-raises it as an ImportError
            print("bcast: interrupted", file=sys.stderr)
            return 130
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
