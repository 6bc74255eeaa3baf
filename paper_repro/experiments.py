"""The paper's numerical experiments, each a function returning plain data.

Every experiment calls :func:`bcast.sim.engine.simulate` (the batched engine) with
the paper's printed parameters; the outputs are JSON-friendly dicts plus, for
the figures, the arrays to plot.  Nothing here looks at the paper's outcome.

Readings used (docs/readings.md), named in the report: Table 1's garbled layout,
the overlap term ``||x_i - x_j||`` of eq. (6), consensus ``J = sum_i
||x_i - p_i||^2`` (eq. (21)), k/2 as integer division with gains held on odd
k, memory held at odd steps (eq. (3)), and CDRM as constant-length random
movement ``c_bar beta`` with the standard deterministic step, ``c_bar = c0``.

Table 2 and Fig 7's cells are graded twice (:func:`cell_summary`): by the cost
curve (the paper's "Evolution of cost function", config.CostRule) and by the
role assignment at K.  :data:`ALTERNATIVES` lists the reading-sensitivity
section's labelled alternatives.
"""
from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from bcast.evidence import c2_evidence_from_simulation
from bcast.paper_repro import stats
from bcast.registry import Registry
from bcast.sim.config import DEFAULTS
from bcast.sim.metrics import assignment_success
from bcast.paper_repro.config import ReproConfig
from bcast.paper_repro.paper_numbers import CONSENSUS, CONTROLLERS, FIG7, TABLE1, TABLE2, TABLE3

FIG7_PAPER = {c: FIG7[c] for c in CONTROLLERS}

ROLE_TASK = "role-assignment"
CONSENSUS_TASK = "consensus"
OUTCOMES = ("converge", "diverge", "no-convergence")
# Plurality ties are resolved toward the less favourable outcome.
TIE_ORDER = ("diverge", "no-convergence", "converge")
# Table 2's two criteria: the paper's (the cost curve, config.CostRule) and our earlier criterion:
# the role assignment (each target exactly one robot within r at the final step).
CRITERIA = ("cost_curve", "role_assignment")
# Success radii reported beside the primary one: the engine's default (2) and
# a looser 8 (< 10, half the closest target spacing, so discs never overlap).
SENSITIVITY_RADII = (2.0, 5.0, 8.0)


def make_tasks() -> dict:
    from bcast.theory.tasks import make_task

    return {ROLE_TASK: make_task(ROLE_TASK), CONSENSUS_TASK: make_task(CONSENSUS_TASK)}


def gains_of(values: dict):
    from bcast.theory.gains import paper_gains

    return paper_gains(*(values[key] for key in ("a0", "av", "ap", "c0", "cp")))


def bernoulli():
    from bcast.theory.perturbations import make_perturbation

    return make_perturbation("bernoulli")


def simulate(task, controller: str, gain_values: dict, e: float, *, runs: int, iters: int, seed: int,
             threshold=None, radius=None, record_positions=False, c_bar=None, limit=None):
    """One engine call with the paper's conventions.

    ``e``, ``c_bar`` and ``limit`` go to the controllers that take them (their specs
    say which); CDRM's c_bar defaults to c(0) = c0 (its spec's reading) and the
    modified controller's limit to the paper's elementwise gamma unless given
    (the reading-sensitivity section only)."""
    from bcast.sim.controllers import CONTROLLERS
    from bcast.sim.engine import simulate as engine_simulate

    given = {"e": e, "c_bar": c_bar, "limit": limit}
    options = {kw.name: given[kw.name] for kw in CONTROLLERS[controller].keywords if given.get(kw.name) is not None}
    return engine_simulate(
        task,
        controller=controller,
        gains=gains_of(gain_values),
        perturbation=bernoulli(),
        runs=runs,
        iters=iters,
        seed=seed,
        threshold=threshold,
        radius=radius,
        record_positions=record_positions,
        **options,
    )


def _int_or_none(value):
    return None if value is None or value < 0 else int(value)


def crowded_target(positions: np.ndarray, targets: np.ndarray, radius: float) -> np.ndarray:
    """Some target has two or more robots within radius; positions (..., N, n) -> (...)."""
    with np.errstate(all="ignore"):
        dist = np.linalg.norm(positions[..., :, None, :] - targets[None, :, :], axis=-1)
    return ((dist <= radius).sum(axis=-2) >= 2).any(axis=-1)


