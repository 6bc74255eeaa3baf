"""The paper's numerical experiments, each a function returning plain data.

Every experiment calls :func:`bcast.sim.engine.simulate` (the batched engine) with
the paper's printed parameters; the outputs are JSON-friendly dicts plus, for
the figures, the arrays to plot.  Nothing here looks at the paper's outcome.

Readings used (READING.md), named in the report: Table 1's garbled layout,
the overlap term ``||x_i - x_j||`` of eq. (6), consensus ``J = sum_i
||x_i - p_i||^2`` (eq. (21)), k/2 as integer division with gains held on odd
k, memory held at odd steps (eq. (3)), and CDRM as constant-length random
movement ``c_bar beta`` with the standard deterministic step, ``c_bar = c0``.
"""
from __future__ import annotations

import numpy as np

from bcast.evidence import c2_evidence_from_simulation
from bcast.paper_repro import stats
from bcast.sim.metrics import assignment_success
from bcast.paper_repro.config import ReproConfig
from bcast.paper_repro.paper_numbers import CONSENSUS, CONTROLLERS, FIG7, TABLE1, TABLE2, TABLE3

FIG7_PAPER = {c: FIG7[c] for c in CONTROLLERS}

ROLE_TASK = "role-assignment"
CONSENSUS_TASK = "consensus"
OUTCOMES = ("converge", "diverge", "no-convergence")
# Plurality ties are resolved toward the less favourable outcome.
TIE_ORDER = ("diverge", "no-convergence", "converge")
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
             threshold=None, radius=None, record_positions=False, c_bar=None):
    """One engine call with the paper's conventions.

    ``e`` and ``c_bar`` go to the controllers that take them (their specs say which);
    CDRM's c_bar defaults to c(0) = c0 (its spec's reading) unless ``c_bar`` is given
    (the reading-sensitivity section only)."""
    from bcast.sim.controllers import CONTROLLERS
    from bcast.sim.engine import simulate as engine_simulate

    given = {"e": e, "c_bar": c_bar}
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


def first_lasting_success(success: np.ndarray) -> int | None:
    """First step from which success holds through the last recorded step."""
    success = np.asarray(success, dtype=bool)
    if not success.size or not success[-1]:
        return None
    failures = np.flatnonzero(~success)
    return int(failures[-1] + 1) if failures.size else 0


# ---------------------------------------------------------------- Figures 4-7


