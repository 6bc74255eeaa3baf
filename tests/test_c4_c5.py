"""C4 (gains) and C5 (perturbations) checks, and the shared verdict type.

Expected C4 verdicts are computed here from the exponents with exact
rationals (p-series rules), independently of theory/conditions/c4.py; the
symbolic path for expression schedules is cross-checked against them.  The
paper's gain sets are judged by the same independent rules, never by the
paper's claim that they satisfy C4.
"""
import json
import math
from fractions import Fraction

import mpmath
import numpy as np
import pytest
import scipy.integrate
from hypothesis import given, settings
from hypothesis import strategies as st

from bcast.testing import strategies as S
from tests.tolerances import INVERSE_MOMENT_QUAD_RTOL, SUM_A_ZETA_RTOL
from bcast.theory import gains as G
from bcast.theory.conditions import check_c4, check_c5
from bcast.theory.perturbations import make_perturbation
from bcast.theory.verdicts import VERDICTS, Verdict, combine

C4_NAMES = (
    "a_paired", "c_paired", "a_positive", "c_positive", "a_to_zero", "c_to_zero",
    "sum_a_diverges", "sum_c_diverges", "sum_a_over_c_sq_converges",
)


def verdict(condition: bool) -> str:
    return "holds" if condition else "fails"


def expected_c4(a_params, c_params) -> dict:
    """C4 sub-verdicts for paired power laws s0/(j+1+v)^p, from the exponents alone."""
    (a0, _, ap), (c0, _, cp) = a_params, c_params
    return {
        "a_paired": "holds",
        "c_paired": "holds",
        "a_positive": verdict(a0 > 0),
        "c_positive": verdict(c0 > 0),
        "a_to_zero": verdict(a0 == 0 or ap > 0),
        "c_to_zero": verdict(c0 == 0 or cp > 0),
        # sum_j (j+1+v)^-p is +oo iff p <= 1 (p = 1 harmonic), and only for a positive scale
        "sum_a_diverges": verdict(a0 > 0 and ap <= 1),
        "sum_c_diverges": verdict(c0 > 0 and cp <= 1),
        # (a/c)^2 ~ (a0/c0)^2 j^(-2(ap-cp)); undefined when c0 = 0
        "sum_a_over_c_sq_converges": verdict(c0 != 0 and (a0 == 0 or 2 * (ap - cp) > 1)),
    }


def sub_verdicts(result: Verdict) -> dict:
    return {check.name: check.verdict for check in result.checks}


def assert_well_formed(result: Verdict, names):
    assert result.verdict in VERDICTS
    assert tuple(check.name for check in result.checks) == tuple(names)
    for check in result.checks:
        assert check.verdict in VERDICTS and check.detail
        if check.verdict == "fails":
            assert check.witness, f"{check.name} fails without a witness"
    assert json.loads(result.to_json()) == result.to_dict()  # JSON-serialisable, no NaN


@given(S.power_law_params(), S.power_law_params(), st.booleans())
def test_c4_power_laws_follow_the_p_series_rules(a_params, c_params, as_floats):
    convert = (lambda params: tuple(float(v) for v in params)) if as_floats else (lambda params: params)
    gains = G.Gains(G.PairedPowerLaw(*convert(a_params)), G.PairedPowerLaw(*convert(c_params)))
    result = check_c4(gains)
    assert_well_formed(result, C4_NAMES)
    expected = expected_c4(a_params, c_params)
    assert sub_verdicts(result) == expected
    assert result.verdict == ("holds" if all(v == "holds" for v in expected.values()) else "fails")


@pytest.mark.parametrize(
    "ap, cp, what",
    [
        ("1", "0.3", "a harmonic: sum a diverges at the boundary p = 1"),
        ("0.95", "0.45", "2(ap - cp) = 1 exactly: sum (a/c)^2 diverges"),
        ("1.5", "1", "c harmonic: sum c diverges"),
        ("0", "0.2", "constant a: a does not tend to 0"),
        ("-0.5", "0.2", "growing a"),
        ("0.75", "0.25", "2(ap - cp) = 1 exactly"),
    ],
)
def test_c4_exact_boundaries_from_floats(ap, cp, what):
    # typed as floats: the checker must read 0.95 as 19/20, not the nearest double
    gains = G.Gains(G.PairedPowerLaw(2.0, 10, float(ap)), G.PairedPowerLaw(1.0, 0, float(cp)))
    expected = expected_c4((2, 10, Fraction(ap)), (1, 0, Fraction(cp)))
    assert sub_verdicts(check_c4(gains)) == expected, what


