"""Issue 26: the kernel's per-template rules (C1, C3) and the sum form against its expansion.

Real certificates from the pipeline on structured tasks (sums over robots and pairs), tampered with
number by number and required to be rejected; the per-template reading refuses what it cannot read;
the sum form and the same task written out term by term get the same verdicts, the same conclusions
and the same omega_0; at swarm size the expanded tree and the sympy J are never built.
"""
import copy
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings

import bcast
from bcast.kernel import Rejected, Session, check_bundle, syntax, verify
from bcast.kernel.templates import written
from bcast.testing import strategies as S
from bcast.theory.conditions import CONDITIONS
from bcast.theory.conditions.decide_bench import written_out
from bcast.theory.tasks import task_from_expression
from bcast.theory.tasks.base import circle_targets

PAIRWISE = "sum(i, norm2(x_i - p_i)) + sum(i<j, exp(-norm2(x_i - x_j)))"
FORMATION = "sum(i<j, norm2(x_i - x_j - (p_i - p_j))) + norm2(x_1 - p_1)"
UNANCHORED = "sum(i<j, norm2(x_i - x_j - (p_i - p_j)))"
HUBER = "sum(i, sqrt(1 + norm2(x_i - p_i)))"


def circle(N, spacing=6.0):
    """N targets in the plane, ``spacing`` apart on a circle (the issue's layout), to 6 decimals."""
    return np.round(circle_targets(N, spacing), 6)


def _task(text, N, targets=None):
    return task_from_expression(text, N=N, n=2, targets=circle(N) if targets is None else targets)


def _run(task, name):
    return CONDITIONS[name].run({"task": task, "box": None})


def _rules(verdict):
    return {p["rule"] for p in verdict.certificate["proofs"]}


def _parts(verdict):
    return {(c.part, c.verdict) for c in check_bundle(copy.deepcopy(verdict.certificate))}


def _edit(bundle, rule, edit):
    bundle = copy.deepcopy(bundle)
    for proof in bundle["proofs"]:
        if proof["rule"] == rule:
            edit(proof["data"])
    return bundle


def _session(bundle):
    return Session({k: v for k, v in bundle.items() if k not in ("proofs", "verdict")})


@pytest.fixture(scope="module")
def pairwise():
    task = _task(PAIRWISE, 6)
    return {name: _run(task, name) for name in ("C1", "C3")}


@pytest.fixture(scope="module")
def huber():
    return _run(_task(HUBER, 5), "C3")


# ------------------------------------------------------------------ certificates of the pipeline


def test_the_pairwise_task_is_decided_per_template(pairwise):
    assert pairwise["C1"].verdict == "holds" and _rules(pairwise["C1"]) == {"c1.templates"}
    assert pairwise["C3"].verdict == "holds"
    assert _rules(pairwise["C3"]) == {"c3.templates-region", "c3.templates-sublevel"}
    assert {("asymptotically_stable", "holds"), ("minimiser_global", "holds")} <= _parts(pairwise["C3"])


@pytest.mark.parametrize("edit", [
    lambda d: d["methods"].__setitem__(2, {"method": "polynomial"}),        # exp(-Q) is not a quadratic polynomial
    lambda d: d["methods"][2]["forms"][0].__setitem__(2, "2"),               # another quadratic form
    lambda d: d["methods"][2]["forms"][0].__setitem__(0, ["1", "1", "0", "0"]),  # exp's argument is not a
                                                                                   # polynomial in that Q
    lambda d: d.update(omega_0="10"),                                        # below the row-sum bound
    lambda d: d["methods"].pop(),                                            # a method missing
])
def test_tampered_c1_templates_are_rejected(pairwise, edit):
    with pytest.raises(Rejected):
        check_bundle(_edit(pairwise["C1"].certificate, "c1.templates", edit))


def test_a_c1_statement_that_claims_a_smaller_omega_is_rejected(pairwise):
    bundle = copy.deepcopy(pairwise["C1"].certificate)
    proof = bundle["proofs"][0]
    proof["statement"] = proof["statement"].replace(proof["statement"].split("<= ")[1].split(" ")[0], "1")
    with pytest.raises(Rejected):
        check_bundle(bundle)


