"""Eq. (18): the Taylor bound |Delta J| <= c n delta_0 + c^2/2 n^2 omega_0^2, as printed.

The state has dimension nN, not n, so the printed bound is too small; the corrected
bound (Taylor with the Lagrange remainder on the segment, Hoelder, Cauchy-Schwarz) is
c delta_0 ||beta||_1 + (c^2/2) omega_0' ||beta||_2^2.
"""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from bcast.proofs_checks.certify import Real, Undecided, gt, le, sqrt, verification
from bcast.proofs_checks.claims.common import (
    BOUND_RTOL, Claim, certified_search, corrected, sampled, without_float_candidate,
)
from bcast.proofs_checks.taylor import segment_box
from bcast.theory.verdicts import Verdict

NAME = "eq18"
WHERE = "proof of Theorem 1, fact (iv): eq. (18), with delta_0 of eq. (17) and omega_0 of C1"
STATEMENT = ("|Delta J| <= |c(2k) grad J^(1)(x(2k)) beta(2k) + (c(2k)^2/2) grad J^(2)(x(2k)) beta(2k) (x) beta(2k)| "
             "<= c(2k) n delta_0 + (c(2k)^2/2) n^2 omega_0^2 w.p.1 (eq. (18)), for delta_0 with "
             "||grad J^(1)(x(2k))||_inf <= delta_0 (eq. (17)) and omega_0 of C1")

#: multiple of eps * sum|x_ij| * ||grad J||_inf allowed for rounding of x + c beta (see rounding_slack)
ROUNDING_FACTOR = 8.0


def printed_taylor_rhs(sample, n, delta_0, omega_0):
    """Right-hand side of eq. (18) as printed: c n delta_0 + c^2/2 n^2 omega_0^2 (c = c(2k))."""
    c = sample.c_even
    return c * n * delta_0 + 0.5 * c * c * n * n * omega_0 * omega_0


def corrected_taylor_rhs(sample, taylor):
    """c delta_0(k) ||beta||_1 + c^2/2 omega'(k) ||beta||_2^2 with the per-step delta_0(k), omega'(k)."""
    c = sample.c_even
    l1 = np.abs(sample.beta).sum(axis=(1, 2))
    l2sq = (sample.beta * sample.beta).sum(axis=(1, 2))
    return c * taylor.grad_inf * l1 + 0.5 * c * c * taylor.spec * l2sq


def rounding_slack(sample, taylor):
    """Floating-point slack for comparing |Delta J| with a bound it may meet with equality.

    The simulated perturbed point x + c beta is rounded per coordinate by about
    eps |x_ij|, which moves Delta J by up to ||grad J||_inf * sum_ij eps |x_ij|; with
    |x| ~ 50 and c ~ 1e-3 that is ~1e-11 relative, far above BOUND_RTOL.  A
    factor ROUNDING_FACTOR covers the grad J change along the segment and the
    subtraction.
    """
    eps = np.finfo(float).eps
    size = np.abs(sample.x).sum(axis=(1, 2)) + np.abs(sample.c_even)[:, None, None].sum(axis=(1, 2))
    return ROUNDING_FACTOR * eps * size * np.maximum(taylor.grad_inf, 1.0)


def rigour_note(taylor):
    return "omega_0 exact (constant Hessian)" if taylor.rigorous else (
        "omega_0 only estimated (" + taylor.method + ")")


def admissible_delta_0(pair, reported) -> Real:
    """An exact delta_0 >= ||grad J(x(2k))||_inf (eq. (17) at the witness step), at least the ``reported`` float.

    The reported delta_0 is a float maximum of float gradients; the exact gradient may exceed it
    by an ulp, so the upper end of its exact value (or enclosure) is taken when larger.
    """
    _, upper = pair.gradient_inf.bounds()
    return Real(q=max(Fraction(float(reported)), upper))


def printed_rhs_exact(pair, n, delta_0, omega_sq) -> Real:
    """c(2k) n delta_0 + c(2k)^2/2 n^2 omega_0^2 at exact inputs."""
    c = pair.c_even
    return c * n * delta_0 + c * c * Fraction(n * n, 2) * omega_sq


def inside(pair, box) -> None:
    """Raise Undecided unless the exact segment [x(2k), x(2k) + c(2k) beta] lies in ``box`` (lower, upper)."""
    lower, upper = box
    for x, b, lo, hi in zip(pair.x, pair.beta, lower, upper):
        for point in (x, x + pair.c_even * b):
            if not (le(float(lo), point) and le(point, float(hi))):
                raise Undecided("the exact segment leaves the box of C1's bound")


