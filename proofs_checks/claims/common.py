"""What the claim modules share: the :class:`Claim` spec, tolerances, the sample search and witnesses.

Symbols: N robots, n dimensions per robot (the paper's n), beta = beta(2k),
c = c(2k) = c(2k+1), a = a(2k+1), D = |Delta J|.
"""
from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from bcast.jsonio import to_jsonable
from bcast.proofs_checks.certify import Undecided, precision
from bcast.theory.verdicts import Verdict

__all__ = ["Claim", "EQUALITY_RTOL", "BOUND_RTOL", "MAX_CANDIDATES", "corrected", "finite_rows", "search",
           "certified_search", "Certified", "equality_verifier", "element_witness", "without_float_candidate",
           "sampled", "is_unit", "rel_diff", "inv", "col", "pointwise_claim", "derived_sum_verification",
           "sum_a_finite_for_ahat", "sum_a_closed_form"]

#: Two float evaluations of the same real number through a handful of
#: roundings agree to this relative difference (a few ulps, with margin).
EQUALITY_RTOL = 1e-12
#: An inequality counts as violated only beyond this relative margin.
BOUND_RTOL = 1e-12
#: Float candidates (first ones, trajectory first) re-verified per claim before giving up.
MAX_CANDIDATES = 8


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


def _scan(samples, violation):
    """The float search over ``samples``: ([(sample, bad, rows)] for the non-empty ones, checked rows,
    violated rows, per-source counts); ``bad`` is ``violation(sample)``, ``rows`` its per-row any."""
    scanned, checked, violated, counts = [], 0, 0, {}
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
        scanned.append((sample, bad, rows))
    return scanned, checked, violated, counts


def search(samples, violation):
    """First violation over ``samples`` (trajectory first): ``violation(sample) -> bool (M,) or (M, N, n)``.

    Returns (witness_or_None, checked_rows, violated_rows, per-source counts); the witness is
    ``(sample, row, (i, j) or None)``.
    """
    scanned, checked, violated, counts = _scan(samples, violation)
    for sample, bad, rows in scanned:
        if rows.any():
            m = int(np.argmax(rows))
            element = None
            if bad.ndim == 3:
                i, j = np.unravel_index(int(np.argmax(bad[m])), bad[m].shape)
                element = (int(i), int(j))
            return (sample, m, element), checked, violated, counts
    return None, checked, violated, counts


class Certified(NamedTuple):
    """The float search and the exact re-verification of its first candidates (:func:`certified_search`).

    ``found``: ``(sample, row, (i, j) or None, verification)`` of the first candidate verified
    exactly or rigorously, else None.  ``checked``, ``violated``, ``counts``: the float search
    (as :func:`search`).  ``first``: the first float candidate ``(sample, row, element)`` (None
    without one); ``tried`` candidates were re-verified, ``artefacts`` of them are no violation
    in exact arithmetic (rounding), ``undecided`` could not be decided (``reasons``).
    """

    found: tuple | None
    checked: int
    violated: int
    counts: dict
    first: tuple | None
    tried: int
    artefacts: int
    undecided: int
    reasons: tuple

    def float_note(self, what="violate it") -> str:
        """What floating point saw and what the re-verification made of it."""
        if not self.violated:
            return f"no sampled pair of {self.checked} {what} in floating point"
        text = f"{self.violated} of {self.checked} sampled pairs {what} in floating point"
        if self.found is not None:
            return text + f"; the witness is candidate {self.tried} re-verified at exact inputs"
        parts = []
        if self.artefacts:
            parts.append(f"{self.artefacts} are no violation in exact arithmetic (rounding artefacts)")
        if self.undecided:
            parts.append(f"{self.undecided} could not be decided ({'; '.join(self.reasons)})")
        return text + f"; none of the {self.tried} re-verified is a violation: " + ", ".join(parts)


def certified_search(samples, violation, verify, model, limit=MAX_CANDIDATES) -> Certified:
    """Float search for violations, then exact re-verification of the first ``limit`` candidates.

    ``violation(sample) -> bool (M,) or (M, N, n)`` is the float search (floats may search);
    ``verify(pair, element) -> dict or None`` re-evaluates the claim at the candidate's
    :class:`bcast.proofs_checks.certify.ExactPair` (``model.pair(sample, row)``): the
    ``verification`` dict when the violation is certain, None when exact arithmetic shows
    there is none; it raises :class:`bcast.proofs_checks.certify.Undecided` when it cannot
    decide.  Candidates go row by row (trajectory first), every flagged element of a row in order.
    """
    candidates = []
    scanned, checked, violated, counts = _scan(samples, violation)
    for sample, bad, rows in scanned:
        mine = []  # up to ``limit`` candidates per sample, so drawn pairs get their turn
        for m in np.flatnonzero(rows)[:limit]:
            elements = [None] if bad.ndim == 1 else [(int(i), int(j)) for i, j in np.argwhere(bad[m])]
            mine += [(sample, int(m), element) for element in elements]
        candidates += mine[:limit]
    found, artefacts, undecided, reasons, tried = None, 0, 0, [], 0
    with precision():
        for sample, m, element in candidates:
            tried += 1
            try:
                result = verify(model.pair(sample, m), element)
            except Undecided as exc:
                undecided += 1
                if str(exc) not in reasons:
                    reasons.append(str(exc))
                continue
            if result is None:
                artefacts += 1
                continue
            found = (sample, m, element, result)
            break
    return Certified(found, checked, violated, counts, candidates[0] if candidates else None, tried, artefacts,
                     undecided, tuple(reasons[:3]))


