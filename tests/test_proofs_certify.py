"""No "fails" of a proof claim without a witness re-verified at exact inputs (issue 9).

For each claim: a planted floating-point-only "violation" (a rounding artefact of the float
pipeline, or float fields of a sample tampered so that only the float comparison sees a
violation) must not give "fails"; a real violation must give "fails" with a
``verification`` entry in its witness.  Where a test needs the exact value of a claim's
side, it recomputes it independently with sympy (``task.expr`` and ``schedule.expr`` at the
witness's rationals, evalf to 60 digits), not with :mod:`bcast.proofs_checks.certify`.
"""
import json
from fractions import Fraction

import numpy as np
import pytest
import sympy

from bcast.proofs_checks.certify import (
    ExactModel, Real, Undecided, clip, compare, differ, gt, lt, minimum, precision, sqrt,
)
from bcast.proofs_checks.claims import CLAIMS
from bcast.proofs_checks.evidence import ProofEvidence
from bcast.proofs_checks.trace import step_sample, trace
from bcast.theory.gains import CONSENSUS_GAINS, Constant, Gains, PairedPowerLaw, paper_gains, step_symbol
from bcast.theory.perturbations import Perturbation, make_perturbation
from bcast.theory.tasks import make_task, task_from_expression

DIGITS = 60

#: J = x^2 + 2^60: the constant swamps Delta J in floating point (J(1.5) and J(0.5) round to the
#: same double, so the float Delta J is 0), while exactly Delta J = 2 x c beta + c^2.
SWAMPED = "x_1_1**2 + 1152921504606846976"
UNIT_GAINS = Gains(Constant(1), Constant(1))  # a = c = 1 exactly (C4's a_positive, c_positive hold)
#: Gains with rational values at every k (a = 2/(k//2 + 11), c = 1/2): every side of a claim is then exact.
RATIONAL_GAINS = paper_gains(2, 10, 1, "0.5", 0)


def _check(name, task, gains, e, perturbation="bernoulli", **parts):
    return CLAIMS[name].check(ProofEvidence(task, gains, e, perturbation, **parts))


def _sympy_pair(task, gains, e, x, beta, k):
    """Delta J, a(2k+1), c(2k+1), c(2k), e at the exact inputs, by sympy (evalf to DIGITS digits)."""
    def point(values):
        return {s: sympy.Rational(Fraction(float(v))) for s, v in zip(task.symbols, np.ravel(values))}

    def gain(schedule, step):
        return sympy.N(schedule.expr.xreplace({step_symbol(): sympy.Integer(step)}), DIGITS)

    c_even = gains.c.expr.xreplace({step_symbol(): sympy.Integer(k)})
    x = np.asarray(x, dtype=float).ravel()
    shifted = {s: sympy.Rational(Fraction(float(v))) + c_even * sympy.Rational(Fraction(float(b)))
               for s, v, b in zip(task.symbols, x, np.ravel(beta))}
    delta = sympy.N(task.expr.xreplace(shifted) - task.expr.xreplace(point(x)), DIGITS)
    return {"delta_J": delta, "a": gain(gains.a, k + 1), "c": gain(gains.c, k + 1), "c_even": gain(gains.c, k),
            "e": sympy.Rational(str(e))}


def _assert_verified(result):
    assert result.verdict == "fails"
    check = result.witness["verification"]
    assert check["method"] and check["relation"] and "given inputs" in check["semantics"]
    json.loads(result.to_json())  # plain JSON
    return check


def _bounds(entry):
    """(lower, upper) of a Real's JSON (both the value when exact)."""
    if "exact" in entry:
        value = float(Fraction(entry["exact"]))
        return value, value
    return entry["lower"], entry["upper"]


# ---------------------------------------------------------------- the number type


def test_real_stays_exact_and_decides_only_when_certain():
    with precision():
        third = Real.of(Fraction(1, 3))
        assert (third * 3).exact and (third * 3).q == 1
        assert not differ(Real.of(0.5) + Real.of(0.25), Fraction(3, 4))  # exact equality is decided
        assert differ(Real.of(0.1), Fraction(1, 10))  # the double 0.1 is not 1/10
        root = sqrt(2)
        assert not root.exact
        lo, hi = root.bounds()
        assert lo * lo < 2 < hi * hi and hi - lo < Fraction(1, 2**200)
        with pytest.raises(Undecided):
            compare(root * root, 2)  # an enclosure of 2 cannot be told from 2
        assert lt(root, Fraction(142, 100)) and gt(root, Fraction(141, 100))
        assert clip(Fraction(-3), Fraction(1, 2)).q == Fraction(-1, 2)
        assert clip(root, 1).bounds() == (1, 1)  # saturated: exactly e, no decision needed
        assert minimum(root, 1).bounds() == (1, 1)
        with pytest.raises(Undecided):
            Real.of(2.0) / (root * root - 2)  # division by an enclosure of 0
        with pytest.raises(Undecided):
            Real.of(float("nan"))


