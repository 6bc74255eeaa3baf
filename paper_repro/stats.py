"""Summary statistics and confidence intervals for the reproduction.

Convergence times arrive as an int array with ``-1`` for a run that never
reached the threshold within K steps (censored).  Statistics are over the
converged runs; the censored ones are counted and reported, never dropped
silently.  Standard deviations are sample ones (ddof=1); the paper does not
say which it used (with 10 runs the two differ by a factor 1.054).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.special import stdtrit  # Student's t quantile; scipy.stats.t.ppf calls it, without scipy.stats' import

NOT_CONVERGED = -1


def split_times(times) -> tuple[np.ndarray, int]:
    """(times of the runs that converged as float, number that did not)."""
    times = np.asarray(times)
    done = times[times >= 0].astype(float)
    return done, int(times.size - done.size)


def summarize(times) -> dict:
    """runs, converged, not_converged, min, max, mean, std (ddof=1) of converged runs."""
    done, missing = split_times(times)
    out = {"runs": int(np.asarray(times).size), "converged": int(done.size), "not_converged": missing}
    if done.size:
        out.update(
            min=int(done.min()),
            max=int(done.max()),
            mean=float(done.mean()),
            std=float(done.std(ddof=1)) if done.size > 1 else None,
        )
    else:
        out.update(min=None, max=None, mean=None, std=None)
    return out


def mean_ci(values, level: float = 0.95) -> list[float] | None:
    """Student-t confidence interval for the mean; None with fewer than 2 values."""
    values = np.asarray(values, dtype=float)
    if values.size < 2:
        return None
    half = stdtrit(values.size - 1, 0.5 + level / 2) * values.std(ddof=1) / math.sqrt(values.size)
    m = float(values.mean())
    return [m - float(half), m + float(half)]


def bootstrap_resample(values, rng: np.random.Generator, resamples: int, size: int | None = None) -> np.ndarray:
    """(resamples, size) draws with replacement from values (size defaults to len)."""
    values = np.asarray(values, dtype=float)
    size = values.size if size is None else size
    return values[rng.integers(0, values.size, size=(resamples, size))]


def percentile_interval(samples, level: float = 0.95) -> list[float]:
    lo, hi = np.quantile(np.asarray(samples, dtype=float), [0.5 - level / 2, 0.5 + level / 2])
    return [float(lo), float(hi)]


def std_ci(values, rng: np.random.Generator, resamples: int, level: float = 0.95) -> list[float] | None:
    """Bootstrap percentile interval for the (ddof=1) standard deviation."""
    values = np.asarray(values, dtype=float)
    if values.size < 3:
        return None
    draws = bootstrap_resample(values, rng, resamples)
    return percentile_interval(draws.std(axis=1, ddof=1), level)


def small_sample_ranges(values, rng: np.random.Generator, resamples: int, size: int,
                        level: float = 0.95) -> dict | None:
    """What a `size`-run experiment like the paper's would show under our simulation.

    Draws `resamples` sets of `size` runs (with replacement) from our converged
    runs and returns the central `level` range of each set's min, max, mean and
    std.  A paper value outside its range is unlikely (< 1 - level) if the
    paper's runs came from the same distribution as ours.
    """
    values = np.asarray(values, dtype=float)
    if values.size < 2:
        return None
    draws = bootstrap_resample(values, rng, resamples, size)
    return {
        "min": percentile_interval(draws.min(axis=1), level),
        "max": percentile_interval(draws.max(axis=1), level),
        "mean": percentile_interval(draws.mean(axis=1), level),
        "std": percentile_interval(draws.std(axis=1, ddof=1), level),
    }


def improvement_ci(standard, modified, rng: np.random.Generator, resamples: int,
                   level: float = 0.95) -> dict | None:
    """1 - mean(modified)/mean(standard) with a bootstrap percentile interval."""
    standard = np.asarray(standard, dtype=float)
    modified = np.asarray(modified, dtype=float)
    if standard.size < 2 or modified.size < 2:
        return None
    point = 1.0 - modified.mean() / standard.mean()
    s = bootstrap_resample(standard, rng, resamples).mean(axis=1)
    m = bootstrap_resample(modified, rng, resamples).mean(axis=1)
    return {"value": float(point), "ci95": percentile_interval(1.0 - m / s, level)}


def inside(value, interval) -> bool | None:
    """True when value lies in the closed interval; None when either is missing."""
    if value is None or interval is None:
        return None
    return bool(interval[0] <= value <= interval[1])


# ---------------------------------------------------------------- cost curves (Table 2's criterion)


def running_median(values, width: int) -> np.ndarray:
    """Trailing running median: entry i is the median of ``values[i : i + width]`` (len - width + 1 entries)."""
    from numpy.lib.stride_tricks import sliding_window_view

    return np.median(sliding_window_view(np.asarray(values, dtype=float), width), axis=-1)


def running_median_tail(cost, horizon: int, tail: float = 0.1, points: int = 21) -> np.ndarray:
    """M(k) at ``points`` equally spaced k through the last ``tail`` of the horizon.

    M(k) is the median of ``cost[:, j]`` over the ``w = round(tail * horizon)``
    steps j in (k - w, k]; the k run from ``horizon - w`` to ``horizon``.
    ``cost`` is (R, >= horizon + 1); returns (R, points), the last column M(horizon).
    """
    from numpy.lib.stride_tricks import sliding_window_view

    cost = np.asarray(cost, dtype=float)
    w = max(1, int(round(tail * horizon)))
    if horizon - 2 * w + 1 < 0 or cost.shape[1] < horizon + 1:
        raise ValueError(f"horizon {horizon} needs {2 * w} recorded steps of J and at most {cost.shape[1] - 1}")
    segment = cost[:, horizon - 2 * w + 1: horizon + 1]  # windows ending at k = horizon - w .. horizon
    ends = np.unique(np.linspace(0, w, points).round().astype(int))  # window index 0 .. w
    windows = sliding_window_view(segment, w, axis=1)[:, ends]
    return np.median(windows, axis=-1)


def cost_curve_outcomes(cost, divergence_step, horizon: int, factor: float = 2.0, tail: float = 0.1,
                        points: int = 21) -> np.ndarray:
    """Per run, the cost curve's outcome at ``horizon`` (config.CostRule): 'diverge', 'converge' or
    'no-convergence'.

    'diverge': the run diverged at a step <= horizon (``divergence_step`` >= 0,
    -1 for never).  'converge': not diverged, every M(k) of
    :func:`running_median_tail` within ``[M(K) / factor, factor M(K)]``, and
    M(K) <= J(x(0)) (``cost[:, 0]``).  'no-convergence': otherwise.
    """
    cost = np.asarray(cost, dtype=float)
    step = np.asarray(divergence_step)
    diverged = (step >= 0) & (step <= horizon)
    settled = np.zeros(diverged.shape, dtype=bool)
    live = np.flatnonzero(~diverged)
    if live.size:
        with np.errstate(all="ignore"):
            m = running_median_tail(cost[live], horizon, tail, points)
            final = m[:, -1:]
            ok = np.isfinite(m).all(axis=1)
            ok &= ((m <= factor * final) & (m >= final / factor)).all(axis=1)
            ok &= final[:, 0] <= cost[live, 0]
        settled[live] = ok
    return np.where(diverged, "diverge", np.where(settled, "converge", "no-convergence"))
