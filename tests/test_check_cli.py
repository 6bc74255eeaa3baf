"""``bcast check``: JSON shape, readable table, exit codes, one-line errors."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from bcast.cli import main
from bcast.theory.conditions import CONDITIONS
from bcast.theory.tasks import make_task

VERDICT_FIELDS = {"name", "verdict", "method", "detail", "statement", "checks", "witness", "corrected", "data",
                  "certificate"}


def run_json(capsys, *argv):
    code = main(["check", *argv, "--json"])
    out, err = capsys.readouterr()
    assert code == 0
    assert err == ""
    return json.loads(out)  # exactly one object: json.loads refuses trailing data


def assert_shape(report):
    assert set(report) == {"task", "gains", "perturbation", "box", "conditions"}
    assert tuple(report["conditions"]) == CONDITIONS.names
    for name, result in report["conditions"].items():
        assert set(result) == VERDICT_FIELDS and result["name"] == name  # Verdict.to_dict()
        assert result["verdict"] in ("holds", "fails", "unknown")
        assert isinstance(result["method"], str) and isinstance(result["detail"], str)
        assert isinstance(result["data"], dict)
        for sub in result["checks"]:
            assert set(sub) == VERDICT_FIELDS
            assert sub["verdict"] in ("holds", "fails", "unknown")


def test_consensus_json(capsys):
    report = run_json(capsys, "--task", "consensus")
    assert_shape(report)
    conditions = report["conditions"]
    assert conditions["C1"]["verdict"] == "holds" and conditions["C1"]["data"]["omega_0"] == 2
    assert conditions["C2"]["verdict"] == "unknown"
    assert conditions["C3"]["verdict"] == "holds"
    # the paper's gains for consensus are the default (bcast.cli.options.default_gains_spec)
    assert report["gains"]["spec"] == "a0=2.2,av=450,ap=0.95,c0=0.26,cp=0.16"
    assert report["gains"]["default"] == "default: " + make_task("consensus").family.defaults_source


def test_expression_tasks_default_to_bcast_gains_that_meet_c4(capsys):
    """A first --task-expr check reports no C4 failure from gains the user never chose."""
    report = run_json(capsys, "--task-expr", "(x_1_1-3)**2")
    assert report["gains"]["spec"] == "a0=0.5,av=10,ap=0.9,c0=0.1,cp=0.2"
    assert report["gains"]["paper_default"] is False  # bcast's default, not the paper's
    assert report["conditions"]["C4"]["verdict"] == "holds"
    assert main(["check", "--task-expr", "(x_1_1-3)**2"]) == 0
    table = capsys.readouterr().out
    assert "(default: bcast's default for expression tasks (meets C4" in table


def test_formation_meets_c1_c3_c4_c5_with_its_defaults(capsys):
    report = run_json(capsys, "--task", "formation")
    assert_shape(report)
    verdicts = {name: result["verdict"] for name, result in report["conditions"].items()}
    assert verdicts == {"C1": "holds", "C2": "unknown", "C3": "holds", "C4": "holds", "C5": "holds"}
    assert report["gains"]["spec"] == "a0=15,av=450,ap=0.95,c0=0.26,cp=0.16"
    assert report["gains"]["paper_default"] is False  # bcast's choice, not the paper's


def test_x0_option_sets_the_start_and_its_size(capsys):
    from bcast.api import parse_positions

    assert parse_positions("1,2;3,4;5,6").shape == (3, 2)
    assert main(["check", "--task-expr", "(x_1_1-3)**2", "--x0", "1,2;3"]) == 2
    _, err = capsys.readouterr()
    assert err.startswith("bcast: error: --x0") and err.count("\n") == 1


def test_expression_errors_name_their_option(capsys):
    assert main(["check", "--task", "consensus", "--a-expr", "1/(k+", "--c-expr", "1"]) == 2
    _, err = capsys.readouterr()
    assert err.startswith("bcast: error: --a-expr: ") and err.count("\n") == 1


def test_consensus_paper_gains_and_table_output(capsys):
    code = main(["check", "--task", "consensus", "--gains", "a0=2.2,av=450,ap=0.95,c0=0.26,cp=0.16"])
    out, err = capsys.readouterr()
    assert code == 0 and err == ""
    for name in CONDITIONS:
        assert any(line.startswith(name + " ") for line in out.splitlines())
    assert "    - hessian_bounded: holds" in out


def test_user_expression_and_box(capsys):
    report = run_json(capsys, "--task-expr", "x_1_1**4", "--n", "1", "--box=-1,1")
    assert_shape(report)
    assert report["conditions"]["C1"]["verdict"] == "holds"
    assert report["conditions"]["C1"]["data"]["omega_0"] >= 12
    report = run_json(capsys, "--task-expr", "x_1_1**4", "--n", "1")
    assert report["conditions"]["C1"]["verdict"] == "fails"


def test_role_assignment_json_and_c2_simulation(capsys):
    report = run_json(capsys, "--task", "role-assignment", "--c2-controller", "modified", "--runs", "2",
                      "--iters", "40")
    assert_shape(report)
    c = report["conditions"]
    assert c["C1"]["verdict"] == "fails" and c["C1"]["witness"]
    assert c["C3"]["verdict"] != "holds"
    assert c["C2"]["verdict"] in ("unknown", "fails")
    assert "2 runs of 40 steps" in c["C2"]["method"]


def test_subprocess_prints_one_json_object_and_no_warnings():
    proc = subprocess.run(
        [sys.executable, "-m", "bcast.cli", "check", "--task", "consensus", "--json"],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0
    assert proc.stderr == ""
    assert_shape(json.loads(proc.stdout))


@pytest.mark.parametrize(
    "argv",
    [
        ["--task-expr", "x_1_1 +"],
        ["--task-expr", "__import__('os')"],
        ["--task", "consensus", "--gains", "a0=-1,av=150,ap=1.55,c0=6,cp=0.86"],
        ["--task", "consensus", "--gains", "a0=nan,av=150,ap=1.55,c0=6,cp=0.86"],
        ["--task", "consensus", "--perturbation", "cauchy"],
        ["--task", "consensus", "--N", "0"],
        ["--task", "consensus", "--box", "2,1"],
        ["--task", "consensus", "--box", "a,b"],
        ["--task", "consensus", "--c2-controller", "modified", "--e", "-1"],
        ["--task", "consensus", "--e", "0.5"],
        ["--task", "nope"],
        [],
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, argv):
    code = main(["check", *argv])
    out, err = capsys.readouterr()
    assert code == 2
    assert out == ""
    assert err.startswith("bcast: error: ")
    assert err.count("\n") == 1


def test_task_expr_sizes_are_inferred_from_the_symbols(capsys):
    report = run_json(capsys, "--task-expr", "(x_1_1-3)**2 + (x_3_2+1)**2")
    assert report["task"]["N"] == 3 and report["task"]["n"] == 2


def test_task_expr_with_too_many_symbols_is_refused(capsys):
    from bcast.cli import main

    assert main(["check", "--task-expr", "x_999999_1**2"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "at most" in err


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["--task", "consensus", "--N", "1000000000"], "coordinates exceed the limit"),
        (["--task", "role-assignment", "--N", "8"], "at most N = 7 robots"),
        (["--task", "role-assignment", "--N", "8", "--c2-controller", "standard"], "at most N = 7 robots"),
    ],
)
def test_too_large_symbolic_tasks_are_refused_fast(capsys, argv, fragment):
    code = main(["check", *argv])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert fragment in err and len(err.strip().splitlines()) == 1


def test_box_domain_is_printed_as_a_box(capsys):
    assert main(["check", "--task", "consensus", "--box=-1,1"]) == 0
    out = capsys.readouterr().out
    assert "C1 domain: [-1, 1]^12" in out.splitlines()
    assert main(["check", "--task", "consensus"]) == 0
    assert "C1 domain: R^{nN}" in capsys.readouterr().out.splitlines()


def test_floor_division_gains_on_the_command_line(capsys):
    floor = run_json(capsys, "--task", "role-assignment", "--a-expr", "2.1/(floor(k/2)+151)**1.55",
                     "--c-expr", "6/(floor(k/2)+1)**0.86")
    slashes = run_json(capsys, "--task", "role-assignment", "--a-expr", "2.1/(k//2+151)**1.55",
                       "--c-expr", "6/(k//2+1)**0.86")
    c4 = [{key: value for key, value in report["conditions"]["C4"].items() if key not in ("data", "certificate")}
          for report in (slashes, floor)]  # the certificates carry each text as written
    assert c4[0] == c4[1] and c4[0]["verdict"] == "fails"  # ap = 1.55 > 1: sum a(k) converges


@pytest.mark.parametrize("task, gains", [
    ("consensus", None),
    ("(x_1_1 - 3)**2 + (x_1_2 + 1)**2", None),
    ("consensus", "a0=2.1,av=150,ap=1.55,c0=6,cp=0.86"),
    ("Abs(x_1_1)", None),
])
def test_every_decided_verdict_names_the_kernel_rules_it_rests_on(task, gains):
    """A holds/fails shows the kernel's rules as its method, never only the search's words."""
    import bcast

    report = bcast.check(task, gains=gains)
    decided = [v for _, v in report.items() if v.verdict in ("holds", "fails")]
    assert decided
    for verdict in decided:
        assert verdict.method.startswith("kernel: "), (verdict.name, verdict.method)
        assert verdict.certificate is not None, verdict.name
