"""Eq. (19): eq. (18) substituted into eq. (13), c e / |Delta J| >= e (n delta_0 + c n^2 omega_0^2 / 2)^{-1}."""
from __future__ import annotations

import numpy as np

from bcast.proofs_checks.claims.common import BOUND_RTOL, Claim, corrected, sampled
from bcast.theory.verdicts import Verdict

NAME = "eq19"
WHERE = "proof of Theorem 1, fact (iv): eq. (19)"
STATEMENT = ("c(2k) e / |Delta J| >= e (c(2k) / (c(2k) n delta_0 + c(2k)^2 n^2 omega_0^2 / 2)) >= "
             "e (n delta_0 + c(2k) n^2 omega_0^2 / 2)^(-1) w.p.1 (eq. (19))")


def check(evidence) -> Verdict:
    """Eq. (19): c e / |Delta J| >= e (n delta_0 + c n^2 omega_0^2 / 2)^{-1}."""
    samples, taylors, e = evidence.samples, evidence.taylors, evidence.e
    n, N = evidence.task.n, evidence.task.N
    found, counts = None, {}
    for sample, taylor in zip(samples, taylors):
        omega = taylor.omega_frob
        with np.errstate(all="ignore"):
            c = sample.c_even
            lhs = c * e / np.abs(sample.delta_J)
            rhs = e / (n * taylor.delta_0 + 0.5 * c * n * n * omega * omega)
            bad = np.isfinite(lhs) & np.isfinite(rhs) & (lhs * (1 + BOUND_RTOL) < rhs)
        counts[sample.source] = {"checked": len(sample), "violated": int(bad.sum())}
        if found is None and bad.any():
            m = int(np.argmax(bad))
            w = sample.row(m)
            w.update({"lhs_c_e_over_abs_Delta_J": float(lhs[m]), "rhs_printed": float(rhs[m]),
                      "delta_0": taylor.delta_0, "omega_0": omega, "n": n})
            found = (w, taylor.rigorous)
    fixed = corrected(
        NAME,
        "if J is C^2 on the segment [x(2k), x(2k) + c beta] and Delta J != 0: "
        "c e / |Delta J| >= e (delta_0 ||beta||_1 + c omega_0' ||beta||_2^2 / 2)^{-1} "
        f"(||beta||_1 = ||beta||_2^2 = nN = {n * N} for beta_ij = +-1)",
        "holds", "algebra from the corrected eq. (18) (divide by |Delta J| > 0)",
        "equivalent to the corrected eq. (18) for Delta J != 0 (same hypothesis: J C^2 on the segment); see "
        "eq18.corrected",
    )
    data = {"sampled": counts}
    if found:
        w, rigorous = found
        if rigorous:
            return Verdict(NAME, "fails", "counterexample with exact delta_0 and omega_0",
                           "eq. (19) is eq. (18) divided by |Delta J|; it fails wherever eq. (18) does",
                           witness=w, corrected=fixed, statement=STATEMENT, data=data)
        return Verdict(NAME, "unknown", "violation with an estimated omega_0",
                       "violated with an estimated (lower) omega_0 only; not a proof of failure",
                       witness=w, corrected=fixed, statement=STATEMENT, data=data)
    return Verdict(NAME, "unknown", "sampling", f"no violation among {sampled(counts)}",
                   corrected=fixed, statement=STATEMENT, data=data)


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
