"""Table 3 under alternative readings, parameters and guesses, ranked by how close each comes to the print.

Each entry of :data:`TABLE3_ALTERNATIVES` replaces one column of Table 3 (one
controller on consensus) and keeps everything else ours.  Its runs use Table 3's
seed, so run r draws the same beta(k) as run r of ours: every alternative is
compared with ours run by run (:mod:`bcast.sim.paired`).  The kinds, as the
report labels them:

- ``reading``: another reading of the printed text (the Euclidean-norm limit of
  the title, docs/readings.md);
- ``parameter``: a printed number changed (e halved, doubled);
- ``interpretation``: CDRM's constant c_bar, which the paper leaves open, over
  a 1-2-5 range fixed beforehand (:attr:`ReproConfig.cdrm_c_bars`);
- ``guess``: contradicts the printed equations (:mod:`bcast.paper_repro.guesses`:
  the perturbation not undone), asked only whether a slip in the paper's code
  would give its numbers.

Closeness to the printed Table 3 (:func:`closeness`), a rule fixed before any
alternative was run: the full table with the alternative's column in place of
ours is set against the 12 printed statistics (min, max, mean, std of three
columns).  ``inside``: how many of them lie in the central 95% of the same
statistic over 10-run bootstrap samples (the paper's run count; the tolerance of
:data:`bcast.paper_repro.paper_numbers.TABLE3`).  ``z``: per column, how many
standard errors of a 10-run mean (std / sqrt(10)) the printed mean lies from
the column's mean; ``rss_z`` their root sum of squares.  Ranked by ``inside``
(more first), then ``rss_z`` (smaller first).  The improvement "32%" is given
beside it, over paired 10-run samples, and is not part of the rank.
"""
from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numpy as np

from bcast.paper_repro import guesses, stats
from bcast.paper_repro.config import ReproConfig
from bcast.paper_repro.paper_numbers import CONSENSUS, CONTROLLERS, TABLE3
from bcast.registry import Registry
from bcast.sim.paired import paired_comparison

#: The printed statistics the closeness rule reads, per column.
STATS = ("min", "max", "mean", "std")
#: 1 - 945.7 / 1390.7: the paper's improvement of modified over standard.
PAPER_IMPROVEMENT = 1.0 - TABLE3["modified"]["mean"] / TABLE3["standard"]["mean"]


class Table3Alternative(NamedTuple):
    """One labelled alternative for one column of Table 3 (never a replacement of ours).

    ``controller``: the column it replaces; ``options``: the controller keywords it sets;
    ``guess``: run through :func:`bcast.paper_repro.guesses.simulate` without the undo;
    ``runs(config)``: runs (paired with ours' first runs).
    """

    name: str
    kind: str
    label: str
    note: str
    controller: str
    options: dict
    runs: Callable
    guess: bool = False


def _engine_runs(config):
    return config.table3_variant_runs


def _c_bar(value: float) -> Table3Alternative:
    return Table3Alternative(
        name=f"cdrm-c_bar={value:g}", kind="interpretation", label=f"CDRM's c_bar = {value:g}",
        note=f"CDRM is not defined in the paper; its constant c_bar (ours: c0 = {CONSENSUS['gains']['c0']:g}) over a "
        "1-2-5 range fixed beforehand", controller="cdrm", options={"c_bar": value}, runs=_engine_runs)


def alternatives(config: ReproConfig) -> Registry:
    """The Table 3 alternatives of ``config`` (the c_bar range is a config field), in report order."""
    c0 = float(CONSENSUS["gains"]["c0"])
    e = float(CONSENSUS["e"])
    return Registry("Table 3 alternative", [
        Table3Alternative(
            name="limit=euclidean", kind="reading", label="Euclidean-norm limit (the title's 'norm-limited')",
            note="each robot's d_i projected onto the ball ||d_i||_2 <= e in place of eqs. (7)-(8)'s elementwise "
            "gamma", controller="modified", options={"limit": "euclidean"}, runs=_engine_runs),
        Table3Alternative(name="e/2", kind="parameter", label="e halved", note=f"e = {e / 2:g} in place of {e:g}",
                          controller="modified", options={"e": e / 2}, runs=_engine_runs),
        Table3Alternative(name="2e", kind="parameter", label="e doubled", note=f"e = {2 * e:g} in place of {e:g}",
                          controller="modified", options={"e": 2 * e}, runs=_engine_runs),
        *[_c_bar(v) for v in config.cdrm_c_bars if v != c0],
        Table3Alternative(
            name="standard-no-undo", kind="guess", label="Standard without undoing its perturbation",
            note="eq. (4)'s odd step without -xi_i2: u = -a (Delta J / c) xi_i1^{-1}, so x(2k+2) = x(2k) + c beta - d; "
            + guesses.GUESS_NOTE, controller="standard", options={}, runs=lambda c: c.table3_guess_runs, guess=True),
        Table3Alternative(
            name="modified-no-undo", kind="guess", label="Modified without undoing its perturbation",
            note="eq. (7)'s odd step without -xi_i2: u = -gamma(d), the same slip in the modified controller; "
            + guesses.GUESS_NOTE, controller="modified", options={}, runs=lambda c: c.table3_guess_runs, guess=True),
    ])


