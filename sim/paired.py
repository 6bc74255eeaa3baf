"""Paired comparison of two settings run on common random numbers (the same runs, seed by seed).

Two controllers (or gain sets) simulated with the same seed and stream key draw
the same beta(k) in run r (:func:`bcast.sim.config.run_streams`), so their
convergence times ``first[r]`` and ``second[r]`` form a pair.  The pairs are
correlated (on Table 3's consensus runs, about 0.9), so statistics that
resample or test the two samples as if they were independent are needlessly
wide; these use the pairing.  Used by ``bcast repro`` (Table 3 and its
reading sensitivity), ``bcast sweep`` (cells on common streams) and
``bcast design`` (the final evaluation); one computation for all three.

Convergence times arrive with ``NEVER = -1`` for a run that did not reach the
threshold (censored).  Two kinds of statistics, each labelled in
:data:`METHODS`:

- **every pair** (censoring is no obstacle): which of the two converged
  earlier, a run that never converged counting as later than any step and two
  such runs as a tie.  The shares get exact Clopper-Pearson intervals, and the
  exact two-sided *sign test* (Binomial(n, 1/2) over the n untied pairs) asks
  whether either is earlier more often than chance.
- **pairs where both converged** (the means need finite times): the paired
  differences ``second - first`` with the Student t interval of their mean and
  the paired t test; the ratio of means ``mean(second) / mean(first)`` with
  *Fieller's* interval for paired means (the R for which the paired t test on
  ``second - R first`` does not reject, the pairing entering through the
  covariance); and ``improvement = 1 - ratio`` (the paper's "32% faster" is
  ``1 - 945.7 / 1390.7``, first = standard, second = modified).

Everything here is a deterministic function of the two arrays (no resampling),
so the same runs give the same intervals.  :func:`paired_bootstrap` adds the
percentile bootstrap that resamples *pairs* (a caller-supplied generator) for
callers that report a bootstrap beside it.  p-values far below the float range
are kept as ``log10_p_value`` (exact integers for the sign test, mpmath's
regularised incomplete beta for the t test).
"""
from __future__ import annotations

import math

import numpy as np

from bcast.sim import stats

LEVEL = stats.LEVEL

METHODS = {
    "shares": "every pair: which converged earlier, a run that never converged counting as later than any step "
              "(two such runs: a tie); exact Clopper-Pearson 95% intervals",
    "sign_test": "exact two-sided sign test over the untied pairs: p = min(1, 2 P(B <= min(k, n - k))), "
                 "B ~ Binomial(n, 1/2)",
    "difference": "pairs where both converged: mean of second - first with the Student t 95% interval of the "
                  "paired differences, and the paired t test (two-sided)",
    "ratio": "pairs where both converged: mean(second) / mean(first) with Fieller's 95% interval for paired means "
             "(the R whose paired differences second - R first pass the t test), and improvement = 1 - ratio",
    "paired_bootstrap": "percentile bootstrap of 1 - mean(second) / mean(first), pairs resampled together",
}


def censored(times) -> np.ndarray:
    """Convergence times as floats with never (< 0) as +inf (later than any step)."""
    times = np.asarray(times)
    return np.where(times >= 0, times, np.inf).astype(float)


def _pairs(first, second) -> tuple[np.ndarray, np.ndarray]:
    a, b = np.asarray(first), np.asarray(second)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"paired times need two 1-d arrays of one length, got shapes {a.shape} and {b.shape}")
    return a, b


def sign_test(wins: int, losses: int) -> dict:
    """Exact two-sided sign test of ``wins`` against ``losses`` (ties left out beforehand).

    ``p = min(1, 2 sum_{i <= min(wins, losses)} C(n, i) / 2^n)`` in exact integers; ``log10_p_value``
    stays finite where the float ``p_value`` underflows (n of a few thousand).
    """
    n = int(wins) + int(losses)
    low = min(int(wins), int(losses))
    if n == 0:
        return {"n": 0, "first_earlier": int(wins), "p_value": 1.0, "log10_p_value": 0.0}
    tail = sum(math.comb(n, i) for i in range(low + 1))
    numerator, denominator = min(2 * tail, 2**n), 2**n
    log10_p = math.log10(numerator) - n * math.log10(2)
    return {"n": n, "first_earlier": int(wins), "p_value": numerator / denominator, "log10_p_value": log10_p}


def t_test_p(t: float, df: int) -> tuple[float, float]:
    """(two-sided p, log10 p) of Student's t with ``df`` degrees of freedom: p = I_{df/(df+t^2)}(df/2, 1/2)."""
    import mpmath

    if not math.isfinite(t):
        return (0.0, -math.inf) if not math.isnan(t) else (math.nan, math.nan)
    with mpmath.workdps(30):
        p = mpmath.betainc(mpmath.mpf(df) / 2, mpmath.mpf(1) / 2, 0, mpmath.mpf(df) / (df + mpmath.mpf(t) ** 2),
                           regularized=True)
        p = min(p, mpmath.mpf(1))
        return float(p), (float(mpmath.log10(p)) if p > 0 else -math.inf)