def _moved(data, by):
    data["centre"] = [repr(float(v) + by) for v in data["centre"]]


@pytest.mark.parametrize("rule, edit", [
    ("*", lambda d: _moved(d, 0.5)),                             # the gradient at the centre is no longer small
    ("*", lambda d: d.update(radius="1e-30")),                   # a box narrower than the centre's error
    ("*", lambda d: d.update(radius="40")),                      # robots meet: not strongly convex on the box
    ("c3.templates-sublevel", lambda d: d.update(level="0")),     # below J(c)
    ("c3.templates-sublevel", lambda d: d.update(level="5")),     # the sublevel box leaves the box
    ("*", lambda d: d["centre"].pop()),                          # a coordinate missing
])
def test_tampered_regions_and_sublevels_are_rejected(pairwise, rule, edit):
    bundle = copy.deepcopy(pairwise["C3"].certificate)
    for proof in bundle["proofs"]:
        if rule in ("*", proof["rule"]):
            edit(proof["data"])
    with pytest.raises(Rejected):
        check_bundle(bundle)


def test_the_global_proof_must_name_the_same_box(pairwise):
    bundle = pairwise["C3"].certificate
    session = _session(bundle)
    local = next(p for p in bundle["proofs"] if p["rule"] == "c3.templates-region")["data"]
    other = next(p for p in bundle["proofs"] if p["rule"] == "c3.templates-sublevel")["data"]
    assert session.prove("c3.templates-region", local) is not None
    assert session.prove("c3.templates-sublevel", {**other, "radius": repr(2 * float(other["radius"]))}) is not None
    assert session.verdict is None
    with pytest.raises(Rejected):
        check_bundle({**session.bundle(), "verdict": "holds"})


def test_pseudo_huber_is_decided_by_one_robots_part(huber):
    """sum_i F(x_i - p_i): C3 of F = sqrt(1 + |y|^2) (one robot, n = 2) decides J's, whatever N."""
    assert huber.verdict == "holds"
    assert _rules(huber) == {"c3.templates-separable"}
    proof = next(p for p in huber.certificate["proofs"] if p["rule"] == "c3.templates-separable")
    assert {q["rule"] for q in proof["data"]["proofs"]}  # proofs about F, of F's own rules
    assert "the only one" in huber.detail


@pytest.mark.parametrize("edit", [
    lambda d: d.update(proofs=[]),                                                   # no proof about F
    lambda d: d["proofs"][0].update(statement=d["proofs"][0]["statement"] + " "),    # F's statement changed
    lambda d: d["proofs"][0].update(proves=[["asymptotically_stable", "fails"]]),    # F's claim changed
])
def test_tampered_separable_proofs_are_rejected(huber, edit):
    with pytest.raises(Rejected):
        check_bundle(_edit(huber.certificate, "c3.templates-separable", edit))


@pytest.mark.parametrize("text", [PAIRWISE, "sum(i, norm2(x_i - p_i)) + norm2(x_1 - p_1)",
                                  "sum(i, norm2(x_i - p_i)) + sum(i, x_i_1**2)"])
def test_a_separable_proof_is_refused_where_the_robots_parts_differ(huber, text):
    """Pairs, a plain term with variables, and templates moved by the targets beside one that is not."""
    bundle = copy.deepcopy(huber.certificate)
    bundle["task"]["J"] = text
    with pytest.raises(Rejected):
        check_bundle(bundle)


def test_a_ring_per_robot_fails_by_one_robots_part():
    verdict = _run(_task("sum(i, (norm2(x_i - p_i) - 4)**2)", 50), "C3")
    assert verdict.verdict == "fails" and _rules(verdict) == {"c3.templates-separable"}
    inner = next(p for p in verdict.certificate["proofs"] if p["rule"] == "c3.templates-separable")["data"]["proofs"]
    failing = {tuple(pair) for q in inner for pair in q["proves"] if pair[1] == "fails"}
    assert _parts(verdict) == failing  # a circle of minimisers per robot: F's failing part, said of J