# ---------------------------------------------------------------- one column


def column_summary(times, rng: np.random.Generator, config: ReproConfig, controller: str,
                   saturation=None, std_interval: bool = True) -> dict:
    """A Table 3 column over many runs: statistics, 95% intervals, 10-run ranges, the printed values inside.

    ``times``: convergence times (NEVER = -1).  Draws from ``rng`` in a fixed order (std CI, then the
    10-run ranges), so a column's numbers depend only on its times and its generator.
    ``std_interval=False`` leaves the std's bootstrap CI out (None; the alternatives', which the
    closeness rule does not read).
    """
    done, _ = stats.split_times(times)
    summary = stats.summarize(times)
    summary["ci95"] = stats.mean_ci(done)
    summary["median_saturation_fraction"] = saturation
    # Runs that reach J <= 5 only after the paper's plotted horizon (censored there).
    summary["reached_after"] = {str(config.iters_role): int(np.sum(done > config.iters_role))}
    summary["std_ci95"] = stats.std_ci(done, rng, config.bootstrap_resamples) if std_interval else None
    summary["ten_run_ranges95"] = stats.small_sample_ranges(done, rng, config.bootstrap_resamples,
                                                            config.table3_small_runs)
    paper = TABLE3[controller]
    ranges = summary["ten_run_ranges95"] or {}
    summary["paper_inside"] = {
        "mean_ci95": stats.inside(paper["mean"], summary["ci95"]),
        "std_ci95": stats.inside(paper["std"], summary["std_ci95"]),
        **{f"ten_run_{key}": stats.inside(paper[key], ranges.get(key)) for key in STATS},
    }
    return summary


def ten_run_improvement(standard, modified, rng: np.random.Generator, resamples: int, size: int) -> dict | None:
    """1 - mean(modified) / mean(standard) over paired ``size``-run samples (pairs where both converged):
    the median and central 95% range, beside the same against the printed modified mean (945.7)."""
    a, b = np.asarray(standard), np.asarray(modified)
    both = (a >= 0) & (b >= 0)
    a, b = a[both].astype(float), b[both].astype(float)
    if a.size < 2:
        return None
    index = rng.integers(0, a.size, size=(resamples, size))
    std_means = a[index].mean(axis=1)
    out = {}
    for key, values in (("paired", 1.0 - b[index].mean(axis=1) / std_means),
                        ("against_printed_modified", 1.0 - TABLE3["modified"]["mean"] / std_means)):
        interval = stats.percentile_interval(values)
        out[key] = {"median": float(np.median(values)), "range95": interval,
                    "paper_inside": stats.inside(PAPER_IMPROVEMENT, interval)}
    out["pairs"] = int(a.size)
    return out


def closeness(columns: dict) -> dict:
    """How close a full Table 3 (``{controller: column_summary}``) comes to the printed one (module docstring)."""
    inside = {c: {key: columns[c]["paper_inside"][f"ten_run_{key}"] for key in STATS} for c in CONTROLLERS}
    z = {}
    for c in CONTROLLERS:
        s = columns[c]
        z[c] = (None if s["mean"] is None or not s["std"]
                else (TABLE3[c]["mean"] - s["mean"]) / (s["std"] / math.sqrt(TABLE3["runs"])))
    known = [v for v in z.values() if v is not None]
    return {"inside": inside, "inside_count": sum(bool(v) for col in inside.values() for v in col.values()),
            "of": len(CONTROLLERS) * len(STATS), "z": z,
            "rss_z": math.sqrt(sum(v * v for v in known)) if len(known) == len(z) else None}


def _times(result) -> np.ndarray:
    t = np.asarray(result.convergence_time).astype(int)
    return np.where(t >= 0, t, stats.NOT_CONVERGED)


