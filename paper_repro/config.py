"""The reproduction's fixed settings: run counts, horizons, thresholds, seeds.

Nothing here is tuned to the paper's outcomes.  The horizons and thresholds
are the paper's where it prints them (K = 2000 for Figs 4-9 and Table 2,
J <= 5 for Table 3); where it does not, the choice and its reason are stated
in ``CHOICES`` and copied into the report.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

from bcast.paper_repro.paper_numbers import SNAPSHOT_STEPS, TABLE3


@dataclass(frozen=True)
class CostRule:
    """When a cost curve J(x(k)), k = 0..K, "converges" (Table 2's "Evolution of cost function").

    Fixed before any curve was graded with it, and not tuned to the paper
    (the reasons are in ``CHOICES["cost_rule"]``).  Per run, at horizon K:

    - **diverge**: the engine marked the run diverged at a step <= K;
    - **converge**: not diverged, and with M(k) the median of J over the
      ``tail * K`` steps ending at k (a running median one tenth of the horizon
      wide), evaluated at ``points`` equally spaced k through the last tenth
      [K - tail K, K]: every M(k) lies within a factor ``factor`` of the final
      M(K) (settled: it neither falls nor rises by more than the factor), and
      M(K) <= J(x(0)) (it came down);
    - **no-convergence**: anything else (bounded but not settled).
    """

    tail: float = 0.1
    factor: float = 2.0
    points: int = 21


@dataclass(frozen=True)
class ReproConfig:
    """Sizes of every experiment; ``full()`` and ``quick()`` are the two presets."""

    seed: int = 0
    quick: bool = False
    # Figures 4-9 and Table 2 run to the paper's last plotted step.
    iters_role: int = 2000
    iters_consensus_figures: int = 2000
    # Table 3: the paper's runs stop at J <= 5; K bounds a run that never gets there.
    iters_table3: int = 4000
    table2_runs: int = 200
    table3_runs: int = 1000
    # Reading sensitivity (as-printed overlap term, CDRM's c_bar): fewer runs per cell than Table 2.
    sensitivity_runs: int = 100
    # The parameter alternatives (Euclidean limit, e/2, 2e, K = 4000) change only the modified
    # controller's cells (K also the others', which diverge within a few steps): each modified
    # cell costs full runs, so fewer per cell: 20 (a fraction's standard error <= 0.11), enough
    # to see whether a cell's most frequent outcome changes; 24 cells, 1.2M run-steps in all.
    variant_runs: int = 20
    # Table 3 under alternative readings, parameters and CDRM's c_bar (paper_repro.table3_readings):
    # the compiled engine makes 1000 consensus runs cheap (tens of ms), so each alternative runs
    # as many as Table 3 and pairs with every one of its runs.
    table3_variant_runs: int = 1000
    # The guesses (paper_repro.guesses: no compiled kernel, a numpy loop of about 0.25 s per 200
    # runs): fewer runs, paired with Table 3's first ones; a 10-run mean's range needs no more.
    table3_guess_runs: int = 200
    # CDRM's c_bar for Table 3: a 1-2-5 series over two decades around c0 = 0.26, fixed before any
    # of them was run (the paper leaves c_bar open).
    cdrm_c_bars: tuple = (0.1, 0.2, 0.5, 1.0, 2.0)
    # The K = 4000 alternative: twice the paper's plotted horizon.
    long_horizon: int = 4000
    table3_small_runs: int = TABLE3["runs"]
    threshold: float = TABLE3["threshold"]
    # Role-assignment success radius: half the closest target spacing (20) so
    # "exactly one robot within r of each target" is unambiguous.
    radius: float = 5.0
    bootstrap_resamples: int = 4000
    proofs_runs: int = 20
    proofs_iters: int = 2000
    snapshot_steps: tuple = field(default=SNAPSHOT_STEPS)
    # Table 2's criterion (the paper's): the cost curve (CostRule); its sensitivity
    # to the factor (on Table 2's runs) and to the horizon (Table 2's runs graded
    # at an earlier K, and the K = 4000 alternative's runs at K = 4000).  1.5 and 4
    # and K = 1000 were fixed with the rule; 1.1, 1.25 and K = 500 were added after
    # every run passed at 1.5-4, to show where the rule starts to bite.
    cost_rule: CostRule = field(default_factory=CostRule)
    cost_rule_factors: tuple = (1.1, 1.25, 1.5, 2.0, 4.0)
    cost_rule_horizons: tuple = (500, 1000, 2000)

    @classmethod
    def make(cls, *, quick: bool = False, seed: int = 0) -> "ReproConfig":
        """The full preset (the report's sizes) or the quick one (seconds, for tests)."""
        if not quick:
            return cls(seed=seed)
        return cls(seed=seed, quick=True, table2_runs=4, table3_runs=40, sensitivity_runs=4, variant_runs=4,
                   table3_variant_runs=20, table3_guess_runs=20, bootstrap_resamples=400, proofs_runs=4,
                   proofs_iters=400)

    def seeds(self) -> dict:
        """One recorded seed per experiment; every controller in an experiment
        uses the same seed (common random numbers: same beta draws)."""
        # New names go at the end, so the existing seeds keep their offsets.
        names = ("role_figures", "consensus_figures", "table2", "table3", "proofs", "bootstrap",
                 "reading_sensitivity")
        return {name: self.seed + offset for offset, name in enumerate(names)}

    def to_json(self) -> dict:
        out = asdict(self)
        out["snapshot_steps"] = list(self.snapshot_steps)
        out["cost_rule_factors"] = list(self.cost_rule_factors)
        out["cost_rule_horizons"] = list(self.cost_rule_horizons)
        out["cdrm_c_bars"] = list(self.cdrm_c_bars)
        return out


CHOICES = {
    "cost_rule": "Table 2 grades the 'Evolution of cost function', so a cell is graded by the cost curve "
    "(CostRule, fixed before it was run on any curve): a run converges when it does not diverge and, over the "
    "last tenth of the horizon, the running median of J (a window one tenth of the horizon wide) stays within a "
    "factor 2 of its final value, which is at most J(x(0)). The median absorbs the alternation of unperturbed "
    "(even k) and perturbed (odd k) states and the SPSA noise; one tenth of the horizon needs no step count to be "
    "chosen; a factor 2 (0.3 decades) reads as a flat line on the paper's log-scale cost plots, which span many "
    "decades; exact monotonicity means nothing for a random curve, so 'non-increasing' is read as 'does not rise "
    "by more than the factor'. The report gives other factors and horizons beside it: 1.5, 4 and K = 1000 were "
    "fixed with the rule; 1.1, 1.25 and K = 500 were added after those gave (nearly) every run converged, to show "
    "where the rule starts to bite",
    "radius": "role-assignment success = every target has exactly one robot within radius r at the "
    "final step; r = 5 is a quarter of the closest spacing between targets (20), so one robot can never "
    "count for two targets, and a local minimiser of J found from the targets lies within 3 of them "
    "(the overlap term pushes robots apart), so r = 5 accepts it (the engine's default r = 2 would not); "
    "the report also gives r = 2 and r = 8",
    "iters_table3": "runs that have not reached J <= 5 by K = 4000 (twice the paper's plotted horizon) "
    "are counted as not converged and reported; statistics are over the converged runs",
    "std": "sample standard deviation (ddof = 1); the paper does not say which",
}
