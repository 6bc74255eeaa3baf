"""
Paths of the modified controller
================================

Two robots, each drawn to a target at an offset from the other, J written with bcast's symbols
(a sympy expression), checked, then simulated with the modified controller (eqs. (7)-(8)).
"""
import bcast

x = bcast.symbols(2, 2)
J = ((x[0] - [3, -1]) ** 2).sum() + ((x[1] - x[0] - [2, 0]) ** 2).sum()
report = bcast.check(J)
print(report)

# %%
# C3 holds, so its x* can be drawn: the paths of run 0 approach it (1500 steps).
result = bcast.simulate(J, x0=[[0, 0], [0.05, 0]], runs=2, iters=1500, record_positions="all")
paths = result.plot("paths", x_star=report)

# %%
# J(x(k)) of both runs: the even (perturbed) and odd (deterministic) steps alternate.
cost = result.plot("cost")
