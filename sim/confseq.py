"""Confidence sequences for bounded means: intervals valid at every number of runs at once.

A *confidence sequence* (CS) at level 1 - alpha is a sequence of intervals
C_1, C_2, ... with ``P(mu in C_t for every t) >= 1 - alpha``: whoever looks
after every run and stops when they like (when the interval excludes 0, when
it is narrow enough) keeps the guarantee.  A fixed-n interval does not: looked
at after every batch it misses far more often than alpha (``tests/test_confseq.py``
measures both).

The construction is the **hedged-capital betting CS** of Waudby-Smith and
Ramdas (2023), "Estimating means of bounded random variables by betting",
JRSS-B 86(1), 1-27 (Section 4 and Theorem 3 of arXiv:2010.09686; its
reference implementation is the ``confseq`` package's ``betting.hedged_cs``).
For observations x_i in [0, 1] with mean mu and a candidate mean m,

    K+_t(m) = prod_{i<=t} (1 + l+_i(m) (x_i - m)),   K-_t(m) = prod_{i<=t} (1 - l-_i(m) (x_i - m)),
    K_t(m)  = max(theta K+_t(m), (1 - theta) K-_t(m)),                    theta = 1/2,

K+ and K- are nonnegative martingales at m = mu (each factor has mean 1 there), so by
Ville's inequality applied to each, ``P(exists t: K_t(mu) >= 1/alpha) <= theta alpha + (1 - theta) alpha
= alpha``, and
``C_t = {m : K_t(m) < 1/alpha}`` is a CS.  The bets are the paper's
*predictable plug-in* ones (its eq. for lambda^PrPl), truncated so that no
factor can reach 0:

    l_t = sqrt(2 log(2/alpha) / (s2_{t-1} t log(1 + t))),
    mu_t = (1/2 + sum_{i<=t} x_i) / (t + 1),  s2_t = (1/4 + sum_{i<=t} (x_i - mu_i)^2) / (t + 1),  s2_0 = 1/4,
    l+_t(m) = min(l_t, c/m),  l-_t(m) = min(l_t, c/(1 - m)),               c = 1/2.

l_t uses x_1 .. x_{t-1} only, so the bets of run t never depend on how
many runs come after it.  K+_t(m) is nonincreasing and K-_t(m) nondecreasing
in m (each factor is), so C_t is an interval (l*, u*) and each end is found by
a safeguarded regula falsi on one monotone function (a bracket narrower than
2**-:data:`BISECTION_STEPS` of [0, 1]).  **Conservative by construction**: the reported ends are points that
the bisection saw excluded (or 0 and 1), so the reported interval contains
C_t; a candidate is excluded only when its log capital exceeds log(1/alpha)
by :data:`EXCLUSION_SLACK` (covering the rounding of the sum of logs).  Across
the looks the intervals are intersected (a CS stays valid under its running
intersection); should that ever be empty (an event of probability <= alpha),
the current look's own interval is kept.

Variables on ``[lower, upper]`` are rescaled to [0, 1] and back: a convergence
time capped at K (a run that never converged counts as K) on [0, K], a paired
difference of two such times on [-K, K], a 0/1 outcome on [0, 1].

Everything here is numpy over leading axes (many independent experiments at
once, e.g. the coverage test's 1,000), deterministic: the same data give the
same intervals.
"""
from __future__ import annotations

import math

import numpy as np

#: The truncation c of the bets and the hedging weight theta (the paper's and confseq's defaults).
TRUNCATION = 0.5
THETA = 0.5
#: Halvings of [0, 1] per end of the interval: the ends are within 2**-32 (2.3e-10 of the range) of the exact ones,
#: outside them.
BISECTION_STEPS = 32
#: A candidate is excluded only when log K(m) >= log(1/alpha) + this (rounding of the log sum, ~1e-13 relative).
EXCLUSION_SLACK = 1e-9

METHOD = ("hedged-capital betting confidence sequence (Waudby-Smith & Ramdas 2023, JRSS-B, Theorem 3) with "
          "predictable plug-in bets, c = 1/2, theta = 1/2; ends by a bracketing root search, rounded outward; running "
          "intersection over the looks; anytime-valid: it covers at every number of runs at once")


