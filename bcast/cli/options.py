"""Shared CLI options, spelled once, read from the facade's declarations (:mod:`bcast.api.parameters`).

Every subcommand that takes a task, gains or a perturbation uses these helpers,
so ``--task``, ``--gains``, ``--perturbation`` mean the same everywhere.  Their
defaults, validation and help come from the layer that declares them, read
through :mod:`bcast.api.parameters`; this module imports nothing below
:mod:`bcast.api` (``tests/test_layers.py``).  Values are passed to the facade as
given (None when not given), and the facade resolves them.
"""
from __future__ import annotations

import argparse
import textwrap

from bcast.api import parameters
from bcast.errors import InputError


def _expression_hint(option: str) -> str:
    return f"; a value starting with '-' needs the '=' form, e.g. {option}=-1/(k+1)"


EXIT_CODES_HELP = (
    "exit codes: 0 every required verdict holds (or nothing is required); 1 internal error; 2 bad input; "
    "3 a required verdict fails; 4 a required verdict is unknown and --allow-unknown is not given"
)


class ParagraphsHelpFormatter(argparse.HelpFormatter):
    """argparse's formatter, but the description and epilog keep their lines: each line is wrapped on its
    own (a list item ``- ...`` with a hanging indent), so paragraphs and lists stay as written."""

    def _fill_text(self, text, width, indent):
        out = []
        for line in text.splitlines():
            if not line.strip():
                out.append("")
                continue
            lead = line[: len(line) - len(line.lstrip())]
            hang = lead + ("  " if line.lstrip().startswith("- ") else "")
            out.append(textwrap.fill(" ".join(line.split()), width, initial_indent=indent + lead,
                                     subsequent_indent=indent + hang))
        return "\n".join(out)


def add_require_options(parser, names, kind: str, groups=None) -> None:
    """``--require NAME,...`` (a CI gate over the registered ``names`` or a group) and ``--allow-unknown``."""
    groups = groups or {"all": tuple(names)}
    shown = "; ".join(f"'{group}' = {', '.join(members)}" for group, members in groups.items())
    extra = ""
    if "all-decidable" in groups:
        never = [name for name in names if name not in groups["all-decidable"]]
        extra = (f". {', '.join(never)} is always 'unknown' (a property of the closed loop that no check decides), "
                 f"so --require all can never pass; --require all-decidable is the gate for everything a check "
                 "can prove")
    parser.add_argument("--require", metavar="NAMES", default=None,
                        help=f"a CI gate: each {kind} named here ({', '.join(names)}; or a group: {shown}) must "
                        "hold, else the exit code is 3 (fails) or 4 (unknown); the unmet ones are named first, "
                        f"one line each, with their witness{extra}")
    parser.add_argument("--allow-unknown", action="store_true",
                        help="with --require: accept 'unknown' as well as 'holds' (exit 0 unless one fails)")


def required_names(args, names, kind: str, groups=None) -> list:
    """The names of ``--require`` (groups expanded); InputError for an unknown one."""
    groups = groups or {"all": tuple(names)}
    if args.require is None:
        if args.allow_unknown:
            raise InputError("--allow-unknown needs --require")
        return []
    wanted = [part.strip() for part in args.require.split(",") if part.strip()]
    out = []
    for name in wanted:
        for member in groups.get(name, (name,)):
            if member not in names:
                raise InputError(f"--require: unknown {kind} {member!r}; choose from {', '.join(names)} "
                                 f"(or {' / '.join(repr(group) for group in groups)})")
            if member not in out:
                out.append(member)
    if not out:
        raise InputError(f"--require: name at least one {kind}, got {args.require!r}")
    return out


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


