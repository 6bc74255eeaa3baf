"""Theorem 1's C1-C3 (bcast.theory.conditions): verdicts, omega_0, witnesses, soundness."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given

from bcast.errors import InputError
from bcast.evidence import c2_evidence_from_simulation
from bcast.theory.conditions import (
    CONDITIONS,
    check_all,
    check_c1,
    check_c2,
    check_c3,
    normalise_box,
)
from bcast.theory.gains import parse_gains
from bcast.theory.perturbations import make_perturbation
from bcast.theory.tasks import make_task, task_from_expression
from bcast.theory.verdicts import Verdict

from bcast.testing.strategies import diagonal_quadratics
from tests.tolerances import INTERVAL_BOUND_SLACK


def expr_task(text, N=1, n=1):
    return task_from_expression(text, N=N, n=n)


def sub(result, name):
    return next(c for c in result.checks if c.name == name)


def spectral_norms(task, points):
    H = task.hessian(np.asarray(points).reshape(-1, task.N, task.n))
    return np.abs(np.linalg.eigvalsh(H)).max(axis=-1)


# ----------------------------------------------------------------------------- C1


def test_c1_consensus_holds_with_omega_2():
    result = check_c1(make_task("consensus"))
    assert result.verdict == "holds"
    assert result.data["omega_0"] == 2
    assert all(c.verdict == "holds" for c in result.checks)


def test_c1_role_assignment_fails_on_whole_space_with_growing_witness():
    task = make_task("role-assignment", N=3, n=2)
    result = check_c1(task)
    assert result.verdict == "fails"
    witness = result.witness
    x_s = np.array(witness["singular_point"]).reshape(3, 2)
    on_robot = any(np.array_equal(x_s[i], x_s[j]) for i in range(3) for j in range(i + 1, 3))
    on_target = any(np.array_equal(x_s[i], p) for i in range(3) for p in task.targets)
    assert on_robot or on_target
    # Independent check with the compiled symbolic Hessian: it grows approaching x_s.
    norms = spectral_norms(task, witness["points"])
    assert np.all(np.isfinite(norms))
    assert np.all(norms[1:] > 2 * norms[:-1])


def test_c1_role_assignment_table1_never_holds_without_box():
    result = check_c1(make_task("role-assignment"))
    assert result.verdict == "fails"
    witnesses = sub(result, "twice_differentiable").witness["sequences"]
    assert {w["kind"] for w in witnesses} <= {"undefined", "kink", "blow-up"}
    task = make_task("role-assignment")
    for witness in witnesses:  # every certificate re-checks independently of the checker
        import sympy

        point = [sympy.Rational(v) for v in witness["singular_point_exact"]]
        value = task.expr.xreplace(dict(zip(task.symbols, point)))
        if witness["kind"] == "undefined":
            assert value.has(sympy.zoo, sympy.nan) or not value.is_finite
        if witness["kind"] == "kink":
            d = [sympy.Rational(v) for v in witness["certificate"]["direction"]]
            t = sympy.Rational(1, 10**12)
            plus = (task.expr.xreplace({s: p + t * e for s, p, e in zip(task.symbols, point, d)}) - value) / t
            minus = (task.expr.xreplace({s: p - t * e for s, p, e in zip(task.symbols, point, d)}) - value) / t
            assert float(sympy.N(plus + minus, 40)) > 1e-3 * max(1.0, abs(float(sympy.N(plus, 40))))


def test_c1_role_assignment_on_box_away_from_singularities_is_a_sound_bound():
    task = make_task("role-assignment", N=2, n=2)
    lower, upper = (task.x0 - 2).ravel(), (task.x0 + 2).ravel()
    result = check_c1(task, box=(lower, upper))
    assert result.verdict == "holds"
    omega_0 = result.data["omega_0"]
    points = np.random.default_rng(1).uniform(lower, upper, size=(200, lower.size))
    assert spectral_norms(task, points).max() <= omega_0


def test_c1_role_assignment_on_a_common_box_fails_inside_the_box():
    task = make_task("role-assignment", N=3, n=2)
    result = check_c1(task, box="0,100")
    assert result.verdict == "fails"
    points = np.array(result.witness["points"])
    assert np.all((points >= 0) & (points <= 100))


def test_c1_quartic_fails_on_line_with_exact_witness():
    result = check_c1(expr_task("x_1_1**4"))
    assert result.verdict == "fails"
    witness = sub(result, "hessian_bounded").witness
    for t, value, point in zip(witness["t"], witness["hessian_entry"], witness["points"]):
        assert value == 12 * point[0] ** 2
        assert abs(point[0]) == t * abs(witness["direction"][0])


def test_c1_quartic_holds_on_unit_box():
    result = check_c1(expr_task("x_1_1**4"), box=(-1, 1))
    assert result.verdict == "holds"
    assert 12 <= result.data["omega_0"] <= 12 * INTERVAL_BOUND_SLACK


def test_c1_pole_on_box_without_and_with_the_pole():
    task = expr_task("1/x_1_1")
    away = check_c1(task, box=(1, 2))
    assert away.verdict == "holds"
    assert away.data["omega_0"] >= 2  # d^2/dx^2 1/x = 2/x^3 is 2 at x = 1
    across = check_c1(task, box=(-1, 1))
    assert across.verdict == "fails"
    assert all(-1 <= p[0] <= 1 for p in across.witness["points"])


def test_c1_abs_is_never_claimed_smooth_across_its_kink():
    assert check_c1(expr_task("Abs(x_1_1)**3 + x_1_1**2")).verdict != "holds"
    on_box = check_c1(expr_task("Abs(x_1_1)"), box=(1, 2))
    assert on_box.verdict == "holds"
    assert on_box.data["omega_0"] >= 0


def test_c1_sin_holds_on_whole_space_by_interval_arithmetic():
    result = check_c1(expr_task("sin(x_1_1) + x_1_2**2", N=1, n=2))
    assert result.verdict == "holds"
    assert result.data["omega_0"] >= 2


def test_c1_smooth_bounded_hessian_is_never_failed():
    # Hessian of sqrt(1 + x^2) is (1 + x^2)^(-3/2): bounded by 1 everywhere.
    assert check_c1(expr_task("sqrt(1 + x_1_1**2)")).verdict != "fails"


def test_c1_fractional_power_undefined_for_negative_values_fails():
    result = check_c1(expr_task("sqrt(x_1_1)"))
    assert result.verdict == "fails"


@given(diagonal_quadratics())
def test_c1_c3_diagonal_quadratics(case):
    text, N, n, weights, centres = case
    task = task_from_expression(text, N=N, n=n)
    c1 = check_c1(task)
    assert c1.verdict == "holds"
    assert c1.data["omega_0"] == 2 * max(weights)
    c3 = check_c3(task)
    assert c3.verdict == "holds"
    assert sorted(c3.data["hessian_eigenvalues"]) == sorted(2.0 * w for w in weights)
    assert c3.data["x_star"] == [float(c) for c in centres]


@pytest.mark.parametrize("box", ["1", "2,1", "nan,1", "a,b", (0, np.inf)])
def test_bad_boxes_raise_input_error(box):
    with pytest.raises(InputError):
        normalise_box(box, 2)


# ----------------------------------------------------------------------------- C2


def test_c2_without_evidence_is_unknown():
    result = check_c2()
    assert result.verdict == "unknown"
    assert "not of J alone" in result.detail


def test_c2_evidence_is_never_decisive():
    # crossing the simulator's divergence bound is not sup ||x(k)|| = oo: C2 stays unknown, evidence stated
    diverged = {"controller": "standard", "runs": 3, "iters": 100, "diverged": [False, True, True],
                "divergence_step": [-1, 7, 9], "max_abs_state": 1e9, "bound": 1e8}
    result = check_c2(diverged)
    assert result.verdict == "unknown"
    assert result.detail.startswith("left |x| <= 1e+08 by step 9 in 2 of 3 runs (first: run 1 at step 7)")
    assert result.witness is None
    assert result.data["runs_left_bound"] == [1, 2] and result.data["steps_left_bound"] == [7, 9]
    bounded = dict(diverged, diverged=[False] * 3, divergence_step=[-1] * 3, max_abs_state=90.0)
    result = check_c2(bounded)
    assert result.verdict == "unknown"
    assert "bounded in 3 runs of 100 steps" in result.detail


def test_c2_evidence_from_real_simulations():
    from bcast.sim.engine import simulate

    task = make_task("role-assignment")
    gains = parse_gains("a0=2.1,av=150,ap=1.55,c0=6,cp=0.86")
    standard = simulate(task, controller="standard", gains=gains, runs=2, iters=60, seed=0)
    evidence = c2_evidence_from_simulation(standard)
    assert evidence["runs"] == 2 and evidence["iters"] == 60
    if any(evidence["diverged"]):
        result = check_c2(evidence)
        assert result.verdict == "unknown"
        r = result.data["runs_left_bound"][0]
        assert result.data["steps_left_bound"][0] == int(standard.divergence_step[r])
    modified = simulate(task, controller="modified", gains=gains, e=0.5, runs=2, iters=60, seed=0,
                        record_positions=True)
    evidence = c2_evidence_from_simulation(modified)
    assert not any(evidence["diverged"])
    assert evidence["max_abs_state"] == pytest.approx(np.nanmax(np.abs(modified.positions)))
    assert check_c2(evidence).verdict == "unknown"


# ----------------------------------------------------------------------------- C3


def test_c3_consensus_holds_with_eigenvalues_2():
    task = make_task("consensus")
    result = check_c3(task)
    assert result.verdict == "holds"
    assert result.data["hessian_eigenvalues"] == [2.0] * 12
    assert result.data["x_star"] == list(task.targets.ravel())
    assert all(c.verdict == "holds" for c in result.checks)


def test_c3_degenerate_critical_point_is_never_claimed_nonsingular():
    # the paper's sufficient condition fails (a singular Hessian), yet C3 holds by Lyapunov's direct method
    result = check_c3(expr_task("x_1_1**4 + x_1_2**2", N=1, n=2))
    assert result.verdict == "holds"
    assert sub(result, "asymptotically_stable").verdict == "holds"
    assert "Lyapunov's direct method" in sub(result, "asymptotically_stable").detail
    nonsingular = sub(result, "hessian_nonsingular")
    assert nonsingular.verdict == "fails"
    assert 0.0 in nonsingular.witness["eigenvalues"]


@pytest.mark.parametrize(
    "text, n",
    [
        ("(x_1_1 - x_1_2)**2", 2),  # a line of minimisers: none isolated
        ("x_1_1**2 - x_1_2**2", 2),  # a saddle only
        ("x_1_1", 1),  # no critical point
    ],
)
def test_c3_exact_failures(text, n):
    result = check_c3(expr_task(text, n=n))
    assert result.verdict == "fails"


def test_c3_numerical_search_is_never_holds():
    # not polynomial, not separable, not convex: only the numerical search applies
    result = check_c3(expr_task("cos(x_1_1) + x_1_2**2 + x_1_1*x_1_2/10", N=1, n=2))
    assert result.verdict == "unknown"
    assert "starts" in result.detail


def test_c3_role_assignment_minimiser_sits_on_a_cone():
    task = make_task("role-assignment")
    result = check_c3(task)
    assert result.verdict != "holds"
    if result.verdict == "fails":
        kink = result.witness
        x = np.array(kink["point"]).reshape(task.N, task.n)
        assert any(np.array_equal(x[i], p) for i in range(task.N) for p in task.targets)
        assert np.isfinite(task.cost(x))
        for plus, minus in kink["one_sided_slopes"]:
            assert plus > 0 and minus > 0  # J rises both ways: not differentiable there


def test_check_all_returns_every_condition_in_order():
    results = check_all(make_task("consensus"), parse_gains("a0=2.2,av=450,ap=0.95,c0=0.26,cp=0.16"),
                        make_perturbation("bernoulli"))
    assert tuple(results) == CONDITIONS.names
    assert all(isinstance(r, Verdict) and r.name == name for name, r in results.items())
    assert results["C1"].verdict == "holds" and results["C3"].verdict == "holds"


# ----------------------------------------------------------------------------- audit regressions


def test_c3_odd_degree_polynomial_is_not_said_to_hold():
    # x^3 - 3x: x = 1 is a strict local minimiser, but J is unbounded below, so there is no
    # optimal solution x*; C3 once said "holds" here.
    for text, N, n in [("x_1_1**3 - 3*x_1_1", 1, 1), ("x_1_1**3 + x_1_2**2 - 3*x_1_1", 1, 2)]:
        result = check_c3(expr_task(text, N, n))
        assert result.verdict == "unknown", text
        assert sub(result, "minimiser_global").verdict == "unknown"
        assert "unbounded below" in result.detail


def test_c3_coercive_polynomials_still_hold():
    for text, n in [("x_1_1**4 + x_1_2**4 - x_1_1*x_1_2", 2), ("x_1_1**4 - 2*x_1_1**2 + x_1_1", 1),
                    ("(x_1_1**2 + x_1_2**2 + 1)**2", 2)]:
        result = check_c3(expr_task(text, 1, n))
        assert result.verdict == "holds", text
        assert sub(result, "minimiser_global").verdict == "holds"


def test_c3_not_coercive_gives_unknown():
    result = check_c3(expr_task("x_1_1**2*x_1_2**2 + (x_1_1 - 1)**2", 1, 2))
    assert result.verdict == "unknown"


def test_c3_continuum_fails_only_at_the_least_critical_value():
    # r^4 - r^2: the origin is an isolated critical point (a maximum, J = 0); the minimisers form
    # the circle r^2 = 1/2 (J = -1/4): a continuum at the least level, so C3 fails exactly.
    result = check_c3(expr_task("(x_1_1**2 + x_1_2**2)*(x_1_1**2 + x_1_2**2 - 1)", 1, 2))
    assert result.verdict == "fails"
    assert result.witness["J_on_continuum"] == -0.25
    assert result.witness["kind"] == "hypersurface"
    assert result.witness["critical_set"] == "2*x_1_1**2 + 2*x_1_2**2 - 1 = 0"
    x, y = (float(v) for v in result.witness["point_on_continuum"])
    assert abs(2 * x * x + 2 * y * y - 1) < 1e-15


def test_c1_constant_hessian_omega_0_is_rounded_up():
    from fractions import Fraction

    # float(2/3) < 2/3: the reported omega_0 must still bound the Hessian.
    result = check_c1(expr_task("x_1_1**2/3"))
    assert result.verdict == "holds"
    assert Fraction(result.data["omega_0"]) >= Fraction(2, 3)
    result = check_c1(expr_task("pi*x_1_1*x_1_2", 1, 2))
    assert result.data["omega_0"] >= np.pi