def check_alpha(alpha) -> float:
    """``alpha`` as a float in (0, 1), else ValueError (the facade turns it into an InputError)."""
    if isinstance(alpha, bool) or not isinstance(alpha, (int, float, np.integer, np.floating)):
        raise ValueError(f"alpha must be a number in (0, 1), got {alpha!r}")
    alpha = float(alpha)
    if not 0 < alpha < 1:
        raise ValueError(f"alpha must be in (0, 1), got {alpha!r}")
    return alpha


def plugin_bets(x, alpha: float) -> np.ndarray:
    """The predictable plug-in bets l_1 .. l_t (module docstring) of ``x`` (..., t) in [0, 1].

    Bet i depends on x_1 .. x_{i-1} only (prefix-consistent: the bets of a prefix are a prefix of the bets).
    """
    x = np.asarray(x, dtype=float)
    t = np.arange(1, x.shape[-1] + 1, dtype=float)
    mu = (0.5 + np.cumsum(x, axis=-1)) / (t + 1)
    s2 = (0.25 + np.cumsum((x - mu) ** 2, axis=-1)) / (t + 1)
    previous = np.concatenate([np.full(x.shape[:-1] + (1,), 0.25), s2[..., :-1]], axis=-1)
    return np.sqrt(2 * math.log(2 / alpha) / (previous * t * np.log1p(t)))


def _log_capital(x, bets, m, side: int) -> np.ndarray:
    """log K+_t(m) (side +1) or log K-_t(m) (side -1) over the last axis; ``m`` has the leading shape."""
    m = np.asarray(m, dtype=float)
    room = m if side > 0 else 1 - m  # the bet's cap c / m or c / (1 - m)
    with np.errstate(divide="ignore"):
        cap = np.where(room > 0, TRUNCATION / np.where(room > 0, room, 1.0), np.inf)[..., None]
    step = np.minimum(bets, cap)
    step *= x - m[..., None]
    if side < 0:
        np.negative(step, out=step)
    return np.log1p(step, out=step).sum(axis=-1)  # each factor >= 1 - c > 0


def _margin(x, bets, m, side: int, alpha: float) -> np.ndarray:
    """log(weight K(m)) - log(1/alpha) - slack: m is excluded by this side exactly where it is >= 0."""
    weight = THETA if side > 0 else 1 - THETA
    return _log_capital(x, bets, m, side) + math.log(weight) - math.log(1 / alpha) - EXCLUSION_SLACK


def _end(x, bets, alpha: float, side: int) -> np.ndarray:
    """The lower end (side +1: the largest m the + capital excludes) or the upper end (side -1), outward.

    The excluded set is [0, l*] (+ side, K+ nonincreasing) or [u*, 1] (- side, K- nondecreasing).  A
    bracket (``outer`` excluded, ``inner`` kept) shrinks by safeguarded regula falsi on the monotone
    margin (a bisection every third step, so the width at least halves every three steps) until it is
    narrower than 2**-BISECTION_STEPS; ``outer`` is returned, so the interval reported contains C_t.
    """
    shape = x.shape[:-1]
    outer = np.zeros(shape) if side > 0 else np.ones(shape)  # the end of [0, 1] the excluded set touches
    inner = np.ones(shape) if side > 0 else np.zeros(shape)  # never excluded: K+(1) <= 1, K-(0) <= 1
    f_outer, f_inner = _margin(x, bets, outer, side, alpha), _margin(x, bets, inner, side, alpha)
    some = f_outer >= 0  # elsewhere nothing is excluded and the end stays at 0 (or 1)
    tolerance = 2.0 ** -BISECTION_STEPS
    for step in range(3 * BISECTION_STEPS):
        busy = some & (np.abs(inner - outer) > tolerance)
        if not busy.any():
            break
        if step % 3 == 2:
            share = np.full(shape, 0.5)
        else:
            with np.errstate(all="ignore"):
                share = np.clip(f_outer / (f_outer - f_inner), 1 / 64, 63 / 64)  # f_outer >= 0 > f_inner
        mid = outer + share * (inner - outer)
        f_mid = _margin(x, bets, mid, side, alpha)
        out, keep = busy & (f_mid >= 0), busy & (f_mid < 0)
        outer, f_outer = np.where(out, mid, outer), np.where(out, f_mid, f_outer)
        inner, f_inner = np.where(keep, mid, inner), np.where(keep, f_mid, f_inner)
    return outer