def test_exact_model_evaluates_polynomials_exactly_and_the_rest_in_intervals():
    task, gains = make_task("consensus", N=2, n=1), paper_gains(**CONSENSUS_GAINS)
    with precision():
        model = ExactModel(task, gains, 1.0)
        x = [Real.of(0.1), Real.of(0.2)]
        value = model.cost(x)
        exact = sum((Fraction(v) - Fraction(p)) ** 2 for v, p in zip((0.1, 0.2), task.targets.ravel()))
        assert value.exact and value.q == exact
        assert model.gain(gains.c, 0).q == Fraction(13, 50)  # c(0) = 0.26 exactly
        a3 = model.gain(gains.a, 3)  # 2.2 / 452^0.95: irrational, enclosed
        lo, hi = a3.bounds()
        value = Fraction(str(sympy.N(gains.a.expr.subs(step_symbol(), 3), DIGITS)))
        assert not a3.exact and hi - lo < Fraction(1, 10**70)
        assert abs((lo + hi) / 2 - value) < value / 10**55
        assert model.constant_hessian_frobenius_sq == 8  # 2 I on R^2


# ---------------------------------------------------------------- eq. (13), (15), (16): identities


def _segmented_sample(task, gains, e, seed=0):
    rng = np.random.default_rng(seed)
    beta = make_perturbation("segmented-uniform").sample(rng, (1, task.N, task.n))
    return step_sample(task, gains, e, np.asarray(task.x0, dtype=float)[None] + 0.5, beta, np.array([4]))


def test_eq13_eq15_eq16_real_violation_is_verified():
    task, gains = make_task("consensus", N=2, n=2), paper_gains(**CONSENSUS_GAINS)
    seg = make_perturbation("segmented-uniform")
    draft = _segmented_sample(task, gains, 1.0)
    d = np.abs(draft.d[0])
    e = float(np.sqrt(d.min() * d.max()))  # some elements saturate, some do not
    sample = step_sample(task, gains, e, draft.x, draft.beta, draft.k)
    for name in ("eq13", "eq15"):
        result = _check(name, task, gains, e, seg, samples=[sample])
        check = _assert_verified(result)
        lhs, rhs = _bounds(check["lhs"]), _bounds(check["rhs"])
        assert lhs[1] < rhs[0] or rhs[1] < lhs[0]  # disjoint enclosures
        assert result.corrected.verdict == "holds"
    e_small = 0.5 * float(d.min())  # every element saturated: eq. (16)'s branch
    saturated = step_sample(task, gains, e_small, draft.x, draft.beta, draft.k)
    result = _check("eq16", task, gains, e_small, seg, samples=[saturated])
    _assert_verified(result)
    i, j = result.witness["robot_i"] - 1, result.witness["coordinate_j"] - 1
    lo, hi = _bounds(result.witness["verification"]["rhs"])
    expected = e_small / abs(float(draft.beta[0, i, j]))  # the rhs is e sgn(Delta J) beta_ij^{-1}
    assert abs(abs(lo + hi) / 2 - expected) <= 1e-12 * expected
    assert abs(_bounds(result.witness["verification"]["lhs"])[0]) == pytest.approx(e_small, rel=1e-12)


