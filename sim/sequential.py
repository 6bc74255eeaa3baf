"""Runs added in batches until a question is answered, with anytime-valid intervals (:mod:`bcast.sim.confseq`).

The pieces shared by ``bcast compare`` (:mod:`bcast.sim.compare`), ``bcast simulate --halfwidth``
(:func:`run_until_halfwidth`) and ``bcast sweep --decide`` (:class:`Question`):

- :data:`DEFAULTS`: the level ``alpha``, ``max_runs`` and the batch schedule's ``batch``, declared once;
  :func:`check_sequential` validates them (one-line InputError).
- The batch schedule (:func:`batches`): runs ``[0, batch)``, ``[batch, 2 batch)``, ... up to
  ``max_runs``; a look after every batch.  Run r of a configuration is the engine's run
  ``first_run = r`` (the stream contract, :func:`bcast.sim.config.run_streams`), so the runs are
  bit-identical whatever the batch size, and only where the procedure stops depends on it.
- :data:`METRICS`: what a run contributes, each a bounded variable: ``convergence-time`` (the first k
  with J <= threshold; a run that never gets there within K = iters, diverged or not, counts as K and
  is counted apart), ``converged`` and ``diverged`` (0/1).
- :class:`Question`: "is P(outcome) >= p?" (or <=), decided by the anytime-valid interval of the
  proportion: ``holds`` when the interval lies on the asked side of p, ``fails`` when on the other,
  ``unknown`` until then.
"""
from __future__ import annotations

import math
import re
from typing import Callable, NamedTuple

import numpy as np

from bcast.errors import InputError
from bcast.registry import Registry
from bcast.sim import confseq

#: The sequential procedures' defaults: level, most runs (per configuration or cell), runs per batch.
DEFAULTS = {"alpha": 0.05, "max_runs": 1000, "batch": 20}
#: Values the looks of one sequence may read in all (each look reads every run so far: about
#: max_runs**2 / (2 batch)); beyond it the request is refused before any run (about 30 s of interval work).
MAX_LOOK_WORK = 2 * 10**8


def check_alpha(alpha) -> float:
    """``alpha`` in (0, 1), else a one-line InputError."""
    try:
        return confseq.check_alpha(alpha)
    except ValueError:
        raise InputError(f"alpha (--alpha) must be a number in (0, 1), got {alpha!r}") from None


