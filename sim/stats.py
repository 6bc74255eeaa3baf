"""Deterministic 95% intervals for a sweep cell's runs (no resampling: same runs, same interval).

- :func:`median_interval`: the distribution-free order-statistic interval for
  the median.  With the n values sorted, ``[x_(l), x_(n+1-l)]`` covers the
  median with probability ``1 - 2 P(B <= l - 1)``, B ~ Binomial(n, 1/2), for any
  continuous law; ``l`` is the largest with coverage >= 95%, decided in exact
  integer arithmetic for n <= :data:`EXACT_BINOMIAL_UP_TO`.  With ties (integer
  convergence times) the coverage is at least as large.  None for n < 6
  (n = 5: even ``[min, max]`` covers only 93.75%).
- :func:`mean_interval`: Student t, ``mean +- t_{0.975, n-1} s / sqrt(n)`` with
  the sample std (ddof = 1); None for n < 2.
- :func:`proportion_interval`: the exact Clopper-Pearson interval for k
  successes out of n (beta quantiles).
"""
from __future__ import annotations

import math

import numpy as np

LEVEL = 0.95
#: Largest n for which the order-statistic rank is found with exact integers (scipy above).
EXACT_BINOMIAL_UP_TO = 2000
_TAIL = (1 - LEVEL) / 2  # 0.025 = 1/40

METHODS = {
    "median": "distribution-free order-statistic interval [x_(l), x_(n+1-l)], Binomial(n, 1/2) ranks, "
              "coverage >= 95% (none below n = 6)",
    "mean": "Student t interval mean +- t(0.975, n-1) s/sqrt(n), sample std ddof=1 (none below n = 2)",
    "fraction": "exact Clopper-Pearson interval (beta quantiles)",
}


def median_rank(n: int) -> int | None:
    """The 1-based rank l of the interval's lower end for n values, or None (n < 6)."""
    if n < 6:
        return None
    if n <= EXACT_BINOMIAL_UP_TO:
        # largest l with P(B <= l-1) <= 1/40, i.e. 40 * sum_{i<l} C(n, i) <= 2^n
        total, l, limit = 0, 0, 2**n
        while 40 * (total + math.comb(n, l)) <= limit:
            total += math.comb(n, l)
            l += 1
        return l
    from scipy.stats import binom

    l = int(binom.ppf(_TAIL, n, 0.5))
    while binom.cdf(l - 1, n, 0.5) > _TAIL:
        l -= 1
    while binom.cdf(l, n, 0.5) <= _TAIL:
        l += 1
    return l


def median_interval(values) -> tuple[float, float] | None:
    """95% interval for the median of ``values`` (may hold +inf); see the module docstring."""
    values = np.sort(np.asarray(values, dtype=float))
    l = median_rank(values.size)
    if l is None:
        return None
    return float(values[l - 1]), float(values[values.size - l])


def median(values) -> float | None:
    """The sample median (mean of the two middle values for even n); None when empty; may be inf."""
    values = np.sort(np.asarray(values, dtype=float))
    if values.size == 0:
        return None
    mid = values.size // 2
    if values.size % 2:
        return float(values[mid])
    lo, hi = values[mid - 1], values[mid]
    return float(hi) if lo == hi else float((lo + hi) / 2)


def mean_interval(values) -> tuple[float, float] | None:
    """Student t 95% interval for the mean; None for fewer than 2 values."""
    from scipy.special import stdtrit  # what scipy.stats.t.ppf calls, without scipy.stats' import (~0.8 s)

    values = np.asarray(values, dtype=float)
    if values.size < 2:
        return None
    half = float(stdtrit(values.size - 1, 1 - _TAIL)) * float(values.std(ddof=1)) / math.sqrt(values.size)
    centre = float(values.mean())
    return centre - half, centre + half


def proportion_interval(successes: int, n: int) -> tuple[float, float] | None:
    """Exact Clopper-Pearson 95% interval for ``successes`` out of ``n``; None for n = 0."""
    from scipy.special import betaincinv  # the beta quantile scipy.stats.beta.ppf calls

    if n == 0:
        return None
    lo = 0.0 if successes == 0 else float(betaincinv(successes, n - successes + 1, _TAIL))
    hi = 1.0 if successes == n else float(betaincinv(successes + 1, n - successes, 1 - _TAIL))
    return lo, hi


__all__ = ["LEVEL", "METHODS", "median", "median_interval", "median_rank", "mean_interval",
           "proportion_interval"]