def robots_coincide(positions: np.ndarray, bound: float) -> np.ndarray:
    """Two robots at exactly the same point while every coordinate is within the divergence
    bound (max |x_ij| <= bound); (..., N, n) -> (...).

    Beyond the bound the float spacing can exceed the robots' offsets (at |x| ~ 1e23 it is
    ~1e7), so equal coordinates there are rounding, not a collision, and are not counted."""
    x = np.asarray(positions, dtype=float)
    with np.errstate(all="ignore"):
        same = (x[..., :, None, :] == x[..., None, :, :]).all(axis=-1)
        within = np.abs(x).max(axis=(-1, -2)) <= bound  # False for NaN
    N = x.shape[-2]
    same &= ~np.eye(N, dtype=bool)
    return same.any(axis=(-1, -2)) & within


def first_lasting_success(success: np.ndarray) -> int | None:
    """First step from which success holds through the last recorded step."""
    success = np.asarray(success, dtype=bool)
    if not success.size or not success[-1]:
        return None
    failures = np.flatnonzero(~success)
    return int(failures[-1] + 1) if failures.size else 0


def reference_cost(task) -> float:
    """J with every robot on its own target: the scale of J near the role assignment."""
    return float(task.cost(np.asarray(task.targets, dtype=float)))


# ---------------------------------------------------------------- one cell, both criteria


def run_outcomes(result, targets: np.ndarray, radius: float) -> np.ndarray:
    """The role-assignment criterion per run: 'diverge' if the engine marked it diverged,
    else 'converge' if the final positions are a role assignment (each target exactly
    one robot within radius), else 'no-convergence'."""
    diverged = np.asarray(result.diverged, dtype=bool)
    success = getattr(result, "success", None)
    if success is None or float(result.config.get("radius") or radius) != float(radius):
        success = assignment_success(result.final_positions, targets, radius)
    success = np.asarray(success, dtype=bool)
    return np.where(diverged, "diverge", np.where(success, "converge", "no-convergence"))


def cost_outcomes(result, rule, horizon: int | None = None, factor: float | None = None) -> np.ndarray:
    """The cost-curve criterion per run (config.CostRule) at ``horizon`` (default: the run's K)."""
    horizon = int(result.config["iters"]) if horizon is None else int(horizon)
    return stats.cost_curve_outcomes(result.cost, result.divergence_step, horizon,
                                     rule.factor if factor is None else factor, rule.tail, rule.points)


def cell_verdict(outcomes) -> str:
    """Plurality of the run outcomes; ties go to the less favourable (TIE_ORDER)."""
    counts = {name: int(np.sum(np.asarray(outcomes) == name)) for name in OUTCOMES}
    best = max(counts.values())
    return next(name for name in TIE_ORDER if counts[name] == best)


def _fractions(outcomes) -> dict:
    outcomes = np.asarray(outcomes)
    return {name: float(np.mean(outcomes == name)) for name in OUTCOMES}