def printed_verifier(n, delta_0_by_source, omega_sq, box=None):
    """``verify(pair, _)`` for the printed eq. (18) with omega_0^2 = ``omega_sq`` (exact) admissible on ``box``."""
    def verify(pair, _element):
        if box is not None:
            inside(pair, box)
        delta_0 = admissible_delta_0(pair, delta_0_by_source[pair.source])
        lhs, rhs = pair.abs_delta_J, printed_rhs_exact(pair, n, delta_0, omega_sq)
        if not gt(lhs, rhs):
            return None
        return verification(pair, "|Delta J| > c(2k) n delta_0 + (c(2k)^2/2) n^2 omega_0^2",
                            lhs_abs_Delta_J=lhs, rhs_printed=rhs, delta_0_used=delta_0, omega_0_sq_used=omega_sq)

    return verify


def check(evidence) -> Verdict:
    """Eq. (18): |Delta J| <= c n delta_0 + c^2/2 n^2 omega_0^2 (n = dims per robot, as printed).

    Reads the samples, their :class:`bcast.proofs_checks.taylor.TaylorData` and, only when
    needed, ``evidence.omega_box`` (C1 on the box of all segments,
    :func:`bcast.proofs_checks.taylor.box_omega`).  Floats search; a violation is reported
    only after it is re-verified at exact inputs (:mod:`bcast.proofs_checks.certify`) with an
    admissible pair: delta_0 >= ||grad J(x(2k))||_inf exactly, and omega_0 read as the
    Hessian's Frobenius norm (the largest of the usual norms; exact, squared, for a constant
    Hessian) or, with a non-constant Hessian, ``sqrt(nN)`` times C1's rigorous spectral bound
    on the box of all segments (>= the Frobenius norm there), the witness's exact segment
    inside that box.  So a violation is one under every reading.
    """
    samples, taylors, model = evidence.samples, evidence.taylors, evidence.exact
    n, N = evidence.task.n, evidence.task.N
    violations, counts, found, masks = [], {}, None, {}
    for sample, taylor in zip(samples, taylors):
        omega = taylor.omega_frob
        with np.errstate(all="ignore"):
            rhs = printed_taylor_rhs(sample, n, taylor.delta_0, omega)
            lhs = np.abs(sample.delta_J)
            slack = rounding_slack(sample, taylor)
            bad = np.isfinite(lhs) & np.isfinite(rhs) & (lhs > rhs * (1 + BOUND_RTOL) + slack)
            ratio = np.where(np.isfinite(lhs) & (rhs > 0), lhs / rhs, np.nan)
        with np.errstate(all="ignore"):
            per_step = lhs > printed_taylor_rhs(sample, n, taylor.grad_inf, omega) * (1 + BOUND_RTOL) + slack
        counts[sample.source] = {"checked": len(sample), "violated": int(bad.sum()),
                                 "violated_with_per_step_delta_0": int((per_step & np.isfinite(lhs)).sum()),
                                 "delta_0": taylor.delta_0, "omega_0_frobenius": omega,
                                 "omega_0_spectral": taylor.omega_spec, "omega_0_maxabs": taylor.omega_maxabs,
                                 "omega_0_rigorous": taylor.rigorous,
                                 "max_lhs_over_rhs": float(np.nanmax(ratio)) if np.isfinite(ratio).any() else None}
        masks[id(sample)] = bad
        if found is None and bad.any():
            m = int(np.argmax(bad))
            found = (sample, taylor, m, lhs[m], rhs[m])
        violations.append(int(bad.sum()))
    fixed = check_corrected(samples, taylors, N, n, model)
    data = {"sampled": counts, "n": n, "N": N, "state_dimension_nN": n * N}
    delta_0_by_source = {s.source: t.delta_0 for s, t in zip(samples, taylors)}
    why = (f"the state has dimension nN = {n * N}, not n = {n}: |grad J . beta| can reach nN delta_0 and "
           f"beta^T H beta reaches ||H|| nN, while the printed bound has n delta_0 and n^2 omega_0^2")
    if not found:
        return Verdict(NAME, "unknown", "sampling",
                       f"no violation among {sampled(counts)} (delta_0 over the sampled states, omega_0 "
                       "the largest Hessian norm on the segments)", corrected=fixed, statement=STATEMENT, data=data)
    sample, taylor, m, lhs, rhs = found
    w = sample.row(m)
    w.update({"lhs_abs_Delta_J": float(lhs), "rhs_printed": float(rhs), "c(2k)": float(sample.c_even[m]),
              "n": n, "delta_0": taylor.delta_0, "omega_0": taylor.omega_frob,
              "grad_J_dot_beta": float(taylor.grad_dot_beta[m]),
              "grad_J_inf_at_x(2k)": float(taylor.grad_inf[m])})
    data["float_candidate"] = w  # the first float violation; a witness only once re-verified
    if taylor.rigorous:
        frobenius_sq = model.constant_hessian_frobenius_sq
        if frobenius_sq is None:
            return Verdict(NAME, "unknown", "violation in floating point only",
                           f"{sum(violations)} sampled pairs violate the printed bound in floating point, but J's "
                           f"exact Hessian is not available to re-verify one; {why}",
                           corrected=fixed, statement=STATEMENT, data=data)
        certified = certified_search(samples, lambda s: masks[id(s)],
                                     printed_verifier(n, delta_0_by_source, frobenius_sq), model)
        if certified.found:
            sample, m, _, check_ = certified.found
            w = _witness(sample, m, taylors[_index(samples, sample)], n, check_)
            return Verdict(NAME, "fails", "counterexample with exact delta_0 and omega_0, re-verified at exact inputs",
                           f"{sum(violations)} sampled pairs violate the printed bound in floating point; {why}; "
                           f"{rigour_note(taylor)}; delta_0 is the max of ||grad J(x(2k))||_inf over the visited "
                           "states (raised to the exact value at the witness step if that is larger), so it "
                           "satisfies eq. (17) at the witness step, and omega_0 (the Frobenius norm, the largest "
                           "of the usual norms, exact) satisfies C1; eq. (18) is claimed for every delta_0, omega_0 "
                           "satisfying (17) and C1, so this one admissible pair refutes it",
                           witness=w, corrected=fixed, statement=STATEMENT, data=without_float_candidate(data))
        return Verdict(NAME, "unknown", "violation in floating point only",
                       f"{certified.float_note()}; {why}", corrected=fixed, statement=STATEMENT, data=data)
    # Only a violation with an estimated omega_0 needs the (costly) rigorous bound.
    box_omega, box_result = evidence.omega_box
    if box_result is not None:
        data["C1_on_segment_box"] = {"verdict": box_result.verdict, "detail": box_result.detail,
                                     "omega_0_spectral_upper": box_omega}
    if box_omega is not None:
        upper = math.sqrt(n * N) * box_omega
        omega_sq = (n * N) * Fraction(box_omega) ** 2  # (sqrt(nN) omega_spectral)^2, exact
        box = segment_box(samples)

        def rigorous_violation(s):
            with np.errstate(all="ignore"):
                rhs = printed_taylor_rhs(s, n, delta_0_by_source[s.source], upper)
                lhs = np.abs(s.delta_J)
                return np.isfinite(lhs) & (lhs > rhs * (1 + BOUND_RTOL))

        certified = certified_search(samples, rigorous_violation,
                                     printed_verifier(n, delta_0_by_source, omega_sq, box), model)
        if certified.found:
            sample, m, _, check_ = certified.found
            w = sample.row(m)
            w.update({"lhs_abs_Delta_J": float(abs(sample.delta_J[m])),
                      "rhs_printed": float(printed_taylor_rhs(sample, n, delta_0_by_source[sample.source],
                                                              upper)[m]),
                      "c(2k)": float(sample.c_even[m]), "n": n, "delta_0": delta_0_by_source[sample.source],
                      "omega_0_rigorous_upper": upper, "verification": check_})
            return Verdict(NAME, "fails", "counterexample with a rigorous omega_0 (interval arithmetic on a box), "
                           "re-verified at exact inputs",
                           f"violated even with omega_0 = sqrt(nN) x C1's rigorous spectral bound on the box of "
                           f"all segments ({upper:.6g}); {why}",
                           witness=w, corrected=fixed, statement=STATEMENT, data=without_float_candidate(data))
        if certified.violated:
            return Verdict(NAME, "unknown", "violation with a rigorous omega_0 in floating point only",
                           f"{certified.float_note()} (omega_0 = sqrt(nN) x C1's rigorous spectral bound on the "
                           f"box, {upper:.6g}); {why}",
                           corrected=fixed, statement=STATEMENT, data=data)
    return Verdict(NAME, "unknown", "violation with an estimated omega_0",
                   f"{sum(violations)} sampled pairs violate the printed bound with {rigour_note(taylor)}; "
                   "an estimated (lower) omega_0 makes the right-hand side too small, so this does not prove "
                   f"failure without a rigorous upper bound on the Hessian; {why}",
                   corrected=fixed, statement=STATEMENT, data=data)


