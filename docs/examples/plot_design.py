"""
Gains designed with a C4 proof
==============================

``bcast.design`` searches power-law gains that meet C4 by construction (0 < cp, 1/2 + cp < ap <=
1), by successive halving on common random numbers, and compares the winner on fresh runs with the
task's own gains and Spall's 0.602/0.101. A small search on consensus: 18 candidates, 120 runs.
"""
import bcast

design = bcast.design("consensus", threshold=5, ap=[0.8, 0.9, 1], cp=[0.16, 0.25], a_scales=[1, 4, 16],
                      c_scales=[1], run_budget=120, iters=2000)

# %%
# The recommended gains, with C4's verdict (the kernel's) and margin:
best = design.to_dict()["best"]
print(best["gains_text"], "C4", best["c4"]["verdict"], "margin", round(best["c4_margin"], 3))

# %%
# The search (rung 0 and the successive halving) and the final evaluation beside the task's own
# gains and Spall's, on the same fresh runs:
figure = design.plot()