def cell_summary(result, task, config: ReproConfig) -> dict:
    """One cell (a gain set, a controller, a reading) under both criteria.

    ``cost_curve`` (the paper's criterion): the verdict (plurality of the runs'
    :func:`cost_outcomes`, ties to the less favourable), the run fractions, and
    the fraction converged under the other factors (``config.cost_rule_factors``)
    and at the other horizons (``config.cost_rule_horizons`` up to the run's K,
    and K).  ``role_assignment``: the same for each target holding exactly one
    robot within ``config.radius`` at K, with the fraction at every radius of
    SENSITIVITY_RADII and the fraction of bounded runs with a crowded target.
    ``ran``: what the engine recorded it ran.
    """
    rule, radius = config.cost_rule, config.radius
    iters = int(result.config["iters"])
    diverged = np.asarray(result.diverged, dtype=bool)
    by_cost = cost_outcomes(result, rule)
    by_role = run_outcomes(result, task.targets, radius)
    horizons = sorted({h for h in config.cost_rule_horizons if h <= iters} | {iters})
    steps = np.asarray(result.divergence_step)[diverged]
    bounded_cost = np.asarray(result.final_cost)[~diverged]
    ran = result.config
    bound = float(DEFAULTS["bound"] if ran.get("bound") is None else ran["bound"])
    return {
        "runs": int(diverged.size),
        "cost_curve": {
            "verdict": cell_verdict(by_cost),
            "fractions": _fractions(by_cost),
            "converge_by_factor": {f"{f:g}": float(np.mean(cost_outcomes(result, rule, factor=f) == "converge"))
                                   for f in config.cost_rule_factors},
            "converge_by_horizon": {str(h): float(np.mean(cost_outcomes(result, rule, horizon=h) == "converge"))
                                    for h in horizons},
        },
        "role_assignment": {
            "verdict": cell_verdict(by_role),
            "fractions": _fractions(by_role),
            "converge_by_radius": {
                f"{r:g}": float(np.mean(assignment_success(result.final_positions, task.targets, r) & ~diverged))
                for r in SENSITIVITY_RADII},
            # Bounded runs in which some target has two or more robots within the radius.
            "fraction_crowded": float(np.mean(crowded_target(result.final_positions, task.targets, radius)
                                              & ~diverged)),
        },
        # Diverged runs whose last positions are within the divergence bound with two robots on the
        # same point: J is infinite through the overlap term (a collision), not because the positions
        # blew up (beyond the bound, equal floats are rounding: robots_coincide).
        "fraction_diverged_robots_coincide": float(np.mean(diverged & robots_coincide(result.final_positions, bound))),
        "median_divergence_step": float(np.median(steps)) if steps.size else None,
        "median_saturation_fraction": _median_or_none(np.asarray(result.saturation_fraction)[~diverged]),
        "median_final_cost_ratio": (float(np.median(bounded_cost) / reference_cost(task))
                                    if bounded_cost.size else None),
        "ran": {"task": ran["task"]["name"], "task_reading": ran["task"]["reading"],
                "controller": ran["controller"], "e": ran.get("e"), "limit": ran.get("limit"),
                "c_bar": ran.get("c_bar"), "iters": iters, "seed": ran["seed"]},
    }


def agreement(cells: dict, paper: dict) -> dict:
    """Per criterion, per controller: our cell verdict is the paper's word."""
    return {criterion: {c: cell[criterion]["verdict"] == paper[c] for c, cell in cells.items()}
            for criterion in CRITERIA}


# ---------------------------------------------------------------- Figures 4-7


def role_assignment_figures(config: ReproConfig, tasks: dict) -> dict:
    """Figs 4, 5, 6, 7: one run per controller, Table 1's gains, e = 0.5, K = 2000;
    beside it the same setting over ``config.table2_runs`` runs (Fig 7's verdict)."""
    task = tasks[ROLE_TASK]
    seed = config.seeds()["role_figures"]
    out = {"seed": seed, "iters": config.iters_role, "radius": config.radius, "e": TABLE1["e"],
           "reference_cost": reference_cost(task), "controllers": {}}
    for controller in CONTROLLERS:
        result = simulate(task, controller, TABLE1["gains"], TABLE1["e"], runs=1, iters=config.iters_role,
                          seed=seed, radius=config.radius, record_positions="all")
        positions = result.positions[0]  # (steps, N, n)
        success_by_step = assignment_success(positions, task.targets, config.radius)
        steps = np.asarray(result.position_steps)
        snapshots = {int(k): positions[np.flatnonzero(steps == k)[0]] for k in (0, *config.snapshot_steps)
                     if k in steps}
        lasting = first_lasting_success(success_by_step)
        # The single plotted run beside the same setting over many runs.
        many = simulate(task, controller, TABLE1["gains"], TABLE1["e"], runs=config.table2_runs,
                        iters=config.iters_role, seed=seed, radius=config.radius)
        if controller == "modified":
            out["c2_evidence"] = c2_evidence_from_simulation(many)
        out["controllers"][controller] = {
            "cost": result.cost[0],
            "snapshots": snapshots,
            "diverged": bool(result.diverged[0]),
            "divergence_step": _int_or_none(result.divergence_step[0]),
            "cost_curve": str(cost_outcomes(result, config.cost_rule)[0]),
            "success": bool(success_by_step[-1]),
            "success_from_step": None if lasting is None else int(steps[lasting]),
            "final_cost": _finite_or_none(result.cost[0][-1]),
            "many_runs": cell_summary(many, task, config),
        }
    return out