def number(text: str) -> float:
    """A number as typed (inf and nan included): its range is validated by the facade, once."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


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


def add_bound_option(parser: argparse.ArgumentParser) -> None:
    """``--bound B``: a run diverges when max |x_ij| exceeds B (validated by the simulation's configuration)."""
    parser.add_argument("--bound", type=number, default=None,
                        help=f"a run diverges at the first k with max |x_ij(k)| > BOUND or a non-finite J "
                        f"(> 0; default {parameters.simulation_defaults()['bound']:g}; inf: only non-finite values)")


def add_threshold_option(parser: argparse.ArgumentParser, *, required: bool = False, extra: str = "") -> None:
    """``--threshold J``: convergence is the first k with J(x(k)) <= threshold (>= 0, validated by the facade)."""
    parser.add_argument("--threshold", type=number, default=None, required=required,
                        help="convergence time = first k with J(x(k)) <= threshold (>= 0; Table 3 uses 5)" + extra)


def add_budget_option(parser: argparse.ArgumentParser, ended: str) -> None:
    """``--budget SECONDS``: the whole command's wall time, and each symbolic step's (bcast.theory.budget)."""
    step, multiple = parameters.budget_defaults()
    overhead = parameters.budget_overhead()
    parser.add_argument(
        "--budget", metavar="SECONDS", type=number, default=None,
        help=f"wall time of the whole command (> 0): it ends within SECONDS plus about {overhead:g} s (start-up and "
        f"output); {ended}.  Each symbolic step also gets at most SECONDS (parsing half of it; without --budget "
        f"{step:g} s each, a condition {multiple:g} times that, and no deadline)",
    )


def require_memory(needed: int, what: str, advice: str) -> None:
    """InputError (one line) when ``needed`` bytes exceed the memory available now (:func:`bcast.api.require_memory`)."""
    from bcast.api import require_memory as require

    require(needed, what, advice)


def add_task_options(parser: argparse.ArgumentParser, *, required: bool = True) -> None:
    group = parser.add_mutually_exclusive_group(required=required)
    group.add_argument("--task", metavar="NAME", help=f"built-in task: {', '.join(parameters.task_names())}")
    group.add_argument(
        "--task-expr",
        metavar="EXPR",
        help="user cost J over symbols x_<i>_<d> (robot i=1..N, coordinate d=1..n), "
        "e.g. '(x_1_1-3)**2 + (x_1_2+1)**2', or with sums: 'sum(i, norm2(x_i - p_i))'; @FILE reads it from "
        "FILE (for texts longer than a command line takes)",
    )
    parser.add_argument("--N", type=positive_int, default=None,
                        help="number of robots (default: --x0's or --targets' shape, else the task's own; "
                        "refused when it disagrees with them)")
    parser.add_argument("--n", type=positive_int, default=None, metavar="n",
                        help="dimensions per robot (default as for --N)")
    parser.add_argument(
        "--x0",
        metavar="X",
        default=None,
        help="initial positions x(0), robot by robot: 'x11,x12;x21,x22;...' (N groups of n numbers; @FILE: from FILE). "
        f"Default for the built-in tasks: {parameters.layout_help()}; for --task-expr the origin "
        "(refused where J is not finite: give --x0 then)",
    )
    parser.add_argument(
        "--targets",
        metavar="P",
        default=None,
        help="target positions p_i, like --x0 ('p11,p12;p21,p22;...' or @FILE); an expression names them p_i "
        "(its targets are none unless given); default for the built-in tasks: the layout of --x0",
    )


#: Characters of an option's @FILE (positions of 10^6 coordinates take about 20 MB): read no further.
MAX_OPTION_FILE_CHARACTERS = 64 * 2**20


def text_or_file(value: str, option: str) -> str:
    """``value``, or the text of the file it names as ``@FILE`` (an unreadable or too long file is an InputError)."""
    if not value.startswith("@"):
        return value
    path = value[1:]
    try:
        with open(path, encoding="utf-8") as handle:
            text = handle.read(MAX_OPTION_FILE_CHARACTERS + 1)
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"{option}: cannot read {path!r}: {getattr(error, 'strerror', None) or error}") from None
    if len(text) > MAX_OPTION_FILE_CHARACTERS:
        raise InputError(f"{option}: {path!r} is longer than {MAX_OPTION_FILE_CHARACTERS} characters")
    return text.strip()


def task_from_args(args):
    """The task of --task / --task-expr with --N, --n, --x0, --targets (:func:`bcast.api.task`)."""
    from bcast.api import parse_positions, task, unknown_task

    with option_context("--x0"):
        x0 = None if getattr(args, "x0", None) is None else parse_positions(text_or_file(args.x0, "--x0"), "--x0")
    with option_context("--targets"):
        targets = None if getattr(args, "targets", None) is None else \
            parse_positions(text_or_file(args.targets, "--targets"), "--targets")
    sizes = {"N": args.N, "n": args.n, "x0": x0, "targets": targets}
    if getattr(args, "task_expr", None) is not None:
        with option_context("--task-expr"):
            return task(text_or_file(args.task_expr, "--task-expr"), **sizes)
    if args.task not in parameters.task_names():
        raise unknown_task(args.task, "; for your own J use --task-expr")
    with option_context("--x0" if x0 is not None else "--targets" if targets is not None else "--task"):
        return task(args.task, **sizes)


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


def add_gain_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--gains",
        metavar="a0=..,av=..,ap=..,c0=..,cp=..",
        default=None,
        help=parameters.gains_help(),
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


