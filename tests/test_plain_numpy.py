"""The swarm bench's plain numpy baseline (sim/plain_numpy.py) simulates the engine's system.

Its random numbers are one numpy Generator for all runs, not the engines' streams, so it is compared
by distribution: a two-sample Kolmogorov-Smirnov test of its final J against the engine's on the
pairwise task written with sums (the engine equals the reference run for run,
tests/test_structured_sim.py).  The test can fail: it rejects planted bugs and a quarter larger e.
"""
import ast
import inspect

import numpy as np
import pytest
from scipy.stats import ks_2samp

from bcast.sim import engine, plain_numpy
from bcast.sim.swarm_bench import PAIRWISE
from bcast.theory.tasks import task_from_expression
from bcast.theory.tasks.base import circle_targets
from bcast.theory.tasks.expression import EXPRESSION_E, EXPRESSION_GAINS
from tests.tolerances import PLAIN_LOOP_KS_ALPHA

N, ITERS, BASELINE_RUNS, ENGINE_RUNS = 6, 200, 150, 400


@pytest.fixture(scope="module")
def engine_costs():
    task = task_from_expression(PAIRWISE, N=N, n=2, targets=circle_targets(N))
    result = engine.simulate(task, runs=ENGINE_RUNS, iters=ITERS, seed=2, record_cost=False, record_ahat=False)
    return result.final_cost


def _baseline_costs(runs_function=plain_numpy.pairwise_runs, e=EXPRESSION_E):
    J, diverged = runs_function(np.zeros((N, 2)), circle_targets(N), EXPRESSION_GAINS, e, ITERS, BASELINE_RUNS,
                                seed=1)
    assert (diverged < 0).all()
    return J


def _planted(old, new):
    source = inspect.getsource(plain_numpy)
    assert source.count(old) == 1, old
    namespace = {}
    exec(compile(source.replace(old, new), "planted_bug", "exec"), namespace)
    return namespace["pairwise_runs"]


def test_the_baseline_has_the_engines_final_cost_distribution(engine_costs):
    assert ks_2samp(_baseline_costs(), engine_costs).pvalue > PLAIN_LOOP_KS_ALPHA


@pytest.mark.parametrize("old, new", [
    ("np.clip(d, -e, e)", "np.clip(d, 0.0, e)"),  # gamma's lower clip lost
    ("                y_even = J\n", "                pass\n"),  # the memory xi3 never stored (eq. (3))
    ("attraction = ((x - targets) ** 2)", "attraction = 1.5 * ((x - targets) ** 2)"),  # a different J
])
def test_the_distribution_test_rejects_planted_bugs(engine_costs, old, new):
    assert ks_2samp(_baseline_costs(_planted(old, new)), engine_costs).pvalue < PLAIN_LOOP_KS_ALPHA


def test_the_distribution_test_sees_a_quarter_larger_e(engine_costs):
    assert ks_2samp(_baseline_costs(e=1.25 * EXPRESSION_E), engine_costs).pvalue < PLAIN_LOOP_KS_ALPHA


def test_the_baseline_shares_no_code_with_bcast():
    tree = ast.parse(inspect.getsource(plain_numpy))
    imported = {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names}
    imported |= {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    assert imported <= {"__future__", "numpy"}