def test_the_anchored_formation_is_an_exact_quadratic():
    verdict = _run(_task(FORMATION, 5), "C3")
    assert verdict.verdict == "holds" and _rules(verdict) == {"c3.templates-quadratic"}
    proof = verdict.certificate["proofs"][0]
    assert "at the targets p" in proof["statement"]
    for edit in (lambda d: d["x_star"].__setitem__(0, "1"),                 # not critical
                 lambda d: d.update(order=[0, 0, 1, 2, 3])):                # not a permutation
        with pytest.raises(Rejected):
            check_bundle(_edit(verdict.certificate, "c3.templates-quadratic", edit))


def test_the_unanchored_formation_fails_by_a_joint_translation():
    verdict = _run(_task(UNANCHORED, 5), "C3")
    assert verdict.verdict == "fails" and _rules(verdict) == {"c3.templates-translation"}
    assert ("asymptotically_stable", "fails") in _parts(verdict)
    bundle = verdict.certificate
    session = _session(bundle)
    assert session.prove("c3.templates-quadratic", {"x_star": [str(v) for row in circle(5) for v in row]}) is None
    assert "not positive definite" in session.rejections[-1][1]
    for u in (["0", "0"], ["1"], ["x", "0"]):
        with pytest.raises(Rejected):
            check_bundle(_edit(bundle, "c3.templates-translation", lambda d: d.update(translation=u)))


@pytest.mark.parametrize("text", [FORMATION, PAIRWISE, HUBER, "sum(i, norm2(x_i)) + sum(i<j, x_i_1 * x_j_2)"])
def test_what_a_translation_changes_is_never_invariant(text):
    session = Session({"condition": "C3", "task": {"J": text, "N": 4, "n": 2, "box": None,
                                                   "targets": [[str(v) for v in row] for row in circle(4)]}})
    assert session.prove("c3.templates-translation", {"translation": ["1", "0"]}) is None


# ------------------------------------------------------------------ the per-template reading


def _reading(text, N=3, n=2, targets=True):
    rows = [[str(v) for v in row] for row in circle(N)] if targets else None
    return written(Session({"condition": "C1", "task": {"J": text, "N": N, "n": n, "targets": rows,
                                                        "box": None}}).ctx)


def test_the_written_sum_is_read_per_template():
    w = _reading("2*sum(i<j, exp(-norm2(x_i - x_j)) - norm2(x_i)) + sum(i, norm2(x_i - p_i))/4 - x_1_1")
    shape = [(str(t.weight), None if t.index is None else t.index.kind, t.invariant, t.shifted) for t in w.terms]
    assert shape == [("2", "pairs", True, False), ("-2", "pairs", True, False), ("-2", "pairs", True, False),
                     ("1/4", "robots", True, True), ("1/4", "robots", True, True), ("-1", None, True, False)]
    assert [w.count(t) for t in w.terms] == [3, 3, 3, 3, 3, 1]
    # robot r is the first of N - r pairs and the second of r - 1
    assert [[w.appearances(w.terms[0], r, k) for k in (1, 2)] for r in (1, 2, 3)] == [[2, 0], [1, 1], [0, 2]]


def test_targets_that_do_not_translate_make_instances_of_their_own():
    w = _reading("sum(i, p_i_1 * x_i_1**2)")
    (term,) = w.terms
    assert not term.invariant and term.node is None
    values = [next(iter(i.node.walk())) for i in w.instances(term)]
    assert len(values) == 3
    session = _session({"kernel": 1, "condition": "C1", "task": {
        "J": "sum(i, p_i_1 * x_i_1**2)", "N": 3, "n": 2, "targets": [["1", "0"], ["-2", "0"], ["3", "0"]],
        "box": None}})
    (_, bounded) = session.prove("c1.templates", {"methods": [{"method": "polynomial"}]})
    assert bounded.facts["omega_0"] == "6"  # |2 p_i| at p = 3, not at the first robot's p = 1


@pytest.mark.parametrize("text", [
    "sum(i, norm2(x_i - x_1))",          # a fixed robot inside a template
    "sum(i, sum(j, x_i_1 * x_j_1))",     # a nested sum
    "exp(sum(i, x_i_1))",                # a sum under a function
    "prod(i, x_i_1)",                    # a product over robots
])
def test_what_is_not_a_template_is_refused(text):
    with pytest.raises(Rejected):
        _reading(text, targets=False)


