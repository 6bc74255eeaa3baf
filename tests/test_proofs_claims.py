"""Property tests of the proof checks (bcast.proofs_checks.claims) on hypothesis-drawn states.

Every test recomputes the claim it checks from the paper's formulas, so a
wrong verdict or a witness that does not reproduce fails the test.  Each claim
reads a :class:`bcast.proofs_checks.evidence.ProofEvidence`; a test checking a
hand-made sample gives it as ``samples=[sample]``.
"""
import json
import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from bcast.proofs_checks import symbolic
from bcast.proofs_checks.claims import CLAIM_NAMES, CLAIMS
from bcast.proofs_checks.claims.common import sum_a_closed_form
from bcast.proofs_checks.claims.eq13 import eq13_rhs
from bcast.proofs_checks.claims.instability import verify_standard_divergence
from bcast.proofs_checks.evidence import ProofEvidence
from bcast.proofs_checks.run import check_proofs
from bcast.proofs_checks.trace import step_sample, trace
from bcast.sim.controllers import effective_gain, gamma
from bcast.testing.strategies import c4_gains, proof_step_samples, proof_tasks, saturation_levels
from tests.tolerances import PROOF_IDENTITY_RTOL
from bcast.theory.verdicts import Verdict
from bcast.theory.gains import CONSENSUS_GAINS, TABLE1_GAINS, paper_gains
from bcast.theory.perturbations import PERTURBATION_NAMES, make_perturbation
from bcast.theory.tasks import make_task


def _check(name, task, gains, e, perturbation="bernoulli", **parts):
    """Claim ``name`` on evidence for ``task`` etc., with ``parts`` (e.g. ``samples=[...]``) given."""
    return CLAIMS[name].check(ProofEvidence(task, gains, e, perturbation, **parts))


def _rel(a, b):
    scale = np.maximum(np.maximum(np.abs(a), np.abs(b)), np.finfo(float).tiny)
    return np.abs(a - b) / scale


# ---------------------------------------------------------------- saturation bound


@given(data=st.data(), task=proof_tasks(), gains=c4_gains(), e=saturation_levels,
       perturbation=st.sampled_from(PERTURBATION_NAMES))
def test_saturation_bound_on_drawn_states(data, task, gains, e, perturbation):
    sample = data.draw(proof_step_samples(task, gains, e, perturbation))
    g = gamma(sample.d, e)
    finite = np.isfinite(sample.d)
    assert np.all(np.abs(g[finite]) <= e)
    norms = np.sqrt((g * g).sum(axis=-1))
    assert np.all(norms[np.isfinite(norms)] <= e * math.sqrt(task.n) * (1 + 1e-12))
    bound = sample.c_even[:, None] * np.abs(sample.beta).max(axis=-1) + e
    u_inf = np.abs(sample.u_odd).max(axis=-1)
    assert np.all(u_inf[np.isfinite(u_inf)] <= bound[np.isfinite(u_inf)] * (1 + 1e-12))
    result = _check("saturation_bound", task, gains, e, perturbation, samples=[sample])
    assert result.verdict == "holds"  # a theorem for every real d; a non-finite float d is no counterexample


@given(data=st.data(), task=proof_tasks(), gains=c4_gains())
def test_saturation_bound_reports_an_unlimited_simulated_step(data, task, gains):
    """A simulator that does not saturate is a mismatch with eq. (7), reported in data, not a counterexample."""
    sample = data.draw(proof_step_samples(task, gains, 1.0, "bernoulli"))
    size = np.abs(sample.d).max()
    assume(np.isfinite(size) and size > 0)
    e = 0.5 * float(size)  # some element of d is beyond e by construction
    sample = step_sample(task, gains, e, sample.x, sample.beta, sample.k)
    sample.u_odd = -sample.c_even[:, None, None] * sample.beta - sample.d  # the standard step, unlimited
    result = _check("saturation_bound", task, gains, e, samples=[sample])
    assert result.verdict == "holds" and "mismatch of the simulation" in result.detail
    outputs = result.data["simulated_outputs"]
    assert outputs["exceeding"] >= 1
    w = outputs["first"]
    i, j = w["robot_i"] - 1, w["coordinate_j"] - 1
    assert abs(sample.d[w["row"], i, j]) > e


