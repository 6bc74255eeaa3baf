"""Hostile expressions: every input ends, within its budget, in a verdict or a one-line refusal (issue 10).

The property test feeds generated towers, nested exp/floor, huge coefficients, hidden
zeros, long products and wide powers (tests/strategies.py: hostile_expressions)
through the parser and all of Theorem 1's conditions under a small budget, and
checks the time each case took.  The regression tests pin each example of the
issue to its outcome.
"""
import faulthandler
import json
import sys
import time
import warnings

import numpy as np
import pytest
import sympy
from hypothesis import given, settings

from bcast.cli import main
from bcast.errors import InputError
from bcast.theory.budget import budget_for, use_budget
from bcast.theory.constants import decide
from bcast.theory.conditions import CONDITIONS, check_all
from bcast.theory.gains import paper_gains
from bcast.theory.parser import MAX_EXPONENT, parse_expression
from bcast.theory.perturbations import make_perturbation
from bcast.theory.tasks import task_from_expression
from bcast.testing import strategies as S

NAMES = ("x_1_1", "x_1_2")
SYMBOLS = {name: sympy.Symbol(name, real=True) for name in NAMES}
BUDGET = budget_for(0.5)  # steps 0.5 s, parse 0.25 s, a condition 1.5 s
SLACK = 4.0  # seconds of overhead per case (task building, compiling J, a loaded machine)
HARD_STOP = 120  # faulthandler ends the test run if a case ever hangs (it must not)


def run_case(text):
    """("refused", message) or ("checked", {name: Verdict}), with the seconds it took."""
    start = time.monotonic()
    faulthandler.dump_traceback_later(HARD_STOP, exit=True, file=sys.stderr)
    try:
        with use_budget(BUDGET), warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")  # as bcast check does: numeric warnings are data, never output
            try:
                task = task_from_expression(text, N=1, n=2)
            except InputError as error:
                return "refused", str(error), time.monotonic() - start
            results = check_all(task, paper_gains(0.5, 10, 0.9, 0.1, 0.2), make_perturbation("bernoulli"))
            return "checked", results, time.monotonic() - start
    finally:
        faulthandler.cancel_dump_traceback_later()


@settings(max_examples=12)
@given(S.hostile_expressions(NAMES))
def test_hostile_expressions_end_in_a_verdict_or_a_refusal_in_time(text):
    outcome, value, elapsed = run_case(text)
    assert elapsed < BUDGET.parse + len(CONDITIONS) * BUDGET.condition + SLACK, (text, outcome, elapsed)
    if outcome == "refused":
        assert value and "\n" not in value, text
    else:
        assert list(value) == list(CONDITIONS)
        for result in value.values():
            assert result.verdict in ("holds", "fails", "unknown")


@pytest.mark.parametrize("text", [
    # found by the property above: floor's unevaluated derivative in the Hessian, substituted along a ray
    "(floor(x_1_1)**64) + ((x_1_1-1)*(x_1_1-2)*(x_1_1-3)*(x_1_1-4)*(x_1_1-5)*(x_1_1-6)*(x_1_1-7)*(x_1_1-8))",
    "floor(x_1_1)**2 + x_1_2**4",
])
def test_found_hostile_expressions_end_in_a_verdict(text):
    outcome, value, _ = run_case(text)
    assert outcome == "refused" or all(result.verdict in ("holds", "fails", "unknown") for result in value.values())


def _cli(capsys, *argv):
    start = time.monotonic()
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err, time.monotonic() - start


# ---------------------------------------------------------------- the issue's examples, one by one


@pytest.mark.parametrize("text, fragment", [
    # hung for minutes: sympy evaluated floor(exp(1e10)) to all its 4e9 digits
    ("floor(exp(1e10))", "too large to evaluate"),
    # RecursionError, PrecisionExhausted
    ("floor(exp(1e300))", "exceeds the limit 2**512"),
    ("floor(exp(1e100))", "too large to evaluate"),
    ("floor(pi*1e300)**2", "exceeds the limit 2**512"),
    ("floor(pi*1e150)**2", "larger than 2**512"),
    # folded to x_1_1**1073741824, then a dense polynomial past 4 GiB
    ("((((x_1_1**64)**64)**64)**64)**64", f"exponent 4096 after folding exceeds the limit {MAX_EXPONENT}"),
    # OverflowError, and "Exceeds the limit (4300 digits) for integer string conversion"
    ("1e308*x_1_1**2", "exceeds the limit 2**512"),
    ("(x_1_1*1e70)**64", "larger than 1200 bits"),
    # a hidden zero: accepted, and C1 said "holds, omega_0 = 0"
    ("x_1_1/(sin(1)**2 + cos(1)**2 - 1)", "division by zero"),
    # complex, but a 30-digit realness test saw 0
    ("x_1_1**2 + sqrt(atan(1e330) - pi/2)", "exceeds the limit 2**512"),
    ("x_1_1**2 + sqrt(atan(1e150) - pi/2)", "not a real number"),
])
def test_the_issue_examples_are_refused_in_one_line_quickly(capsys, text, fragment):
    code, out, err, elapsed = _cli(capsys, "check", "--task-expr", text, "--N", "1", "--n", "2")
    assert code == 2 and out == "", err
    assert err.count("\n") == 1 and err.startswith("bcast: error: --task-expr: ") and fragment in err, err
    assert elapsed < 10


