"""``bcast bench``: speed and memory of the engine, measured within one run.

Five measurements (medians of ``repeats``; ``quick`` shrinks the sizes, and
then the targets, set for the full sizes, are not judged: the table says
"(quick: not judged)" and the JSON keeps the verdicts with ``"judged": false``):

(a) batch throughput: the batched engine on consensus (N=6, n=2, 4,000 steps,
    10,000 runs) against a plain per-run loop -- the same engine called with
    ``runs=1`` once per run (a per-run numpy loop), measured on a few runs and
    extrapolated per run; the literal oracle :mod:`bcast.sim.reference` is timed too.
    Target: ratio >= 100.
(b) role assignment (Table 1 gains, modified controller, e = 0.5):
    1,000 runs x 2,000 steps.  Target <= 5 s.
(c) swarm: consensus with N = 10,000 robots, 10,000 steps, one run.  Target <= 10 s.
(d) peak traced memory (tracemalloc) of 10,000 runs x 4,000 steps with the
    cost history recorded.  Target <= 1 GiB.
(e) ``bcast check`` wall time as a fresh process (imports included), for the
    built-in role-assignment task (N=6, n=2; target <= 10 s) and consensus
    (target <= 3 s).
(f) ``bcast check`` of the sum-structured swarm tasks consensus and formation
    at N = 1000, n = 2 as fresh processes (target <= 10 s each; measured by
    :func:`bcast.theory.conditions.sums.swarm_check_bench`, the same sizes when quick).
"""
from __future__ import annotations

import statistics
import subprocess
import sys
import time
import tracemalloc

TARGETS = {
    "throughput_ratio": 100.0,
    "role_assignment_s": 5.0,
    "swarm_s": 10.0,
    "peak_memory_MiB": 1024.0,
    "check_role_assignment_s": 10.0,
    "check_consensus_s": 3.0,
}


def _check_command(task):
    return [sys.executable, "-m", "bcast.cli", "check", "--task", task, "--json"]


def _median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def run_all(*, quick=False, repeats=3, stream=None) -> dict:
    from bcast.sim import engine, reference
    from bcast.theory.gains import CONSENSUS_E, CONSENSUS_GAINS, TABLE1_E, TABLE1_GAINS, paper_gains
    from bcast.theory.tasks import make_task

    def say(text):
        if stream is not None:
            stream.write(text + "\n")
            stream.flush()

    consensus = make_task("consensus", N=6, n=2)
    cg = paper_gains(**CONSENSUS_GAINS)
    sizes = {
        "batch_runs": 1000 if quick else 10_000,
        "batch_iters": 1000 if quick else 4000,
        "loop_runs": 3 if quick else 5,
        "reference_runs": 1 if quick else 2,
        "role_runs": 100 if quick else 1000,
        "role_iters": 500 if quick else 2000,
        "swarm_N": 1000 if quick else 10_000,
        "swarm_iters": 1000 if quick else 10_000,
        "memory_runs": 1000 if quick else 10_000,
        "memory_iters": 1000 if quick else 4000,
    }
    common = dict(controller="modified", gains=cg, e=CONSENSUS_E, threshold=5.0)
    out = {"quick": quick, "repeats": repeats, "sizes": sizes, "targets": TARGETS}

    say("(a) batch throughput ...")
    R, K = sizes["batch_runs"], sizes["batch_iters"]
    t_batch = _median_time(lambda: engine.simulate(consensus, runs=R, iters=K, seed=0, **common), repeats)
    L = sizes["loop_runs"]
    t_loop = _median_time(
        lambda: [engine.simulate(consensus, runs=1, iters=K, seed=s, **common) for s in range(L)], repeats
    )
    F = sizes["reference_runs"]
    t_ref = _median_time(lambda: reference.simulate(consensus, runs=F, iters=K, seed=0, **common), repeats)
    batch_rate = R / t_batch
    loop_rate = L / t_loop
    ref_rate = F / t_ref
    out["throughput"] = {
        "batched_runs_per_s": batch_rate,
        "batched_seconds": t_batch,
        "per_run_loop_runs_per_s": loop_rate,
        "reference_runs_per_s": ref_rate,
        "ratio_vs_per_run_loop": batch_rate / loop_rate,
        "ratio_vs_reference": batch_rate / ref_rate,
    }

    say("(b) role assignment ...")
    role = make_task("role-assignment")
    tg = paper_gains(**TABLE1_GAINS)
    t_role = _median_time(
        lambda: engine.simulate(role, controller="modified", gains=tg, e=TABLE1_E,
                                runs=sizes["role_runs"], iters=sizes["role_iters"], seed=0),
        repeats,
    )
    out["role_assignment"] = {"seconds": t_role}

    say("(c) swarm ...")
    swarm = make_task("consensus", N=sizes["swarm_N"], n=2)
    t_swarm = _median_time(
        lambda: engine.simulate(swarm, runs=1, iters=sizes["swarm_iters"], seed=0, **common), repeats
    )
    out["swarm"] = {"seconds": t_swarm}

    say("(d) peak memory ...")
    tracemalloc.start()
    try:
        engine.simulate(consensus, runs=sizes["memory_runs"], iters=sizes["memory_iters"], seed=0, **common)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    out["memory"] = {"peak_MiB": peak / 2**20}

    say("(e) bcast check ...")
    out["check"] = {}
    for task_name in ("role-assignment", "consensus"):
        command = _check_command(task_name)
        out["check"][task_name] = {
            "seconds": _median_time(lambda: subprocess.run(command, check=True, capture_output=True),
                                    1 if quick else repeats)
        }

    from bcast.theory.conditions.sums import swarm_check_bench  # (f): bcast check at N = 1000, n = 2
    out["check_swarm"] = swarm_check_bench(1 if quick else repeats)

    out["verdicts"] = {
        "throughput_ratio": out["throughput"]["ratio_vs_per_run_loop"] >= TARGETS["throughput_ratio"],
        "role_assignment_s": t_role <= TARGETS["role_assignment_s"],
        "swarm_s": t_swarm <= TARGETS["swarm_s"],
        "peak_memory_MiB": out["memory"]["peak_MiB"] <= TARGETS["peak_memory_MiB"],
        "check_role_assignment_s": out["check"]["role-assignment"]["seconds"] <= TARGETS["check_role_assignment_s"],
        "check_consensus_s": out["check"]["consensus"]["seconds"] <= TARGETS["check_consensus_s"],
    }
    # The targets are set for the full sizes: a quick run's verdicts are kept for the record, not judged.
    out["judged"] = not quick
    if quick:
        out["note"] = "quick sizes: the targets apply to the full sizes only, so nothing is judged"
    return out


