"""The safe expression parser (theory/parser.py): grammar, exactness, limits, no code execution."""
import ast
import builtins
import math
import sys
from pathlib import Path

import pytest
import sympy
from hypothesis import given
from hypothesis import strategies as st

import bcast.theory.parser as parser_module
import bcast.kernel.syntax as syntax_module
from bcast.errors import InputError
from bcast.testing import strategies as S
from bcast.theory.parser import MAX_DEPTH, MAX_EXPONENT, MAX_LENGTH, parse_expression

NAMES = ("x_1_1", "x_1_2", "x_2_1", "x_2_2")
SYMBOLS = {name: sympy.Symbol(name, real=True) for name in NAMES}
x11, x12 = SYMBOLS["x_1_1"], SYMBOLS["x_1_2"]


@given(S.grammar_expressions(NAMES))
def test_random_grammar_expressions_parse_to_the_expected_tree(pair):
    text, expected = pair
    parsed = parse_expression(text, SYMBOLS)
    # Both are built by sympy's own constructors, so the trees agree exactly.
    assert parsed == expected, text


@pytest.mark.parametrize(
    "text, expected",
    [
        ("-x_1_1**2", -(x11**2)),
        ("(-x_1_1)**2", x11**2),
        ("2**3**2", sympy.Integer(512)),
        ("2**-1", sympy.Rational(1, 2)),
        ("x_1_1 - x_1_2 - 1", x11 - x12 - 1),
        ("x_1_1/2/4", x11 / 8),
        ("--x_1_1", x11),
        ("+x_1_1", x11),
        ("1 + 2*3", sympy.Integer(7)),
        ("0.5", sympy.Rational(1, 2)),
        (".25", sympy.Rational(1, 4)),
        ("1e30", sympy.Integer(10**30)),
        ("2.5E-3", sympy.Rational(1, 400)),
        ("1.", sympy.Integer(1)),
        ("pi + E", sympy.pi + sympy.E),
        ("sqrt(x_1_1**2 + x_1_2**2)", sympy.sqrt(x11**2 + x12**2)),
        ("Abs(x_1_1) + floor(x_1_2) + tan(x_1_1) + atan(x_1_1) + tanh(x_1_2)",
         sympy.Abs(x11) + sympy.floor(x12) + sympy.tan(x11) + sympy.atan(x11) + sympy.tanh(x12)),
        ("exp(log(x_1_1)) * sin(x_1_1) * cos(x_1_2)", x11 * sympy.sin(x11) * sympy.cos(x12)),
        ("  x_1_1\t*\n2 ", 2 * x11),
        ("x_1_1**64", x11**64),
        ("(" * MAX_DEPTH + "x_1_1" + ")" * MAX_DEPTH, x11),
        # floor division: Python's //, at the level of * and /, left-associative
        ("x_1_1//2", sympy.floor(x11 / 2)),
        ("x_1_1//2 + 1", sympy.floor(x11 / 2) + 1),
        ("2*x_1_1//3", sympy.floor(2 * x11 / 3)),
        ("x_1_1//2*3", 3 * sympy.floor(x11 / 2)),
        ("x_1_1//2//2", sympy.floor(sympy.floor(x11 / 2) / 2)),
        ("x_1_1/2//3", sympy.floor(x11 / 6)),
        ("x_1_1//2**2", sympy.floor(x11 / 4)),
        ("x_1_1 // 0.5", sympy.floor(2 * x11)),
        ("7//2", sympy.Integer(3)),
        ("-7//2", sympy.Integer(-4)),
        ("7.5//2", sympy.Integer(3)),
        ("2**3//3", sympy.Integer(2)),
    ],
)
def test_known_parses(text, expected):
    assert parse_expression(text, SYMBOLS) == expected


def test_decimals_are_exact_rationals():
    value = parse_expression("0.1 + 0.2", {})
    assert value == sympy.Rational(3, 10) and isinstance(value, sympy.Rational)


