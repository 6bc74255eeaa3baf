"""The trusted kernel (bcast.kernel): its independence, its size, and that it rejects what is wrong.

Every decided verdict of ``bcast check`` rests on a certificate; these tests take real
certificates and tamper with each kind of number a verdict rests on (a pivot's x*, an interval
bound, a witness point, a rule name, a split of a cover, a statement, a schedule's text, the
task's text) and require the kernel to reject every one, and to accept the untouched ones.
"""
import ast
import copy
import json
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

import bcast
from bcast.errors import InputError
from bcast.kernel import RULES, Rejected, check_bundle, verify
from bcast.testing import strategies as S

ROOT = Path(__file__).resolve().parents[1]
KERNEL = ROOT / "bcast" / "kernel"
#: The trusted base's size as DESIGN.md states it (lines of bcast/kernel/*.py, docstrings included).
KERNEL_LINES_LIMIT = 9800


def _report(task, **keywords):
    return bcast.check(task, **keywords).to_dict()


def _bundles(report):
    return {name: verdict["certificate"] for name, verdict in report["conditions"].items()
            if verdict["certificate"] is not None}


# ------------------------------------------------------------------ independence and size


def test_the_kernel_imports_only_flint_the_stdlib_and_itself():
    allowed_roots = {"flint", "bcast"}
    for path in KERNEL.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module]
            for name in names:
                root = name.split(".")[0]
                assert root in allowed_roots or root in sys.stdlib_module_names, f"{path.name} imports {name}"
                if root == "bcast":
                    assert name.startswith(("bcast.kernel", "bcast.errors")), f"{path.name} imports {name}"


def test_the_kernel_stays_small_enough_to_read_in_one_sitting():
    lines = sum(len(path.read_text().splitlines()) for path in KERNEL.glob("*.py"))
    assert lines <= KERNEL_LINES_LIMIT, f"the trusted base grew to {lines} lines"
    assert f"{KERNEL_LINES_LIMIT}" in (ROOT / "DESIGN.md").read_text()


def test_every_rule_has_a_title_and_serves_a_known_verdict():
    from bcast.kernel.core import CONDITIONS

    for name, spec in RULES.items():
        assert spec.title, name
        assert spec.condition in CONDITIONS, name


# ------------------------------------------------------------------ certificates that check


@pytest.fixture(scope="module")
def consensus():
    return _report("consensus")


@pytest.fixture(scope="module")
def role():
    return _report("role-assignment")


@pytest.mark.parametrize("task", ["consensus", "formation", "role-assignment", "role-assignment-as-printed"])
def test_every_builtin_task_verifies(task):
    findings = verify(_report(task))
    assert findings and all(f.ok for f in findings), [f for f in findings if not f.ok]


def test_readme_examples_keep_their_verdicts_now_certified(consensus, role):
    assert {k: v["verdict"] for k, v in consensus["conditions"].items()} == {
        "C1": "holds", "C2": "unknown", "C3": "holds", "C4": "holds", "C5": "holds"}
    assert role["conditions"]["C1"]["verdict"] == "fails" and role["conditions"]["C4"]["verdict"] == "fails"
    own = _report("(x_1_1 - 3)**2 + (x_1_2 + 1)**2")
    assert [own["conditions"][c]["verdict"] for c in ("C1", "C3", "C4", "C5")] == ["holds"] * 4
    assert all(f.ok for f in verify(own))


# ------------------------------------------------------------------ tampering is rejected


def _proof(bundle, rule):
    return next(p for p in bundle["proofs"] if p["rule"] == rule)


def _rejected(bundle):
    with pytest.raises(Rejected):
        check_bundle(bundle)


def test_an_untouched_certificate_checks(consensus):
    for bundle in _bundles(consensus).values():
        assert check_bundle(bundle)


def test_moving_x_star_off_the_critical_point_is_rejected(consensus):
    bundle = copy.deepcopy(consensus["conditions"]["C3"]["certificate"])
    proof = _proof(bundle, "c3.quadratic")
    proof["data"]["x_star"][0] = str(int(proof["data"]["x_star"][0]) + 1)
    _rejected(bundle)


def test_an_order_that_is_not_a_permutation_is_rejected(consensus):
    bundle = copy.deepcopy(consensus["conditions"]["C3"]["certificate"])
    proof = _proof(bundle, "c3.quadratic")
    proof["data"]["order"] = proof["data"]["order"][1:]
    _rejected(bundle)


def test_a_lowered_bound_is_rejected(consensus):
    bundle = copy.deepcopy(consensus["conditions"]["C1"]["certificate"])
    _proof(bundle, "c1.terms")["data"]["omega_0"] = "1.999"
    _rejected(bundle)


def test_a_statement_that_claims_more_is_rejected(consensus):
    bundle = copy.deepcopy(consensus["conditions"]["C1"]["certificate"])
    proof = _proof(bundle, "c1.terms")
    proof["statement"] = proof["statement"].replace("<= 2", "<= 1")
    _rejected(bundle)


