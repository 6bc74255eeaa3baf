"""The guesses of bcast.paper_repro.guesses (never readings) and what the rescaling claim implies for consensus.

- ``guesses.simulate`` with the undo kept is the engine, bit for bit (numpy and compiled backends), so the
  only difference the guess makes is the one line it changes;
- without the undo it is a literal scalar loop of eq. (4)/(7) with the -xi_i2 term left out;
- ``consensus_step.check``: its proof holds for the paper's consensus gains, the inequality it proves holds on
  drawn states, and where its condition fails the inequality can fail (the condition is needed).
"""
import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from bcast.paper_repro import consensus_step, experiments, guesses
from bcast.paper_repro.paper_numbers import CONSENSUS
from bcast.sim.engine import simulate
from bcast.theory.gains import paper_gains
from bcast.theory.perturbations import make_perturbation
from bcast.theory.tasks import make_task
from tests.tolerances import GUESS_VS_LITERAL_RTOL

TASK = make_task("consensus")
GAINS = experiments.gains_of(CONSENSUS["gains"])
CASES = [("standard", {}), ("modified", {"e": 1.0}), ("modified", {"e": 0.3, "limit": "euclidean"}),
         ("cdrm", {"c_bar": 0.5})]


@pytest.mark.parametrize("controller, options", CASES)
@pytest.mark.parametrize("backend", ["numpy", "auto"])
def test_with_the_undo_it_is_the_engine_bit_for_bit(controller, options, backend):
    kw = dict(gains=GAINS, perturbation=make_perturbation("bernoulli"), runs=7, iters=1500, seed=3, threshold=5.0)
    mine = guesses.simulate(TASK, controller=controller, undo=True, **kw, **options)
    engine = simulate(TASK, controller=controller, backend=backend, **kw, **options)
    np.testing.assert_array_equal(mine["convergence_time"], engine.convergence_time)
    np.testing.assert_array_equal(mine["divergence_step"], engine.divergence_step)
    np.testing.assert_array_equal(mine["final_positions"], engine.final_positions)


