"""Gain schedules (theory/gains.py): values, pairing, exact parameters, user-input parsing."""
import math
import warnings
from fractions import Fraction

import numpy as np
import pytest
import sympy
from hypothesis import given
from hypothesis import strategies as st

from bcast.errors import InputError
from bcast.testing import strategies as S
from tests.tolerances import EXPRESSION_VS_POWER_LAW_RTOL
from bcast.theory import gains as G


@given(S.power_law_params(), st.integers(0, 10**6))
def test_paired_power_law_matches_table1_formula(params, k):
    scale, shift, exponent = params
    law = G.PairedPowerLaw(float(scale), float(shift), float(exponent))
    expected = float(scale) / (k // 2 + 1 + float(shift)) ** float(exponent)
    value = law(k)
    assert isinstance(value, float)
    assert value == pytest.approx(expected, rel=1e-12)
    if k % 2 == 0:
        assert law(k + 1) == value  # held on odd k


@given(S.power_law_params(), st.lists(st.integers(0, 10**7), min_size=1, max_size=20))
def test_array_calls_equal_scalar_calls(params, ks):
    law = G.PairedPowerLaw(*params)
    values = law(np.array(ks))
    assert values.shape == (len(ks),)
    assert np.array_equal(values, [law(k) for k in ks])


def test_table1_values_by_hand():
    gains = G.paper_gains(**G.TABLE1_GAINS)
    assert gains.a(0) == gains.a(1) == pytest.approx(2.1 / 151**1.55, rel=1e-15)
    assert gains.a(2) == pytest.approx(2.1 / 152**1.55, rel=1e-15)
    assert gains.c(0) == gains.c(1) == 6.0
    assert gains.c(7) == pytest.approx(6 / 4**0.86, rel=1e-15)


def test_paper_gain_sets_are_the_printed_numbers_in_order():
    assert list(G.PAPER_GAIN_SETS) == [
        "table1", *(f"table2-row{i}" for i in range(1, 6)), "consensus"
    ]
    rows = [tuple(d[key] for key in G.GAIN_KEYS) for d in G.PAPER_GAIN_SETS.values()]
    assert rows == [
        (2.1, 150, 1.55, 6, 0.86),
        (3, 16.5, 0.7, 2, 0.6),
        (4.1, 32, 0.95, 5, 0.36),
        (3.34, 50, 1.2, 7, 0.46),
        (1.1, 12, 0.8, 1.4, 0.26),
        (2.3, 120, 1.8, 1.8, 0.26),
        (2.2, 450, 0.95, 0.26, 0.16),
    ]
    assert (G.TABLE1_E, G.CONSENSUS_E) == (0.5, 1.0)


@given(S.paper_gain_dicts())
def test_parse_gains_round_trips_exactly(values):
    text = G.gains_spec_string({key: S.fraction_text(v) for key, v in values.items()})
    gains = G.parse_gains(text)
    assert gains.a.exact == {"scale": values["a0"], "shift": values["av"], "exponent": values["ap"]}
    assert gains.c.exact == {"scale": values["c0"], "shift": Fraction(0), "exponent": values["cp"]}


def test_exact_parameters_are_the_typed_decimals():
    law = G.PairedPowerLaw(2.1, 150, 0.95)
    assert law.exact["exponent"] == Fraction(19, 20)  # not the binary float 0.9499999...
    assert G.PairedPowerLaw("0.1", 0, "1e-3").exact == {
        "scale": Fraction(1, 10), "shift": Fraction(0), "exponent": Fraction(1, 1000)
    }


@pytest.mark.parametrize(
    "text",
    [
        "",
        "a0=2.1,av=150,ap=1.55,c0=6",  # missing cp
        "a0=2.1,av=150,ap=1.55,c0=6,cp=0.86,x=1",  # unknown key
        "a0=2.1,a0=2.1,av=150,ap=1.55,c0=6,cp=0.86",  # duplicate
        "a0=-2.1,av=150,ap=1.55,c0=6,cp=0.86",  # negative gain
        "a0=0,av=150,ap=1.55,c0=6,cp=0.86",  # zero gain
        "a0=2.1,av=150,ap=1.55,c0=-6,cp=0.86",
        "a0=2.1,av=-1,ap=1.55,c0=6,cp=0.86",  # negative shift
        "a0=2.1,av=150,ap=-1.55,c0=6,cp=0.86",  # negative exponent
        "a0=nan,av=150,ap=1.55,c0=6,cp=0.86",
        "a0=inf,av=150,ap=1.55,c0=6,cp=0.86",
        "a0=1e999,av=150,ap=1.55,c0=6,cp=0.86",
        "a0=1e-99999999,av=150,ap=1.55,c0=6,cp=0.86",  # would be a huge exact Fraction
        "a0=2.1;av=150;ap=1.55;c0=6;cp=0.86",
        "a0=2.1,av=150,ap=1.55,c0=6,cp=",
        "a0=2.1,av=150,ap=1.55,c0=6,cp=0.8.6",
        "a0=(1),av=150,ap=1.55,c0=6,cp=0.86",
    ],
)
def test_parse_gains_rejects_bad_input_with_one_line(text):
    with pytest.raises(InputError) as info:
        G.parse_gains(text)
    assert "\n" not in str(info.value) and str(info.value)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "abc", None])
