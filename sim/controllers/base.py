"""The pieces every broadcast controller is built from (optax style).

A controller is ``Controller(init, step)`` over a :class:`LocalState` with a
leading batch axis ``runs``:

- ``init(x0_batch) -> LocalState``
- ``step(k, state, y, beta) -> (u, new_state, info)``

``step`` is the local controller L_i of eq. (2) for all robots and all runs at
once: ``u`` is psi (eq. (4), or eq. (7) for the modified controller) and
``new_state`` is phi (eq. (3)).  At even k it stores
``xi1 = beta``, ``xi2 = c(k) beta``, ``xi3 = y(k)``; at odd k the memory is held
(reading of eq. (3): the odd branch only re-stores what is already there).

At odd k the deterministic step is ``u = -xi2 - limit(d)`` with the update
vector d of eq. (8), ``d = a(k) (Delta J / c(k)) xi1^{-1}``, ``Delta J = y(k) -
xi3`` (one global cost difference, broadcast to all robots), ``xi1^{-1}`` the
elementwise inverse.  The limit is a separate small transform:

- :func:`identity` -- the standard controller, eq. (4);
- :func:`saturate` -- gamma of eq. (7), elementwise ``sign(d) min(|d|, e)``;
- :func:`project_ball` -- beyond the paper: each robot's d is projected onto
  the Euclidean ball of radius e.

``info`` at odd k holds ``d`` (runs, N, n), ``saturated`` (runs,) (any element
or robot limited), ``ahat`` (runs,) the effective gain of eq. (13) and
``delta_J`` (runs,).  At even k ``info`` is empty.

A controller's *spec* (:class:`ControllerSpec`) owns its name, its label, its
keywords (:class:`Keyword`: default, validation, help text) and its constructor;
the specs are registered in :data:`bcast.sim.controllers.CONTROLLERS`.  The
global controller G of eq. (5), ``y = f(J)``, is :mod:`bcast.sim.feedback`.
"""
from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from bcast.errors import require_positive
from bcast.registry import Registry

class LocalState(NamedTuple):
    """Memory xi_i = (xi_i1, xi_i2, xi_i3) of every robot, eq. (3), batched.

    ``xi1`` (runs, N, n) = beta(k), ``xi2`` (runs, N, n) = c(k) beta(k),
    ``xi3`` (runs,) = y(k), all stored at the last even step.
    """

    xi1: np.ndarray
    xi2: np.ndarray
    xi3: np.ndarray


class Controller(NamedTuple):
    """A local controller L_i, eq. (2), as ``init`` and ``step`` pure functions."""

    init: Callable
    step: Callable


class Limit(NamedTuple):
    """A deterministic-step transform: ``apply(d) -> (limited_d, active)``.

    ``d`` has shape (..., N, n); ``active`` has shape (...) and says whether any
    element (or robot) was limited.  ``e`` is the level (None for identity).
    """

    name: str
    e: float | None
    apply: Callable


# ---------------------------------------------------------------- limits


def identity() -> Limit:
    """No limit: the standard deterministic step of eq. (4)."""

    def apply(d):
        return d, np.zeros(d.shape[:-2], dtype=bool)

    return Limit("identity", None, apply)


def _any_trailing(mask):
    """``mask.any`` over the last axis, as a matrix product (far faster than a
    numpy reduction over a short trailing axis)."""
    if not mask.any():
        return np.zeros(mask.shape[:-1], dtype=bool)
    flat = mask.reshape(-1, mask.shape[-1])
    if flat.shape[1] >= 32 or flat.shape[0] <= 16:  # long rows: the reduction is fast
        return flat.any(axis=1).reshape(mask.shape[:-1])
    # many short rows: one BLAS matrix-vector product
    return ((flat.astype(np.float64) @ np.ones(flat.shape[1])) > 0).reshape(mask.shape[:-1])


def gamma(d, e):
    """The paper's saturation gamma (Notation, eq. (7)): ``sign(d) min(|d|, e)`` elementwise."""
    with np.errstate(all="ignore"):
        return np.clip(d, -e, e)


def saturate(e: float) -> Limit:
    """gamma of eq. (7): elementwise ``sign(d) min(|d|, e)`` (docs/readings.md)."""
    e = require_positive("e", e)

    def apply(d):
        with np.errstate(all="ignore"):
            over = np.abs(d) > e
            active = _any_trailing(over.reshape(*over.shape[:-2], -1))
            return gamma(d, e), active

    return Limit("elementwise", e, apply)


def project_ball(e: float) -> Limit:
    """Beyond the paper: project each robot's d onto the ball ``||d||_2 <= e``."""
    e = require_positive("e", e)

    def apply(d):
        with np.errstate(all="ignore"):
            squares = (d * d).reshape(-1, d.shape[-1])
            norm = np.sqrt(squares @ np.ones(d.shape[-1])).reshape(d.shape[:-1])  # ||d_i||_2
            over = norm > e
            factor = np.where(over, e / norm, 1.0)
            return d * factor[..., None], _any_trailing(over)

    return Limit("euclidean", e, apply)


class LimitSpec(NamedTuple):
    """A named deterministic-step limit: ``build(e) -> Limit``."""

    name: str
    help: str
    build: Callable[[float], Limit]


#: The limits of the modified controller's deterministic step, by name.
LIMITS = Registry("limit", [
    LimitSpec("elementwise", "the paper's gamma, eq. (7): each element clipped to [-e, e]", saturate),
    LimitSpec("euclidean", "beyond the paper: each robot's d projected onto the ball ||d_i||_2 <= e", project_ball),
])