def unit_interval(x, alpha: float, bets=None) -> tuple[np.ndarray, np.ndarray]:
    """C_t of ``x`` (..., t) in [0, 1] at its last time t (no intersection with earlier looks)."""
    x = np.asarray(x, dtype=float)
    if bets is None:
        bets = plugin_bets(x, alpha)
    return _end(x, bets, alpha, +1), _end(x, bets, alpha, -1)


def intersect(previous, current) -> tuple[np.ndarray, np.ndarray]:
    """The running intersection of two looks' intervals; where it is empty, the current look's own."""
    lo = np.maximum(previous[0], current[0])
    hi = np.minimum(previous[1], current[1])
    empty = lo > hi
    return np.where(empty, current[0], lo), np.where(empty, current[1], hi)


def _unit(values, lower: float, upper: float) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    if not upper > lower:
        raise ValueError(f"bounds must satisfy lower < upper, got [{lower}, {upper}]")
    if values.size and (np.nanmin(values) < lower or np.nanmax(values) > upper or np.isnan(values).any()):
        raise ValueError(f"values outside their declared bounds [{lower}, {upper}]")
    return (values - lower) / (upper - lower)


def confidence_sequence(values, looks, *, alpha: float, lower: float = 0.0, upper: float = 1.0):
    """The CS of the mean of ``values`` (..., n) on [lower, upper] at each look: arrays (..., len(looks)) lo, hi.

    ``looks``: increasing run counts in 1..n at which the interval is read (each one the running
    intersection of the looks up to it).  The guarantee holds at every look simultaneously, however the
    looks were chosen, also from the data seen so far.
    """
    alpha = check_alpha(alpha)
    x = _unit(values, lower, upper)
    looks = [int(n) for n in looks]
    if any(b <= a for a, b in zip(looks, looks[1:])) or (looks and (looks[0] < 1 or looks[-1] > x.shape[-1])):
        raise ValueError(f"looks must increase within 1..{x.shape[-1]}, got {looks}")
    bets = plugin_bets(x, alpha)
    shape = x.shape[:-1]
    state = (np.zeros(shape), np.ones(shape))
    lo, hi = np.empty(shape + (len(looks),)), np.empty(shape + (len(looks),))
    for j, n in enumerate(looks):
        state = intersect(state, unit_interval(x[..., :n], alpha, bets[..., :n]))
        lo[..., j], hi[..., j] = state
    scale = upper - lower
    return lower + scale * lo, lower + scale * hi


class Sequence:
    """One confidence sequence read as data arrive (a batch at a time): the running intersection kept.

    ``add(values)`` appends a batch (1-d, on [lower, upper]) and returns the interval at the new run
    count; ``interval`` is the current one (the whole range before any data).  The result equals
    :func:`confidence_sequence` with a look after every batch, whatever the batch sizes.
    """

    def __init__(self, *, alpha: float, lower: float = 0.0, upper: float = 1.0):
        self.alpha, self.lower, self.upper = check_alpha(alpha), float(lower), float(upper)
        self.data = np.empty(0)
        self.total = 0.0  # the sum of the values as given (the mean without a round trip through [0, 1])
        self.state = (np.zeros(()), np.ones(()))

    @property
    def runs(self) -> int:
        return int(self.data.size)

    def add(self, values) -> tuple[float, float]:
        values = np.asarray(values, dtype=float).ravel()
        self.data = np.concatenate([self.data, _unit(values, self.lower, self.upper)])
        self.total += float(values.sum())
        if self.data.size:
            self.state = intersect(self.state, unit_interval(self.data, self.alpha))
        return self.interval

    @property
    def interval(self) -> tuple[float, float]:
        scale = self.upper - self.lower
        return (float(self.lower + scale * self.state[0]), float(self.lower + scale * self.state[1]))

    @property
    def mean(self) -> float | None:
        return None if not self.data.size else self.total / self.data.size


__all__ = ["BISECTION_STEPS", "EXCLUSION_SLACK", "METHOD", "Sequence", "THETA", "TRUNCATION", "check_alpha",
           "confidence_sequence", "intersect", "plugin_bets", "unit_interval"]
