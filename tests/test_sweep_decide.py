"""bcast sweep --decide: cells stop when their question is decided (issue 28's "the sweep stops early")."""
import numpy as np

import bcast
from bcast.sim import stats

GRID = "ap=0.6:1.0:3,cp=0.1:0.4:3"
FIXED = "a0=2.2,av=450,c0=0.26"
SETTINGS = dict(grid=GRID, fixed=FIXED, iters=1000, threshold=5)


def _fixed_decision(converged: int, runs: int, level: float) -> str:
    """What a fixed count decides with its own (fixed-n, exact) Clopper-Pearson interval: P >= level?"""
    lo, hi = stats.proportion_interval(converged, runs)
    return "holds" if lo >= level else "fails" if hi < level else "unknown"


def test_cells_stop_on_decision_with_at_most_half_the_runs_and_the_fixed_count_s_decisions(tmp_path):
    fixed = bcast.sweep("consensus", runs=200, **SETTINGS)
    deciding = bcast.sweep("consensus", runs=200, decide="converged>=0.9", cache=tmp_path, **SETTINGS)
    rows = deciding.rows()
    assert sum(row["runs"] for row in rows) <= 0.5 * 9 * 200
    decided_by_fixed = 0
    for row, fixed_row in zip(rows, fixed.rows()):
        expected = _fixed_decision(fixed_row["converged"], fixed_row["runs"], 0.9)
        if expected != "unknown":
            decided_by_fixed += 1
            assert row["decision"] == expected, row
        runs = row["runs"]  # the deciding cell's runs are the fixed sweep's first runs, bit for bit
        assert np.array_equal(deciding.arrays["convergence_time"][row["cell"], :runs],
                              fixed.arrays["convergence_time"][row["cell"], :runs])
    assert decided_by_fixed >= 6  # the grid has cells on both sides of 0.9 at K = 1000
    assert {row["decision"] for row in rows} >= {"holds", "fails"}
    again = bcast.sweep("consensus", runs=200, decide="converged>=0.9", cache=tmp_path, **SETTINGS)
    assert again.execution["computed"] == 0 and again.decisions == deciding.decisions  # resumed from the store


def test_another_scheduler_stops_at_the_same_runs():
    small = dict(grid="ap=0.6:1.0:2", fixed=FIXED, iters=600, threshold=50, runs=60, decide="converged>=0.5",
                 batch=30)
    local = bcast.sweep("consensus", **small)
    pooled = bcast.sweep("consensus", workers=2, **small)
    assert local.decisions == pooled.decisions
    assert np.array_equal(local.runs_used, pooled.runs_used)
