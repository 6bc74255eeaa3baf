"""Coordination tasks: a cost J over the stacked robot positions x = [x_1^T ... x_N^T]^T.

Built-ins (:data:`TASK_NAMES`), with ``p_j`` the target of robot j and ``||.||`` Euclidean:

- ``consensus``, eq. (21) in the reading of READING.md: J = sum_i ||x_i - p_i||^2
  (robot i must reach target i).
- ``role-assignment``, eq. (6) with the overlap-term reading of READING.md:
  J = sum_i prod_j ||x_i - p_j|| + lam / prod_{i<j} ||x_i - x_j||
  (a robot-to-robot distance, which is what keeps robots apart).
- ``role-assignment-as-printed``, eq. (6) literally as printed:
  J = sum_i prod_j ||x_i - p_j|| + lam / prod_{i<j} ||x_i - p_j||
  (i < j over robot i and target j).

Defaults are Table 1 in the reading of READING.md (:data:`TABLE1_X0`,
:data:`TABLE1_TARGETS`, :data:`TABLE1_LAMBDA` = 1e30, N = 6, n = 2).  For any other
N or n the default layout is deterministic (:func:`default_layout`):

- n = 1: robots evenly spaced on [10, 90], targets evenly spaced on [30, 70]
  (a single robot at 90 with its target at 50);
- n >= 2: in the plane of coordinates 1-2 around the centre c = (50, ..., 50),
  robot i at angle pi*(i-1)/(N-1) on the upper half circle of radius 40 (an arc
  like Table 1's, numbered from the right) and target i at angle
  2*pi*(i-1)/N + pi/2 on the full circle of radius 20; the other coordinates
  are 50.  A single robot starts at c + 40 e_1 with its target at c.

All targets are distinct and no robot starts on a target or on another robot, so
both role-assignment costs are finite at x0.

Built-in costs are hand-written vectorised numpy (consensus at N = 10,000 is
cheap); ``expr`` is built symbolically from the same formula and the
role-assignment gradient and Hessian are compiled from it by
:mod:`bcast.theory.codegen`.  Consensus uses its closed forms 2(x - p) and 2I.

The symbolic side (``symbols``, ``expr``, ``compiled`` and so the C1/C3 checks of
``bcast check``) is refused with an InputError beyond :data:`MAX_EXPRESSION_SYMBOLS`
symbols N*n, and for the role-assignment tasks beyond :data:`MAX_SYMBOLIC_ROLE_N`
robots (:meth:`Task.require_symbolic`); ``cost`` (and consensus' closed-form
``gradient``/``hessian``) never build sympy and work at any N.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from bcast.errors import InputError, require_positive

# sympy, bcast.theory.codegen and bcast.theory.parser are imported where they are used:
# a simulation of a built-in task (hand-written numpy cost) never loads sympy.

TASK_NAMES = ("consensus", "role-assignment", "role-assignment-as-printed")
EXPRESSION_TASK = "expression"

#: Largest N*n of a symbolic J (user expressions, and ``expr`` of a built-in task): the
#: Hessian has (N*n)^2 symbolic entries.  Measured for ``bcast check --task consensus`` on a
#: 2-core machine: N*n = 200: 3.9 s, 300: 8.2 s, 400: 17.7 s (also with --box, and with
#: n = 1), 600: 76 s and 1.3 GB; N = 10^9 was killed for lack of memory.
MAX_EXPRESSION_SYMBOLS = 400
#: Largest N of a role-assignment task's symbolic J (products over the N^2 robot/target
#: pairs).  Measured ``bcast check --task role-assignment --box=0,100``: N = 6: 1.8 s,
#: N = 7: 2.6 s (n = 3: 2.2 s), N = 8: 44 s, N = 9 and N = 12 (n = 1): over 60 s; without
#: --box N = 12: 3.7 s, N = 20: 10 s, N = 40: 52 s.  The limit covers the --box path.
MAX_SYMBOLIC_ROLE_N = 7
#: Largest N*n of any built-in task: its (N, n) layout arrays alone are 16 bytes per
#: coordinate (x0 and targets), so N = 10^9 would need 32 GB before anything runs.
#: Far above what ``bcast simulate`` uses (N = 10,000, n = 2 is 2*10^4).
MAX_TASK_COORDINATES = 10**7

TABLE1_N = 6
TABLE1_n = 2
TABLE1_LAMBDA = 1e30
TABLE1_X0 = ((90, 60), (80, 80), (60, 90), (40, 90), (20, 80), (10, 60))
TABLE1_TARGETS = ((50, 80), (40, 60), (60, 60), (30, 40), (50, 40), (70, 40))

READINGS = {
    "consensus": "eq. (21) read as J = sum_i ||x_i - p_i||^2 (READING.md)",
    "role-assignment": "eq. (6) with the overlap term read as lam / prod_{i<j} ||x_i - x_j|| (READING.md)",
    "role-assignment-as-printed": "eq. (6) as printed: overlap term lam / prod_{i<j} ||x_i - p_j||",
}
DESCRIPTIONS = {
    "consensus": "consensus, eq. (21): J = sum_i ||x_i - p_i||^2",
    "role-assignment": "role assignment, eq. (6): J = sum_i prod_j ||x_i - p_j|| + lam / prod_{i<j} ||x_i - x_j||",
    "role-assignment-as-printed": (
        "role assignment, eq. (6) as printed: J = sum_i prod_j ||x_i - p_j|| + lam / prod_{i<j} ||x_i - p_j||"
    ),
}
TABLE1_READING = "Table 1 positions in the reading of READING.md"
LAYOUT_READING = "default layout of bcast.theory.tasks.default_layout (not from the paper)"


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


def _frozen(array: np.ndarray | None) -> np.ndarray | None:
    if array is None:
        return None
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array


def _exact(value: float) -> sympy.Rational:
    """A float as the exact decimal it was written as (1e30 -> 10**30)."""
    import sympy

    return sympy.Rational(repr(float(value)))


@dataclass(frozen=True, eq=False)
class Task:
    """A coordination task; see the module docstring.  Arrays are (N, n), read-only."""

    name: str
    N: int
    n: int
    x0: np.ndarray
    targets: np.ndarray | None = None
    params: dict = field(default_factory=dict)
    reading: str | None = None
    description: str = ""

    @property
    def family(self):
        """Temporary stand-in for the task-family registry (issue 8): the defaults of this task."""
        from types import SimpleNamespace

        from bcast.theory.gains import CONSENSUS_E, CONSENSUS_GAINS, TABLE1_E, TABLE1_GAINS

        if self.name == "consensus":
            return SimpleNamespace(default_gains=CONSENSUS_GAINS, default_e=CONSENSUS_E,
                                   gains_source="the paper's consensus gains", e_source="the paper's e for consensus")
        return SimpleNamespace(default_gains=TABLE1_GAINS, default_e=TABLE1_E, gains_source="Table 1's",
                               e_source="Table 1's e")

    # -- symbolic ------------------------------------------------------------------
    def require_symbolic(self) -> None:
        """Raise InputError (one line) if J is too large to build symbolically.

        Limits: N*n <= :data:`MAX_EXPRESSION_SYMBOLS`, and N <= :data:`MAX_SYMBOLIC_ROLE_N`
        for the role-assignment tasks.  Cheap: nothing is built.
        """
        m = self.N * self.n
        advice = "use a smaller --N or --n; bcast simulate handles any N"
        if m > MAX_EXPRESSION_SYMBOLS:
            raise InputError(
                f"bcast check builds J symbolically over N*n = {self.N}*{self.n} = {m} symbols; "
                f"at most {MAX_EXPRESSION_SYMBOLS} are supported ({advice})"
            )
        if self.name in TASK_NAMES and self.name != "consensus" and self.N > MAX_SYMBOLIC_ROLE_N:
            raise InputError(
                f"bcast check builds the {self.name} J symbolically as products over N^2 = {self.N**2} "
                f"pairs; at most N = {MAX_SYMBOLIC_ROLE_N} robots are supported, got N = {self.N} "
                f"({advice})"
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
        import sympy

        from bcast.theory.parser import parse_expression

        self.require_symbolic()
        if self.name == EXPRESSION_TASK:
            return parse_expression(self.params["expression"], {s.name: s for s in self.symbols})
        x = [list(self.symbols[i * self.n:(i + 1) * self.n]) for i in range(self.N)]
        p = [[_exact(v) for v in row] for row in self.targets]

        def sq(a, b):
            return sympy.Add(*[(ai - bi) ** 2 for ai, bi in zip(a, b)])

        if self.name == "consensus":
            return sympy.Add(*[sq(x[i], p[i]) for i in range(self.N)])
        N = self.N
        attraction = sympy.Add(*[sympy.Mul(*[sympy.sqrt(sq(x[i], p[j])) for j in range(N)]) for i in range(N)])
        other = x if self.name == "role-assignment" else p
        overlap = sympy.Mul(*[sympy.sqrt(sq(x[i], other[j])) for i in range(N) for j in range(i + 1, N)])
        return attraction + _exact(self.params["lam"]) / overlap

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

    # -- numeric -------------------------------------------------------------------
    def _check_shape(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.ndim < 2 or x.shape[-2:] != (self.N, self.n):
            raise InputError(f"state must have shape (..., {self.N}, {self.n}), got {x.shape}")
        return x

    def cost(self, x) -> np.ndarray:
        """J at each state of ``x`` (shape (..., N, n)) -> shape (...).  Never warns."""
        x = self._check_shape(x)
        with np.errstate(all="ignore"):
            if self.name == "consensus":
                # einsum on the flattened difference: ~2x faster than a reduction
                # over two short trailing axes, and the same for every batch size.
                diff = (x - self.targets).reshape(x.shape[:-2] + (-1,))
                return np.einsum("...i,...i->...", diff, diff)
            if self.name in TASK_NAMES:
                return _role_assignment_cost(x, self.targets, self.params["lam"], self.name)
        return self.compiled.cost(x)

    def gradient(self, x) -> np.ndarray:
        """dJ/dx at each state, shape (..., N, n)."""
        x = self._check_shape(x)
        if self.name == "consensus":
            with np.errstate(all="ignore"):
                return 2.0 * (x - self.targets)
        return self.compiled.gradient(x)

    def hessian(self, x) -> np.ndarray:
        """d^2J/dx^2 at each state, shape (..., N*n, N*n), robot-major.

        Consensus returns its closed form 2I without building sympy; it is still a dense
        (N*n)^2 array per state (3.2 GB at N = 10,000, n = 2), so use it at moderate N.
        """
        x = self._check_shape(x)
        if self.name == "consensus":
            m = self.N * self.n
            out = np.zeros(x.shape[:-2] + (m, m))
            out[..., np.arange(m), np.arange(m)] = 2.0
            return out
        return self.compiled.hessian(x)

    def describe(self) -> dict:
        """Short summary for reports and JSON."""
        return {
            "name": self.name,
            "N": self.N,
            "n": self.n,
            "params": dict(self.params),
            "reading": self.reading,
        }


def _role_assignment_cost(x: np.ndarray, targets: np.ndarray, lam: float, name: str) -> np.ndarray:
    """Eq. (6), vectorised over the batch (both overlap readings)."""
    N = targets.shape[0]
    to_targets = np.sqrt(((x[..., :, None, :] - targets) ** 2).sum(-1))  # (..., i, j)
    attraction = to_targets.prod(-1).sum(-1)
    upper_i, upper_j = np.triu_indices(N, 1)
    if name == "role-assignment":
        pairs = np.sqrt(((x[..., upper_i, :] - x[..., upper_j, :]) ** 2).sum(-1))
    else:
        pairs = to_targets[..., upper_i, upper_j]
    return attraction + lam / pairs.prod(-1)


def _array(name: str, value, N: int, n: int) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be an array of numbers of shape ({N}, {n})") from None
    if array.shape != (N, n):
        raise InputError(f"{name} must have shape ({N}, {n}) for N={N}, n={n}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InputError(f"{name} must be finite, got a NaN or infinite entry")
    return array


def _size(name: str, value, default: int) -> int:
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
    return _size("N", N, TABLE1_N), _size("n", n, TABLE1_n)


def make_task(name: str, *, N=None, n=None, targets=None, x0=None, lam=None) -> Task:
    """A built-in task (:data:`TASK_NAMES`).

    ``N``, ``n`` default to the shape of the given ``targets``/``x0``, else Table 1's 6, 2;
    ``targets`` and ``x0`` default to :func:`default_layout`; ``lam`` (role-assignment
    only) defaults to :data:`TABLE1_LAMBDA`.  Bad sizes, NaN or lam <= 0 raise InputError.
    """
    if name not in TASK_NAMES:
        raise InputError(f"unknown task {name!r}; choose one of {', '.join(TASK_NAMES)}")
    N, n = _infer_sizes(N, n, targets, x0)
    if N * n > MAX_TASK_COORDINATES:
        raise InputError(
            f"N*n = {N}*{n} = {N * n} coordinates exceed the limit {MAX_TASK_COORDINATES} "
            f"(the positions alone would need {16 * N * n / 1e9:.3g} GB); use a smaller --N"
        )
    default_x0, default_targets = default_layout(N, n)
    from_table1 = (N, n) == (TABLE1_N, TABLE1_n) and targets is None and x0 is None
    targets = default_targets if targets is None else _array("targets", targets, N, n)
    x0 = default_x0 if x0 is None else _array("x0", x0, N, n)
    params = {}
    if name != "consensus":
        if lam is None:
            lam = TABLE1_LAMBDA
        params["lam"] = require_positive("lam", lam)
    elif lam is not None:
        raise InputError("lam applies only to the role-assignment tasks, not to consensus")
    layout = TABLE1_READING if from_table1 else LAYOUT_READING
    return Task(
        name=name,
        N=N,
        n=n,
        x0=_frozen(x0),
        targets=_frozen(targets),
        params=params,
        reading=f"{READINGS[name]}; {layout}",
        description=DESCRIPTIONS[name],
    )


def task_from_expression(text: str, *, N: int, n: int, x0=None) -> Task:
    """A user task J given as text over x_<i>_<d> (i <= N, d <= n) through :mod:`bcast.theory.parser`.

    ``x0`` defaults to zeros (N, n) (the origin; pass your own start point otherwise);
    there are no targets.  Names other than those symbols, pi and E raise InputError.
    """
    N = _size("N", N, 1)
    n = _size("n", n, 1)
    if N * n > MAX_EXPRESSION_SYMBOLS:
        # a symbolic gradient and Hessian over more symbols than this is resource exhaustion
        raise InputError(
            f"an expression task may have at most {MAX_EXPRESSION_SYMBOLS} symbols x_<i>_<d>, "
            f"got N*n = {N}*{n} = {N * n}"
        )
    x0 = np.zeros((N, n)) if x0 is None else _array("x0", x0, N, n)
    from bcast.theory.parser import parse_expression

    symbols = symbols_for(N, n)
    expr = parse_expression(text, {s.name: s for s in symbols})
    task = Task(
        name=EXPRESSION_TASK,
        N=N,
        n=n,
        x0=_frozen(x0),
        targets=None,
        params={"expression": text},
        reading=None,
        description=f"user cost J = {text}",
    )
    task.__dict__["symbols"] = symbols  # cached_property slots: reuse the parse
    task.__dict__["expr"] = expr
    return task