@pytest.mark.parametrize("text", S.HOSTILE_INPUTS)
def test_hostile_inputs_are_refused_with_one_line(text):
    with pytest.raises(InputError) as info:
        parse_expression(text, SYMBOLS)
    message = str(info.value)
    assert message and "\n" not in message


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("os", "'os' at position 0"),
        ("x_1_1 + x_7_1", "'x_7_1' at position 8"),
        ("x_1_1.real", "'.' is not allowed at position 5"),
        ("2**1000", f"exponent 1000 at position 1 exceeds the limit {MAX_EXPONENT}"),
        ("1 + 2)", "')' at position 5"),
        ("(1 + 2", "'(' at position 0"),
        ("sqrt(1, 2)", "'sqrt' at position 0 takes 1 argument, got 2"),
        ("foo(1)", "'foo' at position 0"),
        ("1 2", "'2' at position 2"),
        ("x" * (MAX_LENGTH + 1), f"longer than {MAX_LENGTH} characters"),
        ("(" * (MAX_DEPTH + 1) + "1" + ")" * (MAX_DEPTH + 1), f"deeper than {MAX_DEPTH}"),
        ("1//0", "division by zero at position 1"),
        ("x_1_1//(x_1_2 - x_1_2)", "division by zero at position 5"),
        ("x_1_1///2", "'/' at position 7"),
        ("x_1_1/ /2", "'/' at position 7"),
    ],
)
def test_messages_name_the_token_and_position(text, fragment):
    with pytest.raises(InputError, match=None) as info:
        parse_expression(text, SYMBOLS)
    assert fragment in str(info.value)


@given(S.hostile_text(NAMES))
def test_fuzzed_text_outside_the_grammar_is_refused(text):
    with pytest.raises(InputError):
        parse_expression(text, SYMBOLS)


@given(st.text(alphabet=st.characters(codec="utf-8"), max_size=60), st.sampled_from(S.FORBIDDEN_CHARACTERS))
def test_arbitrary_text_with_a_forbidden_character_is_refused(text, bad):
    with pytest.raises(InputError):
        parse_expression(text + bad, SYMBOLS)


@given(st.text(max_size=40))
def test_arbitrary_text_parses_or_raises_input_error_only(text):
    try:
        result = parse_expression(text, SYMBOLS)
    except InputError as error:
        assert "\n" not in str(error)
    else:
        assert isinstance(result, sympy.Expr)
        assert result.free_symbols <= set(SYMBOLS.values())


def test_exponent_towers_and_huge_folded_numbers_are_refused():
    for text in ("2**64**64", "(2**64)**64", "((9**64)**64)**64", "x_1_1**(8*9)", "x_1_1**-65"):
        with pytest.raises(InputError):
            parse_expression(text, SYMBOLS)
    assert parse_expression("x_1_1**(8*8)", SYMBOLS) == x11**64


def test_names_outside_the_symbol_table_are_refused_by_name():
    symbols = {f"x_{i}_1": sympy.Symbol(f"x_{i}_1", real=True) for i in range(1, 7)}
    parse_expression("x_6_1", symbols)
    with pytest.raises(InputError, match="'x_7_1'"):
        parse_expression("x_6_1 + x_7_1", symbols)


def test_the_function_whitelist_is_a_parameter():
    assert parse_expression("sqrt(4)", SYMBOLS, functions={"sqrt": sympy.sqrt}) == 2
    with pytest.raises(InputError, match="'sin'"):
        parse_expression("sin(1)", SYMBOLS, functions={"sqrt": sympy.sqrt})


# ------------------------------------------------------------------- never executes user text

_REAL_EVALUATORS = (builtins.eval, builtins.exec, builtins.compile, builtins.__import__)
_FORBIDDEN_CALLEES = {"eval", "exec", "compile", "sympify", "parse_expr", "S", "__import__", "getattr"}


@pytest.mark.parametrize("module, marker", [(parser_module, "convert"), (syntax_module, "tokenize")])
def test_parser_source_calls_no_evaluator(module, marker):
    """Static proof: no call in the whitelist parser (both halves) reaches an evaluator by name."""
    tree = ast.parse(Path(module.__file__).read_text())
    called = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            func = node.func
            if isinstance(func, ast.Name):
                called.add(func.id)
            elif isinstance(func, ast.Attribute):
                owner = func.value.id if isinstance(func.value, ast.Name) else "?"
                if (owner, func.attr) != ("re", "compile"):  # the tokenizer's regexes
                    called.add(func.attr)
    assert marker in called  # the walk does see the parser's calls
    assert not called & _FORBIDDEN_CALLEES


