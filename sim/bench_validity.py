"""``bcast bench`` (m) and (n): what anytime validity costs and what it buys, in runs (not seconds).

(m) **power**: ``bcast compare`` of modified against standard on consensus with the paper's gains and
    e (Table 3's K = 4,000 and J <= 5), one comparison per seed 0 .. seeds-1: the median paired runs
    it needs to decide, and how many seeds decide "first-larger" within 300 paired runs.
(n) **the price of validity**: ``bcast simulate --halfwidth H`` (modified, same settings, seed 0)
    against the runs a fixed-n Student t interval of the same half-width needs, ``t(0.975, n-1) s /
    sqrt(n) <= H`` with s the sample std of the runs the sequential procedure used (valid only when
    nobody looks before n).  The ratio is the runs the anytime-valid interval needs per run of the
    fixed-n one.
"""
from __future__ import annotations

import math
import statistics

import numpy as np

#: (m)'s and (n)'s sizes, full and quick.
SIZES = {False: {"power_seeds": 20, "halfwidths": (10.0, 5.0)}, True: {"power_seeds": 4, "halfwidths": (30.0,)}}
WITHIN = 300
TABLE3 = {"iters": 4000, "threshold": 5.0}


def power(seeds: int, backend: str) -> dict:
    """(m): the paired runs each seed's comparison needed, their median, and how many decided within 300."""
    from bcast.sim.compare import run_comparison
    from bcast.sim.sequential import DEFAULTS
    from bcast.theory.gains import CONSENSUS_E, CONSENSUS_GAINS, paper_gains
    from bcast.theory.tasks import make_task

    task = make_task("consensus")
    configs = [{"controller": "modified", "e": CONSENSUS_E}, {"controller": "standard"}]
    common = {"gains": paper_gains(**CONSENSUS_GAINS), "backend": backend}
    outcomes = [run_comparison(task, configs, ("modified", "standard"), metric="convergence-time", seed=seed,
                               common=common, max_runs=2 * WITHIN, **TABLE3) for seed in range(seeds)]
    runs = [result.runs for result in outcomes]
    within = sum(result.verdict == "first-larger" and result.runs <= WITHIN for result in outcomes)
    return {"seeds": seeds, "runs": runs, "median_runs": statistics.median(runs), "decided_within_300": within,
            "verdicts": [result.verdict for result in outcomes], "batch": DEFAULTS["batch"], "within": WITHIN}


def fixed_n_runs(std: float, halfwidth: float) -> int:
    """The least n with t(0.975, n - 1) std / sqrt(n) <= halfwidth (the fixed-n t interval's run count)."""
    from scipy.special import stdtrit

    n = 2
    while stdtrit(n - 1, 0.975) * std / math.sqrt(n) > halfwidth:
        n += 1
    return n


def price_of_validity(halfwidths, backend: str, max_runs: int = 20_000) -> list[dict]:
    """(n): per half-width, the runs --halfwidth needed and the fixed-n t interval's runs, and their ratio."""
    from bcast.sim.engine import simulate
    from bcast.sim.sequential import capped_times, run_until_halfwidth
    from bcast.theory.gains import CONSENSUS_E, CONSENSUS_GAINS, paper_gains
    from bcast.theory.tasks import make_task

    task, gains = make_task("consensus"), paper_gains(**CONSENSUS_GAINS)
    out = []
    for halfwidth in halfwidths:
        parts, info = run_until_halfwidth(
            lambda first_run, runs: simulate(task, gains=gains, e=CONSENSUS_E, first_run=first_run, runs=runs, seed=0,
                                             record_cost=False, record_ahat=False, backend=backend, **TABLE3),
            halfwidth=halfwidth, max_runs=max_runs, iters=TABLE3["iters"])
        times = np.concatenate([capped_times(part.convergence_time, TABLE3["iters"]) for part in parts])
        fixed = fixed_n_runs(float(times.std(ddof=1)), halfwidth)
        out.append({"halfwidth": halfwidth, "anytime_runs": int(times.size), "met": info["halfwidth_met"],
                    "std": float(times.std(ddof=1)), "fixed_n_runs": fixed, "ratio": times.size / fixed})
    return out


def rows(results: dict) -> list[tuple]:
    """(m) and (n) as rows of bench's table (no targets: they are measured, not judged)."""
    validity = results.get("validity")
    if not validity:
        return []
    p = validity["power"]
    out = [("(m) power, modified vs standard", f"median {p['median_runs']:g} paired runs to decide over {p['seeds']} "
            f"seeds ({p['decided_within_300']} of {p['seeds']} decided first-larger within {p['within']}; "
            f"consensus, the paper's gains, K = 4000, J <= 5, batches of {p['batch']})", "", "")]
    for row in validity["price"]:
        met = "" if row["met"] else ", not met"
        out.append((f"(n) price of validity, H = {row['halfwidth']:g}", f"{row['ratio']:.1f}x the runs of a fixed-n t "
                    f"interval ({row['anytime_runs']} anytime-valid{met} vs {row['fixed_n_runs']} fixed-n, std "
                    f"{row['std']:.0f} steps on [0, 4000])", "", ""))
    return out


__all__ = ["SIZES", "fixed_n_runs", "power", "price_of_validity", "rows"]
