"""sympy -> numpy compilation (theory/codegen/): against expr.subs/evalf and finite differences."""
import numpy as np
import pytest
import sympy
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from bcast.testing import strategies as S
from tests.tolerances import BATCH_VS_SINGLE_RTOL, COMPILED_VS_SYMPY_RTOL, FD_RTOL, FD_STEP
from bcast.theory import codegen
from bcast.theory.parser import parse_expression
from bcast.theory.tasks import symbols_for

N, n = 2, 2
SYMBOLS = symbols_for(N, n)
NAMES = [s.name for s in SYMBOLS]
TABLE = {s.name: s for s in SYMBOLS}

points = hnp.arrays(float, (N, n), elements=st.floats(-2, 2, allow_nan=False))
batches = hnp.arrays(float, st.tuples(st.integers(1, 3), st.just(N), st.just(n)),
                     elements=st.floats(-2, 2, allow_nan=False))


def exact_value(expr, point):
    """expr at the point by sympy: substitute exact rationals of the floats, 30 digits."""
    values = {s: sympy.Rational(float(v)) for s, v in zip(SYMBOLS, np.ravel(point))}
    return complex(expr.subs(values).evalf(30))


def central_difference(f, x, out_shape):
    """d f / d x_k by central differences with Richardson extrapolation (steps h and h/2),
    for every flat coordinate k of x (N, n).  The extrapolation cancels the h^2 term, so a
    large higher derivative (46656 x^4 at 0: a plain difference of the gradient is off by
    4*46656 h^2 there) is not mistaken for a wrong compiled derivative."""
    flat = x.ravel()
    columns = []
    for k in range(flat.size):
        estimates = []
        for h in (FD_STEP * (1 + abs(flat[k])), FD_STEP * (1 + abs(flat[k])) / 2):
            up, down = flat.copy(), flat.copy()
            up[k] += h
            down[k] -= h
            estimates.append((f(up.reshape(x.shape)) - f(down.reshape(x.shape))) / (2 * h))
        columns.append((4 * estimates[1] - estimates[0]) / 3)
    return np.moveaxis(np.array(columns), 0, -1).reshape(out_shape)


@given(S.grammar_expressions(NAMES, smooth=True), points)
def test_compiled_cost_gradient_hessian_match_sympy_subs(pair, point):
    text, expr = pair
    compiled = codegen.compile_task(expr, SYMBOLS, N, n)
    gradient = codegen.gradient_exprs(expr, SYMBOLS)
    hessian = codegen.hessian_matrix(gradient, SYMBOLS)
    expected_cost = exact_value(expr, point)
    expected_gradient = np.array([exact_value(g, point) for g in gradient])
    expected_hessian = np.array([[exact_value(hessian[r, c], point) for c in range(N * n)] for r in range(N * n)])
    # The smooth strategy is real-valued on the reals.
    assert abs(expected_cost.imag) == 0
    for got, expected in [
        (compiled.cost(point), expected_cost.real),
        (compiled.gradient(point).ravel(), expected_gradient.real),
        (compiled.hessian(point), expected_hessian.real),
    ]:
        scale = 1 + np.max(np.abs(expected))
        np.testing.assert_allclose(got, expected, rtol=0, atol=COMPILED_VS_SYMPY_RTOL * scale, err_msg=text)


@given(S.grammar_expressions(NAMES, smooth=True), points)
def test_compiled_derivatives_match_finite_differences(pair, point):
    text, expr = pair
    compiled = codegen.compile_task(expr, SYMBOLS, N, n)
    gradient = compiled.gradient(point)
    hessian = compiled.hessian(point)
    # Finite differences are an oracle only where the step resolves the function's local length
    # scale (sin(10000 x) has none at h = 3e-5); the exact derivatives are checked against sympy above.
    step = FD_STEP * (1 + np.max(np.abs(point)))
    assume(step * np.max(np.abs(hessian)) < 1e-2 * (1 + np.max(np.abs(gradient))))
    fd_gradient = central_difference(compiled.cost, point, (N, n))
    fd_hessian = central_difference(lambda x: compiled.gradient(x).ravel(), point, (N * n, N * n))
    scale = 1 + max(abs(float(compiled.cost(point))), np.max(np.abs(gradient)))
    np.testing.assert_allclose(gradient, fd_gradient, rtol=0, atol=FD_RTOL * scale, err_msg=text)
    scale = 1 + max(np.max(np.abs(gradient)), np.max(np.abs(hessian)))
    np.testing.assert_allclose(hessian, fd_hessian.T, rtol=0, atol=FD_RTOL * scale, err_msg=text)
    np.testing.assert_array_equal(hessian, hessian.T)


