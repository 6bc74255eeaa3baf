"""
An anytime-valid comparison: modified against standard
======================================================

``bcast compare`` runs two controllers on the paper's consensus task, paired run by run on common
random numbers, in batches of 20, and after each batch reads the anytime-valid 95% interval of
mean(modified - standard) of the first step with J <= 5. It stops at the first batch whose interval
excludes 0: the interval is valid at every number of runs at once, so stopping when it is decided
keeps its level (the `anytime-valid tutorial <../tutorials/anytime-valid.html>`_ says how).
"""
import numpy as np
from matplotlib.figure import Figure

import bcast

result = bcast.compare("consensus", controllers="modified,standard", iters=4000, threshold=5, seed=3)
print(result.claim)
print(result)

# %%
# The interval after each batch of paired runs: wide at first, narrowing roughly as 1/sqrt(runs),
# until its lower end passes 0 and the comparison stops. The line is the running mean of
# modified - standard.
looks = result.looks
runs = np.array([look["runs"] for look in looks])
low, high = np.array([look["interval"] for look in looks]).T
mean = np.array([look["mean"] for look in looks])

figure = Figure(figsize=(7.5, 4.5), layout="constrained")
ax = figure.subplots()
ax.fill_between(runs, low, high, step=None, color="tab:blue", alpha=0.25,
                label="anytime-valid 95% interval of mean(modified - standard)")
ax.plot(runs, mean, "o-", color="tab:blue", ms=3, label="mean(modified - standard)")
ax.axhline(0, color="k", lw=0.8)
ax.axvline(result.runs, color="tab:red", ls="--", lw=1,
           label=f"stopped: 0 excluded after {result.runs} paired runs")
ax.set(xlabel="paired runs", ylabel="convergence time difference (steps)", ylim=(-400, 600),
       title="consensus, modified vs standard: " + result.claim.split(" (")[0])
ax.legend(loc="upper right", fontsize=8)
