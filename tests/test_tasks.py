"""Tasks (theory/tasks/): derivatives, layouts, validation, limits.

Per-family properties (closed forms vs sympy, metadata, defaults, parameter refusals,
formation's conditions) are in tests/test_task_families.py, parametrised over the registry.
"""
import functools

import numpy as np
import pytest
import sympy
from hypothesis import given
from hypothesis import strategies as st

from bcast.errors import InputError
from bcast.testing import strategies as S
from tests.tolerances import BATCH_VS_SINGLE_RTOL, FD_RTOL, FD_STEP
from bcast.theory import tasks as T


def central_difference(f, x, out_shape):
    flat = x.ravel()
    columns = []
    for k in range(flat.size):
        h = FD_STEP * (1 + abs(flat[k]))
        up, down = flat.copy(), flat.copy()
        up[k] += h
        down[k] -= h
        columns.append((f(up.reshape(x.shape)) - f(down.reshape(x.shape))) / (2 * h))
    return np.moveaxis(np.array(columns), 0, -1).reshape(out_shape)


@functools.lru_cache(maxsize=None)
def default_task(name, N, n, params):
    """Compiled once per size: the default layout's targets (compilation is the slow part)."""
    return T.make_task(name, N=N, n=n, **dict(params))


@st.composite
def tasks_and_states(draw):
    """A cached built-in task (N in 2..3, n in 1..2) and a state separated from its targets.

    N >= 2: for N = 1 eq. (6)'s overlap term is the constant lam (an empty product), which
    swallows the attraction term in floating point, so differences of J are meaningless.
    """
    family = T.FAMILIES[draw(st.sampled_from(T.TASK_NAMES))]
    N, n = draw(st.integers(2, 3)), draw(st.integers(1, 2))
    params = draw(S.task_parameters(family))
    task = default_task(family.name, N, n, tuple(sorted(params.items())))
    return task, draw(S.separated_points(N, n, 1, avoid=task.targets))


@given(tasks_and_states())
def test_builtin_gradient_and_hessian_match_finite_differences(case):
    task, point = case
    gradient = task.gradient(point)
    hessian = task.hessian(point)
    fd_gradient = central_difference(task.cost, point, point.shape)
    fd_hessian = central_difference(lambda y: task.gradient(y).ravel(), point, hessian.shape)
    # Eq. (6) reaches ~1e30 * distance^-k: compare relative to the scale of the values.
    np.testing.assert_allclose(gradient, fd_gradient, rtol=0, atol=FD_RTOL * np.max(np.abs(gradient)))
    np.testing.assert_allclose(hessian, fd_hessian.T, rtol=0, atol=FD_RTOL * np.max(np.abs(hessian)))
    batch = np.stack([point, point + 1.0])
    assert task.gradient(batch).shape == batch.shape
    assert task.hessian(batch).shape == (2, task.N * task.n, task.N * task.n)
    # Relative to the matrix scale: entries can be sums that cancel to 1e-3 of it.
    np.testing.assert_allclose(task.hessian(batch)[0], hessian, rtol=0,
                               atol=BATCH_VS_SINGLE_RTOL * np.max(np.abs(hessian)))


def test_table1_role_assignment_derivatives():
    """N = 6, lam = 1e30 as in Table 1: J ~ 2.5e10 at x0, so everything is relative.

    (The as-printed variant goes through the same codegen; it is covered at small N.)
    """
    task = T.make_task("role-assignment")
    point = np.array(task.x0)
    gradient = task.gradient(point)
    fd_gradient = central_difference(task.cost, point, point.shape)
    np.testing.assert_allclose(gradient, fd_gradient, rtol=0, atol=FD_RTOL * np.max(np.abs(gradient)))
    hessian = task.hessian(point)
    fd_hessian = central_difference(lambda y: task.gradient(y).ravel(), point, hessian.shape)
    np.testing.assert_allclose(hessian, fd_hessian.T, rtol=0, atol=FD_RTOL * np.max(np.abs(hessian)))


