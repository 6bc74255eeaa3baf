"""(3A): the mean of the update vector d is grad J + O(c), estimated at fixed states.

Exact for Bernoulli beta when the 2^(nN) sign patterns can be enumerated, Monte Carlo
otherwise; for perturbations with a density positive at 0 the mean does not exist.
"""
from __future__ import annotations

import math

import numpy as np

from bcast.jsonio import to_jsonable
from bcast.proofs_checks.claims.common import Claim
from bcast.theory.verdicts import Verdict

NAME = "eq3A"
WHERE = "Appendix I, eq. (3A)"
STATEMENT = "E(d(2k, xi_i(2k), y(2k)) | x_i(2k)) = grad J(x(2k)) + O(c(2k)) (c(2k) -> 0) (eq. (3A))"

#: Shrinking c at which the mean of d is estimated.
EQ3A_C_VALUES = (1.0, 0.3, 0.1, 0.03)
#: Bernoulli beta is enumerated exactly when 2^(nN) is at most this.
EXACT_ENUMERATION_MAX = 4096
#: Monte Carlo draws per (state, c), capped so that draws * N * n <= MC_ELEMENTS.
MC_DRAWS = 20000
MC_ELEMENTS = 2_000_000
#: A bias "does not shrink" when bias(c_min) >= this fraction of bias(c_max).
NOT_SHRINKING = 0.5


def _all_signs(m):
    codes = np.arange(2**m)[:, None] >> np.arange(m)[None, :] & 1
    return np.where(codes == 1, 1.0, -1.0)


def check(evidence, c_values=EQ3A_C_VALUES) -> Verdict:
    """(3A): E[(Delta J / c) beta^{-1} | x] = grad J(x) + O(c), estimated at ``evidence.states``."""
    import scipy.special

    task, perturbation = evidence.task, evidence.perturbation
    N, n = task.N, task.n
    m = N * n
    states = [np.asarray(s, dtype=float) for s in evidence.states if np.isfinite(s).all()]
    exact = perturbation.name == "bernoulli" and 2**m <= EXACT_ENUMERATION_MAX
    rng = None if exact else evidence.rng
    draws = 2**m if exact else max(100, min(MC_DRAWS, MC_ELEMENTS // m))
    comparisons = m * len(c_values) * max(1, len(states))
    z = float(scipy.special.ndtri(1 - 0.025 / comparisons))  # Bonferroni, 95% familywise
    rows = []
    verdict_fail = None
    for s_index, x in enumerate(states):
        with np.errstate(all="ignore"):
            grad = np.asarray(task.gradient(x[None]), dtype=float)[0]
            scale = max(float(np.abs(grad).max()), np.finfo(float).tiny)
            J0 = float(task.cost(x[None])[0])
        biases = []
        for c in c_values:
            beta = (_all_signs(m).reshape(-1, N, n) if exact else perturbation.sample(rng, (draws, N, n)))
            with np.errstate(all="ignore"):
                dJ = task.cost(x[None] + c * beta) - J0
                d = (dJ / c)[:, None, None] * (1.0 / beta)
                mean = d.mean(axis=0)
                half = 0.0 if exact else z * d.std(axis=0, ddof=1) / math.sqrt(draws)
                err = np.abs(mean - grad)
                excluded = bool((err > half * (1 + 1e-12) + 1e-12 * scale).any()) if not exact else bool(
                    (err > 1e-9 * scale).any())
            bias = float(err.max())
            biases.append(bias)
            rows.append({"state": s_index, "c": c, "max_abs_bias": bias, "relative_bias": bias / scale,
                         "ci_half_width_max": float(np.max(half)) if not exact else 0.0,
                         "ci_excludes_gradient": excluded})
        if not exact and rows[-1]["ci_excludes_gradient"] and biases[-1] >= NOT_SHRINKING * biases[0] and biases[0] > 0:
            verdict_fail = {"state": to_jsonable(x), "grad_J": to_jsonable(grad), "c": c_values[-1],
                            "mean_d": to_jsonable(mean), "bias_by_c": dict(zip(map(str, c_values), biases))}
    method = ("exact enumeration of all 2^(nN) Bernoulli sign patterns" if exact else
              f"Monte Carlo, {draws} draws per (state, c), 95% familywise intervals (Bonferroni z = {z:.3g})")
    data = {"method": method, "c_values": list(c_values), "states": [to_jsonable(s) for s in states], "rows": rows}
    if perturbation.name in ("uniform", "normal") and states:
        # E|1/beta_ij| = oo: the density is positive at 0, so E|d_ij| = oo unless Delta J vanishes at beta_ij = 0.
        x = states[0]
        c = c_values[0]
        beta = perturbation.sample(evidence.rng, (1, N, n))
        beta[0, 0, 0] = 0.0
        with np.errstate(all="ignore"):
            dJ0 = float(task.cost(x[None] + c * beta)[0] - task.cost(x[None])[0])
        if dJ0 != 0 and math.isfinite(dJ0):
            return Verdict(
                NAME, "fails", "proof of non-existence with a witness",
                f"{perturbation.name} beta has a density positive at 0, so E|beta^-1| = oo; at the witness Delta J "
                "stays away from 0 on a neighbourhood of beta (J continuous), hence E|d_11| >= "
                "int m/(c|b|) p(b) db = oo: the mean in (3A) does not exist",
                witness={"x": to_jsonable(x), "c": c, "beta_with_beta_11_zero": to_jsonable(beta[0]), "Delta_J": dJ0},
                statement=STATEMENT, data=data)
    if verdict_fail:
        return Verdict(NAME, "fails", method,
                       "the confidence interval excludes grad J at the smallest c and the bias does not shrink with c",
                       witness=verdict_fail, statement=STATEMENT, data=data)
    return Verdict(
        NAME, "unknown", method,
        "(3A) is asymptotic (c -> 0); the mean of d = (Delta J/c) beta^{-1} was computed at "
        f"{len(states)} states for c in {list(c_values)}: largest relative bias per c "
        + ", ".join(f"c={c}: {max(r['relative_bias'] for r in rows if r['c'] == c):.3g}" for c in c_values)
        + ("" if exact else "; intervals are Monte Carlo"), statement=STATEMENT, data=data)


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