def _median_or_none(values):
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return float(np.median(values)) if values.size else None


def _finite_or_none(value):
    value = float(value)
    return value if np.isfinite(value) else None


# ---------------------------------------------------------------- Figures 8-9


def consensus_figures(config: ReproConfig, tasks: dict) -> dict:
    """Figs 8, 9: one run per controller, consensus gains, e = 1, K = 2000."""
    task = tasks[CONSENSUS_TASK]
    seed = config.seeds()["consensus_figures"]
    out = {"seed": seed, "iters": config.iters_consensus_figures, "e": CONSENSUS["e"],
           "threshold": config.threshold, "controllers": {}}
    steps = [0, *config.snapshot_steps]
    for controller in CONTROLLERS:
        result = simulate(task, controller, CONSENSUS["gains"], CONSENSUS["e"], runs=1,
                          iters=config.iters_consensus_figures, seed=seed, threshold=config.threshold,
                          record_positions=steps)
        position_steps = list(np.asarray(result.position_steps))
        out["controllers"][controller] = {
            "cost": result.cost[0],
            "snapshots": {int(k): result.positions[0][position_steps.index(k)] for k in steps},
            "diverged": bool(result.diverged[0]),
            "convergence_time": _int_or_none(result.convergence_time[0]),
            "final_cost": _finite_or_none(result.cost[0][-1]),
        }
    return out


# ---------------------------------------------------------------- Table 2


def gain_sets() -> list:
    """(name, gain values, the paper's words) for Fig 7 (Table 1's gains) and Table 2's rows."""
    sets = [("table1", TABLE1["gains"], dict(FIG7_PAPER))]
    return sets + [(f"table2-row{i}", row["gains"], dict(row["paper"]))
                   for i, row in enumerate(TABLE2["rows"], start=1)]


def table2(config: ReproConfig, tasks: dict) -> list[dict]:
    """Table 2: five gain rows x three controllers on role assignment, e = 0.5, both criteria."""
    task = tasks[ROLE_TASK]
    seed = config.seeds()["table2"]
    rows = []
    for name, values, paper in gain_sets()[1:]:
        entry = {"gain_set": name, "gains": dict(values), "paper": paper, "runs": config.table2_runs,
                 "iters": config.iters_role, "seed": seed, "e": TABLE1["e"], "c_bar_cdrm": float(values["c0"]),
                 "radius": config.radius, "reference_cost": reference_cost(task), "cells": {}}
        for controller in CONTROLLERS:
            result = simulate(task, controller, values, TABLE1["e"], runs=config.table2_runs,
                              iters=config.iters_role, seed=seed, radius=config.radius)
            entry["cells"][controller] = cell_summary(result, task, config)
            if controller == "modified":
                entry["c2_evidence"] = c2_evidence_from_simulation(result)
        entry["agrees"] = agreement(entry["cells"], paper)
        rows.append(entry)
    return rows


# ---------------------------------------------------------------- Reading sensitivity

PRINTED_ROLE_TASK = "role-assignment-as-printed"


def c_bar_alternatives(gain_values: dict, iters: int) -> dict:
    """CDRM's constant c_bar: ours (c0) and two other constants (an interpretation;
    docs/readings.md leaves c_bar a parameter).  Label -> value."""
    c_final = float(np.asarray(gains_of(gain_values).c(iters), dtype=float))
    c0 = float(gain_values["c0"])
    return {"c0": c0, "c(K)": c_final, "c0/10": c0 / 10.0}


class Alternative(NamedTuple):
    """One labelled alternative to a reading or a parameter of ours (never a replacement).

    ``controllers``: the cells it changes (the others are ours, unchanged);
    ``task``: the role-assignment task it runs; ``options(e, gain values, K)``:
    the controller keywords it sets (``e``, ``limit``, ``c_bar``);
    ``iters(config)``: its horizon K; ``runs(config)``: runs per cell.  Table 3's
    alternatives are :mod:`bcast.paper_repro.table3_readings`'.
    """

    name: str
    kind: str
    label: str
    note: str
    controllers: tuple
    runs: Callable
    options: Callable = lambda e, values, iters: {}
    task: str = ROLE_TASK
    iters: Callable = lambda config: config.iters_role


