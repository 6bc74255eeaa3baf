"""Property tests of the proof checks (bcast.proofs_checks.claims) on hypothesis-drawn states.

Every test recomputes the claim it checks from the paper's formulas, so a
wrong verdict or a witness that does not reproduce fails the test.
"""
import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from bcast.proofs_checks import claims, symbolic
from bcast.proofs_checks.taylor import taylor_data
from bcast.proofs_checks.trace import effective_gain, gamma, step_sample, trace
from tests.strategies import c4_gains, proof_step_samples, proof_tasks, saturation_levels
from tests.tolerances import PROOF_IDENTITY_RTOL
from bcast.theory.conditions_gains import check_c4
from bcast.theory.gains import CONSENSUS_GAINS, TABLE1_GAINS, paper_gains
from bcast.theory.perturbations import PERTURBATION_NAMES, make_perturbation
from bcast.theory.tasks import make_task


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
    result = claims.check_saturation_bound([sample], e, task.n)
    assert result.verdict == ("holds" if np.isfinite(sample.d).all() else "fails")


@given(data=st.data(), task=proof_tasks(), gains=c4_gains())
def test_saturation_bound_detects_an_unlimited_step(data, task, gains):
    sample = data.draw(proof_step_samples(task, gains, 1.0, "bernoulli"))
    size = np.abs(sample.d).max()
    assume(np.isfinite(size) and size > 0)
    e = 0.5 * float(size)  # some element of d is beyond e by construction
    sample = step_sample(task, gains, e, sample.x, sample.beta, sample.k)
    sample.u_odd = -sample.c_even[:, None, None] * sample.beta - sample.d  # the standard step, unlimited
    result = claims.check_saturation_bound([sample], e, task.n)
    assert result.verdict == "fails"
    w = result.witness
    i, j = w["robot_i"] - 1, w["coordinate_j"] - 1
    assert abs(sample.d[w["row"], i, j]) > e


# ---------------------------------------------------------------- eq. (13) and (14)-(16)


@given(data=st.data(), task=proof_tasks(), gains=c4_gains(), e=saturation_levels)
def test_eq13_equality_holds_for_bernoulli(data, task, gains, e):
    sample = data.draw(proof_step_samples(task, gains, e, "bernoulli"))
    ok = np.isfinite(sample.delta_J)
    lhs = gamma(sample.d, e)[ok]
    rhs = claims.eq13_rhs(sample, e)[ok]
    assert np.all(_rel(lhs, rhs) <= PROOF_IDENTITY_RTOL)
    result = claims.check_eq13([sample], e, make_perturbation("bernoulli"))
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
    result = claims.check_eq13([sample], e, make_perturbation("segmented-uniform"))
    assert result.verdict == "fails"
    assert result.corrected["verdict"] == "holds"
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
    result = claims.check_eq14([sample], e, make_perturbation(perturbation))
    assert result.verdict == "holds"


@given(data=st.data(), task=proof_tasks(), gains=c4_gains(), e=saturation_levels)
def test_eq15_eq16_hold_for_bernoulli(data, task, gains, e):
    sample = data.draw(proof_step_samples(task, gains, e, "bernoulli"))
    for check in (claims.check_eq15, claims.check_eq16):
        assert check([sample], e, make_perturbation("bernoulli")).verdict == "holds"


@given(data=st.data(), task=proof_tasks(), gains=c4_gains())
def test_eq15_eq16_fail_for_segmented_uniform(data, task, gains):
    draft = data.draw(proof_step_samples(task, gains, 1.0, "segmented-uniform", max_rows=1))
    e = _e_between(draft)
    assume(e is not None)
    seg = make_perturbation("segmented-uniform")
    sample = step_sample(task, gains, e, draft.x, draft.beta, draft.k)
    assert claims.check_eq15([sample], e, seg).verdict == "fails"
    # All elements saturated: e below every |d_ij|, so eq. (16)'s branch |Delta J| > c e / a applies.
    e_small = 0.5 * float(np.abs(draft.d[0]).min())
    saturated = step_sample(task, gains, e_small, draft.x, draft.beta, draft.k)
    r16 = claims.check_eq16([saturated], e_small, seg)
    assert r16.verdict == "fails" and r16.corrected["verdict"] == "holds"
    i, j = r16.witness["robot_i"] - 1, r16.witness["coordinate_j"] - 1
    assert abs(abs(r16.witness["rhs_ij"]) - e_small / abs(draft.beta[0, i, j])) <= 1e-9 * e_small


