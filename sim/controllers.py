"""Broadcast controllers as pairs of pure functions (optax style).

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

The global controller G of eq. (5), ``y = f(J)``, is :func:`feedback`.
"""
from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from bcast.errors import InputError, require_nonnegative, require_positive

CONTROLLER_NAMES = ("standard", "modified", "cdrm")
LIMIT_NAMES = ("elementwise", "euclidean")
FEEDBACK_NAMES = ("identity", "log", "quantize", "noise")

CDRM_READING = (
    "CDRM is an interpretation (READING.md): the random movement has constant "
    "length c_bar (c(k) replaced by c_bar), the deterministic step is the "
    "standard eq. (4) with that c_bar"
)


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
    name: str = ""
    spec: dict = {}


class Limit(NamedTuple):
    """A deterministic-step transform: ``apply(d) -> (limited_d, active)``.

    ``d`` has shape (..., N, n); ``active`` has shape (...) and says whether any
    element (or robot) was limited.  ``e`` is the level (None for identity).
    """

    name: str
    e: float | None
    apply: Callable


class Feedback(NamedTuple):
    """Global controller f of eq. (5): ``apply(J, z) -> y``.

    ``z`` are standard-normal measurement draws of J's shape, used only when
    ``needs_noise`` (the caller draws them from the run's measurement stream,
    so ``apply`` stays pure).
    """

    name: str
    q: float | None
    sigma: float | None
    needs_noise: bool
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
    """gamma of eq. (7): elementwise ``sign(d) min(|d|, e)`` (READING.md)."""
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


def make_limit(limit: str, e: float) -> Limit:
    """``saturate(e)`` for ``"elementwise"``, ``project_ball(e)`` for ``"euclidean"``."""
    if limit == "elementwise":
        return saturate(e)
    if limit == "euclidean":
        return project_ball(e)
    raise InputError(f"limit must be one of {', '.join(LIMIT_NAMES)}, got {limit!r}")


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


# ---------------------------------------------------------------- controllers


def _make_controller(name, a_of, c_of, limit: Limit, spec: dict) -> Controller:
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

    return Controller(init, step, name, spec)


def _gain_spec(gains) -> dict:
    return {
        "a": dict(getattr(gains.a, "spec", {}) or {}, kind=getattr(gains.a, "kind", None)),
        "c": dict(getattr(gains.c, "spec", {}) or {}, kind=getattr(gains.c, "kind", None)),
    }


def standard(gains) -> Controller:
    """The standard broadcast controller, eqs. (3)-(4)."""
    return _make_controller(
        "standard", gains.a, gains.c, identity(), {"controller": "standard", "gains": _gain_spec(gains)}
    )


def modified(gains, e: float, limit: str = "elementwise") -> Controller:
    """The modified controller, eqs. (3), (7)-(8): ``u = -xi2 - gamma(d)``.

    ``limit="elementwise"`` is the paper's gamma; ``"euclidean"`` projects each
    robot's d onto the ball of radius e (beyond the paper).
    """
    if e is None:
        raise InputError("the modified controller needs e (the saturation level), e.g. e=0.5")
    lim = make_limit(limit, e)
    spec = {"controller": "modified", "gains": _gain_spec(gains), "e": lim.e, "limit": limit}
    return _make_controller("modified", gains.a, gains.c, lim, spec)


def cdrm(gains, c_bar: float) -> Controller:
    """CDRM, an interpretation (READING.md): c(k) replaced by the constant c_bar.

    The random movement is ``c_bar beta``; the deterministic step is the
    standard eq. (4) with ``c = c_bar``; a(k) is unchanged.
    """
    c_bar = require_positive("c_bar", c_bar)
    spec = {
        "controller": "cdrm",
        "gains": _gain_spec(gains),
        "c_bar": c_bar,
        "interpretation": CDRM_READING,
    }
    return _make_controller("cdrm", gains.a, lambda k: c_bar, identity(), spec)


def make_controller(controller: str, gains, *, e=None, c_bar=None, limit="elementwise") -> Controller:
    """Controller by name: ``standard``, ``modified`` (needs e) or ``cdrm`` (needs c_bar)."""
    if controller == "standard":
        return standard(gains)
    if controller == "modified":
        return modified(gains, e, limit)
    if controller == "cdrm":
        if c_bar is None:
            raise InputError("the cdrm controller needs c_bar")
        return cdrm(gains, c_bar)
    raise InputError(f"controller must be one of {', '.join(CONTROLLER_NAMES)}, got {controller!r}")


# ---------------------------------------------------------------- global controller


def feedback(name: str = "identity", q: float | None = None, sigma: float | None = None) -> Feedback:
    """The global controller's f of eq. (5), ``y(k) = f(J(x(k)))``.

    - ``identity``: y = J (the paper's choice);
    - ``log``: y = log J;
    - ``quantize``: y = q round(J / q) (round half to even), needs q > 0;
    - ``noise``: y = J + sigma z, z ~ N(0, 1) from the run's measurement stream,
      needs sigma >= 0.
    """
    if name == "identity":
        return Feedback(name, None, None, False, lambda J, z=None: J)
    if name == "log":

        def log_apply(J, z=None):
            with np.errstate(all="ignore"):
                return np.log(J)

        return Feedback(name, None, None, False, log_apply)
    if name == "quantize":
        if q is None:
            raise InputError("feedback 'quantize' needs q (the quantisation step), e.g. q=0.1")
        q = require_positive("q", q)

        def quantize_apply(J, z=None):
            with np.errstate(all="ignore"):
                return q * np.round(J / q)

        return Feedback(name, q, None, False, quantize_apply)
    if name == "noise":
        if sigma is None:
            raise InputError("feedback 'noise' needs sigma (the measurement-noise std), e.g. sigma=0.01")
        sigma = require_nonnegative("sigma", sigma)

        def noise_apply(J, z):
            with np.errstate(all="ignore"):
                return J + sigma * z

        return Feedback(name, None, sigma, True, noise_apply)
    raise InputError(f"feedback must be one of {', '.join(FEEDBACK_NAMES)}, got {name!r}")