# ---------------------------------------------------------------- eq. (13) and (14)-(16)


@given(data=st.data(), task=proof_tasks(), gains=c4_gains(), e=saturation_levels)
def test_eq13_equality_holds_for_bernoulli(data, task, gains, e):
    sample = data.draw(proof_step_samples(task, gains, e, "bernoulli"))
    ok = np.isfinite(sample.delta_J)
    lhs = gamma(sample.d, e)[ok]
    rhs = eq13_rhs(sample, e)[ok]
    assert np.all(_rel(lhs, rhs) <= PROOF_IDENTITY_RTOL)
    result = _check("eq13", task, gains, e, samples=[sample])
    assert result.verdict == "holds"
    assert len(result.witness["certificate"]["cases"]) == 10


def _e_between(sample):
    """e strictly between the smallest and largest |d_ij| of row 0, or None."""
    d = np.abs(sample.d[0])
    lo, hi = float(d.min()), float(d.max())
    if not (np.isfinite(hi) and lo > 0 and hi > lo * (1 + 1e-6)):
        return None
    return math.sqrt(lo * hi)


@given(data=st.data(), task=proof_tasks(), gains=c4_gains())
def test_eq13_fails_for_segmented_uniform_and_the_witness_reproduces(data, task, gains):
    draft = data.draw(proof_step_samples(task, gains, 1.0, "segmented-uniform", max_rows=1))
    e = _e_between(draft)
    assume(e is not None)  # |d_ij| all equal happens only for Delta J = 0
    sample = step_sample(task, gains, e, draft.x, draft.beta, draft.k)
    result = _check("eq13", task, gains, e, "segmented-uniform", samples=[sample])
    assert result.verdict == "fails"
    assert result.witness["verification"]["relation"].startswith("lhs != rhs")
    assert result.corrected.verdict == "holds" and result.corrected.name == "eq13_corrected"
    w = result.witness
    x, beta, k = np.array(w["x(2k)"]), np.array(w["beta(2k)"]), w["k"]
    i, j = w["robot_i"] - 1, w["coordinate_j"] - 1
    a, c, c_even = float(gains.a(k + 1)), float(gains.c(k + 1)), float(gains.c(k))
    delta_J = float(task.cost(x + c_even * beta) - task.cost(x))
    d_ij = a * (delta_J / c) / beta[i, j]
    ahat = float(effective_gain(a, c, e, delta_J))
    lhs = math.copysign(min(abs(d_ij), e), d_ij)
    rhs = ahat * (delta_J / c) / beta[i, j]
    assert abs(lhs - rhs) > PROOF_IDENTITY_RTOL * max(abs(lhs), abs(rhs))
    assert lhs == pytest.approx(w["gamma_d_ij"], rel=1e-12)
    assert rhs == pytest.approx(w["ahat_step_ij"], rel=1e-12)


@given(data=st.data(), task=proof_tasks(), gains=c4_gains(), e=saturation_levels,
       perturbation=st.sampled_from(PERTURBATION_NAMES))
def test_eq14_holds_for_every_perturbation(data, task, gains, e, perturbation):
    sample = data.draw(proof_step_samples(task, gains, e, perturbation))
    result = _check("eq14", task, gains, e, perturbation, samples=[sample])
    assert result.verdict == "holds"


@given(data=st.data(), task=proof_tasks(), gains=c4_gains(), e=saturation_levels)
def test_eq15_eq16_hold_for_bernoulli(data, task, gains, e):
    sample = data.draw(proof_step_samples(task, gains, e, "bernoulli"))
    for name in ("eq15", "eq16"):
        assert _check(name, task, gains, e, samples=[sample]).verdict == "holds"