def test_schedules_reject_non_finite_parameters(bad):
    with pytest.raises(InputError):
        G.PairedPowerLaw(bad, 0, 1)
    with pytest.raises(InputError):
        G.Constant(bad)


def test_undefined_base_is_refused():
    with pytest.raises(InputError):
        G.PairedPowerLaw(1, -1, 0.5)  # base k//2 + 1 + shift = 0 at k = 0


def test_overflow_is_data_not_a_warning():
    law = G.PairedPowerLaw(1.0, 0, -1000)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert law(10**6) == math.inf


@given(S.power_law_params(scales=S.positive_scales), st.lists(st.integers(0, 10**6), min_size=1, max_size=10))
def test_expression_schedule_equals_power_law(params, ks):
    scale, shift, exponent = params
    text = f"{S.fraction_text(scale)}/(floor(k/2) + 1 + {S.fraction_text(shift)})**({S.fraction_text(exponent)})"
    expression = G.ExpressionSchedule(text)
    law = G.PairedPowerLaw(scale, shift, exponent)
    np.testing.assert_allclose(expression(np.array(ks)), law(np.array(ks)), rtol=EXPRESSION_VS_POWER_LAW_RTOL)
    assert sympy.simplify(expression.expr - law.expr) == 0


@given(S.power_law_params(scales=S.positive_scales), st.integers(0, 50))
def test_power_law_expr_is_the_schedule(params, k):
    law = G.PairedPowerLaw(*params)
    assert float(law.expr.subs(G.K, k)) == pytest.approx(law(k), rel=1e-12)


def test_expression_schedule_scalar_and_constant():
    constant = G.ExpressionSchedule("3")
    assert constant(5) == 3.0 and isinstance(constant(5), float)
    assert np.array_equal(constant(np.arange(4)), [3.0] * 4)


@pytest.mark.parametrize("text", ["k +", "x/(k+1)", "__import__('os')", "1/(k+1", 7])
def test_expression_schedule_rejects_bad_text(text):
    with pytest.raises(InputError):
        G.ExpressionSchedule(text)


def test_constant_and_spall():
    assert np.array_equal(G.Constant(0.5)(np.arange(3)), [0.5] * 3)
    gains = G.spall_gains(a=1.0, A=10, c=0.2)
    assert gains.a(4) == pytest.approx(1.0 / (2 + 1 + 10) ** 0.602, rel=1e-15)
    assert gains.c(5) == pytest.approx(0.2 / 3**0.101, rel=1e-15)
    assert gains.a.spec["family"] == "spall"


def test_floor_division_schedule_equals_table1_power_law():
    ks = np.arange(0, 2000)
    for text, law in [("2.1/(k//2+151)**1.55", G.PairedPowerLaw(2.1, 150, 1.55)),
                      ("6/(k//2+1)**0.86", G.PairedPowerLaw(6, 0, 0.86))]:
        schedule = G.ExpressionSchedule(text)
        np.testing.assert_allclose(schedule(ks), law(ks), rtol=EXPRESSION_VS_POWER_LAW_RTOL)
        assert schedule(ks[0::2]).tolist() == schedule(ks[1::2]).tolist()  # held on odd k
        assert sympy.simplify(schedule.expr - law.expr) == 0
