"""Growth along x_m = q + m v with coordinates in Q[sqrt(pi)] (issue 19): C1 fails, C3 fails, and tampering."""
import copy

import pytest

from bcast.kernel import Session, check_bundle
from bcast.theory.conditions import CONDITIONS
from bcast.theory.tasks import task_from_expression

TWO_PI = ["0", "0", "2"]  # 0 + 0 sqrt(pi) + 2 pi
TWO_ROOT_PI = ["0", "2"]


def _session(J, condition="C1", N=1, n=1):
    return Session({"condition": condition, "task": {"J": J, "N": N, "n": n, "targets": None, "box": None}})


@pytest.mark.parametrize("J, point, direction", [
    ("x_1_1**2*sin(x_1_1)", [["1"]], [TWO_PI]),
    ("sin(x_1_1**2)", [["0", "1/2"]], [TWO_ROOT_PI]),          # x_m^2 = pi/4 + 2 pi m + 4 pi m^2
    ("exp(-x_1_1) + x_1_1", [["0"]], [["-1"]]),
    ("cos(x_1_1)*x_1_1", [["1"]], [TWO_PI]),
])
def test_growth_sequences_are_certified(J, point, direction):
    s = _session(J)
    found = s.prove("c1.growth", {"entry": ["x_1_1", "x_1_1"], "point": point, "direction": direction})
    assert found is not None, s.rejections
    assert s.verdict == "fails"
    check_bundle(s.bundle())


@pytest.mark.parametrize("J, point, direction, why", [
    ("x_1_1**2*sin(x_1_1)", [["1"]], [["1"]], "not 2 pi-periodic"),        # sin(1 + m) is not periodic
    ("sin(x_1_1**2)", [["0", "1/2"]], [["0", "1"]], "not 2 pi-periodic"),  # v^2 = pi
    ("exp(-x_1_1) + x_1_1", [["0"]], [["1"]], "does not grow"),            # e^(-m) decays
    ("atan(x_1_1)**2", [["0"]], [["1"]], "not followed"),
    ("x_1_1**2*sin(x_1_1)", [["1"]], [["0"]], "direction is 0"),
])
def test_tampered_sequences_are_rejected(J, point, direction, why):
    s = _session(J)
    assert s.prove("c1.growth", {"entry": ["x_1_1", "x_1_1"], "point": point, "direction": direction}) is None
    assert why in s.rejections[-1][1]


def test_a_bounded_term_beside_the_growing_one():
    J = "x_1_1**2*sin(x_1_1) + exp(-(x_1_1 - x_1_2)**2)"
    s = _session(J, n=2)
    data = {"entry": ["x_1_1", "x_1_1"], "point": [["1"], ["0"]], "direction": [TWO_PI, ["0"]]}
    assert s.prove("c1.growth", data) is None  # exp of a quadratic in m is not followed
    bounded = {"method": "quadratic", "q0": "0", "forms": [[["1", "-1"], "0", "1"]]}
    assert s.prove("c1.growth", {**data, "bounded": [None, bounded]}) is not None
    wrong = {"method": "quadratic", "q0": "0", "forms": [[["1", "1"], "0", "1"]]}
    assert s.prove("c1.growth", {**data, "bounded": [None, wrong]}) is None


def test_unbounded_below_and_its_tampering():
    s = _session("x_1_1**2*sin(x_1_1) + exp(-x_1_1**2)", "C3")
    data = {"point": [["-1"]], "direction": [TWO_PI], "bounded": [False, True]}
    assert s.prove("c3.unbounded-below", data) is not None
    assert s.verdict == "fails"
    assert s.prove("c3.unbounded-below", {**data, "point": [["1"]]}) is None  # sin(1) > 0: J -> +oo there


@pytest.mark.parametrize("text, c1, c3", [
    ("x_1_1**2*sin(x_1_1)", "fails", "fails"),
    ("sin(x_1_1**2)", "fails", "holds"),  # each global minimiser nondegenerate (c3.periodic-composition)
    ("exp(-x_1_1) + x_1_1", "fails", "holds"),
])
def test_the_pipeline_certifies_growth(text, c1, c3):
    task = task_from_expression(text, N=1, n=1)
    got = {name: CONDITIONS[name].run({"task": task, "box": None}) for name in ("C1", "C3")}
    assert (got["C1"].verdict, got["C3"].verdict) == (c1, c3)
    for verdict in got.values():
        if verdict.verdict in ("holds", "fails"):
            check_bundle(copy.deepcopy(verdict.certificate))
