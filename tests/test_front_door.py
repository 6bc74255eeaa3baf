"""Issue 20: one front door (bcast.api) for Python and the CLI, and the inputs it takes.

Tasks as written (names, typos, text with sums and targets, sympy expressions), sizes and what was
inferred, the default x0, the gains (exported, partial, no plain callables), each default declared
once, unknown keywords refused in one wording, and the task shown as written in every report.
"""
import ast
import json
from pathlib import Path

import numpy as np
import pytest
import sympy

import bcast
import bcast.api
import bcast.testing
from bcast.cli import main
from bcast.theory.tasks import default_layout

ROOT = Path(__file__).resolve().parents[1]
PAIRWISE = "sum(i, norm2(x_i - p_i)) + sum(i<j, exp(-norm2(x_i - x_j)))"
QUADRATIC = "(x_1_1 - 3)**2 + (x_1_2 + 1)**2 + (x_2_1 - x_1_1 - 2)**2 + (x_2_2 - x_1_2)**2"


def positions_text(array) -> str:
    return ";".join(",".join(repr(float(v)) for v in row) for row in np.asarray(array))


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


# ---------------------------------------------------------------- 20 robots, one short line, with targets


@pytest.fixture(scope="module")
def swarm():
    x0, targets = default_layout(20, 2)
    return np.round(x0, 3), np.round(targets, 3)


def test_a_20_robot_pairwise_task_is_checked_from_the_cli_and_from_python(capsys, swarm):
    _, targets = swarm
    code, out, err = run(capsys, "check", "--task-expr", PAIRWISE, "--targets", positions_text(targets), "--json")
    assert code == 0, err
    report = json.loads(out)
    assert report["task"]["N"] == 20 and report["task"]["n"] == 2
    assert report["task"]["label"] == PAIRWISE and report["task"]["sizes_from"] == "N and n from targets"
    assert report["task"]["written"]["J"] == PAIRWISE  # the certificates carry the compact text
    assert report["conditions"]["C4"]["verdict"] == "holds" and report["conditions"]["C5"]["verdict"] == "holds"
    python = bcast.check(PAIRWISE, targets=targets)
    assert python.task.label == PAIRWISE and python.task.N == 20
    assert {name: v.verdict for name, v in python.items()} == {
        name: entry["verdict"] for name, entry in report["conditions"].items()}


def test_a_20_robot_pairwise_task_is_simulated_from_the_cli_and_from_python(capsys, swarm):
    x0, targets = swarm
    argv = ["simulate", "--task-expr", PAIRWISE, "--targets", positions_text(targets), "--x0", positions_text(x0),
            "--gains", "a0=15,av=450,ap=0.95,c0=0.26,cp=0.16", "--e", "1", "--runs", "2", "--iters", "1200",
            "--threshold", "5", "--json"]
    code, out, err = run(capsys, *argv)
    assert code == 0, err
    cli = json.loads(out)
    assert cli["config"]["task"]["label"] == PAIRWISE and cli["config"]["task"]["N"] == 20
    assert np.allclose(cli["config"]["task"]["targets"], targets)
    assert cli["success"] is not None  # targets given: each run's role assignment is counted
    python = bcast.simulate(PAIRWISE, targets=targets, x0=x0, gains="a0=15,av=450,ap=0.95,c0=0.26,cp=0.16", e=1,
                            runs=2, iters=1200, threshold=5)
    assert python.to_dict()["final_cost"] == cli["final_cost"]  # the same front door, the same numbers
    assert np.all(np.isfinite(python.final_cost)) and (python.final_cost < python.cost[:, 0]).all()


def test_targets_of_a_builtin_task_move_its_minimiser():
    targets = [[1, 2], [3, 4], [5, 6]]
    from bcast.sim.outputs import star_positions

    report = bcast.check("consensus", targets=targets)
    assert report.task.N == 3 and report["C3"].verdict == "holds"
    assert star_positions(report, 3, 2).tolist() == targets  # C3's proven x*, from its verdict
    assert "targets" in report.task.sizes_from


def test_targets_must_match_the_sizes(capsys):
    code, _, err = run(capsys, "check", "--task", "consensus", "--N", "6", "--targets", "1,2;3,4")
    assert code == 2 and err.count("\n") == 1 and "--targets" in err and "(6, 2)" in err
    with pytest.raises(bcast.InputError, match="targets must have shape"):
        bcast.task(PAIRWISE, x0=np.zeros((3, 2)), targets=np.zeros((2, 2)))


