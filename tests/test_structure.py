"""Structured tasks (theory/tasks/structure.py): J as templates over index sets, against its expansion.

The template numerics (vectorised over the index arrays, from one sympy expression per template)
are held to today's compile_task on the expanded sympy J at small N, for cost, gradient and Hessian,
and to finite differences; the index arrays to numpy's own pair order; the sum form never builds
the sympy of the whole J.
"""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bcast.errors import InputError
from bcast.theory import codegen
from bcast.theory.tasks import task_from_expression
from bcast.theory.tasks.structure import Structure, pair_indices
from tests.tolerances import COMPILED_VS_SYMPY_RTOL, FD_RTOL, FD_STEP

#: Templates of every kind: robots, pairs, literal robots inside a template, plain terms, signs.
TEXTS = [
    "sum(i, norm2(x_i - p_i)) + sum(i<j, exp(-norm2(x_i - x_j)))",
    "sum(i, sqrt(1 + norm2(x_i - p_i)))",
    "sum(i<j, norm2(x_i - x_j - (p_i - p_j))) + norm2(x_1 - p_1)",
    "x_2_1**2 - sum(i<j, (x_i_1 - x_j_2)*x_i_2) + sum(i, norm2(x_i - x_1))",
    "-sum(i, log(1 + (x_i_1 - p_i_2)**2)) + 3*x_1_2**3 + sum(i<j, 1/(1 + norm2(x_i - x_j)))",
]


def _task(text, N, n=2, seed=0):
    rng = np.random.default_rng(seed)
    targets = rng.integers(-5, 6, size=(N, n)).astype(float) / 2
    return task_from_expression(text, N=N, n=n, targets=targets, x0=np.zeros((N, n)))


def _expanded(task):
    """Today's path: the sympy expression of the whole (expanded) J, compiled by compile_task."""
    return codegen.compile_task(task.expr, task.symbols, task.N, task.n)


@pytest.mark.parametrize("text", TEXTS)
@pytest.mark.parametrize("N", [1, 2, 3, 5])
def test_template_numerics_match_the_expanded_task(text, N):
    if "x_2_1" in text and N < 2:
        pytest.skip("the text names robot 2")
    task = _task(text, N)
    assert isinstance(task.structure, Structure)
    assert "expr" not in task.__dict__  # the sum form built no sympy of the whole J
    x = np.random.default_rng(N).normal(size=(4, N, 2)) * 1.5
    expanded = _expanded(task)
    np.testing.assert_allclose(task.cost(x), expanded.cost(x), rtol=COMPILED_VS_SYMPY_RTOL, atol=1e-12)
    np.testing.assert_allclose(task.gradient(x), expanded.gradient(x), rtol=COMPILED_VS_SYMPY_RTOL, atol=1e-12)
    np.testing.assert_allclose(task.hessian(x), expanded.hessian(x), rtol=COMPILED_VS_SYMPY_RTOL, atol=1e-12)
    dense = task.hessian(x[0])
    np.testing.assert_allclose(task.structure.hessian_sparse(x[0]).toarray(), dense, rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("text", TEXTS)
def test_template_gradient_and_hessian_match_finite_differences(text):
    task = _task(text, 4, seed=3)
    x = np.random.default_rng(7).normal(size=(4, 2))
    flat = x.ravel()
    for k in range(flat.size):
        h = FD_STEP * (1 + abs(flat[k]))
        up, down = flat.copy(), flat.copy()
        up[k] += h
        down[k] -= h
        fd_gradient = (task.cost(up.reshape(4, 2)) - task.cost(down.reshape(4, 2))) / (2 * h)
        fd_hessian = (task.gradient(up.reshape(4, 2)) - task.gradient(down.reshape(4, 2))).ravel() / (2 * h)
        assert fd_gradient == pytest.approx(task.gradient(x).ravel()[k], rel=FD_RTOL, abs=FD_RTOL)
        np.testing.assert_allclose(fd_hessian, task.hessian(x)[k], rtol=FD_RTOL, atol=FD_RTOL)


def test_hessian_blocks_name_the_robots_of_each_term():
    task = _task("sum(i, norm2(x_i - p_i)) + sum(i<j, exp(-norm2(x_i - x_j))) + x_3_1**2", 4)
    blocks = task.structure.hessian_blocks(np.zeros((4, 2)))
    (r0, b0), (r1, b1), (r2, b2) = blocks
    assert r0.shape == (4, 1) and b0.shape == (4, 2, 2)
    assert r1.shape == (6, 2) and b1.shape == (6, 4, 4)
    assert r1.tolist() == [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]
    assert r2.tolist() == [[2]] and b2[0].tolist() == [[2.0, 0.0], [0.0, 0.0]]
    np.testing.assert_array_equal(b0, np.broadcast_to(2 * np.eye(2), (4, 2, 2)))


@settings(max_examples=50)
@given(st.integers(0, 60), st.data())
def test_pair_indices_are_numpys_i_major_order(N, data):
    first, second = np.triu_indices(N, 1)
    size = first.size
    start = data.draw(st.integers(0, size))
    stop = data.draw(st.integers(start, size))
    i, j = pair_indices(N, start, stop)
    assert i.tolist() == first[start:stop].tolist() and j.tolist() == second[start:stop].tolist()


def test_blocks_do_not_change_the_sum(monkeypatch):
    """The sequential sum carries across blocks of assignments: the same bits whatever the block size."""
    from bcast.theory.tasks import structure

    task = _task(TEXTS[0], 30)
    x = np.random.default_rng(1).normal(size=(3, 30, 2)) * 4
    whole = task.cost(x)
    monkeypatch.setattr(structure, "BLOCK_ELEMENTS", 7)
    assert np.array_equal(task.cost(x), whole)
    assert np.array_equal(task.cost(x[1:2]), whole[1:2])  # a state's J does not depend on its batch


def test_swarm_sized_tasks_are_accepted_without_expanding():
    text = "sum(i, norm2(x_i - p_i)) + sum(i<j, exp(-norm2(x_i - x_j)))"
    N = 5000  # 10,000 coordinates
    targets = np.stack([np.arange(N), np.zeros(N)], axis=1) * 6.0
    task = task_from_expression(text, N=N, n=2, targets=targets, x0=targets + 1)
    assert task.structure.assignments == N + N * (N - 1) // 2
    assert "expr" not in task.__dict__ and "symbols" not in task.__dict__
    J = task.cost((targets + 1)[None])
    assert J.shape == (1,) and J[0] == pytest.approx(2.0 * N + (N - 1) * np.exp(-36.0), rel=1e-12)


def test_without_sums_the_symbolic_limit_stays_and_says_how_to_lift_it():
    with pytest.raises(InputError, match="write J with sums"):
        task_from_expression("x_1_1**2 + x_201_2", N=201, n=2)


def test_bad_template_text_fails_when_the_task_is_built():
    with pytest.raises(InputError, match="division by zero"):
        task_from_expression("sum(i, x_i_1/(p_i_1 - p_i_1))", N=3, n=1, targets=np.ones((3, 1)))


def test_a_product_or_a_sum_inside_a_function_is_not_a_sum_of_templates():
    for text in ("prod(i, x_i_1)", "log(1 + sum(i, x_i_1**2))", "sum(i, sum(j, x_i_1*x_j_1))"):
        task = task_from_expression(text, N=3, n=1)
        assert task.structure is None and task.cost(np.ones((1, 3, 1))).shape == (1,)