def fieller_ratio(first, second, level: float = LEVEL) -> tuple[float, float] | None:
    """Fieller's interval for mean(second) / mean(first) of paired samples; None when unbounded or n < 2.

    The set {R : (mean(b) - R mean(a))^2 <= t^2 var(b - R a) / n} with t the Student quantile
    (n - 1 degrees of freedom): the R for which the paired t test of b - R a does not reject.
    Bounded exactly when mean(a) differs from 0 at that level (mean(a)^2 > t^2 var(a) / n).
    """
    from scipy.special import stdtrit  # Student's t quantile, without scipy.stats' import

    a, b = np.asarray(first, dtype=float), np.asarray(second, dtype=float)
    n = a.size
    if n < 2:
        return None
    q = float(stdtrit(n - 1, 0.5 + level / 2)) ** 2 / n
    ma, mb = float(a.mean()), float(b.mean())
    saa, sbb = float(a.var(ddof=1)), float(b.var(ddof=1))
    sab = float(((a - ma) * (b - mb)).sum() / (n - 1))
    quad = ma * ma - q * saa  # (mean(b) - R mean(a))^2 - q var(b - R a) = quad R^2 - 2 lin R + const
    lin = ma * mb - q * sab
    const = mb * mb - q * sbb
    if quad <= 0:
        return None
    root = math.sqrt(max(0.0, lin * lin - quad * const))
    return (lin - root) / quad, (lin + root) / quad


def paired_comparison(first, second, *, labels=("first", "second"), level: float = LEVEL) -> dict:
    """The paired statistics of two settings' convergence times on the same runs (module docstring).

    ``first``, ``second``: int arrays of one length, run r of each drawn from the same stream,
    ``NEVER = -1`` where a run never converged.  ``labels`` name them in the output.
    Returns a JSON-able dict; :data:`METHODS` names the method of each part (callers print it once).
    """
    a, b = _pairs(first, second)
    ca, cb = censored(a), censored(b)
    runs = int(a.size)
    first_earlier, second_earlier = int((ca < cb).sum()), int((cb < ca).sum())
    ties = runs - first_earlier - second_earlier

    def share(count):
        lo_hi = stats.proportion_interval(count, runs)
        return {"count": count, "fraction": count / runs if runs else None,
                "ci95": None if lo_hi is None else list(lo_hi)}

    both = (a >= 0) & (b >= 0)
    fa, fb = a[both].astype(float), b[both].astype(float)
    out = {
        "labels": {"first": labels[0], "second": labels[1]},
        "runs": runs,
        "both_converged": int(both.sum()),
        "shares": {"first_earlier": share(first_earlier), "second_earlier": share(second_earlier),
                   "ties": share(ties)},
        "sign_test": sign_test(first_earlier, second_earlier),
        "correlation": None,
        "difference": None,
        "ratio": None,
        "improvement": None,
    }
    if fa.size >= 2:
        diff = fb - fa
        sd = float(diff.std(ddof=1))
        mean = float(diff.mean())
        ci = stats.mean_interval(diff)
        t = mean / (sd / math.sqrt(diff.size)) if sd > 0 else (math.copysign(math.inf, mean) if mean else math.nan)
        p, log10_p = t_test_p(t, diff.size - 1)
        out["difference"] = {"what": f"{labels[1]} - {labels[0]} (steps)", "mean": mean, "std": sd,
                             "ci95": None if ci is None else list(ci),
                             "t_test": {"t": t, "df": int(diff.size - 1), "p_value": p, "log10_p_value": log10_p}}
        if float(fa.std()) > 0 and float(fb.std()) > 0:
            out["correlation"] = float(np.corrcoef(fa, fb)[0, 1])
        ratio = float(fb.mean() / fa.mean()) if fa.mean() else None
        interval = fieller_ratio(fa, fb, level)
        out["ratio"] = {"what": f"mean({labels[1]}) / mean({labels[0]})", "value": ratio,
                        "ci95": None if interval is None else list(interval)}
        out["improvement"] = {"what": f"1 - mean({labels[1]}) / mean({labels[0]}): > 0 when {labels[1]} is faster",
                              "value": None if ratio is None else 1.0 - ratio,
                              "ci95": None if interval is None else [1.0 - interval[1], 1.0 - interval[0]]}
    return out


def paired_bootstrap(first, second, rng: np.random.Generator, resamples: int, level: float = LEVEL) -> dict | None:
    """Percentile bootstrap of ``1 - mean(second) / mean(first)`` over the pairs where both converged,
    each resample drawing pair indices (so a pair's two times stay together); None below 2 pairs."""
    a, b = _pairs(first, second)
    both = (a >= 0) & (b >= 0)
    fa, fb = a[both].astype(float), b[both].astype(float)
    if fa.size < 2:
        return None
    index = rng.integers(0, fa.size, size=(resamples, fa.size))
    draws = 1.0 - fb[index].mean(axis=1) / fa[index].mean(axis=1)
    lo, hi = np.quantile(draws, [0.5 - level / 2, 0.5 + level / 2])
    return {"value": float(1.0 - fb.mean() / fa.mean()), "ci95": [float(lo), float(hi)],
            "resamples": int(resamples), "method": METHODS["paired_bootstrap"]}


__all__ = ["LEVEL", "METHODS", "censored", "fieller_ratio", "paired_bootstrap", "paired_comparison", "sign_test",
           "t_test_p"]