def test_a_sum_over_the_robots_needs_its_size():
    with pytest.raises(bcast.InputError, match=r"sums over the robots.*give N and n"):
        bcast.task("sum(i, norm2(x_i))")
    assert bcast.task("sum(i, norm2(x_i))", N=4, n=3).N == 4


# ---------------------------------------------------------------- a typo is not an expression


@pytest.mark.parametrize("typo, guess", [("consenus", "consensus"), ("role-assigment", "role-assignment"),
                                         ("formaton", "formation")])
def test_a_typo_is_an_unknown_task_with_the_closest_name(capsys, typo, guess):
    for function in (bcast.check, bcast.task, bcast.simulate, bcast.proofs):
        with pytest.raises(bcast.InputError) as info:
            function(typo)
        assert str(info.value).startswith(f"unknown task {typo!r} (did you mean {guess}?); tasks: consensus")
    code, out, err = run(capsys, "check", "--task", typo)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert f"unknown task {typo!r} (did you mean {guess}?)" in err and "--task-expr" in err


def test_plain_expressions_still_go_to_the_parser(capsys):
    assert bcast.task("x_1_1").label == "x_1_1"  # a bare symbol is an expression
    assert bcast.task("pi*x_1_1**2").label == "pi*x_1_1**2"
    with pytest.raises(bcast.InputError, match="unknown name"):
        bcast.task("x_1_1 + y")  # plainly an expression: the parser names the bad part
    code, _, err = run(capsys, "check", "--task", "x_1_1**2")  # --task takes names only
    assert code == 2 and "unknown task" in err and "--task-expr" in err


# ---------------------------------------------------------------- sympy expressions


def test_a_sympy_expression_is_checked_as_its_text():
    x = bcast.symbols(2, 2)
    assert x.shape == (2, 2) and str(x[1, 0]) == "x_2_1" and not x.flags.writeable
    J = ((x[0] - [3, -1]) ** 2).sum() + ((x[1] - x[0] - [2, 0]) ** 2).sum()
    from_sympy = bcast.check(J)
    from_text = bcast.check(QUADRATIC)
    assert {k: v.verdict for k, v in from_sympy.items()} == {k: v.verdict for k, v in from_text.items()}
    from bcast.sim.outputs import star_positions

    assert star_positions(from_sympy, 2, 2).tolist() == star_positions(from_text, 2, 2).tolist() == [[3, -1], [5, -1]]
    label = from_sympy.task.label
    assert "x_1_1" in label and "Add" not in label and from_sympy.to_dict()["task"]["written"]["J"] == label
    result = bcast.simulate(J, runs=1, iters=50)
    assert result.config["task"]["label"] == label


@pytest.mark.parametrize("build, fragment", [
    (lambda x: sympy.sign(x[0, 0]), "the function sign is not allowed"),
    (lambda x: x[0, 0] + sympy.Symbol("y"), "the symbol 'y' is not one of x_<i>_<d>"),
    (lambda x: sympy.Function("f")(x[0, 0]), "the function f is not allowed"),
    (lambda x: sympy.I * x[0, 0], "ImaginaryUnit is not allowed"),
    (lambda x: sympy.Integral(x[0, 0], x[0, 0]), "Integral is not allowed"),
    (lambda x: x[0, 0] > 1, "J must be a sympy expression"),
])
def test_a_sympy_expression_outside_the_whitelist_is_refused_in_one_line(build, fragment):
    x = bcast.symbols(1, 1)
    for function in (bcast.check, bcast.simulate):
        with pytest.raises(bcast.InputError) as info:
            function(build(x))
        assert type(info.value) is bcast.InputError and fragment in str(info.value) and "\n" not in str(info.value)


# ---------------------------------------------------------------- sizes, x0 and what was inferred


def test_x0_with_other_sizes_than_given_is_refused(capsys):
    code, _, err = run(capsys, "simulate", "--task", "consensus", "--N", "6", "--x0", "1,2;3,4;5,6", "--iters", "2")
    assert code == 2 and err.count("\n") == 1 and "--x0" in err and "(6, 2)" in err
    with pytest.raises(bcast.InputError, match="x0 must have shape"):
        bcast.task("x_1_1**2", N=2, x0=[[1.0], [2.0], [3.0]])
    with pytest.raises(bcast.InputError, match="names x_3_1, but the task has 2 robots"):
        bcast.task("x_3_1**2", x0=[[1.0], [2.0]])


