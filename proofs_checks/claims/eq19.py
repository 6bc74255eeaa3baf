"""Eq. (19): eq. (18) substituted into eq. (13), c e / |Delta J| >= e (n delta_0 + c n^2 omega_0^2 / 2)^{-1}."""
from __future__ import annotations

from fractions import Fraction

import numpy as np

from bcast.proofs_checks.certify import lt, verification
from bcast.proofs_checks.claims.common import (
    BOUND_RTOL, Claim, certified_search, corrected, sampled, without_float_candidate,
)
from bcast.proofs_checks.claims.eq18 import admissible_delta_0
from bcast.theory.verdicts import Verdict

NAME = "eq19"
WHERE = "proof of Theorem 1, fact (iv): eq. (19)"
STATEMENT = ("c(2k) e / |Delta J| >= e (c(2k) / (c(2k) n delta_0 + c(2k)^2 n^2 omega_0^2 / 2)) >= "
             "e (n delta_0 + c(2k) n^2 omega_0^2 / 2)^(-1) w.p.1 (eq. (19))")


def verifier(n, delta_0_by_source, omega_sq):
    """``verify(pair, _)``: c(2k) e / |Delta J| < e (n delta_0 + c(2k) n^2 omega_0^2 / 2)^{-1} at exact inputs."""
    def verify(pair, _element):
        delta_0 = admissible_delta_0(pair, delta_0_by_source[pair.source])
        c, e = pair.c_even, pair.e
        lhs = c * e / pair.abs_delta_J
        rhs = e / (n * delta_0 + c * Fraction(n * n, 2) * omega_sq)
        if not lt(lhs, rhs):
            return None
        return verification(pair, "c(2k) e / |Delta J| < e (n delta_0 + c(2k) n^2 omega_0^2 / 2)^(-1)",
                            lhs_c_e_over_abs_Delta_J=lhs, rhs_printed=rhs, delta_0_used=delta_0,
                            omega_0_sq_used=omega_sq)

    return verify


def check(evidence) -> Verdict:
    """Eq. (19): c e / |Delta J| >= e (n delta_0 + c n^2 omega_0^2 / 2)^{-1}.

    delta_0 and omega_0 are read as in eq. (18) (:func:`bcast.proofs_checks.claims.eq18.check`);
    a violation is re-verified at exact inputs, which needs the exact (constant) Hessian.
    """
    samples, taylors, e, model = evidence.samples, evidence.taylors, evidence.e, evidence.exact
    n, N = evidence.task.n, evidence.task.N
    found, counts, masks = None, {}, {}
    for sample, taylor in zip(samples, taylors):
        omega = taylor.omega_frob
        with np.errstate(all="ignore"):
            c = sample.c_even
            lhs = c * e / np.abs(sample.delta_J)
            rhs = e / (n * taylor.delta_0 + 0.5 * c * n * n * omega * omega)
            bad = np.isfinite(lhs) & np.isfinite(rhs) & (lhs * (1 + BOUND_RTOL) < rhs)
        counts[sample.source] = {"checked": len(sample), "violated": int(bad.sum())}
        masks[id(sample)] = bad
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
    if not found:
        return Verdict(NAME, "unknown", "sampling", f"no violation among {sampled(counts)}",
                       corrected=fixed, statement=STATEMENT, data=data)
    w, rigorous = found
    data["float_candidate"] = w  # the first float violation; a witness only once re-verified
    frobenius_sq = model.constant_hessian_frobenius_sq if rigorous else None
    if frobenius_sq is None:
        return Verdict(NAME, "unknown", "violation with an estimated omega_0",
                       "violated with an estimated (lower) omega_0 only; not a proof of failure",
                       corrected=fixed, statement=STATEMENT, data=data)
    delta_0_by_source = {s.source: t.delta_0 for s, t in zip(samples, taylors)}
    certified = certified_search(samples, lambda s: masks[id(s)], verifier(n, delta_0_by_source, frobenius_sq),
                                 model)
    if certified.found:
        sample, m, _, check_ = certified.found
        taylor = taylors[next(i for i, s in enumerate(samples) if s is sample)]
        with np.errstate(all="ignore"):
            c = sample.c_even[m]
            lhs = c * e / abs(sample.delta_J[m])
            rhs = e / (n * taylor.delta_0 + 0.5 * c * n * n * taylor.omega_frob ** 2)
        w = sample.row(m)
        w.update({"lhs_c_e_over_abs_Delta_J": float(lhs), "rhs_printed": float(rhs), "delta_0": taylor.delta_0,
                  "omega_0": taylor.omega_frob, "n": n, "verification": check_})
        return Verdict(NAME, "fails", "counterexample with exact delta_0 and omega_0, re-verified at exact inputs",
                       "eq. (19) is eq. (18) divided by |Delta J|; it fails wherever eq. (18) does",
                       witness=w, corrected=fixed, statement=STATEMENT, data=without_float_candidate(data))
    return Verdict(NAME, "unknown", "violation in floating point only", certified.float_note(),
                   corrected=fixed, statement=STATEMENT, data=data)


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