@given(S.grammar_expressions(NAMES, smooth=True), batches)
def test_batches_evaluate_row_by_row(pair, batch):
    _, expr = pair
    compiled = codegen.compile_task(expr, SYMBOLS, N, n)
    assert compiled.cost(batch).shape == batch.shape[:-2]
    assert compiled.gradient(batch).shape == batch.shape
    assert compiled.hessian(batch).shape == batch.shape[:-2] + (N * n, N * n)
    for function in compiled:
        values = function(batch)
        for r in range(batch.shape[0]):
            row = function(batch[r])
            # Relative to the scale of the row: entries may be sums that cancel.
            np.testing.assert_allclose(values[r], row, rtol=0, atol=BATCH_VS_SINGLE_RTOL * (1 + np.max(np.abs(row))))


def test_constants_broadcast_to_the_batch_shape():
    compiled = codegen.compile_task(sympy.Integer(7), SYMBOLS, N, n)
    x = np.zeros((4, 3, N, n))
    assert compiled.cost(x).shape == (4, 3)
    assert np.all(compiled.cost(x) == 7)
    assert np.all(compiled.gradient(x) == 0) and compiled.gradient(x).shape == x.shape
    assert compiled.hessian(x).shape == (4, 3, N * n, N * n)
    linear = codegen.compile_task(parse_expression("3*x_1_1 + x_2_2**2", TABLE), SYMBOLS, N, n)
    g = linear.gradient(np.ones((5, N, n)))
    np.testing.assert_array_equal(g[:, 0, 0], 3.0)
    np.testing.assert_array_equal(g[:, 1, 1], 2.0)
    assert linear.hessian(np.ones((5, N, n)))[:, 3, 3].tolist() == [2.0] * 5


def test_compile_expression_vector_task_fix_the_symbol_order():
    a, b = sympy.symbols("a b", real=True)
    f = codegen.compile_expression(a - 2 * b, (a, b))
    assert f(np.array([[1.0, 0.0], [0.0, 1.0]])).tolist() == [1.0, -2.0]
    assert f(np.array([1.0, 1.0])).shape == ()
    v = codegen.compile_vector([a, b, sympy.Integer(1)], (b, a))
    assert v(np.array([[1.0, 2.0]])).tolist() == [[2.0, 1.0, 1.0]]
    # The Hessian is compiled from its upper triangle and mirrored, in the given symbol order:
    # J = a^2 b + 3 b over (b, a) at b = 2, a = 3 has H = [[0, 2a], [2a, 2b]].
    task = codegen.compile_task(a**2 * b + 3 * b, (b, a), 1, 2)
    assert task.gradient(np.array([[2.0, 3.0]])).tolist() == [[12.0, 12.0]]
    assert task.hessian(np.array([[2.0, 3.0]])).tolist() == [[0.0, 6.0], [6.0, 4.0]]
    with pytest.raises(ValueError):
        f(np.zeros((2, 3)))


def test_overflow_gives_inf_or_nan_without_warnings():
    expr = parse_expression("exp(x_1_1) * x_1_2 + log(x_2_1) + sqrt(x_2_2)", TABLE)
    compiled = codegen.compile_task(expr, SYMBOLS, N, n)
    x = np.array([[1e4, 0.0], [-1.0, -1.0]])  # overflow, 0*inf, log and sqrt of negatives
    assert not np.isfinite(compiled.cost(x))
    assert not np.all(np.isfinite(compiled.gradient(x)))
    assert not np.all(np.isfinite(compiled.hessian(x)))


def test_floor_and_abs_derivatives_are_taken_almost_everywhere():
    expr = parse_expression("floor(x_1_1) + Abs(x_1_2)**3 + Abs(x_2_1*x_2_2)", TABLE)
    compiled = codegen.compile_task(expr, SYMBOLS, N, n)
    x = np.array([[1.5, -2.0], [3.0, -0.5]])
    np.testing.assert_allclose(compiled.gradient(x), [[0.0, -12.0], [0.5, -3.0]])  # sign(x*y)*y
    hessian = compiled.hessian(x)
    assert hessian[1, 1] == pytest.approx(12.0) and hessian[2, 3] == pytest.approx(-1.0)
    assert hessian[0, 0] == 0.0


def test_program_differentiation_agrees_with_sympy_diff_on_a_product():
    xs = sympy.symbols("a b c d", real=True)
    expr = sympy.Mul(*[sympy.sqrt(1 + (xs[i] - xs[j]) ** 2) for i in range(4) for j in range(i + 1, 4)])
    program, jacobian = codegen.differentiate_program(codegen.program_of([expr]), xs)
    gradient = codegen.compile_program(codegen.Program(program.assignments, tuple(jacobian[0])), xs)
    point = [0.3, -1.2, 0.7, 2.0]
    expected = [float(sympy.diff(expr, s).subs(dict(zip(xs, point)))) for s in xs]
    np.testing.assert_allclose(gradient(*point), expected, rtol=1e-13)