def test_sizes_read_from_x0_are_reported(capsys):
    code, out, _ = run(capsys, "simulate", "--task", "consensus", "--x0", "1,2;3,4;5,6", "--iters", "2", "--quiet")
    assert code == 0 and "task consensus (N=3, n=2; N and n from x0)" in out
    code, out, _ = run(capsys, "check", "--task-expr", "x_1_1**2", "--x0", "1;2;3")
    assert code == 0 and out.startswith("task: x_1_1**2 (N=3, n=1; N and n from x0")
    assert bcast.task("consensus").sizes_from is None  # the family's own sizes: nothing to say


@pytest.mark.parametrize("text", ["1/x_1_1", "log(x_1_1)", "x_1_1**2 + 1/(x_1_2 - 0)"])
def test_a_default_x0_where_j_is_not_finite_is_refused(capsys, text):
    refusal = r"J is not finite at the default start x0 = 0.*--x0"
    for call in (lambda: bcast.simulate(text), lambda: bcast.proofs(text, runs=1, iters=4),
                 lambda: bcast.check(text, c2="modified"),
                 lambda: bcast.sweep(text, grid="ap=0.8|0.9", runs=1, iters=4)):
        with pytest.raises(bcast.InputError, match=refusal):
            call()
    for verb in (["simulate", "--iters", "4"], ["check", "--c2-controller", "modified"]):
        code, out, err = run(capsys, verb[0], "--task-expr", text, *verb[1:])
        assert code == 2 and out == "" and err.count("\n") == 1 and "give a start point" in err
    assert bcast.check(text)["C1"].verdict != "holds"  # J alone needs no start: it is checked, not refused
    start = np.ones((1, 2 if "x_1_2" in text else 1))
    assert bcast.task(text, x0=start).x0.tolist() == start.tolist()  # a start where J is finite is taken


