"""What every task family shares: :class:`Task`, :class:`TaskFamily`, the default layout, the limits.

A task is a cost J over the stacked robot positions x = [x_1^T ... x_N^T]^T (shape
(N, n) per state).  Everything that differs between tasks lives in the task's
:class:`TaskFamily` (one module per family, listed by :data:`bcast.theory.tasks.FAMILIES`);
:class:`Task` only dispatches to it, so no code branches on a task's name.

Default layout (:func:`default_layout`): Table 1 in the reading of docs/readings.md
(:data:`TABLE1_X0`, :data:`TABLE1_TARGETS`, N = 6, n = 2); for any other N or n a
deterministic layout:

- n = 1: robots evenly spaced on [10, 90], targets evenly spaced on [30, 70]
  (a single robot at 90 with its target at 50);
- n >= 2: in the plane of coordinates 1-2 around the centre c = (50, ..., 50),
  robot i at angle pi*(i-1)/(N-1) on the upper half circle of radius 40 (an arc
  like Table 1's, numbered from the right) and target i at angle
  2*pi*(i-1)/N + pi/2 on the full circle of radius 20; the other coordinates
  are 50.  A single robot starts at c + 40 e_1 with its target at c.

All targets are distinct and no robot starts on a target or on another robot, so
the role-assignment costs are finite at x0.

The symbolic side (``symbols``, ``expr``, ``compiled`` and so the C1/C3 checks of
``bcast check``) is refused with an InputError beyond :data:`MAX_EXPRESSION_SYMBOLS`
symbols N*n and beyond the family's own robot limit (:meth:`Task.require_symbolic`).
A family's closed forms never build sympy and work at any N; importing this
module, building a built-in task and evaluating its closed forms never imports
sympy (it is imported by the symbolic properties only).
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from bcast.errors import InputError

if TYPE_CHECKING:
    import sympy

    from bcast.theory import codegen

#: Largest N*n of a symbolic J (user expressions, and ``expr`` of a built-in task): the
#: Hessian has (N*n)^2 symbolic entries.  Measured for ``bcast check --task consensus`` on a
#: 2-core machine: N*n = 200: 3.9 s, 300: 8.2 s, 400: 17.7 s (also with --box, and with
#: n = 1), 600: 76 s and 1.3 GB; N = 10^9 was killed for lack of memory.
MAX_EXPRESSION_SYMBOLS = 400
#: Largest N*n of any built-in task: its (N, n) layout arrays alone are 16 bytes per
#: coordinate (x0 and targets), so N = 10^9 would need 32 GB before anything runs.
#: Far above what ``bcast simulate`` uses (N = 10,000, n = 2 is 2*10^4).
MAX_TASK_COORDINATES = 10**7

TABLE1_N = 6
TABLE1_n = 2
TABLE1_X0 = ((90, 60), (80, 80), (60, 90), (40, 90), (20, 80), (10, 60))
TABLE1_TARGETS = ((50, 80), (40, 60), (60, 60), (30, 40), (50, 40), (70, 40))

TABLE1_READING = "Table 1 positions as read in docs/readings.md: table-1-layout"
LAYOUT_READING = "default layout of bcast.theory.tasks.default_layout (not from the paper)"

Array = np.ndarray


# ------------------------------------------------------------------ the family type


class Parameter(NamedTuple):
    """A keyword a family takes (e.g. role assignment's ``lam``).

    ``validate(name, value)`` returns the value to store or raises InputError
    (one line); ``default`` is used when the keyword is not given (or is None).
    """

    name: str
    default: Any
    validate: Callable[[str, Any], Any]
    help: str


class QuadraticTerm(NamedTuple):
    """One term of a sum-structured J (the ``terms`` hook of :class:`TaskFamily`):

        weight * || sum_k coefficients[k] * x_{robots[k]} - offset ||^2

    ``robots`` are 0-based robot indices (one or two for consensus and formation),
    ``coefficients`` small integers, ``offset`` a length-n vector (Fractions, or
    floats read as the decimals they print as, like :func:`exact`), ``weight`` a
    positive integer.  The sum of a task's terms is exactly its J.
    """

    robots: tuple[int, ...]
    coefficients: tuple[int, ...]
    offset: tuple
    weight: int = 1


class TaskFamily(NamedTuple):
    """One kind of task: everything that differs between tasks, in one place.

    Attributes
    ----------
    name : str
        The registry name (``make_task(name)``, ``bcast --task name``).
    description : str
        One line: the cost, citing the paper's equation number (or saying it is not the paper's).
    reading : str or None
        The docs/readings.md reading the family follows; None when it follows none.
    expr : callable
        ``expr(task) -> sympy.Expr``: J over ``task.symbols`` (imports sympy itself).
    default_gains : mapping
        ``{"a0", "av", "ap", "c0", "cp"}`` of Table 1's gain form, eq. (4)/(8);
        a paper's set is the very dict of :mod:`bcast.theory.gains`, never a copy.
    default_e : float
        The saturation level e of eq. (7) used when none is given.
    defaults_source : str
        A short phrase saying where ``default_gains`` and ``default_e`` come from.
    defaults_from_paper : bool
        True when both defaults are printed in the paper.
    parameters : tuple of Parameter
        The keywords ``make_task`` accepts for this family.
    has_targets : bool
        Whether the task has targets p (``make_task`` builds them from the layout).
    cost, gradient, hessian : callable or None
        Closed forms ``f(task, x)`` over a batch x of shape (..., N, n), returning
        (...), (..., N, n) and (..., N*n, N*n) (robot-major); vectorised numpy that
        never warns (called under ``np.errstate(all="ignore")``).  None: compiled
        from ``expr`` by :mod:`bcast.theory.codegen`.
    constant_hessian : callable or None
        ``constant_hessian(task)``: the exact Hessian (N*n, N*n) when it is provably
        constant, else None.  None here: the family's Hessian is never constant.
    max_symbolic_N : int or None
        Largest N whose symbolic J is built (None: only :data:`MAX_EXPRESSION_SYMBOLS` applies).
    text : callable or None
        ``text(task) -> str``: J written in the grammar of :mod:`bcast.kernel.syntax` (sums over
        robots and pairs, the targets as ``p_i``), the form the kernel's certificates carry and
        re-check; it must be exactly ``expr``'s J.  None: the family's certificates cannot be
        written, so its conditions stay ``unknown``.
    terms : callable or None
        ``terms(task) -> tuple of QuadraticTerm`` whose sum is exactly J: the structure
        ``bcast check`` exploits at any N (C1 from the sparse constant Hessian, C3 from an
        exact sparse solve; :mod:`bcast.theory.conditions.sums`).  None: J is not declared
        a sum of such terms, and the symbolic limits apply.
    symbolic_growth : str
        How the symbolic J grows with N, for the refusal message (``"{N2}"`` is N^2).
    state_work : callable or None
        ``state_work(N, n)``: the elements one evaluation of ``cost`` at one state touches,
        for the simulator's upfront size estimate (None: N*n).
    structure : callable or None
        ``structure(task) -> Structure | None``: J as written, a sum of templates over index sets
        (:mod:`bcast.theory.tasks.structure`), whose numerics then serve ``cost``, ``gradient``
        and ``hessian`` without the sympy expression of the whole J.  None: no such structure.
    """

    name: str
    description: str
    reading: str | None
    expr: Callable[["Task"], "sympy.Expr"]
    default_gains: Mapping[str, float]
    default_e: float
    defaults_source: str
    defaults_from_paper: bool
    parameters: tuple[Parameter, ...] = ()
    has_targets: bool = True
    cost: Callable[["Task", Array], Array] | None = None
    gradient: Callable[["Task", Array], Array] | None = None
    hessian: Callable[["Task", Array], Array] | None = None
    constant_hessian: Callable[["Task"], Array | None] | None = None
    max_symbolic_N: int | None = None
    symbolic_growth: str = ""
    state_work: Callable[[int, int], int] | None = None
    terms: Callable[["Task"], tuple[QuadraticTerm, ...]] | None = None
    text: Callable[["Task"], str] | None = None
    structure: Callable[["Task"], Any] | None = None

    def resolve_params(self, given: Mapping[str, Any]) -> dict:
        """``given`` keywords (None = not given) validated, with the defaults filled in.

        A keyword the family does not take raises InputError naming what it takes.
        """
        known = {parameter.name: parameter for parameter in self.parameters}
        for key, value in given.items():
            if value is not None and key not in known:
                takes = ", ".join(known) if known else "no parameters"
                raise InputError(f"{key} is not a parameter of the {self.name} task (it takes {takes})")
        params = {}
        for parameter in self.parameters:
            value = given.get(parameter.name)
            if value is None:
                value = parameter.default
            params[parameter.name] = parameter.validate(parameter.name, value)
        return params


# ------------------------------------------------------------------ layout and symbols


#: Elements numpy's einsum sums per inner-loop call (its iterator's buffer).  A batched einsum over
#: rows longer than this lets a buffer straddle two rows, so a row's rounding would depend on its
#: place in the batch; :func:`row_square_sums` then sums row by row.
EINSUM_BUFFER = 8192


def row_square_sums(v: np.ndarray) -> np.ndarray:
    """``sum_e v[..., e]**2`` per row, the same for a row wherever it sits in a batch (einsum's order)."""
    if v.shape[-1] <= EINSUM_BUFFER or v.ndim == 1:
        return np.einsum("...i,...i->...", v, v)
    flat = v.reshape(-1, v.shape[-1])
    return np.array([np.einsum("i,i->", row, row) for row in flat]).reshape(v.shape[:-1])


def symbols_for(N: int, n: int) -> tuple[sympy.Symbol, ...]:
    """The robot-major symbols x_<i>_<d> (1-based, real) of an N-robot, n-dim task."""
    import sympy

    return tuple(sympy.Symbol(f"x_{i}_{d}", real=True) for i in range(1, N + 1) for d in range(1, n + 1))


def default_layout(N: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic (x0, targets) for N robots in n dims; Table 1 for N = 6, n = 2.

    See the module docstring for the layout.
    """
    if (N, n) == (TABLE1_N, TABLE1_n):
        return np.array(TABLE1_X0, dtype=float), np.array(TABLE1_TARGETS, dtype=float)
    x0 = np.full((N, n), 50.0)
    targets = np.full((N, n), 50.0)
    if n == 1:
        if N == 1:
            x0[0, 0] = 90.0
        else:
            x0[:, 0] = np.linspace(90.0, 10.0, N)
            targets[:, 0] = np.linspace(70.0, 30.0, N)
        return x0, targets
    i = np.arange(N)
    if N == 1:
        x0[0, 0] += 40.0
        return x0, targets
    arc = math.pi * i / (N - 1)
    ring = 2 * math.pi * i / N + math.pi / 2
    x0[:, 0] += 40.0 * np.cos(arc)
    x0[:, 1] += 40.0 * np.sin(arc)
    targets[:, 0] += 20.0 * np.cos(ring)
    targets[:, 1] += 20.0 * np.sin(ring)
    return x0, targets


def circle_targets(N: int, spacing: float = 6.0) -> np.ndarray:
    """N points ``spacing`` apart (neighbours' distance) on a circle around the origin, in the plane: (N, 2).

    Issue 26's swarm layout ("targets 6 apart on a circle"), for the benches and the docs; not the paper's.
    """
    radius = spacing / (2 * math.sin(math.pi / N)) if N > 1 else 0.0
    angle = 2 * math.pi * np.arange(N) / N
    return np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)


def exact(value: float) -> sympy.Rational:
    """A float as the exact decimal it was written as (1e30 -> 10**30, 0.1 -> 1/10)."""
    import sympy

    return sympy.Rational(repr(float(value)))


def robot_symbols(task: "Task") -> list[list]:
    """``task.symbols`` grouped per robot: ``[[x_1_1, ..., x_1_n], ..., [x_N_1, ...]]``."""
    s, n = task.symbols, task.n
    return [list(s[i * n:(i + 1) * n]) for i in range(task.N)]


def exact_targets(task: "Task") -> list[list]:
    """The targets as exact rationals, per robot (see :func:`exact`)."""
    return [[exact(v) for v in row] for row in task.targets]


def squared_distance(a, b):
    """``||a - b||^2`` of two coordinate lists, as a sympy sum."""
    import sympy

    return sympy.Add(*[(ai - bi) ** 2 for ai, bi in zip(a, b)])


# ------------------------------------------------------------------ the task


def frozen_array(array) -> np.ndarray | None:
    """A read-only float copy (None stays None): the arrays a Task holds."""
    if array is None:
        return None
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Task:
    """A coordination task of a :class:`TaskFamily`; see the module docstring.  Arrays are (N, n), read-only."""

    family: TaskFamily
    N: int
    n: int
    x0: np.ndarray
    targets: np.ndarray | None = None
    params: dict = field(default_factory=dict)
    reading: str | None = None
    description: str = ""
    #: Where N and n came from when they were not given ("x0", "targets", "the symbols of the text"),
    #: so that reports can say what was inferred; None when given or the family's default.
    sizes_from: str | None = None
    #: True when x0 was not given (the family's default start: the layout, or an expression's origin).
    default_x0: bool = False

    @property
    def name(self) -> str:
        """The family's name (``"consensus"``, ``"expression"``, ...)."""
        return self.family.name

    @property
    def label(self) -> str:
        """The task as the user wrote it: an expression task's text (compact, never its expansion), else its name.

        Every report, figure title and error message that names a task shows this (``text`` is J
        written in the kernel's grammar, a built-in's formula included).
        """
        return self.params.get("expression", self.name)

    def __repr__(self) -> str:
        return f"Task(name={self.name!r}, N={self.N}, n={self.n}, params={self.params!r})"

    # -- symbolic ------------------------------------------------------------------
    def require_symbolic(self) -> None:
        """Raise InputError (one line) if J is too large to build symbolically.

        Limits: N*n <= :data:`MAX_EXPRESSION_SYMBOLS`, and N <= the family's
        ``max_symbolic_N`` (role assignment: 7).  Cheap: nothing is built.
        """
        m = self.N * self.n
        advice = "use a smaller --N or --n; bcast simulate handles any N"
        if m > MAX_EXPRESSION_SYMBOLS:
            raise InputError(
                f"bcast check builds J symbolically over N*n = {self.N}*{self.n} = {m} symbols; "
                f"at most {MAX_EXPRESSION_SYMBOLS} are supported ({advice})"
            )
        limit = self.family.max_symbolic_N
        if limit is not None and self.N > limit:
            growth = self.family.symbolic_growth.format(N2=self.N**2)
            raise InputError(
                f"bcast check builds the {self.name} J symbolically as {growth}; at most N = {limit} "
                f"robots are supported, got N = {self.N} ({advice})"
            )

    @cached_property
    def symbols(self) -> tuple[sympy.Symbol, ...]:
        """x_<i>_<d>, robot-major, 1-based, real (refused beyond the limits of :meth:`require_symbolic`)."""
        self.require_symbolic()
        return symbols_for(self.N, self.n)

    @cached_property
    def expr(self) -> sympy.Expr:
        """J as a sympy expression over :attr:`symbols` (built from the same formula as ``cost``).

        Refused with InputError beyond the limits of :meth:`require_symbolic`.
        """
        self.require_symbolic()
        return self.family.expr(self)

    @cached_property
    def symbolic_gradient(self) -> tuple[sympy.Expr, ...]:
        """dJ/dx_r as sympy expressions in :attr:`symbols` order, derived once per task."""
        from bcast.theory import codegen

        return tuple(codegen.gradient_exprs(self.expr, self.symbols))

    @cached_property
    def symbolic_hessian(self) -> dict:
        """``{(r, c): d^2J/dx_r dx_c}`` for r <= c, nonzero entries only, derived once per task."""
        from bcast.theory import codegen

        return codegen.sparse_hessian(self.symbolic_gradient, self.symbols)

    @cached_property
    def compiled(self) -> codegen.CompiledTask:
        """``expr`` compiled by :func:`bcast.theory.codegen.compile_task` (Hessian on first use)."""
        from bcast.theory import codegen

        return codegen.compile_task(self.expr, self.symbols, self.N, self.n)

    @cached_property
    def structure(self):
        """J as templates over index sets (:class:`bcast.theory.tasks.structure.Structure`), or None.

        A structured task's ``cost``, ``gradient`` and ``hessian`` come from it (vectorised over the
        index arrays); its ``expr`` (the whole J in sympy) is built only when asked for, within the
        symbolic limits (:meth:`require_symbolic`) and the ambient parse budget.
        """
        return None if self.family.structure is None else self.family.structure(self)

    # -- numeric -------------------------------------------------------------------
    def _check_shape(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.ndim < 2 or x.shape[-2:] != (self.N, self.n):
            raise InputError(f"state must have shape (..., {self.N}, {self.n}), got {x.shape}")
        return x

    def cost(self, x) -> np.ndarray:
        """J at each state of ``x`` (shape (..., N, n)) -> shape (...).  Never warns."""
        x = self._check_shape(x)
        if self.family.cost is None:
            return self.compiled.cost(x) if self.structure is None else self.structure.cost(x)
        with np.errstate(all="ignore"):
            return self.family.cost(self, x)

    def gradient(self, x) -> np.ndarray:
        """dJ/dx at each state, shape (..., N, n)."""
        x = self._check_shape(x)
        if self.family.gradient is None:
            return self.compiled.gradient(x) if self.structure is None else self.structure.gradient(x)
        with np.errstate(all="ignore"):
            return self.family.gradient(self, x)

    def hessian(self, x) -> np.ndarray:
        """d^2J/dx^2 at each state, shape (..., N*n, N*n), robot-major.

        A closed-form Hessian (consensus, formation) needs no sympy; it is still a
        dense (N*n)^2 array per state (3.2 GB at N = 10,000, n = 2), so use it at
        moderate N.
        """
        x = self._check_shape(x)
        if self.family.hessian is None:
            return self.compiled.hessian(x) if self.structure is None else self.structure.hessian(x)
        with np.errstate(all="ignore"):
            return self.family.hessian(self, x)

    def constant_hessian(self) -> np.ndarray | None:
        """The exact Hessian (N*n, N*n) when J's Hessian is provably constant, else None.

        Decided by the family: consensus and formation have constant closed forms; a
        user expression has one when it is a polynomial of total degree <= 2.
        """
        if self.family.constant_hessian is None:
            return None
        H = self.family.constant_hessian(self)
        return None if H is None else np.asarray(H, dtype=float)

    @property
    def text(self) -> str | None:
        """J as written (:mod:`bcast.kernel.syntax`'s grammar): the user's text, or the family's form."""
        return None if self.family.text is None else self.family.text(self)

    def written(self) -> dict | None:
        """What the kernel's certificates say the task is: J's text, N, n and the targets as exact decimals."""
        text = self.text
        if text is None:
            return None
        targets = None if self.targets is None else [[repr(float(v)) for v in row] for row in self.targets]
        return {"J": text, "N": self.N, "n": self.n, "targets": targets}

    def describe(self) -> dict:
        """Short summary for reports and JSON."""
        return {
            "name": self.name,
            "label": self.label,
            "N": self.N,
            "n": self.n,
            "params": dict(self.params),
            "reading": self.reading,
            "sizes_from": self.sizes_from,
        }

    def noted(self, **notes) -> "Task":
        """This task with the notes :attr:`sizes_from` and :attr:`default_x0` set (a copy that keeps
        the symbols and J already parsed)."""
        from dataclasses import replace

        if all(getattr(self, key) == value for key, value in notes.items()):
            return self
        copy = replace(self, **notes)
        for cached in ("symbols", "expr", "structure", "written_tree"):
            if cached in self.__dict__:
                copy.__dict__[cached] = self.__dict__[cached]
        return copy


# ------------------------------------------------------------------ construction


def checked_array(name: str, value, N: int, n: int) -> np.ndarray:
    """``value`` as a finite float array of shape (N, n); InputError naming ``name`` otherwise."""
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be an array of numbers of shape ({N}, {n})") from None
    if array.shape != (N, n):
        raise InputError(f"{name} must have shape ({N}, {n}) for N={N}, n={n}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InputError(f"{name} must be finite, got a NaN or infinite entry")
    return array


def positive_size(name: str, value, default: int) -> int:
    """``value`` as a positive int (``default`` when None); InputError otherwise."""
    if value is None:
        return default
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InputError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _infer_sizes(N, n, *arrays) -> tuple[int, int]:
    for array in arrays:
        if array is not None:
            shape = np.shape(array)
            if len(shape) == 2:
                N = shape[0] if N is None else N
                n = shape[1] if n is None else n
    return positive_size("N", N, TABLE1_N), positive_size("n", n, TABLE1_n)


def build_task(family: TaskFamily, *, N=None, n=None, targets=None, x0=None, params: Mapping | None = None) -> Task:
    """A task of a built-in ``family`` on the default layout (see :func:`bcast.theory.tasks.make_task`)."""
    N, n = _infer_sizes(N, n, targets, x0)
    if N * n > MAX_TASK_COORDINATES:
        raise InputError(
            f"N*n = {N}*{n} = {N * n} coordinates exceed the limit {MAX_TASK_COORDINATES} "
            f"(the positions alone would need {16 * N * n / 1e9:.3g} GB); use a smaller --N"
        )
    default_x0, default_targets = default_layout(N, n)
    from_table1 = (N, n) == (TABLE1_N, TABLE1_n) and targets is None and x0 is None
    if family.has_targets:
        targets = default_targets if targets is None else checked_array("targets", targets, N, n)
    elif targets is not None:
        raise InputError(f"the {family.name} task has no targets; drop them")
    x0 = default_x0 if x0 is None else checked_array("x0", x0, N, n)
    params = family.resolve_params(params or {})
    layout = TABLE1_READING if from_table1 else LAYOUT_READING
    return Task(
        family=family,
        N=N,
        n=n,
        x0=frozen_array(x0),
        targets=frozen_array(targets),
        params=params,
        reading="; ".join(part for part in (family.reading, layout) if part),
        description=family.description,
    )
