"""Shared CLI options, spelled once, and their parsing into theory/ objects.

Every subcommand that takes a task, gains or a perturbation uses these
helpers, so `--task`, `--gains`, `--perturbation` mean the same everywhere.
"""
from __future__ import annotations

import argparse

from bcast.errors import InputError

GAINS_FORM_HELP = (
    "paired power-law gains a(k) = a0/(k//2+1+av)**ap, c(k) = c0/(k//2+1)**cp (Table 1's form). "
)


def default_gains_help() -> str:
    """--gains' help: the form, and each task family's default (read from the families)."""
    from bcast.theory.gains import gains_spec_string
    from bcast.theory.tasks import EXPRESSION_FAMILY, FAMILIES

    builtins = "; ".join(f"{family.name} {gains_spec_string(family.default_gains)}" for family in FAMILIES.values())
    user = gains_spec_string(EXPRESSION_FAMILY.default_gains)
    return GAINS_FORM_HELP + f"Default: the task's: {builtins}; --task-expr {user}"


def _expression_hint(option: str) -> str:
    return f"; a value starting with '-' needs the '=' form, e.g. {option}=-1/(k+1)"


EXIT_CODES_HELP = (
    "exit codes: 0 every required verdict holds (or nothing is required); 1 internal error; 2 bad input; "
    "3 a required verdict fails; 4 a required verdict is unknown and --allow-unknown is not given"
)


def add_require_options(parser, names, kind: str) -> None:
    """``--require NAME,...`` (a CI gate over the registered ``names``) and ``--allow-unknown``."""
    parser.add_argument("--require", metavar="NAMES", default=None,
                        help=f"a CI gate: each {kind} named here ({', '.join(names)}; 'all' for every one) must "
                        "hold, else the exit code is 3 (fails) or 4 (unknown); the unmet ones are named first, "
                        "one line each, with their witness")
    parser.add_argument("--allow-unknown", action="store_true",
                        help="with --require: accept 'unknown' as well as 'holds' (exit 0 unless one fails)")


def required_names(args, names, kind: str) -> list:
    """The names of ``--require`` (all of ``names`` for 'all'); InputError for an unknown one."""
    if args.require is None:
        if args.allow_unknown:
            raise InputError("--allow-unknown needs --require")
        return []
    wanted = [part.strip() for part in args.require.split(",") if part.strip()]
    if wanted == ["all"]:
        return list(names)
    unknown = [name for name in wanted if name not in names]
    if unknown or not wanted:
        raise InputError(f"--require: unknown {kind} {(unknown or [args.require])[0]!r}; choose from "
                         f"{', '.join(names)} (or 'all')")
    return wanted


def default_gains_spec(task) -> str:
    """The task's default gains as ``--gains`` text (its family's: the paper's for the paper's tasks)."""
    from bcast.theory.gains import gains_spec_string

    return gains_spec_string(task.family.default_gains)


def _integer_at_least(minimum: int, what: str):
    """An argparse type: an integer >= ``minimum`` (``what`` names it in the error)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return value

    return parse


positive_int = _integer_at_least(1, "a positive integer")
nonnegative_int = _integer_at_least(0, "a non-negative integer")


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


def signature_defaults(function, names) -> dict:
    """``{name: default}`` of ``function``'s keyword parameters ``names``: a command's defaults taken
    from the Python function it calls, so that the two cannot differ."""
    import inspect

    parameters = inspect.signature(function).parameters
    return {name: parameters[name].default for name in names}


def add_run_options(parser: argparse.ArgumentParser, defaults: dict, *, runs: str | None = None, iters: str,
                    seed: str, min_iters: int = 0) -> None:
    """``--runs`` (if ``runs``, its help), ``--iters`` and ``--seed`` with their help texts and the defaults
    ``defaults`` (named in each help); ``--iters`` is at least ``min_iters`` (0 or 1)."""
    if runs is not None:
        parser.add_argument("--runs", type=positive_int, default=defaults["runs"],
                            help=f"{runs} (default {defaults['runs']})")
    parser.add_argument("--iters", type=positive_int if min_iters >= 1 else nonnegative_int,
                        default=defaults["iters"], help=f"{iters} (default {defaults['iters']})")
    parser.add_argument("--seed", type=nonnegative_int, default=defaults["seed"],
                        help=f"{seed} (default {defaults['seed']})")


def positive_bound(text: str) -> float:
    """A divergence bound: a number > 0, or inf (never diverge on size)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0 (or inf), got {text!r}") from None
    if not value > 0:  # refuses nan too
        raise argparse.ArgumentTypeError(f"expected a number > 0 (or inf), got {text!r}")
    return value


def add_bound_option(parser: argparse.ArgumentParser, default) -> None:
    """``--bound B``: a run diverges when max |x_ij| exceeds B; ``default`` the option's value when not given
    (the engine's bound, or None where the callee fills it in)."""
    from bcast.sim.config import DEFAULTS

    parser.add_argument("--bound", type=positive_bound, default=default,
                        help=f"a run diverges at the first k with max |x_ij(k)| > BOUND or a non-finite J "
                        f"(default {DEFAULTS['bound']:g}; inf: only non-finite values)")