# ------------------------------------------------------------------ the sum form and its expansion


def _decided(task):
    out = {}
    for name in ("C1", "C3"):
        verdict = _run(task, name)
        out[name] = (verdict.verdict, verdict.data.get("omega_0"),
                     frozenset(_parts(verdict)) if verdict.certificate and verdict.verdict != "unknown" else None)
    return out


def _shown(parts):
    """The conclusions, without the sub-checks a local rule adds (critical_point_in_box / critical_points_found)."""
    return None if parts is None else {(p, v) for p, v in parts if p in ("asymptotically_stable", "minimiser_global",
                                                                          "twice_differentiable", "hessian_bounded")}


@pytest.mark.parametrize("N", [2, 3, 4, 10, 20])
def test_the_pairwise_sum_and_its_written_out_text_agree(N):
    """N = 20: the issue's text written out term by term (about 11,000 characters here), as a script would."""
    targets = circle(N)
    summed = _decided(_task(PAIRWISE, N, targets))
    expanded = _decided(task_from_expression(written_out(targets), N=N, n=2))
    assert {k: v[0] for k, v in summed.items()} == {k: v[0] for k, v in expanded.items()} == {"C1": "holds",
                                                                                                 "C3": "holds"}
    assert summed["C1"][1] == expanded["C1"][1]  # the same omega_0: the same bound per term, counted alike
    assert {k: _shown(v[2]) for k, v in summed.items()} == {k: _shown(v[2]) for k, v in expanded.items()}


@pytest.mark.parametrize("text, truth, N", [(text, truth, N) for text, truth in (
    (FORMATION, ("holds", "holds")), (UNANCHORED, ("holds", "fails")), (HUBER, ("holds", "holds"))) for N in (2, 4)]
    + [(HUBER, ("holds", "holds"), 10)])
def test_sum_forms_and_their_expansions_agree(text, truth, N):
    from bcast.theory.conditions.why import node_text

    task = _task(text, N)
    exact = [[Fraction(v) for v in row] for row in task.written()["targets"]]  # the decimals the kernel reads
    expanded_text = node_text(syntax.parse(text, robots=(N, 2), targets=exact).root, limit=10**6)
    summed = _decided(task)
    expanded = _decided(task_from_expression(expanded_text, N=N, n=2))
    assert (summed["C1"][0], summed["C3"][0]) == (expanded["C1"][0], expanded["C3"][0]) == truth
    assert _shown(summed["C3"][2]) == _shown(expanded["C3"][2])


# ------------------------------------------------------------------ at swarm size: nothing expanded


def test_a_swarm_sized_check_builds_neither_the_expansion_nor_the_sympy_j():
    task = _task(UNANCHORED, 150)  # 11,175 pairs: the expansion would be refused
    c1, c3 = _run(task, "C1"), _run(task, "C3")
    assert (c1.verdict, c3.verdict) == ("holds", "fails")
    assert "expr" not in task.__dict__
    tree = syntax.parse(task.written()["J"], robots=(150, 2),
                        targets=[[Fraction(v) for v in row] for row in task.written()["targets"]])
    assert tree._root is None  # the kernel read the sums per template


def test_c1_at_ten_thousand_coordinates_counts_the_pairs_without_visiting_them():
    """12.5 million pairs: one bound per template, each robot in N - 1 of them (omega_0 grows with N)."""
    N = 5000
    verdict = _run(_task(PAIRWISE, N), "C1")
    assert verdict.verdict == "holds" and _rules(verdict) == {"c1.templates"}
    small = _run(_task(PAIRWISE, 50), "C1").data["omega_0"]
    assert verdict.data["omega_0"] == pytest.approx(2 + (small - 2) * (N - 1) / 49, rel=1e-12)


def test_a_structured_report_verifies_with_the_kernel_alone():
    report = bcast.check(PAIRWISE, N=8, n=2, targets=circle(8)).to_dict()
    findings = verify(report)
    assert findings and all(f.ok for f in findings), [f for f in findings if not f.ok]
    assert {"C1", "C3"} <= {f.where for f in findings}