def test_table1_defaults_and_the_overlap_readings():
    task = T.make_task("role-assignment")
    assert (task.N, task.n, task.params) == (6, 2, {"lam": 1e30})
    np.testing.assert_array_equal(task.x0, T.TABLE1_X0)
    np.testing.assert_array_equal(task.targets, T.TABLE1_TARGETS)
    assert "Table 1" in task.reading
    x, p = np.array(T.TABLE1_X0, float), np.array(T.TABLE1_TARGETS, float)
    attraction = sum(np.prod([np.linalg.norm(x[i] - p[j]) for j in range(6)]) for i in range(6))
    robots = np.prod([np.linalg.norm(x[i] - x[j]) for i in range(6) for j in range(i + 1, 6)])
    printed = np.prod([np.linalg.norm(x[i] - p[j]) for i in range(6) for j in range(i + 1, 6)])
    assert task.cost(x) == pytest.approx(attraction + 1e30 / robots, rel=1e-13)
    assert T.make_task("role-assignment-as-printed").cost(x) == pytest.approx(attraction + 1e30 / printed, rel=1e-13)
    assert T.make_task("consensus").cost(x) == pytest.approx(((x - p) ** 2).sum(), rel=1e-15)
    # lam = 1e30 enters the expression exactly, as 10**30.
    assert sympy.Integer(10**30) in task.expr.atoms(sympy.Integer)


def test_expr_is_cached_and_symbols_are_robot_major():
    task = T.make_task("consensus", N=2, n=3)
    assert task.expr is task.expr
    assert [s.name for s in task.symbols] == ["x_1_1", "x_1_2", "x_1_3", "x_2_1", "x_2_2", "x_2_3"]
    assert all(s.is_real for s in task.symbols)


@pytest.mark.parametrize("N, n", [(1, 1), (1, 2), (4, 1), (5, 3), (7, 2), (50, 2)])
def test_default_layouts_are_deterministic_and_separated(N, n):
    x0, targets = T.default_layout(N, n)
    assert x0.shape == targets.shape == (N, n)
    np.testing.assert_array_equal(x0, T.default_layout(N, n)[0])
    points = np.concatenate([x0, targets])
    distances = np.linalg.norm(points[:, None] - points[None], axis=-1)[np.triu_indices(2 * N, 1)]
    assert distances.min() > 0
    assert np.isfinite(T.make_task("role-assignment", N=min(N, 6), n=n).cost(T.make_task(
        "role-assignment", N=min(N, 6), n=n).x0))


def test_consensus_scales_to_ten_thousand_robots():
    task = T.make_task("consensus", N=10_000, n=2)
    x = np.stack([task.x0, task.targets])
    cost = task.cost(x)
    assert cost[1] == 0 and cost[0] > 0
    assert task.gradient(x).shape == (2, 10_000, 2)
    assert "expr" not in task.__dict__  # nothing symbolic was built


def test_cost_never_warns_and_reports_overflow_as_inf():
    task = T.make_task("role-assignment", N=3, n=2)
    huge = np.full((3, 2), 1e200)
    assert not np.isfinite(task.cost(huge))  # robots coincide and distances overflow
    assert np.isinf(T.make_task("consensus").cost(np.full((6, 2), 1e300)))


