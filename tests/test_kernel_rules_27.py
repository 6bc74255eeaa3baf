"""Issue 27's kernel rules: real certificates check, and every kind of tampered data is rejected.

One certificate per rule, made by the pipeline (or, where the pipeline prefers another rule, by a
Session with the searcher's own proposal); then its numbers, its task or its statement are changed,
and the kernel must refuse each change.
"""
import copy

import pytest

import bcast
from bcast.kernel import Rejected, Session, check_bundle
from bcast.theory.conditions import CONDITIONS
from bcast.theory.tasks import task_from_expression


def _c3(text, N=1, n=1, targets=None):
    verdict = CONDITIONS["C3"].run({"task": task_from_expression(text, N=N, n=n, targets=targets), "box": None})
    assert verdict.certificate is not None, verdict.detail[:300]
    return verdict, verdict.certificate


def _proof(bundle, rule):
    return next(p for p in bundle["proofs"] if p["rule"] == rule)


def _edited(bundle, rule, edit):
    bundle = copy.deepcopy(bundle)
    edit(_proof(bundle, rule)["data"])
    return bundle


def _rejected(bundle, match=None):
    with pytest.raises(Rejected, match=match):
        check_bundle(bundle)


def _with_task(bundle, J):
    bundle = copy.deepcopy(bundle)
    bundle["task"]["J"] = J
    return bundle


# ------------------------------------------------------------------ one variable


def test_polynomial_line_wells_holes_and_falls():
    verdict, bundle = _c3("x_1_1**4 - 8*x_1_1**2")
    assert verdict.verdict == "holds" and _proof(bundle, "c3.polynomial-line")
    assert ("each_minimiser_stable", "holds") in {(c.part, c.verdict) for c in check_bundle(bundle)}
    _rejected(_with_task(bundle, "x_1_1**4 - 8*x_1_1**2 + x_1_1"))  # one global minimiser now: the claim differs
    _rejected(_with_task(bundle, "x_1_1**3 - 8*x_1_1**2"))          # unbounded below
    verdict, bundle = _c3("((x_1_1-1)**3-(x_1_1-1))/(x_1_1-1)")
    assert verdict.verdict == "fails"
    _rejected(_with_task(bundle, "((x_1_1-1)**3-(x_1_1-1))/(x_1_1-3)"), "divide")  # not an exact quotient
    _rejected(_with_task(bundle, "(x_1_1**3-4*x_1_1**2+4*x_1_1)/x_1_1"))  # the hole is away from the minimum


def test_line_cover_pieces_tails_and_periods():
    verdict, bundle = _c3("log((exp(2*x_1_1)+exp(-2*x_1_1))/2)")
    assert verdict.verdict == "holds" and _proof(bundle, "c3.line")
    _rejected(_edited(bundle, "c3.line", lambda d: d.update(cuts=[d["cuts"][0], d["cuts"][-1]])), "piece")
    _rejected(_edited(bundle, "c3.line", lambda d: d.update(cuts=list(reversed(d["cuts"])))), "increase")
    _rejected(_edited(bundle, "c3.line", lambda d: d.update(period=True)), "2 pi")
    verdict, bundle = _c3("sin(x_1_1) + cos(2*x_1_1)/2")
    assert verdict.verdict == "holds" and _proof(bundle, "c3.line")["data"]["period"]
    _rejected(_with_task(bundle, "sin(x_1_1) + cos(2*x_1_1)/2 + x_1_1/100"))  # not periodic


def test_monotone_j_fails_and_its_tampering():
    verdict, bundle = _c3("2*x_1_1 + cos(x_1_1)")
    assert verdict.verdict == "fails"
    _rejected(_with_task(bundle, "x_1_1**2/2 + cos(x_1_1)"))


def test_periodic_composition():
    verdict, bundle = _c3("sin(x_1_1**2)")
    assert verdict.verdict == "holds" and _proof(bundle, "c3.periodic-composition")
    _rejected(_with_task(bundle, "sin(x_1_1**2)*x_1_1"), "constant times")
    _rejected(_with_task(bundle, "sin(pi*x_1_1**2)"), "rational")


# ------------------------------------------------------------------ continua and forms