def _record_evaluator_calls(function):
    """Run ``function`` under a profiler; list every eval/exec/compile and str-sympify call."""
    seen = []
    evaluators = _REAL_EVALUATORS

    def profile(frame, event, arg):
        if event == "c_call" and any(arg is e for e in evaluators):
            seen.append(arg.__name__)
        elif event == "call" and frame.f_code.co_name in {"sympify", "parse_expr", "_sympify"}:
            first = next(iter(frame.f_locals.values()), None)
            if isinstance(first, str) or frame.f_code.co_name == "parse_expr":
                seen.append(f"{frame.f_code.co_name}({first!r})")

    previous = sys.getprofile()
    sys.setprofile(profile)
    try:
        function()
    finally:
        sys.setprofile(previous)
    return seen


def test_the_recorder_sees_evaluators():
    """The recorder below must be able to fail: it flags sympify/parse_expr/eval of text."""
    assert _record_evaluator_calls(lambda: sympy.sympify("1 + 1"))
    assert _record_evaluator_calls(lambda: sympy.parsing.sympy_parser.parse_expr("1 + 1"))
    assert _record_evaluator_calls(lambda: eval("1 + 1"))


@pytest.mark.parametrize(
    "text",
    ["x_1_1**2 + sqrt(x_2_1) - 0.5e3/pi", "__import__('os').system('echo hacked')", "x_1_1.real",
     "lambda: 0", "exec('1')", "eval", "1e30 * E"],
)
def test_parsing_never_executes_or_sympifies_text(text, monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("an evaluator was called")

    monkeypatch.setattr(builtins, "eval", refuse)
    monkeypatch.setattr(builtins, "exec", refuse)
    monkeypatch.setattr(sympy, "sympify", refuse)
    monkeypatch.setattr(sympy, "parse_expr", refuse, raising=False)
    monkeypatch.setattr(sympy.parsing.sympy_parser, "parse_expr", refuse)

    def run():
        try:
            parse_expression(text, SYMBOLS)
        except InputError:
            pass

    assert _record_evaluator_calls(run) == []


def test_valid_results_are_finite_numbers_where_constant():
    value = parse_expression("sqrt(2)**2 + log(E) + atan(1)*4/pi", SYMBOLS)
    assert value == 4
    assert math.isfinite(float(parse_expression("1e-300 * 1e-30", SYMBOLS)))


@pytest.mark.parametrize("text", ["sqrt(-1)*x_1_1**2", "log(-1) + x_1_1**2", "x_1_1**2 + (-1)**(1/2)",
                                  "(-8)**(1/3)*x_1_1**2", "sqrt(pi - 4)"])
def test_non_real_constants_are_refused(text):
    # These once reached the checker as complex sympy numbers and crashed it with a TypeError.
    with pytest.raises(InputError, match="not a real number") as info:
        parse_expression(text, {"x_1_1": sympy.Symbol("x_1_1", real=True)})
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("a, b", [(7, 2), (-7, 2), (7, -2), (-7, -2), (0, 3), (6, 3), (1, 7)])
def test_floor_division_of_constants_is_pythons(a, b):
    assert parse_expression(f"({a})//({b})", {}) == a // b


def test_floor_division_is_floor_of_the_quotient():
    k = sympy.Symbol("k", integer=True, nonnegative=True)
    table = {"k": k}
    for slashes, floor in [
        ("2.1/(k//2+151)**1.55", "2.1/(floor(k/2)+151)**1.55"),
        ("6/(k//2+1)**0.86", "6/(floor(k/2)+1)**0.86"),
        ("a0/(k//2+1+av)**ap", "a0/(floor(k/2)+1+av)**ap"),
    ]:
        names = dict(table, **{name: sympy.Symbol(name, positive=True) for name in ("a0", "av", "ap")})
        assert parse_expression(slashes, names) == parse_expression(floor, names), slashes