def test_integer_literals_beyond_int64_compile():
    # Printed as a Python int, 64000000000000000002 reached numpy's log as an object: TypeError.
    expr = parse_expression("log(64000000000000000002)*(x_1_1 - 1)**2", TABLE)
    compiled = codegen.compile_task(expr, SYMBOLS, N, n)
    point = np.ones((N, n)) * 2
    np.testing.assert_allclose(compiled.cost(point), np.log(6.4e19), rtol=1e-12)
    np.testing.assert_allclose(compiled.gradient(point)[0, 0], 2 * np.log(6.4e19), rtol=1e-12)
    constant = codegen.compile_expression(parse_expression("sin(log(64000000000000000002))", TABLE), SYMBOLS)
    np.testing.assert_allclose(constant(point.reshape(1, -1)), np.sin(np.log(6.4e19)), rtol=1e-12)


def test_finite_differences_tolerate_a_large_fourth_derivative():
    # 46656 x^4 at 0: hypothesis found that a plain central difference is off by 4*46656 h^2.
    expr = parse_expression("(x_1_1*x_1_1*6**3)**2", TABLE)
    compiled = codegen.compile_task(expr, SYMBOLS, N, n)
    point = np.zeros((N, n))
    fd_hessian = central_difference(lambda x: compiled.gradient(x).ravel(), point, (N * n, N * n))
    np.testing.assert_allclose(compiled.hessian(point), fd_hessian.T, rtol=0, atol=FD_RTOL)


