"""Task families (bcast.theory.tasks.FAMILIES): every property, for every registered family.

Each test is parametrised over the registry, so a new family is a new test case without
editing this file (its parameters need values in tests/strategies.py).  Formation, the
family that is not in the paper, has its own section at the end.
"""
import json
import math
import subprocess
import sys

import numpy as np
import pytest
import sympy
from hypothesis import given
from hypothesis import strategies as st

from bcast.errors import InputError
from bcast.theory import tasks as T
from bcast.theory.codegen import compile_expression, compile_task
from bcast.theory.gains import CONSENSUS_E, CONSENSUS_GAINS, PAPER_GAIN_SETS, TABLE1_E, gains_spec_string, parse_gains
from bcast.testing import strategies as S
from tests.tolerances import BUILTIN_VS_COMPILED_RTOL, CLOSED_FORM_VS_EXACT_RTOL

FAMILIES = list(T.FAMILIES.values())
ALL_FAMILIES = FAMILIES + [T.EXPRESSION_FAMILY]
by_name = pytest.mark.parametrize("family", FAMILIES, ids=[f.name for f in FAMILIES])
every_family = pytest.mark.parametrize("family", ALL_FAMILIES, ids=[f.name for f in ALL_FAMILIES])
CLOSED_FORMS = ("cost", "gradient", "hessian")


def assert_close_to_scale(actual, expected, rtol):
    """|actual - expected| <= rtol * max|expected| (entries that cancel are judged by the array's scale)."""
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    assert actual.shape == expected.shape
    scale = max(1.0, float(np.max(np.abs(expected))))
    np.testing.assert_allclose(actual, expected, rtol=0, atol=rtol * scale)


def exact_values(task, point):
    """J, grad J and the Hessian at one float point from the sympy expressions, exactly (30 digits)."""
    values = dict(zip(task.symbols, [sympy.Float(float(v), 30) for v in np.ravel(point)]))

    def at(e):
        return float(sympy.sympify(e).xreplace(values).evalf(30))

    m = task.N * task.n
    hessian = np.zeros((m, m))
    for (r, c), entry in task.symbolic_hessian.items():
        hessian[r, c] = hessian[c, r] = at(entry)
    return {
        "cost": np.array(at(task.expr)),
        "gradient": np.array([at(g) for g in task.symbolic_gradient]).reshape(task.N, task.n),
        "hessian": hessian,
    }


# ------------------------------------------------------------------ closed forms


@by_name
@given(data=st.data())
def test_closed_forms_match_the_compiled_sympy_expression(family, data):
    task, x = data.draw(S.family_tasks(family))
    # derivatives are compiled only for families that have their own (the slow part)
    derivatives = family.gradient is not None or family.hessian is not None
    compiled = compile_task(task.expr, task.symbols, task.N, task.n) if derivatives else None
    compiled_cost = compile_expression(task.expr, task.symbols)
    for name in CLOSED_FORMS:
        if getattr(family, name) is None:
            continue  # the task uses the compiled form itself
        ours = getattr(task, name)(x)
        theirs = compiled_cost(x.reshape(len(x), -1)) if name == "cost" else getattr(compiled, name)(x)
        for row in range(len(x)):
            assert_close_to_scale(ours[row], theirs[row], BUILTIN_VS_COMPILED_RTOL)
    assert task.cost(x).shape == x.shape[:1] and task.cost(x[0]).shape == ()
    assert task.gradient(x).shape == x.shape
    assert task.hessian(x).shape == (len(x), task.N * task.n, task.N * task.n)


@by_name
@given(data=st.data())
def test_closed_forms_match_expr_subs_exactly(family, data):
    task, x = data.draw(S.family_tasks(family, runs=1))
    point = x[0]
    wanted = [name for name in CLOSED_FORMS if getattr(family, name) is not None]
    exact = exact_values(task, point) if {"gradient", "hessian"} & set(wanted) else {
        "cost": np.array(float(task.expr.xreplace(dict(zip(task.symbols, [sympy.Float(float(v), 30)
                                                                           for v in point.ravel()]))).evalf(30)))}
    for name in wanted:
        assert_close_to_scale(getattr(task, name)(point), exact[name], CLOSED_FORM_VS_EXACT_RTOL)


@by_name
def test_closed_forms_never_warn_and_overflow_is_data(family):
    task = T.make_task(family.name, N=3, n=2)
    huge = np.stack([np.full((3, 2), 1e300), np.full((3, 2), np.nan), np.asarray(task.x0)])
    for name in CLOSED_FORMS:
        if getattr(family, name) is not None:
            values = getattr(task, name)(huge)  # pytest turns any RuntimeWarning into an error
            assert np.all(np.isfinite(values[2]))


