"""Issue 9: no "fails" without a certified witness, more proofs, swarm-sized tasks, properties that cannot be fooled.

Sections: (1) a regression test for every wrong "fails" of the issue (each one of a
class); (2) the new proofs, each with its certificate re-checked here independently;
(3) sum-structured tasks at swarm size; (4) hypothesis properties over generated tasks
whose truth is known by construction, and metamorphic properties.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
import sympy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bcast.theory.conditions import check_c1, check_c2, check_c3, check_c4
from bcast.theory.conditions.critical import real_zeros
from bcast.theory.conditions.exact import compare, definiteness, exact_sign, quadratic_form
from bcast.theory.gains import ExpressionSchedule, Gains, PairedPowerLaw
from bcast.theory.tasks import make_task, task_from_expression
from bcast.testing.strategies import (
    cubic_or_higher_polynomials,
    indefinite_quadratics,
    integer_symmetric_matrices,
    pd_quadratic_plus_even_powers,
    separable_root_polynomials,
)

#: Costly properties (each example runs sympy's solvers): few examples, no deadline.
FEW = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def expr_task(text, N=1, n=2):
    return task_from_expression(text, N=N, n=n)


def sub(result, name):
    return next(c for c in result.checks if c.name == name)


def exact_point(strings):
    return [sympy.Rational(v) for v in strings]


# ----------------------------------------------------------------------------- (1) wrong "fails", fixed


def test_complex_family_is_not_a_real_continuum():
    # (x^2 + y^2)^2: sympy's critical families are y = +-i x, whose only real point is the origin
    task = expr_task("(x_1_1**2 + x_1_2**2)**2")
    zeros = real_zeros(list(task.symbolic_gradient), task.symbols)
    assert zeros.complete and zeros.points == ((0, 0),) and not zeros.continua
    result = check_c3(task)
    assert result.verdict == "holds"
    assert "continuum" not in result.detail
    assert result.data["x_star"] == [0.0, 0.0]


def test_smooth_strict_minimum_is_not_a_cone():
    # (x^2 + y^2)^(3/2) is C^1 at 0 with gradient 0; the old cone was h^2 of a difference step
    task = expr_task("(x_1_1**2 + x_1_2**2)**(3/2)")
    result = check_c3(task)
    assert result.verdict == "holds"
    assert sub(result, "asymptotically_stable").verdict == "holds"
    # the certificate: J - J* is (x^T I x)^(3/2) around x* = 0
    certificate = result.data["certificate"]
    assert certificate["x_star"] == ["0", "0"] and certificate["terms"][0]["exponent_of_form"] == "3/2"


def test_singular_psd_hessian_is_not_a_negative_eigenvalue():
    # 2 [[1, 7], [7, 49]] is exactly PSD and singular: no "negative eigenvalue -2.2e-16"
    task = expr_task("(x_1_1 + 7*x_1_2)**2 + (x_1_1 - x_1_2)**4")
    result = check_c3(task)
    assert result.verdict == "holds"
    assert sub(result, "minimiser_positive_definite").verdict == "unknown"  # exact: PSD and singular
    assert sub(result, "hessian_nonsingular").verdict == "fails"  # the paper's sufficient condition only
    assert "negative" not in result.detail
    verdict = definiteness([[2, 14], [14, 98]])
    assert verdict.kind == "positive semidefinite" and verdict.null_vector == (-7, 1)


def test_least_critical_value_is_compared_exactly():
    # J = 1 + (3x^4 - 4x^3 - 12x^2) 1e-30: critical values 1 - 5e-30 (x = -1), 1 (x = 0), 1 - 32e-30
    # (x = 2) are one double; the old float comparison took x = -1, a local minimum only
    result = check_c3(expr_task("1 + (3*x_1_1**4 - 4*x_1_1**3 - 12*x_1_1**2)/10**30", n=1))
    assert result.verdict == "holds"
    assert result.data["x_star"] == [2.0]
    assert result.data["J_at_x_star_exact"] == sympy.sstr(1 - sympy.Rational(32, 10**30))
    assert compare(1 - sympy.Rational(5, 10**30), 1 - sympy.Rational(32, 10**30)) == 1


def test_simulation_crossing_the_bound_is_not_a_proof_of_divergence():
    from bcast.evidence import c2_evidence_from_simulation
    from bcast.sim.engine import simulate
    from bcast.theory.gains import as_gains

    task = task_from_expression("(x_1_1 - 200000000)**2", N=1, n=1, x0=[[2e8]])
    result = simulate(task, controller="standard", gains=as_gains("a0=0.5,av=10,ap=0.9,c0=0.1,cp=0.2"),
                      runs=2, iters=50, seed=0)
    verdict = check_c2(c2_evidence_from_simulation(result))
    assert verdict.verdict == "unknown"
    assert verdict.detail.startswith("left |x| <= 1e+08 by step 0 in 2 of 2 runs")


def test_hessian_growth_from_difference_noise_is_not_a_witness():
    # x^8 cos^2 + x^8 sin^2 - x^8 + x^2 is identically x^2: C1 holds with omega_0 = 2
    result = check_c1(expr_task("x_1_1**8*cos(x_1_1)**2 + x_1_1**8*sin(x_1_1)**2 - x_1_1**8 + x_1_1**2", n=1))
    assert result.verdict == "holds"
    assert result.data["omega_0"] == 2
    assert result.data["simplified"].startswith("J = x_1_1**2 exactly")


def test_unverifiable_growth_stays_unknown():
    # x^2 sin x: sampled Hessians grow, but no limit exists (it oscillates): not a certified witness
    result = check_c1(expr_task("x_1_1**2*sin(x_1_1)", n=1))
    assert result.verdict == "unknown"
    assert "not certified" in result.detail


# ----------------------------------------------------------------------------- (2) new proofs


@pytest.mark.parametrize("text, n", [("x_1_1**4", 1), ("x_1_1**4 + x_1_2**2", 2), ("x_1_1**6 + (x_1_1 - x_1_2)**2", 2)])
def test_degenerate_minima_hold_by_lyapunovs_direct_method(text, n):
    result = check_c3(expr_task(text, n=n))
    assert result.verdict == "holds"
    assert "Lyapunov's direct method" in sub(result, "asymptotically_stable").detail


def test_forms_certificate_rechecks():
    task = expr_task("(x_1_1 + 7*x_1_2)**2 + (x_1_1 - x_1_2)**4 + 3")
    certificate = check_c3(task).data["certificate"]
    x = sympy.Matrix(task.symbols)
    star = sympy.Matrix(exact_point(certificate["x_star"]))
    e = x - star
    A = sympy.Matrix([[sympy.Rational(v) for v in row] for row in certificate["quadratic_part_matrix"]])
    rebuilt = sympy.Rational(certificate["J_star"]) + (e.T * A * e)[0, 0]
    total = A
    for term in certificate["terms"]:
        M = sympy.Matrix([[sympy.Rational(v) for v in row] for row in term["form_matrix"]])
        rebuilt += sympy.Rational(term["coefficient"]) * ((e.T * M * e)[0, 0]) ** sympy.Rational(term["exponent_of_form"])
        total += M
    assert sympy.expand(rebuilt - task.expr) == 0
    assert total.is_positive_definite


def test_coercive_polynomial_with_several_critical_points():
    # x^4 - 2x^2 + x: three irrational critical points (CRootOf); the least is found exactly
    result = check_c3(expr_task("x_1_1**4 - 2*x_1_1**2 + x_1_1", n=1))
    assert result.verdict == "holds"
    x = result.data["x_star"][0]
    assert abs(4 * x**3 - 4 * x + 1) < 1e-12 and x < -1


def test_c1_kink_is_reported_with_exact_one_sided_derivatives():
    result = check_c1(expr_task("Abs(x_1_1 - 1) + x_1_2**2"))
    assert result.verdict == "fails"
    witness = result.witness
    assert witness["kind"] == "kink" and witness["singular_point_exact"] == ["1", "0"]
    assert witness["certificate"]["D_plus_d"] == "1" and witness["certificate"]["D_plus_minus_d"] == "1"
    c3 = check_c3(expr_task("Abs(x_1_1 - 1) + x_1_2**2"))
    assert c3.verdict == "fails" and c3.witness["point"] == ["1", "0"]  # the unique minimiser is a cone


@pytest.mark.parametrize("text, bound", [("log(1 + x_1_1**2)", 2), ("sqrt(x_1_1**2 + 1)", 1), ("sin(x_1_1)", 1),
                                         ("log(1 + (x_1_1 - x_1_2)**2) + x_1_2**2", None),
                                         ("sqrt(1 + x_1_1**2 + x_1_2**2)", None)])
def test_c1_bounded_hessian_on_the_whole_space(text, bound):
    task = expr_task(text, n=2 if "x_1_2" in text else 1)
    result = check_c1(task)
    assert result.verdict == "holds"
    omega = result.data["omega_0"]
    if bound is not None:
        assert bound <= omega <= bound * (1 + 1e-9)
    # the bound is a bound: sampled Hessians far out and near the origin stay below it
    rng = np.random.default_rng(0)
    points = np.concatenate([rng.normal(0, 3, (200, task.N * task.n)), rng.normal(0, 1e4, (50, task.N * task.n))])
    H = task.hessian(points.reshape(-1, task.N, task.n))
    assert np.abs(np.linalg.eigvalsh(H)).max() <= omega


def test_c3_holds_for_increasing_functions_of_forms():
    for text in ("log(1 + x_1_1**2 + x_1_2**2)", "3*sqrt(1 + (x_1_1 - 2)**2) + x_1_2**2", "1 - exp(-x_1_1**2 - x_1_2**2)"):
        assert check_c3(expr_task(text)).verdict == "holds", text


def test_c3_periodic_families_of_sin():
    result = check_c3(expr_task("sin(x_1_1) + x_1_2**2"))
    assert result.verdict == "holds"
    assert result.data["x_star_unique"] is False
    families = result.data["certificate"]["families"]
    assert families[0]["critical_points_per_period"] == ["pi/2", "3*pi/2"] and families[0]["period"] == "2*pi"


def test_c3_strongly_convex_transcendental():
    result = check_c3(expr_task("sin(x_1_1) + x_1_1**2", n=1))
    assert result.verdict == "holds"
    assert result.data["certificate"]["mu_lower_bound"] >= 1 - 1e-12  # J'' = 2 - sin x >= 1


def test_c3_constant_direction_is_a_continuum():
    result = check_c3(expr_task("x_1_1**2", N=2, n=1))  # x_2_1 does not appear in J
    assert result.verdict == "fails" and result.witness["absent_variables"] == ["x_2_1"]


@pytest.mark.parametrize(
    "a, c, verdict",
    [
        ("1/((k//2+2)*log(k//2+2))", "1/(k//2+2)**(1/10)", "holds"),  # sum a: p = q = 1, diverges
        ("1/((k//2+2)*log(k//2+2)**2)", "1/(k//2+2)**(1/10)", "fails"),  # q = 2: sum a converges
        ("log(k//2+2)/(k//2+1)", "1/(k//2+1)**(2/10)", "holds"),  # (a/c)^2 ~ j^-1.6 log^2 j
    ],
)
def test_c4_schedules_that_are_not_power_laws(a, c, verdict):
    result = check_c4(Gains(ExpressionSchedule(a), ExpressionSchedule(c)))
    assert result.verdict == verdict
    ratio = sub(result, "sum_a_over_c_sq_converges")
    assert ratio.verdict == "holds" and "Bertrand" in ratio.detail


# ----------------------------------------------------------------------------- (3) swarm-sized tasks


@pytest.mark.parametrize("name", ["consensus", "formation"])
def test_sum_structured_tasks_are_checked_at_swarm_size(name, capsys):
    from bcast.cli import main

    assert main(["check", "--task", name, "--N", "1000", "--n", "2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    c1, c3 = report["conditions"]["C1"], report["conditions"]["C3"]
    assert c1["verdict"] == "holds" and c3["verdict"] == "holds"
    task = make_task(name, N=1000, n=2)
    np.testing.assert_array_equal(np.asarray(c3["data"]["x_star"]), task.targets.ravel())  # x* = p exactly
    assert c1["data"]["omega_0"] == (2 if name == "consensus" else 2 * (1000 + 999))


@pytest.mark.parametrize("name, N, n", [("consensus", 6, 2), ("formation", 6, 2), ("formation", 4, 3)])
def test_sparse_path_agrees_with_the_symbolic_path(name, N, n):
    from bcast.theory.conditions.c1 import _c1_polynomial
    from bcast.theory.conditions.c3 import _check_c3_symbolic

    task = make_task(name, N=N, n=n)
    sparse1, sparse3 = check_c1(task), check_c3(task)
    symbolic1, symbolic3 = _c1_polynomial(task, None), _check_c3_symbolic(task)
    assert sparse1.verdict == symbolic1.verdict == "holds"
    assert sparse1.data["omega_0"] == symbolic1.data["omega_0"]
    assert sparse3.verdict == symbolic3.verdict == "holds"
    assert sparse3.data["x_star"] == symbolic3.data["x_star"]
    np.testing.assert_allclose(sorted(sparse3.data["hessian_eigenvalues"]),
                               sorted(symbolic3.data["hessian_eigenvalues"]), rtol=1e-12)


def test_tasks_that_are_not_sums_keep_the_size_limit(capsys):
    from bcast.cli import main

    assert main(["check", "--task", "role-assignment", "--N", "30"]) == 2
    assert "at most N = 7 robots" in capsys.readouterr().err


def test_swarm_bench_row_shape(monkeypatch):
    from bcast.theory.conditions import sums

    monkeypatch.setattr(sums, "time_swarm_check", lambda *args, **kwargs: {"consensus": 1.0, "formation": 2.0})
    entry = sums.swarm_check_bench()
    assert entry["meets"] and entry["N"] == 1000
    (row,) = sums.swarm_check_rows({"check_swarm": entry, "quick": True})
    assert row[-1] == "(quick: not judged)" and "formation 2.00 s" in row[1]


# ----------------------------------------------------------------------------- (4) properties


def _task(known):
    return task_from_expression(known.text, N=known.N, n=known.n)


@FEW
@given(pd_quadratic_plus_even_powers(expanded=False))
def test_pd_quadratic_plus_even_powers_hold_at_the_known_minimiser(known):
    result = check_c3(_task(known))
    assert result.verdict == "holds"
    assert result.data["x_star"] == [float(c) for c in known.centre]


@FEW
@given(pd_quadratic_plus_even_powers(expanded=True))
def test_expanded_pd_quadratic_plus_even_powers_never_fail(known):
    result = check_c3(_task(known))
    assert result.verdict != "fails", result.detail
    if result.verdict == "holds" and "x_star" in result.data:
        assert np.allclose(result.data["x_star"], [float(c) for c in known.centre])


@FEW
@given(indefinite_quadratics())
def test_indefinite_quadratics_never_hold(known):
    assert check_c3(_task(known)).verdict != "holds"


@FEW
@given(cubic_or_higher_polynomials())
def test_polynomials_of_degree_three_never_have_bounded_hessian_on_the_whole_space(known):
    assert check_c1(_task(known)).verdict != "holds"


@given(integer_symmetric_matrices())
def test_definiteness_agrees_with_sympy_and_its_certificates_hold(rows):
    verdict = definiteness(rows)
    M = sympy.Matrix(rows)
    assert verdict.positive_definite == bool(M.is_positive_definite)
    assert verdict.positive_semidefinite == bool(M.is_positive_semidefinite)
    if verdict.negative_vector is not None:
        assert quadratic_form(rows, verdict.negative_vector) < 0
    if verdict.null_vector is not None:
        assert any(verdict.null_vector) and all(v == 0 for v in M * sympy.Matrix(verdict.null_vector))


@FEW
@given(separable_root_polynomials())
def test_real_critical_sets_of_separable_polynomials_are_exact_and_complete(case):
    expr, symbols, roots = case
    zeros = real_zeros([sympy.diff(expr, s) for s in symbols], symbols)
    assert zeros.complete and not zeros.continua
    import itertools

    assert sorted(zeros.points) == sorted(itertools.product(*roots))


@given(st.integers(-10**6, 10**6), st.integers(1, 10**6))
def test_exact_sign_of_algebraic_numbers(p, q):
    value = sympy.sqrt(2) - sympy.Rational(p, q)
    assert exact_sign(value) == (1 if sympy.Rational(p, q) ** 2 < 2 or p < 0 else -1)


# metamorphic: verdicts do not change under J + c, s J (s > 0), robot permutations, translations

def _verdicts(task):
    return check_c1(task).verdict, check_c3(task).verdict


def _rename(expr, symbols, permutation, N, n):
    mapping = {}
    for i in range(N):
        for d in range(n):
            mapping[symbols[i * n + d]] = symbols[permutation[i] * n + d]
    return expr.xreplace(mapping)


@FEW
@given(st.one_of(pd_quadratic_plus_even_powers(), indefinite_quadratics(), cubic_or_higher_polynomials()),
       st.integers(-50, 50), st.sampled_from([sympy.Rational(1, 3), 2, 7]), st.permutations([0, 1]),
       st.lists(st.integers(-5, 5), min_size=3, max_size=3))
def test_verdicts_are_invariant(known, constant, scale, permutation, shift):
    base = _verdicts(_task(known))
    symbols, N, n = known.symbols, known.N, known.n
    variants = [known.expr + constant, scale * known.expr]
    if N == 2:
        variants.append(_rename(known.expr, symbols, permutation, N, n))
    offsets = [shift[k % len(shift)] for k in range(len(symbols))]
    variants.append(known.expr.xreplace({s: s - o for s, o in zip(symbols, offsets)}))
    for expr in variants:
        twin = task_from_expression(sympy.sstr(expr), N=N, n=n)
        assert _verdicts(twin) == base, sympy.sstr(expr)


@pytest.mark.parametrize("name", ["consensus", "formation"])
def test_builtin_verdicts_are_invariant_under_translation_and_permutation(name):
    task = make_task(name, N=5, n=2)
    base = (check_c1(task).verdict, check_c3(task).verdict, check_c1(task).data["omega_0"])
    moved = make_task(name, N=5, n=2, targets=task.targets + [3.5, -7], x0=task.x0 + [3.5, -7])
    permuted = make_task(name, N=5, n=2, targets=task.targets[[1, 0, 2, 4, 3]], x0=task.x0[[1, 0, 2, 4, 3]])
    for twin in (moved, permuted):
        assert (check_c1(twin).verdict, check_c3(twin).verdict, check_c1(twin).data["omega_0"]) == base
    assert np.allclose(np.asarray(check_c3(moved).data["x_star"]).reshape(5, 2), task.targets + [3.5, -7])
