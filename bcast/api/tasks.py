"""Tasks from what a user gives: a name, an expression (text or sympy), sizes, x0 and targets.

:func:`task` is the one place where the facade and the command line turn a task
spec into a :class:`bcast.theory.tasks.Task`:

- a registered name (``"consensus"``, ...); a bare word that is not one is refused as
  an unknown task, with the closest name (``"consenus"``: "did you mean
  consensus?"), rather than read as an expression;
- an expression over ``x_<i>_<d>``, as text (through the whitelist parser) or as a
  sympy expression built from :func:`symbols` (printed to text first by
  :mod:`bcast.theory.expression_text`, then parsed like text, so reports show the text);
- sizes: ``N`` and ``n`` when given; else the shape of ``x0`` or ``targets``; else, for
  an expression, the smallest sizes covering its symbols, and for a built-in Table 1's
  6 and 2.  What was inferred is recorded (``task.sizes_from``) and reported;
- an expression task's default x0 is the origin; where J is not finite there, whatever starts
  from x0 (a simulation, the proof checks, C2's evidence) refuses it in one line asking for x0
  (:func:`require_finite_start`); a check of J alone needs no start.
"""
from __future__ import annotations

import difflib
import math
import re

import numpy as np

from bcast.errors import InputError

__all__ = ["infer_sizes", "parse_positions", "require_finite_start", "symbols", "task", "unknown_task"]

_SYMBOL = re.compile(r"(?<![A-Za-z0-9_])[xp]_([0-9]{1,6})_([0-9]{1,6})(?![A-Za-z0-9_])")
#: The sum notation of bcast.kernel.syntax: sum/prod over the robots, or an indexed name (x_i, x_i_2, p_j).
_SUMS = re.compile(r"(?<![A-Za-z0-9_])(?:(?:sum|prod)\s*\(|[xp]_[a-z](?![A-Za-z0-9]))")
#: A robot's position as a vector, x_<i> or p_<i> (its size is n).
_VECTOR = re.compile(r"(?<![A-Za-z0-9_])[xp]_(?:[0-9]{1,6}|[a-z])(?![A-Za-z0-9_])")
#: A coordinate of an indexed robot, x_i_<d>: n is at least d.
_INDEXED_COORDINATE = re.compile(r"(?<![A-Za-z0-9_])[xp]_[a-z]_([0-9]{1,6})(?![A-Za-z0-9_])")
#: A bare word (letters, digits, '_' and inner '-'): a task name, never an expression ...
_BARE = re.compile(r"[A-Za-z][A-Za-z0-9_]*(?:-[A-Za-z0-9_]+)*")
#: ... unless it is one of the parser's own names: a symbol x_<i>_<d> (or the sum notation's
#: x_i, p_i_1, ...) or a constant.
_PARSER_NAME = re.compile(r"(?:[xp]_[A-Za-z0-9]+(?:_[0-9]+)?|pi|E)")


def infer_sizes(text: str) -> tuple[int, int]:
    """The smallest (N, n) covering every ``x_<i>_<d>`` and ``p_<i>_<d>`` named in ``text`` (and the
    coordinates ``x_i_<d>`` of the sum notation); 1, 1 when none.

    A plain scan of the names; the expression itself is parsed, and any bad name
    refused, by the whitelist parser.
    """
    pairs = [(int(i), int(d)) for i, d in _SYMBOL.findall(text)]
    coordinates = [int(d) for d in _INDEXED_COORDINATE.findall(text)]
    N = max([1] + [i for i, _ in pairs])
    n = max([1] + [d for _, d in pairs] + coordinates)
    return N, n


def _sizes_needed(text: str, N, n) -> list[str]:
    """The sizes a text leaves open: N when it sums over the robots (``sum(i, ...)``, ``x_i``), n when it
    uses positions as vectors (``x_i``, ``x_1``, ``p_i``) without naming a coordinate."""
    needed = []
    if N is None and _SUMS.search(text):
        needed.append("N")
    if n is None and _VECTOR.search(text) and not _INDEXED_COORDINATE.search(text) and not _SYMBOL.search(text):
        needed.append("n")
    return needed


def parse_positions(text: str, option: str = "x0") -> np.ndarray:
    """``'x11,x12;x21,x22'`` as an (N, n) array: robot by robot, every group the same length, all finite."""
    groups = [g.strip() for g in text.strip().strip(";").split(";")]
    rows = []
    for g in groups:
        try:
            row = [float(v) for v in g.split(",")]
        except ValueError:
            raise InputError(f"{option}: expected numbers like '90,60;80,80', got {g!r}") from None
        if not all(math.isfinite(v) for v in row):
            raise InputError(f"{option}: every coordinate must be finite, got {g!r}")
        rows.append(row)
    if not rows or len({len(r) for r in rows}) != 1:
        raise InputError(f"{option}: every robot needs the same number of coordinates, got {text!r}")
    return np.array(rows, dtype=float)


