"""One small check per claim of the proof of Theorem 1, literally as printed.

Each check reads :class:`bcast.proofs_checks.trace.StepSample` s -- the pairs
(2k, 2k+1) of reference-equal trajectories (:func:`bcast.proofs_checks.trace.trace`)
and drawn states (:func:`bcast.proofs_checks.trace.drawn_steps`) -- and returns a
:class:`ClaimResult`:

- ``holds`` only with a proof: an exhaustive sympy case analysis
  (:mod:`bcast.proofs_checks.symbolic`), a closed form (C4's p-series rules,
  :func:`bcast.theory.conditions_gains.check_c4`) or a short argument from a
  definition, stated in ``detail``;
- ``fails`` with a concrete witness (the step k, the state x(2k), beta(2k),
  the numbers on both sides) or a proof of the negation;
- ``unknown`` otherwise, saying what was sampled.

Where the printed claim fails, ``corrected`` holds the corrected statement
with its own verdict, checked on the same samples.

Symbols: N robots, n dimensions per robot (the paper's n), beta = beta(2k),
c = c(2k) = c(2k+1), a = a(2k+1), D = |Delta J|.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bcast.proofs_checks import symbolic
from bcast.proofs_checks.trace import StepSample, _floats, gamma
from bcast.sim.config import DEFAULT_BOUND

#: Two float evaluations of the same real number through a handful of
#: roundings agree to this relative difference (a few ulps, with margin).
EQUALITY_RTOL = 1e-12
#: An inequality counts as violated only beyond this relative margin.
BOUND_RTOL = 1e-12
#: multiple of eps * sum|x_ij| * ||grad J||_inf allowed for rounding of x + c beta (see _rounding_slack)
ROUNDING_FACTOR = 8.0
#: x(2k+2) - x(2k+1) loses up to a few ulps of |x|: absolute slack, in units of eps * max|x|.
POSITION_ULPS = 8.0

CLAIM_NAMES = (
    "eq13", "eq14", "eq15", "eq16", "ahat_bounds", "eq18", "eq19", "eq20",
    "C4prime", "eq3A", "saturation_bound", "ahat_sum_diverges", "instability",
)


@dataclass(frozen=True)
class ClaimResult:
    """A claim's verdict: ``verdict`` in holds|fails|unknown, ``method``, ``detail``,
    ``witness`` (JSON dict or None), ``corrected`` (dict or None), ``data`` (extra numbers)."""

    name: str
    verdict: str
    method: str
    detail: str
    witness: dict | None = None
    corrected: dict | None = None
    data: dict | None = None

    def __post_init__(self):
        if self.verdict not in ("holds", "fails", "unknown"):
            raise ValueError(f"bad verdict {self.verdict!r}")

    def to_json(self) -> dict:
        return {
            "verdict": self.verdict,
            "method": self.method,
            "detail": self.detail,
            "witness": self.witness,
            "corrected": self.corrected,
            "data": self.data,
        }


def _corrected(statement, verdict, method, detail, witness=None, **data) -> dict:
    out = {"statement": statement, "verdict": verdict, "method": method, "detail": detail, "witness": witness}
    out.update(data)
    return out


# ---------------------------------------------------------------- helpers


def _finite_rows(sample: StepSample) -> np.ndarray:
    with np.errstate(all="ignore"):
        return np.isfinite(sample.delta_J) & np.isfinite(sample.d).all(axis=(1, 2)) & np.isfinite(sample.x).all(axis=(1, 2))


def _search(samples, violation):
    """First violation over ``samples`` (trajectory first): ``violation(sample) -> bool (M,) or (M, N, n)``.

    Returns (witness_or_None, checked_rows, violated_rows, per-source counts).
    """
    found = None
    checked = violated = 0
    counts = {}
    for sample in samples:
        if len(sample) == 0:
            counts[sample.source] = {"checked": 0, "violated": 0}
            continue
        with np.errstate(all="ignore"):
            bad = np.asarray(violation(sample), dtype=bool)
        rows = bad if bad.ndim == 1 else bad.any(axis=(1, 2))
        checked += len(sample)
        violated += int(rows.sum())
        counts[sample.source] = {"checked": len(sample), "violated": int(rows.sum())}
        if found is None and rows.any():
            m = int(np.argmax(rows))
            element = None
            if bad.ndim == 3:
                i, j = np.unravel_index(int(np.argmax(bad[m])), bad[m].shape)
                element = (int(i), int(j))
            found = (sample, m, element)
    return found, checked, violated, counts


def _element_witness(sample, m, element, **numbers):
    w = sample.row(m)
    if element is not None:
        i, j = element
        w["robot_i"] = i + 1
        w["coordinate_j"] = j + 1
        w["beta_ij"] = float(sample.beta[m, i, j])
        w["d_ij"] = float(sample.d[m, i, j])
    for key, value in numbers.items():
        w[key] = _floats(value) if isinstance(value, np.ndarray) else (float(value) if value is not None else None)
    return w


def _sampled(counts) -> str:
    parts = [f"{v['checked']} {src} pairs" for src, v in counts.items()]
    return " and ".join(parts) if parts else "no pairs"


def _is_unit(perturbation) -> bool:
    return getattr(perturbation, "name", None) == "bernoulli"


def _rel_diff(lhs, rhs):
    with np.errstate(all="ignore"):
        scale = np.maximum(np.maximum(np.abs(lhs), np.abs(rhs)), np.finfo(float).tiny)
        return np.abs(lhs - rhs) / scale


def _inv(beta):
    with np.errstate(all="ignore"):
        return 1.0 / beta


def _col(v):
    return np.asarray(v, dtype=float)[:, None, None]


# ---------------------------------------------------------------- eq. (13) / (12)


def eq13_rhs(sample, e):
    """ahat (Delta J / c) beta^{-1} with eq. (13)'s scalar ahat, per element."""
    with np.errstate(all="ignore"):
        return _col(sample.ahat) * (_col(sample.delta_J / sample.c) * _inv(sample.beta))


def elementwise_ahat(sample, e):
    """The corrected gains ahat_ij = min(a, e c / (|Delta J| |beta_ij^{-1}|)), (M, N, n)."""
    with np.errstate(all="ignore"):
        bound = _col(e * sample.c) / (_col(np.abs(sample.delta_J)) * np.abs(_inv(sample.beta)))
        return np.minimum(_col(sample.a), np.where(np.isnan(bound), np.inf, bound))