@given(data=st.data(), task=proof_tasks(), gains=c4_gains())
def test_eq15_eq16_fail_for_segmented_uniform(data, task, gains):
    draft = data.draw(proof_step_samples(task, gains, 1.0, "segmented-uniform", max_rows=1))
    e = _e_between(draft)
    assume(e is not None)
    seg = make_perturbation("segmented-uniform")
    sample = step_sample(task, gains, e, draft.x, draft.beta, draft.k)
    r15 = _check("eq15", task, gains, e, seg, samples=[sample])
    assert r15.verdict == "fails" and "verification" in r15.witness
    # All elements saturated: e below every |d_ij|, so eq. (16)'s branch |Delta J| > c e / a applies.
    e_small = 0.5 * float(np.abs(draft.d[0]).min())
    saturated = step_sample(task, gains, e_small, draft.x, draft.beta, draft.k)
    r16 = _check("eq16", task, gains, e_small, seg, samples=[saturated])
    assert r16.verdict == "fails" and r16.corrected.verdict == "holds"
    i, j = r16.witness["robot_i"] - 1, r16.witness["coordinate_j"] - 1
    assert abs(abs(r16.witness["rhs_ij"]) - e_small / abs(draft.beta[0, i, j])) <= 1e-9 * e_small


@given(data=st.data(), task=proof_tasks(), gains=c4_gains(), e=saturation_levels)
def test_rescaling_holds_for_bernoulli(data, task, gains, e):
    """gamma(d) = (ahat / a) d with one scalar per row, recomputed here from d, e and eq. (13)."""
    sample = data.draw(proof_step_samples(task, gains, e, "bernoulli"))
    ok = np.isfinite(sample.delta_J) & np.isfinite(sample.d).all(axis=(1, 2))
    scale = (effective_gain(sample.a, sample.c, e, sample.delta_J) / sample.a)[:, None, None]
    assert np.all((scale[ok] > 0) & (scale[ok] <= 1))
    assert np.all(_rel(gamma(sample.d, e)[ok], (scale * sample.d)[ok]) <= PROOF_IDENTITY_RTOL)
    result = _check("rescaling", task, gains, e, samples=[sample])
    assert result.verdict == "holds" and len(result.witness["certificate"]["cases"]) == 10


@given(data=st.data(), task=proof_tasks(), gains=c4_gains(),
       perturbation=st.sampled_from(("segmented-uniform", "uniform")))
def test_rescaling_fails_for_unequal_elements_and_the_witness_reproduces(data, task, gains, perturbation):
    draft = data.draw(proof_step_samples(task, gains, 1.0, perturbation, max_rows=1))
    e = _e_between(draft)
    assume(e is not None)
    sample = step_sample(task, gains, e, draft.x, draft.beta, draft.k)
    result = _check("rescaling", task, gains, e, perturbation, samples=[sample])
    assert result.verdict == "fails" and result.corrected.verdict == "holds"
    w = result.witness
    check = w["verification"]
    assert check["relation"].startswith("gamma(d)_ij d_kl != gamma(d)_kl d_ij")
    x, beta, k = np.array(w["x(2k)"]), np.array(w["beta(2k)"]), w["k"]
    a, c, c_even = float(gains.a(k + 1)), float(gains.c(k + 1)), float(gains.c(k))
    d = a * (float(task.cost(x + c_even * beta) - task.cost(x)) / c) / beta
    g = np.clip(d, -e, e)
    i, j = w["robot_i"] - 1, w["coordinate_j"] - 1
    kk, ll = check["element_kl"]["robot_k"] - 1, check["element_kl"]["coordinate_l"] - 1
    lhs, rhs = g[i, j] * d[kk, ll], g[kk, ll] * d[i, j]
    assert abs(lhs - rhs) > PROOF_IDENTITY_RTOL * max(abs(lhs), abs(rhs))  # two elements, two scalars
    cos = float((d * g).sum() / (np.linalg.norm(d) * np.linalg.norm(g)))
    assert w["angle_degrees"] == pytest.approx(math.degrees(math.acos(min(1.0, cos))), abs=1e-6)
    assert 0 < w["angle_degrees"] < 90  # the corrected statement: a turn, never past a right angle