def without_float_candidate(data) -> dict:
    """``data`` without its ``float_candidate`` (once a verified witness replaces it)."""
    return {key: value for key, value in data.items() if key != "float_candidate"}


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


def equality_verifier(sides, premise=None):
    """``verify(pair, element)`` for an identity lhs = rhs at one element (see :func:`certified_search`).

    ``sides(pair, element) -> (lhs, rhs)`` as :class:`bcast.proofs_checks.certify.Real` s; ``premise``
    (decided, or None) restricts the identity to its case (e.g. eq. (16)'s saturated branch).
    """
    from bcast.proofs_checks.certify import differ, verification

    def verify(pair, element):
        if premise is not None and not premise(pair, element):
            return None  # outside the case the identity is claimed for
        lhs, rhs = sides(pair, element)
        if not differ(lhs, rhs):
            return None
        return verification(pair, "lhs != rhs at element (i, j)", lhs=lhs, rhs=rhs)

    return verify


def pointwise_claim(name, statement, evidence, *, printed, corrected_fn, exact_printed, exact_corrected,
                    proof_unit, proof_general, corrected_statement, why_fails, what, mask=None,
                    exact_mask=None) -> Verdict:
    """Shared body of eqs. (15), (16): printed lhs = rhs versus its elementwise correction.

    ``printed``/``corrected_fn`` are the float sides (the search), ``exact_printed``/``exact_corrected``
    the same sides at an :class:`bcast.proofs_checks.certify.ExactPair` (the re-verification);
    ``mask``/``exact_mask`` the case the identity is claimed for, in floats and decided exactly.
    """
    samples, perturbation, model = evidence.samples, evidence.perturbation, evidence.exact

    def violation_of(fn):
        def violation(sample):
            ok = finite_rows(sample)[:, None, None]
            if mask is not None:
                ok = ok & mask(sample)
            lhs, rhs = fn(sample)
            return ok & (rel_diff(lhs, rhs) > EQUALITY_RTOL)

        return violation

    printed_search = certified_search(samples, violation_of(printed), equality_verifier(exact_printed, exact_mask),
                                      model)
    corrected_search = certified_search(samples, violation_of(corrected_fn),
                                        equality_verifier(exact_corrected, exact_mask), model)
    c_found, checked = corrected_search.found, printed_search.checked
    fixed = corrected(
        name, corrected_statement,
        "fails" if c_found else ("holds" if proof_general else "unknown"),
        "sympy case analysis for a free |beta_ij| = b > 0; checked on the same samples",
        f"proved for every perturbation with beta_ij != 0; {corrected_search.float_note()}",
        witness=None if not c_found else {**element_witness(*c_found[:3]), "verification": c_found[3]},
        certificate=proof_general,
    )
    data = {"sampled": printed_search.counts, "holds_for": "perturbations with |beta_ij| = 1 (Bernoulli, eq. (9))"}
    found = printed_search.found
    if found:
        sample, m, el, check = found
        lhs, rhs = printed(sample)
        i, j = el
        return Verdict(name, "fails", "counterexample, re-verified at exact inputs",
                       f"{why_fails}: {printed_search.float_note('differ')}",
                       witness={**element_witness(sample, m, el, lhs_ij=lhs[m, i, j], rhs_ij=rhs[m, i, j]),
                                "verification": check},
                       corrected=fixed, statement=statement, data=data)
    if is_unit(perturbation) and proof_unit:
        return Verdict(name, "holds", "sympy case analysis (exhaustive) for |beta_ij| = 1",
                       f"{what}; all cases simplify to 0 for beta_ij = +-1; "
                       + (f"{checked} sampled pairs agree" if not printed_search.violated
                          else printed_search.float_note("differ")),
                       witness={"certificate": proof_unit}, statement=statement, data=data)
    seen = (f"no difference among {sampled(printed_search.counts)}" if not printed_search.violated
            else printed_search.float_note("differ"))
    return Verdict(name, "unknown", "sampling", f"{seen}; the case proof needs |beta_ij| = 1",
                   corrected=fixed, statement=statement, data=data)


# ---------------------------------------------------------------- C4 and the sums of a


def derived_sum_verification(sum_a, a_positive) -> dict:
    """The ``verification`` of "sum ahat < oo": derived from C4's proved sum a < oo and a > 0.

    Not a sampled witness: 0 < ahat <= a holds at every step when a > 0 (eq. (13)), so
    sum ahat <= sum a on every realisation.  Call it only when C4's ``sum_a_diverges`` fails
    and its ``a_positive`` holds (both are C4's proofs, stated with their methods).
    """
    return {"method": "derived: 0 < ahat <= a for a > 0 (eq. (13)), so sum_k ahat(k) <= sum_k a(k) for every "
                      "realisation; both facts of C4 it uses are proofs of C4",
            "c4_sum_a_diverges": {"verdict": sum_a.verdict, "method": sum_a.method, "detail": sum_a.detail},
            "c4_a_positive": {"verdict": a_positive.verdict, "method": a_positive.method,
                              "detail": a_positive.detail}}


def sum_a_finite_for_ahat(c4):
    """(C4's sum_a_diverges, a_positive) when sum ahat < oo follows (sum a < oo and a > 0), else None."""
    sum_a, a_positive = c4.sub("sum_a_diverges"), c4.sub("a_positive")
    if getattr(sum_a, "verdict", None) == "fails" and getattr(a_positive, "verdict", None) == "holds":
        return sum_a, a_positive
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