def _count(name: str, option: str, value, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InputError(f"{name} ({option}) must be an integer >= {minimum}, got {value!r}")
    return int(value)


def check_sequential(alpha=None, max_runs=None, batch=None) -> dict:
    """The level, most runs and batch size in force (None: :data:`DEFAULTS`), each validated once."""
    chosen = {"alpha": check_alpha(DEFAULTS["alpha"] if alpha is None else alpha),
              "max_runs": _count("max_runs", "--max-runs", DEFAULTS["max_runs"] if max_runs is None else max_runs),
              "batch": _count("batch", "--batch", DEFAULTS["batch"] if batch is None else batch)}
    most, batch = chosen["max_runs"], chosen["batch"]
    if _look_work(most, batch) > MAX_LOOK_WORK:
        least = math.ceil(most ** 2 / (2 * MAX_LOOK_WORK))
        while _look_work(most, least) > MAX_LOOK_WORK:
            least += max(1, least // 100)
        raise InputError(f"{most} runs in batches of {batch} would read the interval {-(-most // batch):,} times "
                         f"(limit {MAX_LOOK_WORK:.0e} values read in all); use a larger batch (--batch {least} or "
                         "more) or fewer runs")
    return chosen


def _look_work(max_runs: int, batch: int) -> int:
    """Values the looks read in all: batch (1 + 2 + ... + looks), the last batch counted whole (an upper bound)."""
    looks = -(-max_runs // batch)
    return batch * looks * (looks + 1) // 2


def batches(max_runs: int, batch: int):
    """``(first_run, count)`` of each batch: ``[0, batch)``, ``[batch, 2 batch)``, ..., the last cut at max_runs."""
    for start in range(0, max_runs, batch):
        yield start, min(batch, max_runs - start)


def level_text(alpha: float) -> str:
    """``95%`` for alpha = 0.05 (as many digits as alpha needs)."""
    return f"{100 * (1 - alpha):.10g}%"


# ---------------------------------------------------------------- what a run contributes


def capped_times(convergence_time, iters: int) -> np.ndarray:
    """Convergence times with never (-1: not within K steps, or diverged first) as K = ``iters``."""
    times = np.asarray(convergence_time)
    return np.where(times >= 0, times, iters).astype(float)


class Metric(NamedTuple):
    """A bounded per-run variable: its values from a :class:`SimulationResult`, its bounds, its words.

    ``larger`` / ``smaller``: the claim when the first configuration's mean is larger / smaller
    ("converges later than"); ``unit``: the unit of a difference.
    """

    name: str
    help: str
    needs_threshold: bool
    values: Callable
    bounds: Callable  # iters -> (lower, upper)
    larger: str
    smaller: str
    unit: str


METRICS = Registry("metric", [
    Metric("convergence-time", "the first k with J(x(k)) <= threshold; a run that never gets there within K = "
           "iters steps (or diverges first) counts as K, and is counted apart", True,
           lambda result, iters: capped_times(result.convergence_time, iters), lambda iters: (0.0, float(iters)),
           "converges later than", "converges earlier than", "steps"),
    Metric("converged", "1 when J(x(k)) <= threshold at some k <= K, else 0", True,
           lambda result, iters: (np.asarray(result.convergence_time) >= 0).astype(float), lambda iters: (0.0, 1.0),
           "converges more often than", "converges less often than", "(share of runs)"),
    Metric("diverged", "1 when the run diverged within K steps, else 0", False,
           lambda result, iters: np.asarray(result.diverged, dtype=float), lambda iters: (0.0, 1.0),
           "diverges more often than", "diverges less often than", "(share of runs)"),
])


# ---------------------------------------------------------------- simulate --halfwidth


def run_until_halfwidth(simulate, *, halfwidth, max_runs=None, alpha=None, batch=None, iters: int):
    """Batches of ``simulate(first_run=r0, runs=count)`` until the anytime-valid interval of the mean
    convergence time (never = K) has half-width <= ``halfwidth`` or ``max_runs`` runs are done.

    Returns ``(results, info)``: the batches' SimulationResults in run order and
    ``{"halfwidth", "max_runs", "alpha", "batch", "method", "halfwidth_met", "ended_by_budget"}``; under a
    command budget (``--budget``) a batch that returns fewer runs than asked ends the loop there.
    """
    halfwidth = check_halfwidth(halfwidth)
    chosen = check_sequential(alpha, max_runs, batch)
    sequence = confseq.Sequence(alpha=chosen["alpha"], lower=0.0, upper=float(max(iters, 1)))
    results, met, ended = [], False, False
    for start, count in batches(chosen["max_runs"], chosen["batch"]):
        result = simulate(first_run=start, runs=count)
        done = len(result.convergence_time)
        if done or not results:  # an empty first batch is kept: the result says no run finished
            results.append(result)
        if done:
            lo, hi = sequence.add(capped_times(result.convergence_time, iters))
            met = (hi - lo) / 2 <= halfwidth
        if done < count:  # the command's budget (--budget) ended inside this batch: stop with the runs done
            ended = True
            break
        if met:
            break
    return results, {"halfwidth": halfwidth, **chosen, "method": confseq.METHOD, "halfwidth_met": met,
                     "ended_by_budget": ended}


def check_halfwidth(value) -> float:
    """The target half-width, a finite number > 0, else a one-line InputError."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"halfwidth (--halfwidth) must be a number > 0, got {value!r}")
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"halfwidth (--halfwidth) must be a number > 0, got {value!r}")
    return value


# ---------------------------------------------------------------- a question about a proportion


#: The outcomes a question can ask about, and the per-run 0/1 array of each from a sweep chunk's arrays.
OUTCOMES = {
    "converged": lambda arrays: (arrays["convergence_time"] >= 0),
    "diverged": lambda arrays: (arrays["divergence_step"] >= 0),
    "success": lambda arrays: (arrays["success"] == 1),
}


class Question(NamedTuple):
    """"P(outcome) >= level?" (``op`` ">=") or "P(outcome) <= level?" (``op`` "<="), e.g. ``converged>=0.9``."""

    outcome: str
    op: str
    level: float

    @property
    def text(self) -> str:
        return f"P({self.outcome}) {self.op} {self.level:g}"

    def decide(self, interval) -> str:
        """``holds`` / ``fails`` / ``unknown`` from an anytime-valid interval [lo, hi] of the proportion."""
        lo, hi = interval  # decided when the whole interval lies on one side of the level
        if self.op == ">=":
            return "holds" if lo >= self.level else "fails" if hi < self.level else "unknown"
        return "holds" if hi <= self.level else "fails" if lo > self.level else "unknown"


def parse_question(text) -> Question:
    """``"converged>=0.9"`` (an outcome of :data:`OUTCOMES`, ``>=`` or ``<=``, a level in (0, 1))."""
    if isinstance(text, Question):
        return text
    match = re.fullmatch(r"\s*([a-z]+)\s*(>=|<=)\s*([0-9.eE+-]+)\s*", str(text))
    if match is None or match.group(1) not in OUTCOMES:
        raise InputError(f"decide (--decide) must be OUTCOME>=P or OUTCOME<=P with OUTCOME one of "
                         f"{', '.join(OUTCOMES)}, e.g. converged>=0.9; got {text!r}")
    try:
        level = float(match.group(3))
    except ValueError:
        level = math.nan
    if not 0 < level < 1:
        raise InputError(f"decide (--decide): the level must be in (0, 1), got {match.group(3)!r}")
    return Question(match.group(1), match.group(2), level)


__all__ = ["DEFAULTS", "MAX_LOOK_WORK", "METRICS", "Metric", "OUTCOMES", "Question", "batches", "capped_times", "check_alpha",
           "check_halfwidth", "check_sequential", "level_text", "parse_question", "run_until_halfwidth"]