def role_assignment_figures(config: ReproConfig, tasks: dict) -> dict:
    """Figs 4, 5, 6, 7: one run per controller, Table 1's gains, e = 0.5, K = 2000."""
    task = tasks[ROLE_TASK]
    seed = config.seeds()["role_figures"]
    out = {"seed": seed, "iters": config.iters_role, "radius": config.radius, "controllers": {}}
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
        outcomes = run_outcomes(many, task.targets, config.radius)
        if controller == "modified":
            out["c2_evidence"] = c2_evidence_from_simulation(many)
        out["controllers"][controller] = {
            "cost": result.cost[0],
            "snapshots": snapshots,
            "diverged": bool(result.diverged[0]),
            "divergence_step": _int_or_none(result.divergence_step[0]),
            "success": bool(success_by_step[-1]),
            "success_from_step": None if lasting is None else int(steps[lasting]),
            "final_cost": _finite_or_none(result.cost[0][-1]),
            "many_runs": {
                "runs": int(outcomes.size),
                **{f"fraction_{name.replace('-', '_')}": float(np.mean(outcomes == name)) for name in OUTCOMES},
                "median_saturation_fraction": _median_or_none(
                    np.asarray(many.saturation_fraction)[~np.asarray(many.diverged, dtype=bool)]),
            },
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
    out = {"seed": seed, "iters": config.iters_consensus_figures, "controllers": {}}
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


def run_outcomes(result, targets: np.ndarray, radius: float) -> np.ndarray:
    """Per run: 'diverge' if the engine marked it diverged, else 'converge' if the
    final positions are a role assignment (each target exactly one robot within
    radius), else 'no-convergence'."""
    diverged = np.asarray(result.diverged, dtype=bool)
    success = getattr(result, "success", None)
    if success is None:
        success = assignment_success(result.final_positions, targets, radius)
    success = np.asarray(success, dtype=bool)
    return np.where(diverged, "diverge", np.where(success, "converge", "no-convergence"))


def cell_verdict(outcomes) -> str:
    """Plurality of the run outcomes; ties go to the less favourable (TIE_ORDER)."""
    counts = {name: int(np.sum(np.asarray(outcomes) == name)) for name in OUTCOMES}
    best = max(counts.values())
    return next(name for name in TIE_ORDER if counts[name] == best)


def table2(config: ReproConfig, tasks: dict) -> list[dict]:
    """Table 2: five gain rows x three controllers on role assignment, e = 0.5."""
    task = tasks[ROLE_TASK]
    seed = config.seeds()["table2"]
    # J with every robot on its own target: the scale of J near the role assignment.
    reference_cost = float(task.cost(np.asarray(task.targets, dtype=float)))
    rows = []
    for row in TABLE2["rows"]:
        entry = {"gains": dict(row["gains"]), "paper": dict(row["paper"]), "runs": config.table2_runs,
                 "e": TABLE1["e"], "c_bar_cdrm": float(row["gains"]["c0"]), "radius": config.radius,
                 "reference_cost": reference_cost,
                 "fraction_converged": {}, "fraction_diverged": {}, "fraction_no_convergence": {},
                 "median_divergence_step": {}, "median_final_cost_ratio": {},
                 "fraction_converged_by_radius": {}, "median_saturation_fraction": {}}
        for controller in CONTROLLERS:
            result = simulate(task, controller, row["gains"], TABLE1["e"], runs=config.table2_runs,
                              iters=config.iters_role, seed=seed, radius=config.radius)
            outcomes = run_outcomes(result, task.targets, config.radius)
            entry[controller] = cell_verdict(outcomes)
            if controller == "modified":
                entry["c2_evidence"] = c2_evidence_from_simulation(result)
            runs = outcomes.size
            entry["fraction_converged"][controller] = float(np.sum(outcomes == "converge") / runs)
            entry["fraction_diverged"][controller] = float(np.sum(outcomes == "diverge") / runs)
            entry["fraction_no_convergence"][controller] = float(np.sum(outcomes == "no-convergence") / runs)
            diverged = np.asarray(result.diverged, dtype=bool)
            steps = np.asarray(result.divergence_step)[diverged]
            entry["median_divergence_step"][controller] = float(np.median(steps)) if steps.size else None
            saturation = np.asarray(result.saturation_fraction)[~diverged]
            entry["median_saturation_fraction"][controller] = (
                float(np.median(saturation)) if saturation.size else None)
            bounded_cost = np.asarray(result.final_cost)[~diverged]
            entry["median_final_cost_ratio"][controller] = (
                float(np.median(bounded_cost) / reference_cost) if bounded_cost.size else None)
            entry["fraction_converged_by_radius"][controller] = {
                f"{r:g}": float(np.mean(assignment_success(result.final_positions, task.targets, r) & ~diverged))
                for r in SENSITIVITY_RADII}
        entry["agrees"] = {c: entry[c] == entry["paper"][c] for c in CONTROLLERS}
        rows.append(entry)
    return rows


# ---------------------------------------------------------------- Reading sensitivity

PRINTED_ROLE_TASK = "role-assignment-as-printed"


def c_bar_alternatives(gain_values: dict, iters: int) -> dict:
    """CDRM's constant c_bar: ours (c0) and two other constants (an interpretation;
    READING.md leaves c_bar a parameter).  Label -> value."""
    c_final = float(np.asarray(gains_of(gain_values).c(iters), dtype=float))
    c0 = float(gain_values["c0"])
    return {"c0": c0, "c(K)": c_final, "c0/10": c0 / 10.0}


def _cell_summary(result, targets, radius) -> dict:
    """The Table 2 criterion for one cell, with its run fractions."""
    outcomes = run_outcomes(result, targets, radius)
    runs = int(outcomes.size)
    diverged = np.asarray(result.diverged, dtype=bool)
    steps = np.asarray(result.divergence_step)[diverged]
    return {
        "verdict": cell_verdict(outcomes),
        "runs": runs,
        "fraction_converged": float(np.sum(outcomes == "converge") / runs),
        "fraction_diverged": float(np.sum(outcomes == "diverge") / runs),
        "fraction_no_convergence": float(np.sum(outcomes == "no-convergence") / runs),
        "median_divergence_step": float(np.median(steps)) if steps.size else None,
        "median_saturation_fraction": _median_or_none(np.asarray(result.saturation_fraction)[~diverged]),
        "fraction_converged_by_radius": {
            f"{r:g}": float(np.mean(assignment_success(result.final_positions, targets, r) & ~diverged))
            for r in SENSITIVITY_RADII},
        # Bounded runs in which some target has two or more robots within the radius.
        "fraction_crowded": float(np.mean(crowded_target(result.final_positions, targets, radius) & ~diverged)),
        # What the engine recorded it ran (the task's name and reading, CDRM's c_bar).
        "task": result.config["task"]["name"],
        "task_reading": result.config["task"]["reading"],
        "c_bar": result.config.get("c_bar"),
    }


def reading_sensitivity(config: ReproConfig, tasks: dict) -> dict:
    """Table 2 / Fig 7's cells under alternative readings, with Table 2's criterion.

    (1) The overlap term of eq. (6) as printed (task ``role-assignment-as-printed``)
    in place of our ``||x_i - x_j||``: Table 1's gains and the five Table 2 rows,
    all three controllers.  (2) CDRM's c_bar (an interpretation): the Table 2 CDRM
    cells, our task, with c_bar = c(K) and c0/10 beside ours (c0, which is Table 2's
    own cell and is not recomputed here).  One recorded seed for every cell
    (common random numbers); ``config.sensitivity_runs`` runs per cell.
    """
    from bcast.theory.tasks import make_task

    printed = make_task(PRINTED_ROLE_TASK)
    ours = tasks[ROLE_TASK]
    seed = config.seeds()["reading_sensitivity"]
    runs, iters, radius, e = config.sensitivity_runs, config.iters_role, config.radius, TABLE1["e"]
    gain_sets = [("table1", TABLE1["gains"], dict(FIG7_PAPER))]
    gain_sets += [(f"table2-row{i}", row["gains"], row["paper"]) for i, row in enumerate(TABLE2["rows"], start=1)]
    overlap = []
    for name, values, paper in gain_sets:
        entry = {"gain_set": name, "gains": dict(values), "paper": dict(paper), "cells": {}}
        for controller in CONTROLLERS:
            result = simulate(printed, controller, values, e, runs=runs, iters=iters, seed=seed, radius=radius)
            entry["cells"][controller] = _cell_summary(result, printed.targets, radius)
        entry["agrees"] = {c: entry["cells"][c]["verdict"] == paper[c] for c in CONTROLLERS}
        overlap.append(entry)
    c_bar_rows = []
    for index, row in enumerate(TABLE2["rows"], start=1):
        values = row["gains"]
        entry = {"gain_set": f"table2-row{index}", "gains": dict(values), "paper": row["paper"]["cdrm"],
                 "c_bar": {}, "cells": {}}
        for label, value in c_bar_alternatives(values, iters).items():
            entry["c_bar"][label] = value
            if label == "c0":
                continue  # ours: Table 2's CDRM cell
            result = simulate(ours, "cdrm", values, e, runs=runs, iters=iters, seed=seed, radius=radius,
                              c_bar=value)
            entry["cells"][label] = _cell_summary(result, ours.targets, radius)
        c_bar_rows.append(entry)
    return {
        "seed": seed,
        "runs": runs,
        "iters": iters,
        "radius": radius,
        "e": e,
        "overlap_as_printed": {
            "task": PRINTED_ROLE_TASK,
            "reading": printed.reading,
            "ours_task": ROLE_TASK,
            "rows": overlap,
        },
        "cdrm_c_bar": {
            "interpretation": "an interpretation: CDRM is not defined in the paper; c_bar is a constant we "
            "choose (READING.md). "
            "c0 is our reading; c(K) is the schedule's c at k = K; c0/10 is a smaller constant",
            "task": ROLE_TASK,
            "ours": "c0",
            "rows": c_bar_rows,
        },
    }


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
    """Table 3: (a) 10 runs as in the paper, (b) many runs with 95% intervals.

    The 10-run set is simulated separately with the same seed; by the engine's
    stream contract it equals the first 10 runs of the large set.
    """
    small, _, _ = table3_times(config, tasks, config.table3_small_runs)
    large, saturation, evidence = table3_times(config, tasks, config.table3_runs)
    rng = np.random.default_rng(config.seeds()["bootstrap"])
    runs10, runs_many = {}, {}
    for controller in CONTROLLERS:
        runs10[controller] = {**stats.summarize(small[controller]), "times": small[controller].tolist()}
        done, _ = stats.split_times(large[controller])
        summary = stats.summarize(large[controller])
        summary["ci95"] = stats.mean_ci(done)
        summary["median_saturation_fraction"] = saturation[controller]
        summary["std_ci95"] = stats.std_ci(done, rng, config.bootstrap_resamples)
        summary["ten_run_ranges95"] = stats.small_sample_ranges(done, rng, config.bootstrap_resamples,
                                                                config.table3_small_runs)
        paper = TABLE3[controller]
        ranges = summary["ten_run_ranges95"] or {}
        summary["paper_inside"] = {
            "mean_ci95": stats.inside(paper["mean"], summary["ci95"]),
            "std_ci95": stats.inside(paper["std"], summary["std_ci95"]),
            **{f"ten_run_{key}": stats.inside(paper[key], ranges.get(key)) for key in ("min", "max", "mean", "std")},
        }
        runs_many[controller] = summary
    done_std, _ = stats.split_times(large["standard"])
    done_mod, _ = stats.split_times(large["modified"])
    improvement = stats.improvement_ci(done_std, done_mod, rng, config.bootstrap_resamples)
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
        "improvement_modified_vs_standard": {
            "paper": paper_improvement,
            "paper_printed": TABLE3["improvement_modified_vs_standard"],
            "runs10": ten_improvement,
            "runs1000": improvement,
            "paper_inside_ci95": stats.inside(paper_improvement, (improvement or {}).get("ci95")),
        },
    }


