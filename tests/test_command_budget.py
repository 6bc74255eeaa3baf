"""``--budget SECONDS`` bounds a whole command (issue 26): check, proofs, simulate, sweep and design.

The command budget is a deadline every symbolic step's limit is clamped to (an inner budget never
extends an outer one); the simulations stop at whole batches of runs (each finished run is the run
it would be without a budget), the sweeps at whole rounds of chunks, the design at its rungs.  The
times asserted are generous bounds on a loaded machine (the overhead is COMMAND_OVERHEAD_SECONDS),
never speed measurements.
"""
import json
import time

import numpy as np
import pytest

import bcast
from bcast.cli import main
from bcast.errors import InputError
from bcast.theory.budget import (COMMAND_OVERHEAD_SECONDS, Timeout, command_budget, current_budget, remaining,
                                 time_limit, use_budget)

SLOW_C3 = "*".join(f"(x_1_1-{i})" for i in range(1, 11))  # a long text to parse exactly
PAIRWISE = "sum(i, norm2(x_i - p_i)) + sum(i<j, exp(-norm2(x_i - x_j)))"


def _cli(capsys, *argv):
    start = time.perf_counter()
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err, time.perf_counter() - start


def test_a_step_never_runs_past_the_commands_deadline_and_an_inner_budget_never_extends_it():
    with use_budget(command_budget(0.3)):
        outer = current_budget().deadline
        with use_budget(command_budget(100.0)):
            assert current_budget().deadline == outer and current_budget().command == 0.3
        start = time.perf_counter()
        with pytest.raises(Timeout) as caught:
            with time_limit(60.0, step="solve"):
                while True:
                    pass
        assert time.perf_counter() - start < 2.0
        assert "the command's 0.3 s ran out" in caught.value.reason
        assert remaining() <= 0
    assert remaining() is None


def test_check_with_a_budget_ends_in_time_with_unknown_where_it_ran_out(capsys, tmp_path):
    # C3 of the pairwise task of 1,000 robots (499,500 pairs) takes far longer than 8 s on any machine; the budget
    # counts from the command's start: its imports (a first subcommand in a process) too
    from bcast.theory.tasks.base import circle_targets

    targets = tmp_path / "targets.txt"
    targets.write_text(";".join(f"{float(a)!r},{float(b)!r}" for a, b in circle_targets(1000, 6.0)))
    code, out, err, elapsed = _cli(capsys, "check", "--task-expr", PAIRWISE, "--targets", f"@{targets}", "--budget", "8",
                                   "--json")
    assert code == 0, err
    conditions = json.loads(out)["conditions"]
    assert conditions["C3"]["verdict"] == "unknown" and "the command's 8 s ran out" in conditions["C3"]["detail"]
    assert conditions["C4"]["verdict"] == "holds"  # the conditions that do not read J run first
    assert elapsed < 8 + COMMAND_OVERHEAD_SECONDS


def test_a_budget_that_ends_while_the_text_is_parsed_is_one_line(capsys):
    code, out, err, elapsed = _cli(capsys, "check", "--task-expr", SLOW_C3, "--budget", "0.001")
    assert code == 2 and err.count("\n") == 1 and "within its budget" in err and not out


def test_proofs_with_a_budget_are_unknown_where_it_ran_out(capsys):
    # 20 runs of 40,000 steps of evidence take far longer than 2 s on any machine (not a speed measurement)
    code, out, err, elapsed = _cli(capsys, "proofs", "--task", "role-assignment", "--budget", "2", "--runs", "20",
                                   "--iters", "40000", "--json")
    assert code == 0, err
    claims = json.loads(out)["claims"]
    ended = [name for name, claim in claims.items() if "the command's 2 s ran out" in claim.get("detail", "")]
    assert ended and all(claims[name]["verdict"] == "unknown" for name in ended)
    assert elapsed < 2 + COMMAND_OVERHEAD_SECONDS


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_simulate_within_a_budget_keeps_whole_runs_bit_for_bit(backend):
    kwargs = dict(runs=4000, iters=5000, seed=5, backend=backend)  # well over the budget unbudgeted
    bcast.simulate("role-assignment", **{**kwargs, "runs": 1, "iters": 2})  # a compile is not the budget's to stop
    start = time.perf_counter()
    cut = bcast.simulate("role-assignment", budget=0.6, **kwargs)
    assert time.perf_counter() - start < 0.6 + COMMAND_OVERHEAD_SECONDS
    done = cut.config["budget"]["runs_done"]
    assert cut.config["budget"]["ended_by_budget"] and done < 4000 and cut.final_cost.shape == (done,)
    assert cut.config["runs"] == done and f"after {done} of 4000 runs" in cut.config["budget"]["note"]
    whole = bcast.simulate("role-assignment", **{**kwargs, "runs": max(done, 1)})
    assert np.array_equal(cut.final_cost, whole.final_cost[:done])
    assert np.array_equal(cut.divergence_step, whole.divergence_step[:done])


def test_simulate_that_the_budget_ends_before_any_run_says_so(capsys, tmp_path):
    code, out, err, _ = _cli(capsys, "simulate", "--task", "role-assignment", "--runs", "1000", "--iters", "20000",
                             "--budget", "0.01", "--quiet", "--out", str(tmp_path / "out"))
    assert code == 0, err
    assert "after 0 of 1000 runs" in out and (tmp_path / "out" / "histories.npz").exists()


def test_numba_refuses_a_budget_its_compile_cannot_fit(monkeypatch):
    from bcast.sim import engine

    monkeypatch.setattr(engine, "_cached", lambda spec: False)  # as with an empty numba cache
    with pytest.raises(InputError, match="must first compile its kernel"):
        bcast.simulate("consensus", runs=2, iters=10, backend="numba", budget=0.01)


def test_a_budget_that_is_not_ended_changes_nothing():
    with_budget = bcast.simulate("consensus", runs=5, iters=50, seed=1, budget=600)
    plain = bcast.simulate("consensus", runs=5, iters=50, seed=1)
    assert not with_budget.config["budget"]["ended_by_budget"] and with_budget.config["budget"]["note"] is None
    assert np.array_equal(with_budget.final_cost, plain.final_cost)


def test_sweep_within_a_budget_reports_whole_rounds_as_the_unbudgeted_sweep():
    kwargs = dict(grid="ap=0.7|0.8|0.9", runs=2000, iters=5000, chunk_runs=20)  # about 15 s unbudgeted
    cut = bcast.sweep("role-assignment", budget=1.0, **kwargs)
    ended = cut.execution["budget"]
    cells, runs = ended["cells_done"], ended["runs_done"]
    assert cells * runs < 3 * 2000 and len(cut.spec.cells) == cells and cut.spec.runs == runs
    if cells * runs:
        whole = bcast.sweep("role-assignment", **{**kwargs, "runs": runs})
        assert np.array_equal(cut.arrays["final_cost"], whole.arrays["final_cost"][:cells])


def test_design_refuses_a_budget_its_final_evaluation_cannot_fit():
    with pytest.raises(InputError, match="final evaluation alone is estimated"):
        bcast.design("role-assignment", threshold=5.0, iters=20000, run_budget=3000, budget=0.5)


@pytest.mark.parametrize("verb", ["check", "proofs", "simulate", "sweep", "design"])
def test_every_verb_takes_budget_and_says_what_it_bounds(capsys, verb):
    with pytest.raises(SystemExit):
        main([verb, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--budget SECONDS" in text and "wall time of the whole command" in text
    assert f"plus about {COMMAND_OVERHEAD_SECONDS:g} s" in text