@pytest.mark.parametrize("name", ["eq13", "eq14", "eq15", "eq16"])
@pytest.mark.parametrize("perturbation", ["bernoulli", "segmented-uniform"])
@pytest.mark.parametrize("rational", [True, False])
def test_pointwise_identities_ignore_tampered_floats(name, perturbation, rational):
    """The float Delta J is tampered (sign flipped, 1e12 times larger), so that the float branch of
    eq. (13)/(15)/(16) and the float right-hand sides are wrong; d, x, beta, k are not.  The
    re-verification at (x, beta, k) finds no violation, so the verdict is never "fails": with
    rational gains it shows both sides equal exactly (a rounding artefact); with the paper's
    irrational gains the two enclosures of one number overlap (undecided)."""
    task = make_task("consensus", N=2, n=2)
    gains = RATIONAL_GAINS if rational else paper_gains(**CONSENSUS_GAINS)
    rng = np.random.default_rng(3)
    beta = make_perturbation(perturbation).sample(rng, (1, 2, 2))
    x = np.asarray(task.x0, dtype=float)[None] + 0.5
    e = 1e-6 if name == "eq14" else 1e6  # eq. (14) speaks of saturated elements; the others are unsaturated
    sample = step_sample(task, gains, e, x, beta, np.array([4]))
    sample.delta_J = sample.delta_J * -1e12
    result = _check(name, task, gains, e, perturbation, samples=[sample])
    assert result.verdict != "fails", result.detail
    flagged = not (name == "eq16" and perturbation == "bernoulli")  # there both float sides follow Delta J
    if flagged:
        assert "in floating point" in result.detail
        if rational:
            assert "rounding artefacts" in result.detail
        else:  # undecided where both sides are one irrational number; an artefact where a premise is decided
            assert "could not be decided" in result.detail or "rounding artefacts" in result.detail
    if perturbation == "bernoulli" or name == "eq14":
        assert result.verdict == "holds"  # the case proof stands; the float difference was no witness
    if result.corrected is not None:
        assert result.corrected.verdict == "holds"


# ---------------------------------------------------------------- ahat bounds and eq. (20): branch decisions


def _swamped(x):
    task = task_from_expression(SWAMPED, N=1, n=1)
    sample = step_sample(task, UNIT_GAINS, 1.0, np.array([[[x]]]), np.ones((1, 1, 1)), np.array([0]))
    return task, sample


def test_ahat_bounds_rounding_artefact_is_not_a_witness():
    task, sample = _swamped(0.5)
    assert sample.delta_J[0] == 0.0 and sample.ahat[0] == sample.a[0]  # floats: unsaturated, ahat = a
    exact = _sympy_pair(task, UNIT_GAINS, 1.0, sample.x[0], sample.beta[0], 0)
    assert abs(exact["delta_J"] - 2) < 1e-50  # exactly 2 x + 1 = 2 > c e / a = 1: saturated, ahat = 1/2 < a
    result = _check("ahat_bounds", task, UNIT_GAINS, 1.0, samples=[sample])
    assert result.verdict == "unknown"
    assert "rounding artefacts" in result.detail
    assert result.corrected.verdict == "holds"


def test_ahat_bounds_real_violation_is_verified():
    task, sample = _swamped(-0.25)  # Delta J = 2 (-1/4) + 1 = 1/2 <= c e / a = 1: ahat = a
    result = _check("ahat_bounds", task, UNIT_GAINS, 1.0, samples=[sample])
    check = _assert_verified(result)
    assert check["lhs_abs_Delta_J"] == {"exact": "1/2", "approx": 0.5}
    assert check["rhs_c_e_over_a"]["exact"] == "1" and "exact rational" in check["method"]


def test_eq20_first_inequality_artefact_and_real_violation():
    task, artefact = _swamped(0.5)  # float: ahat = a = 1 < c e / |Delta J| = inf; exact: saturated, equality
    result = _check("eq20", task, UNIT_GAINS, 1.0, samples=[artefact])
    assert result.verdict != "fails" and "rounding artefacts" in result.detail
    _, real = _swamped(-0.25)  # ahat = a = 1 < c e / |Delta J| = 2
    result = _check("eq20", task, UNIT_GAINS, 1.0, samples=[real])
    # the proof's termwise step fails, certified; the printed inequality of (infinite) sums is not refuted
    assert result.verdict == "unknown", result.detail
    termwise = next(sub for sub in result.checks if sub.name == "termwise_first_inequality")
    check = _assert_verified(termwise)
    assert check["ahat"]["exact"] == "1" and check["rhs_c_e_over_abs_Delta_J"]["exact"] == "2"


# ---------------------------------------------------------------- eq. (18), (19): bounds with exact constants