def check_eq13(samples, e, perturbation) -> ClaimResult:
    """Eqs. (12)-(13): gamma(d) = ahat (Delta J / c) xi_1^{-1} with eq. (13)'s ahat."""

    def violation(sample):
        ok = _finite_rows(sample)[:, None, None]
        lhs, rhs = gamma(sample.d, e), eq13_rhs(sample, e)
        return ok & (_rel_diff(lhs, rhs) > EQUALITY_RTOL)

    found, checked, violated, counts = _search(samples, violation)
    proof = symbolic.prove_eq13(True)
    holds_when = "exactly the perturbations with |beta_ij| = 1 (values +-1 with any probabilities; Bernoulli, eq. (9))"

    def corrected_violation(sample):
        ok = _finite_rows(sample)[:, None, None]
        with np.errstate(all="ignore"):
            rhs = elementwise_ahat(sample, e) * (_col(sample.delta_J / sample.c) * _inv(sample.beta))
        return ok & (_rel_diff(gamma(sample.d, e), rhs) > EQUALITY_RTOL)

    c_found, _, c_violated, _ = _search(samples, corrected_violation)
    c_proof = symbolic.prove_eq13(False, elementwise=True)
    corrected = _corrected(
        "gamma(d)_ij = ahat_ij (Delta J / c) beta_ij^{-1} with elementwise gains "
        "ahat_ij = min(a, e c / (|Delta J| |beta_ij^{-1}|)) (= a when Delta J = 0), for every beta_ij != 0",
        "holds" if c_proof and not c_found else ("fails" if c_found else "unknown"),
        "sympy case analysis for a free |beta_ij| = b > 0; checked on the same samples",
        f"proved for every perturbation with beta_ij != 0; {c_violated} of {checked} sampled pairs violate it",
        witness=None if not c_found else _element_witness(*c_found),
        certificate=c_proof,
    )
    data = {"sampled": counts, "equality_holds_for": holds_when}
    if _is_unit(perturbation):
        if found:
            sample, m, el = found
            lhs, rhs = gamma(sample.d, e)[m], eq13_rhs(sample, e)[m]
            return ClaimResult("eq13", "fails", "sampled counterexample (contradicts the case proof: rounding?)",
                               "gamma(d) differs from ahat (Delta J/c) beta^{-1} at a sampled pair",
                               _element_witness(sample, m, el, gamma_d=lhs, ahat_step=rhs), corrected, data)
        return ClaimResult(
            "eq13", "holds", "sympy case analysis (exhaustive) for |beta_ij| = 1",
            "for beta_ij = +-1, |d_ij| = a|Delta J|/c is the same for every element, so |d_ij| > e iff "
            "|Delta J| > c e / a; then gamma(d)_ij = e sgn(Delta J beta_ij) = (e c/|Delta J|)(Delta J/c) beta_ij^{-1}, "
            f"else gamma(d) = d = a (Delta J/c) beta^{{-1}}; all cases simplify to 0; {checked} sampled pairs agree "
            f"(relative {EQUALITY_RTOL:g}). Equality holds for {holds_when}.",
            {"certificate": proof}, None, data,
        )
    if found:
        sample, m, el = found
        i, j = el
        lhs, rhs = gamma(sample.d, e)[m], eq13_rhs(sample, e)[m]
        return ClaimResult(
            "eq13", "fails", "sampled counterexample",
            f"with {perturbation.name} perturbations |beta_ij| != 1, so the elements of d saturate at different "
            f"|Delta J| and one scalar ahat cannot reproduce gamma(d): {violated} of {checked} sampled pairs differ. "
            f"Equality holds for {holds_when}.",
            _element_witness(sample, m, el, gamma_d_ij=lhs[i, j], ahat_step_ij=rhs[i, j],
                             gamma_d=lhs, ahat_step=rhs), corrected, data,
        )
    return ClaimResult(
        "eq13", "unknown", "sampling",
        f"no difference among {_sampled(counts)}; the case proof needs |beta_ij| = 1, which {perturbation.name} "
        f"does not guarantee. Equality holds for {holds_when}.",
        None, corrected, data,
    )


# ---------------------------------------------------------------- eqs. (14)-(16)


def check_eq14(samples, e, perturbation) -> ClaimResult:
    """Eq. (14): where |d_ij| > e, gamma(d)_ij = e sgn(Delta J xi_1^{-1})_ij."""

    def violation(sample):
        ok = _finite_rows(sample)[:, None, None] & (np.abs(sample.d) > e)
        with np.errstate(all="ignore"):
            rhs = e * np.sign(_col(sample.delta_J) * _inv(sample.beta))
        return ok & (_rel_diff(gamma(sample.d, e), rhs) > EQUALITY_RTOL)

    found, checked, violated, counts = _search(samples, violation)
    proof = symbolic.prove_eq14()
    if found:
        return ClaimResult("eq14", "fails", "sampled counterexample",
                           f"{violated} of {checked} pairs violate it", _element_witness(*found), None,
                           {"sampled": counts})
    verdict = "holds" if proof else "unknown"
    return ClaimResult(
        "eq14", verdict, "sympy case analysis (exhaustive), any |beta_ij| = b > 0",
        "a, c > 0 give sgn(d_ij) = sgn(Delta J beta_ij^{-1}), and gamma(d)_ij = e sgn(d_ij) when |d_ij| > e "
        f"(definition of gamma); this holds for every perturbation; {checked} sampled pairs agree.",
        {"certificate": proof} if proof else None, None, {"sampled": counts},
    )


def _printed_eq15(sample, e):
    with np.errstate(all="ignore"):
        above = _col(np.abs(sample.delta_J) > e * sample.c / sample.a).astype(bool)
        sat = e * np.sign(_col(sample.delta_J) * _inv(sample.beta))
        return np.where(above, sat, sample.d)


def _corrected_eq15(sample, e):
    with np.errstate(all="ignore"):
        above = _col(np.abs(sample.delta_J)) > e * _col(sample.c / sample.a) * np.abs(sample.beta)
        sat = e * np.sign(_col(sample.delta_J) * _inv(sample.beta))
        return np.where(above, sat, sample.d)


def _pointwise_claim(name, samples, e, perturbation, *, printed, corrected_fn, proof_unit, proof_general,
                     corrected_statement, why_fails, what, mask=None):
    """Shared body of eqs. (15), (16): printed lhs = rhs versus its elementwise correction."""

    def violation_of(fn):
        def violation(sample):
            ok = _finite_rows(sample)[:, None, None]
            if mask is not None:
                ok = ok & mask(sample)
            lhs, rhs = fn(sample)
            return ok & (_rel_diff(lhs, rhs) > EQUALITY_RTOL)

        return violation

    found, checked, violated, counts = _search(samples, violation_of(printed))
    c_found, _, c_violated, _ = _search(samples, violation_of(corrected_fn))
    corrected = _corrected(
        corrected_statement,
        "holds" if proof_general and not c_found else ("fails" if c_found else "unknown"),
        "sympy case analysis for a free |beta_ij| = b > 0; checked on the same samples",
        f"proved for every perturbation with beta_ij != 0; {c_violated} of {checked} sampled pairs violate it",
        witness=None if not c_found else _element_witness(*c_found),
        certificate=proof_general,
    )
    data = {"sampled": counts, "holds_for": "perturbations with |beta_ij| = 1 (Bernoulli, eq. (9))"}
    if found:
        sample, m, el = found
        lhs, rhs = printed(sample)
        i, j = el
        return ClaimResult(
            name, "fails", "sampled counterexample",
            f"{why_fails}: {violated} of {checked} sampled pairs differ",
            _element_witness(sample, m, el, lhs_ij=lhs[m, i, j], rhs_ij=rhs[m, i, j]), corrected, data,
        )
    if _is_unit(perturbation) and proof_unit:
        return ClaimResult(
            name, "holds", "sympy case analysis (exhaustive) for |beta_ij| = 1",
            f"{what}; all cases simplify to 0 for beta_ij = +-1; {checked} sampled pairs agree",
            {"certificate": proof_unit}, None if _is_unit(perturbation) else corrected, data,
        )
    return ClaimResult(
        name, "unknown", "sampling",
        f"no difference among {_sampled(counts)}; the case proof needs |beta_ij| = 1", None, corrected, data,
    )


def check_eq15(samples, e, perturbation) -> ClaimResult:
    """Eq. (15): gamma(d) = e sgn(Delta J xi_1^{-1}) if |Delta J| > e c / a, else d."""
    return _pointwise_claim(
        "eq15", samples, e, perturbation,
        printed=lambda s: (gamma(s.d, e), _printed_eq15(s, e)),
        corrected_fn=lambda s: (gamma(s.d, e), _corrected_eq15(s, e)),
        proof_unit=symbolic.prove_eq15(True),
        proof_general=symbolic.prove_eq15(False, elementwise=True),
        corrected_statement="gamma(d)_ij = e sgn(Delta J beta_ij^{-1}) if |Delta J| > e c |beta_ij| / a, "
        "else d_ij (the case split is per element: |d_ij| > e iff |Delta J| > e c |beta_ij| / a)",
        why_fails="|d_ij| = a |Delta J| / (c |beta_ij|), so an element saturates iff |Delta J| > e c |beta_ij| / a, "
        "not at the common threshold e c / a when |beta_ij| != 1",
        what="for beta_ij = +-1 every element has |d_ij| = a|Delta J|/c, so |d_ij| > e iff |Delta J| > e c / a",
    )


