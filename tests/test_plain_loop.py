"""The bench's plain Python loop (sim/plain_loop.py) simulates the same system as the reference.

Its streams differ from the engines' (the standard ``random`` module), so it is
compared by distribution: a two-sample Kolmogorov-Smirnov test of its convergence
times against the batched engine's, which equal the reference's run for run
(tests/test_sim_engine.py, tests/test_compiled.py).  The test can fail: it rejects
planted bugs, each a one-line slip in the loop's own source.
"""
import ast
import inspect

import numpy as np
import pytest
from scipy.stats import ks_2samp

from bcast.sim import engine, plain_loop
from bcast.theory.gains import CONSENSUS_E, CONSENSUS_GAINS
from bcast.theory.tasks import make_task
from tests.tolerances import PLAIN_LOOP_KS_ALPHA

ITERS, THRESHOLD = 1500, 5.0
LOOP_RUNS, ENGINE_RUNS = 150, 400


@pytest.fixture(scope="module")
def engine_times():
    task = make_task("consensus")
    result = engine.simulate(task, controller="modified", gains=CONSENSUS_GAINS, e=CONSENSUS_E, runs=ENGINE_RUNS,
                             iters=ITERS, threshold=THRESHOLD, seed=2, record_cost=False, record_ahat=False)
    return _censored(result.convergence_time)


def _censored(times):
    times = np.asarray(times)
    return np.where(times < 0, ITERS + 1, times)  # never converged: after the horizon


def _loop_times(runs_function=plain_loop.consensus_runs, e=CONSENSUS_E):
    task = make_task("consensus")
    return _censored(runs_function(task.x0.tolist(), task.targets.tolist(), CONSENSUS_GAINS, e, ITERS, THRESHOLD,
                                   LOOP_RUNS, seed=1, stop_at_convergence=True))


def _planted(old, new):
    """The loop with one line of its own source changed: a planted bug."""
    source = inspect.getsource(plain_loop)
    assert source.count(old) == 1, old
    namespace = {}
    exec(compile(source.replace(old, new), "planted_bug", "exec"), namespace)
    return namespace["consensus_runs"]


def test_plain_loop_has_the_reference_convergence_time_distribution(engine_times):
    loop = _loop_times()
    assert (loop <= ITERS).all()  # every run converges, as the engine's
    assert ks_2samp(loop, engine_times).pvalue > PLAIN_LOOP_KS_ALPHA


@pytest.mark.parametrize("old, new", [
    ("                        g = -e", "                        g = e"),  # gamma's lower clip with the wrong sign
    ("            xi3 = y\n", "            pass\n"),  # the memory xi3 never stored (eq. (3))
])
def test_the_distribution_test_rejects_planted_bugs(engine_times, old, new):
    assert ks_2samp(_loop_times(_planted(old, new)), engine_times).pvalue < PLAIN_LOOP_KS_ALPHA


def test_the_distribution_test_sees_a_quarter_larger_e(engine_times):
    """Power: e = 1.25 instead of the paper's 1 for consensus shortens the times enough to be rejected."""
    assert ks_2samp(_loop_times(e=1.25), engine_times).pvalue < PLAIN_LOOP_KS_ALPHA


def test_plain_loop_shares_no_code_with_bcast():
    tree = ast.parse(inspect.getsource(plain_loop))
    imported = {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names}
    imported |= {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    assert imported <= {"__future__", "math", "random"}