# ------------------------------------------------------------------ failures located in one robot's templates

KINKS = ["sum(i, abs(x_i_2 - p_i_2))", "sum(i, max(p_i_1 - x_i_1, 0)**2)", "sum(i, norm(x_i - p_i)) + sum(i<j, "
         "exp(-norm2(x_i - x_j)))"]
CIRCLES = "sum(i, (norm2(x_i - p_i) - 4)**2)"


@pytest.mark.parametrize("text", KINKS)
@pytest.mark.parametrize("N", [4, 40])
def test_a_kink_inside_a_sum_fails_c1_with_the_robot_named(text, N):
    verdict = _run(_task(text, N), "C1")
    assert verdict.verdict == "fails", verdict.detail[:300]
    assert _rules(verdict) == {"c1.template-kink"}
    assert ("twice_differentiable", "fails") in _parts(verdict)
    if N == 40:
        assert "the other robots at the certificate's point" in verdict.detail


@pytest.fixture(scope="module")
def kink():
    return _run(_task(KINKS[1], 6), "C1").certificate


@pytest.mark.parametrize("edit", [
    lambda d: d["point"].__setitem__(0, repr(float(d["point"][0]) + 0.5)),   # robot 1 moved off its kink
    lambda d: d.update(direction=["0", "1"]),                               # along the coordinate without a kink
    lambda d: d.update(direction=["0", "0"]),
    lambda d: d.update(robot=7),                                            # no such robot
])
def test_tampered_kinks_are_rejected(kink, edit):
    with pytest.raises(Rejected):
        check_bundle(_edit(kink, "c1.template-kink", edit))


def test_a_kink_that_another_term_cancels_is_rejected():
    """abs(u) - abs(u) is C^2 (it is 0): the instances touching the robot are summed, not judged alone."""
    text = "sum(i, abs(x_i_1 - p_i_1)) - sum(i, abs(x_i_1 - p_i_1))"
    session = Session({"condition": "C1", "task": {"J": text, "N": 3, "n": 2, "box": None,
                                                   "targets": [[str(v) for v in row] for row in circle(3)]}})
    point = [str(v) for row in circle(3) for v in row]
    assert session.prove("c1.template-kink", {"robot": 1, "point": point, "direction": ["1", "0"]}) is None


@pytest.mark.parametrize("N", [4, 60])
def test_circles_per_robot_fail_c1_by_growth_and_c3_by_one_robots_part(N):
    task = _task(CIRCLES, N)
    c1, c3 = _run(task, "C1"), _run(task, "C3")
    assert (c1.verdict, c3.verdict) == ("fails", "fails")
    assert _rules(c1) == {"c1.template-growth"} and ("hessian_bounded", "fails") in _parts(c1)
    assert _rules(c3) == {"c3.templates-separable"}  # F = (|y|^2 - 4)^2: a circle of global minimisers


def _rotation_session(N):
    """A session on the circles per robot with robot 1 turned about its target proposed (the search's point: every
    robot on its circle)."""
    from bcast.theory.conditions.structured import reading, session_for
    from bcast.theory.conditions.templates_fails import propose_template_rotation

    task = _task(CIRCLES, N)
    s = session_for("C3", task)
    z = (np.asarray(task.targets, float) + [2.0, 0.0]).ravel()
    assert propose_template_rotation(s, reading(s), z)
    return s


@pytest.mark.parametrize("N", [4, 60])
def test_circles_per_robot_fail_c3_by_a_rotation_too(N):
    s = _rotation_session(N)
    assert s.verdict == "fails" and "circle of global minimisers" in s.proofs[-1]["statement"]
    assert ("asymptotically_stable", "fails") in {(c.part, c.verdict) for c in check_bundle(s.bundle())}


@pytest.fixture(scope="module")
def rotation():
    s = _rotation_session(5)
    return next(p for p in s.proofs if p["rule"] == "c3.template-rotation"), s.bundle()


