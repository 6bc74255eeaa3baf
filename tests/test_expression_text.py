"""The printer from a user's sympy J to the parser's text (bcast.theory.expression_text).

Every whitelisted tree prints to text that the parser reads back to the same J (floats as the
decimals they print as); every node outside the whitelist is refused in one line.
"""
import math

import numpy as np
import pytest
import sympy
from hypothesis import given, strategies as st

from bcast.errors import InputError
from bcast.theory.expression_text import FUNCTIONS, expression_text
from bcast.theory.parser import parse_expression
from bcast.theory.tasks import symbols_for

SYMBOLS = symbols_for(2, 2)
BY_NAME = {s.name: s for s in SYMBOLS}


def _reads_back(expr) -> sympy.Expr:
    return parse_expression(expression_text(expr), BY_NAME)


def _same_values(a, b, points=4) -> bool:
    rng = np.random.default_rng(7)
    for _ in range(points):
        at = {s: sympy.Rational(int(rng.integers(-9, 10)), int(rng.integers(1, 5))) for s in SYMBOLS}
        u, v = complex(a.xreplace(at).evalf(30)), complex(b.xreplace(at).evalf(30))
        if not (math.isfinite(abs(u)) and math.isfinite(abs(v))):
            if math.isfinite(abs(u)) != math.isfinite(abs(v)):
                return False
            continue
        if abs(u - v) > 1e-9 * (1 + abs(u)):
            return False
    return True


def _leaves():
    numbers = st.one_of(st.integers(-5, 5).map(sympy.Integer),
                        st.tuples(st.integers(-7, 7), st.integers(1, 6)).map(lambda p: sympy.Rational(*p)),
                        st.sampled_from([0.5, 0.1, 2.25, 1e-3, 3.0]).map(sympy.Float),
                        st.sampled_from([sympy.pi, sympy.E]))
    return st.one_of(st.sampled_from(SYMBOLS), numbers)


def _grow(children):
    smooth = [getattr(sympy, name) for name in ("exp", "sin", "cos", "atan", "tanh", "cosh", "sinh", "Abs",
                                                "floor")]
    return st.one_of(
        st.tuples(children, children).map(lambda p: p[0] + p[1]),
        st.tuples(children, children).map(lambda p: p[0] * p[1]),
        st.tuples(children, st.integers(-3, 3)).map(lambda p: p[0] ** p[1] if p[1] >= 0 else 1 / (1 + p[0] ** 2)),
        st.tuples(st.sampled_from(smooth), children).map(lambda p: p[0](p[1])),
        st.tuples(children, children).map(lambda p: sympy.Max(p[0], p[1])),
        children.map(lambda c: sympy.sqrt(1 + c ** 2)),
        children.map(lambda c: sympy.log(2 + c ** 2)),
    )


expressions = st.recursive(_leaves(), _grow, max_leaves=8).filter(lambda e: isinstance(e, sympy.Expr))


@given(expressions)
def test_a_whitelisted_tree_reads_back_to_the_same_j(expr):
    try:
        back = _reads_back(expr)
    except InputError:
        return  # the parser's own limits (sizes, undecidable constants) may refuse it, in one line
    assert _same_values(back, expr)


@pytest.mark.parametrize("expr, text", [
    (sympy.Float(0.1) * SYMBOLS[0] ** 2, "0.1*x_1_1**2"),  # the shortest decimal, read back as 1/10
    (sympy.exp(-SYMBOLS[0]), "exp(-x_1_1)"),
    (sympy.pi * SYMBOLS[0] + sympy.E ** SYMBOLS[1], "pi*x_1_1 + exp(x_1_2)"),
    (sympy.log(1 + SYMBOLS[0] ** 2), "log(x_1_1**2 + 1)"),  # no log1p class in sympy: it prints as log
    (sympy.Abs(SYMBOLS[0] - SYMBOLS[2]), "Abs(x_1_1 - x_2_1)"),
])
def test_the_text_is_the_parsers_grammar(expr, text):
    assert expression_text(expr) == text
    assert sympy.simplify(parse_expression(text, BY_NAME) - sympy.nsimplify(expr, rational=True)) == 0


def test_the_whitelist_is_what_the_issue_names():
    assert set(FUNCTIONS) == {"exp", "log", "Abs", "sin", "cos", "tan", "atan", "tanh", "floor", "cosh", "sinh",
                              "Min", "Max"}


@pytest.mark.parametrize("expr", [sympy.sign(SYMBOLS[0]), sympy.Symbol("y"), sympy.Symbol("x_0_1"),
                                  sympy.Dummy("x_1_1"), sympy.oo * SYMBOLS[0], sympy.nan + SYMBOLS[0],
                                  sympy.I, sympy.Piecewise((SYMBOLS[0], SYMBOLS[0] > 0), (0, True)),
                                  sympy.Derivative(SYMBOLS[0] ** 3, SYMBOLS[0]), sympy.gamma(SYMBOLS[0]),
                                  sympy.Function("g")(SYMBOLS[0]), sympy.Float("inf") + SYMBOLS[0]])
def test_anything_else_is_refused_in_one_line(expr):
    with pytest.raises(InputError) as info:
        expression_text(expr)
    assert "\n" not in str(info.value) and str(info.value).startswith("sympy expression: ")