def check_eq16(samples, e, perturbation) -> ClaimResult:
    """Eq. (16): e sgn(Delta J xi_1^{-1}) = e c/|Delta J| (Delta J / c) xi_1^{-1} (at |Delta J| > e c / a)."""

    def printed(s):
        with np.errstate(all="ignore"):
            lhs = e * np.sign(_col(s.delta_J) * _inv(s.beta))
            rhs = _col(e * s.c / np.abs(s.delta_J)) * (_col(s.delta_J / s.c) * _inv(s.beta))
        return lhs, rhs

    def corrected_fn(s):
        with np.errstate(all="ignore"):
            lhs = e * np.sign(_col(s.delta_J) * _inv(s.beta))
            scale = _col(e * s.c / np.abs(s.delta_J)) / np.abs(_inv(s.beta))
            rhs = scale * (_col(s.delta_J / s.c) * _inv(s.beta))
        return lhs, rhs

    def saturated_branch(s):
        with np.errstate(all="ignore"):
            return _col(np.abs(s.delta_J) > e * s.c / s.a).astype(bool)

    return _pointwise_claim(
        "eq16", samples, e, perturbation, printed=printed, corrected_fn=corrected_fn,
        proof_unit=symbolic.prove_eq16(True), proof_general=symbolic.prove_eq16(False, elementwise=True),
        corrected_statement="e sgn(Delta J beta_ij^{-1}) = (e c / (|Delta J| |beta_ij^{-1}|)) (Delta J / c) beta_ij^{-1} "
        "for Delta J != 0",
        why_fails="the right-hand side is e sgn(Delta J) beta_ij^{-1}, of size e / |beta_ij|, which is e only if "
        "|beta_ij^{-1}| = 1",
        what="for Delta J != 0 the right-hand side is e sgn(Delta J) beta_ij^{-1} = e sgn(Delta J beta_ij) when beta_ij = +-1",
        mask=saturated_branch,
    )


# ---------------------------------------------------------------- 0 < ahat < a


def check_ahat_bounds(samples, e) -> ClaimResult:
    """Step (iv): the printed 0 < ahat(k) < a(k); the corrected 0 < ahat <= a."""

    def strict(sample):
        ok = np.isfinite(sample.delta_J)
        return ok & ~((sample.ahat > 0) & (sample.ahat < sample.a))

    def weak(sample):
        ok = np.isfinite(sample.delta_J)
        return ok & ~((sample.ahat > 0) & (sample.ahat <= sample.a * (1 + BOUND_RTOL)))

    found, checked, violated, counts = _search(samples, strict)
    w_found, _, w_violated, _ = _search(samples, weak)
    nonfinite = sum(int((~np.isfinite(s.delta_J)).sum()) for s in samples)
    corrected = _corrected(
        "0 < ahat(k) <= a(k), indeed ahat = min(a, e c / |Delta J|), with ahat = a exactly in eq. (13)'s "
        "'otherwise' branch |Delta J| <= c e / a",
        "fails" if w_found else "holds",
        "proof from eq. (13) and a > 0 (C4: a_positive); checked on the same samples",
        "if |Delta J| > c e / a then 0 < e c / |Delta J| < a; otherwise ahat = a > 0 (needs Delta J finite, "
        f"i.e. J finite along the trajectory); {w_violated} of {checked} sampled pairs violate it"
        + (f"; {nonfinite} pairs with non-finite Delta J skipped" if nonfinite else ""),
        witness=None if not w_found else _element_witness(*w_found),
    )
    data = {"sampled": counts}
    if found:
        sample, m, _ = found
        w = _element_witness(sample, m, None, threshold_c_e_over_a=e * sample.c[m] / sample.a[m])
        where = "a visited step of the trajectory" if sample.source == "trajectory" else (
            "a drawn state (not visited by the simulated trajectory; the claim is for all k)")
        return ClaimResult(
            "ahat_bounds", "fails", "counterexample",
            f"eq. (13) sets ahat = a whenever |Delta J| <= c e / a, so the strict ahat < a fails at every such step; "
            f"witness at {where}; {violated} of {checked} sampled pairs have ahat = a",
            w, corrected, data,
        )
    return ClaimResult(
        "ahat_bounds", "unknown", "sampling",
        f"every one of {_sampled(counts)} is saturated (|Delta J| > c e / a), where ahat < a strictly; the strict "
        "bound fails exactly at steps with |Delta J| <= c e / a, none of which was sampled",
        None, corrected, data,
    )


# ---------------------------------------------------------------- eqs. (18)-(20)


def _printed_taylor_rhs(sample, n, delta_0, omega_0):
    """Right-hand side of eq. (18) as printed: c n delta_0 + c^2/2 n^2 omega_0^2 (c = c(2k))."""
    c = sample.c_even
    return c * n * delta_0 + 0.5 * c * c * n * n * omega_0 * omega_0


def _corrected_taylor_rhs(sample, taylor):
    """c delta_0(k) ||beta||_1 + c^2/2 omega'(k) ||beta||_2^2 with the per-step delta_0(k), omega'(k)."""
    c = sample.c_even
    l1 = np.abs(sample.beta).sum(axis=(1, 2))
    l2sq = (sample.beta * sample.beta).sum(axis=(1, 2))
    return c * taylor.grad_inf * l1 + 0.5 * c * c * taylor.spec * l2sq


def _rounding_slack(sample, taylor):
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


def _rigour_note(taylor):
    return "omega_0 exact (constant Hessian)" if taylor.rigorous else (
        "omega_0 only estimated (" + taylor.method + ")")