def symbols(N: int, n: int) -> np.ndarray:
    """The symbols of an N-robot, n-dimensional task as an (N, n) array: ``x[i - 1, d - 1]`` is ``x_<i>_<d>``.

    Build J from them with sympy (``import sympy``) and pass it to :func:`bcast.check` or
    :func:`bcast.simulate`; numpy arithmetic on rows works (``((x[0] - [3, -1])**2).sum()``).

    Parameters
    ----------
    N, n : int
        Robots and coordinates per robot, N*n at most ``bcast.theory.tasks.MAX_EXPRESSION_SYMBOLS``.

    Returns
    -------
    numpy.ndarray of sympy.Symbol, shape (N, n), read-only
        Robot-major, real symbols, the same ones the tasks use (``bcast.theory.tasks.symbols_for``).
    """
    from bcast.theory.tasks import MAX_EXPRESSION_SYMBOLS, symbols_for
    from bcast.theory.tasks.base import positive_size

    N, n = positive_size("N", N, 1), positive_size("n", n, 1)
    if N * n > MAX_EXPRESSION_SYMBOLS:
        raise InputError(f"an expression task may have at most {MAX_EXPRESSION_SYMBOLS} symbols x_<i>_<d>, "
                         f"got N*n = {N}*{n} = {N * n}")
    array = np.empty((N, n), dtype=object)
    array.ravel()[:] = symbols_for(N, n)
    array.setflags(write=False)
    return array


def unknown_task(name: str, hint: str = "") -> InputError:
    """The refusal of a task name that is not registered: the closest name, then the list."""
    from bcast.theory.tasks import TASK_NAMES

    close = difflib.get_close_matches(name, TASK_NAMES, n=1, cutoff=0.6)
    guess = f" (did you mean {close[0]}?)" if close else ""
    return InputError(f"unknown task {name!r}{guess}; tasks: {', '.join(TASK_NAMES)}{hint}")


def _positions(name: str, value):
    if value is None:
        return None
    if isinstance(value, str):
        return parse_positions(value, name)
    return value


def _shape(value) -> tuple | None:
    shape = np.shape(value) if value is not None else None
    return shape if shape is not None and len(shape) == 2 else None


def _sizes(N, n, x0, targets, fallback: tuple[int, int], fallback_origin: str | None):
    """(N, n, where they came from): given > x0's shape > targets' shape > ``fallback``."""
    if N is not None and n is not None:
        return N, n, None
    for name, value in (("x0", x0), ("targets", targets)):
        shape = _shape(value)
        if shape is not None:
            inferred = [label for label, given in (("N", N), ("n", n)) if given is None]
            return (shape[0] if N is None else N, shape[1] if n is None else n,
                    f"{' and '.join(inferred)} from {name}")
    inferred = [label for label, given in (("N", N), ("n", n)) if given is None]
    origin = f"{' and '.join(inferred)} from {fallback_origin}" if fallback_origin else None
    return (fallback[0] if N is None else N, fallback[1] if n is None else n, origin)


def task(spec, *, N=None, n=None, x0=None, targets=None, **params):
    """A coordination task: a built-in name or a cost expression, as ``--task`` / ``--task-expr``.

    Parameters
    ----------
    spec : str, sympy expression or Task
        A registered task name (``bcast.theory.tasks.TASK_NAMES``: ``"consensus"``, eq. (21);
        ``"role-assignment"``, eq. (6); ...), or your own J over the symbols ``x_<i>_<d>``
        (robot i, coordinate d, both from 1): as text, e.g. ``"(x_1_1-3)**2 + x_1_2**2"``, or as
        a sympy expression built from :func:`symbols` (printed to the parser's text, which the
        task then carries).  A bare word that is not a task name is refused (with the closest
        name), not read as an expression.  A Task is returned unchanged.
    N, n : int, optional
        Robots and dimensions per robot.  Default: the shape of ``x0`` (or ``targets``); else the
        task's own (Table 1's 6 and 2 for the built-ins) or, for an expression, the smallest sizes
        covering its symbols.  Given sizes that disagree with x0's or targets' shape are refused;
        inferred ones are reported (``task.sizes_from``).
    x0 : array_like (N, n) or str, optional
        Initial positions x(0); text as ``'x11,x12;x21,x22;...'``.  Default: Table 1's for the
        built-ins at N=6, n=2, :func:`bcast.theory.tasks.default_layout` otherwise, the origin for
        an expression (a simulation refuses it where J is not finite: give x0 then).
    targets : array_like (N, n) or str, optional
        The target positions p_i, like x0 (an expression may name them as ``p_i``).  Default: the
        built-ins' layout; an expression has none unless given.
    **params
        The family's parameters, e.g. ``lam`` for role assignment (eq. (6)'s lambda).

    Returns
    -------
    Task
        With ``cost``, ``gradient``, ``hessian`` over (..., N, n) batches, ``text`` (the task as
        written) and ``family`` (defaults).
    """
    from bcast.theory.expression_text import expression_text, is_sympy
    from bcast.theory.tasks import FAMILIES, Task, make_task

    if isinstance(spec, Task):
        if any(value is not None for value in (N, n, x0, targets)) or params:
            raise InputError("task: a Task is used as it is; give N, n, x0, targets or parameters with a name instead")
        return spec
    if is_sympy(spec):
        spec = expression_text(spec)
    if not isinstance(spec, str) or not spec.strip():
        raise InputError(f"task must be a task name ({', '.join(FAMILIES.names)}), an expression (text or sympy) "
                         f"or a Task, got {spec!r}")
    x0, targets = _positions("x0", x0), _positions("targets", targets)
    name = spec.strip()
    if name in FAMILIES:
        N, n, origin = _sizes(N, n, x0, targets, (None, None), None)
        return make_task(name, N=N, n=n, x0=x0, targets=targets, **params).noted(sizes_from=origin,
                                                                                default_x0=x0 is None)
    if _BARE.fullmatch(name) and not _PARSER_NAME.fullmatch(name):
        raise unknown_task(name, "; or an expression over x_<i>_<d>, e.g. '(x_1_1 - 3)**2 + x_1_2**2'")
    if params:
        raise InputError(f"an expression task takes no parameters, got {', '.join(sorted(params))}")
    return _expression_task(spec, N, n, x0, targets)


