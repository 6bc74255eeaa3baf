"""Sizes refused before anything is allocated, and the estimates behind the refusals (issue 10).

Each refusal is checked under tracemalloc: the command must end with its one-line
error having allocated next to nothing (the refused run would have needed
gigabytes or terabytes).  The estimates are checked against measured peaks, so a
refusal limit is honest in both directions.
"""
import time
import tracemalloc

import numpy as np
import pytest

from bcast.cli import main
from bcast.errors import InputError
from bcast.proofs_checks.evidence import ProofEvidence, estimate_proof_bytes
from bcast.sim.config import (
    MAX_SIMULATION_BYTES,
    MAX_SIMULATION_WORK,
    check_simulation_size,
    estimate_simulation,
    make_config,
    state_work,
)
from bcast.sim.engine import simulate
from bcast.sim.metrics import assignment_success
from bcast.theory.gains import paper_gains
from bcast.theory.tasks import make_task
from bcast.theory.tasks.base import default_layout

ALLOCATED_AT_MOST = 64 * 2**20  # a refusal allocates less than this (the imports included) ...
TASK_BYTES_PER_COORDINATE = 64  # ... plus the task itself: x0, targets and their layout temporaries


def _refused(capsys, *argv):
    tracemalloc.start()
    start = time.monotonic()
    try:
        code = main(list(argv))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    err = capsys.readouterr().err
    return code, err, peak, time.monotonic() - start


@pytest.mark.parametrize("argv, fragment", [
    # MemoryError after 8.9 GiB
    (("simulate", "--task", "consensus", "--runs", "100000000", "--iters", "2", "--quiet"), "of memory"),
    # MemoryError (7 TiB) in simulate, proofs and check's C2 evidence
    (("simulate", "--task", "consensus", "--iters", "1000000000000", "--quiet"), "of memory"),
    (("proofs", "--task", "consensus", "--iters", "1000000000000"), "of memory"),
    (("check", "--task", "consensus", "--c2-controller", "modified", "--iters", "1000000000000"), "of memory"),
    # eq. (6) at N = 5e6: 364 TiB of pair distances
    (("simulate", "--task", "role-assignment", "--N", "5000000", "--runs", "1", "--iters", "2", "--quiet"),
     "of memory"),
    # within memory, but hours of work
    (("simulate", "--task", "consensus", "--N", "1000", "--runs", "10000", "--iters", "20000", "--quiet"),
     "state elements"),
])
def test_oversized_requests_are_refused_before_allocating(capsys, argv, fragment):
    code, err, peak, elapsed = _refused(capsys, *argv)
    assert code == 2 and err.count("\n") == 1 and fragment in err, err
    assert "limit" in err and "--runs" in err and "--iters" in err  # names the limit and how to lower the request
    coordinates = int(argv[argv.index("--N") + 1]) * 2 if "--N" in argv else 12
    assert peak < ALLOCATED_AT_MOST + TASK_BYTES_PER_COORDINATE * coordinates, peak
    assert elapsed < 15


def test_the_estimate_refuses_exactly_above_the_limits():
    task = make_task("consensus")
    low, high = 1, 10**9  # the largest runs within the memory limit, by bisection (bytes grow with runs)
    while high - low > 1:
        middle = (low + high) // 2
        low, high = (middle, high) if estimate_simulation(task, runs=middle, iters=10).bytes <= \
            MAX_SIMULATION_BYTES else (low, middle)
    runs = low
    check_simulation_size(task, runs=runs, iters=10)
    with pytest.raises(InputError, match="of memory"):
        check_simulation_size(task, runs=runs + 1, iters=10)
    role = make_task("role-assignment", N=50)
    assert state_work(role) == 50 * 50 * 2 and state_work(task) == 12
    iters = MAX_SIMULATION_WORK // (10 * state_work(role)) - 1
    assert estimate_simulation(role, runs=10, iters=iters).work <= MAX_SIMULATION_WORK
    assert estimate_simulation(role, runs=10, iters=iters + 2).work > MAX_SIMULATION_WORK


@pytest.mark.parametrize("task_name, N, runs, iters, record", [
    ("consensus", 6, 2000, 400, True),
    ("consensus", 6, 1000, 1000, False),  # bench (d) --quick
    ("consensus", 20000, 2, 20, False),
    ("role-assignment", 6, 500, 200, True),
])
def test_the_estimate_bounds_the_measured_peak(task_name, N, runs, iters, record):
    """tracemalloc's peak of make_config + the engine + the JSON summary stays under the estimate."""
    task = make_task(task_name, N=N)
    estimate = estimate_simulation(task, runs=runs, iters=iters, position_steps=(iters + 1) if record else 0)
    tracemalloc.start()
    try:
        result = simulate(task, runs=runs, iters=iters, record_positions=record)
        result.to_json()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak <= estimate.bytes, (peak, estimate)
    assert estimate.bytes < 4 * peak + 200 * 2**20  # and not absurdly above it


def test_proof_evidence_is_refused_before_tracing():
    task = make_task("consensus")
    assert estimate_proof_bytes(task, 4, 2000) < 32 * 2**20
    gains = paper_gains(2.2, 450, 0.95, 0.26, 0.16)
    with pytest.raises(InputError, match="proof checks would need"):
        ProofEvidence(task, gains, 1.0, runs=4, iters=4_000_000)
    ProofEvidence(task, gains, 1.0, runs=4, iters=2000)  # the default size is far inside


def test_make_config_refuses_before_building_gain_tables():
    task = make_task("consensus")
    tracemalloc.start()
    try:
        with pytest.raises(InputError, match="of memory"):
            make_config(task, iters=10**12, record_positions=True)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 8 * 2**20


def test_role_success_is_cheap_at_large_N_and_exact():
    """Two nearest neighbours per target: the default layout at N = 1e6 (100 s before) in seconds."""
    x0, targets = default_layout(1_000_000, 2)
    start = time.monotonic()
    assert not assignment_success(x0[None], targets, 2.0)[0]
    assert time.monotonic() - start < 10
    rng = np.random.default_rng(0)
    for N in (70, 150):  # tree path (N^2 > 4096), against counting every pair
        for _ in range(10):
            p = rng.uniform(0, 10, (N, 2))
            x = p + rng.normal(0, rng.uniform(0.05, 3), (N, 2))
            x[1] = p[1] + [2.0, 0.0]  # exactly on the radius: within
            d = np.sqrt(((x[:, None, :] - p[None]) ** 2).sum(-1))
            assert assignment_success(x[None], p, 2.0)[0] == ((d <= 2.0).sum(axis=0) == 1).all()
        x = p.copy()
        assert assignment_success(x[None], p, 0.01)[0]  # every robot on its target
        x[0] = x[1]
        assert not assignment_success(x[None], p, 0.01)[0]  # target 0 empty, target 1 has two


@pytest.mark.parametrize("argv", [("bench", "--quick"), ("repro", "--quick", "--out", "OUT")])
def test_fixed_size_commands_check_memory_upfront(capsys, tmp_path, monkeypatch, argv):
    import bcast.api

    monkeypatch.setattr(bcast.api, "available_memory", lambda: 10 * 2**20)  # the one memory check
    argv = [str(tmp_path / "out") if a == "OUT" else a for a in argv]
    start = time.monotonic()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "MiB of memory, but only 10 MiB are available" in err and err.count("\n") == 1
    assert time.monotonic() - start < 5 and not (tmp_path / "out").exists()
