"""Bounds that decide "holds" are rounded outward once, from exact arithmetic (theory/intervals.py helpers)."""
from __future__ import annotations

import math
import sys
from fractions import Fraction

import numpy as np
import pytest
import sympy
from mpmath import iv, mpf

from bcast.theory.conditions import hessian_terms
from bcast.theory.conditions.c3 import _c3_strongly_convex
from bcast.theory.intervals import (exact_ends, interval_precision, magnitude, max_row_sum, round_down, round_up,
                                    to_fraction)
from bcast.theory.tasks import task_from_expression

TINY = math.ulp(0.0)  # the least positive (subnormal) double
BIG = sys.float_info.max

SAMPLES = [Fraction(0), Fraction(1), Fraction(-1), Fraction(1, 10), Fraction(-1, 10), Fraction(1, 3), Fraction(2, 3),
           Fraction(-7, 3), Fraction(10**30 + 1, 7), Fraction(1, 10**320), Fraction(-1, 10**320),
           Fraction(0.1), Fraction(-0.1), Fraction(BIG), Fraction(TINY), Fraction(3, 2**1076),
           1 + Fraction(1, 2**60), 1 - Fraction(1, 2**60), Fraction(2**53 + 1)]


def _value(x: float) -> Fraction:
    """x exactly, with +-inf as +-2^2000 (beyond every double)."""
    return Fraction(2) ** 2000 * (1 if x > 0 else -1) if math.isinf(x) else Fraction(x)


def _tightest_up(q: Fraction) -> float:
    """Reference: the least double >= q, from the nearest double and one step of nextafter."""
    f = float(q)
    if Fraction(f) >= q:
        below = math.nextafter(f, -math.inf)
        return f if _value(below) < q else below
    return math.nextafter(f, math.inf)


@pytest.mark.parametrize("q", SAMPLES + [Fraction(n, d) for n in (1, 5, 123456789) for d in (3, 7, 10, 2**70 + 1)])
def test_round_up_and_down_are_the_tightest_doubles_around_q(q):
    up, down = round_up(q), round_down(q)
    assert Fraction(down) <= q <= Fraction(up)
    assert _value(math.nextafter(up, -math.inf)) < q  # no smaller double is >= q
    assert _value(math.nextafter(down, math.inf)) > q  # no larger double is <= q
    assert up == _tightest_up(q) and down == -_tightest_up(-q)
    if Fraction(float(q)) == q:  # an exact double is its own rounding, both ways
        assert up == down == float(q)
    else:
        assert math.nextafter(down, math.inf) == up


def test_round_up_is_not_float_where_float_rounds_down():
    q = Fraction(1, 3)
    assert Fraction(float(q)) < q  # float() rounds to nearest: below 1/3
    assert round_up(q) == math.nextafter(float(q), math.inf)
    q = Fraction(1, 10)
    assert Fraction(float(q)) > q  # ... and above 1/10
    assert round_down(q) == math.nextafter(float(q), -math.inf) and round_up(q) == float(q)


def test_rounding_beyond_the_float_range_and_inputs():
    huge = Fraction(2) ** 1100
    assert round_up(huge) == math.inf and round_down(huge) == BIG
    assert round_up(-huge) == -BIG and round_down(-huge) == -math.inf
    assert round_up(Fraction(1, 2**1200)) == TINY and round_down(Fraction(1, 2**1200)) == 0.0
    assert round_up(sympy.Rational(1, 3)) == round_up(Fraction(1, 3)) and round_up(7) == 7.0 and round_up(0.1) == 0.1
    with pytest.raises(ValueError):
        round_up(math.inf)
    with pytest.raises(ValueError):
        round_up(sympy.sqrt(2))


def test_exact_ends_of_intervals_at_high_precision():
    with interval_precision(200):
        x = iv.mpf(1) / 3
        low, high = exact_ends(x)
        assert low < Fraction(1, 3) < high and high - low < Fraction(1, 2**190)
        assert magnitude(-x) == high
    assert to_fraction(mpf(0.1)) == Fraction(0.1)
    with pytest.raises(ValueError):
        exact_ends(iv.mpf([0, math.inf]))


# ------------------------------------------------------------------ row sums (C1's omega_0 rule 2)

SMALL = Fraction(1, 2**54)  # half an ulp of 1.0: 1.0 + 2^-54 rounds back to 1.0 (ties to even)


def _old_float_row_sum(entry_bounds, m):
    rows = [0.0] * m
    for (r, c), bound in entry_bounds.items():
        rows[r] += float(bound)
        if c != r:
            rows[c] += float(bound)
    return math.nextafter(max(rows), math.inf)


def test_max_row_sum_is_exact_where_the_float_sum_falls_short():
    m = 17
    entries = {(0, 0): Fraction(1)}
    entries.update({(0, c): SMALL for c in range(1, m)})
    exact = 1 + 16 * SMALL  # 1 + 2^-50
    assert max_row_sum(entries, m) == exact
    assert Fraction(_old_float_row_sum(entries, m)) < exact  # the old float sum + one nextafter is not a bound
    assert Fraction(round_up(max_row_sum(entries, m))) >= exact


class _FakeEnclosures:
    """Stands in for IntervalProgram: the given point enclosures for the Hessian's upper triangle."""

    values: list = []

    def __init__(self, exprs, symbols, **_):
        pass

    def __call__(self, lower, upper):
        return list(self.values)