def _run(alt: Table3Alternative, config: ReproConfig, tasks: dict) -> tuple[np.ndarray, float | None, dict]:
    """(times, median saturation fraction or None, what ran) of one alternative, on Table 3's seed."""
    from bcast.paper_repro import experiments

    task, seed, runs = tasks[experiments.CONSENSUS_TASK], config.seeds()["table3"], alt.runs(config)
    if alt.guess:
        from bcast.sim.controllers import CONTROLLERS as SPECS

        own = {kw.name for kw in SPECS[alt.controller].keywords}
        options = {**({"e": float(CONSENSUS["e"])} if "e" in own else {}), **alt.options}
        out = guesses.simulate(task, controller=alt.controller, gains=experiments.gains_of(CONSENSUS["gains"]),
                               perturbation=experiments.bernoulli(), runs=runs, iters=config.iters_table3, seed=seed,
                               threshold=config.threshold, **options)
        t = out["convergence_time"]
        ran = {"engine": "bcast.paper_repro.guesses (numpy; no compiled kernel: not a registered controller)",
               **{k: out["config"].get(k) for k in ("e", "limit", "c_bar")}}
        return np.where(t >= 0, t, stats.NOT_CONVERGED), None, ran
    result = experiments.simulate(task, alt.controller, CONSENSUS["gains"], alt.options.get("e", CONSENSUS["e"]),
                                  runs=runs, iters=config.iters_table3, seed=seed, threshold=config.threshold,
                                  c_bar=alt.options.get("c_bar"), limit=alt.options.get("limit"))
    ran = {"engine": f"bcast.sim.engine ({result.config.get('backend')})",
           **{k: result.config.get(k) for k in ("e", "limit", "c_bar")}}
    return _times(result), experiments._median_or_none(result.saturation_fraction), ran


def _rng(config: ReproConfig, index: int) -> np.random.Generator:
    """The bootstrap generator of entry ``index`` (0 = ours), independent of Table 3's own."""
    return np.random.default_rng(np.random.SeedSequence(config.seeds()["bootstrap"], spawn_key=(1, index)))


def readings(config: ReproConfig, tasks: dict, ours_times: dict, ours_columns: dict) -> dict:
    """Every Table 3 alternative, compared with ours run by run, and all of them ranked (module docstring).

    ``ours_times`` / ``ours_columns``: Table 3's large set per controller (times, and
    :func:`column_summary` of each).
    """
    config_alternatives = alternatives(config)
    ours_rng = _rng(config, 0)
    ours = {"name": "ours", "kind": "ours", "label": "ours (eqs. (4), (7)-(8) under docs/readings.md)",
            "controller": None, "runs": int(ours_times["standard"].size),
            "closeness": closeness(ours_columns),
            "improvement_ten_run": ten_run_improvement(ours_times["standard"], ours_times["modified"], ours_rng,
                                                       config.bootstrap_resamples, config.table3_small_runs)}
    entries = []
    for index, alt in enumerate(config_alternatives.values(), start=1):
        times, saturation, ran = _run(alt, config, tasks)
        rng = _rng(config, index)
        column = column_summary(times, rng, config, alt.controller, saturation, std_interval=False)
        R = times.size
        columns = {**ours_columns, alt.controller: column}
        std = times if alt.controller == "standard" else ours_times["standard"][:R]
        mod = times if alt.controller == "modified" else ours_times["modified"][:R]
        entry = {
            "name": alt.name, "kind": alt.kind, "label": alt.label, "note": alt.note, "controller": alt.controller,
            "runs": int(R), "iters": config.iters_table3, "seed": config.seeds()["table3"], "ran": ran,
            "column": column,
            # The reading's own effect, run r against our run r of the same column.
            "paired_with_ours": paired_comparison(ours_times[alt.controller][:R], times,
                                                  labels=("ours", alt.name)),
            # The paper's comparisons with this column in place: modified vs standard (the 32%), vs CDRM.
            "modified_vs_standard": (paired_comparison(std, mod, labels=("standard", "modified"))
                                     if alt.controller != "cdrm" else None),
            "modified_vs_cdrm": (paired_comparison(times, ours_times["modified"][:R], labels=("cdrm", "modified"))
                                 if alt.controller == "cdrm" else None),
            "closeness": closeness(columns),
            "improvement_ten_run": (ten_run_improvement(std, mod, rng, config.bootstrap_resamples,
                                                        config.table3_small_runs)
                                    if alt.controller != "cdrm" else ours["improvement_ten_run"]),
        }
        entries.append(entry)
    return {"alternatives": entries, "ours": ours, "ranking": ranking([ours, *entries]),
            "rule": "inside = printed statistics (of 12) inside the central 95% of 10-run bootstrap samples, more "
                    "first; then rss_z = root sum of squares over the columns of (printed mean - mean) / (std / "
                    "sqrt(10)), smaller first"}


def ranking(entries: list) -> list:
    """[{"name", "kind", "label", "inside_count", "rss_z"}] from the closest to the printed Table 3 down."""
    def key(entry):
        close = entry["closeness"]
        return (-close["inside_count"], math.inf if close["rss_z"] is None else close["rss_z"])

    return [{"rank": rank, "name": e["name"], "kind": e["kind"], "label": e["label"], "controller": e["controller"],
             "inside_count": e["closeness"]["inside_count"], "rss_z": e["closeness"]["rss_z"]}
            for rank, e in enumerate(sorted(entries, key=key), start=1)]


__all__ = ["PAPER_IMPROVEMENT", "STATS", "Table3Alternative", "alternatives", "closeness", "column_summary",
           "ranking", "readings", "ten_run_improvement"]