def test_user_expression_task():
    task = T.task_from_expression("(x_1_1 - 3)**2 + (x_1_2 + 1)**2", N=1, n=2)
    assert task.name == T.EXPRESSION_TASK and task.targets is None
    np.testing.assert_array_equal(task.x0, np.zeros((1, 2)))
    assert task.cost(np.array([[3.0, -1.0]])) == 0
    np.testing.assert_allclose(task.gradient(np.zeros((1, 2))), [[-6.0, 2.0]])
    np.testing.assert_allclose(task.hessian(np.zeros((1, 2))), 2 * np.eye(2))
    assert task.describe()["params"] == {"expression": "(x_1_1 - 3)**2 + (x_1_2 + 1)**2"}
    with pytest.raises(InputError, match="'x_7_1'"):
        T.task_from_expression("x_7_1**2", N=6, n=2)
    with pytest.raises(InputError):
        T.task_from_expression("x_1_1", N=1, n=1, x0=[[1.0, 2.0]])


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"name": "nope"}, "unknown task"),
        ({"name": "consensus", "N": 3, "targets": np.zeros((4, 2))}, "targets must have shape (3, 2)"),
        ({"name": "consensus", "targets": np.zeros((6, 3)), "n": 2}, "targets must have shape"),
        ({"name": "consensus", "x0": np.zeros(12)}, "x0 must have shape"),
        ({"name": "consensus", "x0": np.full((6, 2), np.nan)}, "finite"),
        ({"name": "role-assignment", "targets": np.full((6, 2), np.inf)}, "finite"),
        ({"name": "role-assignment", "lam": -1.0}, "lam must be > 0"),
        ({"name": "role-assignment", "lam": 0.0}, "lam must be > 0"),
        ({"name": "role-assignment", "lam": float("nan")}, "lam must be finite"),
        ({"name": "consensus", "lam": 1.0}, "lam is not a parameter of the consensus task (it takes no parameters)"),
        ({"name": "role-assignment", "lamda": 1.0}, "lamda is not a parameter of the role-assignment task (it takes lam)"),
        ({"name": "consensus", "N": 0}, "N must be a positive integer"),
        ({"name": "consensus", "n": 2.5}, "n must be a positive integer"),
        ({"name": "consensus", "x0": [["a", "b"]]}, "x0 must be an array of numbers"),
    ],
)
def test_make_task_rejects_bad_input_with_one_line(kwargs, fragment):
    kwargs = dict(kwargs)
    with pytest.raises(InputError) as info:
        T.make_task(kwargs.pop("name"), **kwargs)
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_state_shape_is_checked():
    with pytest.raises(InputError, match=r"\(\.\.\., 6, 2\)"):
        T.make_task("consensus").cost(np.zeros((6, 3)))


def test_describe_is_json_ready():
    import json

    summary = T.make_task("role-assignment-as-printed", N=3, n=2, lam=5.0).describe()
    assert json.loads(json.dumps(summary)) == summary
    assert summary["params"] == {"lam": 5.0} and "as printed" in summary["reading"]


@pytest.mark.parametrize(
    "name, N, n, fragment",
    [
        ("consensus", 201, 2, "N*n = 201*2 = 402 symbols; at most 400"),
        ("consensus", 401, 1, "N*n = 401*1 = 401 symbols"),
        ("role-assignment", T.MAX_SYMBOLIC_ROLE_N + 1, 1, f"at most N = {T.MAX_SYMBOLIC_ROLE_N} robots"),
        ("role-assignment-as-printed", T.MAX_SYMBOLIC_ROLE_N + 1, 2, "at most N = "),
    ],
)
def test_symbolic_j_is_refused_beyond_the_limits_without_building_it(name, N, n, fragment):
    task = T.make_task(name, N=N, n=n)
    for attribute in ("symbols", "expr", "compiled"):
        with pytest.raises(InputError) as info:
            getattr(task, attribute)
        message = str(info.value)
        assert fragment in message and "simulate handles any N" in message and "\n" not in message
    assert "expr" not in task.__dict__ and "symbols" not in task.__dict__  # nothing was built
    assert np.all(np.isfinite(task.cost(task.x0)))  # the numpy closed form is unaffected


def test_symbolic_limits_are_inclusive():
    T.make_task("consensus", N=200, n=2).require_symbolic()
    T.make_task("role-assignment", N=T.MAX_SYMBOLIC_ROLE_N, n=2).require_symbolic()
    assert T.task_from_expression("x_1_1**2", N=T.MAX_EXPRESSION_SYMBOLS, n=1).expr is not None


def test_large_consensus_keeps_its_closed_forms():
    task = T.make_task("consensus", N=10_000, n=2)
    x = np.asarray(task.x0)[None]
    assert task.cost(x).shape == (1,)
    np.testing.assert_array_equal(task.gradient(x), 2.0 * (x - task.targets))
    small = T.make_task("consensus", N=250, n=2)  # above the symbolic limit, Hessian still closed form
    assert np.array_equal(small.hessian(small.x0[None])[0], 2.0 * np.eye(500))


def test_large_consensus_still_simulates():
    from bcast.sim.engine import simulate

    result = simulate(T.make_task("consensus", N=10_000, n=2), controller="standard", runs=1, iters=20, seed=0)
    assert result is not None


def test_layouts_beyond_memory_are_refused():
    with pytest.raises(InputError, match="coordinates exceed the limit"):
        T.make_task("consensus", N=10**9, n=2)
