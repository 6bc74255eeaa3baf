"""Issue 19: users' smooth tasks decided with certificates (C1, C3), at 1, 4 and 10 robots, never wrongly."""
import copy

import pytest
from hypothesis import given, settings

from bcast.kernel import check_bundle, verify
from bcast.testing import strategies as S
from bcast.theory.conditions import CONDITIONS
from bcast.theory.conditions.decide_bench import KINDS, kind_task, pairwise_task, time_pairwise, written_out
from bcast.theory.tasks import make_task, task_from_expression

#: Where bcast is known to stay undecided (the truth is given in KINDS): none since issue 27
#: (sin(x^2)'s global minima, at irrational points, by c3.periodic-composition).
UNDECIDED = set()


def _decide(task):
    return {name: CONDITIONS[name].run({"task": task, "box": None}) for name in ("C1", "C3")}


def _certified(verdict):
    bundle = copy.deepcopy(verdict.certificate)
    assert bundle is not None and bundle["verdict"] == verdict.verdict
    conclusions = check_bundle(bundle)
    return {(c.part, c.verdict) for c in conclusions}


@pytest.mark.parametrize("N", [1, 4])
@pytest.mark.parametrize("kind", KINDS, ids=[k.name for k in KINDS])
def test_each_kind_is_decided_with_a_certificate(kind, N):
    got = _decide(kind_task(kind, N))
    for name, truth in zip(("C1", "C3"), kind.truth):
        verdict = got[name].verdict
        expected = "unknown" if (kind.name, name) in UNDECIDED else truth
        assert verdict == expected, (kind.name, N, name, got[name].detail[:300])
        if verdict != "unknown":
            _certified(got[name])


def test_ten_robots_with_all_pairwise_terms():
    result = time_pairwise(10)
    assert (result["C1"], result["C3"]) == ("holds", "holds")


def test_the_report_verifies_with_the_kernel_alone():
    import bcast

    report = bcast.check(pairwise_task(4)).to_dict()
    findings = verify(report)
    assert findings and all(f.ok for f in findings), [f for f in findings if not f.ok]
    decided = {f.where for f in findings}
    assert {"C1", "C3"} <= decided


def test_the_rule_tree_of_c1():
    """Per written term on the written-out text; per template (its index set counted) on the sum form."""
    task = pairwise_task(4)
    expanded = task_from_expression(written_out(task.targets), N=4, n=2)
    why = _decide(expanded)["C1"].data["why"]
    assert why[0].startswith("omega_0 = ")
    assert any("6 terms like exp(-" in line and "quadratic profile" in line for line in why)
    assert any("polynomial of degree <= 2" in line for line in why)
    per_template = _decide(task)["C1"].data["why"]
    assert per_template[0].startswith(why[0].split(" ")[2].join(("omega_0 = ", " ")))  # the same bound
    assert any("sum over the 6 pairs i<j" in line and "quadratic profile" in line for line in per_template)


@pytest.mark.parametrize("shift", ["", " - 5", " + 2"])
def test_the_search_finds_minima_whatever_the_sign_of_j(shift):
    """A coverage-like cost with minimum J = 0 at (1, 0, -1, 0) (and shifted below 0): found and certified."""
    task = task_from_expression("sum(j, prod(i, norm2(x_i - p_j)))" + shift, N=2, n=2, targets=[[1, 0], [-1, 0]])
    verdict = _decide(task)["C3"]
    assert verdict.verdict == "holds", verdict.detail[:300]
    assert {("asymptotically_stable", "holds"), ("minimiser_global", "holds")} <= _certified(verdict)


@pytest.mark.parametrize("family", ["role-assignment", "role-assignment-as-printed"])
def test_role_assignment_says_which_step_blocks_c3(family):
    verdict = _decide(make_task(family, N=2, n=1))["C3"]
    assert verdict.verdict == "unknown"
    assert "blocked at the" in verdict.detail or "global part not proven" in verdict.detail
    assert "What would settle it" in verdict.detail


@settings(max_examples=8, deadline=None)
@given(S.smooth_sums())
def test_random_sums_of_smooth_terms_are_never_decided_wrongly(case):
    text, N, c1, c3 = case
    got = _decide(task_from_expression(text, N=N, n=1))
    assert got["C1"].verdict == c1, (text, got["C1"].detail[:300])  # bounded or growing: always decided
    assert got["C3"].verdict in (c3, "unknown"), (text, got["C3"].detail[:300])
    for verdict in got.values():
        if verdict.verdict != "unknown":
            _certified(verdict)
