"""The kernel's whitelist parser (bcast.kernel.syntax): the written tree, sums over robots and pairs, targets."""
from fractions import Fraction

import pytest
import sympy

from bcast.errors import InputError
from bcast.kernel.syntax import MAX_TREE_NODES, parse
from bcast.theory.parser import parse_expression
from bcast.theory.tasks import symbols_for


def _sympy(text, N, n, targets=None):
    symbols = {s.name: s for s in symbols_for(N, n)}
    return parse_expression(text, symbols, robots=(N, n), targets=targets), symbols


def test_sums_over_robots_and_pairs_expand_to_the_written_terms():
    targets = [[Fraction(1), Fraction(2)], [Fraction(3), Fraction(4)], [Fraction(5), Fraction(6)]]
    compact, s = _sympy("sum(i, norm2(x_i - p_i)) + sum(i<j, exp(-norm2(x_i - x_j)))", 3, 2, targets)
    x = [[s[f"x_{i}_{d}"] for d in (1, 2)] for i in (1, 2, 3)]
    longhand = sum((x[i][0] - targets[i][0]) ** 2 + (x[i][1] - targets[i][1]) ** 2 for i in range(3))
    longhand += sum(sympy.exp(-((x[i][0] - x[j][0]) ** 2 + (x[i][1] - x[j][1]) ** 2))
                    for i in range(3) for j in range(i + 1, 3))
    assert sympy.expand(compact - longhand) == 0


@pytest.mark.parametrize("text, longhand", [
    ("sum(i, x_i_1)", "x_1_1 + x_2_1 + x_3_1"),
    ("sum(i<j, x_i_1*x_j_2)", "x_1_1*x_2_2 + x_1_1*x_3_2 + x_2_1*x_3_2"),
    ("prod(i, x_i_2)", "x_1_2*x_2_2*x_3_2"),
    ("sum(i, sum(j, x_i_1*x_j_1))", "(x_1_1 + x_2_1 + x_3_1)**2"),
    ("norm(x_1 - x_2)", "sqrt((x_1_1 - x_2_1)**2 + (x_1_2 - x_2_2)**2)"),
    ("norm2(2*x_1 - x_2/2)", "(2*x_1_1 - x_2_1/2)**2 + (2*x_1_2 - x_2_2/2)**2"),
    ("softplus(x_1_1) + log1p(x_1_2**2)", "log(1 + exp(x_1_1)) + log(1 + x_1_2**2)"),
    ("cosh(x_1_1) - sinh(x_2_1)", "cosh(x_1_1) - sinh(x_2_1)"),
    ("max(x_1_1, x_2_1, 0) + min(x_1_2, 1) + abs(x_3_1)", "Max(x_1_1, x_2_1, 0) + Min(x_1_2, 1) + Abs(x_3_1)"),
])
def test_notation_means_its_longhand(text, longhand):
    compact, _ = _sympy(text, 3, 2)
    written, _ = _sympy(longhand, 3, 2)
    assert sympy.expand(compact - written) == 0


def test_the_tree_is_as_written_not_simplified():
    tree = parse("sqrt(x_1_1)**2 + ((x_1_1-1)**3-(x_1_1-1))/(x_1_1-1)", robots=(1, 1))
    ops = [node.op for node in tree.root.walk()]
    assert "div" in ops and ops.count("pow") >= 2
    assert any(node.op == "call" and node.value == "sqrt" for node in tree.root.walk())


def test_a_twenty_robot_pairwise_task_is_one_short_line():
    text = "sum(i, norm2(x_i - p_i)) + sum(i<j, exp(-norm2(x_i - x_j)))"
    targets = [[Fraction(i), Fraction(-i)] for i in range(20)]
    tree = parse(text, robots=(20, 2), targets=targets)
    assert len(text) < 80
    pairs = [node for node in tree.root.walk() if node.op == "call" and node.value == "exp"]
    assert len(pairs) == 190


@pytest.mark.parametrize("text, fragment", [
    ("x_i_1", "unknown name 'x_i_1'"),
    ("sum(i, x_i)", "needs a number, got a vector"),
    ("norm2(x_1) + x_1", "adds a number to a vector"),
    ("exp(x_1)", "needs a number, got a vector"),
    ("sum(i, p_i_1)", "no targets were given"),
    ("sum(i, sum(i, x_i_1))", "already bound"),
    ("sum(x, x_1_1)", "expected an index"),
    ("sum(i x_i_1)", "','"),
    ("x_1 * x_2", "multiplies two vectors"),
    ("x_1 + 1", "adds a number to a vector"),
    ("min(x_1_1)", "takes at least 2 arguments"),
    ("exp(x_1_1, 2)", "takes 1 argument, got 2"),
    ("x_4_1", "'x_4_1'"),
    ("x_1_3", "'x_1_3'"),
])
def test_bad_notation_is_one_line_naming_the_place(text, fragment):
    with pytest.raises(InputError) as info:
        parse(text, robots=(3, 2))
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_the_expanded_size_is_bounded_before_expansion():
    """The sums stay templates (the parse never expands); expanding them is refused before it starts."""
    tree = parse("sum(i<j, exp(-norm2(x_i - x_j)) + sum(l, x_l_1*x_i_1*x_j_1))", robots=(200, 2))
    assert tree.structured and len(tree.template.walk()) < 40
    with pytest.raises(InputError, match="would expand to about"):
        tree.root
    assert MAX_TREE_NODES >= 100_000


def test_pairs_of_one_robot_are_the_empty_sum():
    assert parse("x_1_1 + sum(i<j, x_i_1*x_j_1)", robots=(1, 1)).root.op == "add"
    with pytest.raises(InputError):
        parse("sum(i<j, y)", robots=(1, 1))  # the empty body is still checked


def _written_out(text: str, N: int) -> str:
    """The sum of ``text`` written out by hand (one top-level sum over robots or pairs), as a user would."""
    head, _, body = text.partition(", ")
    body = body[:-1]
    if "<" in head:
        terms = [body.replace("_i", f"_{i}").replace("_j", f"_{j}") for i in range(1, N + 1) for j in range(i + 1, N + 1)]
    else:
        terms = [body.replace("_i", f"_{i}") for i in range(1, N + 1)]
    return " + ".join(f"({t})" for t in terms) or "0"


@pytest.mark.parametrize("text", ["sum(i, norm2(x_i - p_i))", "sum(i<j, exp(-norm2(x_i - x_j)))",
                                  "sum(i, sqrt(1 + norm2(x_i - p_i)))", "sum(i<j, (x_i_1 - x_j_2)*x_i_2)"])
@pytest.mark.parametrize("N", [1, 2, 3, 5])
def test_a_sum_means_what_it_says_written_out(text, N):
    """The template's expansion and the same sum written out term by term have the same value, exactly."""
    from fractions import Fraction
    from bcast.kernel.evaluate import at_point
    from flint import fmpq

    targets = [[Fraction(3 * i + 1, 2), Fraction(-i, 3)] for i in range(N)]
    sums = parse(text, robots=(N, 2), targets=targets)
    by_hand = parse(_written_out(text, N), robots=(N, 2), targets=targets)
    assert sums.structured and not by_hand.structured
    point = {f"x_{i}_{d}": fmpq(7 * i - 3 * d, 5) for i in range(1, N + 1) for d in (1, 2)}
    if "exp" in text or "sqrt" in text:
        a, b = at_point(sums.root, point), at_point(by_hand.root, point)
        assert a.overlaps(b) if hasattr(a, "overlaps") else a == b
    else:
        assert at_point(sums.root, point) == at_point(by_hand.root, point)