def _literal(task, gains, e, betas, iters, threshold):
    """One run of the guess, one step and one robot at a time: eq. (4)/(7) without -xi_i2 at odd k."""
    N, n = task.N, task.n
    x = [[float(v) for v in row] for row in np.asarray(task.x0, dtype=float)]
    conv = -1
    xi1, xi3 = None, None
    for k in range(iters + 1):
        J = float(task.cost(np.array(x)))
        if conv < 0 and J <= threshold:
            conv = k
        if k == iters:
            break
        c, a = float(gains.c(k)), float(gains.a(k))
        if k % 2 == 0:
            beta = betas[k // 2]
            xi1, xi3 = beta, J
            for i in range(N):
                for j in range(n):
                    x[i][j] += c * beta[i][j]
        else:
            delta_J = J - xi3
            for i in range(N):
                for j in range(n):
                    d = a * (delta_J / c) * (1.0 / xi1[i][j])
                    step = d if e is None else math.copysign(min(abs(d), e), d)
                    x[i][j] -= step  # no -xi_i2 = -c beta: the perturbation stays
    return conv, np.array(x)


@pytest.mark.parametrize("controller, e", [("standard", None), ("modified", 1.0)])
def test_without_the_undo_it_is_the_literal_loop(controller, e):
    iters, runs, seed = 1200, 3, 5
    out = guesses.simulate(TASK, controller=controller, gains=GAINS, perturbation=make_perturbation("bernoulli"),
                           runs=runs, iters=iters, seed=seed, threshold=5.0, **({"e": e} if e else {}))
    law = make_perturbation("bernoulli")
    for r, child in enumerate(np.random.SeedSequence(seed).spawn(runs)):
        rng = np.random.default_rng(child)
        betas = [law.sample(rng, (1, TASK.N, TASK.n))[0].tolist() for _ in range((iters + 1) // 2)]
        conv, x = _literal(TASK, GAINS, e, betas, iters, 5.0)
        assert out["convergence_time"][r] == conv
        np.testing.assert_allclose(out["final_positions"][r], x, rtol=GUESS_VS_LITERAL_RTOL,
                                   atol=GUESS_VS_LITERAL_RTOL * np.abs(x).max())


def test_the_guess_keeps_each_perturbation():
    """Two steps from x(0): the registered controller returns to x(0) - d, the guess to x(0) + c beta - d."""
    kw = dict(gains=GAINS, perturbation=make_perturbation("bernoulli"), runs=1, iters=2, seed=0, threshold=5.0)
    undone = guesses.simulate(TASK, controller="standard", undo=True, **kw)["final_positions"][0]
    kept = guesses.simulate(TASK, controller="standard", **kw)["final_positions"][0]
    beta = make_perturbation("bernoulli").sample(np.random.default_rng(np.random.SeedSequence(0).spawn(1)[0]),
                                                 (1, TASK.N, TASK.n))[0]
    np.testing.assert_allclose(kept - undone, float(GAINS.c(0)) * beta, rtol=0, atol=1e-12)


# ---------------------------------------------------------------- what follows for consensus


def test_the_one_step_comparison_is_proved_for_the_paper_gains():
    verdict = consensus_step.check(TASK, GAINS, CONSENSUS["e"], make_perturbation("bernoulli"))
    assert verdict.verdict == "holds"
    lo = verdict.data["values"]["2 a(0) m"]["lower"]
    assert lo == pytest.approx(2 * float(GAINS.a(0)) * TASK.N * TASK.n, rel=1e-12) and lo < 1


def test_the_proof_does_not_apply_where_its_condition_fails():
    big = paper_gains(a0=40, av=450, ap=0.95, c0=0.26, cp=0.16)  # 2 a(0) m > 1: the step can pass the minimum
    assert consensus_step.check(TASK, big, 1.0, make_perturbation("bernoulli")).verdict == "unknown"
    assert consensus_step.check(TASK, GAINS, 1.0, make_perturbation("uniform")).verdict == "unknown"
    role = make_task("role-assignment")
    assert consensus_step.check(role, GAINS, 1.0, make_perturbation("bernoulli")).verdict == "unknown"


def _pair_costs(x, beta, a, c, e):
    """J after the standard and after the modified pair of steps from x with beta (consensus, exact formulas)."""
    J = TASK.cost
    delta_J = float(J(x + c * beta) - J(x))
    d = a * (delta_J / c) / beta
    return float(J(x - d)), float(J(x - np.clip(d, -e, e))), bool(np.abs(d).max() > e)


@given(seed=st.integers(0, 2**32 - 1), scale=st.floats(20, 1000), k=st.integers(0, 4000), e=st.floats(0.05, 5))
def test_where_the_limit_acts_the_standard_pair_lands_no_higher(seed, scale, k, e):
    """The proved inequality on drawn states, at any e the proof covers for these gains (e (1 - 2am) >= acm)."""
    rng = np.random.default_rng(seed)
    x = np.asarray(TASK.targets, dtype=float) + scale * rng.standard_normal((TASK.N, TASK.n))
    beta = rng.choice([-1.0, 1.0], size=(TASK.N, TASK.n))
    a, c = float(GAINS.a(2 * k + 1)), float(GAINS.c(2 * k))
    m = TASK.N * TASK.n
    assert e * (1 - 2 * a * m) >= a * c * m  # inside the proof's condition
    standard, modified, limited = _pair_costs(x, beta, a, c, e)
    assume(limited)
    assert standard <= modified * (1 + 1e-12)


def test_without_the_condition_the_limited_step_can_land_lower():
    """The condition is needed: with 2 a m > 2 the standard step overshoots the minimum along its own direction."""
    rng = np.random.default_rng(0)
    a, c, e = 0.2, 0.26, 1.0  # 2 a m = 4.8
    for _ in range(100):
        x = np.asarray(TASK.targets, dtype=float) + 10 * rng.standard_normal((TASK.N, TASK.n))
        beta = rng.choice([-1.0, 1.0], size=(TASK.N, TASK.n))
        standard, modified, limited = _pair_costs(x, beta, a, c, e)
        if limited and modified < standard:
            return
    pytest.fail("no state where the limited step lands lower, though 2 a m > 2")