def add_budget_option(parser: argparse.ArgumentParser) -> None:
    """``--budget SECONDS``: the time budget of every symbolic step (bcast.theory.budget)."""
    from bcast.theory.budget import DEFAULT_BUDGET, DEFAULT_STEP_SECONDS

    parser.add_argument(
        "--budget", metavar="SECONDS", type=positive_float, default=None,
        help=f"time budget of each symbolic step (simplify, solve, derivative, interval bisection, series test; "
        f"default {DEFAULT_STEP_SECONDS:g} s); parsing an expression gets half of it and each condition as a whole "
        f"{DEFAULT_BUDGET.condition / DEFAULT_STEP_SECONDS:g} times it.  A step that runs out gives 'unknown "
        "(budget: ...)', never a hang",
    )


def budget_from_args(args):
    """The :class:`bcast.theory.budget.Budget` of ``--budget`` (the default budget when not given)."""
    from bcast.theory.budget import DEFAULT_BUDGET, budget_for

    seconds = getattr(args, "budget", None)
    return DEFAULT_BUDGET if seconds is None else budget_for(seconds)


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux MemAvailable), or None where unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def require_memory(needed: int, what: str, advice: str) -> None:
    """InputError (one line) when ``needed`` bytes exceed the memory available now; silent where unknown.

    For the fixed-size commands (bench, repro), whose every simulation is also inside
    bcast.sim.config's limits: they are refused upfront on a machine that cannot hold them.
    """
    available = available_memory()
    if available is not None and needed > available:
        raise InputError(f"{what} needs about {needed / 2**20:.0f} MiB of memory, but only "
                         f"{available / 2**20:.0f} MiB are available; {advice}")


def add_task_options(parser: argparse.ArgumentParser, *, required: bool = True) -> None:
    from bcast.theory.tasks import TASK_NAMES

    group = parser.add_mutually_exclusive_group(required=required)
    group.add_argument("--task", choices=TASK_NAMES, help="built-in task")
    group.add_argument(
        "--task-expr",
        metavar="EXPR",
        help="user cost J over symbols x_<i>_<d> (robot i=1..N, coordinate d=1..n), "
        "e.g. '(x_1_1-3)**2 + (x_1_2+1)**2'",
    )
    parser.add_argument("--N", type=positive_int, default=None, help="number of robots")
    parser.add_argument("--n", type=positive_int, default=None, metavar="n", help="dimensions per robot")
    parser.add_argument(
        "--x0",
        metavar="X",
        default=None,
        help="initial positions x(0), robot by robot: 'x11,x12;x21,x22;...' (N groups of n numbers). "
        "Default: Table 1's for the built-in tasks at N=6, n=2; the origin for --task-expr",
    )


def task_from_args(args):
    """The task named by --task, or built from --task-expr (:func:`bcast.api.task`: N and n default
    to the smallest sizes covering the symbols the expression uses, or to --x0's shape)."""
    from bcast.api import parse_positions, task

    x0 = None
    if getattr(args, "x0", None) is not None:
        x0 = parse_positions(args.x0, "--x0")
    if getattr(args, "task_expr", None) is not None:
        with option_context("--task-expr"):
            return task(args.task_expr, N=args.N, n=args.n, x0=x0)
    if x0 is None:
        return task(args.task, N=args.N, n=args.n)
    with option_context("--x0"):
        return task(args.task, N=args.N, n=args.n, x0=x0)


class option_context:
    """Prefix an InputError raised inside with the option it came from (several options hold expressions)."""

    def __init__(self, option: str):
        self.option = option

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        if isinstance(exc, InputError) and not str(exc).startswith(self.option):
            raise InputError(f"{self.option}: {exc}") from None
        return False


def add_gain_options(parser: argparse.ArgumentParser, *, default: str | None = None) -> None:
    parser.add_argument(
        "--gains",
        metavar="a0=..,av=..,ap=..,c0=..,cp=..",
        default=default,
        help=default_gains_help(),
    )
    parser.add_argument(
        "--a-expr", metavar="EXPR",
        help="a(k) as an expression in k, e.g. '2.1/(k//2+151)**1.55' (// is floor division; "
        "overrides --gains' a)" + _expression_hint("--a-expr"),
    )
    parser.add_argument(
        "--c-expr", metavar="EXPR",
        help="c(k) as an expression in k, e.g. '6/(k//2+1)**0.86' (overrides --gains' c)" + _expression_hint("--c-expr"),
    )


def gains_spec_from_args(args, task) -> str:
    """The --gains text in force: the user's, else the task's default."""
    return args.gains if args.gains is not None else default_gains_spec(task)