@every_family
def test_constant_hessian_is_the_hessian_everywhere_or_none(family):
    task = (T.task_from_expression("(x_1_1 - 3)**2 + x_1_1*x_2_1 + 2*x_2_1**2", N=2, n=1)
            if family is T.EXPRESSION_FAMILY else T.make_task(family.name, N=3, n=2))
    H = task.constant_hessian()
    if family.constant_hessian is None:
        assert H is None
        return
    assert H.shape == (task.N * task.n,) * 2
    points = np.random.default_rng(0).uniform(-100, 100, (5, task.N, task.n))
    np.testing.assert_array_equal(task.hessian(points), np.broadcast_to(H, (5,) + H.shape))
    # and it is the symbolic Hessian, which must be constant
    for (r, c), entry in task.symbolic_hessian.items():
        assert not entry.free_symbols and float(entry) == H[r, c] == H[c, r]


def test_expression_constant_hessian_only_for_degree_at_most_two():
    assert T.task_from_expression("x_1_1**3", N=1, n=1).constant_hessian() is None
    assert T.task_from_expression("sin(x_1_1)", N=1, n=1).constant_hessian() is None
    np.testing.assert_array_equal(T.task_from_expression("3*x_1_1**2", N=1, n=1).constant_hessian(), [[6.0]])


# ------------------------------------------------------------------ metadata and defaults


@every_family
def test_family_says_what_it_is_and_where_its_defaults_come_from(family):
    assert family.description and "\n" not in family.description
    assert "eq. (" in family.description or "not in the paper" in family.description \
        or "not from the paper" in family.description
    assert family.reading is None or "eq. (" in family.reading
    assert family.defaults_source and "\n" not in family.defaults_source
    assert math.isfinite(family.default_e) and family.default_e > 0
    parse_gains(gains_spec_string(family.default_gains))  # a valid --gains text
    if family.defaults_from_paper:
        # the paper's numbers are referenced from bcast.theory.gains, never copied
        assert any(family.default_gains is printed for printed in PAPER_GAIN_SETS.values())
        assert family.default_e in (TABLE1_E, CONSENSUS_E)
    else:
        assert all(family.default_gains is not printed for printed in PAPER_GAIN_SETS.values())
        assert "not from the paper" in family.defaults_source


@every_family
def test_bcast_chosen_defaults_meet_c4(family):
    """Defaults bcast chose itself must meet C4 (the paper's may not: Table 1's ap = 1.55 > 1)."""
    from bcast.theory.conditions import check_c4
    from bcast.theory.gains import paper_gains

    result = check_c4(paper_gains(**family.default_gains))
    if not family.defaults_from_paper:
        assert result.verdict == "holds", result.detail


@by_name
def test_tasks_describe_their_family(family):
    task = T.make_task(family.name)
    assert task.family is family and task.name == family.name
    assert task.description == family.description
    summary = task.describe()
    assert json.loads(json.dumps(summary)) == summary
    assert set(summary) == {"name", "label", "N", "n", "params", "reading", "sizes_from"}
    assert summary["name"] == summary["label"] == family.name
    assert summary["params"] == {p.name: p.default for p in family.parameters}
    if family.reading is not None:
        assert task.reading.startswith(family.reading)
    assert "Table 1" in task.reading  # Table 1's layout at its N = 6, n = 2
    assert "default_layout" in T.make_task(family.name, N=3, n=2).reading
    assert (task.targets is not None) == family.has_targets
    assert family.name in repr(task)


def test_registry_lists_the_built_ins_only():
    assert T.TASK_NAMES == T.FAMILIES.names == (
        "consensus", "role-assignment", "role-assignment-as-printed", "formation")
    assert T.EXPRESSION_TASK == "expression" and T.EXPRESSION_TASK not in T.FAMILIES
    with pytest.raises(InputError, match="unknown task 'expression'; choose one of consensus"):
        T.make_task("expression")


# ------------------------------------------------------------------ parameters


@by_name
def test_parameters_are_validated_by_the_family(family):
    known = {p.name for f in FAMILIES for p in f.parameters}
    for parameter in family.parameters:
        for bad in S.BAD_TASK_PARAMETER_VALUES[parameter.name]:
            with pytest.raises(InputError) as info:
                T.make_task(family.name, N=2, n=1, **{parameter.name: bad})
            assert str(info.value).startswith(parameter.name) and "\n" not in str(info.value)
    for other in known - {p.name for p in family.parameters}:
        with pytest.raises(InputError, match=f"{other} is not a parameter of the {family.name} task"):
            T.make_task(family.name, N=2, n=1, **{other: 1.0})
    with pytest.raises(InputError, match=f"bogus is not a parameter of the {family.name} task"):
        T.make_task(family.name, bogus=1)
    # None means "not given": the default
    assert T.make_task(family.name, N=2, n=1, **{p: None for p in known}).params == {
        p.name: p.default for p in family.parameters}


# ------------------------------------------------------------------ no sympy for numeric work