def test_symbolic_case_proofs():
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
    result = claims.check_ahat_bounds([sample], e)
    assert result.corrected["verdict"] == "holds"
    assert result.verdict == ("fails" if unsaturated.any() else "unknown")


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
    result = claims.check_eq18([sample], [taylor_data(task, sample)], task.n, task.N)
    assert result.corrected["verdict"] == "holds"
    assert result.corrected["witness"] is None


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
    taylor = taylor_data(task, sample)
    result = claims.check_eq18([sample], [taylor], n, N)
    assert result.verdict == "fails"
    w = result.witness
    lhs = abs(float(task.cost(x + c * beta)[0] - task.cost(x)[0]))
    omega = 2.0 * math.sqrt(n * N)  # Frobenius norm of 2I, the reading most generous to eq. (18)
    rhs = c * n * w["delta_0"] + 0.5 * c * c * n * n * omega ** 2
    assert w["delta_0"] == pytest.approx(2.0 * s)
    assert lhs == pytest.approx(w["lhs_abs_Delta_J"], rel=1e-12)
    assert rhs == pytest.approx(w["rhs_printed"], rel=1e-12)
    assert lhs > rhs
    assert result.corrected["verdict"] == "holds"


# ---------------------------------------------------------------- (3A)


def test_eq3a_exact_enumeration_for_consensus_bernoulli():
    task = make_task("consensus", N=2, n=2)
    result = claims.check_eq3a(task, make_perturbation("bernoulli"), [task.x0], np.random.default_rng(0))
    assert result.verdict == "unknown"  # (3A) is asymptotic: exact means at four c cannot prove it
    # Quadratic J and symmetric beta: the mean is exactly grad J (bias only rounding).
    assert max(row["relative_bias"] for row in result.data["rows"]) < 1e-12


def test_eq3a_fails_for_uniform_and_the_witness_reproduces():
    task = make_task("consensus", N=2, n=2)
    result = claims.check_eq3a(task, make_perturbation("uniform"), [task.x0], np.random.default_rng(1))
    assert result.verdict == "fails"
    w = result.witness
    x, beta, c = np.array(w["x"]), np.array(w["beta_with_beta_11_zero"]), w["c"]
    assert beta[0, 0] == 0.0
    delta_J = float(task.cost(x + c * beta) - task.cost(x))
    assert delta_J == pytest.approx(w["Delta_J"]) and delta_J != 0.0


# ---------------------------------------------------------------- sums of ahat, C4'


def test_table1_gains_give_a_finite_sum_of_ahat():
    gains = paper_gains(**TABLE1_GAINS)
    tr = trace(make_task("role-assignment"), gains, e=0.5, runs=1, iters=200, seed=0)
    c4 = check_c4(gains)
    result = claims.check_ahat_sum_diverges(tr, c4, gains)
    assert result.verdict == "fails"
    total, per_pair = claims.sum_a_closed_form(gains)
    assert total == pytest.approx(_c4_value(c4), rel=1e-9)
    assert np.nansum(tr.ahat[0]) <= per_pair
    direct = sum(2.1 / (j + 151) ** 1.55 for j in range(200_000))
    assert direct < per_pair < direct + 2.1 * 200_150 ** -0.55 / 0.55 + 1e-12
    prime = claims.check_c4prime(c4, claims.partial_sums(tr))
    assert prime.verdict == "fails"
    subs = {s["name"]: s["verdict"] for s in prime.data["sub_checks"]}
    assert subs["sum_ahat_diverges"] == "fails"
    assert subs["ahat_to_zero"] == "holds" and subs["sum_ahat_sq_over_c_sq_converges"] == "holds"


def _c4_value(c4):
    return next(s for s in c4.checks if s.name == "sum_a_diverges").witness["value"]


def test_consensus_gains_sum_of_ahat_is_unknown_and_tracks_sum_a():
    gains = paper_gains(**CONSENSUS_GAINS)
    tr = trace(make_task("consensus"), gains, e=1.0, runs=1, iters=400, seed=0)
    result = claims.check_ahat_sum_diverges(tr, check_c4(gains), gains)
    assert result.verdict == "unknown"
    run = result.data["partial_sums"]["runs"][0]
    assert all(0 < r <= 1 for r in run["ratio"])
    assert run["sum_ahat"][-1] == pytest.approx(np.nansum(tr.ahat[0]))