def gains_from_args(args, task):
    """Gains from --gains / --a-expr / --c-expr over the task's default."""
    from bcast.theory.gains import ExpressionSchedule, Gains, parse_gains

    base = parse_gains(gains_spec_from_args(args, task))
    with option_context("--a-expr"):
        a = ExpressionSchedule(args.a_expr) if args.a_expr is not None else base.a
    with option_context("--c-expr"):
        c = ExpressionSchedule(args.c_expr) if args.c_expr is not None else base.c
    return Gains(a, c)


def add_perturbation_option(parser: argparse.ArgumentParser) -> None:
    from bcast.theory.perturbations import PERTURBATION_NAMES

    parser.add_argument(
        "--perturbation",
        choices=PERTURBATION_NAMES,
        default="bernoulli",
        help="distribution of beta_ij (C5); the paper's is bernoulli (±1)",
    )


def perturbation_from_args(args):
    from bcast.theory.perturbations import make_perturbation

    return make_perturbation(args.perturbation)


def gains_note(args, task) -> str | None:
    """Where the gains came from when the user did not give them all ("default: Table 1's", ...)."""
    if args.gains is not None or (args.a_expr is not None and args.c_expr is not None):
        return None
    which = "" if args.a_expr is None and args.c_expr is None else (" c" if args.a_expr is not None else " a")
    return f"default{which}: {task.family.defaults_source}"


# ---------------------------------------------------------------- controllers and feedback


def _cli_type(keyword):
    """The argparse type of a controller/feedback keyword: numbers must be finite on the CLI."""
    return finite_float if keyword.cli_type is float else keyword.cli_type


def _keyword_help(keyword, owners, kind) -> str:
    return f"{keyword.help}; {' / '.join(owners)} {kind} only; default: {keyword.default_help}"


def add_controller_options(parser, *, option: str = "--controller", default=None, dest: str = "controller",
                           purpose: str = "the local controller") -> None:
    """``--controller`` (or ``option``) with the registered names, and every controller keyword once.

    ``default=None`` makes the option optional with no controller chosen (``bcast check``'s C2 evidence).
    """
    from bcast.sim.controllers import CONTROLLERS

    names = "; ".join(f"{spec.name} = {spec.help}" for spec in CONTROLLERS.values())
    shown = f" (default {default})" if default is not None else ""
    parser.add_argument(option, dest=dest, choices=CONTROLLERS.names, default=default,
                        help=f"{purpose}{shown}: {names}")
    _add_keywords(parser, CONTROLLERS, "controller")


def _add_keywords(parser, registry, kind: str) -> None:
    """Each keyword of the components in ``registry`` once, as ``--name``, with its owners named in its help."""
    from bcast.sim.config import component_keywords

    for name, (keyword, owners) in component_keywords().items():
        if owners[0] in registry:
            parser.add_argument(keyword.option, dest=name, type=_cli_type(keyword), choices=keyword.choices,
                                metavar=keyword.metavar, default=None, help=_keyword_help(keyword, owners, kind))


def add_feedback_options(parser) -> None:
    """``--feedback`` with the registered f of eq. (5), and each feedback's keywords once."""
    from bcast.sim.config import DEFAULTS
    from bcast.sim.feedback import FEEDBACKS

    names = "; ".join(f"{spec.name}: {spec.help}" for spec in FEEDBACKS.values())
    parser.add_argument("--feedback", choices=FEEDBACKS.names, default=DEFAULTS["feedback"],
                        help=f"the global controller's f of eq. (5) (default {DEFAULTS['feedback']}): {names}")
    _add_keywords(parser, FEEDBACKS, "feedback")


def component_options_from_args(args) -> dict:
    """The controller and feedback keywords the user gave, ``{name: value}`` (absent ones left out)."""
    from bcast.sim.config import component_keywords

    return {name: getattr(args, name) for name in component_keywords()
            if getattr(args, name, None) is not None}


def defaulted_notes(config, given: dict) -> dict:
    """``{keyword: "default: ..."}`` for the chosen controller's keywords the user did not give."""
    from bcast.sim.controllers import DefaultContext

    context = DefaultContext(config.task, config.gains)
    return {kw.name: f"default: {kw.source(context)}" for kw in config.spec.keywords if kw.name not in given}


def add_backend_option(parser, *, unset_default: bool = False) -> None:
    """``--backend`` (auto, numba, numpy): the batched engine's backend (:func:`bcast.sim.engine.choose_backend`).

    ``unset_default``: the option's value is None unless given (its help still names the default), for a
    command that must tell whether it was given.
    """
    from bcast.sim.config import BACKENDS, DEFAULTS

    parser.add_argument("--backend", choices=BACKENDS, default=None if unset_default else DEFAULTS["backend"],
                        help=f"the engine's backend (default {DEFAULTS['backend']}): numba = compiled kernels, "
                        "parallel over runs; numpy = the portable path; auto = by cost: numpy while that is cheaper "
                        "than compiling (first use) or loading the kernel, then numba; the same results either "
                        "way (the JSON config names the one that ran, and why)")
