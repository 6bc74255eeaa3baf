"""The global controller G of eq. (5), ``y(k) = f(J(x(k)))``: each f a spec in :data:`FEEDBACKS`.

- ``identity``: y = J (the paper's choice);
- ``log``: y = log J;
- ``quantize``: y = q round(J / q) (round half to even), keyword q > 0;
- ``noise``: y = J + sigma z, z ~ N(0, 1) from the run's measurement stream,
  keyword sigma >= 0.

A :class:`Feedback` is ``apply(J, z) -> y``; ``z`` are standard-normal
measurement draws of J's shape, used only when ``needs_noise`` (the caller draws
them from the run's measurement stream, so ``apply`` stays pure).
"""
from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from bcast.errors import InputError, require_nonnegative, require_positive
from bcast.registry import Registry
from bcast.sim.controllers.base import Keyword


class Feedback(NamedTuple):
    """Global controller f of eq. (5), built: ``apply(J, z) -> y``."""

    name: str
    q: float | None
    sigma: float | None
    needs_noise: bool
    apply: Callable


class FeedbackSpec(NamedTuple):
    """One f of eq. (5): name, help, keywords (as for controllers) and ``build(**options) -> Feedback``."""

    name: str
    help: str
    keywords: tuple
    build: Callable[..., Feedback]


def _identity():
    return Feedback("identity", None, None, False, lambda J, z=None: J)


def _log():
    def apply(J, z=None):
        with np.errstate(all="ignore"):
            return np.log(J)

    return Feedback("log", None, None, False, apply)


def _quantize(q):
    q = require_positive("q", q)

    def apply(J, z=None):
        with np.errstate(all="ignore"):
            return q * np.round(J / q)

    return Feedback("quantize", q, None, False, apply)


def _noise(sigma):
    sigma = require_nonnegative("sigma", sigma)

    def apply(J, z):
        with np.errstate(all="ignore"):
            return J + sigma * z

    return Feedback("noise", None, sigma, True, apply)


def _required(name, example):
    def default(context):
        raise InputError(f"feedback {'quantize' if name == 'q' else 'noise'!r} needs {name}, e.g. {name}={example}")

    return default


FEEDBACKS = Registry("feedback", [
    FeedbackSpec("identity", "y = J (the paper's choice)", (), _identity),
    FeedbackSpec("log", "y = log J", (), _log),
    FeedbackSpec("quantize", "y = q round(J/q)", (
        Keyword("q", "quantisation step q of y = q round(J/q) (> 0)", lambda v: require_positive("q", v),
                _required("q", 0.1), "none (required)", metavar="Q"),), _quantize),
    FeedbackSpec("noise", "y = J + sigma z, z ~ N(0, 1)", (
        Keyword("sigma", "measurement-noise std sigma of y = J + sigma z (>= 0)",
                lambda v: require_nonnegative("sigma", v), _required("sigma", 0.01), "none (required)",
                metavar="S"),), _noise),
])


def feedback(name: str = "identity", **options) -> Feedback:
    """The f of eq. (5) registered as ``name``, with its keywords (``q`` for quantize, ``sigma`` for noise).

    A keyword that ``name`` does not take is refused; a missing required one too.
    """
    spec = FEEDBACKS[name]
    own = {kw.name for kw in spec.keywords}
    for key, value in options.items():
        if value is not None and key not in own:
            raise InputError(f"{key} is used only by feedback {_owner(key)!r}, not by {name!r}; drop it")
    values = {}
    for kw in spec.keywords:
        value = options.get(kw.name)
        values[kw.name] = kw.default(None) if value is None else kw.parse(value)
    return spec.build(**values)


def _owner(key: str) -> str:
    return next((spec.name for spec in FEEDBACKS.values() if any(kw.name == key for kw in spec.keywords)), "?")