def test_symbolic_case_proofs():
    assert len(symbolic.prove_rescaling(True)["cases"]) == 10
    assert symbolic.prove_rescaling(False) is None  # the threshold c e |beta_ij| / a differs per element
    assert len(symbolic.prove_eq13(True)["cases"]) == 10
    assert symbolic.prove_eq13(False) is None  # a free |beta_ij| = b: not provable, see the numeric witnesses
    assert symbolic.prove_eq13(False, elementwise=True) is not None
    assert symbolic.prove_eq14() is not None
    for prove in (symbolic.prove_eq15, symbolic.prove_eq16):
        assert prove(True) is not None
        assert prove(False) is None
        assert prove(False, elementwise=True) is not None


# ---------------------------------------------------------------- ahat bounds


@given(data=st.data(), task=proof_tasks(), gains=c4_gains(), e=saturation_levels,
       perturbation=st.sampled_from(PERTURBATION_NAMES))
def test_ahat_is_at_most_a(data, task, gains, e, perturbation):
    sample = data.draw(proof_step_samples(task, gains, e, perturbation))
    ok = np.isfinite(sample.delta_J)
    ahat, a = sample.ahat[ok], sample.a[ok]
    assert np.all(ahat > 0) and np.all(ahat <= a)
    unsaturated = np.abs(sample.delta_J[ok]) <= sample.c[ok] * e / a
    assert np.array_equal(ahat == a, unsaturated)
    result = _check("ahat_bounds", task, gains, e, perturbation, samples=[sample])
    assert result.corrected.verdict == "holds"
    # "fails" exactly when a float-unsaturated row is unsaturated in exact arithmetic too (sympy, 60 digits):
    # where a huge J swamps Delta J in floats (role assignment's lam = 1e30 at N = 1), it is not.
    rows = np.flatnonzero(ok & (sample.ahat == sample.a))
    exactly = [_exactly_unsaturated(task, gains, e, sample, m) for m in rows]
    assert result.verdict == ("fails" if any(exactly) else "unknown")
    if result.verdict == "fails":
        assert result.witness["verification"]["relation"].startswith("|Delta J| <= c e / a")


def _exactly_unsaturated(task, gains, e, sample, m):
    """|Delta J| <= c e / a at row m, from sympy at the exact inputs (independent of bcast.proofs_checks.certify)."""
    import sympy

    from bcast.theory.gains import step_symbol

    def q(v):
        return sympy.Rational(Fraction(float(v)))

    k = int(sample.k[m])
    c_even = gains.c.expr.xreplace({step_symbol(): sympy.Integer(k)})
    at = dict(zip(task.symbols, map(q, sample.x[m].ravel())))
    moved = {s: q(v) + c_even * q(b) for s, v, b in zip(task.symbols, sample.x[m].ravel(), sample.beta[m].ravel())}
    delta = task.expr.xreplace(moved) - task.expr.xreplace(at)
    a, c = (g.expr.xreplace({step_symbol(): sympy.Integer(k + 1)}) for g in (gains.a, gains.c))
    return bool(sympy.N(abs(delta) - c * sympy.Rational(repr(e)) / a, 60) <= 0)


# ---------------------------------------------------------------- eq. (18)


@given(data=st.data(), task=proof_tasks(names=("consensus",)), gains=c4_gains(),
       perturbation=st.sampled_from(PERTURBATION_NAMES))
def test_corrected_eq18_holds_for_consensus(data, task, gains, perturbation):
    sample = data.draw(proof_step_samples(task, gains, 1.0, perturbation))
    # Consensus: Delta J = c grad J . beta + c^2 ||beta||^2 exactly, Hessian 2I (spectral norm 2).
    grad = 2.0 * (sample.x - task.targets)
    c = sample.c_even
    bound = (c * np.abs(grad).max(axis=(1, 2)) * np.abs(sample.beta).sum(axis=(1, 2))
             + 0.5 * c * c * 2.0 * (sample.beta ** 2).sum(axis=(1, 2)))
    assert np.all(np.abs(sample.delta_J) <= bound * (1 + 1e-12) + 1e-12)
    result = _check("eq18", task, gains, 1.0, perturbation, samples=[sample])
    assert result.corrected.verdict == "holds"
    assert result.corrected.witness is None


@given(N=st.integers(2, 5), n=st.integers(1, 3), gains=c4_gains(), seed=st.integers(0, 2**32 - 1),
       j=st.integers(0, 1000))
