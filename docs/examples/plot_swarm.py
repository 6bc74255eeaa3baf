"""
A 100-robot swarm written with sums
===================================

Attraction to targets on a circle plus pairwise repulsion,
J(x) = sum_i ||x_i - p_i||^2 + sum_{i<j} exp(-||x_i - x_j||^2), for 100 robots in the plane:
5,050 terms written out, two templates written with sums. bcast keeps the sums from the text to
the engine (a loop over each template's index set); it never builds the 5,050-term expression.
The `swarm tutorial <../tutorials/swarm.html>`_ checks the same task and says what it costs.
"""
import numpy as np

import bcast

N = 100
angle = 2 * np.pi * np.arange(N) / N
radius = 6 / (2 * np.sin(np.pi / N))  # neighbours 6 apart on the circle
targets = radius * np.column_stack([np.cos(angle), np.sin(angle)])
start = 0.9 * targets  # a circle a tenth smaller: each robot 9.55 from its target

task = bcast.task("sum(i, norm2(x_i - p_i)) + sum(i<j, exp(-norm2(x_i - x_j)))", targets=targets, x0=start)
print(task.structure, "-", task.structure.assignments, "values summed per evaluation of J")

# %%
# The modified controller (eqs. (7)-(8)) with bcast's default gains for an expression, which meet
# C4 but are not tuned for this task: 4 runs of 1,000 steps, run 0's positions recorded.
result = bcast.simulate(task, runs=4, iters=1000, record_positions="all", seed=0)
print(result)

# %%
# Run 0's paths: every robot moves out from its start towards its target (the gold stars), and
# the robots are still short of them at step 1,000. The repulsion between neighbours 6 apart is
# exp(-36), so each robot's own target term does nearly all of the pulling.
paths = result.plot("paths")

# %%
# The same paths near robot 1 (target (95.5, 0)): each robot starts 9.55 inside its target, and its
# path wanders with the random perturbations, the steps limited at e = 0.5 per coordinate.
zoom = result.plot("paths")
zoom.axes[0].set(adjustable="box", xlim=(78, 102), ylim=(-12, 12), title="robot paths near robot 1, run 0")

# %%
# J(x(k)) of the four runs, on a log scale: from 9,122 to about a thousand in 1,000 steps. In 200
# dimensions each SPSA estimate of the gradient is noisy, and the deterministic step is limited
# at e = 0.5 per element.
cost = result.plot("cost")