# ---------------------------------------------------------------- Conditions and proofs


def conditions(config: ReproConfig, tasks: dict, c2_evidence: dict | None = None) -> dict:
    """Theorem 1's conditions (bcast.theory.conditions.CONDITIONS) for every printed gain set.

    Role assignment (overlap reading) for Table 1 and Table 2's rows, consensus
    for the consensus gains.  C2 gets the modified controller's simulation
    evidence for that gain set (``c2_evidence[name]``, from
    ``bcast.evidence.c2_evidence_from_simulation``).  ``check_all`` runs once per
    task; the other sets of the same task reuse the verdicts of the conditions
    that need neither the gains nor the C2 evidence, and rerun the others (what
    check_all would do).
    """
    from bcast.theory.conditions import CONDITIONS, check_all
    from bcast.theory.gains import PAPER_GAIN_SETS

    per_gain_set = {"gains", "c2_evidence"}
    c2_evidence = c2_evidence or {}
    out, by_task = {}, {}
    for name, values in PAPER_GAIN_SETS.items():
        task = tasks[CONSENSUS_TASK if name == "consensus" else ROLE_TASK]
        gains = gains_of(values)
        evidence = c2_evidence.get(name)
        if task.name not in by_task:
            results = check_all(task, gains, bernoulli(), c2_evidence=evidence)
            by_task[task.name] = results
        else:
            shared = by_task[task.name]
            inputs = {"task": task, "box": None, "gains": gains, "perturbation": bernoulli(), "c2_evidence": evidence}
            results = {key: condition.run(inputs) if per_gain_set & set(condition.needs) else shared[key]
                       for key, condition in CONDITIONS.items()}
        out[name] = {
            "task": task.name,
            "gains": dict(values),
            **{key: result.verdict for key, result in results.items()},
            "detail": {key: explain(result) for key, result in results.items()},
            "method": {key: result.method for key, result in results.items()},
        }
    return out


