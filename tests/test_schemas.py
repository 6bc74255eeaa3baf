"""Every ``--json`` output validates against its shipped JSON Schema (issue 11)."""
import contextlib
import importlib
import io
import json

import pytest
from jsonschema import Draft202012Validator

from bcast import schemas
from bcast.cli import SUBCOMMAND_MODULES, build_parser, main


def _json(argv):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(argv)
    assert code in (0, 3, 4), argv
    return json.loads(out.getvalue())


@pytest.mark.parametrize("name", schemas.names())
def test_each_schema_is_valid_draft_2020_12(name):
    Draft202012Validator.check_schema(schemas.load(name))


def _json_subcommands():
    """The subcommands that take --json (from the registered subcommand modules)."""
    found = []
    for dotted in SUBCOMMAND_MODULES:
        module = importlib.import_module(dotted)
        parser = build_parser([module.NAME])
        sub = next(a for a in parser._actions if a.dest == "command").choices[module.NAME]
        if any("--json" in action.option_strings for action in sub._actions):
            found.append(module.NAME)
    return found


def test_every_json_subcommand_ships_a_schema():
    missing = [name for name in _json_subcommands() if name not in schemas.names()]
    assert not missing, f"no bcast/schemas/<name>.schema.json for: {missing}"


CASES = [
    ("check", ["check", "--task", "consensus", "--json"]),
    ("check", ["check", "--task-expr", "(x_1_1-1)**2 + x_1_2**4", "--box=-2,2", "--json"]),
    ("check", ["check", "--task", "role-assignment", "--c2-controller", "standard", "--runs", "2", "--iters", "20",
               "--json"]),
    ("check", ["check", "--task", "consensus", "--a-expr", "1/(k//2+2)", "--perturbation", "uniform", "--json"]),
    ("simulate", ["simulate", "--task", "consensus", "--runs", "3", "--iters", "50", "--threshold", "1e5", "--json"]),
    ("simulate", ["simulate", "--task", "role-assignment", "--controller", "standard", "--runs", "2", "--iters",
                  "20", "--json"]),
    ("simulate", ["simulate", "--task-expr", "x_1_1**2", "--controller", "cdrm", "--feedback", "noise", "--sigma",
                  "0.1", "--iters", "10", "--json"]),
    ("simulate", ["simulate", "--task", "consensus", "--iters", "1200", "--threshold", "5", "--halfwidth", "100",
                  "--max-runs", "60", "--json"]),
    ("compare", ["compare", "--task", "consensus", "--controllers", "modified,standard", "--iters", "1200",
                 "--threshold", "5", "--max-runs", "40", "--json"]),
    ("proofs", ["proofs", "--task", "consensus", "--runs", "1", "--iters", "40", "--json"]),
    ("warmup", ["warmup", "--workers", "1", "--json"]),
    ("sweep", ["sweep", "--task", "consensus", "--grid", "ap=0.7:0.9:2,cp=0.1:0.2:2", "--fixed",
               "a0=2.2,av=450,c0=0.26", "--runs", "3", "--iters", "200", "--threshold", "5", "--json"]),
    ("sweep", ["sweep", "--task", "consensus", "--grid", "ap=0.6:1.0:2", "--fixed", "a0=2.2,av=450,c0=0.26",
               "--runs", "40", "--iters", "600", "--threshold", "50", "--decide", "converged>=0.5", "--json"]),
    ("design", ["design", "--task", "consensus", "--N", "2", "--n", "1", "--threshold", "1", "--iters", "300",
                "--run-budget", "120", "--ap", "0.7,1", "--cp", "0.1", "--a-scales", "1,4", "--c-scales", "1", "--json"]),
]


@pytest.mark.parametrize("schema, argv", CASES, ids=[" ".join(argv[:3]) for _, argv in CASES])
def test_output_validates(schema, argv):
    errors = sorted(schemas.validator(schema).iter_errors(_json(argv)), key=str)
    assert not errors, "\n".join(f"{list(e.absolute_path)}: {e.message}" for e in errors[:5])


def test_a_wrong_output_is_rejected():
    report = _json(["check", "--task", "consensus", "--json"])
    report["conditions"]["C1"]["verdict"] = "probably"
    assert list(schemas.validator("check").iter_errors(report))
