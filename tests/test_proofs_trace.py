"""bcast.proofs_checks.trace reproduces bcast.sim.reference (the oracle) on the same seed."""
import numpy as np
import pytest

import bcast.sim.reference
from bcast.proofs_checks.trace import trace
from tests.tolerances import PROOF_TRACE_VS_REFERENCE_RTOL
from bcast.theory.gains import CONSENSUS_GAINS, TABLE1_GAINS, paper_gains
from bcast.theory.perturbations import make_perturbation
from bcast.theory.tasks import make_task


def _close(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    assert np.array_equal(np.isnan(a), np.isnan(b))
    same = (a == b) | np.isnan(a)  # also equal infinities of a diverged run
    ok = ~same
    with np.errstate(all="ignore"):
        scale = np.maximum(np.abs(b[ok]), 1.0)
        assert np.all(np.abs(a[ok] - b[ok]) <= PROOF_TRACE_VS_REFERENCE_RTOL * scale)


CASES = [
    ("role-assignment", TABLE1_GAINS, 0.5, "modified", "bernoulli", 120),
    ("role-assignment", TABLE1_GAINS, 0.5, "standard", "bernoulli", 40),
    ("consensus", CONSENSUS_GAINS, 1.0, "modified", "segmented-uniform", 121),
    ("consensus", CONSENSUS_GAINS, 1.0, "standard", "normal", 300),
]


@pytest.mark.parametrize("name,gains,e,controller,perturbation,iters", CASES)
def test_trace_equals_reference(name, gains, e, controller, perturbation, iters):
    task = make_task(name)
    g = paper_gains(**gains)
    kw = dict(controller=controller, e=e if controller == "modified" else None,
              perturbation=make_perturbation(perturbation), runs=2, iters=iters, seed=11)
    tr = trace(task, g, **kw)
    ref = bcast.sim.reference.simulate(task, gains=g, record_positions=True, **kw)
    _close(tr.cost, ref.cost)
    assert np.array_equal(tr.divergence_step, ref.divergence_step)
    P = tr.pairs
    # x(2j) of every run; NaN after divergence in both.
    reached = ref.positions[:, : 2 * P + 1 : 2]
    _close(np.where(np.isnan(reached), np.nan, tr.x_even), reached)
    _close(tr.x_odd, np.where(tr.alive[..., None, None], ref.positions[:, 1 : 2 * P : 2], np.nan))
    _close(tr.ahat, np.where(tr.alive, ref.ahat, np.nan))
    # The traced pair internals satisfy the loop's own equations (10) and (1).
    alive = tr.alive
    x_odd_from_beta = tr.x_even[:, :P] + tr.c_even[None, :, None, None] * tr.beta
    assert np.allclose(tr.x_odd[alive], x_odd_from_beta[alive], rtol=1e-12, atol=0)
    assert np.allclose(tr.delta_J[alive], (tr.y_odd - tr.y_even)[alive], rtol=0, atol=0)


def test_trace_run_does_not_depend_on_runs():
    task = make_task("consensus")
    g = paper_gains(**CONSENSUS_GAINS)
    one = trace(task, g, e=1.0, runs=1, iters=50, seed=5)
    three = trace(task, g, e=1.0, runs=3, iters=50, seed=5)
    assert np.array_equal(one.cost[0], three.cost[0])
    assert np.array_equal(one.beta[0], three.beta[0])
