"""Perturbation distributions for beta_ij(k) (eq. (9), condition C5).

Stream contract (the simulator relies on it): every sampler is a fixed
transform of ``rng.random(...)`` doubles, ``DOUBLES_PER_ELEMENT`` of them per
element laid out on a trailing axis, so that ``sample(rng, (C, *s))`` equals
stacking C consecutive ``sample(rng, s)`` calls bit for bit (numpy's
Generator fills ``random`` in C order from one stream).

- ``bernoulli``: ±1 with probability 1/2 each, the paper's eq. (9).
- ``segmented-uniform``: uniform on [-b, -a] ∪ [a, b] (defaults a=0.5, b=1.5);
  two doubles per element, (sign, magnitude).
- ``uniform``: uniform on (-1, 1).  Violates C5: E|1/beta| = ∞.
- ``normal``: standard normal via ``scipy.special.ndtri``.  Violates C5:
  unbounded and E|1/beta| = ∞.

``sympy_variable()`` gives the same law as a ``sympy.stats`` random symbol,
used by ``bcast.theory.conditions.check_c5`` to compute moments exactly.
"""
from __future__ import annotations

import numpy as np
import scipy.special
import sympy
import sympy.stats

from bcast.errors import InputError, require_finite

PERTURBATION_NAMES = ("bernoulli", "segmented-uniform", "uniform", "normal")

# Half the spacing of rng.random()'s grid (multiples of 2**-53): shifting 2u - 1
# by it gives odd multiples of 2**-53, exactly symmetric and never 0 or ±1.
_HALF_GRID = 2.0**-53


def _shape(shape) -> tuple:
    if isinstance(shape, (int, np.integer)):
        return (int(shape),)
    return tuple(int(s) for s in shape)


class Perturbation:
    """Base class: a distribution of beta_ij with a chunk-invariant sampler.

    Subclasses set ``name``, ``bounded``, ``symmetric``, ``DOUBLES_PER_ELEMENT``
    and implement ``_transform(u)`` (u has the trailing axis of doubles when
    ``DOUBLES_PER_ELEMENT > 1``) and ``sympy_variable()``.
    """

    name = ""
    bounded = True
    symmetric = True
    DOUBLES_PER_ELEMENT = 1

    def __init__(self, **params):
        self.params = params

    def sample(self, rng: np.random.Generator, shape) -> np.ndarray:
        """Draws of shape ``shape``; consumes ``prod(shape) * DOUBLES_PER_ELEMENT`` doubles."""
        shape = _shape(shape)
        if self.DOUBLES_PER_ELEMENT == 1:
            u = rng.random(shape)
        else:
            u = rng.random((*shape, self.DOUBLES_PER_ELEMENT))
        return self._transform(u)

    def _transform(self, u: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def sympy_variable(self):
        raise NotImplementedError  # pragma: no cover - abstract

    def __repr__(self):
        args = ", ".join(f"{key}={value!r}" for key, value in self.params.items())
        return f"make_perturbation({self.name!r}{', ' if args else ''}{args})"


class Bernoulli(Perturbation):
    """±1 with probability 1/2 each (eq. (9)): ``where(u < 0.5, -1, 1)``."""

    name = "bernoulli"

    def _transform(self, u):
        return np.where(u < 0.5, -1.0, 1.0)

    def sympy_variable(self):
        return sympy.stats.Rademacher("beta")


class SegmentedUniform(Perturbation):
    """Uniform on [-b, -a] ∪ [a, b], 0 < a < b; doubles (sign, magnitude) per element."""

    name = "segmented-uniform"
    DOUBLES_PER_ELEMENT = 2

    def __init__(self, a=0.5, b=1.5):
        a = require_finite("segmented-uniform a", a)
        b = require_finite("segmented-uniform b", b)
        if not 0 < a < b:
            raise InputError(f"segmented-uniform needs 0 < a < b, got a={a!r}, b={b!r}")
        super().__init__(a=a, b=b)
        self.a, self.b = a, b

    def _transform(self, u):
        sign = np.where(u[..., 0] < 0.5, -1.0, 1.0)
        return sign * (self.a + (self.b - self.a) * u[..., 1])

    def sympy_variable(self):
        from bcast.theory.gains import exact_number

        a = sympy.Rational(str(exact_number("a", self.a)))
        b = sympy.Rational(str(exact_number("b", self.b)))
        beta = sympy.Symbol("beta", real=True)
        height = 1 / (2 * (b - a))
        pdf = sympy.Piecewise(
            (height, (beta >= a) & (beta <= b)),
            (height, (beta >= -b) & (beta <= -a)),
            (0, True),
        )
        return sympy.stats.ContinuousRV(beta, pdf, set=sympy.Union(sympy.Interval(-b, -a), sympy.Interval(a, b)))


class Uniform(Perturbation):
    """Uniform on (-1, 1): ``2u - 1 + 2**-53``, an exactly symmetric grid without 0."""

    name = "uniform"

    def _transform(self, u):
        return (2.0 * u - 1.0) + _HALF_GRID

    def sympy_variable(self):
        return sympy.stats.Uniform("beta", -1, 1)


class Normal(Perturbation):
    """Standard normal: ``ndtri(u)``, with u = 0 mapped to 2**-54 (finite, about -8.3)."""

    name = "normal"
    bounded = False

    def _transform(self, u):
        return scipy.special.ndtri(np.where(u > 0.0, u, 2.0**-54))

    def sympy_variable(self):
        return sympy.stats.Normal("beta", 0, 1)


_CLASSES = {cls.name: cls for cls in (Bernoulli, SegmentedUniform, Uniform, Normal)}


def make_perturbation(name: str, **params) -> Perturbation:
    """The perturbation ``name`` (one of PERTURBATION_NAMES) with its parameters.

    Only ``segmented-uniform`` takes parameters (``a``, ``b``).
    """
    cls = _CLASSES.get(name)
    if cls is None:
        raise InputError(f"unknown perturbation {name!r}; choose from {', '.join(PERTURBATION_NAMES)}")
    allowed = {"a", "b"} if cls is SegmentedUniform else set()
    unknown = sorted(set(params) - allowed)
    if unknown:
        raise InputError(f"perturbation {name!r} takes no parameter {', '.join(unknown)}")
    return cls(**params)
