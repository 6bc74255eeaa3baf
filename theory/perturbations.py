"""Perturbation distributions for beta_ij(k) (eq. (9), condition C5), and the stream contract.

Stream contract (every simulator relies on it; :mod:`bcast.sim.engine`'s two
backends and the oracle :mod:`bcast.sim.reference` follow it, so they see the
same draws):

1. **Streams.**  Run r draws its perturbations from its own generator,
   ``default_rng(SeedSequence(seed, spawn_key=(*stream_key, first_run + r)))``
   (PCG64), and its measurement noise from the child ``spawn_key=(..., r, 0)``
   (:func:`bcast.sim.config.run_streams`); nothing else draws from them, so run
   r never depends on how many runs are batched with it.
2. **Words.**  Every draw consumes whole 64-bit words of the generator
   (``bit_generator.random_raw``); a double is one word, ``(w >> 11) * 2**-53``
   (what ``Generator.random`` returns).
3. **Steps.**  The unit of drawing is one step's block ``(N, n)`` (robot-major:
   element ``(i, j)`` is number ``e = i n + j``).  ``sample(rng, (*lead, N, n))``
   draws ``prod(lead)`` consecutive blocks, and each block consumes a fixed
   number of words, :meth:`Perturbation.words_per_step` ``(N, n)``.  Hence
   drawing C blocks at once (``(C, N, n)``, any chunking) equals C step-by-step
   draws of ``(N, n)`` bit for bit, and the oracle may draw a step's block and
   hand robot i its row i (what it does, robot by robot).
   A shape with fewer than two axes is one block: ``(m,)`` is ``(1, m)``.
4. **Laws.**

   - ``bernoulli``: +-1 with probability 1/2 each, the paper's eq. (9).  One bit
     per sign: a block of m = N n signs takes ``ceil(m / 64)`` words; sign e is
     bit ``e % 64`` (least significant first) of word ``e // 64``; bit 1 is +1,
     bit 0 is -1.  The unused high bits of the block's last word are discarded,
     so every step takes the same number of words.
   - ``segmented-uniform``: uniform on [-b, -a] u [a, b] (defaults a=0.5, b=1.5):
     two doubles per element, (sign u0 < 1/2 -> -1, magnitude a + (b - a) u1).
   - ``uniform``: uniform on (-1, 1), ``2u - 1 + 2**-53``, one double per element.
     Violates C5: E|1/beta| = oo.
   - ``normal``: standard normal, ``ndtri(u)`` (u = 0 -> 2**-54), one double per
     element.  Violates C5: unbounded and E|1/beta| = oo.

   The double-based laws are elementwise, so any split of a block agrees too.
   The measurement noise of ``feedback="noise"`` is ``normal``, one double per
   step k < K from the noise stream.

(Until this contract, a Bernoulli sign took one double, ``u < 1/2 -> -1``:
every seeded Bernoulli trajectory changed with it.)

``sympy_variable()`` gives the same law as a ``sympy.stats`` random symbol,
used by ``bcast.theory.conditions.check_c5`` to compute moments exactly
(sympy and scipy are imported only when needed: a simulation never loads sympy).
"""
from __future__ import annotations

import numpy as np

from bcast.errors import InputError, require_finite

PERTURBATION_NAMES = ("bernoulli", "segmented-uniform", "uniform", "normal")
#: The law of beta_ij when none is given: the paper's, eq. (9) (the one copy of this default;
#: ``bcast.sim.config.DEFAULTS``, the facade and the CLI read it).
DEFAULT_PERTURBATION = "bernoulli"

# Half the spacing of rng.random()'s grid (multiples of 2**-53): shifting 2u - 1
# by it gives odd multiples of 2**-53, exactly symmetric and never 0 or ±1.
_HALF_GRID = 2.0**-53


def _shape(shape) -> tuple:
    if isinstance(shape, (int, np.integer)):
        return (int(shape),)
    return tuple(int(s) for s in shape)


