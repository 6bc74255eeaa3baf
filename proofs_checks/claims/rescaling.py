"""The limited step is the unlimited one rescaled: gamma(d) = (ahat / a) d (eqs. (8), (12)-(13)).

With beta_ij = +-1 every element of the update vector d of eq. (8) has the same
size |d_ij| = a |Delta J| / c, so the elementwise saturation gamma of eq. (7)
clips all of them or none: gamma(d) = min(1, e / |d_ij|) d = (ahat / a) d, one
scalar in (0, 1] with ahat of eq. (13).  The modified controller's step then
has exactly the standard step's direction and only its length differs (what
:mod:`bcast.paper_repro` uses for the consensus task).  Eq. (12) implies it;
the paper does not state it.

For laws whose elements differ in size (uniform, segmented-uniform, normal),
elements cross the level e at different |Delta J|: when e lies between the
smallest and largest |d_ij|, gamma shrinks the large elements only and turns
the step; no scalar s has gamma(d) = s d.  A witness is a pair of elements
(i, j), (k, l) with gamma(d)_ij d_kl != gamma(d)_kl d_ij at exact inputs.
The corrected statement (every perturbation): gamma(d)_ij = s_ij d_ij with
s_ij = min(1, e / |d_ij|) in (0, 1], so gamma(d) keeps every sign of d and
d . gamma(d) > 0 for d != 0 (the turn is below 90 degrees).
"""
from __future__ import annotations

import numpy as np

from bcast.proofs_checks import symbolic
from bcast.proofs_checks.certify import differ, verification
from bcast.proofs_checks.claims.common import (
    EQUALITY_RTOL, Claim, certified_search, corrected, element_witness, finite_rows, is_unit, sampled,
)
from bcast.sim.controllers import gamma
from bcast.theory.verdicts import Verdict

NAME = "rescaling"
WHERE = "eqs. (7)-(8) and (12)-(13): what gamma does to the direction of the update vector d (implied by eq. (12))"
STATEMENT = ("gamma(d) = (ahat / a) d with ahat of eq. (13): the elementwise saturation of the update vector d of "
             "eq. (8) is a rescaling by one scalar ahat / a in (0, 1], so the limited step keeps the direction of d "
             "and only its length changes")
CORRECTED = ("gamma(d)_ij = s_ij d_ij with s_ij = min(1, e / |d_ij|) in (0, 1] for each element: gamma(d) keeps every "
             "sign of d and d . gamma(d) > 0 for d != 0 (a turn below 90 degrees), for every perturbation; one common "
             "s (the direction kept) exactly when every nonzero |d_ij| <= e or all nonzero |d_ij| are equal, as for "
             "beta_ij = +-1")


def _reference(d):
    """Per row, the flat index of the element with the largest |d_ij| (the first one clipped)."""
    flat = np.abs(d).reshape(d.shape[0], -1)
    with np.errstate(all="ignore"):
        return np.argmax(np.where(np.isfinite(flat), flat, -1.0), axis=1)


def turned(sample, e):
    """(M, N, n): element ij's ratio gamma(d)_ij / d_ij differs from the largest element's (floats: a search)."""
    d = sample.d
    g = gamma(d, e)
    ref = _reference(d)
    rows = np.arange(d.shape[0])
    d_ref = d.reshape(d.shape[0], -1)[rows, ref][:, None, None]
    g_ref = g.reshape(d.shape[0], -1)[rows, ref][:, None, None]
    with np.errstate(all="ignore"):
        lhs, rhs = g * d_ref, g_ref * d  # cross-multiplied: g_ij / d_ij vs g_ref / d_ref
        scale = np.maximum(np.maximum(np.abs(lhs), np.abs(rhs)), np.finfo(float).tiny)
        return np.abs(lhs - rhs) / scale > EQUALITY_RTOL


def angle_degrees(d, g) -> float:
    """The angle between d and gamma(d), for the witness's reader (float)."""
    d, g = np.ravel(d), np.ravel(g)
    with np.errstate(all="ignore"):
        cos = float(d @ g / (np.linalg.norm(d) * np.linalg.norm(g)))
    return float(np.degrees(np.arccos(min(1.0, max(-1.0, cos)))))