def test_boundary_really_is_a_float_trap():
    # the reason for exact arithmetic: in floats 2*(0.95 - 0.45) is not 1
    assert 2 * (0.95 - 0.45) != 1


def _expression(scale, shift, exponent):
    return G.ExpressionSchedule(f"{scale}/(floor(k/2) + 1 + {shift})**({exponent})")


@pytest.mark.parametrize(
    "a, c",
    [
        (("2.1", "150", "1.55"), ("6", "0", "0.86")),  # Table 1
        (("1", "0", "1"), ("1", "0", "0.5")),  # both boundaries: harmonic a, 2(ap-cp) = 1
        (("3", "16.5", "0.7"), ("2", "0", "0.6")),  # Table 2 row 1
        (("2.2", "450", "0.95"), ("0.26", "0", "0.16")),  # consensus
        (("1", "0", "-0.5"), ("1", "0", "0")),  # growing a, constant c
    ],
)
def test_expression_schedules_agree_with_the_closed_form(a, c):
    symbolic = check_c4(G.Gains(_expression(*a), _expression(*c)))
    closed = check_c4(G.Gains(G.PairedPowerLaw(*a), G.PairedPowerLaw(*c)))
    assert_well_formed(symbolic, C4_NAMES)
    expected = expected_c4(tuple(map(Fraction, a)), tuple(map(Fraction, c)))
    assert sub_verdicts(closed) == expected
    # the symbolic engine decides every one of these (two methods agreeing)
    assert sub_verdicts(symbolic) == expected


def test_unpaired_expression_fails_pairing_with_a_witness():
    schedule = G.ExpressionSchedule("1/(k+1)")
    result = check_c4(G.Gains(schedule, G.PairedPowerLaw(1, 0, 0.2)))
    paired = next(check for check in result.checks if check.name == "a_paired")
    assert paired.verdict == "fails"
    k = paired.witness["k"]
    assert k % 2 == 0 and schedule(k) != schedule(k + 1)
    assert result.verdict == "fails"


@pytest.mark.parametrize(
    "text, truth",
    [
        # sum_j 1/((j+2) log(j+2)) diverges, sum_j 1/((j+2) log(j+2)^2) converges; p = 1 in both,
        # so only the log exponent q decides (Bertrand): q = 1 diverges, q = 2 converges
        ("1/((floor(k/2)+2)*log(floor(k/2)+2))", "holds"),
        ("1/((floor(k/2)+2)*log(floor(k/2)+2)**2)", "fails"),
        ("log(floor(k/2)+2)/(floor(k/2)+1)", "holds"),  # p = 1, q = -1
        ("log(floor(k/2)+2)**3/(floor(k/2)+1)**1.5", "fails"),  # p = 1.5: converges despite the logs
    ],
)
def test_series_at_p_equal_one_are_settled_by_the_log_exponent(text, truth):
    result = check_c4(G.Gains(G.ExpressionSchedule(text), G.PairedPowerLaw(1, 0, 0.2)))
    series = next(check for check in result.checks if check.name == "sum_a_diverges")
    assert series.verdict == truth
    assert "Bertrand" in series.detail
    assert "partial_sums" in series.data


def test_nonpositive_expression_cannot_sum_to_infinity():
    result = check_c4(G.Gains(G.PairedPowerLaw(1, 0, 0.8), G.ExpressionSchedule("-1/(floor(k/2)+1)")))
    verdicts = sub_verdicts(result)
    assert verdicts["c_positive"] == "fails" and verdicts["sum_c_diverges"] == "fails"


@pytest.mark.parametrize("name", list(G.PAPER_GAIN_SETS))
def test_paper_gain_sets_are_judged_by_the_rules(name):
    values = G.PAPER_GAIN_SETS[name]
    result = check_c4(G.paper_gains(**values))
    assert_well_formed(result, C4_NAMES)
    exact = {key: Fraction(str(value)) for key, value in values.items()}
    expected = expected_c4((exact["a0"], exact["av"], exact["ap"]), (exact["c0"], 0, exact["cp"]))
    assert sub_verdicts(result) == expected
    assert result.verdict == ("holds" if all(v == "holds" for v in expected.values()) else "fails")


