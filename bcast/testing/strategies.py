"""Hypothesis strategies for property tests of broadcast control, valid by construction.

Every strategy builds valid inputs directly (gains that meet C4, states away
from singular points, expressions inside the parser's grammar, ...), so tests
never filter their way to validity.  bcast's own suite uses exactly these; use
them in yours (``pip install 'bcast[test]'``)::

    from hypothesis import given
    from bcast.testing import strategies as S

    @given(S.c4_gains())
    def test_my_schedule_family(gains): ...

The ones meant for users' tests:

- :func:`c4_gains`: paired power-law gains that meet C4 (eq. (4)'s a(k), c(k));
- :func:`c4_breaking_gains`: gains that break one named C4 sub-condition
  (:data:`C4_BREAKERS` lists them: a new sub-check needs an entry);
- :func:`perturbations`: a law of beta_ij (``bcast.theory.perturbations``);
- :func:`pd_quadratic_plus_even_powers`, :func:`indefinite_quadratics`,
  :func:`cubic_or_higher_polynomials`: tasks whose truth is known (C3 holds /
  never holds, C1 never holds on R^{nN});
- :func:`state_batches`: batches of states (runs, N, n) for a task;
- :func:`sim_configs`: (task, simulate keywords) over every registered
  controller, feedback and perturbation.

The rest serve bcast's own tests; sections are grouped by topic.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from hypothesis import strategies as st

# ---------------------------------------------------------------- parser / expressions

import sympy  # noqa: E402

#: Functions the smooth expressions use; each wrapper keeps its argument in the domain.
_SMOOTH_CALLS = (
    ("sin({})", sympy.sin),
    ("cos({})", sympy.cos),
    ("atan({})", sympy.atan),
    ("tanh({})", sympy.tanh),
    ("exp(sin({}))", lambda e: sympy.exp(sympy.sin(e))),
    ("sqrt(1 + ({})**2)", lambda e: sympy.sqrt(1 + e**2)),
    ("log(2 + ({})**2)", lambda e: sympy.log(2 + e**2)),
)
#: The non-smooth or pole-prone functions, wrapped so no value is undefined.
_OTHER_CALLS = (
    ("Abs({})", sympy.Abs),
    ("floor({})", sympy.floor),
    ("tan(atan({})/2)", lambda e: sympy.tan(sympy.atan(e) / 2)),
)
# Precedence levels of the printed text (Python's): sum, product, unary, power, atom.
_SUM, _PRODUCT, _UNARY, _POWER, _ATOM = range(1, 6)


def _wrap(item, level):
    text, expr, own = item
    return (text if own >= level else f"({text})"), expr


def _number_literals():
    """(text, exact value) of integer, decimal and exponent-notation literals."""
    integers = st.integers(0, 99).map(lambda k: (str(k), sympy.Integer(k)))
    decimals = st.tuples(st.integers(0, 99), st.integers(0, 99)).map(
        lambda t: (f"{t[0]}.{t[1]:02d}", sympy.Rational(100 * t[0] + t[1], 100))
    )
    scientific = st.tuples(st.integers(1, 9), st.integers(-3, 3)).map(
        lambda t: (f"{t[0]}e{t[1]}", sympy.Rational(t[0]) * sympy.Rational(10) ** t[1])
    )
    return st.one_of(integers, decimals, scientific)


def grammar_expressions(names, *, smooth=False, max_depth=3):
    """(text, expected sympy expression) pairs inside the parser's grammar, by construction.

    Text is printed with minimal parentheses under Python precedence (so it exercises
    ``-x**2``, right-associative ``**``, ``a-b-c``, ``a/b/c``), the expected value is
    built by sympy's own operators (``a//b`` as ``sympy.floor(a/b)``, unless ``smooth``).  Divisors and negative-power bases are ``2 + (e)**2``
    and function arguments are wrapped into their domains, so no value folds to an
    undefined constant.  ``smooth=True`` keeps to smooth functions and exponents <= 3, for
    finite-difference tests on [-2, 2]; depth <= 3 keeps exact numbers far below the
    parser's limits.  Symbols are ``sympy.Symbol(name, real=True)``.
    """
    symbols = [sympy.Symbol(name, real=True) for name in names]
    variables = st.sampled_from([(s.name, s) for s in symbols]) if symbols else st.nothing()
    literals = [_number_literals()]
    if not smooth:
        literals.append(st.sampled_from([("pi", sympy.pi), ("E", sympy.E)]))
    # Variables first and at 3:1, so the expressions (and their shrinks) keep variables.
    leaf = st.integers(0, 3).flatmap(lambda k: st.one_of(*literals) if k == 3 else variables)
    if not symbols:
        leaf = st.one_of(*literals)
    leaf = leaf.map(lambda t: (t[0], t[1], _ATOM))
    calls = _SMOOTH_CALLS if smooth else _SMOOTH_CALLS + _OTHER_CALLS

    def extend(child):
        def binary(op, a, b):
            if op == "+":
                (ta, ea), (tb, eb) = _wrap(a, _SUM), _wrap(b, _SUM)
                return f"{ta} + {tb}", ea + eb, _SUM
            if op == "-":
                (ta, ea), (tb, eb) = _wrap(a, _SUM), _wrap(b, _PRODUCT)
                return f"{ta} - {tb}", ea - eb, _SUM
            if op == "*":
                (ta, ea), (tb, eb) = _wrap(a, _PRODUCT), _wrap(b, _UNARY)
                return f"{ta}*{tb}", ea * eb, _PRODUCT
            (ta, ea), (tb, eb) = _wrap(a, _PRODUCT), _wrap(b, _ATOM)
            if op == "//":  # floor division, at the level of * and / (not smooth)
                return f"{ta}//(2 + {tb}**2)", sympy.floor(ea / (2 + eb**2)), _PRODUCT
            return f"{ta}/(2 + {tb}**2)", ea / (2 + eb**2), _PRODUCT

        def negate(a):
            ta, ea = _wrap(a, _UNARY)
            return f"-{ta}", -ea, _UNARY

        def power(a, k):
            if k < 0:  # a safe base for a negative exponent
                ta, ea = _wrap(a, _ATOM)
                return f"(2 + {ta}**2)**{k}", (2 + ea**2) ** k, _POWER
            ta, ea = _wrap(a, _ATOM)
            return f"{ta}**{k}", ea**k, _POWER

        def call(spec, a):
            template, function = spec
            return template.format(a[0]), function(a[1]), _ATOM

        exponents = st.sampled_from([2, 3, -1] if smooth else [0, 1, 2, 3, -1, -2])
        return st.one_of(
            st.builds(binary, st.sampled_from(["+", "-", "*", "/"] + ([] if smooth else ["//"])), child, child),
            st.builds(negate, child),
            st.builds(power, child, exponents),
            st.builds(call, st.sampled_from(calls), child),
        )

    def at_depth(depth):
        if depth == 0:
            return leaf
        compound = extend(at_depth(depth - 1))
        return st.one_of(compound, compound, leaf)  # mostly compound; listed first, so shrinking keeps it

    top = extend(at_depth(max_depth - 1)) if max_depth > 0 else leaf  # at least one operation
    return top.map(lambda t: (t[0], t[1]))


#: Characters outside the grammar's alphabet: inserting one anywhere gives invalid text.
FORBIDDEN_CHARACTERS = "[]{}\"'^@=;:`!&|~$#?\\<>%"
#: Inputs that must be refused, each for a different reason.
HOSTILE_INPUTS = (
    "",
    "   ",
    "__import__('os').system('echo hacked')",
    '__import__("os")',
    "x_1_1.real",
    "x_1_1.__class__",
    "lambda: 1",
    "lambda",
    "[1]",
    '"s"',
    "2**99999",
    "2**64**64",
    "((9**64)**64)**64",
    "9" * 5000,
    "9" * 100,
    "1e99999",
    "(" * 500 + "1" + ")" * 500,
    "-" * 200 + "1",
    "(1",
    "1)",
    "1 +",
    "1,2",
    "sqrt(1, 2)",
    "f(1)",
    "os",
    "eval(1)",
    "exec",
    "sqrt",
    "x_1_1 x_1_1",
    "1.2.3",
    "1/0",
    "log(0)",
    "x_9_1",
    "x^2",
    "x_1_1 if 1 else 0",
    "{}",
    "()",
)


def hostile_text(names):
    """Valid expression text with a forbidden character or an unknown name token inserted."""
    fragments = st.one_of(
        st.sampled_from(FORBIDDEN_CHARACTERS),
        st.sampled_from([" os ", " lambda ", " __import__ ", " eval ", " globals ", " self "]),
    )

    def insert(text, fragment, where):
        k = where % (len(text) + 1)
        return text[:k] + fragment + text[k:]

    return st.builds(insert, grammar_expressions(names).map(lambda t: t[0]), fragments, st.integers(0, 10**6))


# ---------------------------------------------------------------- hostile expressions (budgets, issue 10)


def _hostile_pieces(names):
    """Texts inside the grammar that stress the limits: towers, nested exp/floor, huge and hidden numbers."""
    x = st.sampled_from(list(names))
    small = st.integers(2, 64)
    decade = st.integers(1, 330)
    constant = st.sampled_from(["1", "2", "0.5", "pi", "E", "sqrt(2)"])
    tower = st.builds(lambda v, es: "(" * len(es) + v + "".join(f"**{e})" for e in es),
                      x, st.lists(small, min_size=1, max_size=5))
    nested = st.builds(lambda inner, depth, v: ("floor(exp(" * depth) + inner + "))" * depth + f" + {v}",
                       st.sampled_from(["1e10", "1e300", "10", "3", "pi*1e100", "-1e300"]), st.integers(1, 3), x)
    symbolic_nested = st.builds(lambda v, f: f.format(v), x, st.sampled_from(
        ["floor(exp(floor(exp({0}))))", "exp(exp(exp({0})))", "floor({0})**64", "Abs(floor({0}*1e100))"]))
    huge = st.builds(lambda d, v, p: f"1e{d}*{v}**{p}", decade, x, small) | st.builds(
        lambda v, d, p: f"({v}*1e{d})**{p}", x, decade, small)
    hidden_zero = st.builds(lambda v, c, form: form.format(v=v, c=c), x, constant, st.sampled_from([
        "{v}/(sin({c})**2 + cos({c})**2 - 1)",
        "sin({c})**2*{v} + cos({c})**2*{v} - {v}",
        "{v}**2 + sqrt(atan(1e150) - pi/2)",
        "{v}**2*(sqrt(2)*sqrt(3) - sqrt(6)) + {v}",
        "{v}/(sqrt(2) + sqrt(3) - sqrt(5 + 2*sqrt(6)))",
        "{v}**2 + log(tanh(5000))",
        "{v}**2 + floor(1 - exp(-1e100))",
    ]))
    product = st.builds(lambda v, count: "*".join(f"({v}-{i})" for i in range(1, count + 1)), x, st.integers(8, 14))
    wide = st.builds(lambda p: "(" + " + ".join(names) + f")**{p}", small)
    return st.one_of(tower, nested, symbolic_nested, huge, hidden_zero, product, wide)


def hostile_expressions(names):
    """Expression text built from :func:`_hostile_pieces`, alone or joined by + and *: valid grammar, hostile sizes."""
    piece = _hostile_pieces(names)
    return st.one_of(piece, st.builds(lambda a, op, b: f"({a}) {op} ({b})", piece, st.sampled_from("+*"), piece))


def separated_points(N, n, count, *, avoid=None, cell=10.0, jitter=3.0):
    """Arrays (count * N, n), to split into ``count`` groups of N, of well separated points.

    Each point lies in its own cell of a grid of side ``cell`` over [0, 100]^n, jittered
    by at most ``jitter`` per coordinate, so any two are at least ``cell - 2*jitter``
    apart (away from the singular points of eq. (6)).  Cells whose points could come
    within ``cell - 2*jitter`` of a point of ``avoid`` (an (m, n) array, e.g. fixed
    targets) are never used.  Needs enough free cells: ``(100 / cell) ** n`` in all.
    """
    per_axis = int(100 / cell)
    total = count * N
    centres = (np.indices((per_axis,) * n).reshape(n, -1).T + 0.5) * cell
    allowed = np.arange(len(centres))
    if avoid is not None and len(avoid):
        gap = np.linalg.norm(centres[:, None, :] - np.asarray(avoid, float)[None], axis=-1).min(axis=1)
        allowed = allowed[gap > jitter * np.sqrt(n) + (cell - 2 * jitter)]
    if len(allowed) < total:
        raise ValueError(f"only {len(allowed)} free cells for {total} points")
    cells = st.lists(st.sampled_from(allowed.tolist()), min_size=total, max_size=total, unique=True)
    offsets = st.lists(
        st.floats(-jitter, jitter, allow_nan=False), min_size=total * n, max_size=total * n
    )

    def place(indices, shifts):
        return centres[indices] + np.array(shifts).reshape(total, n)

    return st.builds(place, cells, offsets)


# ---------------------------------------------------------------- gains / perturbations
from fractions import Fraction  # noqa: E402


def decimal_fractions(low: Fraction, high: Fraction, step: Fraction = Fraction(1, 20)):
    """Exact multiples of ``step`` in [low, high]: hits boundaries like 0, 1/2, 1 exactly."""
    return st.integers(int(low / step), int(high / step)).map(lambda n: n * step)


#: Exponents of a power law on a 0.05 grid, negative through well above 1 (boundaries 0, 1 included).
gain_exponents = decimal_fractions(Fraction(-1), Fraction(3))
#: Shifts v >= 0 of the base k//2 + 1 + v (hundredths, up to 500).
gain_shifts = decimal_fractions(Fraction(0), Fraction(500), Fraction(1, 100))
#: Gain scales, positive (hundredths in (0, 20]).
positive_scales = decimal_fractions(Fraction(1, 100), Fraction(20), Fraction(1, 100))
#: Gain scales of any sign, zero included (the class accepts them; C4 must reject them).
any_scales = decimal_fractions(Fraction(-5), Fraction(5), Fraction(1, 4))


@st.composite
def power_law_params(draw, scales=any_scales):
    """(scale, shift, exponent) as exact Fractions, valid for PairedPowerLaw (shift > -1)."""
    return draw(scales), draw(gain_shifts), draw(gain_exponents)


@st.composite
def paper_gain_dicts(draw):
    """Valid parse_gains input as a dict of Fractions: a0, c0 > 0; av, ap, cp >= 0."""
    nonnegative_exponents = decimal_fractions(Fraction(0), Fraction(3))
    return {
        "a0": draw(positive_scales),
        "av": draw(gain_shifts),
        "ap": draw(nonnegative_exponents),
        "c0": draw(positive_scales),
        "cp": draw(nonnegative_exponents),
    }


def fraction_text(value: Fraction) -> str:
    """A terminating Fraction as the decimal a user would type (exact)."""
    from decimal import Decimal

    return format(Decimal(value.numerator) / Decimal(value.denominator), "f")


@st.composite
def perturbation_specs(draw):
    """(name, params) accepted by make_perturbation; segmented-uniform gets 0 < a < b."""
    from bcast.theory.perturbations import PERTURBATION_NAMES

    name = draw(st.sampled_from(PERTURBATION_NAMES))
    if name != "segmented-uniform" or draw(st.booleans()):
        return name, {}
    a = draw(st.floats(0.01, 10.0))
    b = a + draw(st.floats(0.01, 10.0))
    return name, {"a": a, "b": b}


#: Shapes of one step's block (N, n), small or spanning several 64-bit words (N n > 64).
block_shapes = st.one_of(st.tuples(st.integers(0, 6), st.integers(0, 4)),
                         st.tuples(st.integers(30, 70), st.integers(1, 3)))
#: Shapes of a draw: one block (N, n), or a lead axis of blocks (R, N, n).
step_shapes = st.one_of(block_shapes, st.tuples(st.integers(0, 3), block_shapes).map(lambda t: (t[0], *t[1])))

# ---------------------------------------------------------------- conditions C1-C3


@st.composite
def diagonal_quadratics(draw, max_vars=4):
    """(text, N, n, weights, centres) of J = sum_k w_k (x_k - c_k)^2 with integer w_k >= 1.

    Positive definite by construction: the Hessian is diag(2 w_k), the unique critical
    point is x = c, so C1 holds with omega_0 = 2 max w_k and C3 holds with eigenvalues 2 w_k.
    """
    N = draw(st.integers(1, 2))
    n = draw(st.integers(1, max_vars // N))
    weights = draw(st.lists(st.integers(1, 9), min_size=N * n, max_size=N * n))
    centres = draw(st.lists(st.integers(-20, 20), min_size=N * n, max_size=N * n))
    names = [f"x_{i}_{d}" for i in range(1, N + 1) for d in range(1, n + 1)]
    text = " + ".join(f"{w}*({x} - ({c}))**2" for w, x, c in zip(weights, names, centres))
    return text, N, n, weights, centres


class KnownTask(NamedTuple):
    """A generated J whose truth is known by construction (:func:`pd_quadratic_plus_even_powers`, ...).

    ``expr`` is the sympy J over ``symbols`` (robot-major x_<i>_<d>); ``text`` prints it for
    the parser; ``centre`` is the known minimiser (or None); ``N``, ``n`` the task's shape.
    """

    text: str
    expr: object
    symbols: tuple
    N: int
    n: int
    centre: tuple | None


def _known_symbols(N, n):
    return tuple(sympy.Symbol(f"x_{i}_{d}", real=True) for i in range(1, N + 1) for d in range(1, n + 1))


@st.composite
def _shape(draw, max_vars=3):
    N = draw(st.integers(1, 2))
    n = draw(st.integers(1, max(1, max_vars // N)))
    return N, n


@st.composite
def _integer_pd_matrix(draw, m):
    """A = L L^T + D with small integer L (unit lower triangular) and D >= 1: positive definite, exact."""
    L = sympy.eye(m)
    for r in range(m):
        for c in range(r):
            L[r, c] = draw(st.integers(-2, 2))
    D = sympy.diag(*draw(st.lists(st.integers(1, 4), min_size=m, max_size=m)))
    return L * D * L.T


@st.composite
def pd_quadratic_plus_even_powers(draw, max_vars=3, expanded=None):
    """J = (x - c)^T A (x - c) + sum_k w_k (a_k . (x - c))^(2 e_k), A positive definite (small integers),
    w_k >= 1, e_k in {1, 2}: J - J(c) > 0 for x != c, so c is the unique critical point and a strict
    global minimiser; C3 holds there and must never fail.  ``expanded`` prints J expanded (a plain
    polynomial for the exact polynomial path) instead of as a sum of powers; None: drawn."""
    N, n = draw(_shape(max_vars))
    m = N * n
    symbols = _known_symbols(N, n)
    A = draw(_integer_pd_matrix(m))
    centre = tuple(sympy.Rational(draw(st.integers(-6, 6)), draw(st.sampled_from([1, 2]))) for _ in range(m))
    e = sympy.Matrix([s - c for s, c in zip(symbols, centre)])
    expr = (e.T * A * e)[0, 0]
    for _ in range(draw(st.integers(0, 2))):
        a = draw(st.lists(st.integers(-2, 2), min_size=m, max_size=m))
        a[draw(st.integers(0, m - 1))] = draw(st.sampled_from([-1, 1, 2]))  # a nonzero form by construction
        form = sum(ai * ei for ai, ei in zip(a, e))
        expr += draw(st.integers(1, 3)) * form ** (2 * draw(st.integers(1, 2)))
    if draw(st.booleans()) if expanded is None else expanded:
        expr = sympy.expand(expr)
    return KnownTask(sympy.sstr(expr), expr, symbols, N, n, centre)


@st.composite
def indefinite_quadratics(draw, max_vars=3):
    """J = (x - c)^T S (x - c) + b with S = U diag(d) U^T, U unimodular, d with a negative entry:
    c is a saddle or a maximum (or S is singular: a continuum), J has no minimiser, so C3 must never hold."""
    N, n = draw(_shape(max_vars))
    m = N * n
    symbols = _known_symbols(N, n)
    U = sympy.eye(m)
    for r in range(m):
        for c in range(r):
            U[r, c] = draw(st.integers(-2, 2))
    d = draw(st.lists(st.integers(-3, 3), min_size=m, max_size=m))
    d[draw(st.integers(0, m - 1))] = -draw(st.integers(1, 3))
    S = U * sympy.diag(*d) * U.T
    centre = tuple(sympy.Integer(draw(st.integers(-5, 5))) for _ in range(m))
    e = sympy.Matrix([s - c for s, c in zip(symbols, centre)])
    expr = sympy.expand((e.T * S * e)[0, 0] + draw(st.integers(-5, 5)))
    return KnownTask(sympy.sstr(expr), expr, symbols, N, n, None)


@st.composite
def cubic_or_higher_polynomials(draw, max_vars=3):
    """A polynomial of total degree 3..5 with small integer coefficients: its Hessian has a nonconstant
    polynomial entry, unbounded on R^{nN}, so C1 on R^{nN} must never hold."""
    N, n = draw(_shape(max_vars))
    symbols = _known_symbols(N, n)
    degree = draw(st.integers(3, 5))
    lead = sympy.Mul(*[symbols[draw(st.integers(0, len(symbols) - 1))] for _ in range(degree)])
    expr = draw(st.integers(1, 3)) * (-1) ** draw(st.integers(0, 1)) * lead
    for _ in range(draw(st.integers(0, 3))):
        k = draw(st.integers(0, 2))
        monomial = sympy.Mul(*[symbols[draw(st.integers(0, len(symbols) - 1))] for _ in range(k)])
        expr += draw(st.integers(-3, 3)) * monomial
    expr = sympy.expand(expr)
    return KnownTask(sympy.sstr(expr), expr, symbols, N, n, None)


@st.composite
def integer_symmetric_matrices(draw, max_size=4):
    """Small symmetric integer matrices (lists of rows), often singular or indefinite."""
    m = draw(st.integers(1, max_size))
    entries = {}
    for r in range(m):
        for c in range(r, m):
            entries[r, c] = entries[c, r] = draw(st.integers(-3, 3))
    return [[entries[r, c] for c in range(m)] for r in range(m)]


@st.composite
def separable_root_polynomials(draw, max_vars=2):
    """(J, symbols, roots): J = sum_i p_i(x_i) with p_i' = prod_k (x_i - r_ik) (distinct rational roots):
    its real critical set is exactly the product of the root sets."""
    m = draw(st.integers(1, max_vars))
    symbols = _known_symbols(1, m)
    t = sympy.Dummy("t")
    expr, roots = sympy.Integer(0), []
    for s in symbols:
        rs = sorted(set(draw(st.lists(st.integers(-4, 4).map(lambda v: sympy.Rational(v, 2)), min_size=1,
                                      max_size=3))))
        roots.append(rs)
        derivative = sympy.Mul(*[(t - r) for r in rs])
        expr += sympy.integrate(derivative, t).xreplace({t: s})
    return expr, symbols, roots


# ---------------------------------------------------------------- task families

#: Valid values of every task-family parameter (bcast.theory.tasks.base.Parameter), by name.
#: A family with a parameter missing here makes task_parameters fail: add its values.
TASK_PARAMETER_VALUES = {
    "lam": st.sampled_from([1.0, 1e6, 1e30]),
}
#: Values every family must refuse for the parameter (with a one-line InputError).
BAD_TASK_PARAMETER_VALUES = {
    "lam": (-1.0, 0.0, float("nan"), float("inf"), "big"),
}


@st.composite
def task_parameters(draw, family):
    """``{name: value}`` for each of ``family.parameters``, valid by construction."""
    missing = [p.name for p in family.parameters if p.name not in TASK_PARAMETER_VALUES]
    if missing:
        raise KeyError(f"tests/strategies.py has no values for task parameter(s) {missing}")
    return {p.name: draw(TASK_PARAMETER_VALUES[p.name]) for p in family.parameters}


@st.composite
def family_tasks(draw, family, *, max_N=3, max_n=2, runs=2):
    """A task of the built-in ``family`` (N <= max_N, n <= max_n) with its own drawn targets,
    and a batch of states x (runs, N, n); targets and states are >= 4 apart (separated_points),
    away from the singular points of eq. (6)."""
    from bcast.theory.tasks import make_task

    n = draw(st.integers(1, max_n))
    N = draw(st.integers(1, min(max_N, 10**n // (runs + 1))))  # separated_points has 10^n cells
    points = draw(separated_points(N, n, runs + 1))
    targets, x = points[:N], points[N:].reshape(runs, N, n)
    task = make_task(family.name, N=N, n=n, targets=targets if family.has_targets else None,
                     **draw(task_parameters(family)))
    return task, x


# ---------------------------------------------------------------- simulation


#: Structured J (issue 26): templates over robots and pairs, a literal robot, a sign; their code is
#: correctly rounded (+, -, *, /, sqrt), so the numpy and numba backends agree bit for bit on them.
STRUCTURED_TEXTS = (
    "sum(i, norm2(x_i - p_i)) + sum(i<j, 1/(1 + norm2(x_i - x_j)))",
    "sum(i, sqrt(1 + norm2(x_i - p_i))) - x_1_1",
    "sum(i<j, norm2(x_i - x_j - (p_i - p_j))) + norm2(x_1 - p_1)",
)


@st.composite
def structured_tasks(draw, texts=STRUCTURED_TEXTS, max_N=4, max_n=2):
    """A small structured expression task (:data:`STRUCTURED_TEXTS`): integer targets and x0."""
    from bcast.theory.tasks import task_from_expression

    text = draw(st.sampled_from(texts))
    N, n = draw(st.integers(1, max_N)), draw(st.integers(1, max_n))
    targets = draw(st.lists(st.integers(-20, 20), min_size=N * n, max_size=N * n))
    x0 = draw(st.lists(st.integers(-30, 30), min_size=N * n, max_size=N * n))
    return task_from_expression(text, N=N, n=n, targets=np.array(targets, dtype=float).reshape(N, n),
                                x0=np.array(x0, dtype=float).reshape(N, n))


#: Summands of :func:`written_sums`: templates over robots and pairs (bodies with + and -, a fixed robot, targets
#: that translate and do not) and plain terms.
WRITTEN_SUMMANDS = (
    "sum(i, norm2(x_i - p_i))",
    "sum(i<j, exp(-norm2(x_i - x_j)))",
    "sum(i, sqrt(1 + norm2(x_i - p_i)) - x_i_1)",
    "sum(i<j, (x_i_1 - x_j_2)*x_i_2 + norm2(x_i - x_j - (p_i - p_j)))",
    "sum(i, norm2(x_i - x_1))",
    "sum(i, exp(-norm2(x_i - x_2)) + p_i_1*x_i_2**2)",
    "x_1_1**2",
    "norm2(x_2 - p_2)",
)
#: Constant factors written around a summand (the kernel reads them off the written sum).
WRITTEN_WEIGHTS = ("{}", "2*{}", "0.5*{}", "{}/4", "-{}", "(3/2)*{}", "-2*({})", "{}*(1/3)")


def _names_a_fixed_robot(summand: str) -> bool:
    import re

    return summand.startswith("sum") and re.search(r"x_[0-9]", summand) is not None


@st.composite
def written_sums(draw, max_summands: int = 4, fixed_robots: bool = True):
    """``(text, N, n)``: J written as a sum of templates over robots and pairs and plain terms
    (:data:`WRITTEN_SUMMANDS`), each under a constant factor (:data:`WRITTEN_WEIGHTS`), joined by + and -.

    Valid by construction: at least one template, N >= 2 (robot 2 is named), n = 2; the task's targets
    are the caller's.  ``fixed_robots=False``: no template whose body names a fixed robot (``x_1``).
    """
    summands = [t for t in WRITTEN_SUMMANDS if fixed_robots or not _names_a_fixed_robot(t)]
    templates = [t for t in summands if t.startswith("sum")]
    first = draw(st.sampled_from(templates))
    rest = draw(st.lists(st.sampled_from(summands), max_size=max_summands - 1))
    text = ""
    for k, summand in enumerate([first] + rest):
        weighted = draw(st.sampled_from(WRITTEN_WEIGHTS)).format(summand)
        text = weighted if k == 0 else f"{text} {draw(st.sampled_from('+-'))} {weighted}"
    return text, draw(st.integers(2, 4)), 2


@st.composite
def sim_tasks(draw):
    """A small task: consensus, role-assignment with a small lam (default layout,
    robots and targets apart), a user diagonal quadratic with its own x0, or a
    structured user task (:func:`structured_tasks`)."""
    from bcast.theory.tasks import make_task, task_from_expression

    kind = draw(st.sampled_from(("consensus", "role-assignment", "expression", "structured")))
    if kind == "structured":
        return draw(structured_tasks())
    n = draw(st.integers(1, 3))
    if kind == "consensus":
        return make_task("consensus", N=draw(st.integers(1, 4)), n=n)
    if kind == "role-assignment":
        lam = draw(st.sampled_from((1e-3, 1.0, 1e3)))
        return make_task("role-assignment", N=draw(st.integers(2, 4)), n=n, lam=lam)
    N = draw(st.integers(1, 3))
    weights = draw(st.lists(st.integers(1, 9), min_size=N * n, max_size=N * n))
    centres = draw(st.lists(st.integers(-20, 20), min_size=N * n, max_size=N * n))
    names = [f"x_{i}_{d}" for i in range(1, N + 1) for d in range(1, n + 1)]
    text = " + ".join(f"{w}*({x} - ({c}))**2" for w, x, c in zip(weights, names, centres))
    x0 = draw(st.lists(st.integers(-30, 30), min_size=N * n, max_size=N * n))
    return task_from_expression(text, N=N, n=n, x0=np.array(x0, dtype=float).reshape(N, n))


@st.composite
def sim_gains(draw):
    """Paired power-law gains meeting C4: 1/2 < ap <= 1 (sum a = inf) and
    ap - cp > 1/2 (sum a^2/c^2 < inf), a0, c0 > 0, av >= 0."""
    from bcast.theory.gains import paper_gains

    ap = draw(st.sampled_from((0.6, 0.7, 0.8, 0.9, 0.95, 1.0)))
    cp = draw(st.sampled_from([c for c in (0.0, 0.02, 0.05, 0.1, 0.16, 0.25, 0.4) if ap - c > 0.5 + 1e-9]))
    a0 = draw(st.sampled_from((0.1, 0.5, 1.0, 2.2, 3.0)))
    av = draw(st.sampled_from((0, 1, 10, 150, 450)))
    c0 = draw(st.sampled_from((0.1, 0.26, 1.0, 3.0)))
    return paper_gains(a0, av, ap, c0, cp)


#: Valid values of every registered controller / feedback keyword (a new keyword needs an entry here).
KEYWORD_VALUES = {
    "e": st.sampled_from((0.05, 0.5, 1.0, 3.0)),
    "limit": st.sampled_from(("elementwise", "euclidean")),
    "c_bar": st.sampled_from((None, 0.1, 0.5, 2.0)),
    "q": st.sampled_from((1e-3, 0.1, 1.0)),
    "sigma": st.sampled_from((0.0, 0.01, 1.0)),
}


def keyword_values(keywords, fixed):
    """A strategy for {name: value} of the given Keyword specs; ``fixed`` pins some of them."""
    missing = [kw.name for kw in keywords if kw.name not in KEYWORD_VALUES and kw.name not in fixed]
    if missing:
        raise KeyError(f"tests/strategies.py KEYWORD_VALUES has no strategy for {missing}")
    return st.fixed_dictionaries({kw.name: st.just(fixed[kw.name]) if kw.name in fixed else KEYWORD_VALUES[kw.name]
                                  for kw in keywords})


@st.composite
def sim_configs(draw, *, max_iters=40, max_runs=3, controller=None, feedback=None, perturbation=None, **fixed):
    """(task, simulate keywords): every registered controller and feedback with their keywords,
    every perturbation, valid by construction (e, c_bar, q, sigma > 0).  ``controller``,
    ``feedback``, ``perturbation`` and keyword values (e.g. ``limit="euclidean"``) given here are fixed."""
    from bcast.sim.controllers import CONTROLLERS
    from bcast.sim.feedback import FEEDBACKS
    from bcast.theory.perturbations import PERTURBATION_NAMES

    task = draw(sim_tasks())
    if controller is None:
        controller = draw(st.sampled_from(CONTROLLERS.names))
    kwargs = {
        "controller": controller,
        "gains": draw(sim_gains()),
        "perturbation": perturbation or draw(st.sampled_from(PERTURBATION_NAMES)),
        "runs": draw(st.integers(1, max_runs)),
        "iters": draw(st.integers(0, max_iters)),
        "seed": draw(st.integers(0, 2**32 - 1)),
        "threshold": draw(st.sampled_from((None, 1.0, 100.0))),
    }
    kwargs.update(draw(keyword_values(CONTROLLERS[controller].keywords, fixed)))
    if feedback is None:
        feedback = draw(st.sampled_from(("identity", *FEEDBACKS.names)))  # the paper's f twice as often
    kwargs["feedback"] = feedback
    kwargs.update(draw(keyword_values(FEEDBACKS[feedback].keywords, fixed)))
    return task, {key: value for key, value in kwargs.items() if value is not None}


# ---------------------------------------------------------------- proof checks


@st.composite
def c4_gains(draw):
    """Paired power-law gains meeting C4 by construction (closed-form rules of bcast.theory.conditions.c4):
    0 < cp <= ap - 11/20, 3/5 <= ap <= 1 (so 2 (ap - cp) > 1, sum a = oo, sum c = oo, sum (a/c)^2 < oo, a, c -> 0)."""
    from bcast.theory.gains import paper_gains

    ap = draw(decimal_fractions(Fraction(3, 5), Fraction(1)))
    cp = draw(decimal_fractions(Fraction(1, 20), ap - Fraction(11, 20)))
    a0 = draw(decimal_fractions(Fraction(1, 10), Fraction(5), Fraction(1, 10)))
    av = draw(decimal_fractions(Fraction(0), Fraction(500), Fraction(1)))
    c0 = draw(decimal_fractions(Fraction(1, 100), Fraction(3), Fraction(1, 100)))
    return paper_gains(a0, av, ap, c0, cp)


def _power_law_gains(a0, av, ap, c0, cp):
    from bcast.theory.gains import paper_gains

    return paper_gains(a0, av, ap, c0, cp)


#: For each C4 sub-check (``check_c4(gains).checks``), a strategy of gains that break it: (a0, av, ap, c0, cp)
#: of Table 1's power-law form, or schedules of their own where that form cannot break it.
C4_BREAKERS = {
    # a(2j) != a(2j+1): a schedule in k itself, not in k//2
    "a_paired": st.sampled_from(("1/(k+2)", "1/(k+2)**0.9", "2/(k+3)")).map(
        lambda text: _expression_gains(text, "0.1/(k//2+1)**0.2")),
    "c_paired": st.sampled_from(("1/(k+2)**0.2", "0.1/(k+1)**0.3")).map(
        lambda text: _expression_gains("1/(k//2+2)**0.9", text)),
    "a_positive": st.tuples(decimal_fractions(Fraction(-5), Fraction(-1, 10), Fraction(1, 10))).map(
        lambda t: _power_law_gains(t[0], 10, Fraction(9, 10), Fraction(1, 10), Fraction(1, 5))),
    "c_positive": st.tuples(decimal_fractions(Fraction(-5), Fraction(-1, 10), Fraction(1, 10))).map(
        lambda t: _power_law_gains(1, 10, Fraction(9, 10), t[0], Fraction(1, 5))),
    "a_to_zero": decimal_fractions(Fraction(-1), Fraction(0)).map(
        lambda ap: _power_law_gains(1, 10, ap, Fraction(1, 10), Fraction(1, 5))),
    "c_to_zero": decimal_fractions(Fraction(-1), Fraction(0)).map(
        lambda cp: _power_law_gains(1, 10, Fraction(9, 10), Fraction(1, 10), cp)),
    "sum_a_diverges": decimal_fractions(Fraction(21, 20), Fraction(3)).map(
        lambda ap: _power_law_gains(1, 10, ap, Fraction(1, 10), Fraction(1, 5))),
    "sum_c_diverges": decimal_fractions(Fraction(21, 20), Fraction(3)).map(
        lambda cp: _power_law_gains(1, 10, cp + Fraction(3, 5), Fraction(1, 10), cp)),
    "sum_a_over_c_sq_converges": st.tuples(decimal_fractions(Fraction(1, 20), Fraction(1)),
                                           decimal_fractions(Fraction(0), Fraction(1, 2))).map(
        lambda t: _power_law_gains(1, 10, t[0], Fraction(1, 10), max(Fraction(1, 20), t[0] - t[1]))),
}


def _expression_gains(a_text, c_text):
    from bcast.theory.gains import ExpressionSchedule, Gains

    return Gains(ExpressionSchedule(a_text), ExpressionSchedule(c_text))


def c4_breaking_gains(sub_check: str | None = None):
    """Gains that break the C4 sub-check ``sub_check`` (any of :data:`C4_BREAKERS` when None)."""
    if sub_check is None:
        return st.sampled_from(sorted(C4_BREAKERS)).flatmap(lambda name: C4_BREAKERS[name])
    return C4_BREAKERS[sub_check]


def perturbations():
    """A law of beta_ij: ``make_perturbation(name, **params)`` for every registered name."""
    from bcast.theory.perturbations import make_perturbation

    return perturbation_specs().map(lambda spec: make_perturbation(spec[0], **spec[1]))


@st.composite
def state_batches(draw, task, *, max_runs=4, spread=10.0):
    """States (runs, N, n) around ``task.x0``, within ``spread`` of it in every coordinate."""
    runs = draw(st.integers(1, max_runs))
    offsets = draw(hnp_arrays((runs, task.N, task.n), -spread, spread))
    return np.asarray(task.x0, dtype=float) + offsets


def hnp_arrays(shape, low, high):
    from hypothesis.extra import numpy as hnp

    return hnp.arrays(np.float64, shape, elements=st.floats(low, high, allow_nan=False, allow_infinity=False))


@st.composite
def proof_tasks(draw, names=("consensus", "role-assignment")):
    """A built-in task with small N, n (default layout: robots and targets apart by construction)."""
    from bcast.theory.tasks import make_task

    name = draw(st.sampled_from(names))
    N = draw(st.integers(1, 4))
    n = draw(st.integers(1, 3))
    return make_task(name, N=N, n=n)


@st.composite
def proof_step_samples(draw, task, gains, e, perturbation_name=None, max_rows=8):
    """A StepSample of the modified controller: states within +-2 of the task's x0 (away from the
    role-assignment singular points: robots and targets are >= 10 apart in the default layouts),
    beta from the named perturbation (default eq. (9)'s Bernoulli; drawn from a hypothesis-chosen
    seed), even k up to 10^6."""
    from bcast.proofs_checks.trace import step_sample
    from bcast.theory.perturbations import as_perturbation

    rows = draw(st.integers(1, max_rows))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    offsets = rng.uniform(-2.0, 2.0, (rows, task.N, task.n))
    x = np.asarray(task.x0, dtype=float)[None] + offsets
    beta = as_perturbation(perturbation_name).sample(rng, (rows, task.N, task.n))
    k = 2 * np.asarray(draw(st.lists(st.integers(0, 500_000), min_size=rows, max_size=rows)), dtype=np.int64)
    return step_sample(task, gains, e, x, beta, k)


#: Saturation levels e > 0 (the paper uses 0.5 and 1).
saturation_levels = st.floats(1e-3, 50.0, allow_nan=False, allow_infinity=False)

# ---------------------------------------------------------------- repro


@st.composite
def convergence_times(draw, min_size=0, max_size=40):
    """Convergence-time arrays as the engine reports them: ints >= 0, or -1 for a
    run that never reached the threshold (censored)."""
    values = draw(st.lists(st.one_of(st.integers(0, 5000), st.just(-1)), min_size=min_size, max_size=max_size))
    return np.asarray(values, dtype=int)


@st.composite
def cost_curves(draw, steps=4000):
    """Positive cost curves J(x(k)), k = 0..steps: a geometric fall to a level at a random knee,
    then flat, times log-normal noise (a settling SPSA curve, noisy as the engine's are)."""
    seed = draw(st.integers(0, 2**32 - 1))
    knee = draw(st.integers(1, 2 * steps))
    level = draw(st.floats(1e-3, 1e3))
    rng = np.random.default_rng(seed)
    t = np.arange(steps + 1)
    curve = np.where(t < knee, 1e4 * (level / 1e4) ** (t / knee), level)
    return curve * rng.lognormal(0.0, draw(st.floats(0.0, 1.0)), steps + 1)


# ---------------------------------------------------------------- issue 19: smooth sums with known truths
# (a separate section, kept at the end of the file)


class SmoothTerm(NamedTuple):
    """A term in one coordinate ``{x}``, shifted by ``{c}`` and scaled by ``{a}`` > 0.

    ``bounded``: its Hessian is bounded on R (C1 holds for it); ``minimum``: it is >= 0 with a
    unique strict minimum 0 at x = c (second derivative 2a > 0 there), so a sum of such terms on
    distinct coordinates has x = c as its unique global minimiser, asymptotically stable.
    """

    text: str
    bounded: bool
    minimum: bool


#: Terms whose truths are known (the kinds of issue 19); {x} is a coordinate, {c} a shift, {a} a weight.
SMOOTH_TERMS = (
    SmoothTerm("{a}*({x}-{c})**2/(1+({x}-{c})**2)", True, True),
    SmoothTerm("{a}*atan({x}-{c})**2", True, True),
    SmoothTerm("{a}*({x}-{c})*tanh({x}-{c})", True, True),
    SmoothTerm("{a}*({x}-{c})*atan({x}-{c})", True, True),
    SmoothTerm("{a}*log(1+({x}-{c})**2)", True, True),
    SmoothTerm("{a}*({x}-{c})**2", True, True),
    SmoothTerm("{a}*{x}**2*sin({x})", False, False),
)


@st.composite
def smooth_sums(draw, max_robots: int = 3):
    """``(text, N, C1 truth, C3 truth)``: a sum of :data:`SMOOTH_TERMS`, one per robot's coordinate x_i_1.

    Valid by construction: the terms sit on distinct coordinates, so the sum's Hessian is diagonal
    with the terms' second derivatives: C1 holds iff every term is bounded; C3 holds when every term
    has its unique strict minimum at its shift (x = c is then the unique global minimiser), and fails
    when a term is x^2 sin(x) (J is unbounded below along x = -1 + 2 pi m).
    """
    N = draw(st.integers(1, max_robots))
    chosen = [draw(st.sampled_from(SMOOTH_TERMS)) for _ in range(N)]
    parts = []
    for i, term in enumerate(chosen, start=1):
        c = draw(st.sampled_from(("0", "1/2", "-1", "2", "1/3")))
        a = draw(st.sampled_from(("1", "2", "1/2", "3")))
        parts.append(term.text.format(x=f"x_{i}_1", c=f"({c})", a=f"({a})"))
    c1 = "holds" if all(t.bounded for t in chosen) else "fails"
    c3 = "holds" if all(t.minimum for t in chosen) else "fails"
    return " + ".join(parts), N, c1, c3


# ---------------------------------------------------------------- bounded laws (confidence sequences)


class BoundedLaw(NamedTuple):
    """A law on [0, 1] with its exact ``mean``: ``sample(rng, shape)`` draws from it (``name`` says which)."""

    name: str
    mean: float
    sample: object


def _beta_law(a: float, b: float) -> BoundedLaw:
    return BoundedLaw(f"beta({a:g}, {b:g})", a / (a + b), lambda rng, shape: rng.beta(a, b, size=shape))


def _bernoulli_law(p: float) -> BoundedLaw:
    return BoundedLaw(f"bernoulli({p:g})", p, lambda rng, shape: (rng.random(shape) < p).astype(float))


def _two_point_law(low: float, high: float, p: float) -> BoundedLaw:
    return BoundedLaw(f"{{{low:g}: {1 - p:g}, {high:g}: {p:g}}}", (1 - p) * low + p * high,
                      lambda rng, shape: np.where(rng.random(shape) < p, high, low))


@st.composite
def bounded_laws(draw):
    """Laws on [0, 1] whose mean is known exactly: Beta(a, b), Bernoulli(p) and two-point laws (for the
    coverage of :mod:`bcast.sim.confseq`; a confidence sequence must cover each at every time at once)."""
    kind = draw(st.sampled_from(("beta", "bernoulli", "two-point")))
    unit = st.floats(0.02, 0.98, allow_nan=False)
    if kind == "beta":
        return _beta_law(draw(st.floats(0.2, 10)), draw(st.floats(0.2, 10)))
    if kind == "bernoulli":
        return _bernoulli_law(draw(unit))
    low = draw(st.floats(0.0, 0.9))
    return _two_point_law(low, draw(st.floats(low + 0.05, 1.0)), draw(unit))


@st.composite
def template_sums(draw, max_robots: int = 4):
    """``(text, written_out, N, targets, C1 truth, C3 truth)``: one :data:`SMOOTH_TERMS` term summed over the
    robots, ``sum(i, T(x_i_1 - p_i_1))`` with n = 1, and the same sum written out term by term.

    Valid by construction, as :func:`smooth_sums`: robot i's term sits on x_i_1 alone, shifted by its
    target, so the truths are the term's (its Hessian is diagonal; the minimiser is x = p).
    """
    N = draw(st.integers(1, max_robots))
    term = draw(st.sampled_from(SMOOTH_TERMS))
    a = draw(st.sampled_from(("1", "2", "1/2", "3")))
    targets = [draw(st.sampled_from((0.0, 0.5, -1.0, 2.0, 0.25))) for _ in range(N)]
    text = "sum(i, " + term.text.format(x="x_i_1", c="p_i_1", a=f"({a})") + ")"
    written_out = " + ".join(term.text.format(x=f"x_{i}_1", c=f"({p!r})", a=f"({a})")
                             for i, p in enumerate(targets, start=1))
    c1 = "holds" if term.bounded else "fails"
    c3 = "holds" if term.minimum else "fails"
    return text, written_out, N, [[p] for p in targets], c1, c3
