"""Issue 20: what is checked is said, from one place (the condition specs), and a gate that can pass.

Every condition verdict carries its statement (the paper's words and bcast's reading); ``bcast
check --help`` and the docs (generated from the specs) show the same text; ``--require all-decidable`` gates on every
condition a check can prove, since C2 never holds.
"""
import json
import re
from pathlib import Path

import pytest

import bcast
from bcast.cli import main
from bcast.theory.conditions import CONDITIONS

ROOT = Path(__file__).resolve().parents[1]
QUADRATIC = "(x_1_1 - 3)**2 + (x_1_2 + 1)**2"


def _words(text: str) -> str:
    return " ".join(text.split())


def test_every_condition_says_what_the_paper_states():
    # a phrase of each printed condition (the paper's text, the list after Theorem 1), so the wording stays the paper's
    printed = {"C1": "J is assumed to have twice continuously differentiable", "C2": "< oo for all k in Z_{0+}",
               "C3": "is an asymptotically stable solution of the differential equation",
               "C4": "sum_{k=0}^oo (a(k)/c(k))^2 < oo", "C5": "drawn from the Bernoulli distribution with outcome +-1"}
    for name, spec in CONDITIONS.items():
        assert printed[name] in spec.paper
        assert spec.statement.startswith(f"paper: {spec.paper}")
        if spec.reading is not None:
            assert f"bcast reads it as (docs/readings.md: {spec.reading_name}): {spec.reading}" in spec.statement
    assert CONDITIONS["C4"].reading is None  # checked as printed


def test_each_reading_is_a_section_of_docs_readings():
    sections = set(re.findall(r"^## ([a-z0-9-]+):", (ROOT / "docs" / "readings.md").read_text(), flags=re.M))
    readings = {spec.reading_name for spec in CONDITIONS.values() if spec.reading_name}
    assert readings and readings <= sections
    assert not CONDITIONS["C2"].decidable and all(spec.decidable for name, spec in CONDITIONS.items() if name != "C2")


def test_every_verdict_carries_its_statement(capsys):
    assert main(["check", "--task-expr", QUADRATIC, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    for name, verdict in report["conditions"].items():
        assert verdict["statement"] == CONDITIONS[name].statement
    python = bcast.check("consensus", c2={"controller": "modified", "runs": 1, "iters": 20})
    assert all(v.statement == CONDITIONS[name].statement for name, v in python.items())


def test_check_help_and_the_docs_state_the_conditions(capsys):
    """``bcast check --help`` shows each spec's text; the docs page generates it from the specs (one source)."""
    with pytest.raises(SystemExit):
        main(["check", "--help"])
    shown = _words(capsys.readouterr().out)
    for spec in CONDITIONS.values():
        assert _words(f"{spec.name}: {spec.paper}") in shown
        if spec.reading is not None:
            assert _words(spec.reading) in shown
            assert f"docs/readings.md: {spec.reading_name}" in shown
    page = (ROOT / "docs" / "decides" / "conditions.md").read_text()
    assert "```{bcast-conditions}" in page and "**C1** (paper)" not in page  # generated, never pasted
    built = ROOT / "docs" / "_build" / "html" / "decides" / "conditions.html"
    if built.exists():  # after a docs build (.ci/run): the text as the specs give it
        import html
        import re as _re

        text = _words(html.unescape(_re.sub(r"<[^>]+>", "", built.read_text())))
        for spec in CONDITIONS.values():
            assert _words(spec.paper) in text and (spec.reading is None or _words(spec.reading) in text)


def test_require_all_decidable_is_the_gate_that_can_pass(capsys):
    assert main(["check", "--task-expr", QUADRATIC, "--require", "all"]) == 4  # C2 is always unknown
    capsys.readouterr()
    assert main(["check", "--task-expr", QUADRATIC, "--require", "all-decidable"]) == 0
    capsys.readouterr()
    assert main(["check", "--task", "role-assignment", "--require", "all-decidable", "--json"]) == 3  # C1 fails
    err = capsys.readouterr().err
    assert err.startswith("C1 fails:") and "C2" not in err
    report = bcast.check(QUADRATIC)
    assert report.require("all-decidable") is report
    with pytest.raises(bcast.ConditionsNotMet):
        report.require("all")
    with pytest.raises(bcast.InputError, match="all-decidable"):
        report.require("all-provable")
    assert main(["check", "--task-expr", QUADRATIC, "--require", "C9"]) == 2


def test_require_help_says_c2_never_passes(capsys):
    with pytest.raises(SystemExit):
        main(["check", "--help"])
    shown = _words(capsys.readouterr().out)
    assert "C2 is always 'unknown'" in shown and "--require all can never pass" in shown
    assert "--require all-decidable is the gate" in shown
