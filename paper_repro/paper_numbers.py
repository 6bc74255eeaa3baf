"""The paper's printed numbers, each with where it is printed.

Source: ``shared/paper/broadcast-control-norm-limited-update.txt`` (the text
extracted from the paper's PDF) and its reading notes ``docs/readings.md``.  These
are the values the reproduction puts beside ours; nothing here is fitted to
our simulation.  Gain sets are taken from :mod:`bcast.theory.gains`, which holds
the same printed numbers, so that the two cannot drift apart (a test checks).
"""
from __future__ import annotations

# Table 1 (reading: the garbled layout, docs/readings.md "Table 1"): N=6, n=2,
# lambda=1e30, x(0), targets, beta = +-1 w.p. 1/2, gains, and e=0.5 from the
# "Numerical simulation" section's first paragraph.
TABLE1 = {
    "source": "Table 1 and the first paragraph of 'Numerical simulation'",
    "N": 6,
    "n": 2,
    "lam": 1e30,
    "x0": [[90, 60], [80, 80], [60, 90], [40, 90], [20, 80], [10, 60]],
    "targets": [[50, 80], [40, 60], [60, 60], [30, 40], [50, 40], [70, 40]],
    "perturbation": "bernoulli (+-1, probability 1/2 each)",
    "gains": {"a0": 2.1, "av": 150, "ap": 1.55, "c0": 6, "cp": 0.86},
    "e": 0.5,
    "tolerance": "none: these are inputs of every experiment, used exactly as printed (under the readings)",
}

# Consensus task: the paragraph after eq. (21).
CONSENSUS = {
    "source": "paragraph after eq. (21) ('we set the parameters a0 = 2.2, ...')",
    "gains": {"a0": 2.2, "av": 450, "ap": 0.95, "c0": 0.26, "cp": 0.16},
    "e": 1.0,
    "threshold": 5.0,
    "tolerance": "none: inputs, used exactly as printed",
}

# Table 2: five gain rows; every row reads Converge / Diverge / Diverge.
TABLE2 = {
    "source": "Table 2",
    "rows": [
        {"gains": {"a0": 3, "av": 16.5, "ap": 0.7, "c0": 2, "cp": 0.6},
         "paper": {"modified": "converge", "standard": "diverge", "cdrm": "diverge"}},
        {"gains": {"a0": 4.1, "av": 32, "ap": 0.95, "c0": 5, "cp": 0.36},
         "paper": {"modified": "converge", "standard": "diverge", "cdrm": "diverge"}},
        {"gains": {"a0": 3.34, "av": 50, "ap": 1.2, "c0": 7, "cp": 0.46},
         "paper": {"modified": "converge", "standard": "diverge", "cdrm": "diverge"}},
        {"gains": {"a0": 1.1, "av": 12, "ap": 0.8, "c0": 1.4, "cp": 0.26},
         "paper": {"modified": "converge", "standard": "diverge", "cdrm": "diverge"}},
        {"gains": {"a0": 2.3, "av": 120, "ap": 1.8, "c0": 1.8, "cp": 0.26},
         "paper": {"modified": "converge", "standard": "diverge", "cdrm": "diverge"}},
    ],
    "tolerance": "categorical, no numeric tolerance: a cell agrees when our most frequent outcome over the "
    "configured runs (ReproConfig.table2_runs) is the printed word; the fractions are reported beside it",
}

# Table 3: convergence time (first k with J <= 5) on consensus over 10 runs.
TABLE3 = {
    "source": "Table 3 (10 runs per controller, 'we run the simulation for 10 times')",
    "runs": 10,
    "threshold": 5.0,
    "standard": {"min": 800, "max": 1902, "mean": 1390.7, "std": 357.5},
    "modified": {"min": 886, "max": 1058, "mean": 945.7, "std": 63.3},
    "cdrm": {"min": 790, "max": 1110, "mean": 934.6, "std": 98.0},
    # "the modified broadcast controller significantly improves the convergence
    # time approximately 32% compared to the standard" = 1 - 945.7 / 1390.7.
    "improvement_modified_vs_standard": 0.32,
    "tolerance": "statistical, no fixed numeric tolerance (the printed values are 10-run samples): a printed "
    "statistic agrees when it lies inside the central 95% of the same statistic over 10-run bootstrap samples "
    "of our runs (bcast.paper_repro.stats.small_sample_ranges); the mean and std are also set against our 95% CIs; "
    "'approximately 32%' is read as rounded to a whole percent (tests.tolerances.REPRO_PAPER_PERCENT_ROUNDING) "
    "and set against our bootstrap 95% CI of 1 - mean ratio",
}

# Figure 9's text: one run each, "converges at around k = ...".
FIG9 = {
    "source": "text on Figure 9",
    "convergence_time": {"modified": 1093, "standard": 1465, "cdrm": 858},
    "tolerance": "order only: 'converges at around k = ...' are single-run readings and one run's time varies "
    "by about one Table 3 std, so only the order of the three controllers is compared",
}

# Figure 7's text: modified converges, beginning at about k = 400; standard and
# CDRM "diverge toward the infinite value of J(x(k)) even at the beginning".
FIG7 = {
    "source": "text on Figure 7",
    "modified": "converge",
    "modified_begins_at": 400,
    "standard": "diverge",
    "cdrm": "diverge",
    # "about k = 400" is read off a plot; the report calls our onset "much later" only beyond this factor.
    "begins_at_tolerance_factor": 2,
    "tolerance": "categorical for the outcomes (most frequent over many runs); a factor "
    "begins_at_tolerance_factor on the visual 'about k = 400'",
}

# Figure 4: standard controller on role assignment diverges.
FIG4 = {"source": "Figure 4 and its paragraph", "standard": "diverge",
        "tolerance": "categorical: the plotted standard run diverges or not"}

# Figures 6 and 8: positions at these iterations.
SNAPSHOT_STEPS = (500, 1000, 1500, 2000)

CONTROLLERS = ("modified", "standard", "cdrm")