#: Invariant under rotations of (x_1_1, x_1_2) about 0, minimal on the circle r = 2, x_1_3 = 0; not one form's profile.
RING = "(x_1_1**2 + x_1_2**2 - 4)**2 + (x_1_1**2 + x_1_2**2)*x_1_3**2"


def test_flow_invariance_on_a_ring():
    verdict, bundle = _c3(RING, n=3)
    assert verdict.verdict == "fails" and _proof(bundle, "c3.flow-invariance")
    _rejected(_edited(bundle, "c3.flow-invariance", lambda d: d["fields"][0]["centre"][0].__setitem__(1, "1")),
              "changes along")
    _rejected(_edited(bundle, "c3.flow-invariance", lambda d: d.update(z=["0", "0", "5"])), "rest set")  # J(z) high
    _rejected(_edited(bundle, "c3.flow-invariance", lambda d: d["fields"][0].update(
        entries=[[e[0], e[1], "0"] for e in d["fields"][0]["entries"]])), "weight")


def test_profile_increasing_and_continuum():
    verdict, bundle = _c3("norm2(x_1)/(1+norm2(x_1))", n=2)
    assert verdict.verdict == "holds" and _proof(bundle, "c3.profile")
    _rejected(_edited(bundle, "c3.profile", lambda d: d.update(forms=[[["1", "0"], "0", "1"]])), "Q")
    verdict, bundle = _c3("(x_1_1**2 + 2*x_1_2**2 - 1)**2", n=2)
    assert verdict.verdict == "fails" and _proof(bundle, "c3.profile")
    _rejected(_edited(bundle, "c3.profile", lambda d: d.update(t1="0")), "t1")


def test_minimiser_curve():
    verdict, bundle = _c3("(x_1_1 - x_1_2**2)**2", n=2)
    assert verdict.verdict == "fails" and _proof(bundle, "c3.minimiser-curve")
    _rejected(_edited(bundle, "c3.minimiser-curve", lambda d: d["curve"].__setitem__(0, ["0", "0", "2"])), "changes")
    _rejected(_edited(bundle, "c3.minimiser-curve", lambda d: d.update(curve=[["1"], ["1"]])), "a point")


def test_each_nondegenerate_cover():
    verdict, bundle = _c3("(x_1_1**2 - 1)**2 + x_1_2**2", n=2)
    assert verdict.verdict == "holds"
    session = Session({"condition": "C3", "task": bundle["task"]})
    assert session.prove("c3.each-nondegenerate", {"z": ["1", "0"], "tree": None}) is None  # one leaf: R^2
    parts = {(c.part, c.verdict) for c in check_bundle(bundle)}
    assert ("each_minimiser_stable", "holds") in parts or ("minimiser_global", "holds") in parts


# ------------------------------------------------------------------ several coordinates, parts


def test_critical_points_of_a_coercive_polynomial():
    verdict, bundle = _c3("x_1_1**4 + x_1_2**4 - 4*x_1_1*x_1_2", n=2)
    assert verdict.verdict == "holds" and _proof(bundle, "c3.critical-points")
    _rejected(_edited(bundle, "c3.critical-points", lambda d: d["region"].update(R="1")), "outside")
    _rejected(_edited(bundle, "c3.critical-points", lambda d: d.update(boxes=d["boxes"][:1])), "leaf")
    _rejected(_edited(bundle, "c3.critical-points", lambda d: d.update(level="-3")), "level")
    _rejected(_with_task(bundle, "x_1_1**4 + x_1_2**4 - 4*x_1_1*x_1_2 + x_1_1**5"))


def test_separable_parts_and_translates():
    verdict, bundle = _c3("sum(i, norm2(x_i - p_i) + 5*exp(-norm2(x_i - p_i)) + (x_i_2 - p_i_2)/5)", N=3, n=2,
                          targets=[[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]])
    assert verdict.verdict == "holds"
    proof = _proof(bundle, "c3.separable")
    assert any("translate_of" in g for g in proof["data"]["groups"])
    moved = next(k for k, g in enumerate(proof["data"]["groups"]) if "translate_of" in g)
    _rejected(_edited(bundle, "c3.separable", lambda d: d["groups"][moved].update(shift=["1", "0"])), "moved")
    _rejected(_edited(bundle, "c3.separable", lambda d: d.update(groups=d["groups"][:-1])), "no group")
    _rejected(_edited(bundle, "c3.separable", lambda d: d["groups"][0].update(terms=d["groups"][1]["terms"])))