def test_floor_division_evaluates_on_integer_arrays():
    k = sympy.Symbol("k", real=True)
    f = codegen.compile_expression(parse_expression("k//2 + 10*(k//3)", {"k": k}), (k,))
    ks = np.array([0, 1, 2, 3, 4, 5, 6, 7, 99, 10**6 + 1, 2**40 + 3, -1, -4, -5], dtype=np.int64)
    assert f(ks[:, None]).tolist() == [float(v // 2 + 10 * (v // 3)) for v in ks]


# ---------------------------------------------------------------- every backend

BACKEND_NAMES = codegen.BACKENDS.names


@pytest.mark.parametrize("backend", BACKEND_NAMES)
@settings(max_examples=20)  # each numba example compiles two functions
@given(S.grammar_expressions(NAMES, smooth=True), points)
def test_every_backend_matches_sympy_subs(backend, pair, point):
    text, expr = pair
    got = codegen.compile_expression(expr, SYMBOLS, backend=backend)(point.reshape(1, -1))[0]
    expected = exact_value(expr, point).real
    np.testing.assert_allclose(got, expected, rtol=0, atol=COMPILED_VS_SYMPY_RTOL * (1 + abs(expected)), err_msg=text)
    vector = codegen.compile_vector([expr, 2 * expr, sympy.Integer(5)], SYMBOLS, backend=backend)(point.reshape(-1))
    np.testing.assert_allclose(vector, [expected, 2 * expected, 5.0], rtol=0,
                               atol=COMPILED_VS_SYMPY_RTOL * (1 + 2 * abs(expected)), err_msg=text)


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_every_backend_gives_the_hand_derived_values(backend):
    a, b = sympy.symbols("a b", real=True)
    f = codegen.compile_expression(a - 2 * b, (a, b), backend=backend)
    assert f(np.array([[1.0, 0.0], [0.0, 1.0]])).tolist() == [1.0, -2.0]
    assert f(np.array([1.0, 1.0])).shape == ()
    v = codegen.compile_vector([a, b, sympy.Integer(1)], (b, a), backend=backend)
    assert v(np.array([[1.0, 2.0]])).tolist() == [[2.0, 1.0, 1.0]]
    # J = 3 (x_1_1 - 2)^2 + sqrt(x_1_2^2 + 16) + floor(x_2_1) + |x_2_2| / x_1_2 at (4, 3, 2.5, -6): 12 + 5 + 2 + 2
    expr = parse_expression("3*(x_1_1 - 2)**2 + sqrt(x_1_2**2 + 16) + floor(x_2_1) + Abs(x_2_2)/x_1_2", TABLE)
    assert codegen.compile_expression(expr, SYMBOLS, backend=backend)(np.array([4.0, 3.0, 2.5, -6.0])) == 21.0
    with pytest.raises(ValueError):
        f(np.zeros((2, 3)))


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_every_backend_gives_inf_or_nan_without_warnings(backend):
    import warnings

    expr = parse_expression("exp(x_1_1) * x_1_2 + log(x_2_1) + sqrt(x_2_2) + 1/x_1_2", TABLE)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        value = codegen.compile_expression(expr, SYMBOLS, backend=backend)(np.array([1e4, 0.0, -1.0, -1.0]))
    assert not np.isfinite(value)


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_every_backend_takes_integer_literals_beyond_int64_and_floor_division(backend):
    expr = parse_expression("log(64000000000000000002)*(x_1_1 - 1)**2", TABLE)
    np.testing.assert_allclose(codegen.compile_expression(expr, SYMBOLS, backend=backend)(np.full(4, 2.0)),
                               np.log(6.4e19), rtol=1e-12)
    k = sympy.Symbol("k", real=True)
    f = codegen.compile_expression(parse_expression("k//2 + 10*(k//3)", {"k": k}), (k,), backend=backend)
    ks = np.array([0, 1, 2, 3, 7, 99, 10**6 + 1, -1, -4, -5], dtype=np.int64)
    assert f(ks[:, None]).tolist() == [float(v // 2 + 10 * (v // 3)) for v in ks]


@settings(max_examples=20)
@given(S.grammar_expressions(NAMES, smooth=True), batches)
def test_numba_backend_equals_numpy_backend_to_rounding(pair, batch):
    """Same cse, same symbol order: the backends differ only where numpy's vectorised math
    functions round a last bit differently from libm's."""
    text, expr = pair
    flat = batch.reshape(batch.shape[0], -1)
    fast = codegen.compile_expression(expr, SYMBOLS, backend="numba")(flat)
    portable = codegen.compile_expression(expr, SYMBOLS)(flat)
    np.testing.assert_allclose(fast, portable, rtol=0, atol=BATCH_VS_SINGLE_RTOL * 10 * (1 + np.abs(portable).max()),
                               err_msg=text)


def _same_bits(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return np.array_equal(a, b, equal_nan=True) and np.array_equal(np.signbit(a), np.signbit(b))


@settings(max_examples=30)  # each example compiles a numba function
@given(S.grammar_expressions(NAMES), batches)
def test_where_bit_identical_says_so_the_backends_give_the_same_bits(pair, batch):
    """``bit_identical`` is what lets ``auto`` choose a backend by cost (sim/engine.py): where it says
    True, numba and numpy agree to the bit, on the points drawn and on a large random batch."""
    text, expr = pair
    if not codegen.bit_identical(expr):
        return
    wide = np.random.default_rng(0).normal(size=(4000, N * n)) * 7.0
    for flat in (batch.reshape(batch.shape[0], -1), wide):
        fast = codegen.compile_expression(expr, SYMBOLS, backend="numba")(flat)
        assert _same_bits(fast, codegen.compile_expression(expr, SYMBOLS)(flat)), text


def test_bit_identical_accepts_the_correctly_rounded_operations_only():
    exact = ["3*(x_1_1 - 2)**2 + x_1_2/(1 + x_2_1**2) - 0.25*x_2_2", "sqrt(x_1_1**2 + x_1_2**2) + 1/sqrt(1 + x_2_1**2)",
             "Abs(x_1_1 - x_2_1) + floor(x_1_2) + Max(x_2_2, 1) + Min(x_1_1, pi)"]
    inexact = ["exp(-x_1_1**2)", "log(1 + x_1_1**2)", "sin(x_1_1)", "x_1_1**3", "(1 + x_1_1**2)**(-2)",
               "(1 + x_1_1**2)**1.5", "x_1_2 + tanh(x_2_1)"]
    wide = np.random.default_rng(1).normal(size=(20000, N * n)) * 7.0
    for text in exact:
        expr = parse_expression(text, TABLE)
        assert codegen.bit_identical(expr), text
        assert _same_bits(codegen.compile_expression(expr, SYMBOLS, backend="numba")(wide),
                          codegen.compile_expression(expr, SYMBOLS)(wide)), text
    for text in inexact:
        assert not codegen.bit_identical(parse_expression(text, TABLE)), text


def test_numba_source_is_the_cse_in_symbol_order():
    expr = parse_expression("sqrt(x_1_1**2 + x_1_2**2) + exp(sqrt(x_1_1**2 + x_1_2**2))", TABLE)
    source = codegen.numba_source([expr], SYMBOLS)
    lines = source.splitlines()
    assert lines[0] == "def f(_state):"
    assert lines[1:5] == [f"    {s.name} = _state[{k}]" for k, s in enumerate(SYMBOLS)]
    assert sum("math.sqrt" in line for line in lines) == 1  # the shared subexpression once


def test_unknown_backend_is_refused():
    from bcast.errors import InputError

    with pytest.raises(InputError):
        codegen.compile_expression(sympy.Integer(1), SYMBOLS, backend="cuda")
