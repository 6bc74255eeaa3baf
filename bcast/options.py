"""Shared CLI options, spelled once, and their parsing into theory/ objects.

Every subcommand that takes a task, gains or a perturbation uses these
helpers, so `--task`, `--gains`, `--perturbation` mean the same everywhere.
"""
from __future__ import annotations

import argparse

from bcast.errors import InputError

DEFAULT_GAINS_HELP = (
    "paired power-law gains, eq. a(k)=a0/(k/2+1+av)^ap, c(k)=c0/(k/2+1)^cp "
    "(Table 1 defaults: a0=2.1,av=150,ap=1.55,c0=6,cp=0.86)"
)


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def nonnegative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}")
    return value


def finite_float(text: str) -> float:
    import math

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def positive_float(text: str) -> float:
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return value


def add_task_options(parser: argparse.ArgumentParser, *, required: bool = True) -> None:
    from theory.tasks import TASK_NAMES

    group = parser.add_mutually_exclusive_group(required=required)
    group.add_argument("--task", choices=TASK_NAMES, help="built-in task")
    group.add_argument(
        "--task-expr",
        metavar="EXPR",
        help="user cost J over symbols x_<i>_<d> (robot i=1..N, coordinate d=1..n), "
        "e.g. '(x_1_1-3)**2 + (x_1_2+1)**2'",
    )
    parser.add_argument("--N", type=positive_int, default=None, help="number of robots")
    parser.add_argument("--n", type=positive_int, default=None, help="dimensions per robot")


def infer_sizes(text: str) -> tuple[int, int]:
    """Smallest (N, n) that covers every ``x_<i>_<d>`` named in ``text``.

    A plain scan of the names; the expression itself is parsed (and any bad
    name refused) by :func:`theory.parser.parse_expression` afterwards.
    """
    import re

    pairs = [(int(i), int(d)) for i, d in re.findall(r"(?<![A-Za-z0-9_])x_([0-9]{1,6})_([0-9]{1,6})(?![A-Za-z0-9_])", text)]
    if not pairs:
        return 1, 1
    return max(1, max(i for i, _ in pairs)), max(1, max(d for _, d in pairs))


def task_from_args(args):
    """The task named by --task, or built from --task-expr; N and n default to the
    smallest sizes covering the symbols the expression uses."""
    from theory.tasks import make_task, task_from_expression

    if getattr(args, "task_expr", None) is not None:
        inferred_N, inferred_n = infer_sizes(args.task_expr)
        N = args.N if args.N is not None else inferred_N
        n = args.n if args.n is not None else inferred_n
        return task_from_expression(args.task_expr, N=N, n=n)
    return make_task(args.task, N=args.N, n=args.n)


def add_gain_options(parser: argparse.ArgumentParser, *, default: str | None = None) -> None:
    parser.add_argument(
        "--gains",
        metavar="a0=..,av=..,ap=..,c0=..,cp=..",
        default=default,
        help=DEFAULT_GAINS_HELP,
    )
    parser.add_argument("--a-expr", metavar="EXPR", help="a(k) as an expression in k (overrides --gains a)")
    parser.add_argument("--c-expr", metavar="EXPR", help="c(k) as an expression in k (overrides --gains c)")


def gains_from_args(args, *, default=None):
    """Gains from --gains / --a-expr / --c-expr; `default` is a gains spec string."""
    from theory.gains import ExpressionSchedule, Gains, parse_gains

    spec = args.gains if args.gains is not None else default
    if spec is None and (args.a_expr is None or args.c_expr is None):
        raise InputError("give --gains a0=..,av=..,ap=..,c0=..,cp=.. or both --a-expr and --c-expr")
    base = parse_gains(spec) if spec is not None else None
    a = ExpressionSchedule(args.a_expr) if args.a_expr is not None else base.a
    c = ExpressionSchedule(args.c_expr) if args.c_expr is not None else base.c
    return Gains(a, c)


def add_perturbation_option(parser: argparse.ArgumentParser) -> None:
    from theory.perturbations import PERTURBATION_NAMES

    parser.add_argument(
        "--perturbation",
        choices=PERTURBATION_NAMES,
        default="bernoulli",
        help="distribution of beta_ij (C5); the paper's is bernoulli (±1)",
    )


def perturbation_from_args(args):
    from theory.perturbations import make_perturbation

    return make_perturbation(args.perturbation)