def test_the_old_several_minimisers_loophole_is_closed():
    """x^2 (max(0, x - 3)^3 + max(0, 2 - x)^3) is 0 at x = 0 (a nondegenerate minimum) and on all of [2, 3]: a
    Krawczyk box at 0 and J >= 0 = J(0) no longer make C3 hold, the minimisers in [2, 3] are not isolated."""
    J = "x_1_1**2*(max(0, x_1_1 - 3)**3 + max(0, 2 - x_1_1)**3)"
    session = Session({"condition": "C3", "task": {"J": J, "N": 1, "n": 1, "targets": None, "box": None}})
    box = {"centre": ["0"], "radius": "1/100", "Y": [["1/16"]]}
    assert session.prove("c3.krawczyk", box) is not None
    assert session.prove("c3.global-nonnegative", {**box, "z": ["0"], "covers": [[0, "0", None, None]]}) is not None
    assert session.verdict is None


# ------------------------------------------------------------------ C4 by comparison


def _c4(a, c="0.26/(k//2+1)**0.16"):
    verdict = bcast.check_schedule(a, c)
    return verdict, verdict.certificate


def test_comparison_schedules_and_their_tampering():
    verdict, bundle = _c4("1/(k//2+1)**(pi/5)")
    assert verdict.verdict == "fails"
    assert any(p["rule"] == "c4.comparison" for p in bundle["proofs"])
    _rejected(_edited(bundle, "c4.comparison", lambda d: d.update(k0=3)), "k0")
    bundle["gains"]["a"] = "1/(k//2+1)**(pi/4)"  # sum (a/c)^2 converges now: the failure is refused
    _rejected(bundle)
    verdict, bundle = _c4("(1 + sin(k//2)**4)/(k//2+1)")  # an even power of a bounded factor is >= 0
    assert verdict.verdict == "holds"
    bundle["gains"]["a"] = "(1 + sin(k//2)**4)/(k//2+1)**2"  # sum a converges now: the divergence is refused
    _rejected(bundle)
    bundle["gains"]["a"] = "(sin(k//2)**3)/(k//2+1)"  # an odd power may be negative: no positive lower end
    _rejected(bundle)
    verdict, bundle = _c4("(3 + cos(k//2))/(k//2+1)")
    assert verdict.verdict == "holds"
    flipped = copy.deepcopy(bundle)
    flipped["gains"]["a"] = "(3 + cos(k//2))/(k//2+1)**2"  # sum a < oo
    _rejected(flipped)


# ------------------------------------------------------------------ J not twice differentiable


def test_a_kink_at_the_global_minimiser_and_a_convex_c1_j():
    verdict, bundle = _c3("norm2(x_1 - p_1) + abs(x_1_2 - p_1_2 + (x_1_1 - p_1_1)/2)", n=2, targets=[[1.0, 2.0]])
    assert verdict.verdict == "fails" and _proof(bundle, "c3.kink-minimiser")
    _rejected(_edited(bundle, "c3.kink-minimiser", lambda d: d.update(direction=["1", "-1/2"])), "differ")
    _rejected(_edited(bundle, "c3.kink-minimiser", lambda d: d.update(z=["1", "3"])), "lower bound")
    verdict, bundle = _c3("norm2(x_1 - p_1) + max(p_1_1 - x_1_1 + x_1_2 - p_1_2, 0)**2", n=2, targets=[[1.0, 2.0]])
    assert verdict.verdict == "holds" and _proof(bundle, "c3.convex-c1")
    _rejected(_with_task(bundle, "x_1_1**2 - x_1_2**2 + max(1 - x_1_1 + x_1_2, 0)**2"), "positive definite")
    _rejected(_with_task(bundle, "norm2(x_1 - p_1) + max(p_1_1 - x_1_1 + x_1_2 - p_1_2, 0)**1"), "k >= 2")
