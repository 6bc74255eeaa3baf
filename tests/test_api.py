"""The public Python API (``import bcast``): the same defaults, refusals and outputs as the CLI (issue 11)."""
import contextlib
import inspect
import io
import json
from importlib import metadata

import numpy as np
import pytest

import bcast
from bcast.cli import main


def _cli_json(argv):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(argv)
    assert code == 0
    return json.loads(out.getvalue())


def test_the_facade_is_one_import_away():
    for name in ("task", "check", "simulate", "proofs", "repro", "InputError", "ConditionsNotMet",
                 "ConditionReport", "SimulationResult", "NEVER", "__version__"):
        assert name in dir(bcast), name
        getattr(bcast, name)
    assert issubclass(bcast.ConditionsNotMet, AssertionError)
    assert bcast.__version__ == metadata.version("bcast")
    with pytest.raises(AttributeError):
        bcast.no_such_name  # noqa: B018


def test_task_infers_sizes_like_the_cli():
    t = bcast.task("x_2_3**2 + x_1_1**2")
    assert (t.N, t.n) == (2, 3)
    assert bcast.task("(x_1_1 - 1)**2", x0="1,2;3,4").N == 2
    assert bcast.task("consensus").family.name == "consensus"
    assert bcast.task("role-assignment", lam=1e20).params["lam"] == 1e20
    with pytest.raises(bcast.InputError):
        bcast.task("consensus", lam=1.0)
    with pytest.raises(bcast.InputError):
        bcast.task(3)


@pytest.mark.parametrize("argv, call", [
    (["--task", "consensus"], dict(task="consensus")),
    (["--task-expr", "(x_1_1-3)**2 + (x_1_2+1)**2"], dict(task="(x_1_1-3)**2 + (x_1_2+1)**2")),
    (["--task", "consensus", "--gains", "a0=2.1,av=150,ap=1.55,c0=6,cp=0.86"],
     dict(task="consensus", gains="a0=2.1,av=150,ap=1.55,c0=6,cp=0.86")),
])
def test_check_report_is_the_cli_json(argv, call):
    report = bcast.check(call.pop("task"), **call)
    assert report.to_dict() == _cli_json(["check", *argv, "--json"])
    assert json.loads(report.to_json()) == report.to_dict()
    assert list(report) == ["C1", "C2", "C3", "C4", "C5"]


def test_require_raises_with_each_failing_condition_and_its_witness():
    report = bcast.check("consensus", gains={"a0": 2.1, "av": 150, "ap": 1.55, "c0": 6, "cp": 0.86})
    assert report["C4"].verdict == "fails"
    report.require("C1", "C3", "C5")  # these hold
    with pytest.raises(bcast.ConditionsNotMet) as info:
        report.require("C1", "C3", "C4", "C5")
    message = str(info.value)
    assert "C4 fails" in message and "witness" in message and "C1" not in message.split("\n", 1)[1]
    assert [v.name for v in info.value.failed] == ["C4"]
    with pytest.raises(bcast.ConditionsNotMet) as info:
        report.require("C2")  # unknown: not allowed by default
    assert [v.name for v in info.value.unknown] == ["C2"]
    report.require("C2", allow_unknown=True)
    with pytest.raises(bcast.InputError):
        report.require("C9")


def test_python_and_cli_simulate_agree_on_defaults():
    result = bcast.simulate("consensus", runs=2, iters=4000, threshold=5)
    assert result.converged.all()  # the modified controller with the paper's consensus gains and e
    cli = _cli_json(["simulate", "--task", "consensus", "--runs", "2", "--iters", "4000", "--threshold", "5",
                     "--json"])
    assert result.to_dict() == cli


def test_the_api_takes_what_the_cli_takes_and_refuses_alike():
    a = bcast.simulate("consensus", gains="a0=2.2,av=450,ap=0.95,c0=0.26,cp=0.16", perturbation="bernoulli", iters=6)
    b = bcast.simulate("consensus", gains={"a0": 2.2, "av": 450, "ap": 0.95, "c0": 0.26, "cp": 0.16}, iters=6)
    np.testing.assert_array_equal(a.cost, b.cost)
    for bad in (dict(gains="a0=-1,av=1,ap=1,c0=1,cp=1"), dict(gains={"a9": 1}), dict(perturbation="cauchy"),
                dict(fancy=1), dict(controller="standard", e=0.5), dict(runs=0)):
        with pytest.raises(bcast.InputError):
            bcast.simulate("consensus", iters=2, **bad)


def test_never_is_minus_one_in_python_and_in_json():
    result = bcast.simulate("consensus", runs=2, iters=10, threshold=1e-9)
    assert (result.convergence_time == bcast.NEVER).all() and (result.divergence_step == bcast.NEVER).all()
    summary = result.to_dict()
    assert summary["convergence_times"] == [bcast.NEVER] * 2 and summary["divergence_step"] == [bcast.NEVER] * 2


def test_simulation_result_save_load_round_trip(tmp_path):
    result = bcast.simulate("role-assignment", controller="standard", runs=3, iters=20, threshold=1.0,
                            record_positions="all")
    path = tmp_path / "result.npz"
    result.save(path)
    again = bcast.SimulationResult.load(path)
    for name in (*result.REQUIRED, *result.OPTIONAL):
        left, right = getattr(result, name), getattr(again, name)
        assert (left is None) == (right is None), name
        if left is not None:
            np.testing.assert_array_equal(left, right, err_msg=name)
    assert again.config == result.config and again.to_dict() == result.to_dict()
    (tmp_path / "junk.npz").write_bytes(b"not an npz")
    with pytest.raises(bcast.InputError):
        bcast.SimulationResult.load(tmp_path / "junk.npz")


def test_simulate_out_histories_load_as_a_result(tmp_path):
    out = tmp_path / "out"
    assert main(["simulate", "--task", "consensus", "--runs", "2", "--iters", "30", "--quiet", "--out", str(out)]) == 0
    loaded = bcast.SimulationResult.load(out / "histories.npz")
    direct = bcast.simulate("consensus", runs=2, iters=30)
    np.testing.assert_array_equal(loaded.final_positions, direct.final_positions)


def test_proofs_report_and_its_gate():
    report = bcast.proofs("consensus", runs=1, iters=40)
    assert list(report) == list(bcast.proofs_checks.claims.CLAIMS.names)
    assert report["eq14"].verdict == "holds"
    report.require("eq14")
    with pytest.raises(bcast.ConditionsNotMet):
        report.require("ahat_bounds")  # the strict 0 < ahat < a fails at unsaturated steps


PUBLIC_FUNCTIONS = ("task", "check", "simulate", "proofs", "repro")


@pytest.mark.parametrize("name", PUBLIC_FUNCTIONS)
def test_public_functions_have_numpydoc_for_every_argument(name):
    function = getattr(bcast, name)
    doc = inspect.getdoc(function)
    assert "Parameters\n----------" in doc and "Returns\n-------" in doc, name
    documented = doc.split("Parameters\n----------", 1)[1].split("Returns\n-------", 1)[0]
    for parameter in inspect.signature(function).parameters.values():
        shown = ("**" if parameter.kind is parameter.VAR_KEYWORD else "") + parameter.name
        assert shown in documented, f"{name}: parameter {shown!r} is not documented"