def gains_from_args(args, task):
    """Gains from --gains (over the task's own) / --a-expr / --c-expr; None when none is given (the task's)."""
    from bcast.api import Gains, resolve_gains, schedule

    if args.gains is None and args.a_expr is None and args.c_expr is None:
        return None
    with option_context("--gains"):
        base = resolve_gains(task, args.gains)
    with option_context("--a-expr"):
        a = schedule(args.a_expr) if args.a_expr is not None else base.a
    with option_context("--c-expr"):
        c = schedule(args.c_expr) if args.c_expr is not None else base.c
    return Gains(a, c)


def add_perturbation_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--perturbation",
        choices=parameters.perturbation_names(),
        default=None,
        help=f"distribution of beta_ij (C5); default {parameters.default_perturbation()} (the paper's, eq. (9): "
        "+-1 with probability 1/2 each)",
    )


def add_format_option(parser: argparse.ArgumentParser, files: str) -> None:
    """``--format png|svg|pdf``: the format of the figures ``--out`` writes (``files`` names them)."""
    formats = parameters.figure_formats()
    parser.add_argument("--format", choices=formats, default=formats[0],
                        help=f"the format of {files} with --out (default {formats[0]})")


def add_out_option(parser: argparse.ArgumentParser, what: str, *, required: bool = False) -> None:
    parser.add_argument("--out", metavar="DIR", required=required,
                        help=f"write {what} into DIR (created if missing; checked before anything is computed, "
                        "the files published together)")


# ---------------------------------------------------------------- controllers and feedback


def _cli_type(keyword):
    """The argparse type of a controller/feedback keyword: numbers as typed (the keyword validates them)."""
    return number if keyword.cli_type is float else keyword.cli_type


def _keyword_help(keyword, owners, kind) -> str:
    return f"{keyword.help}; {' / '.join(owners)} {kind} only; default: {keyword.default_help}"


def add_controller_options(parser, *, option: str = "--controller", default=None, dest: str = "controller",
                           purpose: str = "the local controller", only=None) -> None:
    """``--controller`` (or ``option``) with the registered names, and every controller keyword once
    (``only``: just these keywords).

    ``default=None`` makes the option optional with no controller chosen (``bcast check``'s C2 evidence).
    """
    controllers = parameters.controllers()
    names = "; ".join(f"{spec.name} = {spec.help}" for spec in controllers.values())
    shown = f" (default {default})" if default is not None else ""
    if option is not None:
        parser.add_argument(option, dest=dest, choices=controllers.names, default=default,
                            help=f"{purpose}{shown}: {names}")
    _add_keywords(parser, controllers, "controller", only)


def _add_keywords(parser, registry, kind: str, only=None) -> None:
    """Each keyword of the components in ``registry`` once, as ``--name``, with its owners named in its help."""
    for name, (keyword, owners) in parameters.component_keywords().items():
        if owners[0] in registry and (only is None or name in only):
            parser.add_argument(keyword.option, dest=name, type=_cli_type(keyword), choices=keyword.choices,
                                metavar=keyword.metavar, default=None, help=_keyword_help(keyword, owners, kind))


def add_feedback_options(parser) -> None:
    """``--feedback`` with the registered f of eq. (5), and each feedback's keywords once."""
    feedbacks = parameters.feedbacks()
    default = parameters.simulation_defaults()["feedback"]
    names = "; ".join(f"{spec.name}: {spec.help}" for spec in feedbacks.values())
    parser.add_argument("--feedback", choices=feedbacks.names, default=None,
                        help=f"the global controller's f of eq. (5) (default {default}): {names}")
    _add_keywords(parser, feedbacks, "feedback")


def component_options_from_args(args) -> dict:
    """The controller and feedback keywords the user gave, ``{name: value}`` (absent ones left out)."""
    return {name: getattr(args, name) for name in parameters.component_keywords()
            if getattr(args, name, None) is not None}


def given(args, *names) -> dict:
    """``{name: value}`` of the options among ``names`` that were given (not None): the facade defaults the rest."""
    return {name: getattr(args, name) for name in names if getattr(args, name, None) is not None}


def add_backend_option(parser) -> None:
    """``--backend`` (auto, numba, numpy): the batched engine's backend (:func:`bcast.sim.engine.choose_backend`)."""
    defaults = parameters.simulation_defaults()
    parser.add_argument("--backend", choices=defaults["backends"], default=None,
                        help=f"the engine's backend (default {defaults['backend']}): numba = compiled kernels, "
                        "parallel over runs; numpy = the portable path; auto = by cost: numpy while that is cheaper "
                        "than compiling (first use) or loading the kernel, then numba; the same results either "
                        "way (the JSON config names the one that ran, and why)")