def test_built_in_tasks_evaluate_without_importing_sympy():
    names = ", ".join(repr(name) for name in T.TASK_NAMES)
    code = (
        "import sys, numpy as np\n"
        "import bcast.theory.tasks as t\n"
        "t.make_task('consensus').cost(np.zeros((6, 2)))\n"
        f"for name in ({names},):\n"
        "    task = t.make_task(name, N=3, n=2)\n"
        "    task.cost(task.x0[None])\n"
        "    if task.family.gradient is not None: task.gradient(task.x0)\n"
        "    if task.family.hessian is not None: task.hessian(task.x0)\n"
        "    t.FAMILIES[name].default_gains, t.FAMILIES[name].default_e\n"
        "assert 'sympy' not in sys.modules, 'sympy was imported'\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


# ------------------------------------------------------------------ formation


FORMATION = T.FAMILIES["formation"]


def formation_cost_by_hand(x, p):
    """J = ||x_1 - p_1||^2 + sum_{i>=2} ||x_i - x_1 - (p_i - p_1)||^2, one robot at a time."""
    total = float(np.sum((x[0] - p[0]) ** 2))
    for i in range(1, len(x)):
        total += float(np.sum((x[i] - x[0] - (p[i] - p[0])) ** 2))
    return total


@given(data=st.data())
def test_formation_is_offsets_from_robot_one(data):
    task, x = data.draw(S.family_tasks(FORMATION, max_N=4, max_n=3))
    for row in x:
        assert task.cost(row) == pytest.approx(formation_cost_by_hand(row, task.targets), rel=1e-12)
    # moving the whole formation costs only the anchor term
    shift = np.arange(1.0, task.n + 1)
    assert task.cost(task.targets + shift) == pytest.approx(float(np.sum(shift**2)), rel=1e-12)


@pytest.mark.parametrize("N, n", [(1, 1), (2, 1), (3, 2), (6, 2), (5, 3)])
def test_formation_minimiser_is_the_targets(N, n):
    task = T.make_task("formation", N=N, n=n)
    assert task.cost(task.targets) == 0
    np.testing.assert_array_equal(task.gradient(task.targets), 0)
    eigenvalues = np.linalg.eigvalsh(task.constant_hessian())
    assert eigenvalues.min() > 0  # strictly convex: the critical point is the unique minimiser
    # per coordinate, A's eigenvalues are 1 (N - 2 times) and (N + 1 -+ sqrt((N + 1)^2 - 4)) / 2
    root = math.sqrt((N + 1) ** 2 - 4)
    expected = sorted([1.0] * max(0, N - 2) + ([(N + 1 - root) / 2, (N + 1 + root) / 2] if N > 1 else [1.0]))
    np.testing.assert_allclose(eigenvalues, np.repeat(2 * np.array(expected), n), rtol=1e-12)


def test_formation_meets_c1_and_c3():
    from bcast.theory.conditions import check_c1, check_c3

    for N, n in ((6, 2), (3, 1), (4, 3)):
        task = T.make_task("formation", N=N, n=n)
        c1, c3 = check_c1(task), check_c3(task)
        assert c1.verdict == "holds", c1.detail
        assert c3.verdict == "holds", c3.detail
        assert float(c1.data["omega_0"]) >= np.abs(np.linalg.eigvalsh(task.constant_hessian())).max()


def test_formation_check_all_with_its_defaults():
    from bcast.theory.conditions import check_all
    from bcast.theory.gains import paper_gains
    from bcast.theory.perturbations import make_perturbation

    results = check_all(T.make_task("formation"), paper_gains(**FORMATION.default_gains), make_perturbation("bernoulli"))
    verdicts = {name: result.verdict for name, result in results.items()}
    assert verdicts == {"C1": "holds", "C2": "unknown", "C3": "holds", "C4": "holds", "C5": "holds"}


def test_formation_defaults_follow_their_derivation():
    """a0 = the consensus a0 over lambda_min(A) at Table 1's N = 6, rounded; the rest is the consensus set."""
    A = np.asarray(T.make_task("formation").constant_hessian())[::2, ::2] / 2  # one coordinate's A
    rescaled = CONSENSUS_GAINS["a0"] / np.linalg.eigvalsh(A).min()
    assert FORMATION.default_gains["a0"] == round(rescaled) and abs(rescaled - 15.08) < 0.01
    assert {k: v for k, v in FORMATION.default_gains.items() if k != "a0"} == {
        k: v for k, v in CONSENSUS_GAINS.items() if k != "a0"}
    assert FORMATION.default_e == CONSENSUS_E
    # the mean step stays stable in the stiffest direction: a(0) lambda_max(H) < 2
    a0 = FORMATION.default_gains["a0"] / (1 + FORMATION.default_gains["av"]) ** FORMATION.default_gains["ap"]
    assert a0 * np.linalg.eigvalsh(T.make_task("formation").constant_hessian()).max() < 1
