"""Fact (ii), last part: sum_k ahat(k) = oo w.p.1, against C4's closed form for sum a.

ahat <= a (for a > 0), so sum a < oo refutes it for every realisation; otherwise the partial
sums along the trajectories are reported (a simulation cannot prove divergence).
"""
from __future__ import annotations

from bcast.proofs_checks.claims.common import (
    Claim, derived_sum_verification, sum_a_closed_form, sum_a_finite_for_ahat,
)
from bcast.theory.verdicts import Verdict

NAME = "ahat_sum_diverges"
WHERE = "proof of Theorem 1, facts (ii) and (iv) (concluded by eq. (20))"
STATEMENT = "sum_{k=0}^oo ahat(k) = oo w.p.1"


def check(evidence) -> Verdict:
    """Partial sums of ahat along the trajectories against sum a (C4)."""
    sums = evidence.ahat_sums
    pairs = evidence.modified.pairs
    sum_a = evidence.c4.sub("sum_a_diverges")
    closed = sum_a_closed_form(evidence.gains)
    data = {"partial_sums": sums}
    if closed:
        data["sum_k_a(k)_closed_form"] = closed[0]
        data["sum_j_a(2j)_closed_form"] = closed[1]
        if sums["runs"]:
            last = sums["runs"][0]["sum_a"][-1]
            data["tail_sum_j_a(2j)_after_horizon"] = closed[1] - last
    final = [r["sum_ahat"][-1] for r in sums["runs"]] if sums["runs"] else []
    ratios = [r["ratio"][-1] for r in sums["runs"]] if sums["runs"] else []
    derived = sum_a_finite_for_ahat(evidence.c4)
    if derived:
        bound = f"{closed[1]:.6g} per pair (sum_k: {closed[0]:.6g})" if closed else "a finite value"
        return Verdict(
            NAME, "fails", "proof: ahat <= a and C4's closed form",
            f"sum_j ahat(2j) <= sum_j a(2j) = {bound} < oo for every realisation ({sum_a.detail}); simulated "
            f"partial sums sum_j ahat(2j) after {pairs} pairs: {', '.join(f'{v:.4g}' for v in final)}",
            witness={"proof": "sum ahat <= sum a < oo", "sum_j_a(2j)": closed[1] if closed else None,
                     "sum_j_ahat(2j)_simulated": final, "verification": derived_sum_verification(*derived)},
            statement=STATEMENT, data=data)
    if sum_a is not None and sum_a.verdict == "fails":
        a_pos = evidence.c4.sub("a_positive")
        what = (f"sum a < oo by C4 ({sum_a.detail}), but ahat <= a needs a > 0 and C4's a_positive is "
                f"{getattr(a_pos, 'verdict', 'not reported')}")
    elif sum_a is not None and sum_a.verdict == "holds":
        what = f"sum a = oo by C4 ({sum_a.detail})"
    else:
        what = "C4's sum a = oo is undecided"
    return Verdict(
        NAME, "unknown", "partial sums along simulated trajectories",
        f"{what}; a simulation cannot prove divergence. After {pairs} pairs sum_j ahat(2j) = "
        f"{', '.join(f'{v:.4g}' for v in final)} per run, ratio to sum_j a(2j) = "
        f"{', '.join('n/a' if v is None else f'{v:.3g}' for v in ratios)}",
        statement=STATEMENT, data=data)


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