def _c_bar_alternative(label: str) -> Alternative:
    return Alternative(
        name=f"cdrm-c_bar={label}", kind="interpretation", label=f"CDRM's c_bar = {label}",
        note="CDRM is not defined in the paper; its constant c_bar is ours to choose (docs/readings.md): ours is c0, "
        "c(K) is the gain schedule's c at k = K, c0/10 a smaller constant",
        controllers=("cdrm",), runs=lambda config: config.sensitivity_runs,
        options=lambda e, values, iters: {"c_bar": c_bar_alternatives(values, iters)[label]})


#: The alternatives of the reading-sensitivity section, in the order the report lists them.
ALTERNATIVES = Registry("alternative", [
    Alternative(
        name="overlap-as-printed", kind="reading", label="eq. (6)'s overlap term as printed",
        note="lambda / prod_{i<j} ||x_i - p_j||, which never involves p_1 and does not keep two robots apart, "
        "in place of our ||x_i - x_j|| (docs/readings.md)",
        controllers=CONTROLLERS, runs=lambda config: config.sensitivity_runs, task=PRINTED_ROLE_TASK),
    _c_bar_alternative("c(K)"),
    _c_bar_alternative("c0/10"),
    Alternative(
        name="limit=euclidean", kind="reading", label="Euclidean-norm limit (the title's 'norm-limited')",
        note="each robot's update vector d_i projected onto the ball ||d_i||_2 <= e (the modified controller's "
        "limit='euclidean') in place of eqs. (7)-(8)'s elementwise gamma; the title and abstract speak of "
        "'limiting the norm of the update vector'",
        controllers=("modified",), runs=lambda config: config.variant_runs,
        options=lambda e, values, iters: {"limit": "euclidean"}),
    Alternative(
        name="e/2", kind="parameter", label="e halved",
        note="the saturation level e halved (0.25 for role assignment, 0.5 for consensus)",
        controllers=("modified",), runs=lambda config: config.variant_runs,
        options=lambda e, values, iters: {"e": e / 2}),
    Alternative(
        name="2e", kind="parameter", label="e doubled",
        note="the saturation level e doubled (1 for role assignment, 2 for consensus)",
        controllers=("modified",), runs=lambda config: config.variant_runs,
        options=lambda e, values, iters: {"e": 2 * e}),
    Alternative(
        name="K=4000", kind="parameter", label="horizon K = 4000",
        note="the runs go on to K = 4000, twice the paper's plotted horizon, and are graded there; Table 3 "
        "already runs to K = 4000 (a run's first k with J <= 5 does not depend on K, so K only censors)",
        controllers=CONTROLLERS, runs=lambda config: config.variant_runs,
        iters=lambda config: config.long_horizon),
])


def _alternative_rows(alt: Alternative, config: ReproConfig, task, seed: int) -> list[dict]:
    runs, iters, e = alt.runs(config), alt.iters(config), TABLE1["e"]
    rows = []
    for name, values, paper in gain_sets():
        options = alt.options(e, values, iters)
        cells = {}
        for controller in alt.controllers:
            result = simulate(task, controller, values, options.get("e", e), runs=runs, iters=iters, seed=seed,
                              radius=config.radius, c_bar=options.get("c_bar"), limit=options.get("limit"))
            cells[controller] = cell_summary(result, task, config)
        rows.append({"gain_set": name, "gains": dict(values), "paper": {c: paper[c] for c in alt.controllers},
                     "cells": cells, "agrees": agreement(cells, paper)})
    return rows