def make_limit(limit: str, e: float) -> Limit:
    """The limit registered as ``limit`` (:data:`LIMITS`) at level ``e``."""
    return LIMITS[limit].build(e)


# ---------------------------------------------------------------- eq. (13)


def effective_gain(a, c, e, delta_J):
    """ahat of eq. (13): ``e c / |Delta J|`` if ``|Delta J| > c e / a``, else ``a``.

    With ``e=None`` (no limit) it is ``a``.  Eq. (13) equals the gain actually
    applied only when ``|beta_ij| = 1`` (Bernoulli); for other perturbations it
    is still eq. (13)'s value, recorded as such.
    """
    delta_J = np.asarray(delta_J, dtype=float)
    if e is None:
        return np.full(delta_J.shape, float(a))
    with np.errstate(all="ignore"):
        size = np.abs(delta_J)
        return np.where(size > c * e / a, e * c / size, a)


# ---------------------------------------------------------------- the local controller


def local_controller(a_of, c_of, limit: Limit) -> Controller:
    """L_i of eqs. (2)-(4)/(7)-(8) for gains ``a_of(k)``, ``c_of(k)`` and a deterministic-step ``limit``.

    Even k: ``u = c(k) beta``, memory ``(beta, c beta, y)`` (eq. (3)).  Odd k:
    ``u = -xi2 - limit(d)`` with d of eq. (8); the memory is held (reading of eq. (3)).
    """

    def init(x0_batch):
        x0_batch = np.asarray(x0_batch, dtype=float)
        # Never read before the first even step overwrites it; ones keep 1/xi1 finite.
        return LocalState(
            np.ones_like(x0_batch), np.zeros_like(x0_batch), np.zeros(x0_batch.shape[:-2])
        )

    def step(k, state, y, beta):
        with np.errstate(all="ignore"):
            if k % 2 == 0:
                u = c_of(k) * beta  # eq. (4)/(7), even k: random movement
                return u, LocalState(beta, u, np.asarray(y, dtype=float)), {}
            a, c = a_of(k), c_of(k)
            delta_J = y - state.xi3
            # eq. (8), d = a ((Delta J / c) xi1^{-1}), evaluated in place (same roundings).
            d = np.divide(1.0, state.xi1)
            d *= (delta_J / c)[..., None, None]
            d *= a
            limited, active = limit.apply(d)
            u = np.negative(state.xi2)
            u -= limited  # eq. (4) / (7), odd k: u = -xi2 - gamma(d)
            info = {
                "d": d,
                "saturated": active,
                "ahat": effective_gain(a, c, limit.e, delta_J),
                "delta_J": delta_J,
            }
            return u, state, info  # odd k: memory held, eq. (3) (reading)

    return Controller(init, step)


# ---------------------------------------------------------------- specs


class DefaultContext(NamedTuple):
    """What a keyword's default may depend on: the task and the gains in force."""

    task: object
    gains: object


class Keyword(NamedTuple):
    """One keyword of a controller or feedback: its one name everywhere (Python and ``--name`` on the CLI).

    ``parse(value)`` validates a user value (InputError, one line) and returns it
    normalised; ``default(context)`` gives the value when the user gives none;
    ``default_help`` says in words how the default is chosen (for ``--help``),
    and ``default_source(context)``, when given, names where this particular
    default came from (for summaries, e.g. "the paper's e for consensus");
    ``cli_type`` converts the CLI text before ``parse``; ``choices`` restricts
    the values.
    """

    name: str
    help: str
    parse: Callable[[object], object]
    default: Callable[[DefaultContext], object]
    default_help: str
    cli_type: Callable[[str], object] = float
    choices: tuple | None = None
    metavar: str | None = None
    default_source: Callable[[DefaultContext], str] | None = None

    def source(self, context: DefaultContext) -> str:
        """Where the default value in ``context`` came from, in words."""
        return self.default_source(context) if self.default_source is not None else self.default_help

    @property
    def option(self) -> str:
        """The CLI spelling, ``--c-bar`` for ``c_bar``."""
        return "--" + self.name.replace("_", "-")


class ControllerSpec(NamedTuple):
    """Everything about one controller, in one place (registered in ``CONTROLLERS``).

    ``build(gains, **options) -> Controller`` gets exactly the keywords in
    ``keywords``, validated and defaulted.  ``limits_step`` says whether the
    deterministic step is limited (then the saturation fraction is reported).
    ``note``: a reading or interpretation the outputs must name (CDRM).
    ``c_schedule(gains, options)``, when given, is the perturbation gain the
    controller uses in place of ``gains.c`` (CDRM's constant c_bar).
    """

    name: str
    label: str
    help: str
    keywords: tuple
    build: Callable[..., Controller]
    limits_step: bool = False
    note: str | None = None
    c_schedule: Callable | None = None

    def perturbation_gain(self, gains, options: dict):
        """The c(k) this controller moves with, eqs. (4)/(10): ``gains.c`` unless the spec replaces it."""
        return gains.c if self.c_schedule is None else self.c_schedule(gains, options)

    def describe(self, options: dict) -> str:
        """``"modified, e=1.0, limit=elementwise"``: the name and its options, for summaries."""
        parts = [self.name] + [f"{kw.name}={options[kw.name]}" for kw in self.keywords if kw.name in options]
        return ", ".join(parts)