def test_term_bound_interval_rule_sums_exactly(monkeypatch):
    m = 17
    symbols = sympy.symbols(f"x_1:{m + 1}", real=True)
    entries = {(0, 0): Fraction(1)}
    entries.update({(0, c): SMALL for c in range(1, m)})
    values = []
    for r in range(m):
        for c in range(r, m):
            q = entries.get((r, c), Fraction(0))
            values.append(iv.mpf([-mpf(q.numerator) / q.denominator, mpf(q.numerator) / q.denominator]))
    monkeypatch.setattr(hessian_terms, "IntervalProgram", type("P", (_FakeEnclosures,), {"values": values}))
    bound, rule = hessian_terms._term_bound(sympy.sin(sum(symbols)), list(symbols))
    assert rule.startswith("interval enclosure")
    assert Fraction(bound) >= 1 + 16 * SMALL  # the exact row sum of row 0
    assert bound == round_up(1 + 16 * SMALL)


# ------------------------------------------------------------------ ||a||^2 (rule 3) without a 1e-15 margin

def test_linear_rule_norm_is_exact(monkeypatch):
    k = 16
    symbols = sympy.symbols(f"x_1:{k + 2}", real=True)
    t = sympy.Rational(1, 94906267)  # t^2 just below 2^-53: 1.0 + float(t)^2 rounds back to 1.0
    a = [sympy.Integer(1)] + [t] * k
    exact = 1 + k * Fraction(1, 94906267) ** 2
    old_norm = sum(float(v) ** 2 for v in a)
    assert Fraction(math.nextafter(1.0 * old_norm * (1 + 1e-15), math.inf)) < exact  # the old margin was too small
    monkeypatch.setattr(hessian_terms, "univariate_sup", lambda *args, **kwargs: 1.0)  # sup |g''| <= 1, say
    term = sympy.log(1 + sympy.exp(sum(v * s for v, s in zip(a, symbols))))
    bound, rule = hessian_terms._term_bound(term, list(symbols))
    assert rule.startswith("g''(l) a a^T")
    assert Fraction(bound) >= exact and bound == round_up(exact)


# ------------------------------------------------------------------ univariate sups cover the exact interval

def test_sup_on_covers_an_exact_rational_interval():
    lo, hi = sympy.Rational(1, 10), sympy.Rational(1, 10) + 8
    assert Fraction(float(lo)) > Fraction(1, 10)  # float(1/10) would leave [1/10, float(1/10)) out
    record = []
    bound = hessian_terms._sup_on(sympy.cos(hessian_terms._U), hessian_terms._U, lo, hi, pieces=8, record=record)
    assert bound is not None and bound >= 1
    assert Fraction(record[0][0]) <= Fraction(1, 10) and Fraction(record[-1][1]) >= Fraction(81, 10)
    assert all(left[1] == right[0] for left, right in zip(record, record[1:]))  # contiguous pieces


def test_univariate_sup_with_a_rational_lower_end_covers_it():
    record = []
    level = sympy.Rational(1, 10)
    u = hessian_terms._U
    bound = hessian_terms.univariate_sup(1 / (1 + u**2), lower=level, record=record)
    assert bound is not None and Fraction(bound) >= Fraction(100, 101)  # attained at u = 1/10
    first = record[0]["pieces"][0]
    assert Fraction(first[0]) <= Fraction(1, 10)


# ------------------------------------------------------------------ C3's Gershgorin in exact rationals

def test_c3_gershgorin_is_exact_without_margin(monkeypatch):
    from bcast.theory.conditions import c3

    task = task_from_expression("x_1_1**2 + x_1_2**2 + sin(x_1_1)/10", N=1, n=2)
    with interval_precision(200):
        eps = iv.mpf(2) ** -100
        tight = {(0, 0): iv.mpf([1, 3]), (0, 1): iv.mpf([-1, 1]) * (1 - eps), (1, 1): iv.mpf([1, 3])}
        over = {(0, 0): iv.mpf([1, 3]), (0, 1): iv.mpf([-1, 1]) * (1 + eps), (1, 1): iv.mpf([1, 3])}
    off = magnitude(tight[(0, 1)])
    assert float(off) == 1.0  # float() of the end hides the 2^-100 gap
    monkeypatch.setattr(c3, "_interval_hessian_whole_space", lambda task: tight)
    result = _c3_strongly_convex(task)
    assert result is not None and result.verdict == "holds"
    mu = result.data["certificate"]["mu_lower_bound"]
    assert 0 < Fraction(mu) <= 1 - off  # a true lower bound, rounded down
    monkeypatch.setattr(c3, "_interval_hessian_whole_space", lambda task: over)
    assert _c3_strongly_convex(task) is None  # 1 - (1 + 2^-100) < 0: not strongly convex by Gershgorin


def test_c3_strongly_convex_certificate_is_a_lower_bound():
    from bcast.theory.conditions import check_c3

    result = check_c3(task_from_expression("sin(x_1_1) + x_1_1**2", N=1, n=1))
    assert result.verdict == "holds"
    assert 0 < result.data["certificate"]["mu_lower_bound"] <= 1  # J'' = 2 - sin x >= 1 (enclosure: sin in [-1, 1])
    assert np.isfinite(result.data["certificate"]["mu_lower_bound"])