class Perturbation:
    """Base class: a distribution of beta_ij with a step-invariant sampler (the stream contract above).

    Double-based laws set ``DOUBLES_PER_ELEMENT`` and implement ``_transform(u)``
    (u has the trailing axis of doubles when ``DOUBLES_PER_ELEMENT > 1``); every
    law implements ``sympy_variable()``.
    """

    name = ""
    bounded = True
    symmetric = True
    DOUBLES_PER_ELEMENT = 1

    def __init__(self, **params):
        self.params = params

    def words_per_step(self, N: int, n: int) -> int:
        """64-bit words one step's block (N, n) consumes (contract item 3)."""
        return N * n * self.DOUBLES_PER_ELEMENT

    def sample(self, rng: np.random.Generator, shape) -> np.ndarray:
        """Draws of shape ``shape`` = ``(*lead, N, n)``: ``prod(lead)`` consecutive step blocks."""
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

    def written(self) -> dict:
        """The law as the kernel's certificates name it: its name and its parameters as exact decimals."""
        return {"law": self.name, **{key: repr(float(value)) for key, value in self.params.items()}}

    def __repr__(self):
        args = ", ".join(f"{key}={value!r}" for key, value in self.params.items())
        return f"make_perturbation({self.name!r}{', ' if args else ''}{args})"


def _blocks(shape: tuple) -> tuple[int, int]:
    """(number of step blocks, elements per block) of a draw of ``shape`` (contract item 3)."""
    if len(shape) < 2:
        return 1, int(np.prod(shape, dtype=np.int64))
    return int(np.prod(shape[:-2], dtype=np.int64)), shape[-2] * shape[-1]


#: Bit positions 0..63 of a word, least significant first.
_BIT = np.arange(64, dtype=np.uint64)


def signs_from_words(words: np.ndarray, m: int) -> np.ndarray:
    """The first ``m`` signs (+-1.0) of each row of ``words`` (..., W): bit e % 64 of word e // 64, 1 -> +1."""
    bits = (words[..., :, None] >> _BIT) & np.uint64(1)
    bits = bits.reshape(*words.shape[:-1], words.shape[-1] * 64)[..., :m]
    return bits.astype(np.float64) * 2.0 - 1.0


class Bernoulli(Perturbation):
    """+-1 with probability 1/2 each (eq. (9)): one bit per sign, ``ceil(N n / 64)`` words per step."""

    name = "bernoulli"
    DOUBLES_PER_ELEMENT = None  # bit-based

    def words_per_step(self, N: int, n: int) -> int:
        return -(-N * n // 64)

    def sample(self, rng: np.random.Generator, shape) -> np.ndarray:
        shape = _shape(shape)
        blocks, m = _blocks(shape)
        words_per_block = -(-m // 64)
        words = rng.bit_generator.random_raw(blocks * words_per_block)
        words = np.asarray(words, dtype=np.uint64).reshape(blocks, words_per_block)
        return signs_from_words(words, m).reshape(shape)

    def sympy_variable(self):
        import sympy.stats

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
        import sympy
        import sympy.stats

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
        import sympy.stats

        return sympy.stats.Uniform("beta", -1, 1)


class Normal(Perturbation):
    """Standard normal: ``ndtri(u)``, with u = 0 mapped to 2**-54 (finite, about -8.3)."""

    name = "normal"
    bounded = False

    def _transform(self, u):
        from scipy.special import ndtri

        return ndtri(np.where(u > 0.0, u, 2.0**-54))

    def sympy_variable(self):
        import sympy.stats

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


def as_perturbation(value) -> Perturbation:
    """A law of beta_ij from what a user may give: a name of PERTURBATION_NAMES, or a Perturbation (unchanged).

    None is :data:`DEFAULT_PERTURBATION`.  Anything else is an InputError naming the known laws.
    """
    if value is None:
        value = DEFAULT_PERTURBATION
    if isinstance(value, Perturbation):
        return value
    if isinstance(value, str):
        return make_perturbation(value)
    raise InputError(f"perturbation must be one of {', '.join(PERTURBATION_NAMES)} or a Perturbation "
                     f"(bcast.theory.perturbations.make_perturbation), got {value!r}")
