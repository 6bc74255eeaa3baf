"""``bcast design``: a power-law gain schedule that provably meets C4 and converges fastest on a task.

Search space: Table 1's form a(k) = a0/(k//2+1+av)^ap, c(k) = c0/(k//2+1)^cp
with 0 < cp, 1/2 + cp < ap <= 1, a0, c0 > 0, av >= 0 -- C4 holds there by
construction (p-series: sum a = oo iff ap <= 1, sum c = oo iff cp <= 1, sum
(a/c)^2 < oo iff 2(ap - cp) > 1).  Every candidate is still checked by
:func:`bcast.theory.conditions.check_c4`, and only those whose verdict is
``holds`` are ever simulated or recommended (:func:`admissible`).

Calibration (Spall, *Introduction to Stochastic Search and Optimization*,
section 7.5.2: a and c sized from the problem, A about a tenth of the
iterations), with j = k//2 the SPSA iteration (one perturbation + one step):

- state scale s: the RMS distance of the robots' start positions from their
  centroid (1 when they all start at one point);
- c0: the measurement noise's standard deviation when the feedback has any
  (``noise``: sigma; ``quantize``: q/sqrt(12), the rounding error's), else
  :data:`C0_FRACTION` x s;
- av: a tenth of the iterations, round(0.1 * (iters // 2));
- a0: from a target size of the first deterministic step (default e for a
  controller that limits its step, else s/20): the gradient estimate of the
  controller's eq. (8), |Delta J / c0| / |beta_ij| with Delta J = f(J(x0 + c0
  beta)) - f(J(x0)), averaged over the elements and :data:`GRADIENT_SAMPLES`
  draws of beta at x0 (stream ``SeedSequence(seed, spawn_key=(2,))``), gives
  a(1) = target / mean |g|, and a0 = a(1) (1 + av)^ap for each exponent ap.

Method: a coarse grid over (ap, cp) x multipliers of the calibrated a0 and c0,
then successive halving (factor :data:`ETA`): every rung simulates the
remaining candidates on more runs (the earlier runs are kept), ranks them and
keeps the best third.  Every candidate draws run r from the same stream,
``SeedSequence(seed, spawn_key=(0, r))`` (common random numbers).  Score: the
median convergence time over all runs, a run that never converges (or
diverges) counting as later than any step; ties broken by the mean with such
runs at iters + 1, then by the candidate number.

Final evaluation, on fresh runs shared by all three (``spawn_key=(1, r)``,
never used by the search, so the winner's figures are not biased by its
selection): the best set, the task's own gains (the paper's for its tasks) and
Spall's usual schedule 0.602/0.101 with the calibrated scales; the other two are
each compared with the best set run by run (:mod:`bcast.sim.paired`: who converged
earlier with the exact sign test, the paired differences' t interval, Fieller's
interval of the ratio of means), since their runs pair up.  Budget: the
total number of simulated runs; the final evaluation gets
:data:`FINAL_SHARE` of it (a third each), the search the rest.
"""
from __future__ import annotations

import math
import time
from fractions import Fraction
from typing import NamedTuple

import numpy as np

from bcast.errors import InputError
from bcast.jsonio import to_jsonable
from bcast.sim.config import DEFAULTS
from bcast.sim import stats
from bcast.sim.paired import METHODS as PAIRED_METHODS
from bcast.sim.paired import paired_comparison
from bcast.sim.sweep import MAX_TOTAL_RUNS, c4_margin, c4_of, cell_seconds, failing_checks, make_sweep, run_sweep
from bcast.sim.sweep_grid import GAIN_KEYS, Axis, decimal_text