def _index(samples, sample) -> int:
    return next(i for i, s in enumerate(samples) if s is sample)


def _witness(sample, m, taylor, n, check_) -> dict:
    w = sample.row(m)
    with np.errstate(all="ignore"):
        rhs = printed_taylor_rhs(sample, n, taylor.delta_0, taylor.omega_frob)
    w.update({"lhs_abs_Delta_J": float(abs(sample.delta_J[m])), "rhs_printed": float(rhs[m]),
              "c(2k)": float(sample.c_even[m]), "n": n, "delta_0": taylor.delta_0, "omega_0": taylor.omega_frob,
              "grad_J_dot_beta": float(taylor.grad_dot_beta[m]), "grad_J_inf_at_x(2k)": float(taylor.grad_inf[m]),
              "verification": check_})
    return w


def corrected_verifier(frobenius_sq):
    """``verify(pair, _)`` for the corrected eq. (18) with omega_0' <= the exact Frobenius norm (constant Hessian)."""
    def verify(pair, _element):
        omega = sqrt(frobenius_sq)  # >= the spectral norm: a violation with it is one with omega_0'
        c = pair.c_even
        l1 = sum((abs(b) for b in pair.beta), Real(q=Fraction(0)))
        l2sq = sum((b * b for b in pair.beta), Real(q=Fraction(0)))
        lhs = pair.abs_delta_J
        rhs = c * pair.gradient_inf * l1 + c * c * Fraction(1, 2) * omega * l2sq
        if not gt(lhs, rhs):
            return None
        return verification(pair, "|Delta J| > c delta_0(k) ||beta||_1 + (c^2/2) omega_0' ||beta||_2^2 with "
                            "omega_0' the Frobenius norm (>= the spectral norm)", lhs_abs_Delta_J=lhs,
                            rhs_corrected=rhs)

    return verify


