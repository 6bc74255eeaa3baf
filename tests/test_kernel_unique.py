"""``c3.global-unique`` and ``c3.templates-unique``: the lower bound attained only in the box makes x* the only
global minimiser; real certificates check, and tampered ones are refused (bcast/kernel/rules_c3_unique.py)."""
import copy

import pytest

from bcast.kernel import Rejected, Session, check_bundle
from bcast.theory.conditions import CONDITIONS
from bcast.theory.conditions.decide_bench import grid_targets
from bcast.theory.tasks import task_from_expression

#: Each term at its lower bound only at x = p: sqrt(1 + |y|^2) >= 1 with equality only at y = 0 (sqrt strictly
#: increasing), the quartic pairs >= 0; J's only global minimiser is x = p (Hessian I there).
PAIRS = "sum(i, sqrt(1 + norm2(x_i - p_i))) + sum(i<j, (x_i_1 - x_j_1 - (p_i_1 - p_j_1))**4)"
#: The same kind written out at N = 2 (targets (0, 0) and (1, 2)): J read as written, term by term.
WRITTEN = "sqrt(1 + x_1_1**2 + x_1_2**2) + sqrt(1 + (x_2_1 - 1)**2 + (x_2_2 - 2)**2) + (x_1_1 - x_2_1 + 1)**4"
TARGETS = [[0, 0], [1, 2], [-1, 3], [2, 2]]


def _bundle(text, N, rule):
    targets = TARGETS[:N] if "p_i" in text else None
    verdict = CONDITIONS["C3"].run({"task": task_from_expression(text, N=N, n=2, targets=targets), "box": None})
    assert verdict.verdict == "holds", verdict.detail[:300]
    assert any(p["rule"] == rule for p in verdict.certificate["proofs"])
    return verdict.certificate


@pytest.fixture(scope="module")
def expanded():
    return _bundle(WRITTEN, 2, "c3.global-unique")


@pytest.fixture(scope="module")
def per_template():
    return _bundle(PAIRS, 4, "c3.templates-unique")


def _edited(bundle, rule, edit):
    bundle = copy.deepcopy(bundle)
    edit(next(p for p in bundle["proofs"] if p["rule"] == rule)["data"])
    return bundle


def _without(bundle, rule):
    bundle = copy.deepcopy(bundle)
    bundle["proofs"] = [p for p in bundle["proofs"] if p["rule"] != rule]
    return bundle


@pytest.mark.parametrize("which, rule", [("expanded", "c3.global-unique"), ("per_template", "c3.templates-unique")])
def test_unique_certificates_check_and_refuse_tampering(which, rule, request):
    bundle = request.getfixturevalue(which)
    conclusions = check_bundle(copy.deepcopy(bundle))
    assert any(c.part == "minimiser_global" and c.facts.get("unique") == "yes" for c in conclusions)
    with pytest.raises(Rejected, match="only one"):  # without the rule, x* is global but not shown the only one
        check_bundle(_without(bundle, rule))
    with pytest.raises(Rejected, match="not shown inside the box"):  # plain bounds say nothing of where
        check_bundle(_edited(bundle, rule, lambda d: d.pop("attaining")))
    with pytest.raises(Rejected, match="attaining must give"):
        check_bundle(_edited(bundle, rule, lambda d: d.update(attaining=d["attaining"][:1])))
    with pytest.raises(Rejected):  # a profile that is not the term's
        check_bundle(_edited(bundle, rule, lambda d: d["attaining"][0]["forms"][0].__setitem__(1, "1")))
    with pytest.raises(Rejected):  # z away from the box
        check_bundle(_edited(bundle, rule, lambda d: d.update(z=["5"] + d["z"][1:])))
    moved = copy.deepcopy(bundle)  # robot 1's well made a ring |y| = 1: its bound is reached outside the box too
    moved["task"]["J"] = bundle["task"]["J"].replace("sqrt(1 + x_1_1**2 + x_1_2**2)",
                                                     "sqrt(1 + (x_1_1**2 + x_1_2**2 - 1)**2)")
    moved["task"]["J"] = moved["task"]["J"].replace("sqrt(1 + norm2(x_i - p_i))", "sqrt(1 + (norm2(x_i - p_i) - 1)**2)")
    assert moved["task"]["J"] != bundle["task"]["J"]
    with pytest.raises(Rejected):
        check_bundle(moved)


def test_two_global_minimisers_are_never_called_unique():
    """(x^2 - 1)^2 + y^2: x* = (1, 0) is global (J >= 0 = J(x*)), and so is (-1, 0): the attaining set of the
    first term, read from its profile Q = x^2 - 1 (g = s^2 strictly convex: Q = 0), is x = +-1, not in the box."""
    J = "(x_1_1**2 - 1)**2 + x_1_2**2"
    session = Session({"condition": "C3", "task": {"J": J, "N": 1, "n": 2, "targets": None, "box": None}})
    box = {"centre": ["1", "0"], "radius": "1/100", "Y": [["1/8", "0"], ["0", "1/2"]]}
    assert session.prove("c3.krawczyk", box) is not None
    assert session.prove("c3.global-nonnegative", {**box, "z": ["1", "0"]}) is not None
    profile = {"method": "quadratic", "q0": "-1", "forms": [[["1", "0"], "0", "1"]]}
    assert session.prove("c3.global-unique", {**box, "z": ["1", "0"]}) is None
    assert session.prove("c3.global-unique", {**box, "z": ["1", "0"], "attaining": [profile, None]}) is None
    assert session.verdict is None


def test_the_several_minimisers_loophole_stays_closed():
    """x^2 (max(0, x - 3)^3 + max(0, 2 - x)^3) is 0 on [2, 3] too: no attaining set of it lies in the box at 0."""
    J = "x_1_1**2*(max(0, x_1_1 - 3)**3 + max(0, 2 - x_1_1)**3)"
    session = Session({"condition": "C3", "task": {"J": J, "N": 1, "n": 1, "targets": None, "box": None}})
    box = {"centre": ["0"], "radius": "1/100", "Y": [["1/16"]]}
    assert session.prove("c3.krawczyk", box) is not None
    data = {**box, "z": ["0"], "covers": [[0, "0", None, None]]}
    assert session.prove("c3.global-nonnegative", data) is not None
    assert session.prove("c3.global-unique", data) is None
    assert session.verdict is None


def test_unique_works_on_one_robots_part():
    """J = sum_i F(x_i - p_i) (c3.templates-separable): F's own proofs include c3.global-unique."""
    J = "sum(i, sqrt(1 + norm2(x_i - p_i)) + (x_i_1 - p_i_1 - (x_i_2 - p_i_2))**4)"
    task = task_from_expression(J, N=100, n=2, targets=grid_targets(100))
    verdict = CONDITIONS["C3"].run({"task": task, "box": None})
    assert verdict.verdict == "holds", verdict.detail[:300]
    outer = next(p for p in verdict.certificate["proofs"] if p["rule"] == "c3.templates-separable")
    assert any(p["rule"] == "c3.global-unique" for p in outer["data"]["proofs"])
    check_bundle(copy.deepcopy(verdict.certificate))
    tampered = copy.deepcopy(verdict.certificate)
    inner = next(p for p in next(p for p in tampered["proofs"] if p["rule"] == "c3.templates-separable")["data"]
                 ["proofs"] if p["rule"] == "c3.global-unique")
    inner["data"].pop("attaining")
    with pytest.raises(Rejected):
        check_bundle(tampered)