def test_table1_sum_a_witness_is_the_true_finite_sum():
    # Table 1: ap = 1.55 > 1, so sum_k a(k) is finite: the paper's own gains fail C4
    result = check_c4(G.paper_gains(**G.TABLE1_GAINS))
    sum_a = next(check for check in result.checks if check.name == "sum_a_diverges")
    assert sum_a.verdict == "fails"
    # independent value: direct partial sum over j < M, plus the integral tail bracket
    M = 10**6
    j = np.arange(M, dtype=float)
    partial = 2 * np.sum(2.1 / (j + 151) ** 1.55)
    tail_low = 2 * 2.1 * (M + 151) ** -0.55 / 0.55  # integral from M of (x+151)^-1.55
    tail_high = tail_low + 2 * 2.1 * (M + 151) ** -1.55
    value = sum_a.witness["value"]
    assert partial + tail_low * (1 - SUM_A_ZETA_RTOL) <= value <= (partial + tail_high) * (1 + SUM_A_ZETA_RTOL)
    assert value == pytest.approx(float(4.2 * mpmath.zeta(1.55, 151)), rel=1e-12)


def test_spall_guideline_gains_satisfy_c4():
    # alpha = 0.602, gamma = 0.101: 2*(alpha - gamma) = 1.002 > 1, alpha < 1
    result = check_c4(G.spall_gains(a=1.0, A=10, c=0.5))
    assert result.verdict == "holds"


def test_constant_gains_fail_to_tend_to_zero():
    result = check_c4(G.Gains(G.Constant(0.1), G.Constant(1.0)))
    verdicts = sub_verdicts(result)
    assert verdicts["a_to_zero"] == verdicts["c_to_zero"] == "fails"
    assert verdicts["sum_a_over_c_sq_converges"] == "fails"


# ---------------------------------------------------------------- C5

C5_NAMES = ("iid", "symmetric", "bounded", "E_abs_inv_finite", "E_inv_sq_finite")

_C5_CACHE = {}


def c5(name, **params):
    key = (name, tuple(sorted(params.items())))
    if key not in _C5_CACHE:
        _C5_CACHE[key] = check_c5(make_perturbation(name, **params))
    return _C5_CACHE[key]


def test_c5_bernoulli_holds_with_exact_moments():
    result = c5("bernoulli")
    assert_well_formed(result, C5_NAMES)
    assert result.verdict == "holds"
    moments = {check.name: check.data["value"] for check in result.checks if check.name.startswith("E_")}
    assert moments == {"E_abs_inv_finite": "1", "E_inv_sq_finite": "1"}


@settings(max_examples=4)
@given(st.fractions(Fraction(1, 10), Fraction(3), max_denominator=20), st.fractions(Fraction(1, 20), Fraction(3), max_denominator=20))
def test_c5_segmented_uniform_moments_match_quadrature(a, width):
    a_value, b_value = float(a), float(a + width)
    result = check_c5(make_perturbation("segmented-uniform", a=a_value, b=b_value))
    assert_well_formed(result, C5_NAMES)
    assert result.verdict == "holds"
    density = 1 / (2 * (b_value - a_value))
    for name, power in (("E_abs_inv_finite", 1), ("E_inv_sq_finite", 2)):
        check = next(c for c in result.checks if c.name == name)
        quad, _ = scipy.integrate.quad(lambda x: density / x**power, a_value, b_value)
        assert check.data["value_float"] == pytest.approx(2 * quad, rel=INVERSE_MOMENT_QUAD_RTOL)


def test_c5_uniform_fails_on_the_inverse_moments():
    result = c5("uniform")
    assert_well_formed(result, C5_NAMES)
    verdicts = sub_verdicts(result)
    assert verdicts == {"iid": "holds", "symmetric": "holds", "bounded": "holds",
                        "E_abs_inv_finite": "fails", "E_inv_sq_finite": "fails"}
    # independent evidence: int_eps^1 dx/(2x) = -log(eps)/2 grows without bound
    truncated = [scipy.integrate.quad(lambda x: 0.5 / x, eps, 1)[0] for eps in (1e-3, 1e-6, 1e-9)]
    assert truncated == pytest.approx([-math.log(eps) / 2 for eps in (1e-3, 1e-6, 1e-9)], rel=1e-6)