def format_table(results: dict) -> str:
    s, tp = results["sizes"], results["throughput"]
    v = results["verdicts"]
    judged = results.get("judged", not results["quick"])

    def mark(ok):
        if not judged:
            return "(quick: not judged)"
        return "meets" if ok else "MISSES"

    rows = [
        ("(a) batch throughput",
         f"{tp['ratio_vs_per_run_loop']:.0f}x per-run loop "
         f"({tp['batched_runs_per_s']:.0f} vs {tp['per_run_loop_runs_per_s']:.2f} runs/s; "
         f"{tp['ratio_vs_reference']:.0f}x the reference)",
         ">= 100x", mark(v["throughput_ratio"])),
        ("(b) role assignment", f"{results['role_assignment']['seconds']:.2f} s "
         f"({s['role_runs']} runs x {s['role_iters']} steps)", "<= 5 s", mark(v["role_assignment_s"])),
        ("(c) swarm", f"{results['swarm']['seconds']:.2f} s (N={s['swarm_N']}, {s['swarm_iters']} steps)",
         "<= 10 s", mark(v["swarm_s"])),
        ("(d) peak memory", f"{results['memory']['peak_MiB']:.0f} MiB "
         f"({s['memory_runs']} runs x {s['memory_iters']} steps)", "<= 1024 MiB", mark(v["peak_memory_MiB"])),
        ("(e) bcast check role-assignment", f"{results['check']['role-assignment']['seconds']:.2f} s",
         "<= 10 s", mark(v["check_role_assignment_s"])),
        ("(e) bcast check consensus", f"{results['check']['consensus']['seconds']:.2f} s",
         "<= 3 s", mark(v["check_consensus_s"])),
    ]
    from bcast.theory.conditions.sums import swarm_check_rows
    rows += swarm_check_rows(results)
    width = [max(len(r[i]) for r in rows) for i in range(4)]
    lines = [f"bcast bench ({'quick' if results['quick'] else 'full'}, median of {results['repeats']})"]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, width)) for r in rows]
    if results.get("note"):
        lines.append("note: " + results["note"])
    return "\n".join(lines)
