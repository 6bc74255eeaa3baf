"""The printed report is the certificate: every field a decided verdict prints is re-derived by ``bcast verify``.

Real reports are tampered field by field (a condition's detail, statement, method, witness and data
numbers, a sub-check's words); verify must reject each, naming the field, and accept the untouched.
"""
import copy
import json
import subprocess
import sys

import pytest

import bcast

PAIRWISE = "sum(i, norm2(x_i - p_i)) + sum(i<j, exp(-norm2(x_i - x_j)))"
WRITTEN = ("norm2(x_1 - p_1) + norm2(x_2 - p_2) + norm2(x_3 - p_3) + exp(-norm2(x_1 - x_2)) + exp(-norm2(x_1 - x_3))"
           " + exp(-norm2(x_2 - x_3))")


@pytest.fixture(scope="module")
def reports():
    return {
        "pairwise": bcast.check(PAIRWISE, targets=[[0, 0], [3, 0], [0, 3]]).to_dict(),
        # the same J written out: the expanded path, whose search leaves sub-checks undecided
        "written": bcast.check(WRITTEN, targets=[[0, 0], [3, 0], [0, 3]]).to_dict(),
        "consensus": bcast.check("consensus").to_dict(),
        "role": bcast.check("role-assignment").to_dict(),
        "table1": bcast.check("consensus", gains="a0=2.1,av=150,ap=1.55,c0=6,cp=0.86").to_dict(),
    }


def _rejected_fields(report):
    return {f.where for f in bcast.verify(report) if not f.ok}


@pytest.mark.parametrize("name", ["pairwise", "written", "consensus", "role", "table1"])
def test_untouched_reports_verify(reports, name):
    findings = bcast.verify(reports[name])
    assert findings and all(f.ok for f in findings), [f for f in findings if not f.ok]


def _edit(report, path, value):
    report = copy.deepcopy(report)
    *head, last = path
    target = report["conditions"]
    for key in head:
        target = target[key]
    target[last] = value(target[last]) if callable(value) else value
    return report


CHANGES = [
    # (report, path under "conditions", the new value, the field verify must name)
    ("pairwise", ("C1", "detail"), lambda d: d.replace("<= ", "<= 1", 1), "C1/detail"),
    ("pairwise", ("C1", "data", "omega_0"), 1.1, "C1/data/omega_0"),
    ("pairwise", ("C1", "data", "why"), lambda w: w[:1] + [w[1].replace("2", "3")] + w[2:], "C1/data/why"),
    ("pairwise", ("C1", "method"), "kernel: c1.cover", "C1/method"),
    ("pairwise", ("C1", "statement"), lambda s: s.replace("omega_0", "omega_1"), "C1/statement"),
    ("pairwise", ("C3", "detail"), lambda d: d.replace("the only one", "one of them"), "C3/detail"),
    ("consensus", ("C3", "data", "x_star"), lambda x: [v + 1 for v in x], "C3/data/x_star"),
    ("consensus", ("C3", "data", "J_at_x_star"), 1.0, "C3/data/J_at_x_star"),
    ("consensus", ("C3", "checks", 0, "detail"), "x* is one critical point of J", "C3/critical_points_found/detail"),
    ("consensus", ("C4", "checks", 0, "method"), "closed form", "C4/a_paired/method"),
    ("consensus", ("C4", "detail"), "all 8 sub-checks hold", "C4/detail"),
    ("consensus", ("C5", "statement"), "paper: beta is anything", "C5/statement"),
    ("role", ("C1", "witness", "point"), lambda p: [str(float(v) + 1) for v in p], "C1/witness"),
    ("table1", ("C4", "checks", 6, "detail"), lambda d: d.replace("< oo", "= oo"), "C4/sum_a_diverges/detail"),
    ("table1", ("C4", "data"), lambda d: {**d, "value": 0.48}, "C4/data/value"),
]


@pytest.mark.parametrize("name, path, value, field", CHANGES, ids=[c[3] + ":" + c[0] for c in CHANGES])
def test_a_changed_printed_field_is_rejected_and_named(reports, name, path, value, field):
    tampered = _edit(reports[name], path, value)
    assert field in _rejected_fields(tampered)


def test_an_undecided_sub_checks_words_are_labelled_as_the_searchs(reports):
    c3 = reports["written"]["conditions"]["C3"]
    undecided = [sub for sub in c3["checks"] if sub["verdict"] == "unknown"]
    assert undecided and all(sub["method"].startswith("search: ") for sub in undecided)
    assert set(c3["data"]) <= {"search", "x_star", "x_star_exact", "J_at_x_star"}
    tampered = _edit(reports["written"], ("C3", "checks", c3["checks"].index(undecided[0]), "method"),
                     lambda m: m[len("search: "):])
    assert f"C3/{undecided[0]['name']}/method" in _rejected_fields(tampered)


def test_where_the_kernel_agrees_a_sub_check_uses_the_kernels_words(reports):
    c4 = reports["consensus"]["conditions"]["C4"]
    for sub in c4["checks"]:
        assert sub["method"].startswith("kernel: c4."), sub
        assert sub["data"]["search"]["detail"]  # what the search said, kept and labelled


def test_verify_exits_3_naming_the_field(reports, tmp_path):
    path = tmp_path / "report.json"
    path.write_text(json.dumps(_edit(reports["pairwise"], ("C1", "detail"), lambda d: d.replace("<= ", "<= 1", 1))))
    done = subprocess.run([sys.executable, "-m", "bcast", "verify", str(path), "--quiet"], capture_output=True,
                          text=True)
    assert done.returncode == 3
    assert "REJECTED  C1/detail" in done.stdout


def test_verify_counts_verdicts_apart_from_printed_fields(reports, tmp_path):
    """A changed printed field is named and counted as a field: the certified verdicts counted are the same
    as the untouched report's (not one more), and the exit code is still 3."""
    untouched, tampered = tmp_path / "untouched.json", tmp_path / "tampered.json"
    untouched.write_text(json.dumps(reports["pairwise"]))
    tampered.write_text(json.dumps(_edit(reports["pairwise"], ("C1", "detail"), lambda d: d.replace("<= ", "<= 1", 1))))

    def last_line(path):
        done = subprocess.run([sys.executable, "-m", "bcast", "verify", str(path), "--quiet"], capture_output=True,
                              text=True)
        return done.returncode, done.stdout.strip().splitlines()[-1]

    code, line = last_line(untouched)
    assert code == 0 and line.startswith("all ") and line.endswith(" certified verdicts check"), line
    count = line.split()[1]
    code, line = last_line(tampered)
    assert code == 3 and line == f"all {count} certified verdicts check; 1 printed field not what its certificate fixes"
    fields = [f for f in bcast.verify(json.loads(tampered.read_text())) if not f.ok]
    assert [(f.where, f.printed) for f in fields] == [("C1/detail", True)]