def test_printed_eq18_fails_when_the_gradient_is_aligned_with_beta(N, n, gains, seed, j):
    task = make_task("consensus", N=N, n=n)
    rng = np.random.default_rng(seed)
    beta = np.where(rng.random((1, N, n)) < 0.5, -1.0, 1.0)
    k = np.array([2 * j])
    c = float(gains.c(2 * j))
    s = 100.0 * c * n * n  # x - p = s beta: grad J . beta = 2 s nN, beyond the printed 2 s n (N >= 2)
    x = task.targets[None] + s * beta
    sample = step_sample(task, gains, 1.0, x, beta, k)
    result = _check("eq18", task, gains, 1.0, samples=[sample])
    assert result.verdict == "fails"
    w = result.witness
    assert w["verification"]["omega_0_sq_used"] == {"exact": str(4 * N * n), "approx": 4.0 * N * n}
    lhs = abs(float(task.cost(x + c * beta)[0] - task.cost(x)[0]))
    omega = 2.0 * math.sqrt(n * N)  # Frobenius norm of 2I, the reading most generous to eq. (18)
    rhs = c * n * w["delta_0"] + 0.5 * c * c * n * n * omega ** 2
    assert w["delta_0"] == pytest.approx(2.0 * s)
    assert lhs == pytest.approx(w["lhs_abs_Delta_J"], rel=1e-12)
    assert rhs == pytest.approx(w["rhs_printed"], rel=1e-12)
    assert lhs > rhs
    assert result.corrected.verdict == "holds"


# ---------------------------------------------------------------- (3A)


def test_eq3a_exact_enumeration_for_consensus_bernoulli():
    task = make_task("consensus", N=2, n=2)
    result = _check("eq3A", task, paper_gains(**CONSENSUS_GAINS), 1.0, states=[task.x0], rng=np.random.default_rng(0))
    assert result.verdict == "unknown"  # (3A) is asymptotic: exact means at four c cannot prove it
    # Quadratic J and symmetric beta: the mean is exactly grad J (bias only rounding).
    assert max(row["relative_bias"] for row in result.data["rows"]) < 1e-12


def test_eq3a_fails_for_uniform_and_the_witness_reproduces():
    task = make_task("consensus", N=2, n=2)
    result = _check("eq3A", task, paper_gains(**CONSENSUS_GAINS), 1.0, "uniform", states=[task.x0], rng=np.random.default_rng(1))
    assert result.verdict == "fails"
    w = result.witness
    x, beta, c = np.array(w["x"]), np.array(w["beta_with_beta_11_zero"]), w["c"]
    assert beta[0, 0] == 0.0
    delta_J = float(task.cost(x + c * beta) - task.cost(x))
    assert delta_J == pytest.approx(w["Delta_J"]) and delta_J != 0.0
    check = w["verification"]  # |Delta J| bounded away from 0 on a box around beta, in intervals
    enclosure = check["Delta_J_enclosure_on_B"]
    assert enclosure["lower"] <= delta_J <= enclosure["upper"] and (enclosure["lower"] > 0 or enclosure["upper"] < 0)


# ---------------------------------------------------------------- sums of ahat, C4'


def test_table1_gains_give_a_finite_sum_of_ahat():
    gains = paper_gains(**TABLE1_GAINS)
    evidence = ProofEvidence(make_task("role-assignment"), gains, 0.5, runs=1, iters=200, seed=0)
    tr, c4 = evidence.modified, evidence.c4
    result = CLAIMS["ahat_sum_diverges"].check(evidence)
    assert result.verdict == "fails"
    total, per_pair = sum_a_closed_form(gains)
    assert total == pytest.approx(_c4_value(c4), rel=1e-9)
    assert np.nansum(tr.ahat[0]) <= per_pair
    direct = sum(2.1 / (j + 151) ** 1.55 for j in range(200_000))
    assert direct < per_pair < direct + 2.1 * 200_150 ** -0.55 / 0.55 + 1e-12
    prime = CLAIMS["C4prime"].check(evidence)
    assert prime.verdict == "fails"
    assert all(isinstance(s, Verdict) and s.method for s in prime.checks)
    subs = {s.name: s.verdict for s in prime.checks}
    assert subs["sum_ahat_diverges"] == "fails"
    assert subs["ahat_to_zero"] == "holds" and subs["sum_ahat_sq_over_c_sq_converges"] == "holds"