def _expression_task(text, N, n, x0, targets):
    from bcast.theory.tasks import task_from_expression

    named_N, named_n = infer_sizes(text)
    if x0 is None and targets is None:
        needed = _sizes_needed(text, N, n)
        if needed:
            raise InputError(f"the expression {'sums over the robots' if 'N' in needed else 'uses positions as vectors'}"
                             f", so its size cannot be read from it: give {' and '.join(needed)} "
                             f"({', '.join('--' + name for name in needed)}), or x0 or targets (--x0, --targets)")
    N, n, origin = _sizes(N, n, x0, targets, (named_N, named_n), None)
    for label, size, named in (("robots", N, named_N), ("coordinates per robot", n, named_n)):
        if size < named:
            symbol = max(_SYMBOL.findall(text), key=lambda pair: int(pair[0] if label == "robots" else pair[1]))
            raise InputError(f"the expression names x_{symbol[0]}_{symbol[1]}, but the task has {size} {label}"
                             + (f" ({origin})" if origin else ""))
    if origin is not None and _SYMBOL.search(text) and not _SUMS.search(text):
        origin += f" (the expression names robots up to {named_N}, coordinates up to {named_n})"
    built = task_from_expression(text, N=N, n=n, x0=x0, targets=targets)
    return built.noted(sizes_from=origin, default_x0=x0 is None)


#: Elements one evaluation of a structured J may touch for the default-start check (about a second).
FINITE_START_WORK = 10**8


def require_finite_start(task) -> None:
    """InputError asking for x0 when the task starts at its default x0 and J is not finite there.

    For what starts at x0 (a simulation, the proof's trajectories, C2's evidence); a check of J
    alone needs no start.  Only an expression's default start (the origin) can be such a point:
    the built-in layouts keep robots and targets apart.  J there is evaluated by substituting exact
    values and then a float evaluation: this only refuses a start the simulation could not leave,
    it decides no verdict.
    """
    if not task.default_x0 or task.name != "expression":
        return
    if task.structure is not None:  # a task written with sums: its own numerics, never the whole J in sympy
        if task.structure.work() > FINITE_START_WORK:
            return  # too large to evaluate here; what would start from x0 is refused by its own size limit first
        value = float(task.cost(np.asarray(task.x0, dtype=float)[None])[0])
        if not math.isfinite(value):
            raise _infinite_start(task, str(value))
        return
    import sympy

    value = task.expr.xreplace({symbol: sympy.Rational(repr(float(v)))
                                for symbol, v in zip(task.symbols, np.asarray(task.x0, dtype=float).ravel())})
    try:
        number = complex(value.evalf(30))
    except (TypeError, ValueError, ArithmeticError):
        number = complex(math.nan)
    if math.isfinite(number.real) and number.imag == 0:
        return
    shown = " ".join(str(value).split())
    raise _infinite_start(task, shown if len(shown) <= 40 else shown[:37] + "...")


def _infinite_start(task, shown: str) -> InputError:
    return InputError(f"J is not finite at the default start x0 = 0 (J = {shown} there); give a start point: "
                      f"x0 (--x0 'x11,x12;x21,x22;...': {_count(task.N, 'robot')} of {_count(task.n, 'coordinate')})")


def _count(number: int, noun: str) -> str:
    return f"{number} {noun}{'' if number == 1 else 's'}"


def as_task(value):
    """``value`` as a Task: a Task as it is, anything else through :func:`task`."""
    from bcast.theory.tasks import Task

    return value if isinstance(value, Task) else task(value)