def explain(result) -> str:
    """A check's detail; a bare 'fails: <names>' summary is replaced by the failing sub-checks' details."""
    failing = [f"{sub.name}: {sub.detail}" for sub in result.checks if sub.verdict == "fails"]
    if failing and result.detail.startswith("fails:"):
        return "; ".join(failing)
    return result.detail


def proofs(config: ReproConfig, tasks: dict) -> dict:
    """bcast.proofs_checks.run.check_proofs for the paper's two tasks."""
    from bcast.proofs_checks.run import check_proofs

    seed = config.seeds()["proofs"]
    cases = {
        "role-assignment (Table 1 gains, e=0.5)": (tasks[ROLE_TASK], TABLE1["gains"], TABLE1["e"]),
        "consensus (consensus gains, e=1)": (tasks[CONSENSUS_TASK], CONSENSUS["gains"], CONSENSUS["e"]),
    }
    out = {}
    for label, (task, values, e) in cases.items():
        claims = check_proofs(task, gains_of(values), e, bernoulli(), runs=config.proofs_runs,
                              iters=config.proofs_iters, seed=seed)
        out[label] = {name: _claim_json(claim) for name, claim in claims.items()}
    return out


def _claim_json(claim) -> dict:
    """The claim's ``Verdict.to_dict()`` without its bulky per-sample ``data``."""
    return {key: value for key, value in claim.to_dict().items() if key != "data"}