def _aligned_consensus(N=3, n=2, j=2):
    """A consensus pair with grad J aligned with beta: the printed eq. (18) fails (N >= 2)."""
    task, gains = make_task("consensus", N=N, n=n), paper_gains(**CONSENSUS_GAINS)
    beta = np.where(np.arange(N * n).reshape(1, N, n) % 2 == 0, 1.0, -1.0)
    c = float(gains.c(2 * j))
    x = task.targets[None] + 100.0 * c * n * n * beta
    return task, gains, step_sample(task, gains, 1.0, x, beta, np.array([2 * j]))


def test_eq18_eq19_real_violation_is_verified_with_exact_constants():
    task, gains, sample = _aligned_consensus()
    exact = _sympy_pair(task, gains, 1.0, sample.x[0], sample.beta[0], int(sample.k[0]))
    for name in ("eq18", "eq19"):
        result = _check(name, task, gains, 1.0, samples=[sample])
        check = _assert_verified(result)
        assert check["omega_0_sq_used"]["exact"] == str(4 * task.N * task.n)  # Frobenius^2 of 2 I
        assert "float_candidate" not in result.data
    check = _check("eq18", task, gains, 1.0, samples=[sample]).witness["verification"]
    lhs = _bounds(check["lhs_abs_Delta_J"])
    assert lhs[0] <= float(abs(exact["delta_J"])) <= lhs[1] * (1 + 1e-15)
    assert lhs[0] > _bounds(check["rhs_printed"])[1]


@pytest.mark.parametrize("name, factor", [("eq18", 1e6), ("eq19", 1e6)])
def test_eq18_eq19_tampered_delta_J_is_not_a_witness(name, factor):
    task, gains = make_task("consensus", N=2, n=1), paper_gains(**CONSENSUS_GAINS)
    x = np.asarray(task.x0, dtype=float)[None]
    sample = step_sample(task, gains, 1.0, x, np.ones((1, 2, 1)), np.array([0]))
    sample.delta_J = sample.delta_J * factor  # only the float |Delta J| is out of bounds
    result = _check(name, task, gains, 1.0, samples=[sample])
    assert result.verdict == "unknown" and result.witness is None
    assert "rounding artefacts" in result.detail and result.data["float_candidate"]["k"] == 0


def test_eq18_rigorous_box_violation_carries_its_verification():
    task = task_from_expression("x_1_1**4 + x_2_1**4", N=2, n=1)
    gains = paper_gains(1, 0, 1, "0.01", "0.1")
    beta = np.array([[[1.0], [-1.0]]])
    sample = step_sample(task, gains, 1.0, 1.0 * beta, beta, np.array([0]))
    check = _assert_verified(_check("eq18", task, gains, 1.0, samples=[sample]))
    assert "exact rational" in check["method"]  # x, beta and c(0) = 1/100 are rational, J a polynomial
    assert _bounds(check["lhs_abs_Delta_J"])[0] > _bounds(check["rhs_printed"])[1]


# ---------------------------------------------------------------- saturation bound: a theorem


def test_saturation_bound_never_fails_on_float_artefacts():
    task, gains = make_task("consensus", N=2, n=1), paper_gains(**CONSENSUS_GAINS)
    sample = step_sample(task, gains, 1.0, np.asarray(task.x0, dtype=float)[None], np.ones((1, 2, 1)),
                         np.array([0]))
    sample.d = np.full_like(sample.d, np.nan)  # the float d is lost (as if J overflowed): the exact d is real
    result = _check("saturation_bound", task, gains, 1.0, samples=[sample])
    assert result.verdict == "holds" and "rounding artefacts" in result.detail


# ---------------------------------------------------------------- (3A): Monte Carlo never decides


class _Asymmetric(Perturbation):
    """+1 with probability 0.7, -1 otherwise: E[beta_j beta_i] = 0.16 for i != j, so d is biased at every c."""

    name = "test-asymmetric"

    def _transform(self, u):
        return np.where(u < 0.3, -1.0, 1.0)


def test_eq3a_monte_carlo_never_gives_fails():
    task = make_task("consensus", N=2, n=2)
    result = _check("eq3A", task, paper_gains(**CONSENSUS_GAINS), 1.0, _Asymmetric(), states=[task.x0],
                    rng=np.random.default_rng(0))
    assert result.verdict == "unknown"
    assert result.data["monte_carlo_suggests_failure"]["bias_by_c"]  # what Monte Carlo saw is reported
    assert "no proof" in result.detail


