"""C3 by Krawczyk boxes and the global sub-checks (issue 19): certificates from the pipeline, and tampering."""
import copy

import pytest

from bcast.kernel import Rejected, Session, check_bundle
from bcast.theory.conditions import CONDITIONS
from bcast.theory.tasks import task_from_expression


def _certified(text, N=1, n=1, targets=None):
    verdict = CONDITIONS["C3"].run({"task": task_from_expression(text, N=N, n=n, targets=targets), "box": None})
    return verdict, verdict.certificate


def _proof(bundle, rule):
    return next(p for p in bundle["proofs"] if p["rule"] == rule)


ROSENBROCK = "(1-x_1_1)**2 + 100*(x_1_2-x_1_1**2)**2"


@pytest.fixture(scope="module")
def rosenbrock():
    verdict, bundle = _certified(ROSENBROCK, n=2)
    assert verdict.verdict == "holds"
    return bundle


def test_rosenbrock_is_decided_by_a_box_and_a_sum_of_squares(rosenbrock):
    rules = {p["rule"] for p in rosenbrock["proofs"]}
    assert {"c3.krawczyk", "c3.global-nonnegative"} <= rules
    parts = {(c.part, c.verdict) for c in check_bundle(rosenbrock)}
    assert ("asymptotically_stable", "holds") in parts and ("minimiser_global", "holds") in parts


def _edit_all(bundle, rule, edit):
    bundle = copy.deepcopy(bundle)
    for proof in bundle["proofs"]:
        if proof["rule"] == rule or rule == "*":
            edit(proof["data"])
    return bundle


@pytest.mark.parametrize("edit", [
    lambda d: d.update(centre=["1.001", "1"]),                            # the box moved off the critical point
    lambda d: d.update(radius="1e-30"),                                   # a box narrowed below the centre's error
    lambda d: d.update(Y=[["0", "0"], ["0", "0"]]),                       # the preconditioner changed
    lambda d: d.update(Y=[[str(3 * float(v)) for v in row] for row in d.get("Y", [])]),
])
def test_tampered_krawczyk_boxes_are_rejected(rosenbrock, edit):
    with pytest.raises(Rejected):
        check_bundle(_edit_all(rosenbrock, "*", edit))


def test_a_minimiser_outside_the_box_is_rejected(rosenbrock):
    with pytest.raises(Rejected):
        check_bundle(_edit_all(rosenbrock, "c3.global-nonnegative", lambda d: d.update(z=["1", "2"])))


def test_the_global_proof_must_name_the_stable_box(rosenbrock):
    """A global sub-check about another box does not make C3 hold (core._same_minimiser)."""
    bundle = copy.deepcopy(rosenbrock)
    local = _proof(bundle, "c3.krawczyk")
    session = Session({k: v for k, v in bundle.items() if k not in ("proofs", "verdict")})
    moved = {**_proof(bundle, "c3.global-nonnegative")["data"], "radius": "1e-7"}
    assert session.prove("c3.krawczyk", local["data"]) is not None
    assert session.prove("c3.global-nonnegative", moved) is not None
    assert session.verdict is None
    with pytest.raises(Rejected):
        check_bundle({**session.bundle(), "verdict": "holds"})


def test_sublevel_certificate_and_a_lowered_level():
    """The expanded path's sublevel rule (the sum form takes the per-template rules, tests/test_templates.py)."""
    targets = [[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]]
    written_out = ("norm2(x_1 - p_1) + norm2(x_2 - p_2) + norm2(x_3 - p_3) + exp(-norm2(x_1 - x_2)) "
                   "+ exp(-norm2(x_1 - x_3)) + exp(-norm2(x_2 - x_3))")
    verdict, bundle = _certified(written_out, N=3, n=2, targets=targets)
    assert verdict.verdict == "holds"
    assert "c3.global-sublevel" in {p["rule"] for p in bundle["proofs"]}
    check_bundle(bundle)
    with pytest.raises(Rejected):
        check_bundle(_edit_all(bundle, "c3.global-sublevel", lambda d: d.update(level="0")))


def test_convexity_certificate_and_a_nonconvex_profile():
    verdict, bundle = _certified("exp(-x_1_1) + x_1_1 + x_1_2**2 + (x_1_1 - x_1_2)**2", n=2)  # no part alone
    assert verdict.verdict == "holds" and "c3.global-convex" in {p["rule"] for p in bundle["proofs"]}
    check_bundle(bundle)
    # x^2/(1+x^2) is not convex: g = s/(1+s) has g'' < 0, the rule must refuse it
    session = Session({"condition": "C3", "task": {"J": "x_1_1**2/(1+x_1_1**2)", "N": 1, "n": 1, "targets": None,
                                                   "box": None}})
    box = {"centre": ["0"], "radius": "1e-9", "Y": [["1/2"]]}
    assert session.prove("c3.krawczyk", box) is not None
    concave = {"method": "quadratic", "q0": "0", "forms": [[["1"], "0", "1"]]}
    assert session.prove("c3.global-convex", {**box, "methods": [concave]}) is None