def _c4_value(c4):
    return next(s for s in c4.checks if s.name == "sum_a_diverges").witness["value"]


def test_consensus_gains_sum_of_ahat_is_unknown_and_tracks_sum_a():
    gains = paper_gains(**CONSENSUS_GAINS)
    evidence = ProofEvidence(make_task("consensus"), gains, 1.0, runs=1, iters=400, seed=0)
    tr = evidence.modified
    result = CLAIMS["ahat_sum_diverges"].check(evidence)
    assert result.verdict == "unknown"
    run = result.data["partial_sums"]["runs"][0]
    assert all(0 < r <= 1 for r in run["ratio"])
    assert run["sum_ahat"][-1] == pytest.approx(np.nansum(tr.ahat[0]))


def test_instability_reports_the_reference_divergence_step():
    import bcast.sim.reference

    task, gains = make_task("role-assignment"), paper_gains(**TABLE1_GAINS)
    result = _check("instability", task, gains, 0.5, runs=2, iters=60, seed=3)
    ref = bcast.sim.reference.simulate(task, gains=gains, controller="standard", runs=2, iters=60, seed=3)
    steps = [r["divergence_step"] for r in result.data["standard"]]
    assert steps == [int(k) if k >= 0 else None for k in ref.divergence_step]
    if any(r["diverged"] for r in result.data["modified"]):
        assert result.verdict == "fails"
    elif any(r["diverged"] for r in result.data["standard"]):
        # Existential claim: a divergent Bernoulli realisation, confirmed in interval arithmetic, proves it.
        assert result.verdict == "holds"
        check = result.witness["interval_check"]
        assert check["verified"] and check["lower_bound_max_abs_x(k)"] > check["bound"]
        assert result.sub("modified_bounded").verdict == "unknown"  # only sampled
    else:
        assert result.verdict == "unknown"


def test_instability_witness_recomputed_by_hand():
    """The witness's printed x(0) and signs, run through eq. (4) by hand, leave the bound at the printed k."""
    task, gains = make_task("role-assignment"), paper_gains(**TABLE1_GAINS)
    w = _check("instability", task, gains, 0.5, runs=1, iters=20, seed=0).witness
    x = np.array(w["x(0)"])
    for j, beta in enumerate(np.array(w["beta(2j), j < m"])):
        k = 2 * j
        c_even, a_odd, c_odd = float(gains.c(k)), float(gains.a(k + 1)), float(gains.c(k + 1))
        delta_J = float(task.cost(x + c_even * beta) - task.cost(x))
        x = x - a_odd * (delta_J / c_odd) / beta  # x(2k+2) = x(2k) + c beta - c beta - d, eq. (4)
    assert 2 * len(w["beta(2j), j < m"]) == w["k"]
    assert np.abs(x).max() > 1e8
    # The exact (interval) run leaves the bound too; the float recomputation is near its enclosure,
    # not inside it: rounding errors grow with the blow-up (J ~ 1e40 at the last steps).
    check = w["interval_check"]
    lower = check["lower_bound_max_abs_x(k)"]
    assert lower > 1e8 and check["verified"]
    assert abs(np.abs(x).max() - lower) <= 1e-4 * lower


def test_instability_interval_check_refuses_a_bounded_run():
    """The interval re-check must be able to fail: a consensus run never leaves the bound."""
    task, gains = make_task("consensus"), paper_gains(**CONSENSUS_GAINS)
    tr = trace(task, gains, controller="standard", runs=1, iters=8, seed=0)
    check = verify_standard_divergence(task, gains, task.x0, tr.beta[0, :4], 8, 1e8)
    assert not check["verified"] and check["lower_bound_max_abs_x(k)"] < 1e3


