"""What the claim modules share: the :class:`Claim` spec, tolerances, the sample search and witnesses.

Symbols: N robots, n dimensions per robot (the paper's n), beta = beta(2k),
c = c(2k) = c(2k+1), a = a(2k+1), D = |Delta J|.
"""
from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from bcast.jsonio import to_jsonable
from bcast.theory.verdicts import Verdict

__all__ = ["Claim", "EQUALITY_RTOL", "BOUND_RTOL", "corrected", "finite_rows", "search", "element_witness",
           "sampled", "is_unit", "rel_diff", "inv", "col", "pointwise_claim", "c4_sub",
           "sum_a_closed_form"]

#: Two float evaluations of the same real number through a handful of
#: roundings agree to this relative difference (a few ulps, with margin).
EQUALITY_RTOL = 1e-12
#: An inequality counts as violated only beyond this relative margin.
BOUND_RTOL = 1e-12


class Claim(NamedTuple):
    """One claim of the proof of Theorem 1 (an entry of :data:`bcast.proofs_checks.claims.CLAIMS`).

    ``name`` (the registry key and the Verdict's name), ``where`` (its place in the paper),
    ``statement`` (the claim as printed) and ``check(evidence) -> Verdict``, which reads a
    :class:`bcast.proofs_checks.evidence.ProofEvidence` and returns the claim's verdict with
    ``statement`` set and, where the printed claim fails, the corrected statement's own Verdict
    in ``corrected``.
    """

    name: str
    where: str
    statement: str
    check: Callable


def corrected(name, statement, verdict, method, detail, witness=None, **data) -> Verdict:
    """The corrected statement of claim ``name`` as its own Verdict (``name + "_corrected"``)."""
    return Verdict(name=f"{name}_corrected", verdict=verdict, method=method, detail=detail, witness=witness,
                   statement=statement, data=data)


# ---------------------------------------------------------------- the sample search


def finite_rows(sample) -> np.ndarray:
    with np.errstate(all="ignore"):
        return np.isfinite(sample.delta_J) & np.isfinite(sample.d).all(axis=(1, 2)) & np.isfinite(sample.x).all(axis=(1, 2))


def search(samples, violation):
    """First violation over ``samples`` (trajectory first): ``violation(sample) -> bool (M,) or (M, N, n)``.

    Returns (witness_or_None, checked_rows, violated_rows, per-source counts); the witness is
    ``(sample, row, (i, j) or None)``.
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


def element_witness(sample, m, element, **numbers):
    """Row ``m`` of ``sample`` (:meth:`StepSample.row`), the element (i, j) 1-based, and ``numbers``."""
    w = sample.row(m)
    if element is not None:
        i, j = element
        w["robot_i"] = i + 1
        w["coordinate_j"] = j + 1
        w["beta_ij"] = float(sample.beta[m, i, j])
        w["d_ij"] = float(sample.d[m, i, j])
    for key, value in numbers.items():
        w[key] = (to_jsonable(value) if isinstance(value, np.ndarray)
                  else (float(value) if value is not None else None))
    return w


def sampled(counts) -> str:
    parts = [f"{v['checked']} {src} pairs" for src, v in counts.items()]
    return " and ".join(parts) if parts else "no pairs"


def is_unit(perturbation) -> bool:
    return getattr(perturbation, "name", None) == "bernoulli"


# ---------------------------------------------------------------- elementwise arithmetic


def rel_diff(lhs, rhs):
    with np.errstate(all="ignore"):
        scale = np.maximum(np.maximum(np.abs(lhs), np.abs(rhs)), np.finfo(float).tiny)
        return np.abs(lhs - rhs) / scale


def inv(beta):
    with np.errstate(all="ignore"):
        return 1.0 / beta


def col(v):
    return np.asarray(v, dtype=float)[:, None, None]


# ---------------------------------------------------------------- eqs. (15), (16): printed vs elementwise


def pointwise_claim(name, statement, evidence, *, printed, corrected_fn, proof_unit, proof_general,
                    corrected_statement, why_fails, what, mask=None) -> Verdict:
    """Shared body of eqs. (15), (16): printed lhs = rhs versus its elementwise correction."""
    samples, perturbation = evidence.samples, evidence.perturbation

    def violation_of(fn):
        def violation(sample):
            ok = finite_rows(sample)[:, None, None]
            if mask is not None:
                ok = ok & mask(sample)
            lhs, rhs = fn(sample)
            return ok & (rel_diff(lhs, rhs) > EQUALITY_RTOL)

        return violation

    found, checked, violated, counts = search(samples, violation_of(printed))
    c_found, _, c_violated, _ = search(samples, violation_of(corrected_fn))
    fixed = corrected(
        name, corrected_statement,
        "holds" if proof_general and not c_found else ("fails" if c_found else "unknown"),
        "sympy case analysis for a free |beta_ij| = b > 0; checked on the same samples",
        f"proved for every perturbation with beta_ij != 0; {c_violated} of {checked} sampled pairs violate it",
        witness=None if not c_found else element_witness(*c_found),
        certificate=proof_general,
    )
    data = {"sampled": counts, "holds_for": "perturbations with |beta_ij| = 1 (Bernoulli, eq. (9))"}
    if found:
        sample, m, el = found
        lhs, rhs = printed(sample)
        i, j = el
        return Verdict(name, "fails", "sampled counterexample", f"{why_fails}: {violated} of {checked} sampled pairs differ",
                       witness=element_witness(sample, m, el, lhs_ij=lhs[m, i, j], rhs_ij=rhs[m, i, j]),
                       corrected=fixed, statement=statement, data=data)
    if is_unit(perturbation) and proof_unit:
        return Verdict(name, "holds", "sympy case analysis (exhaustive) for |beta_ij| = 1",
                       f"{what}; all cases simplify to 0 for beta_ij = +-1; {checked} sampled pairs agree",
                       witness={"certificate": proof_unit}, statement=statement, data=data)
    return Verdict(name, "unknown", "sampling",
                   f"no difference among {sampled(counts)}; the case proof needs |beta_ij| = 1",
                   corrected=fixed, statement=statement, data=data)


# ---------------------------------------------------------------- C4 and the sums of a


def c4_sub(c4, name):
    """C4's sub-check ``name``, or None."""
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
