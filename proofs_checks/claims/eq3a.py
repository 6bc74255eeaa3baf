"""(3A): the mean of the update vector d is grad J + O(c), estimated at fixed states.

Exact for Bernoulli beta when the 2^(nN) sign patterns can be enumerated, Monte Carlo
otherwise; for perturbations with a density positive at 0 the mean does not exist (a
proof, its witness re-verified in interval arithmetic).  (3A) is asymptotic, so the means
at finitely many c decide nothing: a Monte Carlo interval that excludes grad J is reported
as what was seen, never as "fails".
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
            check_ = verify_non_existence(evidence.exact, x, beta[0], c, perturbation.name)
            witness = {"x": to_jsonable(x), "c": c, "beta_with_beta_11_zero": to_jsonable(beta[0]), "Delta_J": dJ0}
            if check_["verified"]:
                return Verdict(
                    NAME, "fails", "proof of non-existence with a witness, re-verified in interval arithmetic",
                    f"{perturbation.name} beta has a density positive at 0, so E|beta^-1| = oo; on the box B of "
                    f"half-width {check_['box_half_width']:g} around the witness beta (positive probability), "
                    "|Delta J| >= m > 0 (outward-rounded interval enclosure), hence E|d_11| >= "
                    "int_B m/(c|b_11|) p(b) db = oo: the mean in (3A) does not exist",
                    witness={**witness, "verification": check_}, statement=STATEMENT, data=data)
            data["non_existence_candidate"] = {**witness, "interval_check": check_}
    note = ""
    if verdict_fail:
        data["monte_carlo_suggests_failure"] = verdict_fail
        note = ("; at one state the Monte Carlo interval excludes grad J at the smallest c and the bias does not "
                "shrink with c, which suggests (3A) fails there, but a Monte Carlo interval is no proof (data: "
                "monte_carlo_suggests_failure)")
    return Verdict(
        NAME, "unknown", method,
        "(3A) is asymptotic (c -> 0); the mean of d = (Delta J/c) beta^{-1} was computed at "
        f"{len(states)} states for c in {list(c_values)}: largest relative bias per c "
        + ", ".join(f"c={c}: {max(r['relative_bias'] for r in rows if r['c'] == c):.3g}" for c in c_values)
        + ("" if exact else "; intervals are Monte Carlo") + note, statement=STATEMENT, data=data)


#: Half-widths tried for the box around the witness beta (largest first).
BOX_HALF_WIDTHS = (2.0**-10, 2.0**-20, 2.0**-30)


def verify_non_existence(model, x, beta, c, name) -> dict:
    """Enclose Delta J(b) = J(x + c b) - J(x) over a box B around ``beta`` (beta_11 = 0) in intervals.

    If the enclosure excludes 0, |Delta J| >= m > 0 on B, a set of positive probability (the
    density of uniform on (-1, 1) or of the normal is positive on B), and
    E|d_11| >= int_B m / (c |b_11|) p(b) db = oo.  Returns ``{"verified": bool, ...}`` with the
    enclosure (the method of :mod:`bcast.proofs_checks.certify`).
    """
    from fractions import Fraction

    from bcast.proofs_checks.certify import PRECISION, Real, Undecided, hull, precision

    flat = np.asarray(beta, dtype=float).ravel()
    xs = [Real.of(float(v)) for v in np.asarray(x, dtype=float).ravel()]
    reasons = []
    with precision():
        for half in BOX_HALF_WIDTHS:
            if name == "uniform":
                half = min(half, (1.0 - float(np.abs(flat).max())) / 2)  # B inside the support (-1, 1)
            try:
                cc = Real.of(Fraction(c))
                box = [hull(Fraction(b) - Fraction(half), Fraction(b) + Fraction(half)) for b in flat]
                delta = model.cost([xi + cc * b for xi, b in zip(xs, box)]) - model.cost(xs)
                if delta.sign_or_none() not in (1, -1):
                    reasons.append(f"half-width {half:g}: the enclosure of Delta J on B contains 0")
                    continue
                lo, hi = delta.bounds()
                return {"verified": True, "method": f"outward-rounded interval arithmetic (mpmath.iv, {PRECISION} "
                        "bits) over the box B of beta values: x and c exact, J from its sympy expression",
                        "semantics": "the state x (a float, taken as the exact binary rational it is) and c are "
                                     "given inputs; the witness is the box B around the drawn beta with "
                                     "beta_11 = 0, not a single draw",
                        "relation": "0 is not in the enclosure of Delta J(b) = J(x + c b) - J(x) over b in B",
                        "box_half_width": half, "Delta_J_enclosure_on_B": delta.to_json(),
                        "min_abs_Delta_J_on_B": float(min(abs(lo), abs(hi))),
                        "argument": "|Delta J| >= m > 0 on B, P(beta in B) > 0 and the density of beta_11 is "
                                    "positive at 0, so E|d_11| >= (m/c) E[|beta_11|^-1; beta in B] = oo"}
            except Undecided as exc:
                reasons.append(f"half-width {half:g}: {exc}")
    return {"verified": False, "reason": "; ".join(reasons)}


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