def test_the_default_layout_is_documented_where_users_look(capsys):
    page = " ".join((ROOT / "docs" / "tutorials" / "write-a-task.md").read_text().split())
    assert "default_layout" in page and "upper half circle of radius 40" in page
    with pytest.raises(SystemExit):
        main(["check", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert "default_layout" in help_text and "upper half circle of radius 40" in help_text


# ---------------------------------------------------------------- thresholds and partial gains


@pytest.mark.parametrize("argv", [
    ["simulate", "--task", "consensus", "--iters", "4", "--threshold", "-1"],
    ["sweep", "--task", "consensus", "--grid", "ap=0.8|0.9", "--runs", "1", "--iters", "4", "--threshold", "-1"],
    ["design", "--task", "consensus", "--threshold", "-1", "--iters", "20"],
])
def test_a_negative_threshold_is_refused(capsys, argv):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == "" and err.count("\n") == 1 and "threshold must be >= 0" in err


def test_threshold_zero_is_a_threshold():
    assert bcast.simulate("consensus", iters=4, threshold=0).convergence_time is not None
    with pytest.raises(bcast.InputError, match="threshold must be >= 0"):
        bcast.simulate("consensus", iters=4, threshold=-1)


def test_gains_may_change_one_key_of_the_tasks_own(capsys):
    code, out, _ = run(capsys, "simulate", "--task", "consensus", "--gains", "ap=0.9", "--iters", "4", "--json")
    gains = json.loads(out)["config"]["gains"]
    assert code == 0 and gains["a"]["exponent"] == 0.9 and gains["a"]["scale"] == 2.2 and gains["c"]["exponent"] == 0.16
    assert json.loads(out)["config"]["defaults"]["gains"].startswith("default c:")  # c is the task's
    report = bcast.check("consensus", gains={"ap": 0.9})
    assert report.gains_summary["spec"] == "a0=2.2,av=450,ap=0.9,c0=0.26,cp=0.16"
    code, out, _ = run(capsys, "check", "--task", "role-assignment", "--gains", "ap=0.9,cp=0.3", "--json")
    assert json.loads(out)["conditions"]["C4"]["verdict"] == "holds"  # 2(0.9 - 0.3) = 1.2 > 1; Table 1's other keys


# ---------------------------------------------------------------- gains: exported, bcast schedules only


def test_the_gains_and_schedules_are_exported():
    gains = bcast.Gains(bcast.PairedPowerLaw(2.2, 450, 0.95), bcast.PairedPowerLaw(0.26, 0, 0.16))
    assert bcast.check("consensus", gains=gains)["C4"].verdict == "holds"
    table1_form = bcast.paper_gains(2.2, 450, 0.95, 0.26, 0.16)
    assert (table1_form.a.spec, table1_form.c.spec) == (gains.a.spec, gains.c.spec)
    assert bcast.ExpressionSchedule("1/(k//2+1)").kind == "expression" and bcast.Constant(1).kind == "constant"
    assert "Gains(a, c)" in bcast.api.check.__doc__ and hasattr(bcast, "Gains")


@pytest.mark.parametrize("gains", [
    lambda bcast: bcast.Gains(lambda k: 1 / (k + 1), lambda k: 1.0),
    lambda bcast: (lambda k: 1.0, lambda k: 1.0),
    lambda bcast: (lambda k: 1.0),
    lambda bcast: bcast.Gains(bcast.Constant(1), np.exp),
])
def test_plain_callables_are_refused_saying_what_to_pass(gains):
    value = gains(bcast)
    for call in (lambda: bcast.check("consensus", gains=value), lambda: bcast.simulate("consensus", gains=value, iters=4),
                 lambda: bcast.proofs("consensus", gains=value, iters=4, runs=1)):
        with pytest.raises(bcast.InputError) as info:
            call()
        text = str(info.value)
        assert "\n" not in text and "bcast.PairedPowerLaw" in text and "a0=" in text


# ---------------------------------------------------------------- the facade's verbs


def test_check_schedule_is_c4_alone():
    table1 = bcast.check_schedule("2.1/(k//2+151)**1.55", "6/(k//2+1)**0.86")
    assert table1.name == "C4" and table1.verdict == "fails" and table1.statement.startswith("paper: a(k) = a(k+1)")
    assert table1.sub("sum_a_diverges").verdict == "fails"
    assert bcast.check_schedule(bcast.PairedPowerLaw(2.2, 450, 0.95), bcast.PairedPowerLaw(0.26, 0, 0.16)).holds
    assert bcast.check_schedule("a0=2.2,av=450,ap=0.95,c0=0.26,cp=0.16").holds
    assert bcast.check_schedule(0.1, 0.2).sub("a_to_zero").verdict == "fails"  # constants never go to 0
    with pytest.raises(bcast.InputError, match="plain callable"):
        bcast.check_schedule(lambda k: 1.0, 0.2)
    with pytest.raises(bcast.InputError, match=r"^a\(k\): "):
        bcast.check_schedule("1/(k+", 0.2)


def test_sweep_and_design_from_python_are_the_cli_s(capsys, tmp_path):
    argv = ["sweep", "--task", "consensus", "--grid", "ap=0.8|0.95", "--fixed", "a0=2.2,av=450,c0=0.26,cp=0.16",
            "--runs", "2", "--iters", "300", "--threshold", "5", "--json", "--quiet"]
    code, out, _ = run(capsys, *argv)
    cli = json.loads(out)
    python = bcast.sweep("consensus", grid="ap=0.8|0.95", fixed="a0=2.2,av=450,c0=0.26,cp=0.16", runs=2, iters=300,
                         threshold=5).to_dict()
    assert code == 0 and cli["cells"] == python["cells"]
    result = bcast.design("consensus", threshold=5, iters=300, ap="0.8,0.9", cp="0.16", a_scales="1", c_scales="1",
                          run_budget=60)
    assert result.best.name and bcast.check_schedule(bcast.paper_gains(*result.best.gains)).holds


def test_every_verb_is_one_facade_call():
    """The layering test checks the imports; this checks the wiring: each verb's run calls bcast.api."""
    from bcast.cli import SUBCOMMAND_MODULES

    for module in SUBCOMMAND_MODULES:
        name = module.rsplit(".", 1)[1]
        source = (ROOT / "bcast" / "cli" / f"{name}.py").read_text()
        tree = ast.parse(source)
        run = next(node for node in tree.body if isinstance(node, ast.FunctionDef) and node.name == "run")
        facade = [node for node in ast.walk(run) if isinstance(node, ast.ImportFrom) and node.module == "bcast.api"]
        assert facade, f"bcast {name} does not call bcast.api"


# ---------------------------------------------------------------- one declaration per default


def _defaults_named(tree, parameter: str):
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            arguments = node.args
            positional = arguments.posonlyargs + arguments.args
            pairs = list(zip(positional[len(positional) - len(arguments.defaults):], arguments.defaults))
            pairs += [(a, d) for a, d in zip(arguments.kwonlyargs, arguments.kw_defaults) if d is not None]
            for argument, default in pairs:
                if argument.arg == parameter and isinstance(default, ast.Constant):
                    yield node.name, default.value


def test_the_bernoulli_default_is_written_once():
    """No function spells the default law as a literal: None means not given, and the one constant decides."""
    offenders = []
    for directory in ("bcast", "theory", "sim", "proofs_checks", "paper_repro"):
        for path in (ROOT / directory).rglob("*.py"):
            tree = ast.parse(path.read_text())
            offenders += [f"{path.relative_to(ROOT)}: {name}" for name, value in _defaults_named(tree, "perturbation")
                          if value == "bernoulli"]
            offenders += [f"{path.relative_to(ROOT)}: {name}" for name, value in
                          _defaults_named(tree, "perturbation_name") if value == "bernoulli"]
    assert offenders == []
    from bcast.sim.config import DEFAULTS
    from bcast.theory.perturbations import DEFAULT_PERTURBATION

    assert DEFAULTS["perturbation"] is DEFAULT_PERTURBATION


def test_e_is_defaulted_and_validated_by_its_keyword_on_every_path():
    messages = set()
    for call in (lambda: bcast.simulate("consensus", e=0, iters=2), lambda: bcast.proofs("consensus", e=0),
                 lambda: bcast.testing.assert_saturation_bound("consensus", e=0, iters=2)):
        with pytest.raises(bcast.InputError) as info:
            call()
        messages.add(str(info.value))
    assert messages == {"e must be > 0, got 0"}
    from bcast.sim.config import make_config

    for name in ("consensus", "role-assignment"):
        task = bcast.task(name)
        assert make_config(task, iters=0).e == task.family.default_e  # the keyword's default is the family's


def test_unknown_keywords_are_refused_in_one_wording():
    from bcast.sim.sweep import make_sweep

    calls = {"check": lambda: bcast.check("consensus", fancy=1), "simulate": lambda: bcast.simulate("consensus", fancy=1),
             "proofs": lambda: bcast.proofs("consensus", fancy=1),
             "a sweep": lambda: make_sweep(bcast.task("consensus"), fancy=1)}
    for who, call in calls.items():
        with pytest.raises(bcast.InputError, match=rf"^unknown keyword 'fancy'; {who} takes "):
            call()


# ---------------------------------------------------------------- the task as written, in every output


def test_every_output_names_the_task_as_written(capsys, tmp_path):
    text = "(x_1_1 - 1)**2 + (x_1_2 - 2)**2"
    code, out, _ = run(capsys, "check", "--task-expr", text)
    assert code == 0 and out.splitlines()[0].startswith(f"task: {text} (N=1, n=2)")
    code, out, _ = run(capsys, "simulate", "--task-expr", text, "--iters", "10", "--quiet")
    assert out.splitlines()[0].startswith(f"task {text} (N=1, n=2)")
    code, out, _ = run(capsys, "proofs", "--task-expr", text, "--runs", "1", "--iters", "20")
    assert code == 0 and out.splitlines()[0].startswith(f"task: {text} (N=1, n=2)")
    code, out, _ = run(capsys, "sweep", "--task-expr", text, "--grid", "ap=0.8|0.9", "--runs", "1", "--iters", "20",
                       "--quiet")
    assert code == 0 and out.splitlines()[0].startswith(f"sweep: task {text} (N=1, n=2)")
    with pytest.raises(AssertionError) as info:
        bcast.testing.assert_conditions(text, "a0=2.1,av=150,ap=1.55,c0=6,cp=0.86")
    assert f"task={text!r}" in str(info.value)  # the repro snippet
    assert "expression" not in out.splitlines()[0]


def test_bench_and_warmup_refuse_bad_keywords_before_any_work():
    with pytest.raises(bcast.InputError, match="unknown keyword 'quik'; bench takes quick"):
        bcast.bench(quik=True)
    with pytest.raises(bcast.InputError, match="repeats must be a positive integer"):
        bcast.bench(repeats=0)
    with pytest.raises(bcast.InputError, match="unknown keyword 'all'; warmup takes everything"):
        bcast.warmup(all=True)
    with pytest.raises(bcast.InputError, match="workers must be a positive integer"):
        bcast.warmup(workers=-1)