def reading_sensitivity(config: ReproConfig, tasks: dict) -> dict:
    """Table 2 / Fig 7's cells under each of ALTERNATIVES (Table 3's: :mod:`bcast.paper_repro.table3_readings`).

    Each alternative changes one reading or parameter and keeps everything else;
    both criteria are reported.  Role-assignment cells use one recorded seed for
    every cell (common random numbers between the alternatives) and
    ``alt.runs(config)`` runs per cell; they are not paired with ours (Fig 7's
    and Table 2's cells have their own seeds and more runs), which the report
    says.  The cells an alternative does not change are ours (Fig 7's and
    Table 2's), not recomputed.
    """
    from bcast.theory.tasks import make_task

    seed = config.seeds()["reading_sensitivity"]
    out = []
    for alt in ALTERNATIVES.values():
        task = tasks[alt.task] if alt.task in tasks else make_task(alt.task)
        out.append({
            "name": alt.name, "kind": alt.kind, "label": alt.label, "note": alt.note,
            "task": task.name, "task_reading": task.reading, "controllers": list(alt.controllers),
            "runs": alt.runs(config), "iters": alt.iters(config), "seed": seed,
            "rows": _alternative_rows(alt, config, task, seed),
        })
    return {"seed": seed, "radius": config.radius, "e": TABLE1["e"], "ours_task": ROLE_TASK, "alternatives": out}


# ---------------------------------------------------------------- Table 3


def table3_times(config: ReproConfig, tasks: dict, runs: int) -> dict:
    """Convergence times (first k with J <= 5; -1 when never within K) per controller,
    and each controller's median fraction of limited deterministic steps."""
    task = tasks[CONSENSUS_TASK]
    seed = config.seeds()["table3"]
    times, saturation = {}, {}
    for controller in CONTROLLERS:
        result = simulate(task, controller, CONSENSUS["gains"], CONSENSUS["e"], runs=runs,
                          iters=config.iters_table3, seed=seed, threshold=config.threshold)
        t = np.asarray(result.convergence_time).astype(int)
        times[controller] = np.where(t >= 0, t, stats.NOT_CONVERGED)
        saturation[controller] = _median_or_none(result.saturation_fraction)
        if controller == "modified":
            evidence = c2_evidence_from_simulation(result)
    return times, saturation, evidence


def table3(config: ReproConfig, tasks: dict) -> dict:
    """Table 3: (a) 10 runs as in the paper, (b) many runs with 95% intervals, (c) the controllers
    compared run by run, (d) the alternatives of :mod:`bcast.paper_repro.table3_readings`.

    The 10-run set is simulated separately with the same seed; by the engine's
    stream contract it equals the first 10 runs of the large set.  Every controller
    runs on the same seed, so run r of each draws the same beta(k): the runs are
    paired (common random numbers), and the comparisons use the pairing
    (:func:`bcast.sim.paired.paired_comparison`; the bootstrap that resamples the
    two sets independently is kept beside it, labelled).
    """
    from bcast.paper_repro import consensus_step, table3_readings
    from bcast.sim import paired

    small, _, _ = table3_times(config, tasks, config.table3_small_runs)
    large, saturation, evidence = table3_times(config, tasks, config.table3_runs)
    rng = np.random.default_rng(config.seeds()["bootstrap"])
    runs10, runs_many = {}, {}
    for controller in CONTROLLERS:
        runs10[controller] = {**stats.summarize(small[controller]), "times": small[controller].tolist()}
        runs_many[controller] = table3_readings.column_summary(large[controller], rng, config, controller,
                                                               saturation[controller])
    done_std, _ = stats.split_times(large["standard"])
    done_mod, _ = stats.split_times(large["modified"])
    independent = stats.improvement_ci(done_std, done_mod, rng, config.bootstrap_resamples)
    pairs = {}
    for other in ("standard", "cdrm"):
        entry = paired.paired_comparison(large[other], large["modified"], labels=(other, "modified"))
        entry["paired_bootstrap"] = paired.paired_bootstrap(large[other], large["modified"], rng,
                                                            config.bootstrap_resamples)
        pairs[f"modified_vs_{other}"] = entry
    headline = pairs["modified_vs_standard"]["improvement"]
    paper_improvement = 1.0 - TABLE3["modified"]["mean"] / TABLE3["standard"]["mean"]
    ten = runs10
    ten_improvement = (1.0 - ten["modified"]["mean"] / ten["standard"]["mean"]
                       if ten["modified"]["mean"] is not None and ten["standard"]["mean"] else None)
    return {
        "paper": {c: dict(TABLE3[c]) for c in CONTROLLERS},
        "runs10": runs10,
        "runs1000": runs_many,
        "runs_large": config.table3_runs,
        "iters": config.iters_table3,
        "threshold": config.threshold,
        "seed": config.seeds()["table3"],
        "c2_evidence": evidence,
        "paired": {**pairs, "runs10_modified_vs_standard": paired.paired_comparison(
            small["standard"], small["modified"], labels=("standard", "modified")), "methods": dict(paired.METHODS)},
        "improvement_modified_vs_standard": {
            "paper": paper_improvement,
            "paper_printed": TABLE3["improvement_modified_vs_standard"],
            "runs10": ten_improvement,
            "runs1000": None if headline is None or headline["value"] is None else {
                **headline, "method": "Fieller's interval for the ratio of paired means (run r of each controller "
                                      "draws the same beta(k))"},
            "independent_bootstrap": None if independent is None else {
                **independent, "method": "percentile bootstrap resampling the two controllers' runs independently "
                                         "(ignores the pairing, so wider)"},
            "paper_inside_ci95": stats.inside(paper_improvement, (headline or {}).get("ci95")),
        },
        "readings": table3_readings.readings(config, tasks, large, runs_many),
        "anytime": anytime_table3(small, large, config.iters_table3),
        # What the rescaling claim implies for this task and these gains (a proof, or unknown).
        "shorter_step": consensus_step.check(tasks[CONSENSUS_TASK], gains_of(CONSENSUS["gains"]), CONSENSUS["e"],
                                             bernoulli()).to_dict(),
    }