def test_a_claimed_conclusion_the_rule_does_not_give_is_rejected(consensus):
    bundle = copy.deepcopy(consensus["conditions"]["C3"]["certificate"])
    proof = _proof(bundle, "c3.quadratic")
    proof["proves"] = [[part, "fails" if part == "minimiser_global" else verdict] for part, verdict in proof["proves"]]
    _rejected(bundle)


def test_a_swapped_rule_name_is_rejected(consensus):
    bundle = copy.deepcopy(consensus["conditions"]["C3"]["certificate"])
    _proof(bundle, "c3.quadratic")["rule"] = "c3.forms"
    _rejected(bundle)
    bundle["proofs"][0]["rule"] = "c1.terms"  # a rule of another condition
    _rejected(bundle)


def test_a_moved_witness_point_is_rejected(role):
    bundle = copy.deepcopy(role["conditions"]["C1"]["certificate"])
    proof = bundle["proofs"][0]
    proof["data"]["point"][0] = str(float(proof["data"]["point"][0]) + 0.5)
    _rejected(bundle)


def test_another_task_text_is_rejected_by_verify(consensus):
    report = copy.deepcopy(consensus)
    report["conditions"]["C1"]["certificate"]["task"]["J"] = "sum(i, 2*norm2(x_i - p_i))"
    assert not all(f.ok for f in verify(report))
    report = copy.deepcopy(consensus)
    report["conditions"]["C1"]["certificate"]["task"]["targets"][0][0] = "51.0"
    assert not all(f.ok for f in verify(report))


def test_changed_gains_are_rejected(consensus):
    bundle = copy.deepcopy(consensus["conditions"]["C4"]["certificate"])
    bundle["gains"]["a"] = bundle["gains"]["a"].replace("**0.95", "**1.95")
    _rejected(bundle)


def test_a_verdict_without_its_certificate_is_rejected_by_verify(consensus):
    report = copy.deepcopy(consensus)
    report["conditions"]["C2"]["verdict"] = "holds"
    assert [f for f in verify(report) if not f.ok][0].where == "C2"
    report = copy.deepcopy(consensus)
    report["conditions"]["C3"]["checks"].append({"name": "extra", "verdict": "holds", "checks": []})
    assert any(not f.ok and f.where == "C3/extra" for f in verify(report))


def test_a_reported_omega_below_the_certified_one_is_rejected(consensus):
    report = copy.deepcopy(consensus)
    report["conditions"]["C1"]["data"]["omega_0"] = 1.5
    assert any(not f.ok and f.where == "C1/data/omega_0" for f in verify(report))


def test_a_cover_with_a_split_outside_its_interval_is_rejected():
    report = _report("atan(x_1_1)**2 + x_1_1**2", box="-1,1")
    bundle = copy.deepcopy(report["conditions"]["C1"]["certificate"])
    proof = _proof(bundle, "c1.terms")
    proof["data"]["methods"] = [{"method": "cover", "tree": [0, "5", None, None]}] * len(proof["data"]["methods"])
    _rejected(bundle)


# ------------------------------------------------------------------ the classes of issue 18


@pytest.mark.parametrize("text", [
    "((x_1_1-1)**3-(x_1_1-1))/(x_1_1-1)",  # a quotient that cancels: J is 0/0 at 1
    "sqrt(x_1_1)**2 + x_1_1**2",  # sqrt is not real for x < 0
    "exp(2*log(x_1_1)) + x_1_2**2",  # log is undefined for x <= 0
    "tan(x_1_1)*cos(x_1_1)/sin(x_1_1)",  # J = 1 where defined, undefined at 0
    "sin(x_1_1)/x_1_1",
])
def test_the_written_J_is_checked_not_its_simplification(text):
    report = _report(text)
    assert report["conditions"]["C1"]["verdict"] == "fails"
    assert report["conditions"]["C3"]["verdict"] != "holds"
    assert all(f.ok for f in verify(report))


@pytest.mark.parametrize("a_text", ["atan(k//2)/(k//2+1)", "-log(1 - 1/(k//2+1))"])
def test_sympy_assumptions_never_decide_c4(a_text):
    from bcast.theory.gains import Gains, ExpressionSchedule, as_gains, TABLE1_GAINS

    gains = Gains(ExpressionSchedule(a_text), as_gains(TABLE1_GAINS).c)
    report = _report("consensus", gains=gains)
    c4 = {check["name"]: check["verdict"] for check in report["conditions"]["C4"]["checks"]}
    assert c4["a_positive"] == "fails" and c4["sum_a_over_c_sq_converges"] != "holds"
    assert all(f.ok for f in verify(report))