def test_instability_with_a_continuous_perturbation_is_not_proved():
    task, gains = make_task("role-assignment"), paper_gains(**TABLE1_GAINS)
    p = make_perturbation("segmented-uniform")
    evidence = ProofEvidence(task, gains, 0.5, p, runs=1, iters=20, seed=0)
    std = evidence.standard
    result = CLAIMS["instability"].check(evidence)
    assert result.verdict in ("unknown", "fails")
    if result.verdict == "unknown" and std.divergence_step[0] >= 0:
        assert "probability 0" in result.detail


def test_printed_eq18_fails_rigorously_for_a_quartic_with_a_box_bound():
    """Non-constant Hessian: the violation must survive C1's rigorous interval bound on the box."""
    from bcast.proofs_checks.taylor import taylor_data
    from bcast.theory.tasks import task_from_expression

    task = task_from_expression("x_1_1**4 + x_2_1**4", N=2, n=1)
    gains = paper_gains(1, 0, 1, "0.01", "0.1")
    beta = np.array([[[1.0], [-1.0]]])
    sample = step_sample(task, gains, 1.0, 1.0 * beta, beta, np.array([0]))
    taylor = taylor_data(task, sample)
    assert not taylor.rigorous
    evidence = ProofEvidence(task, gains, 1.0, samples=[sample])
    result = CLAIMS["eq18"].check(evidence)
    assert "omega_box" in vars(evidence)  # the rigorous bound was asked for (lazily)
    assert result.verdict == "fails"
    w = result.witness
    c = 0.01
    lhs = (1 + c) ** 4 + (1 + c) ** 4 - 2.0  # J(x + c beta) - J(x) at x = beta = (1, -1)
    assert lhs == pytest.approx(w["lhs_abs_Delta_J"], rel=1e-12)
    # delta_0 = 4 (grad = 4 x^3); the bound uses sqrt(nN) * (C1's spectral bound) >= the Frobenius norm.
    assert w["rhs_printed"] == pytest.approx(c * 1 * 4.0 + 0.5 * c * c * w["omega_0_rigorous_upper"] ** 2, rel=1e-12)
    assert w["omega_0_rigorous_upper"] >= math.sqrt(2) * 12 * (1 + c) ** 2 * (1 - 1e-12)
    assert lhs > w["rhs_printed"]


# ---------------------------------------------------------------- the registry and the evidence


@pytest.fixture(scope="module")
def evidences():
    """Two setups that reach different branches: consensus/Bernoulli (constant Hessian, exact proofs) and
    role-assignment/segmented-uniform (estimated Hessian, |beta_ij| != 1, a diverging standard controller)."""
    return {
        "consensus": ProofEvidence(make_task("consensus"), paper_gains(**CONSENSUS_GAINS), 1.0,
                                   runs=1, iters=40, seed=0),
        "role-assignment": ProofEvidence(make_task("role-assignment"), paper_gains(**TABLE1_GAINS), 0.5,
                                         "segmented-uniform", runs=1, iters=20, seed=0),
    }


@pytest.mark.parametrize("setup", ["consensus", "role-assignment"])
@pytest.mark.parametrize("name", CLAIMS.names)
def test_each_claim_returns_a_verdict_named_after_itself(evidences, setup, name):
    claim = CLAIMS[name]
    result = claim.check(evidences[setup])
    assert isinstance(result, Verdict)
    assert result.name == claim.name == name
    assert result.method and result.detail
    assert result.statement == claim.statement and claim.where
    if result.corrected is not None:
        assert isinstance(result.corrected, Verdict)
        assert result.corrected.name == f"{name}_corrected" and result.corrected.statement
    for sub in result.checks:
        assert isinstance(sub, Verdict) and sub.method and sub.detail
    if result.fails:
        assert result.witness is not None
    json.loads(result.to_json())  # plain JSON (allow_nan=False)


def test_check_proofs_iterates_the_registry_in_order():
    results = check_proofs(make_task("consensus"), paper_gains(**CONSENSUS_GAINS), 1.0, runs=1, iters=20, seed=0)
    assert tuple(results) == CLAIMS.names == CLAIM_NAMES
    assert all(isinstance(v, Verdict) and v.name == name for name, v in results.items())