def test_a_hanging_gain_expression_is_refused_in_simulate(capsys):
    code, out, err, elapsed = _cli(capsys, "simulate", "--task", "consensus", "--iters", "4",
                                   "--a-expr", "floor(exp(1e10))/(k+1)", "--quiet")
    assert code == 2 and "--a-expr" in err and "too large to evaluate" in err and elapsed < 10


def test_hidden_zero_coefficients_cancel_exactly():
    assert parse_expression("sin(1)**2*x_1_1 + cos(1)**2*x_1_1 - x_1_1", SYMBOLS) == 0
    assert parse_expression("x_1_1*(sin(1)**2 + cos(1)**2) - x_1_1 + x_1_2", SYMBOLS) == SYMBOLS["x_1_2"]
    assert parse_expression("x_1_1**2*(sqrt(2)*sqrt(3) - sqrt(6)) + x_1_2", SYMBOLS) == SYMBOLS["x_1_2"]
    with pytest.raises(InputError, match="division by zero"):
        parse_expression("x_1_1/(sqrt(2) + sqrt(3) - sqrt(5 + 2*sqrt(6)))", SYMBOLS)
    # a nonzero constant that floats cannot tell from 0 (1e-150) keeps its sign: not real under sqrt
    with pytest.raises(InputError, match="not a real number"):
        parse_expression("sqrt(atan(1e150) - pi/2)", SYMBOLS)
    accepted = parse_expression("sqrt(pi/2 - atan(1e150))", SYMBOLS)
    assert decide(accepted).sign == 1 and accepted.is_positive is None  # sympy's assumptions cannot tell


def test_constants_sympy_cannot_evaluate_are_refused_not_guessed():
    with pytest.raises(InputError, match="cannot decide"):
        parse_expression("x_1_1 + tanh(5000) - 1", SYMBOLS)  # -2e-4343: beyond 2048 bits and no exact proof


def test_floor_of_constants_is_exact():
    assert parse_expression("floor(pi*1e100)", {}) == sympy.floor(sympy.pi * 10**100)
    assert parse_expression("floor(sqrt(2)*sqrt(8))", {}) == 4  # exactly an integer: proven, not rounded
    assert parse_expression("floor(exp(-1e100)) + floor(-exp(-1e100))", {}) == -1
    assert parse_expression("x_1_1 // (sqrt(2)*sqrt(2))", SYMBOLS) == sympy.floor(SYMBOLS["x_1_1"] / 2)


def test_wide_polynomial_powers_and_degrees_are_refused():
    wide = "(" + " + ".join(f"x_{i}_1" for i in range(1, 9)) + ")**64"
    symbols = {f"x_{i}_1": sympy.Symbol(f"x_{i}_1", real=True) for i in range(1, 9)}
    with pytest.raises(InputError, match="would expand to more than"):
        parse_expression(wide, symbols)
    with pytest.raises(InputError, match="total degree 129 exceeds"):
        parse_expression("x_1_1**64*x_1_2**64*x_1_3", {**SYMBOLS, "x_1_3": sympy.Symbol("x_1_3", real=True)})
    with pytest.raises(InputError, match="exponent 65 after folding"):
        parse_expression("x_1_1**64*x_1_1", SYMBOLS)
    assert parse_expression("x_1_1**64*x_1_2**64", SYMBOLS) == SYMBOLS["x_1_1"] ** 64 * SYMBOLS["x_1_2"] ** 64


def test_exact_c3_solve_that_does_not_end_is_unknown_within_the_budget(capsys):
    product = "*".join(f"(x_1_1-{i})" for i in range(1, 11))  # 34-41 s unbounded for the search's exact solve
    code, out, err, elapsed = _cli(capsys, "check", "--task-expr", product, "--budget", "0.5", "--json")
    assert code == 0 and json.loads(out)["conditions"]["C3"]["verdict"] == "holds"  # c3.polynomial-line, at once
    coupled = product + " + x_1_1*x_1_2**2"  # no one-variable rule applies: the search's solve is cut
    code, out, err, elapsed = _cli(capsys, "check", "--task-expr", coupled, "--budget", "0.5", "--json")
    assert code == 0, err
    c3 = json.loads(out)["conditions"]["C3"]
    assert c3["verdict"] == "unknown" and c3["method"] == "budget"
    assert "budget: the command's 0.5 s ran out (in C3" in c3["detail"]  # --budget bounds the whole command
    from bcast.theory.budget import COMMAND_OVERHEAD_SECONDS

    assert elapsed < 0.5 + COMMAND_OVERHEAD_SECONDS


def test_budget_option_is_validated(capsys):
    code, out, err, _ = _cli(capsys, "check", "--task", "consensus", "--budget", "0")
    assert code == 2 and "--budget" in err


@pytest.mark.parametrize("x", [-3000, -2001, -1999.5, -1, 0, 1, 1999.5, 2001, 3000])
def test_tanh_of_large_constants_is_enclosed_not_refused(x):
    """tanh is bounded: tanh(3e3) once hit the exp limit (found by the parser's grammar property)."""
    import math
    from fractions import Fraction

    from bcast.theory import constants

    value = sympy.tanh(sympy.Rational(Fraction(x)))
    box = constants.enclose(value, 200)
    low, high = constants.endpoints(box)
    assert -1 <= low <= high <= 1 and high - low < 2.0 ** -100
    assert low <= math.tanh(x) + 1e-15 and math.tanh(x) - 1e-15 <= high