@pytest.mark.parametrize("text, data", [
    ("exp(-x_1_1**2)", {"point": ["0"], "direction": ["1"]}),
    ("log(1+exp(x_1_1))", {"point": ["0"], "direction": ["-1"]}),
])
def test_no_minimiser_certificates(text, data):
    verdict, bundle = _certified(text)
    assert verdict.verdict == "fails"
    check_bundle(bundle)
    session = Session({"condition": "C3", "task": bundle["task"]})
    assert session.prove("c3.no-minimiser", data) is not None
    flipped = {**data, "direction": ["-1" if data["direction"][0] == "1" else "1"]}
    if text.startswith("log"):  # softplus grows to the right: no decay there
        assert session.prove("c3.no-minimiser", flipped) is None


def test_no_minimiser_needs_a_positive_cost():
    session = Session({"condition": "C3", "task": {"J": "exp(-x_1_1**2) - 1", "N": 1, "n": 1, "targets": None,
                                                   "box": None}})
    assert session.prove("c3.no-minimiser", {"point": ["0"], "direction": ["1"]}) is None


def test_branch_and_bound_where_convexity_fails():
    """Three crowded robots on a line: not convex on the sublevel box, but a bisection of it excludes
    every other critical point; without the tree the one leaf (the whole box) is refused."""
    verdict, bundle = _certified("sum(i, norm2(x_i - p_i)) + sum(i<j, exp(-norm2(x_i - x_j)))", N=3, n=1,
                                 targets=[[0.0], [0.5], [1.5]])
    assert verdict.verdict == "holds"
    assert "c3.global-branch-bound" in {p["rule"] for p in bundle["proofs"]}
    check_bundle(bundle)
    with pytest.raises(Rejected):
        check_bundle(_edit_all(bundle, "c3.global-branch-bound", lambda d: d.update(tree=None)))
    with pytest.raises(Rejected):
        check_bundle(_edit_all(bundle, "c3.global-branch-bound", lambda d: d.update(level="0.1")))


# ---------------------------------------------------------------- minimisers in Q + Q pi (periodic tasks)


@pytest.fixture(scope="module")
def periodic():
    """sin(x) + y^2 (the pipeline decides it part by part; here its proofs as the whole-J proposer makes them):
    a Krawczyk box at (3 pi / 2, 0) and J >= -1 = J(z) there, z in Q + Q pi."""
    from bcast.theory.conditions.propose_c3 import propose_c3
    from bcast.theory.verdicts import Verdict

    task = task_from_expression("sin(x_1_1) + x_1_2**2", N=1, n=2)
    session = Session({"condition": "C3", "task": {**task.written(), "box": None}})
    propose_c3(session, task, Verdict("C3", "unknown", "search", "", data={"best_points": [[-1.0, [4.71, 0.0]]]}))
    return {**session.base, "verdict": "holds", "proofs": session.proofs}  # read with partial=True


def test_a_periodic_minimiser_is_certified_exactly_in_q_pi(periodic):
    """sin(x) >= -1 = sin(3 pi / 2): J(z) is evaluated exactly in Q[pi], never as a ball."""
    data = _proof(periodic, "c3.global-nonnegative")["data"]
    assert data["z_pi"] == [["0", "3/2"], ["0", "0"]]
    parts = {(c.part, c.verdict) for c in check_bundle(periodic, partial=True)}
    assert ("minimiser_global", "holds") in parts  # a global minimiser: one of infinitely many


@pytest.mark.parametrize("z_pi", [
    [["0", "1/2"], ["0", "0"]],      # sin(pi/2) = 1: the lower bound -1 does not reach it (and it is off the box)
    [["0", "3/2"], ["1/1000", "0"]],  # off the box
    [["1/10", "3/2"], ["0", "0"]],    # off the box, and sin(1/10 + 3 pi / 2) is not exact in Q[pi]
    [["0", "3/2"]],                   # one coordinate missing
    [["0", "3/2", "1"], ["0", "0"]],  # not a pair
])
def test_a_moved_or_malformed_q_pi_point_is_rejected(periodic, z_pi):
    with pytest.raises(Rejected):
        check_bundle(_edit_all(periodic, "c3.global-nonnegative", lambda d: d.update(z_pi=z_pi)), partial=True)


def test_q_pi_values_are_exact_and_their_signs_certain():
    from flint import fmpq_poly

    from bcast.kernel import pi_values, syntax
    from bcast.kernel.reals import NotCertain

    tree = syntax.parse("cos(x_1_1) + x_1_1**2 / 4 - 3", robots=(1, 1))
    value = pi_values.value_at(tree.root, {"x_1_1": fmpq_poly([0, 2])})  # cos(2 pi) + pi^2 - 3
    assert value == fmpq_poly([-2, 0, 1])
    assert pi_values.sign(value) == 1 and pi_values.sign(value - value) == 0
    assert pi_values.sign(fmpq_poly([-355, 113])) == -1  # 113 pi < 355 by 3e-5
    with pytest.raises(NotCertain):
        pi_values.value_at(syntax.parse("exp(x_1_1)", robots=(1, 1)).root, {"x_1_1": fmpq_poly([0, 1])})
