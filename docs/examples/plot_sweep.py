"""
A gain sweep: C4 and convergence over a grid
============================================

Consensus with the paper's a0, av and c0, over the exponents ap and cp: 4 runs of 2000 steps per
cell, on common random numbers.
"""
import bcast

sweep = bcast.sweep("consensus", grid="ap=0.6:1.0:5,cp=0.1:0.4:4", fixed="a0=2.2,av=450,c0=0.26",
                    runs=4, iters=2000, threshold=5)

# %%
# C4's verdict per cell comes from the same kernel-checked C4 as ``bcast check``: it holds exactly
# when the margin 2(ap - cp) - 1 is positive (sum (a/c)^2 converges) and ap <= 1 (sum a diverges).
# The cells where it holds:
for row in sweep.rows():
    if row["c4"] == "holds":
        print(f"ap={float(row['ap'])}, cp={float(row['cp'])}: C4 {row['c4']} (margin {float(row['c4_margin']):g}), "
              f"median time {row['median_time']}")

# %%
# The heatmap gives the median first k with J <= 5; the hatched cells fail C4. Some of them
# converge fast in these runs: Theorem 1 does not cover them, which is not to say they diverge.
figure = sweep.plot()