def test_c5_normal_is_unbounded_and_fails_the_moments():
    result = c5("normal")
    assert_well_formed(result, C5_NAMES)
    verdicts = sub_verdicts(result)
    assert verdicts == {"iid": "holds", "symmetric": "holds", "bounded": "fails",
                        "E_abs_inv_finite": "fails", "E_inv_sq_finite": "fails"}
    bounded = next(c for c in result.checks if c.name == "bounded")
    assert bounded.witness["P(|beta| > 10)"] == pytest.approx(math.erfc(10 / math.sqrt(2)), rel=1e-9)


# ---------------------------------------------------------------- verdicts


def _leaf(name, value):
    return Verdict(name=name, verdict=value, method="test", detail=value)


@given(st.lists(st.sampled_from(VERDICTS), min_size=1, max_size=6))
def test_combine_is_the_three_valued_conjunction(values):
    leaves = [_leaf(f"c{i}", v) for i, v in enumerate(values)]
    result = combine("X", leaves, data={"n": len(values)})
    assert isinstance(result, Verdict) and result.checks == tuple(leaves) and result.data == {"n": len(values)}
    if "fails" in values:
        assert result.verdict == "fails"
    elif "unknown" in values:
        assert result.verdict == "unknown"
    else:
        assert result.verdict == "holds"
    for i, v in enumerate(values):
        if v != "holds":
            assert f"c{i}" in result.detail


def test_combine_of_nothing_proves_nothing():
    assert combine("X", []).verdict == "unknown"


def test_bad_verdict_is_refused():
    with pytest.raises(ValueError):
        Verdict(name="x", verdict="maybe", method="m", detail="d")


def test_series_with_a_pole_is_not_said_to_converge():
    # a(k) = 1/(floor(k/2) - 3) is infinite at k = 6, 7: the tail of sum (a/c)^2 converges, but
    # the sum over every k is infinite; the sub-check once said "holds".
    gains = G.Gains(G.ExpressionSchedule("1/(floor(k/2) - 3)"), G.ExpressionSchedule("1"))
    result = check_c4(gains)
    ratio = next(c for c in result.checks if c.name == "sum_a_over_c_sq_converges")
    assert ratio.verdict == "unknown"
    assert "not proved finite" in ratio.detail
    # c(0) = 0 makes (a/c)^2 infinite at k = 0, 1.
    gains = G.Gains(G.ExpressionSchedule("1/(floor(k/2) + 1)"), G.ExpressionSchedule("floor(k/2)"))
    ratio = next(c for c in check_c4(gains).checks if c.name == "sum_a_over_c_sq_converges")
    assert ratio.verdict == "unknown"


def test_floor_paired_expression_gains_hold():
    gains = G.Gains(G.ExpressionSchedule("1/(floor(k/2)+1)"), G.ExpressionSchedule("1/(floor(k/2)+1)**0.25"))
    result = check_c4(gains)
    assert result.verdict == "holds", [(c.name, c.verdict) for c in result.checks]


def test_floor_division_gains_give_the_same_c4_verdicts_as_floor_and_the_power_law():
    # Table 1's gains written three ways: k//2 (docs/readings.md's integer division), floor(k/2),
    # and the closed-form PairedPowerLaw; the checker must not tell them apart.
    slashes = G.Gains(G.ExpressionSchedule("2.1/(k//2+151)**1.55"), G.ExpressionSchedule("6/(k//2+1)**0.86"))
    floors = G.Gains(G.ExpressionSchedule("2.1/(floor(k/2)+151)**1.55"),
                     G.ExpressionSchedule("6/(floor(k/2)+1)**0.86"))
    closed = G.paper_gains(2.1, 150, 1.55, 6, 0.86)
    assert slashes.a.expr == floors.a.expr and slashes.c.expr == floors.c.expr
    expected = expected_c4((Fraction("2.1"), 150, Fraction("1.55")), (6, 0, Fraction("0.86")))
    results = [check_c4(gains) for gains in (slashes, floors, closed)]
    for result in results:
        assert_well_formed(result, C4_NAMES)
        assert sub_verdicts(result) == expected
    assert len({result.verdict for result in results}) == 1