#: Spall's usual exponents alpha, gamma (section 7.5.2), as typed.
SPALL_AP, SPALL_CP = "0.602", "0.101"
#: The coarse grid (exponents as typed; pairs outside 1/2 + cp < ap <= 1 are left out).
DEFAULT_AP = ("0.602", "0.7", "0.8", "0.9", "1")
DEFAULT_CP = ("0.101", "0.16", "0.25")
DEFAULT_A_SCALES = ("0.5", "1", "2", "4", "8", "16")
DEFAULT_C_SCALES = ("0.5", "1", "2")
DEFAULT_RUN_BUDGET = 3000
#: Successive-halving factor: each rung keeps the best 1/ETA.
ETA = 3
#: Share of the budget for the final evaluation (split over the three compared sets).
FINAL_SHARE = Fraction(3, 10)
#: Significant digits of the calibrated scales a0 and c0 (a heuristic: more would be noise).
SCALE_DIGITS = 3
#: Gradient-estimate samples at x0 for the calibration of a0.
GRADIENT_SAMPLES = 10
#: c0 without measurement noise: this fraction of the state scale.
C0_FRACTION = Fraction(1, 100)
#: Stream families (spawn_key prefixes): search, final evaluation, calibration.
SEARCH_STREAM, FINAL_STREAM, CALIBRATION_STREAM = 0, 1, 2
#: Fewest runs per candidate in the first rung, and per set in the final evaluation.
MIN_FIRST_RUNS = 2
MIN_FINAL_RUNS = 6


class Calibration(NamedTuple):
    """Spall's calibration numbers (module docstring), each with the rule that gave it."""

    state_scale: float
    c0: Fraction
    c0_rule: str
    av: Fraction
    av_rule: str
    first_step: float
    first_step_rule: str
    gradient_sizes: tuple  # mean |g_ij| of each sample
    gradient_size: float
    a1: float  # a(1) = first_step / gradient_size

    def a0(self, ap: Fraction, multiplier: Fraction = Fraction(1)) -> Fraction:
        """a0 that gives a(1) = multiplier * a1 for exponent ap (SCALE_DIGITS significant digits)."""
        return _decimal(float(multiplier) * self.a1 * (1 + float(self.av)) ** float(ap))

    def to_dict(self) -> dict:
        return to_jsonable({
            "state_scale": self.state_scale, "c0": float(self.c0), "c0_rule": self.c0_rule,
            "av": float(self.av), "av_rule": self.av_rule, "first_step": self.first_step,
            "first_step_rule": self.first_step_rule, "gradient_samples": list(self.gradient_sizes),
            "gradient_size": self.gradient_size, "a1": self.a1,
        })


def _decimal(value: float, digits: int = SCALE_DIGITS) -> Fraction:
    """``value`` rounded to ``digits`` significant digits, as an exact decimal Fraction."""
    return Fraction(f"{float(value):.{digits}g}")


def state_scale(task) -> float:
    """RMS distance of the start positions from their centroid; 1 when they coincide."""
    x0 = np.asarray(task.x0, dtype=float)
    spread = float(np.sqrt(((x0 - x0.mean(axis=0)) ** 2).sum(axis=1).mean()))
    return spread if spread > 0 else 1.0