def check_eq18(samples, taylors, n, N, box_c1=None) -> ClaimResult:
    """Eq. (18): |Delta J| <= c n delta_0 + c^2/2 n^2 omega_0^2 (n = dims per robot, as printed).

    ``taylors`` are the :class:`bcast.proofs_checks.taylor.TaylorData` of ``samples``;
    ``box_c1`` is ``(omega_0, CheckResult)`` of C1 on the box of all segments
    (:func:`bcast.proofs_checks.taylor.box_omega`), or a callable returning it, called
    only when needed.  With a non-constant Hessian a
    violation is a proof only if it survives with the rigorous
    ``sqrt(nN) * omega_0`` (>= the Frobenius norm) from that box.
    omega_0 is read as the largest of the Hessian norms on the segments (the
    Frobenius norm >= spectral >= largest entry), the reading most generous to
    the printed bound, so a violation is one under every reading.
    """
    violations, counts, found = [], {}, None
    worst = None
    for sample, taylor in zip(samples, taylors):
        omega = taylor.omega_frob
        with np.errstate(all="ignore"):
            rhs = _printed_taylor_rhs(sample, n, taylor.delta_0, omega)
            lhs = np.abs(sample.delta_J)
            slack = _rounding_slack(sample, taylor)
            bad = np.isfinite(lhs) & np.isfinite(rhs) & (lhs > rhs * (1 + BOUND_RTOL) + slack)
            ratio = np.where(np.isfinite(lhs) & (rhs > 0), lhs / rhs, np.nan)
        with np.errstate(all="ignore"):
            per_step = lhs > _printed_taylor_rhs(sample, n, taylor.grad_inf, omega) * (1 + BOUND_RTOL) + slack
        counts[sample.source] = {"checked": len(sample), "violated": int(bad.sum()),
                                 "violated_with_per_step_delta_0": int((per_step & np.isfinite(lhs)).sum()),
                                 "delta_0": taylor.delta_0, "omega_0_frobenius": omega,
                                 "omega_0_spectral": taylor.omega_spec, "omega_0_maxabs": taylor.omega_maxabs,
                                 "omega_0_rigorous": taylor.rigorous,
                                 "max_lhs_over_rhs": float(np.nanmax(ratio)) if np.isfinite(ratio).any() else None}
        if found is None and bad.any():
            m = int(np.argmax(bad))
            found = (sample, taylor, m, lhs[m], rhs[m])
        violations.append(int(bad.sum()))
    corrected = _check_corrected_18(samples, taylors, N, n)
    data = {"sampled": counts, "n": n, "N": N, "state_dimension_nN": n * N}
    box_omega, box_result = None, None
    if found and not found[1].rigorous and box_c1 is not None:
        # Only a violation with an estimated omega_0 needs the (costly) rigorous bound.
        box_omega, box_result = box_c1() if callable(box_c1) else box_c1
    if box_result is not None:
        data["C1_on_segment_box"] = {"verdict": box_result.verdict, "detail": box_result.detail,
                                     "omega_0_spectral_upper": box_omega}
    rigorous_found = None
    if found and not found[1].rigorous and box_omega is not None:
        upper = math.sqrt(n * N) * box_omega
        for sample in samples:
            with np.errstate(all="ignore"):
                delta_0 = _nanmax_rows([taylor.delta_0 for s, taylor in zip(samples, taylors) if s is sample])
                rhs = _printed_taylor_rhs(sample, n, delta_0, upper)
                lhs = np.abs(sample.delta_J)
                bad = np.isfinite(lhs) & (lhs > rhs * (1 + BOUND_RTOL))
            if bad.any():
                m = int(np.argmax(bad))
                rigorous_found = (sample, m, lhs[m], rhs[m], upper, delta_0)
                break
    if found:
        sample, taylor, m, lhs, rhs = found
        w = sample.row(m)
        w.update({"lhs_abs_Delta_J": float(lhs), "rhs_printed": float(rhs), "c(2k)": float(sample.c_even[m]),
                  "n": n, "delta_0": taylor.delta_0, "omega_0": taylor.omega_frob,
                  "grad_J_dot_beta": float(taylor.grad_dot_beta[m]),
                  "grad_J_inf_at_x(2k)": float(taylor.grad_inf[m])})
        why = (f"the state has dimension nN = {n * N}, not n = {n}: |grad J . beta| can reach nN delta_0 and "
               f"beta^T H beta reaches ||H|| nN, while the printed bound has n delta_0 and n^2 omega_0^2")
        if taylor.rigorous:
            return ClaimResult("eq18", "fails", "counterexample with exact delta_0 and omega_0",
                               f"{sum(violations)} sampled pairs violate the printed bound; {why}; "
                               f"{_rigour_note(taylor)}; delta_0 is the max of ||grad J(x(2k))||_inf over the visited "
                               "states, so it satisfies eq. (17) at the witness step, and omega_0 (the Frobenius "
                               "norm, the largest of the usual norms) satisfies C1; eq. (18) is claimed for every "
                               "delta_0, omega_0 satisfying (17) and C1, so this one admissible pair refutes it",
                               w, corrected, data)
        if rigorous_found:
            sample, m, lhs, rhs, upper, delta_0 = rigorous_found
            w = sample.row(m)
            w.update({"lhs_abs_Delta_J": float(lhs), "rhs_printed": float(rhs), "c(2k)": float(sample.c_even[m]),
                      "n": n, "delta_0": delta_0, "omega_0_rigorous_upper": upper})
            return ClaimResult("eq18", "fails", "counterexample with a rigorous omega_0 (interval arithmetic on a box)",
                               f"violated even with omega_0 = sqrt(nN) x C1's rigorous spectral bound on the box of "
                               f"all segments ({upper:.6g}); {why}", w, corrected, data)
        return ClaimResult("eq18", "unknown", "violation with an estimated omega_0",
                           f"{sum(violations)} sampled pairs violate the printed bound with {_rigour_note(taylor)}; "
                           "an estimated (lower) omega_0 makes the right-hand side too small, so this does not prove "
                           f"failure without a rigorous upper bound on the Hessian; {why}", w, corrected, data)
    return ClaimResult("eq18", "unknown", "sampling",
                       f"no violation among {_sampled(counts)} (delta_0 over the sampled states, omega_0 "
                       "the largest Hessian norm on the segments)", None, corrected, data)


def _nanmax_rows(values):
    values = [v for v in values if v is not None and np.isfinite(v)]
    return max(values) if values else float("nan")


def _check_corrected_18(samples, taylors, N, n):
    found = None
    total = bad_total = 0
    rigorous = all(t.rigorous for t in taylors)
    for sample, taylor in zip(samples, taylors):
        with np.errstate(all="ignore"):
            rhs = _corrected_taylor_rhs(sample, taylor)
            lhs = np.abs(sample.delta_J)
            ok = np.isfinite(lhs) & np.isfinite(rhs)
            bad = ok & (lhs > rhs * (1 + BOUND_RTOL) + _rounding_slack(sample, taylor))
        total += int(ok.sum())
        bad_total += int(bad.sum())
        if found is None and bad.any():
            m = int(np.argmax(bad))
            w = sample.row(m)
            w.update({"lhs_abs_Delta_J": float(lhs[m]), "rhs_corrected": float(rhs[m])})
            found = w
    statement = (f"if J is C^2 on the segment [x(2k), x(2k) + c beta] (C1 there), then "
                 f"|Delta J| <= c delta_0 ||beta||_1 + (c^2/2) omega_0' ||beta||_2^2 "
                 f"(= c (nN) delta_0 + (c^2/2)(nN) omega_0' for beta_ij = +-1, nN = {n * N}), with delta_0 >= "
                 "||grad J(x(2k))||_inf and omega_0' the sup of the Hessian's spectral norm on that segment (or "
                 "(nN) max|H_ij|); omega_0' is finite only where the segment avoids J's singular set (for role "
                 "assignment the Hessian is unbounded near x_i = x_j, so no global omega_0 exists: C1 fails)")
    proof = ("Taylor's theorem with the Lagrange remainder on the segment (C1 there): Delta J = c grad J . beta + "
             "(c^2/2) beta^T H(z) beta; Hoelder gives |grad J . beta| <= ||grad J||_inf ||beta||_1, and "
             "|beta^T H beta| <= ||H||_2 ||beta||_2^2")
    if found and rigorous:
        verdict, detail = "fails", f"{bad_total} of {total} pairs violate it (contradicts the proof: check the numerics)"
    elif found:
        verdict, detail = "holds", (f"{proof}. Numerically {bad_total} of {total} pairs exceed the bound evaluated with "
                                    "the estimated omega_0' (a lower estimate), consistent with the proof")
    else:
        verdict, detail = "holds", (f"{proof}. Checked with the per-step delta_0 = ||grad J(x(2k))||_inf on "
                                    f"{total} pairs: no violation"
                                    + ("" if rigorous else " (omega_0' estimated)"))
    return _corrected(statement, verdict, "proof (Taylor, Hoelder, Cauchy-Schwarz); checked on the same samples",
                      detail, witness=found)