def anytime_table3(small: dict, large: dict, iters: int) -> dict:
    """Table 3's anytime-valid side (bcast.sim.confseq): per controller the interval of the mean convergence
    time with never as K, over the 10 runs and over all runs (one look at each, as ``bcast simulate`` reads
    it), and the paired runs after which ``bcast compare``'s batch schedule decides modified vs standard
    on these same runs (Table 3's seed: ``bcast compare --seed`` with that seed gives the same)."""
    from bcast.sim import confseq
    from bcast.sim.compare import runs_to_decide
    from bcast.sim.sequential import DEFAULTS, capped_times

    alpha = DEFAULTS["alpha"]

    def interval(times):
        values = capped_times(times, iters)
        lo, hi = confseq.confidence_sequence(values, [values.size], alpha=alpha, lower=0.0, upper=float(iters))
        return {"runs": int(values.size), "capped_mean": float(values.mean()), "interval": [float(lo[0]), float(hi[0])]}

    decide = runs_to_decide(capped_times(large["modified"], iters), capped_times(large["standard"], iters),
                            span=float(iters), alpha=alpha, batch=DEFAULTS["batch"])
    return {"method": confseq.METHOD, "alpha": alpha, "never_counts_as": iters,
            "runs10": {c: interval(small[c]) for c in CONTROLLERS},
            "runs_large": {c: interval(large[c]) for c in CONTROLLERS},
            "modified_vs_standard": {**decide, "first": "modified", "second": "standard",
                                     "available_runs": int(np.asarray(large["modified"]).size)}}


# ---------------------------------------------------------------- Conditions and proofs


#: The task each printed gain set is used with in the paper: Table 1's and Table 2's rows on role
#: assignment (Figs 4-7, Table 2), the consensus gains on consensus (the paragraph after eq. (21)).
TASK_OF_GAIN_SET = {"table1": ROLE_TASK, **{f"table2-row{i}": ROLE_TASK for i in range(1, 6)},
                    "consensus": CONSENSUS_TASK}
#: Inputs that differ between the gain sets of one task: conditions needing them are run per gain set.
PER_GAIN_SET = frozenset({"gains", "c2_evidence"})


def condition_jobs() -> list[tuple[str, str]]:
    """The (scope, condition) checks that need no simulation result, costliest first.

    A condition that needs none of :data:`PER_GAIN_SET` is checked once per task (scope: the
    task's name, :data:`TASK_OF_GAIN_SET`'s values); one that needs the gains but not the C2
    evidence once per gain set (scope: the gain set's name).  Each is a deterministic function of
    its scope, so they can run in any process and any order (:func:`run_condition_job`).
    """
    from bcast.theory.conditions import CONDITIONS
    from bcast.theory.gains import PAPER_GAIN_SETS

    jobs = []
    for key, condition in CONDITIONS.items():
        needs = set(condition.needs)
        if "c2_evidence" in needs:
            continue
        scopes = PAPER_GAIN_SETS if "gains" in needs else dict.fromkeys(TASK_OF_GAIN_SET.values())
        jobs += [(scope, key) for scope in scopes]
    return jobs