@pytest.mark.parametrize("edit", [
    lambda d: d.update(centre=[str(Fraction(d["centre"][0]) + 1), d["centre"][1]]),  # not the robot's centre
    lambda d: d.update(z=[repr(float(v) + 3) for v in d["z"]]),                    # J(z) above J at the centre
    lambda d: d.update(plane=[1, 1]),
    lambda d: d.update(plane=[1, 3]),
])
def test_tampered_rotations_are_rejected(rotation, edit):
    proof, bundle = rotation
    session = _session(bundle)
    data = copy.deepcopy(proof["data"])
    edit(data)
    assert session.prove("c3.template-rotation", data) is None


def test_a_rotation_is_refused_where_a_pair_term_breaks_it():
    """Robot 1 turning about its target changes its distance to the others: the pairwise task is not invariant."""
    text = CIRCLES + " + sum(i<j, exp(-norm2(x_i - x_j)))"
    session = Session({"condition": "C3", "task": {"J": text, "N": 3, "n": 2, "box": None,
                                                   "targets": [[str(v) for v in row] for row in circle(3)]}})
    z = [repr(float(v) + (2 if k % 2 == 0 else 0)) for k, v in enumerate(v for row in circle(3) for v in row)]
    data = {"robot": 1, "plane": [1, 2], "centre": [str(circle(3)[0][0]), str(circle(3)[0][1])], "z": z}
    assert session.prove("c3.template-rotation", data) is None
    assert "changes when robot 1 turns" in session.rejections[-1][1]


def test_growth_needs_a_polynomial_j_and_a_growing_entry():
    targets = [[str(v) for v in row] for row in circle(3)]
    point = [v for row in targets for v in row]
    data = {"robot": 1, "point": point, "direction": ["1", "0"], "entry": [1, 1]}
    for text in ("sum(i, norm2(x_i - p_i))", "sum(i, exp(x_i_1))", CIRCLES):
        session = Session({"condition": "C1", "task": {"J": text, "N": 3, "n": 2, "box": None, "targets": targets}})
        assert (session.prove("c1.template-growth", data) is not None) == (text == CIRCLES)


@settings(max_examples=8, deadline=None)
@given(S.template_sums())
def test_random_template_sums_agree_with_their_written_out_text_and_the_truth(case):
    text, written, N, targets, c1, c3 = case
    summed = {name: _run(task_from_expression(text, N=N, n=1, targets=targets), name) for name in ("C1", "C3")}
    expanded = {name: _run(task_from_expression(written, N=N, n=1), name) for name in ("C1", "C3")}
    for got in (summed, expanded):
        assert got["C1"].verdict == c1, (text, got["C1"].detail[:300])  # bounded or growing: always decided
        assert got["C3"].verdict in (c3, "unknown"), (text, got["C3"].detail[:300])
        for verdict in got.values():
            if verdict.verdict != "unknown":
                assert check_bundle(copy.deepcopy(verdict.certificate))


def test_a_quadratic_that_is_not_a_kronecker_product_takes_the_full_elimination():
    """(x_i_1 - x_j_2)^2 couples different coordinates: H is not A (x) I_n, so its own LDL^T decides."""
    from bcast.kernel.rules_templates_c3 import assemble, kronecker

    text = "sum(i, norm2(x_i - p_i)) + sum(i<j, (x_i_1 - x_j_2)**2)"
    verdict = _run(_task(text, 4), "C3")
    assert verdict.verdict == "holds" and _rules(verdict) == {"c3.templates-quadratic"}
    session = _session(verdict.certificate)
    H, _ = assemble(session.ctx, [0] * 8)
    assert kronecker(H, 4, 2)[1] == 8  # the 8 x 8 H, not a 4 x 4 A
    formation = _session(_run(_task(FORMATION, 4), "C3").certificate)
    H, _ = assemble(formation.ctx, [0] * 8)
    assert kronecker(H, 4, 2)[1] == 4
    with pytest.raises(Rejected):
        check_bundle(_edit(verdict.certificate, "c3.templates-quadratic",
                           lambda d: d["x_star"].__setitem__(3, str(Fraction(d["x_star"][3]) + Fraction(1, 10**9)))))