def calibrate(task, cfg, *, iters: int, seed: int, first_step=None) -> Calibration:
    """Spall's calibration for ``task`` under the validated configuration ``cfg`` (its controller,
    feedback and perturbation); see the module docstring."""
    scale = state_scale(task)
    fb = cfg.feedback
    if fb.name == "noise" and fb.sigma:
        c0, c0_rule = _decimal(fb.sigma), f"the measurement noise's std sigma = {fb.sigma:g} (Spall 7.5.2)"
    elif fb.name == "quantize":
        c0 = _decimal(fb.q / math.sqrt(12))
        c0_rule = f"the rounding error's std q/sqrt(12) = {float(c0):.6g} (q = {fb.q:g}; Spall 7.5.2)"
    else:
        c0 = _decimal(float(C0_FRACTION) * scale)
        c0_rule = (f"no measurement noise: {float(C0_FRACTION):g} x the state scale s = {scale:.6g} "
                   "(RMS distance of x0 from its centroid)")
    av = Fraction(round(0.1 * (iters // 2)))
    av_rule = f"a tenth of the {iters // 2} iterations j = k//2 (Spall's A)"
    if first_step is not None:
        step = float(first_step)
        step_rule = "given (--first-step)"
    elif cfg.spec.limits_step and cfg.e is not None:
        step, step_rule = float(cfg.e), f"e = {cfg.e:g}: the largest deterministic step the controller takes"
    else:
        step, step_rule = scale / 20, f"s/20 = {scale / 20:.6g} (the controller does not limit its step)"
    sizes = _gradient_sizes(task, cfg, float(c0), seed)
    if not all(math.isfinite(v) for v in sizes) or not any(v > 0 for v in sizes):
        raise InputError("the gradient estimates at x0 are zero or not finite: J is flat or undefined near x0, "
                         "so a0 cannot be calibrated; give another x0")
    size = float(np.mean(sizes))
    return Calibration(scale, c0, c0_rule, av, av_rule, step, step_rule, tuple(sizes), size, step / size)


def _gradient_sizes(task, cfg, c0: float, seed: int) -> list:
    """Mean |g_ij| of GRADIENT_SAMPLES gradient estimates of eq. (8) at x0 (measurement noise included)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(CALIBRATION_STREAM,)))
    x0 = np.asarray(task.x0, dtype=float)
    fb = cfg.feedback
    sizes = []
    with np.errstate(all="ignore"):
        for _ in range(GRADIENT_SAMPLES):
            beta = cfg.perturbation.sample(rng, x0.shape)
            J = np.asarray(task.cost(np.stack([x0, x0 + c0 * beta])), dtype=float).reshape(2)
            if fb.needs_noise:
                y = fb.apply(J, cfg.noise_sampler.sample(rng, (2,)))
            else:
                y = fb.apply(J)
            g = np.abs((y[1] - y[0]) / c0 / beta)
            sizes.append(float(g.mean()))
    return sizes


# ---------------------------------------------------------------- candidates


class Candidate(NamedTuple):
    """A gain set of the search: its name, five exact gains (GAIN_KEYS order) and where it came from."""

    name: str
    gains: tuple
    origin: dict

    def gain_dict(self) -> dict:
        return dict(zip(GAIN_KEYS, self.gains))


def _decimals(option: str, values) -> list:
    from bcast.sim.sweep_grid import exact_decimal

    if isinstance(values, str):
        values = [v.strip() for v in values.split(",")]
    out = [exact_decimal(option, str(v)) for v in values]
    if not out:
        raise InputError(f"{option} is empty")
    if len(set(out)) != len(out):
        raise InputError(f"{option} lists a value twice")
    return out


def exponent_pairs(ap_values, cp_values, min_margin=Fraction(0)) -> tuple[list, list]:
    """((ap, cp) pairs inside the search space, pairs left out): 0 < cp, 1/2 + cp < ap <= 1, and
    the C4 margin 2(ap - cp) - 1 >= ``min_margin``."""
    kept, dropped = [], []
    for ap in ap_values:
        for cp in cp_values:
            inside = cp > 0 and Fraction(1, 2) + cp < ap <= 1 and 2 * (ap - cp) - 1 >= min_margin
            (kept if inside else dropped).append((ap, cp))
    return kept, dropped


def candidates(calibration: Calibration, pairs, a_scales, c_scales) -> list:
    """The coarse grid: every (ap, cp) pair x a-multiplier x c-multiplier (a0 from the calibration)."""
    out = []
    for ap, cp in pairs:
        for ma in a_scales:
            for mc in c_scales:
                gains = (calibration.a0(ap, ma), calibration.av, ap, _decimal(calibration.c0 * mc), cp)
                name = f"ap={decimal_text(ap)},cp={decimal_text(cp)},a*{decimal_text(ma)},c*{decimal_text(mc)}"
                out.append(Candidate(name, gains, {"ap": ap, "cp": cp, "a_scale": ma, "c_scale": mc}))
    return out


def admissible(cands) -> tuple[list, list]:
    """(candidates whose C4 verdict is ``holds``, the others): the only gate to the search and the recommendation."""
    kept, excluded = [], []
    for cand in cands:
        (kept if c4_of(cand.gains).verdict == "holds" else excluded).append(cand)
    return kept, excluded


def spall_set(calibration: Calibration) -> Candidate:
    """Spall's usual schedule: alpha = 0.602, gamma = 0.101 with the calibrated a, A and c."""
    ap, cp = Fraction(SPALL_AP), Fraction(SPALL_CP)
    return Candidate("spall", (calibration.a0(ap), calibration.av, ap, calibration.c0, cp),
                     {"ap": ap, "cp": cp, "a_scale": Fraction(1), "c_scale": Fraction(1)})


def task_set(task) -> Candidate:
    values = task.family.default_gains
    return Candidate("task", tuple(Fraction(str(values[k])) for k in GAIN_KEYS), {"source": task.family.defaults_source})


# ---------------------------------------------------------------- scores


def censored_times(times) -> np.ndarray:
    """Convergence times as floats with never (-1) as +inf."""
    times = np.asarray(times)
    return np.where(times >= 0, times, np.inf).astype(float)


def score(times, iters: int) -> tuple:
    """(median over all runs with never = inf, mean with never = iters + 1): lower is better."""
    all_runs = censored_times(times)
    return stats.median(all_runs), float(np.where(np.isfinite(all_runs), all_runs, iters + 1).mean())


def figures(times, divergence_step, final_cost, iters: int) -> dict:
    """The reported figures of one gain set's runs (intervals: :data:`bcast.sim.stats.METHODS`)."""
    times = np.asarray(times)
    all_runs = censored_times(times)
    done = times[times >= 0].astype(float)
    diverged = np.asarray(divergence_step) >= 0
    final = np.asarray(final_cost)[~diverged]
    final = final[np.isfinite(final)]
    lo_hi = stats.median_interval(all_runs)
    mean_ci = stats.mean_interval(done)
    return to_jsonable({
        "runs": int(times.size), "converged": int(done.size), "diverged": int(diverged.sum()),
        "median_time": stats.median(all_runs), "median_interval": None if lo_hi is None else list(lo_hi),
        "mean_time_converged": float(done.mean()) if done.size else None,
        "mean_interval": None if mean_ci is None else list(mean_ci),
        "final_J_median": stats.median(final),
    })


# ---------------------------------------------------------------- the search


def rung_plan(n: int, search_budget: int) -> list:
    """[(candidates, cumulative runs per candidate)] of successive halving within ``search_budget`` runs.

    Rungs keep ceil(n / ETA^i) candidates (at least 2) until 2 or 3 are left; rung i gives
    each of its n_i candidates about lambda * budget / (rungs * n_i) runs in all, with the
    largest lambda >= 1 whose cost (earlier runs are kept, not re-run) fits the budget.
    """
    if n == 1:
        return [(1, max(0, search_budget))]
    rungs = max(1, math.ceil(math.log(n, ETA) - 1e-9))
    sizes = [max(2, math.ceil(n / ETA**i)) for i in range(rungs)]
    sizes = [s for i, s in enumerate(sizes) if i == 0 or s < sizes[i - 1]]

    def plan_for(scale: float) -> list:
        plan, previous = [], 0
        for size in sizes:
            runs = max(previous + 1, int(scale * search_budget / (len(sizes) * size)))
            plan.append((size, runs))
            previous = runs
        return plan

    lo, hi = 1.0, float(len(sizes))  # lambda = rungs spends the whole budget on rung 0 alone
    for _ in range(40):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if search_cost(plan_for(mid)) <= search_budget else (lo, mid)
    return plan_for(lo)


def final_runs_of(budget: int) -> int:
    """Runs per compared set in the final evaluation."""
    return int(budget * FINAL_SHARE) // 3


def search_cost(plan) -> int:
    """Runs successive halving simulates for ``plan`` (earlier runs are kept, not re-run)."""
    previous, total = 0, 0
    for size, runs in plan:
        total += size * (runs - previous)
        previous = runs
    return total


def feasible(n: int, budget: int) -> bool:
    """Whether ``budget`` runs cover n candidates' first rung (MIN_FIRST_RUNS each), the later rungs,
    and MIN_FINAL_RUNS per set in the final evaluation."""
    final = final_runs_of(budget)
    search = budget - 3 * final
    plan = rung_plan(n, search)
    return final >= MIN_FINAL_RUNS and plan[0][1] >= MIN_FIRST_RUNS and search_cost(plan) <= search


def minimum_budget(n: int) -> int:
    """The smallest feasible budget for n candidates (bisection; feasibility is monotone in practice)."""
    lo, hi = 1, 64
    while not feasible(n, hi):
        hi *= 2
    while lo < hi:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if feasible(n, mid) else (mid + 1, hi)
    while not feasible(n, lo):
        lo += 1
    return lo


def _gain_axis(cands) -> Axis:
    return Axis("gains", tuple(c.gain_dict() for c in cands), tuple(c.name for c in cands))


class DesignResult(NamedTuple):
    """The outcome of a gain design (``bcast.design``): the search, the recommendation and its comparison.

    Parameters
    ----------
    task : bcast.theory.tasks.Task
        The task designed for.
    settings : dict
        The search's settings (threshold, run budget, iters, seed, controller, grids).
    calibration : Calibration
        How a0, c0 and av were calibrated (Spall's section 7.5).
    space : dict
        The search space and the candidates C4 excluded (none can be: the space is C4's).
    rungs : list
        The rungs of successive halving, each with its candidates and runs.
    best : Candidate
        The recommended gains; its C4 verdict holds (``design.admissible`` is the one gate).
    comparison : list
        ``[(Candidate, figures)]``: the recommended, the task's own and Spall's 0.602/0.101 gains,
        evaluated on the same fresh runs.
    budget : dict
        Runs spent in the search and the final evaluation.
    execution : dict
        Where and how the chunks ran.
    """

    task: object
    settings: dict
    calibration: Calibration
    space: dict
    rungs: list
    best: Candidate
    comparison: list  # [(Candidate, figures dict)] best, task, spall
    budget: dict
    execution: dict

    def plot(self):
        """The search as a matplotlib Figure (``bcast design --out``'s figure).

        Returns
        -------
        matplotlib.figure.Figure
            Rung 0, the successive halving, and the final evaluation beside the task's and Spall's
            gains; not attached to pyplot.
        """
        from bcast.sim.sweep_figures import design_plot

        return design_plot(self)

    def to_dict(self) -> dict:
        """The JSON-able design that ``bcast design --json`` prints.

        Returns
        -------
        dict
            ``task``, ``settings``, ``calibration``, ``search_space``, ``rungs``, ``best`` (the
            gains, their text, C4's margin and verdict), ``comparison``, ``methods``, ``budget``,
            ``execution``.
        """
        def gains_json(cand):
            return {k: float(v) for k, v in zip(GAIN_KEYS, cand.gains)}

        compared = []
        for cand, figs in self.comparison:
            verdict = c4_of(cand.gains)
            compared.append({"name": cand.name, "gains": gains_json(cand), "c4": verdict.verdict,
                             "c4_margin": float(c4_margin(cand.gains)), "c4_failing": failing_checks(verdict),
                             **figs})
        return to_jsonable({
            "task": {"name": self.task.name, "label": self.task.label, "N": self.task.N, "n": self.task.n},
            "settings": self.settings,
            "calibration": self.calibration.to_dict(),
            "search_space": self.space,
            "rungs": self.rungs,
            "best": {"name": self.best.name, "gains": gains_json(self.best),
                     "gains_text": ",".join(f"{k}={decimal_text(v)}" for k, v in zip(GAIN_KEYS, self.best.gains)),
                     "c4_margin": float(c4_margin(self.best.gains)), "c4": c4_of(self.best.gains).to_dict()},
            "comparison": compared,
            "methods": {**stats.METHODS, "score": "median convergence time over all runs (never = later than "
                        "any step), ties by the mean with never = iters + 1", "streams": STREAMS_TEXT,
                        "paired_with_design": {"over": "the final evaluation's runs, run r of the recommended set "
                                               "with run r of the other (common random numbers)", **PAIRED_METHODS}},
            "budget": self.budget,
            "execution": self.execution,
        })


STREAMS_TEXT = ("search: every candidate's run r from SeedSequence(seed, spawn_key=(0, r)); final evaluation: "
                "fresh runs SeedSequence(seed, spawn_key=(1, r)), the same for the three compared sets; "
                "calibration: SeedSequence(seed, spawn_key=(2,))")


class _TimeBudget:
    """The command's time budget (``--budget``) in a design: the search's rungs stop while the estimated
    time of the final evaluation (``reserve`` seconds, the sweep's cost model) is still left; a rung the
    budget ends is dropped whole, and a final evaluation it ends keeps its whole rounds of runs."""

    def __init__(self, reserve: float):
        from bcast.theory.budget import current_budget, remaining

        self.active, self.reserve, self.note = remaining() is not None, float(reserve), None
        if self.active and self.reserve >= remaining():  # before any run: the estimate says it cannot fit
            raise InputError(f"bcast design's final evaluation alone is estimated at {self.reserve:.3g} s (the sweep's "
                             f"cost model), more than the budget's {current_budget().command:g} s; give a larger "
                             "--budget or a smaller --run-budget or --iters")

    def search_ended(self) -> bool:
        from bcast.theory.budget import remaining

        if self.active and remaining() <= self.reserve:
            self.note = self.note or "the budget ended the search before all rungs (kept: the rungs completed)"
            return True
        return False

    def for_search(self):
        import contextlib

        from bcast.theory.budget import command_budget, remaining, use_budget

        if not self.active:
            return contextlib.nullcontext()
        return use_budget(command_budget(max(remaining() - self.reserve, 1e-3)))

    def cut(self, number: int) -> None:
        self.note = f"the budget ended rung {number} of the search; it was dropped (kept: the rungs before it)"

    def final(self, cut: dict, planned: int) -> None:
        if cut["runs_done"] < 1:
            raise InputError(f"the budget of {cut['seconds']:g} s ended bcast design before its final evaluation "
                             "finished one round of runs; give a larger --budget or a smaller --run-budget")
        self.note = ((self.note + "; ") if self.note else "") + (
            f"the budget ended the final evaluation after {cut['runs_done']} of {planned} runs per set")

    def info(self, planned: int, done: int) -> dict:
        if not self.active:
            return {}
        from bcast.theory.budget import current_budget

        return {"time_budget": {"seconds": current_budget().command, "rungs_planned": planned, "rungs_done": done,
                                "ended_by_budget": self.note is not None, "note": self.note}}


def design(task, *, threshold, run_budget=DEFAULT_RUN_BUDGET, iters=2000, seed=0, controller=DEFAULTS["controller"],
           perturbation=DEFAULTS["perturbation"], feedback=DEFAULTS["feedback"], first_step=None, ap=DEFAULT_AP, cp=DEFAULT_CP,
           a_scales=DEFAULT_A_SCALES, c_scales=DEFAULT_C_SCALES, min_margin="0", workers=1, client=None, store=None,
           progress=False, chunk_runs=None, **options) -> DesignResult:
    """Search the C4-by-construction power laws for the fastest convergence (module docstring).

    Never recommends a gain set whose C4 verdict (``bcast.theory``) is not ``holds``.
    """
    from bcast.sim.config import make_config

    started = time.perf_counter()
    if threshold is None:
        raise InputError("design needs --threshold: it ranks gain sets by their convergence time")
    if isinstance(run_budget, bool) or not isinstance(run_budget, (int, np.integer)) or run_budget < 1:
        raise InputError(f"run_budget must be a positive number of runs, got {run_budget!r}")
    if first_step is not None and not (isinstance(first_step, (int, float)) and math.isfinite(first_step)
                                       and first_step > 0):
        raise InputError(f"first step must be a number > 0, got {first_step!r}")
    cfg = make_config(task, controller=controller, feedback=feedback, perturbation=perturbation, runs=1,
                      iters=iters, seed=seed, threshold=threshold, record_cost=False, record_ahat=False, **options)
    ap_values, cp_values = _decimals("--ap", ap), _decimals("--cp", cp)
    a_mult, c_mult = _decimals("--a-scales", a_scales), _decimals("--c-scales", c_scales)
    for option, values in (("--a-scales", a_mult), ("--c-scales", c_mult)):
        if any(v <= 0 for v in values):
            raise InputError(f"{option}: every multiplier must be > 0")
    from bcast.sim.sweep_grid import exact_decimal

    margin = exact_decimal("--min-margin", str(min_margin))
    if margin < 0:
        raise InputError(f"--min-margin must be >= 0, got {min_margin}")
    pairs, dropped = exponent_pairs(ap_values, cp_values, margin)
    if not pairs:
        raise InputError("no (ap, cp) pair satisfies 0 < cp, 1/2 + cp < ap <= 1 and 2(ap - cp) - 1 >= "
                         f"{decimal_text(margin)}; widen --ap/--cp or lower --min-margin")
    calibration = calibrate(task, cfg, iters=iters, seed=seed, first_step=first_step)
    kept, excluded = admissible(candidates(calibration, pairs, a_mult, c_mult))
    if not kept:
        raise InputError("no candidate's C4 verdict is 'holds'; nothing can be recommended")
    if not feasible(len(kept), run_budget):
        raise InputError(f"--run-budget {run_budget} runs is too small for {len(kept)} candidates (successive halving "
                         f"needs >= {MIN_FIRST_RUNS} runs each in the first rung, and the final evaluation >= "
                         f"{MIN_FINAL_RUNS} runs per compared set); give --run-budget {minimum_budget(len(kept))} or "
                         "more, or fewer --ap/--cp/--a-scales/--c-scales values")
    if run_budget > MAX_TOTAL_RUNS:
        raise InputError(f"run_budget {run_budget:,} runs is above the limit of {MAX_TOTAL_RUNS:,} runs")
    final_runs = final_runs_of(run_budget)
    plan = rung_plan(len(kept), run_budget - 3 * final_runs)
    common = dict(controller=controller, perturbation=perturbation, iters=iters, threshold=threshold, seed=seed,
                  feedback=feedback, streams="common", chunk_runs=chunk_runs, **options)
    arrays = {cand.name: {"convergence_time": [], "divergence_step": [], "final_cost": []} for cand in kept}
    alive, rungs, previous, used, chunk_stats = list(kept), [], 0, 0, {"chunks": 0, "computed": 0, "from_store": 0}
    deadline = _TimeBudget(3 * cell_seconds(task, iters, final_runs))
    for number, (size, runs) in enumerate(plan):
        if deadline.search_ended():
            break
        spec = make_sweep(task, gain_sets=_gain_axis(alive[:size]), runs=runs - previous, first_run=previous,
                          stream_base=(SEARCH_STREAM,), **common)
        with deadline.for_search():
            result = run_sweep(spec, workers=workers, client=client, store=store, progress=progress)
        _count(chunk_stats, result.execution)
        if "budget" in result.execution:  # the budget ended this rung: the search stops at the one before
            deadline.cut(number)
            break
        alive = alive[:size]
        used += len(alive) * (runs - previous)
        for c, cand in enumerate(alive):
            for name in arrays[cand.name]:
                arrays[cand.name][name].append(result.arrays[name][c])
        scores = {cand.name: score(np.concatenate(arrays[cand.name]["convergence_time"]), iters) for cand in alive}
        order = sorted(range(len(alive)), key=lambda i: (*scores[alive[i].name], i))
        alive = [alive[i] for i in order]
        rungs.append({"rung": number, "candidates": len(order), "runs_each": runs, "new_runs_each": runs - previous,
                      "ranking": [{"name": cand.name, "median_time": scores[cand.name][0],
                                   "mean_time_censored": scores[cand.name][1],
                                   "gains": {k: float(v) for k, v in zip(GAIN_KEYS, cand.gains)},
                                   **{k: float(v) for k, v in cand.origin.items()}} for cand in alive]})
        previous = runs
    if not rungs:
        raise InputError("the budget ended bcast design before its first rung of the search finished, so no set is "
                         "ranked; give a larger --budget or a smaller --run-budget")
    best = alive[0]
    if c4_of(best.gains).verdict != "holds":  # cannot happen past admissible(); never recommend it anyway
        raise RuntimeError(f"internal: the best candidate {best.name} does not meet C4")
    compared = [Candidate("design", best.gains, best.origin), task_set(task), spall_set(calibration)]
    spec = make_sweep(task, gain_sets=_gain_axis(compared), runs=final_runs, stream_base=(FINAL_STREAM,), **common)
    result = run_sweep(spec, workers=workers, client=client, store=store, progress=progress)
    _count(chunk_stats, result.execution)
    if "budget" in result.execution:
        deadline.final(result.execution["budget"], final_runs)
        final_runs = result.spec.runs
    used += 3 * final_runs
    comparison = [(cand, figures(result.arrays["convergence_time"][c], result.arrays["divergence_step"][c],
                                 result.arrays["final_cost"][c], iters)) for c, cand in enumerate(compared)]
    pairs = paired_with_design(result.arrays["convergence_time"], [cand.name for cand in compared])
    comparison = [(cand, {**figs, **({"paired_with_design": pairs[cand.name]} if cand.name in pairs else {})})
                  for cand, figs in comparison]
    settings = {"controller": controller, "options": dict(spec.resolved[0][0]), "perturbation": perturbation,
                "feedback": {"name": feedback, **dict(spec.feedback_options)}, "iters": iters,
                "threshold": threshold, "seed": seed, "eta": ETA}
    space = {"rule": "0 < cp, 1/2 + cp < ap <= 1, a0, c0 > 0, av >= 0 (C4 holds by construction)"
             + (f"; margin 2(ap - cp) - 1 >= {decimal_text(margin)}" if margin else ""),
             "min_margin": decimal_text(margin), "edges": edges(best, ap_values, cp_values, a_mult, c_mult),
             "ap": [decimal_text(v) for v in ap_values], "cp": [decimal_text(v) for v in cp_values],
             "a_scales": [decimal_text(v) for v in a_mult], "c_scales": [decimal_text(v) for v in c_mult],
             "pairs_left_out": [f"ap={decimal_text(a)},cp={decimal_text(c)}" for a, c in dropped],
             "candidates": len(kept) + len(excluded),
             "excluded_by_c4": [{"name": c.name, "c4": c4_of(c.gains).verdict} for c in excluded]}
    budget_info = {"run_budget": run_budget, "used": used, "search": used - 3 * final_runs, "final_runs_per_set": final_runs,
                   "paired": _paired(pairs), **deadline.info(len(plan), len(rungs))}
    execution = {**chunk_stats, "seconds": round(time.perf_counter() - started, 2),
                 "executor": result.execution["executor"]}
    return DesignResult(task, settings, calibration, space, rungs, best, comparison, budget_info, execution)


def edges(best: Candidate, ap_values, cp_values, a_mult, c_mult) -> list:
    """The grid dimensions in which the best candidate sits on an end (the optimum may lie beyond)."""
    out = []
    for key, values in (("ap", ap_values), ("cp", cp_values), ("a_scale", a_mult), ("c_scale", c_mult)):
        value = best.origin.get(key)
        if len(values) > 1 and value in (min(values), max(values)):
            end = "smallest" if value == min(values) else "largest"
            out.append(f"{key} = {decimal_text(value)} is the {end} value searched")
    return out


def _count(total: dict, execution: dict) -> None:
    for key in ("chunks", "computed", "from_store"):
        total[key] += execution[key]


def paired_with_design(times, names) -> dict:
    """{name: the recommended set (row 0 of ``times``) against that set, run by run} for the other rows.

    The final evaluation's sets share their runs (common random numbers), so run r of each is a pair
    (:func:`bcast.sim.paired.paired_comparison`: shares with the sign test, paired differences, Fieller's
    interval of the ratio of means)."""
    return {name: paired_comparison(times[0], times[c], labels=(names[0], name))
            for c, name in enumerate(names) if c > 0}


def _paired(pairs) -> dict:
    """How often the design converged strictly earlier / later than each other set (from the paired shares)."""
    out = {}
    for name, comparison in pairs.items():
        out[f"design_earlier_than_{name}"] = comparison["shares"]["first_earlier"]["count"]
        out[f"design_later_than_{name}"] = comparison["shares"]["second_earlier"]["count"]
        out["runs"] = comparison["runs"]
    return out


__all__ = ["Calibration", "Candidate", "DesignResult", "admissible", "calibrate", "candidates", "design",
           "exponent_pairs", "figures", "rung_plan", "score", "spall_set", "state_scale"]