@pytest.mark.parametrize("family, perturbation", [("consensus", "uniform"), ("role-assignment", "normal")])
def test_eq3a_non_existence_is_verified_on_a_box(family, perturbation):
    task = make_task(family, N=2, n=1)
    result = _check("eq3A", task, paper_gains(**CONSENSUS_GAINS), 1.0, perturbation, states=[task.x0],
                    rng=np.random.default_rng(1))
    check = _assert_verified(result)
    assert check["verified"] and check["box_half_width"] > 0
    lo, hi = _bounds(check["Delta_J_enclosure_on_B"])
    assert lo > 0 or hi < 0


# ---------------------------------------------------------------- instability: the modified contrast


def _outward():
    """J = -x^2 drives x outward; a bound of 3 from x(0) = 1 is left within a few pairs."""
    task = task_from_expression("-x_1_1**2", N=1, n=1, x0=[[1.0]])
    return task, paper_gains(1, 0, "0.6", "0.5", "0.1")


def test_instability_modified_divergence_is_verified_before_it_refutes():
    task, gains = _outward()
    modified = trace(task, gains, controller="modified", e=0.5, runs=1, iters=60, seed=0, bound=3.0)
    standard = trace(task, gains, controller="standard", runs=1, iters=60, seed=0, bound=3.0)
    assert modified.divergence_step[0] >= 0
    result = _check("instability", task, gains, 0.5, modified=modified, standard=standard, runs=1, iters=60)
    check = _assert_verified(result)
    assert check["verified"] and check["controller"] == "modified (eq. (7))"
    assert check["lower_bound_max_abs_x(k)"] > 3.0
    assert result.sub("modified_bounded").verdict == "fails"


def test_instability_float_only_modified_divergence_is_not_a_witness():
    task, gains = make_task("consensus", N=1, n=1), paper_gains(**CONSENSUS_GAINS)
    modified = trace(task, gains, controller="modified", e=1.0, runs=1, iters=8, seed=0)
    standard = trace(task, gains, controller="standard", runs=1, iters=8, seed=0)
    modified.divergence_step = np.array([6])  # planted: the float run "left the bound" at k = 6
    result = _check("instability", task, gains, 1.0, modified=modified, standard=standard, runs=1, iters=8)
    assert result.verdict == "unknown"
    assert result.sub("modified_bounded").verdict == "unknown"
    assert not result.data["modified_divergence_candidate"]["interval_check"]["verified"]


# ---------------------------------------------------------------- C4' and sum ahat: derived from C4


def test_sum_ahat_fails_only_with_a_positive():
    """sum ahat <= sum a needs a > 0: C4's verdicts for a(k) = -1/(k//2 + 1)^2 (sum a < oo, a < 0) refute nothing.

    The simulator refuses a <= 0, so the trajectory comes from positive gains and only C4's
    verdicts are those of the negative schedule (``c4=`` given to the evidence).
    """
    from bcast.theory.conditions import check_c4

    task = make_task("consensus", N=1, n=1)
    positive = Gains(PairedPowerLaw(1, 0, 2), PairedPowerLaw(1, 0, "0.1"))  # sum a < oo, a > 0
    negative = Gains(PairedPowerLaw(-1, 0, 2), PairedPowerLaw(1, 0, "0.1"))  # sum a < oo, but a < 0
    evidence = ProofEvidence(task, positive, 1.0, runs=1, iters=20, seed=0, c4=check_c4(negative))
    assert CLAIMS["ahat_sum_diverges"].check(evidence).verdict == "unknown"
    subs = {s.name: s.verdict for s in CLAIMS["C4prime"].check(evidence).checks}
    assert subs["sum_ahat_diverges"] == "unknown" and subs["ahat_to_zero"] == "unknown"
    assert subs["ahat_paired_positive"] == "unknown"  # a < 0 does not make ahat <= 0
    eq20 = CLAIMS["eq20"].check(evidence)
    assert eq20.witness is None or "c4_sum_a_diverges" not in eq20.witness
    evidence = ProofEvidence(task, positive, 1.0, runs=1, iters=20, seed=0)
    result = CLAIMS["ahat_sum_diverges"].check(evidence)
    assert result.verdict == "fails" and result.witness["verification"]["c4_a_positive"]["verdict"] == "holds"
    sub = CLAIMS["C4prime"].check(evidence).sub("sum_ahat_diverges")
    assert sub.verdict == "fails" and sub.witness["verification"]["method"].startswith("derived")
