"""
A gain sweep: C4 and convergence over a grid
============================================

Consensus with the paper's a0, av and c0, over the exponents ap and cp: 4 runs of 2000 steps per
cell. The heatmap gives the median first k with J <= 5; the hatched cells fail C4 (their
2(ap - cp) - 1 <= 0, so sum (a/c)^2 diverges), though some of them converge fast in these runs:
Theorem 1 does not cover them, which is not to say they diverge.
"""
import bcast

sweep = bcast.sweep("consensus", grid="ap=0.6:1.0:5,cp=0.1:0.4:4", fixed="a0=2.2,av=450,c0=0.26",
                    runs=4, iters=2000, threshold=5)
for row in sweep.rows()[:4]:
    print(f"ap={float(row['ap'])}, cp={float(row['cp'])}: C4 {row['c4']}, {row['converged']} of {row['runs']} converged")
figure = sweep.plot()