def check_eq19(samples, taylors, n, N, e) -> ClaimResult:
    """Eq. (19): c e / |Delta J| >= e (n delta_0 + c n^2 omega_0^2 / 2)^{-1}."""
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
    corrected = _corrected(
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
            return ClaimResult("eq19", "fails", "counterexample with exact delta_0 and omega_0",
                               "eq. (19) is eq. (18) divided by |Delta J|; it fails wherever eq. (18) does",
                               w, corrected, data)
        return ClaimResult("eq19", "unknown", "violation with an estimated omega_0",
                           "violated with an estimated (lower) omega_0 only; not a proof of failure", w, corrected, data)
    return ClaimResult("eq19", "unknown", "sampling", f"no violation among {_sampled(counts)}", None, corrected, data)


def _c4_sub(c4, name):
    for sub in getattr(c4, "checks", ()):
        if sub.name == name:
            return sub
    return None


def sum_a_closed_form(gains):
    """(sum_k a(k), sum_j a(2j)) for a paired power law with exponent > 1, else None.

    sum_j a(2j) = scale * zeta(exponent, 1 + shift) (Hurwitz zeta); over all k it is twice that.
    """
    a = gains.a
    if getattr(a, "kind", None) != "paired-power-law" or a.exponent <= 1 or a.scale <= 0:
        return None
    import scipy.special

    per_pair = float(a.scale * scipy.special.zeta(a.exponent, 1.0 + a.shift))
    return 2.0 * per_pair, per_pair


def check_eq20(samples, taylors, n, N, e, c4, gains, trace_sums) -> ClaimResult:
    """Eq. (20): sum ahat(2k) >= sum c e / |Delta J| >= sum e (n delta_0 + ...)^{-1} = oo."""

    def reversed_first(sample):
        with np.errstate(all="ignore"):
            bound = sample.c * e / np.abs(sample.delta_J)
            return np.isfinite(sample.delta_J) & (sample.ahat * (1 + BOUND_RTOL) < bound)

    found, checked, violated, counts = _search(samples, reversed_first)
    sum_a = _c4_sub(c4, "sum_a_diverges")
    closed = sum_a_closed_form(gains)
    data = {"sampled": counts, "partial_sums": trace_sums}
    if closed:
        data["sum_k_a(k)"] = closed[0]
        data["sum_j_a(2j)"] = closed[1]
    # Corrected lower bound, checked on the same samples.
    c_bad = c_total = 0
    c_found = None
    for sample, taylor in zip(samples, taylors):
        with np.errstate(all="ignore"):
            l1 = np.abs(sample.beta).sum(axis=(1, 2))
            l2sq = (sample.beta * sample.beta).sum(axis=(1, 2))
            lower = np.minimum(sample.a, e / (taylor.grad_inf * l1 + 0.5 * sample.c_even * taylor.spec * l2sq))
            ok = np.isfinite(lower) & np.isfinite(sample.delta_J)
            bad = ok & (sample.ahat * (1 + BOUND_RTOL) < lower)
        c_total += int(ok.sum())
        c_bad += int(bad.sum())
        if c_found is None and bad.any():
            m = int(np.argmax(bad))
            c_found = sample.row(m)
            c_found["lower_bound"] = float(lower[m])
    sum_a_text = "unknown"
    if sum_a is not None:
        sum_a_text = f"C4's sum_a_diverges {sum_a.verdict}: {sum_a.detail}"
    conclusion = ("sum ahat = oo iff sum a = oo on realisations where sup_k delta_0(k) and sup_k omega_0'(k) are "
                  "finite (C2 and C1 on a neighbourhood of the trajectory, neither of which a simulation proves); "
                  + sum_a_text)
    c_pair = _c4_sub(c4, "c_paired")
    paired = c_pair is not None and c_pair.verdict == "holds"
    corrected = _corrected(
        "given c(2k+1) = c(2k) (C4's pairing) and J C^2 on each segment [x(2k), x(2k) + c beta]: "
        "ahat(2k) >= min(a(2k), e / (delta_0(k) ||beta||_1 + c(2k) omega_0'(k) ||beta||_2^2 / 2)) with "
        "delta_0(k) = ||grad J(x(2k))||_inf and omega_0'(k) the sup of the Hessian's spectral norm on the segment; "
        "hence, on a realisation with bounded trajectory (C2) along which delta_0(k) and omega_0'(k) stay bounded "
        "(C1 on a neighbourhood of it), sum ahat = oo iff sum a = oo; and always sum ahat <= sum a (ahat <= a)",
        "holds" if paired else "unknown",
        "proof: ahat = min(a, c e/|Delta J|) and the corrected eq. (19); checked on the same samples"
        + ("" if paired else f"; C4's c_paired is {getattr(c_pair, 'verdict', 'not reported')}, so the step "
           "c(2k+1) = c(2k) the proof uses is not established"),
        f"{c_bad} of {c_total} sampled pairs violate the lower bound"
        + ("" if all(t.rigorous for t in taylors) else " (omega_0' estimated, so a violation would not be proof)")
        + f". Conclusion: {conclusion}",
        witness=c_found,
    )
    parts = []
    witness = None
    verdict = "unknown"
    if found:
        sample, m, _ = found
        witness = _element_witness(sample, m, None, c_e_over_abs_Delta_J=sample.c[m] * e / abs(sample.delta_J[m]))
        verdict = "fails"
        parts.append(f"the first inequality is reversed at unsaturated steps: ahat = min(a, c e/|Delta J|) <= "
                     f"c e/|Delta J|, strictly when |Delta J| < c e / a ({violated} of {checked} sampled pairs)")
    else:
        parts.append(f"the first inequality holds with equality at every one of {_sampled(counts)} (all saturated)")
    if sum_a is not None and sum_a.verdict == "fails":
        verdict = "fails"
        bound = f" = {closed[0]:.6g}" if closed else ""
        parts.append(f"the conclusion sum ahat = oo is false: ahat <= a gives sum_k ahat(k) <= sum_k a(k){bound} < oo "
                     f"for every realisation (C4: {sum_a.detail})")
        if witness is None:
            witness = {"proof": "sum_k ahat(k) <= sum_k a(k) < oo", "sum_k_a(k)": closed[0] if closed else None,
                       "c4_sum_a_diverges": sum_a.to_dict()}
    elif sum_a is not None and sum_a.verdict == "holds":
        parts.append("sum a = oo (C4); divergence of sum ahat then follows from the corrected lower bound under C2, "
                     "which a simulation cannot prove")
    if not found and verdict != "fails":
        parts.append("eq. (19), used for the second inequality, is checked separately")
    return ClaimResult("eq20", verdict, "counterexample / closed form (C4)", "; ".join(parts), witness, corrected, data)


# ---------------------------------------------------------------- C4'


def check_c4prime(c4, trace_sums) -> ClaimResult:
    """(ii): C4' for ahat, derived from ahat <= a and C4's sub-checks where that is a proof."""

    def sub(name):
        s = _c4_sub(c4, name)
        return (s.verdict, s.detail) if s is not None else ("unknown", "not reported by check_c4")

    subs = []

    def add(name, verdict, detail):
        subs.append({"name": name, "verdict": verdict, "detail": detail})

    a_pos, a_pos_d = sub("a_positive")
    a_pair, _ = sub("a_paired")
    if a_pos == "holds" and a_pair == "holds":
        add("ahat_paired_positive", "holds",
            "eq. (13) defines ahat(2k) = ahat(2k+1) from one Delta J; ahat = min(a, e c/|Delta J|) > 0 since a > 0 "
            "(C4) and Delta J is finite while J is (w.p.1 on a bounded trajectory)")
    else:
        add("ahat_paired_positive", "unknown" if "fails" not in (a_pos, a_pair) else "fails",
            f"needs a(k) paired and positive: a_paired {a_pair}, a_positive {a_pos} ({a_pos_d})")
    c_pair, _ = sub("c_paired")
    c_pos, _ = sub("c_positive")
    cp = "holds" if (c_pair, c_pos) == ("holds", "holds") else ("fails" if "fails" in (c_pair, c_pos) else "unknown")
    add("c_paired_positive", cp, f"C4: c_paired {c_pair}, c_positive {c_pos}")
    a0, a0_d = sub("a_to_zero")
    add("ahat_to_zero", "holds" if a0 == "holds" else "unknown",
        "0 < ahat <= a and a -> 0 (C4)" if a0 == "holds" else f"a -> 0 is {a0} ({a0_d}); ahat <= a alone decides nothing")
    c0, c0_d = sub("c_to_zero")
    add("c_to_zero", c0, c0_d)
    r, r_d = sub("sum_a_over_c_sq_converges")
    add("sum_ahat_sq_over_c_sq_converges", "holds" if r == "holds" else "unknown",
        "ahat^2/c^2 <= a^2/c^2 and sum (a/c)^2 < oo (C4)" if r == "holds"
        else f"C4's sum (a/c)^2 < oo is {r} ({r_d}); ahat <= a alone decides nothing")
    s, s_d = sub("sum_a_diverges")
    if s == "fails":
        add("sum_ahat_diverges", "fails",
            f"sum ahat <= sum a < oo for every realisation (ahat <= a; C4: {s_d})")
    elif s == "holds":
        add("sum_ahat_diverges", "unknown",
            "sum a = oo (C4); sum ahat = oo needs the lower bound ahat >= min(a, e/(delta_0 ||beta||_1 + ...)) with "
            "delta_0, omega_0' finite, i.e. a bounded trajectory (C2), which simulation cannot prove; partial sums in data")
    else:
        add("sum_ahat_diverges", "unknown", f"C4's sum a = oo is {s} ({s_d})")
    verdicts = [x["verdict"] for x in subs]
    verdict = "fails" if "fails" in verdicts else ("holds" if all(v == "holds" for v in verdicts) else "unknown")
    failed = [x["name"] for x in subs if x["verdict"] == "fails"]
    unknown = [x["name"] for x in subs if x["verdict"] == "unknown"]
    detail = "; ".join(filter(None, [f"fails: {', '.join(failed)}" if failed else "",
                                     f"unknown: {', '.join(unknown)}" if unknown else "",
                                     "all sub-checks hold" if verdict == "holds" else ""]))
    witness = None
    if failed:
        witness = {"sub_checks": [x for x in subs if x["verdict"] == "fails"]}
    return ClaimResult("C4prime", verdict, "derived from ahat <= a and C4's sub-checks", detail, witness, None,
                       {"sub_checks": subs, "partial_sums": trace_sums})


# ---------------------------------------------------------------- (3A)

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


def check_eq3a(task, perturbation, states, rng, c_values=EQ3A_C_VALUES) -> ClaimResult:
    """(3A): E[(Delta J / c) beta^{-1} | x] = grad J(x) + O(c), estimated at fixed states."""
    import scipy.special

    N, n = task.N, task.n
    m = N * n
    states = [np.asarray(s, dtype=float) for s in states if np.isfinite(s).all()]
    exact = perturbation.name == "bernoulli" and 2**m <= EXACT_ENUMERATION_MAX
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
            verdict_fail = {"state": _floats(x), "grad_J": _floats(grad), "c": c_values[-1],
                            "mean_d": _floats(mean), "bias_by_c": dict(zip(map(str, c_values), biases))}
    method = ("exact enumeration of all 2^(nN) Bernoulli sign patterns" if exact else
              f"Monte Carlo, {draws} draws per (state, c), 95% familywise intervals (Bonferroni z = {z:.3g})")
    data = {"method": method, "c_values": list(c_values), "states": [_floats(s) for s in states], "rows": rows}
    if perturbation.name in ("uniform", "normal") and states:
        # E|1/beta_ij| = oo: the density is positive at 0, so E|d_ij| = oo unless Delta J vanishes at beta_ij = 0.
        x = states[0]
        c = c_values[0]
        beta = perturbation.sample(rng, (1, N, n))
        beta[0, 0, 0] = 0.0
        with np.errstate(all="ignore"):
            dJ0 = float(task.cost(x[None] + c * beta)[0] - task.cost(x[None])[0])
        if dJ0 != 0 and math.isfinite(dJ0):
            return ClaimResult(
                "eq3A", "fails", "proof of non-existence with a witness",
                f"{perturbation.name} beta has a density positive at 0, so E|beta^-1| = oo; at the witness Delta J "
                "stays away from 0 on a neighbourhood of beta (J continuous), hence E|d_11| >= "
                "int m/(c|b|) p(b) db = oo: the mean in (3A) does not exist",
                {"x": _floats(x), "c": c, "beta_with_beta_11_zero": _floats(beta[0]), "Delta_J": dJ0},
                None, data)
    if verdict_fail:
        return ClaimResult("eq3A", "fails", method,
                           "the confidence interval excludes grad J at the smallest c and the bias does not shrink with c",
                           verdict_fail, None, data)
    return ClaimResult(
        "eq3A", "unknown", method,
        "(3A) is asymptotic (c -> 0); the mean of d = (Delta J/c) beta^{-1} was computed at "
        f"{len(states)} states for c in {list(c_values)}: largest relative bias per c "
        + ", ".join(f"c={c}: {max(r['relative_bias'] for r in rows if r['c'] == c):.3g}" for c in c_values)
        + ("" if exact else "; intervals are Monte Carlo"), None, None, data)


# ---------------------------------------------------------------- saturation bound


def check_saturation_bound(samples, e, n) -> ClaimResult:
    """||gamma(d_i)||_inf <= e (so ||gamma(d_i)||_2 <= e sqrt(n)); ||u_i(2k+1)||_inf <= c ||beta_i||_inf + e."""
    eps = np.finfo(float).eps

    def violation(sample):
        with np.errstate(all="ignore"):
            g = gamma(sample.d, e)
            bad = ~(np.abs(g) <= e)  # NaN counts as a violation
            bad |= ~(np.sqrt((g * g).sum(axis=-1, keepdims=True)) <= e * math.sqrt(n) * (1 + BOUND_RTOL))
            if sample.u_odd is not None:
                limit = sample.c_even[:, None, None] * np.abs(sample.beta).max(axis=-1, keepdims=True) + e
                slack = 4 * eps * (limit + np.abs(sample.c_even[:, None, None] * sample.beta))
                applied = -(sample.u_odd + sample.c_even[:, None, None] * sample.beta)
                bad |= ~(np.abs(applied) <= e + slack)
                bad |= ~(np.abs(sample.u_odd).max(axis=-1, keepdims=True) <= limit + slack)
            if sample.x_next is not None and sample.x_odd is not None:
                step = sample.x_next - sample.x_odd
                limit = sample.c_even[:, None, None] * np.abs(sample.beta).max(axis=-1, keepdims=True) + e
                slack = POSITION_ULPS * eps * np.maximum(np.abs(sample.x_next), np.abs(sample.x_odd))
                bad |= ~(np.abs(step) <= limit + slack)
        return np.broadcast_to(bad, sample.d.shape)

    found, checked, violated, counts = _search(samples, violation)
    data = {"sampled": counts}
    if found:
        sample, m, el = found
        return ClaimResult("saturation_bound", "fails", "sampled counterexample",
                           f"{violated} of {checked} pairs violate the bound (non-finite d?)",
                           _element_witness(sample, m, el, u_odd=None if sample.u_odd is None else sample.u_odd[m],
                                            gamma_d=gamma(sample.d[m], e)), None, data)
    return ClaimResult(
        "saturation_bound", "holds", "proof from the definition of gamma; checked on the samples",
        "each element of gamma(d) is sign(d_ij) min(|d_ij|, e), of size <= e (for real d), so "
        "||gamma(d_i)||_inf <= e and ||gamma(d_i)||_2 <= e sqrt(n); u_i(2k+1) = -xi_i2 - gamma(d_i) = "
        "-c beta_i - gamma(d_i) gives ||u_i||_inf <= c ||beta_i||_inf + e (triangle inequality). "
        f"No violation among {_sampled(counts)} (controller outputs and x(2k+2) - x(2k+1) of the trajectory)",
        None, None, data)


# ---------------------------------------------------------------- partial sums of ahat


def partial_sums(trace) -> dict:
    """Per run: sum_j ahat(2j) and sum_j a(2j) over the executed pairs, at a few checkpoints."""
    P = trace.pairs
    if P == 0:
        return {"checkpoints": [], "runs": []}
    points = sorted({max(1, P // 8), max(1, P // 4), max(1, P // 2), P})
    out = []
    for r in range(trace.runs):
        alive = trace.alive[r]
        ahat = np.where(alive, trace.ahat[r], 0.0)
        cum_ahat = np.cumsum(ahat)
        cum_a = np.cumsum(np.where(alive, trace.a, 0.0))
        out.append({
            "run": r,
            "sum_ahat": [float(cum_ahat[p - 1]) for p in points],
            "sum_a": [float(cum_a[p - 1]) for p in points],
            "ratio": [float(cum_ahat[p - 1] / cum_a[p - 1]) if cum_a[p - 1] > 0 else None for p in points],
            "pairs_executed": int(alive.sum()),
        })
    return {"checkpoints_pairs": points, "checkpoints_k": [2 * p for p in points], "runs": out}


def check_ahat_sum_diverges(trace, c4, gains) -> ClaimResult:
    """Partial sums of ahat along the trajectories against sum a (C4)."""
    sums = partial_sums(trace)
    sum_a = _c4_sub(c4, "sum_a_diverges")
    closed = sum_a_closed_form(gains)
    data = {"partial_sums": sums}
    if closed:
        data["sum_k_a(k)_closed_form"] = closed[0]
        data["sum_j_a(2j)_closed_form"] = closed[1]
        if sums["runs"]:
            last = sums["runs"][0]["sum_a"][-1]
            data["tail_sum_j_a(2j)_after_horizon"] = closed[1] - last
    final = [r["sum_ahat"][-1] for r in sums["runs"]] if sums["runs"] else []
    ratios = [r["ratio"][-1] for r in sums["runs"]] if sums["runs"] else []
    if sum_a is not None and sum_a.verdict == "fails":
        bound = f"{closed[1]:.6g} per pair (sum_k: {closed[0]:.6g})" if closed else "a finite value"
        return ClaimResult(
            "ahat_sum_diverges", "fails", "proof: ahat <= a and C4's closed form",
            f"sum_j ahat(2j) <= sum_j a(2j) = {bound} < oo for every realisation ({sum_a.detail}); simulated "
            f"partial sums sum_j ahat(2j) after {trace.pairs} pairs: {', '.join(f'{v:.4g}' for v in final)}",
            {"proof": "sum ahat <= sum a < oo", "sum_j_a(2j)": closed[1] if closed else None,
             "sum_j_ahat(2j)_simulated": final}, None, data)
    what = (f"sum a = oo by C4 ({sum_a.detail})" if sum_a is not None and sum_a.verdict == "holds"
            else "C4's sum a = oo is undecided")
    return ClaimResult(
        "ahat_sum_diverges", "unknown", "partial sums along simulated trajectories",
        f"{what}; a simulation cannot prove divergence. After {trace.pairs} pairs sum_j ahat(2j) = "
        f"{', '.join(f'{v:.4g}' for v in final)} per run, ratio to sum_j a(2j) = "
        f"{', '.join('n/a' if v is None else f'{v:.3g}' for v in ratios)}", None, None, data)


# ---------------------------------------------------------------- instability


#: Pairs of steps reported before a divergence.
HISTORY_PAIRS = 6


def _divergence_report(tr):
    runs = []
    for r in range(tr.runs):
        k_div = int(tr.divergence_step[r])
        entry = {"run": r, "diverged": k_div >= 0, "divergence_step": k_div if k_div >= 0 else None}
        alive = np.flatnonzero(tr.alive[r])
        if alive.size:
            j = int(alive[-1]) if k_div >= 0 else int(np.nanargmax(np.abs(tr.delta_J[r])))
            entry.update({
                "pair_k": int(2 * j), "abs_Delta_J": float(abs(tr.delta_J[r, j])),
                "max_abs_d": float(np.nanmax(np.abs(tr.d[r, j]))), "a": float(tr.a[j]), "c": float(tr.c[j]),
                "max_abs_x_next": float(np.nanmax(np.abs(tr.x_even[r, j + 1]))) if np.isfinite(
                    tr.x_even[r, j + 1]).any() else None,
            })
        finite = tr.cost[r][np.isfinite(tr.cost[r])]
        entry["last_finite_J"] = float(finite[-1]) if finite.size else None
        if k_div >= 0:
            history = []
            for j in alive[:HISTORY_PAIRS]:
                history.append({"k": int(2 * j), "abs_Delta_J": float(abs(tr.delta_J[r, j])),
                                "max_abs_d": float(np.nanmax(np.abs(tr.d[r, j]))),
                                "max_abs_x(2k)": float(np.nanmax(np.abs(tr.x_even[r, j])))})
            entry["history"] = history
        runs.append(entry)
    return runs


INSTABILITY_CLAIM = (
    "the paper (Introduction; Section 2, Fig. 4): with the standard controller (eq. (4)) 'there is a possibility "
    "that the deterministic input becomes too large to execute and numerically diverges'. Checked as the "
    "existential statement P(max_ij |x_ij(k)| > bound for some k) > 0 for this task, x(0), gains and perturbation "
    "(bound = the divergence rule of sim)"
)


def check_instability(standard, modified, e, task=None, gains=None, perturbation=None) -> ClaimResult:
    """The paper's instability claim for the standard controller (eq. (4)), with the modified one (eq. (7)) on the
    same draws beside it.

    The claim is existential ("there is a possibility ... diverges"), so one verified divergent realisation of
    positive probability proves it: ``holds`` when a standard run left the bound, the perturbation is Bernoulli
    (the run up to step k is fixed by finitely many signs, a pattern of probability 2^(-nN m) > 0), and the run
    re-computed in interval arithmetic from x(0) and the recorded signs leaves the bound too
    (:func:`verify_standard_divergence`).  A float-only divergence, or one under a continuous perturbation
    (a single realisation has probability 0), stays ``unknown``.  The contrast -- the modified controller
    bounded on the same draws -- is a universal statement over realisations (C2) and is only sampled; it is
    reported as ``data["modified_bounded"]`` and never upgrades the verdict.  If the modified controller
    diverges, the paper's contrast (Figs. 4, 7) fails and the claim is reported ``fails`` with that witness.
    """
    std, mod = _divergence_report(standard), _divergence_report(modified)
    iters = int(standard.cost.shape[1] - 1)
    data = {"claim": INSTABILITY_CLAIM, "standard": std, "modified": mod, "iters": iters}
    n_std = sum(r["diverged"] for r in std)
    n_mod = sum(r["diverged"] for r in mod)
    R = len(std)
    data["modified_bounded"] = {
        "verdict": "fails" if n_mod else "unknown",
        "statement": "the modified controller stays bounded on the same draws (for every realisation: C2)",
        "detail": (f"diverged in {n_mod} of {R} runs" if n_mod else
                   f"bounded in {R} runs of {iters} steps (a sample; cannot prove boundedness for all k)"),
    }
    if n_mod:
        w = next(r for r in mod if r["diverged"])
        return ClaimResult("instability", "fails", "simulation (same seed for both controllers)",
                           f"the modified controller diverged in {n_mod} of {R} runs, so the paper's contrast "
                           "(standard diverges, modified does not) fails", w, None, data)
    if not n_std:
        return ClaimResult("instability", "unknown", "simulation (same seed for both controllers)",
                           f"neither controller diverged in {R} runs of {iters} steps; a sample cannot refute "
                           "an existential claim, nor prove it", None, None, data)
    first = next(r for r in std if r["diverged"])
    steps = "; ".join(
        f"step k={h['k']}: max|x(k)| = {h['max_abs_x(2k)']:.3g}, |Delta J| = {h['abs_Delta_J']:.3g}, "
        f"max|d| = {h['max_abs_d']:.3g}" for h in first.get("history", []))  # h["k"] = 2j, the even step
    why = (f"d = a (Delta J/c) beta^-1 is unlimited in eq. (4): {steps}; the last with a = "
           f"{first.get('a', float('nan')):.3g}, c = {first.get('c', float('nan')):.3g}")
    contrast = (f"the modified controller on the same draws stayed bounded in {R} runs of {iters} steps, its "
                f"deterministic step limited to ||gamma(d)||_inf <= e = {e:g} (a sample, not a proof: C2)")
    k_div = int(first["divergence_step"])
    r = int(first["run"])
    m = (k_div + 1) // 2  # even draws beta(0), ..., beta(2(m-1)) fix the run up to step k_div
    betas = standard.beta[r, :m]
    witness = {"standard_first_divergence": first, "run": r, "k": k_div,
               "x(0)": _floats(standard.x_even[r, 0]), "beta(2j), j < m": _floats(betas)}
    name = getattr(perturbation, "name", None)
    check = None
    if task is not None and gains is not None and name == "bernoulli" and np.isfinite(betas).all():
        check = verify_standard_divergence(task, gains, standard.x_even[r, 0], betas, k_div,
                                           standard.config.get("bound", DEFAULT_BOUND))
        witness["interval_check"] = check
    base = f"standard controller diverged in {n_std} of {R} runs (first at k = {k_div}; {why}); {contrast}"
    if check is not None and check["verified"]:
        m_signs = m * standard.beta.shape[2] * standard.beta.shape[3]
        return ClaimResult(
            "instability", "holds", "witness of an existential claim, re-verified in interval arithmetic",
            f"Claim: {INSTABILITY_CLAIM}. Proof: run {r} is fixed up to step {k_div} by x(0), the gains and the "
            f"{m_signs} Bernoulli signs of beta(0..{2 * (m - 1)}), a pattern of probability 2^-{m_signs} > 0; "
            f"recomputed in {INTERVAL_PRECISION}-bit interval arithmetic from those numbers, max|x({k_div})| >= "
            f"{check['lower_bound_max_abs_x(k)']:.6g} > bound {check['bound']:g}, so P(divergence by step "
            f"{k_div}) >= 2^-{m_signs} > 0. This proves the possibility the paper claims, not that every run "
            f"diverges (observed: {base}).", witness, None, data)
    reason = ("the perturbation is continuous, so a single realisation has probability 0 (a proof would need an "
              "open set of draws)" if name not in (None, "bernoulli") else
              (f"the interval re-check did not confirm it: {check['reason']}" if check is not None else
               "not re-checked in interval arithmetic"))
    return ClaimResult("instability", "unknown", "simulation (same seed for both controllers)",
                       f"Claim: {INSTABILITY_CLAIM}. Observed: {base}. Not a proof: {reason}",
                       witness, None, data)


# ---------------------------------------------------------------- instability: rigorous re-check of a witness

#: Working precision (bits) of the interval re-computation of a divergent run.
INTERVAL_PRECISION = 113


def _iv_hull(*values):
    from mpmath import iv

    parts = [iv.mpf(v) if not isinstance(v, type(iv.mpf(0))) else v for v in values]
    return iv.mpf([min(p.a for p in parts), max(p.b for p in parts)])


def _iv_gain(schedule, k):
    """An interval containing schedule(k) for the exact printed numbers and their floats (paired power law or
    constant), else None."""
    from fractions import Fraction

    from mpmath import iv

    def number(key):
        exact = getattr(schedule, "exact", {}).get(key)
        as_float = iv.mpf(float(getattr(schedule, key)))
        if isinstance(exact, Fraction):
            return _iv_hull(as_float, iv.mpf(exact.numerator) / iv.mpf(exact.denominator))
        return as_float

    kind = getattr(schedule, "kind", None)
    if kind == "paired-power-law":
        base = iv.mpf(int(k) // 2 + 1) + number("shift")
        return number("scale") / iv.exp(number("exponent") * iv.log(base))
    if kind == "constant" and hasattr(schedule, "value"):
        return iv.mpf(float(schedule.value))
    return None


def verify_standard_divergence(task, gains, x0, betas, divergence_step, bound):
    """Re-run the standard controller (eqs. (3)-(4)) in interval arithmetic from x0 with the recorded beta(2j).

    ``betas`` (m, N, n) are beta(0), beta(2), ...; returns ``{"verified": bool, "reason": str, ...}``:
    verified when the enclosure of max_ij |x_ij(k)| at ``divergence_step`` lies entirely above ``bound``, so
    the exact-arithmetic run (not just its floating-point image) leaves the bound there.
    """
    from mpmath import iv

    from bcast.theory.intervals import IntervalProgram, Unresolved

    K = int(divergence_step)
    betas = np.asarray(betas, dtype=float)
    if not np.all(np.abs(betas) == 1.0):
        return {"verified": False, "reason": "interval re-check implemented for beta_ij = +-1 only"}
    program = IntervalProgram([task.expr], task.symbols)
    N, n = task.N, task.n
    old = iv.prec
    iv.prec = INTERVAL_PRECISION
    try:
        def cost(x):
            env = {s: x[i] for i, s in enumerate(program.symbols)}
            for symbol, sub in program.replacements:
                env[symbol] = program._eval(sub, env)
            return program._eval(program.outputs[0], env)

        x = [iv.mpf(float(v)) for v in np.asarray(x0, dtype=float).ravel()]
        y_stored, beta, c_beta = None, None, None
        for k in range(K):
            a_k, c_k = _iv_gain(gains.a, k), _iv_gain(gains.c, k)
            if a_k is None or c_k is None:
                return {"verified": False, "reason": "interval gains implemented for paired power laws only"}
            if k % 2 == 0:
                beta = betas[k // 2].ravel()
                c_beta = [c_k * float(b) for b in beta]
                y_stored = cost(x)
                x = [xi + u for xi, u in zip(x, c_beta)]
            else:
                delta_J = cost(x) - y_stored
                x = [xi - cb - a_k * (delta_J / c_k) / float(b) for xi, cb, b in zip(x, c_beta, beta)]
        lower = max(min(abs(v.a), abs(v.b)) if not (v.a <= 0 <= v.b) else iv.mpf(0) for v in x)
        lower = float(lower.a) if hasattr(lower, "a") else float(lower)
        width = max(float(v.delta) for v in x)
        verified = lower > bound
        return {"verified": bool(verified), "k": K, "lower_bound_max_abs_x(k)": lower,
                "largest_enclosure_width": width, "bound": float(bound), "precision_bits": INTERVAL_PRECISION,
                "reason": ("interval enclosure of max|x(k)| lies above the bound" if verified else
                           "the enclosure of max|x(k)| does not exceed the bound (the float run may have "
                           "diverged through overflow of J only)")}
    except (Unresolved, ValueError, ZeroDivisionError, ArithmeticError, TypeError) as exc:
        return {"verified": False, "reason": f"interval evaluation unresolved: {exc}"}
    finally:
        iv.prec = old