def test_instability_reports_the_reference_divergence_step():
    import bcast.sim.reference

    task, gains = make_task("role-assignment"), paper_gains(**TABLE1_GAINS)
    std = trace(task, gains, controller="standard", runs=2, iters=60, seed=3)
    mod = trace(task, gains, controller="modified", e=0.5, runs=2, iters=60, seed=3)
    result = claims.check_instability(std, mod, 0.5, task, gains, make_perturbation("bernoulli"))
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
        assert result.data["modified_bounded"]["verdict"] == "unknown"  # only sampled
    else:
        assert result.verdict == "unknown"


def test_instability_witness_recomputed_by_hand():
    """The witness's printed x(0) and signs, run through eq. (4) by hand, leave the bound at the printed k."""
    task, gains = make_task("role-assignment"), paper_gains(**TABLE1_GAINS)
    std = trace(task, gains, controller="standard", runs=1, iters=20, seed=0)
    mod = trace(task, gains, controller="modified", e=0.5, runs=1, iters=20, seed=0)
    w = claims.check_instability(std, mod, 0.5, task, gains, make_perturbation("bernoulli")).witness
    x = np.array(w["x(0)"])
    for j, beta in enumerate(np.array(w["beta(2j), j < m"])):
        k = 2 * j
        c_even, a_odd, c_odd = float(gains.c(k)), float(gains.a(k + 1)), float(gains.c(k + 1))
        delta_J = float(task.cost(x + c_even * beta) - task.cost(x))
        x = x - a_odd * (delta_J / c_odd) / beta  # x(2k+2) = x(2k) + c beta - c beta - d, eq. (4)
    assert 2 * len(w["beta(2j), j < m"]) == w["k"]
    assert np.abs(x).max() > 1e8
    # the float recomputation lies in the interval enclosure (its lower end and width are printed)
    check = w["interval_check"]
    lower = check["lower_bound_max_abs_x(k)"]
    assert lower <= np.abs(x).max() <= lower + check["largest_enclosure_width"]


def test_instability_interval_check_refuses_a_bounded_run():
    """The interval re-check must be able to fail: a consensus run never leaves the bound."""
    task, gains = make_task("consensus"), paper_gains(**CONSENSUS_GAINS)
    tr = trace(task, gains, controller="standard", runs=1, iters=8, seed=0)
    check = claims.verify_standard_divergence(task, gains, task.x0, tr.beta[0, :4], 8, 1e8)
    assert not check["verified"] and check["lower_bound_max_abs_x(k)"] < 1e3


def test_instability_with_a_continuous_perturbation_is_not_proved():
    task, gains = make_task("role-assignment"), paper_gains(**TABLE1_GAINS)
    p = make_perturbation("segmented-uniform")
    std = trace(task, gains, controller="standard", perturbation=p, runs=1, iters=20, seed=0)
    mod = trace(task, gains, controller="modified", e=0.5, perturbation=p, runs=1, iters=20, seed=0)
    result = claims.check_instability(std, mod, 0.5, task, gains, p)
    assert result.verdict in ("unknown", "fails")
    if result.verdict == "unknown" and std.divergence_step[0] >= 0:
        assert "probability 0" in result.detail


def test_printed_eq18_fails_rigorously_for_a_quartic_with_a_box_bound():
    """Non-constant Hessian: the violation must survive C1's rigorous interval bound on the box."""
    from bcast.proofs_checks.taylor import box_omega
    from bcast.theory.tasks import task_from_expression

    task = task_from_expression("x_1_1**4 + x_2_1**4", N=2, n=1)
    gains = paper_gains(1, 0, 1, "0.01", "0.1")
    beta = np.array([[[1.0], [-1.0]]])
    sample = step_sample(task, gains, 1.0, 1.0 * beta, beta, np.array([0]))
    taylor = taylor_data(task, sample)
    assert not taylor.rigorous
    result = claims.check_eq18([sample], [taylor], 1, 2, lambda: box_omega(task, [sample]))
    assert result.verdict == "fails"
    w = result.witness
    c = 0.01
    lhs = (1 + c) ** 4 + (1 + c) ** 4 - 2.0  # J(x + c beta) - J(x) at x = beta = (1, -1)
    assert lhs == pytest.approx(w["lhs_abs_Delta_J"], rel=1e-12)
    # delta_0 = 4 (grad = 4 x^3); the bound uses sqrt(nN) * (C1's spectral bound) >= the Frobenius norm.
    assert w["rhs_printed"] == pytest.approx(c * 1 * 4.0 + 0.5 * c * c * w["omega_0_rigorous_upper"] ** 2, rel=1e-12)
    assert w["omega_0_rigorous_upper"] >= math.sqrt(2) * 12 * (1 + c) ** 2 * (1 - 1e-12)
    assert lhs > w["rhs_printed"]
