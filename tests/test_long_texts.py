"""Long expression texts (issue 26): accepted up to the documented cap, parsed in linear time.

No test here times anything: linearity is shown by counting the work (the operands handed to sympy's
Add and Mul, the written tree's nodes) at sizes ten times apart.  The 20-robot pairwise task written
out term by term, as a script writes it, is accepted and has the sum form's cost.
"""
import numpy as np
import pytest

from bcast.errors import InputError
from bcast.kernel import syntax
from bcast.theory import parser
from bcast.theory.tasks import symbols_for, task_from_expression
from bcast.theory.tasks.base import circle_targets

PAIRWISE = "sum(i, norm2(x_i - p_i)) + sum(i<j, exp(-norm2(x_i - x_j)))"


def written_out(N: int, targets) -> str:
    """The pairwise task written out term by term, as a script would (numbers as Python prints them)."""
    terms = [" + ".join(f"(x_{i}_{d} - {float(targets[i - 1][d - 1])!r})**2" for d in (1, 2)) for i in range(1, N + 1)]
    terms += [f"exp(-((x_{i}_1 - x_{j}_1)**2 + (x_{i}_2 - x_{j}_2)**2))"
              for i in range(1, N + 1) for j in range(i + 1, N + 1)]
    return " + ".join(terms)


def _operands_to_sympy(monkeypatch, text, N, n):
    """The operands the conversion hands to sympy's Add and Mul for ``text`` (its work, up to a constant)."""
    import sympy

    count = [0]
    real_add, real_mul = sympy.Add, sympy.Mul

    class Counter:
        def __init__(self, real):
            self.real = real

        def __call__(self, *args, **kwargs):
            count[0] += len(args)
            return self.real(*args, **kwargs)

    monkeypatch.setattr(parser.sympy, "Add", Counter(real_add))
    monkeypatch.setattr(parser.sympy, "Mul", Counter(real_mul))
    try:
        parser.parse_tree(text, {s.name: s for s in symbols_for(N, n)}, robots=(N, n))
    finally:
        monkeypatch.setattr(parser.sympy, "Add", real_add)
        monkeypatch.setattr(parser.sympy, "Mul", real_mul)
    return count[0]


def test_the_sympy_conversion_of_a_long_sum_is_linear(monkeypatch):
    """a + b + c + ... parses as nested pairs; the conversion builds the chain once, at its top (it used to
    build every prefix: quadratic)."""
    def chain(m):
        return " + ".join(f"{k}*x_1_1*x_1_2" for k in range(1, m + 1))

    small, large = (_operands_to_sympy(monkeypatch, chain(m), 1, 2) for m in (300, 3000))
    assert large <= 12 * small  # linear: about 10 (quadratic would be about 100)


def test_a_million_characters_parse_within_the_cap_and_the_tree_is_linear():
    text = " + ".join("x_1_1" if k % 2 else "x_1_2" for k in range(125_000))
    assert len(text) <= syntax.MAX_LENGTH
    tree = syntax.parse(text, robots=(1, 2))
    assert len(tree.root.walk()) == 125_001  # one node per + and the two names: linear in the text
    with pytest.raises(InputError, match="longer than 1000000 characters"):
        syntax.parse("x" * (syntax.MAX_LENGTH + 1))
    assert syntax.MAX_LENGTH >= 100_000


def test_the_20_robot_task_written_out_is_accepted_and_has_the_sum_forms_cost():
    N = 20
    targets = circle_targets(N)
    text = written_out(N, targets)
    assert len(text) > 9_000
    expanded = task_from_expression(text, N=N, n=2, targets=targets)
    summed = task_from_expression(PAIRWISE, N=N, n=2, targets=targets)
    assert expanded.structure is None and summed.structure is not None
    x = targets + np.random.default_rng(0).normal(size=(6, N, 2))
    np.testing.assert_allclose(expanded.cost(x), summed.cost(x), rtol=1e-13)
    np.testing.assert_allclose(expanded.gradient(x), summed.gradient(x), rtol=1e-10, atol=1e-12)


def test_the_written_out_task_simulates_as_the_sum_form():
    from bcast.sim import engine

    N = 8
    targets = circle_targets(N)
    kwargs = dict(runs=3, iters=200, seed=2, backend="numpy")
    expanded = engine.simulate(task_from_expression(written_out(N, targets), N=N, n=2, targets=targets), **kwargs)
    summed = engine.simulate(task_from_expression(PAIRWISE, N=N, n=2, targets=targets), **kwargs)
    # the same system; the sums are added in another order, so the costs agree to rounding, step by step
    np.testing.assert_allclose(expanded.cost, summed.cost, rtol=1e-9)


def test_a_long_text_is_shortened_in_every_summary_and_title_and_whole_in_the_json(tmp_path, capsys):
    """An 11,000-character written-out J: the text outputs, reprs and figure titles show its start and
    its length (bcast.display.short_label), the JSON keeps it whole."""
    import json

    import bcast
    from bcast.cli import main
    from bcast.display import LABEL_TEXT

    N = 60
    text = " + ".join(f"(x_{i}_1 - {i}.125)**2 + (x_{i}_2 + {i}.375)**2" for i in range(1, N + 1))
    text = " + ".join([text] * 4)  # still a quadratic; the text about 11,000 characters
    assert len(text) > 10_000
    path = tmp_path / "J.txt"
    path.write_text(text)
    shown = f"{text[:40]}"
    count = f"({len(text):,} characters)"

    def short(line, prefix, end=" (N="):
        label = line[len(prefix):].split(end)[0]
        return line.startswith(prefix) and label.startswith(shown) and label.endswith(count) and \
            len(label) <= LABEL_TEXT and text not in line

    assert main(["check", "--task-expr", f"@{path}", "--budget", "120"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert short(first, "task: "), first[:300]
    assert main(["check", "--task-expr", f"@{path}", "--budget", "120", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["task"]["label"] == text
    assert main(["simulate", "--task-expr", f"@{path}", "--runs", "2", "--iters", "20", "--backend", "numpy"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert short(first, "task "), first[:300]
    result = bcast.simulate(bcast.task(text, N=N, n=2), runs=2, iters=20, record_positions="all", backend="numpy")
    assert result.config["task"]["label"] == text
    assert short(repr(result), "SimulationResult(task='", "', controller=") and count in result._repr_html_() and text not in result._repr_html_()
    for kind in ("cost", "paths"):
        titles = [t.get_text() for ax in result.plot(kind).axes for t in (ax.title,)]
        assert any(count in " ".join(t.split()) for t in titles) and not any(text in t for t in titles), titles
    report = bcast.check(bcast.task(text, N=N, n=2), budget=120)
    assert report.task.label == text and count in report._repr_html_() and text not in report._repr_html_()