def _condition_inputs(tasks: dict, scope: str, c2_evidence=None) -> dict:
    """The inputs of a condition for a task name or a gain set name (see :func:`condition_jobs`)."""
    from bcast.theory.gains import PAPER_GAIN_SETS

    if scope in PAPER_GAIN_SETS:
        return {"task": tasks[TASK_OF_GAIN_SET[scope]], "box": None, "gains": gains_of(PAPER_GAIN_SETS[scope]),
                "perturbation": bernoulli(), "c2_evidence": c2_evidence}
    return {"task": tasks[scope], "box": None, "perturbation": bernoulli()}


def run_condition_job(tasks: dict, scope: str, key: str):
    """The Verdict of condition ``key`` for ``scope`` (one entry of :func:`condition_jobs`)."""
    from bcast.theory.conditions import CONDITIONS

    return CONDITIONS[key].run(_condition_inputs(tasks, scope))


def conditions(config: ReproConfig, tasks: dict, c2_evidence: dict | None = None,
               precomputed: dict | None = None) -> dict:
    """Theorem 1's conditions (bcast.theory.conditions.CONDITIONS) for every printed gain set.

    Role assignment (overlap reading) for Table 1 and Table 2's rows, consensus
    for the consensus gains (:data:`TASK_OF_GAIN_SET`).  C2 gets the modified
    controller's simulation evidence for that gain set (``c2_evidence[name]``, from
    ``bcast.evidence.c2_evidence_from_simulation``).  The checks of :func:`condition_jobs`
    (those that need no C2 evidence, the costly symbolic ones among them) are taken from
    ``precomputed`` ({(scope, condition): Verdict}, e.g. computed in parallel) or run here;
    a condition needing neither the gains nor the evidence is checked once per task.

    Per gain set: ``{"task", "gains", "conditions": {"C1": ..., "C5": ...}}``, each
    condition exactly ``Verdict.to_dict()``, the shape of
    ``bcast check --json``'s condition entries.
    """
    from bcast.theory.conditions import CONDITIONS
    from bcast.theory.gains import PAPER_GAIN_SETS

    done = dict(precomputed or {})
    for scope, key in condition_jobs():
        if (scope, key) not in done:
            done[scope, key] = run_condition_job(tasks, scope, key)
    c2_evidence = c2_evidence or {}
    out = {}
    for name, values in PAPER_GAIN_SETS.items():
        task = tasks[TASK_OF_GAIN_SET[name]]
        results = {}
        for key, condition in CONDITIONS.items():
            if "c2_evidence" in condition.needs:
                results[key] = condition.run(_condition_inputs(tasks, name, c2_evidence.get(name)))
            else:
                results[key] = done[(name if "gains" in condition.needs else task.name), key]
        out[name] = {"task": task.name, "gains": dict(values),
                     "conditions": {key: result.to_dict() for key, result in results.items()}}
    return out


#: The cases :func:`proof_case` checks, costliest first (``bcast repro`` runs one symbolic job per case,
#: :func:`bcast.paper_repro.run.symbolic_jobs`): {label: (task name, printed numbers with gains and e)}.
PROOF_CASES = {
    "role-assignment (Table 1 gains, e=0.5)": (ROLE_TASK, TABLE1),
    "consensus (consensus gains, e=1)": (CONSENSUS_TASK, CONSENSUS),
}


def proof_case(config: ReproConfig, tasks: dict, label: str) -> dict:
    """{claim: its Verdict.to_dict() without ``data``} of bcast.proofs_checks.run.check_proofs for
    the case ``label`` of :data:`PROOF_CASES`."""
    from bcast.proofs_checks.run import check_proofs

    task_name, printed = PROOF_CASES[label]
    claims = check_proofs(tasks[task_name], gains_of(printed["gains"]), printed["e"], bernoulli(), runs=config.proofs_runs,
                          iters=config.proofs_iters, seed=config.seeds()["proofs"])
    return {name: _claim_json(claim) for name, claim in claims.items()}


def _claim_json(claim) -> dict:
    """The claim's ``Verdict.to_dict()`` without its bulky per-sample ``data``."""
    return {key: value for key, value in claim.to_dict().items() if key != "data"}
