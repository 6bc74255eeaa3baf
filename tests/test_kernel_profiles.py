"""The kernel's univariate sweeps and profile term methods (issue 19): true bounds, refusals, tampering."""
import copy
import math
from fractions import Fraction

import pytest
from flint import fmpq

from bcast.kernel import Rejected, Session, check_bundle, syntax
from bcast.kernel.reals import NotCertain, precision
from bcast.kernel.univariate import sweep


def _sweep(text, lo=None, weight=None):
    tree = syntax.parse(text, variables=("s",))
    with precision():
        return sweep(tree.root, lo, None, weight=weight)


def _upper(value):
    return float(value.mid()) + float(value.rad()) if not isinstance(value, float) else value


# (text, lo, weight, k, the true sup of |g^(k)| (k = 3: |(s - weight) g''|))
TRUE_SUPS = [
    ("softplus(s)", None, None, 2, 0.25),
    ("log(1+exp(s))", None, None, 1, 1.0),
    ("s*tanh(s)", None, None, 2, 2.0),
    ("s**2/(1+s**2)", None, None, 2, 2.0),
    ("atan(s)**2", None, None, 2, 2.0),
    ("s*atan(s)", None, None, 2, 2.0),
    ("exp(-s)", fmpq(0), fmpq(0), 3, math.exp(-1)),
    ("s/(1+s)", fmpq(0), fmpq(0), 1, 1.0),
    ("log(cosh(s))", None, None, 2, 1.0),
]


@pytest.mark.parametrize("text, lo, weight, k, truth", TRUE_SUPS)
def test_sweep_encloses_the_true_sup(text, lo, weight, k, truth):
    bound = _upper(_sweep(text, lo, weight).sup_abs(k))
    assert truth <= bound <= 3 * truth + 0.5


@pytest.mark.parametrize("text", ["s**2*sin(s)", "s**3", "exp(s)", "s*sin(s)"])
def test_sweep_never_bounds_a_growing_second_derivative(text):
    try:
        bound = _sweep(text).sup_abs(2)
    except NotCertain:
        return
    assert isinstance(bound, float) and math.isinf(bound)


def test_sweep_refuses_a_point_where_the_profile_is_not_c2():
    with pytest.raises(NotCertain):
        _sweep("sqrt(s)", fmpq(0))


def _c1(J, N=1, n=1, targets=None):
    return Session({"condition": "C1", "task": {"J": J, "N": N, "n": n, "targets": targets, "box": None}})


SOFTPLUS = {"method": "affine", "a": ["1"], "b": "0"}
GAUSSIAN_PAIR = {"method": "quadratic", "q0": "0", "forms": [[["1", "-1"], "0", "1"]]}


def test_affine_profile_bounds_softplus_and_the_rule_tree_is_checked():
    s = _c1("log(1+exp(x_1_1)) + x_1_1**2")
    conclusions = s.prove("c1.terms", {"methods": [SOFTPLUS, {"method": "polynomial"}]})
    assert conclusions is not None, s.rejections
    omega = float(Fraction(conclusions[1].facts["omega_0"]))
    assert 2.25 <= omega <= 2.3
    assert s.verdict == "holds"
    check_bundle(s.bundle())


def test_quadratic_profile_bounds_a_gaussian_pair():
    s = _c1("exp(-(x_1_1 - x_2_1)**2)", N=2)
    assert s.prove("c1.terms", {"methods": [GAUSSIAN_PAIR]}) is not None, s.rejections
    check_bundle(s.bundle())


def _tamper(bundle, edit):
    bundle = copy.deepcopy(bundle)
    edit(bundle["proofs"][0]["data"])
    return bundle


@pytest.mark.parametrize("edit", [
    lambda d: d.update(omega_0="2"),                                           # a bound lowered
    lambda d: d["methods"][0].update(a=["2"], b="1"),                            # the affine form changed
    lambda d: d["methods"].__setitem__(0, GAUSSIAN_PAIR),                        # a method swapped
    lambda d: d["methods"].__setitem__(0, {"method": "quadratic", "q0": "0", "forms": [[["1"], "0", "-1"]]}),
    lambda d: d["methods"][0].update(R="0"),                                     # a core of no width
    lambda d: d["methods"].__setitem__(1, {"method": "affine", "a": ["1"], "b": "0"}),  # x^2's g'' = 2 is fine,
])
def test_tampered_profile_certificates_are_rejected(edit):
    s = _c1("log(1+exp(x_1_1)) + x_1_1**2")
    assert s.prove("c1.terms", {"methods": [SOFTPLUS, {"method": "polynomial"}]}) is not None
    bundle = _tamper(s.bundle(), edit)
    try:
        conclusions = check_bundle(bundle)
    except Rejected:
        return
    # the one edit that is still a valid proof (x^2 as the affine profile s^2) must give a true bound
    assert float(Fraction(conclusions[1].facts["omega_0"])) >= 2.25


def test_a_quadratic_form_that_does_not_match_the_term_is_rejected():
    s = _c1("exp(-(x_1_1 - x_2_1)**2)", N=2)
    wrong = {"method": "quadratic", "q0": "0", "forms": [[["1", "1"], "0", "1"]]}
    assert s.prove("c1.terms", {"methods": [wrong]}) is None
    assert "not a polynomial in Q" in s.rejections[-1][1]


def test_a_profile_cannot_bound_a_growing_term():
    s = _c1("x_1_1**2*sin(x_1_1)")
    assert s.prove("c1.terms", {"methods": [SOFTPLUS]}) is None