def test_eq3a_does_not_depend_on_which_claims_ran_before():
    """eq. (3A)'s Monte Carlo continues the drawn pairs' stream whether or not they were drawn yet."""
    def make():
        return ProofEvidence(make_task("consensus", N=2, n=2), paper_gains(**CONSENSUS_GAINS), 1.0, "normal",
                             runs=1, iters=20, seed=4)

    alone = CLAIMS["eq3A"].check(make())
    evidence = make()
    CLAIMS["eq13"].check(evidence)
    after = CLAIMS["eq3A"].check(evidence)
    assert alone.to_dict() == after.to_dict()
    assert alone.data["rows"][0]["ci_half_width_max"] > 0  # Monte Carlo: the stream was read


def test_evidence_refuses_bad_input():
    from bcast.errors import InputError

    import bcast

    task, gains = make_task("consensus"), paper_gains(**CONSENSUS_GAINS)
    with pytest.raises(InputError, match="e must be > 0"):  # e is validated once, by its keyword, in the facade
        bcast.proofs(task, gains=gains, e=0.0)
    with pytest.raises(InputError):
        ProofEvidence(task, gains, 1.0, iters=1)
    with pytest.raises(TypeError):
        ProofEvidence(task, gains, 1.0, sample=[])  # not a part's name


def test_interval_program_evaluate_matches_the_box_call():
    import sympy
    from mpmath import iv

    from bcast.theory.intervals import IntervalProgram

    x, y = sympy.symbols("x y")
    program = IntervalProgram([x**2 * y - sympy.exp(y)], (x, y))
    (box,) = program([1.0, -1.0], [2.0, 0.5])
    (direct,) = program.evaluate([iv.mpf([1.0, 2.0]), iv.mpf([-1.0, 0.5])])
    assert (box.a, box.b) == (direct.a, direct.b)
    assert direct.a <= 4 * 0.5 - math.exp(0.5) <= direct.b  # a point value lies in the enclosure
    with pytest.raises(ValueError):
        program.evaluate([iv.mpf(1.0)])


def test_a_non_finite_witness_is_null_in_json():
    """One JSON policy (bcast.jsonio): a NaN in a witness is null, never the string "nan"."""
    task, gains = make_task("consensus", N=2, n=1), paper_gains(**CONSENSUS_GAINS)
    x = np.array([[[1.0], [np.nan]]])
    sample = step_sample(task, gains, 1.0, x, np.ones((1, 2, 1)), np.array([0]))
    result = _check("saturation_bound", task, gains, 1.0, samples=[sample])
    assert result.verdict == "holds"  # a NaN state is no input of the claim: no witness
    w = json.loads(result.to_json())["data"]["float_candidate"]
    assert w["x(2k)"] == [[1.0], [None]] and w["d_ij"] is None


def test_c1_on_the_segment_box_is_decided_for_a_task_written_with_sums():
    """The rigorous omega_0 that eq. (18)'s witness needs: per template at N = 50 (the whole J is never
    built), and at small N the same verdict as the written-out task, each bound above every sampled
    Hessian norm."""
    from bcast.proofs_checks.taylor import box_omega
    from bcast.theory.tasks import task_from_expression
    from bcast.theory.tasks.base import circle_targets
    from tests.test_long_texts import PAIRWISE, written_out

    gains = paper_gains(1, 0, 1, "0.01", "0.1")
    for N, texts in ((4, (PAIRWISE, None)), (50, (PAIRWISE,))):
        targets = circle_targets(N)
        omegas = []
        for text in texts:
            task = task_from_expression(text or written_out(N, targets), N=N, n=2, targets=targets)
            assert (task.structure is not None) == (text is not None)
            evidence = ProofEvidence(task, gains, 0.5, runs=1, iters=20, seed=0)
            omega, verdict = box_omega(task, evidence.samples)
            assert verdict.verdict == "holds" and omega is not None, (N, verdict)
            assert verdict.method.startswith("kernel: c1.templates" if text else "kernel:"), verdict.method
            sampled = max(t.omega_spec for t in evidence.taylors)
            assert omega >= sampled * (1 - 1e-12), (N, omega, sampled)
            omegas.append(omega)
        assert all(math.isfinite(o) for o in omegas)