@pytest.mark.parametrize("task, keywords", [
    ("Abs(x_1_1) + 1e30/sqrt((x_1_1 + 1e-14)**2 + 1)", {}),
    ("role-assignment-as-printed", {"N": 2}),
    ("role-assignment-as-printed", {"N": 3}),
    ("role-assignment-as-printed", {"N": 4}),
    ("role-assignment-as-printed", {"N": 7, "n": 2}),
    ("exp(x_1_1**2)*x_1_2", {}),
])
def test_accepted_input_never_ends_in_an_internal_error(task, keywords):
    report = _report(bcast.task(task, **keywords))
    assert all(f.ok for f in verify(report))


# ------------------------------------------------------------------ known truths, any certificate verifies


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(S.pd_quadratic_plus_even_powers())
def test_every_decided_verdict_on_known_tasks_verifies(known):
    report = _report(bcast.task(known.text, N=known.N, n=known.n))
    assert report["conditions"]["C3"]["verdict"] != "fails", known.text
    assert all(f.ok for f in verify(report)), known.text


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(S.indefinite_quadratics())
def test_indefinite_quadratics_never_hold_and_verify(known):
    report = _report(bcast.task(known.text, N=known.N, n=known.n))
    assert report["conditions"]["C3"]["verdict"] != "holds", known.text
    assert all(f.ok for f in verify(report)), known.text


# ------------------------------------------------------------------ bcast verify


def _cli(*args, stdin=None):
    return subprocess.run([sys.executable, "-m", "bcast", *args], capture_output=True, text=True, input=stdin)


def test_verify_exit_codes(tmp_path, consensus):
    good = tmp_path / "good.json"
    good.write_text(json.dumps(consensus))
    assert _cli("verify", str(good)).returncode == 0
    tampered = copy.deepcopy(consensus)
    _proof(tampered["conditions"]["C1"]["certificate"], "c1.terms")["data"]["omega_0"] = "1"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(tampered))
    run = _cli("verify", str(bad))
    assert run.returncode == 3 and "REJECTED  C1" in run.stdout
    (tmp_path / "not.json").write_text("{not json")
    for path in (tmp_path / "not.json", tmp_path / "missing.json"):
        run = _cli("verify", str(path))
        assert run.returncode == 2 and run.stderr.count("\n") == 1 and "Traceback" not in run.stderr
    (tmp_path / "other.json").write_text('{"runs": 3}')
    assert _cli("verify", str(tmp_path / "other.json")).returncode == 2


def test_verify_from_python_refuses_what_is_not_a_report():
    with pytest.raises(InputError):
        bcast.verify('{"claims": 3}')
    with pytest.raises(InputError):
        bcast.verify("/nonexistent/report.json")


@pytest.mark.parametrize("name", ["consensus", "formation", "role-assignment", "role-assignment-as-printed"])
@pytest.mark.parametrize("N, n", [(6, 2), (3, 1), (2, 3)])
def test_every_family_writes_exactly_its_J(name, N, n):
    import sympy

    from bcast.theory.parser import parse_expression
    from bcast.theory.tasks import FAMILIES, make_task
    from bcast.theory.tasks.expression import exact_target_rows

    assert name in FAMILIES
    task = make_task(name, N=N, n=n)
    written = parse_expression(task.text, {s.name: s for s in task.symbols}, robots=(N, n),
                               targets=exact_target_rows(task.targets))
    difference = written - task.expr
    assert (sympy.simplify(difference) if name.startswith("role") else sympy.expand(difference)) == 0


def test_the_searchers_float_jets_agree_with_the_kernels_intervals():
    """The proposers' float derivatives (a search) against the kernel's rigorous jets at the same point."""
    import numpy as np

    from bcast.kernel.evaluate import jets
    from bcast.kernel.reals import Iv, precision
    from bcast.kernel.syntax import parse
    from bcast.theory.conditions.float_jets import derivatives
    from flint import fmpq
    from fractions import Fraction

    text = ("x_1_1*tanh(x_1_1) + atan(x_1_2)**2 + softplus(x_1_1*x_1_2) + sqrt(1 + x_1_1**2)/(2 + cos(x_1_2)) "
            "+ x_1_1**(3/2) + exp(-norm2(x_1 - x_2)) + log(1 + x_2_1**2) * max(x_2_2, 0.1)")
    tree = parse(text, robots=(2, 2))
    names = ["x_1_1", "x_1_2", "x_2_1", "x_2_2"]
    x = [0.7, 1.3, -0.4, 2.1]
    J, g, H = derivatives(tree, names, x)
    with precision():
        jet = jets(tree.root, {n: Iv.point(fmpq(*Fraction(v).as_integer_ratio())) for n, v in zip(names, x)}, 2)
    assert J == pytest.approx(float(jet.value.ball().mid()), rel=1e-12)
    for k, n in enumerate(names):
        assert g[k] == pytest.approx(float(jet.grad[n].ball().mid()), rel=1e-12, abs=1e-14)
    for (a, b), value in jet.hess.items():
        assert H[names.index(a), names.index(b)] == pytest.approx(float(value.ball().mid()), rel=1e-11, abs=1e-13)
    assert derivatives(tree, names, [-1.0, 0, 0, 0]) is None  # x**(3/2) of a negative number