def exact_turn(pair, element):
    """The verification at exact inputs: element ``element`` against the element of smallest |beta| (largest |d|)."""
    ref = min(range(len(pair.beta)), key=lambda index: abs(pair.beta[index].q))
    ref_element = divmod(ref, pair.shape[1])
    if ref_element == tuple(element):
        return None
    d_el, d_ref = pair.d(element), pair.d(ref_element)
    if not (differ(d_el, 0) and differ(d_ref, 0)):
        return None  # Delta J = 0: d = gamma(d) = 0, any s will do
    lhs, rhs = pair.gamma(element) * d_ref, pair.gamma(ref_element) * d_el
    if not differ(lhs, rhs):
        return None
    return {**verification(pair, "gamma(d)_ij d_kl != gamma(d)_kl d_ij: no single s has gamma(d) = s d",
                           lhs=lhs, rhs=rhs, d_ij=d_el, d_kl=d_ref, gamma_ij=pair.gamma(element),
                           gamma_kl=pair.gamma(ref_element)),
            "element_kl": {"robot_k": ref_element[0] + 1, "coordinate_l": ref_element[1] + 1}}


def check(evidence) -> Verdict:
    """gamma(d) = (ahat / a) d, one scalar for every element (module docstring)."""
    samples, e, perturbation, model = evidence.samples, evidence.e, evidence.perturbation, evidence.exact

    def violation(sample):
        return finite_rows(sample)[:, None, None] & turned(sample, e)

    search = certified_search(samples, violation, exact_turn, model)

    def sign_flip(sample):
        with np.errstate(all="ignore"):
            g = gamma(sample.d, e)
            return finite_rows(sample)[:, None, None] & ((g * sample.d < 0) | ((g == 0) & (sample.d != 0)))

    def exact_flip(pair, element):
        g, d = pair.gamma(element), pair.d(element)
        if (g * d).sign() < 0 or (g.sign() == 0 and d.sign() != 0):
            return verification(pair, "gamma(d)_ij d_ij < 0, or gamma(d)_ij = 0 != d_ij", gamma_ij=g, d_ij=d)
        return None

    flips = certified_search(samples, sign_flip, exact_flip, model)
    fixed = corrected(
        NAME, CORRECTED, "fails" if flips.found else "holds", "the definition of gamma (Notation, eq. (7))",
        "gamma(d)_ij = sgn(d_ij) min(|d_ij|, e) = min(1, e / |d_ij|) d_ij for d_ij != 0 (and 0 for d_ij = 0), so "
        "s_ij = min(1, e/|d_ij|) lies in (0, 1] and gamma(d)_ij d_ij = min(|d_ij|, e) |d_ij| > 0 for d_ij != 0; "
        f"on the same samples: {flips.float_note('with a flipped sign')}")
    proof = symbolic.prove_rescaling(True)
    data = {"sampled": search.counts}
    if search.found:
        sample, m, el, check_ = search.found
        g = gamma(sample.d, e)[m]
        witness = {**element_witness(sample, m, el, angle_degrees=angle_degrees(sample.d[m], g), gamma_d=g),
                   "verification": check_}
        contradicts = " (contradicts the case proof)" if is_unit(perturbation) else ""
        return Verdict(
            NAME, "fails", f"counterexample, re-verified at exact inputs{contradicts}",
            f"with {perturbation.name} perturbations the elements of d differ in size (|d_ij| = a |Delta J| / "
            "(c |beta_ij|)), so with e between the smallest and largest |d_ij| gamma clips only the large ones and "
            f"turns the step ({witness['angle_degrees']:.3g} degrees at the witness): "
            f"{search.float_note('with a turned step')}",
            witness=witness, corrected=fixed, statement=STATEMENT, data=data)
    if is_unit(perturbation) and proof:
        return Verdict(
            NAME, "holds", "sympy case analysis (exhaustive) for |beta_ij| = 1",
            "for beta_ij = +-1 every element has |d_ij| = a |Delta J| / c, so gamma clips all of them (|Delta J| > "
            "c e / a: gamma(d) = (e c / (a |Delta J|)) d) or none (gamma(d) = d); in every case gamma(d)_ij - (ahat "
            "/ a) d_ij simplifies to 0 with ahat of eq. (13), and ahat / a = min(1, e c / (a |Delta J|)) in (0, 1] "
            "depends on neither i, j nor sign(beta_ij): one scalar, the direction of d kept; "
            f"{search.float_note('with a turned step')}",
            witness={"certificate": proof}, statement=STATEMENT, data=data)
    seen = (f"no turned step among {sampled(search.counts)}" if not search.violated
            else search.float_note("with a turned step"))
    return Verdict(
        NAME, "unknown", "sampling",
        f"{seen}; the case proof needs |beta_ij| = 1, which {perturbation.name} does not guarantee (a turn needs e "
        "strictly between the smallest and largest |d_ij| of a step)",
        corrected=fixed, statement=STATEMENT, data=data)


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