def check_corrected(samples, taylors, N, n, model) -> Verdict:
    """The corrected eq. (18) on the same samples (see the module docstring)."""
    found = None
    total = bad_total = 0
    rigorous = all(t.rigorous for t in taylors)
    masks = {}
    for sample, taylor in zip(samples, taylors):
        with np.errstate(all="ignore"):
            rhs = corrected_taylor_rhs(sample, taylor)
            lhs = np.abs(sample.delta_J)
            ok = np.isfinite(lhs) & np.isfinite(rhs)
            bad = ok & (lhs > rhs * (1 + BOUND_RTOL) + rounding_slack(sample, taylor))
        total += int(ok.sum())
        bad_total += int(bad.sum())
        masks[id(sample)] = bad
    statement = (f"if J is C^2 on the segment [x(2k), x(2k) + c beta] (C1 there), then "
                 f"|Delta J| <= c delta_0 ||beta||_1 + (c^2/2) omega_0' ||beta||_2^2 "
                 f"(= c (nN) delta_0 + (c^2/2)(nN) omega_0' for beta_ij = +-1, nN = {n * N}), with delta_0 >= "
                 "||grad J(x(2k))||_inf and omega_0' the sup of the Hessian's spectral norm on that segment (or "
                 "(nN) max|H_ij|); omega_0' is finite only where the segment avoids J's singular set (for role "
                 "assignment the Hessian is unbounded near x_i = x_j, so no global omega_0 exists: C1 fails)")
    proof = ("Taylor's theorem with the Lagrange remainder on the segment (C1 there): Delta J = c grad J . beta + "
             "(c^2/2) beta^T H(z) beta; Hoelder gives |grad J . beta| <= ||grad J||_inf ||beta||_1, and "
             "|beta^T H beta| <= ||H||_2 ||beta||_2^2")
    frobenius_sq = model.constant_hessian_frobenius_sq if (bad_total and rigorous) else None
    if frobenius_sq is not None:
        certified = certified_search(samples, lambda s: masks[id(s)], corrected_verifier(frobenius_sq), model)
        if certified.found:
            sample, m, _, check_ = certified.found
            found = sample.row(m)
            found.update({"lhs_abs_Delta_J": float(abs(sample.delta_J[m])), "verification": check_})
            verdict, detail = "fails", (f"{certified.float_note()} (contradicts the proof: J is not C^2 on the "
                                        "segment, or the numerics are wrong)")
        else:
            verdict, detail = "holds", f"{proof}. {certified.float_note()}, consistent with the proof"
    elif bad_total:
        verdict, detail = "holds", (f"{proof}. Numerically {bad_total} of {total} pairs exceed the bound evaluated with "
                                    "the estimated omega_0' (a lower estimate), consistent with the proof")
    else:
        verdict, detail = "holds", (f"{proof}. Checked with the per-step delta_0 = ||grad J(x(2k))||_inf on "
                                    f"{total} pairs: no violation"
                                    + ("" if rigorous else " (omega_0' estimated)"))
    return corrected(NAME, statement, verdict, "proof (Taylor, Hoelder, Cauchy-Schwarz); checked on the same samples",
                     detail, witness=found)


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
