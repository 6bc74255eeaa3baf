"""``bcast bench``: speed and memory of the engine, measured within one run.

Every throughput figure is a ratio against the plain scalar Python loop of
:mod:`bcast.sim.plain_loop` (lists, ``random``, the equations written out; it
shares no code with the engines and is tested to have the reference's
convergence-time distribution), timed in the same run.  Each time is the median
of ``repeats``.  ``quick`` shrinks the sizes; the targets are set for the full
sizes, so a quick run is not judged (the table says so and the JSON keeps the
verdicts with ``"judged": false``).

Measurements (consensus = eq. (21), modified controller, e = 1, N = 6, n = 2,
4,000 steps, the paper's gains, threshold 5):

(a) the plain loop: seconds per run (every step simulated, as by the engines);
(b) the engine alone, 10,000 runs, in this process after a warm-up call (the JIT
    is loaded): ratio to the loop.  Target >= 1000x.  The numpy backend is timed
    too (an extra line), and the literal reference simulator (:mod:`bcast.sim.reference`),
    as the ratio of the engine to it (clearly named: it is not the baseline);
(c) the whole ``bcast simulate`` process for the same 10,000 runs, start-up,
    imports and kernel loading included, as a subprocess, after one run that
    warms numba's cache: ratio to the loop.  Target >= 300x.  The first of the
    process runs is also shown (it compiles when numba's cache is cold);
(d) start-up: ``bcast simulate`` on a built-in task with 1 run and 0 steps on each
    backend, and ``bcast --version``, as subprocesses;
(e) role assignment (Table 1 gains, e = 0.5): 1,000 runs x 2,000 steps.  Target <= 1 s;
(f) swarm: consensus with N = 10,000 robots, 10,000 steps, one run.  Target <= 3 s;
(g) peak resident memory (its own ru_maxrss, bcast.theory.peak_memory) of a subprocess simulating 10,000 runs x
    4,000 steps with the cost history recorded.  Target <= 1 GiB;
(h) ``bcast repro`` (full) as a subprocess.  Target <= 8 s;
(i) ``bcast check`` wall time as a fresh process, for role assignment (target
    <= 10 s) and consensus (target <= 3 s).
(l) ``bcast check`` of the smooth pairwise task of 10 and 20 robots in the plane
    (``sum(i, norm2(x_i - p_i)) + sum(i<j, exp(-norm2(x_i - x_j)))``, grid targets 3 apart;
    :mod:`bcast.theory.conditions.decide_bench`) as fresh processes.  Targets <= 30 s and <= 60 s.
(j) ``bcast check`` of the sum-structured swarm tasks consensus and formation
    at N = 1000, n = 2 as fresh processes (target <= 10 s each; measured by
    :func:`bcast.theory.conditions.sums.swarm_check_bench`, the same sizes when quick).
(m), (n) anytime-valid comparisons (:mod:`bcast.sim.bench_validity`): the paired runs ``bcast compare``
    needs to decide modified vs standard on consensus (median over 20 seeds), and the runs
    ``simulate --halfwidth H`` needs against a fixed-n t interval of the same half-width.
(o) ``simulate`` of the N = 100 pairwise task written with sums (4,950 pairs), 20 runs x 1,000
    steps of the modified controller, against the plain numpy baseline of :mod:`bcast.sim.plain_numpy`
    (:mod:`bcast.sim.swarm_bench`): the baseline's time over the engine's.  Target > 1; the whole
    process warm and with a cold numba cache beside it.
(p) ``bcast check`` of structured tasks at swarm size (issue 26): the pairwise task at N = 50 and 100,
    the pseudo-Huber task at N = 1000, the relative-offset formation at N = 200 with and without its
    anchor, a ``--budget 30`` run and the 20-robot pairwise task written out term by term, each a fresh
    process with its own peak memory (targets 20, 60, 30, 60, 60, 35 and 60 s, <= 2 GiB, C1 and C3
    decided; :data:`bcast.theory.conditions.decide_bench.STRUCTURED_CHECKS`; quick: a tenth of the robots).
(k) a user's first run: :data:`FIRST_SIMULATE` and ``bcast repro`` as subprocesses with
    a cold numba cache (``NUMBA_CACHE_DIR``, a new empty directory each time) beside the
    same with the warm cache ((h) for repro): the cold time over the warm one.  Targets
    <= 4x (simulate) and <= 3x (repro).
"""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

TARGETS = {
    "engine_ratio": 1000.0,
    "process_ratio": 300.0,
    "role_assignment_s": 1.0,
    "swarm_s": 3.0,
    "peak_memory_MiB": 1024.0,
    "repro_full_s": 8.0,
    "check_role_assignment_s": 10.0,
    "check_consensus_s": 3.0,
    "cold_simulate_ratio": 4.0,
    "cold_repro_ratio": 3.0,
    "check_pairwise_10_s": 30.0,
    "check_pairwise_20_s": 60.0,
    "structured_simulate_ratio": 1.0,
}
#: The targets that are floors (ratios); every other one is a ceiling.
AT_LEAST = frozenset({"engine_ratio", "process_ratio", "structured_simulate_ratio"})


def meets(key: str, measured: float) -> bool:
    """Whether ``measured`` meets ``TARGETS[key]`` (a floor for :data:`AT_LEAST`, else a ceiling)."""
    return measured >= TARGETS[key] if key in AT_LEAST else measured <= TARGETS[key]


def target_text(key: str) -> str:
    """The target as the table shows it: the comparison, the number and its unit (x, s or MiB)."""
    unit = key.rsplit("_", 1)[1]
    unit = "x" if unit == "ratio" else " " + unit
    return f"{'>=' if key in AT_LEAST else '<='} {TARGETS[key]:g}{unit}"


#: A newcomer's first simulation (issue 21's command), timed cold and warm by (k).
FIRST_SIMULATE = ("simulate", "--task", "consensus", "--runs", "100", "--iters", "4000", "--seed", "1",
                  "--threshold", "5")

_MEMORY_PROBE = """
import sys
from bcast.sim.engine import simulate
from bcast.theory.gains import CONSENSUS_E, CONSENSUS_GAINS
from bcast.theory.tasks import make_task
runs, iters = int(sys.argv[1]), int(sys.argv[2])
simulate(make_task("consensus"), controller="modified", gains=CONSENSUS_GAINS, e=CONSENSUS_E, runs=runs,
         iters=iters, threshold=5.0, record_cost=True, record_ahat=False)
"""


def _cli(*arguments):
    return [sys.executable, "-m", "bcast.cli", *arguments]


def _simulate_command(runs, iters, backend="auto"):
    return _cli("simulate", "--task", "consensus", "--controller", "modified", "--runs", str(runs),
                "--iters", str(iters), "--threshold", "5", "--backend", backend, "--json", "--quiet")


def _times(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times


def _median_time(fn, repeats):
    return statistics.median(_times(fn, repeats))


def _run(command, env=None):
    return subprocess.run(command, check=True, capture_output=True, text=True, env=env)


def _cold_times(command, repeats) -> tuple:
    """``command``'s seconds with a cold numba cache (a new empty ``NUMBA_CACHE_DIR`` each time), and
    the stderr of the last (its compile notices)."""
    times, err = [], ""
    for _ in range(repeats):
        with tempfile.TemporaryDirectory(prefix="bcast-cold-numba-") as cache:
            env = {**os.environ, "NUMBA_CACHE_DIR": cache}
            t0 = time.perf_counter()
            err = _run(command, env).stderr
            times.append(time.perf_counter() - t0)
    return times, err


def _backend_of(command, env=None) -> str:
    """The backend a ``bcast simulate`` command ran on (its --json config), and auto's note."""
    config = json.loads(_run([*command, "--json"], env).stdout)["config"]
    return config["backend"] + (f" ({config['backend_note']})" if config.get("backend_note") else "")


#: The measurements of :func:`run_all`, (a) to (p): it announces each as it starts.
STEPS = 15


def run_all(*, quick=False, repeats=3, progress=None) -> dict:
    from bcast.sim import engine, plain_loop, reference
    from bcast.theory.gains import CONSENSUS_E, CONSENSUS_GAINS, TABLE1_E, TABLE1_GAINS, paper_gains
    from bcast.theory.tasks import make_task

    started = []

    def say(text):  # a step starts: the bar shows the steps done before it
        if progress is not None:
            progress(text, done=len(started))
        started.append(text)

    consensus = make_task("consensus", N=6, n=2)
    cg = paper_gains(**CONSENSUS_GAINS)
    sizes = {
        "batch_runs": 1000 if quick else 10_000,
        "batch_iters": 1000 if quick else 4000,
        "loop_runs": 2 if quick else 5,
        "numpy_runs": 200 if quick else 10_000,
        "reference_runs": 1 if quick else 2,
        "role_runs": 100 if quick else 1000,
        "role_iters": 500 if quick else 2000,
        "swarm_N": 1000 if quick else 10_000,
        "swarm_iters": 1000 if quick else 10_000,
        "memory_runs": 1000 if quick else 10_000,
        "memory_iters": 1000 if quick else 4000,
    }
    R, K = sizes["batch_runs"], sizes["batch_iters"]
    common = dict(controller="modified", gains=cg, e=CONSENSUS_E, threshold=5.0, record_cost=False,
                  record_ahat=False)
    # (b), (e) and (f) time the compiled engine (numpy where numba cannot run: out["backend"] says)
    backend = "numba" if engine.compiled_backend_missing() is None else "numpy"
    fast = dict(backend=backend)
    out = {"quick": quick, "repeats": repeats, "sizes": sizes, "targets": TARGETS, "backend": backend}

    say("(a) the plain Python loop ...")
    L = sizes["loop_runs"]
    x0, targets = consensus.x0.tolist(), consensus.targets.tolist()
    t_loop = _median_time(
        lambda: plain_loop.consensus_runs(x0, targets, CONSENSUS_GAINS, CONSENSUS_E, K, 5.0, L), repeats) / L

    say("(b) the engine alone ...")
    engine.simulate(consensus, runs=2, iters=10, **common, **fast)  # load the kernel outside the timing
    t_engine = _median_time(lambda: engine.simulate(consensus, runs=R, iters=K, seed=0, **common, **fast),
                            repeats) / R
    NR = sizes["numpy_runs"]
    t_numpy = _median_time(lambda: engine.simulate(consensus, runs=NR, iters=K, seed=0, backend="numpy", **common),
                           1 if not quick else repeats) / NR
    F = sizes["reference_runs"]
    t_ref = _median_time(lambda: reference.simulate(consensus, runs=F, iters=K, seed=0, **common), 1) / F
    out["throughput"] = {
        "plain_loop_s_per_run": t_loop,
        "engine_s_per_run": t_engine,
        "engine_ratio": t_loop / t_engine,
        "numpy_backend_s_per_run": t_numpy,
        "numpy_backend_ratio": t_loop / t_numpy,
        "reference_s_per_run": t_ref,
        "engine_over_reference": t_ref / t_engine,
    }

    say("(c) the whole bcast simulate process ...")
    command = _simulate_command(R, K)
    process_times = _times(lambda: _run(command), repeats + 1)  # the first may compile (cold cache)
    t_process = statistics.median(process_times[1:])
    out["process"] = {"seconds": t_process, "first_seconds": process_times[0],
                      "s_per_run": t_process / R, "ratio": t_loop * R / t_process,
                      "backend": _backend_of(command[:-2])}

    say("(d) start-up ...")
    out["startup"] = {
        backend: {"seconds": _median_time(lambda: _run(_simulate_command(1, 0, backend)), repeats)}
        for backend in ("numba", "numpy")
    }
    out["startup"]["version"] = {"seconds": _median_time(lambda: _run(_cli("--version")), repeats)}

    say("(e) role assignment ...")
    role = make_task("role-assignment")
    tg = paper_gains(**TABLE1_GAINS)
    role_kw = dict(controller="modified", gains=tg, e=TABLE1_E, runs=sizes["role_runs"], iters=sizes["role_iters"],
                   seed=0, record_cost=False, record_ahat=False, **fast)
    engine.simulate(role, **{**role_kw, "runs": 1, "iters": 2})
    out["role_assignment"] = {"seconds": _median_time(lambda: engine.simulate(role, **role_kw), repeats)}

    say("(f) swarm ...")
    swarm = make_task("consensus", N=sizes["swarm_N"], n=2)
    engine.simulate(swarm, runs=1, iters=2, seed=0, **common, **fast)
    out["swarm"] = {"seconds": _median_time(
        lambda: engine.simulate(swarm, runs=1, iters=sizes["swarm_iters"], seed=0, **common, **fast), repeats)}

    say("(g) peak memory ...")
    from bcast.theory.peak_memory import run_own_peak

    code, peak = run_own_peak([sys.executable, "-c", _MEMORY_PROBE, str(sizes["memory_runs"]), str(sizes["memory_iters"])],
                              capture_output=True)
    if code != 0:
        raise RuntimeError(f"the memory probe exited with {code}")
    out["memory"] = {"peak_MiB": peak}

    say("(h) bcast repro ...")
    with tempfile.TemporaryDirectory() as tmp:
        target = os.path.join(tmp, "repro")
        repro = _cli("repro", "--out", target, *(["--quick"] if quick else []))
        out["repro"] = {"seconds": _median_time(lambda: _run(repro), 1 if quick else repeats),
                        "preset": "quick" if quick else "full"}

    say("(i) bcast check ...")
    out["check"] = {}
    for task_name in ("role-assignment", "consensus"):
        check = _cli("check", "--task", task_name, "--json")
        out["check"][task_name] = {"seconds": _median_time(lambda: _run(check), 1 if quick else repeats)}

    say("(j) bcast check on swarms ...")
    from bcast.theory.conditions.sums import swarm_check_bench  # bcast check at N = 1000, n = 2
    out["check_swarm"] = swarm_check_bench(1 if quick else repeats)

    say("(l) bcast check of smooth pairwise tasks ...")
    from bcast.theory.conditions.decide_bench import PAIRWISE, grid_targets
    out["check_pairwise"] = {}
    for N in (10, 20):
        targets = ";".join(",".join(f"{v:g}" for v in row) for row in grid_targets(N))
        pairwise = _cli("check", "--task-expr", PAIRWISE, "--targets", targets, "--json")
        out["check_pairwise"][str(N)] = {"seconds": _median_time(lambda: _run(pairwise), 1 if quick else repeats)}

    say("(o) simulate a structured swarm task ...")
    from bcast.sim.swarm_bench import structured_simulate_bench
    out["structured_simulate"] = structured_simulate_bench(quick=quick, repeats=repeats)

    say("(p) bcast check of structured tasks at swarm size ...")
    from bcast.theory.conditions.decide_bench import structured_check_bench
    out["check_structured"] = structured_check_bench(1 if quick else repeats, quick=quick)

    say("(k) the first run, with a cold numba cache ...")
    first = _cli(*FIRST_SIMULATE)
    _run(first)  # the warm figure's cache holds the kernel (if auto wants it)
    warm = _median_time(lambda: _run(first), repeats)
    cold_times, cold_err = _cold_times(first, repeats)
    with tempfile.TemporaryDirectory(prefix="bcast-cold-numba-") as cache:
        cold_backend = _backend_of(first, {**os.environ, "NUMBA_CACHE_DIR": cache})
    out["first_run"] = {"simulate": {
        "command": "bcast " + " ".join(FIRST_SIMULATE), "warm_seconds": warm,
        "cold_seconds": statistics.median(cold_times), "ratio": statistics.median(cold_times) / warm,
        "warm_backend": _backend_of(first), "cold_backend": cold_backend, "cold_notices": cold_err.splitlines()}}
    with tempfile.TemporaryDirectory() as tmp:
        target = os.path.join(tmp, "repro")
        repro = _cli("repro", "--out", target, *(["--quick"] if quick else []))
        cold_times, cold_err = _cold_times(repro, 1 if quick else repeats)
    warm = out["repro"]["seconds"]
    out["first_run"]["repro"] = {"preset": out["repro"]["preset"], "warm_seconds": warm,
                                 "cold_seconds": statistics.median(cold_times),
                                 "ratio": statistics.median(cold_times) / warm,
                                 "cold_notices": [line for line in cold_err.splitlines() if "compiling" in line]}

    say("(m), (n) anytime-valid comparisons ...")
    from bcast.sim import bench_validity

    validity_sizes = bench_validity.SIZES[bool(quick)]
    out["validity"] = {"power": bench_validity.power(validity_sizes["power_seeds"], backend),
                       "price": bench_validity.price_of_validity(validity_sizes["halfwidths"], backend)}

    measured = {
        "engine_ratio": out["throughput"]["engine_ratio"],
        "process_ratio": out["process"]["ratio"],
        "role_assignment_s": out["role_assignment"]["seconds"],
        "swarm_s": out["swarm"]["seconds"],
        "peak_memory_MiB": out["memory"]["peak_MiB"],
        "repro_full_s": out["repro"]["seconds"],
        "check_role_assignment_s": out["check"]["role-assignment"]["seconds"],
        "check_consensus_s": out["check"]["consensus"]["seconds"],
        "cold_simulate_ratio": out["first_run"]["simulate"]["ratio"],
        "cold_repro_ratio": out["first_run"]["repro"]["ratio"],
        "check_pairwise_10_s": out["check_pairwise"]["10"]["seconds"],
        "check_pairwise_20_s": out["check_pairwise"]["20"]["seconds"],
        "structured_simulate_ratio": out["structured_simulate"]["ratio"],
    }
    out["verdicts"] = {key: meets(key, value) for key, value in measured.items()}
    # The targets are set for the full sizes: a quick run's verdicts are kept for the record, not judged.
    out["judged"] = not quick
    if quick:
        out["note"] = "quick sizes: the targets apply to the full sizes only, so nothing is judged"
    return out


def format_table(results: dict) -> str:
    s, tp, pr = results["sizes"], results["throughput"], results["process"]
    v = results["verdicts"]
    judged = results.get("judged", not results["quick"])

    def mark(ok):
        if not judged:
            return "(quick: not judged)"
        return "meets" if ok else "MISSES"

    runs = f"{s['batch_runs']} runs x {s['batch_iters']} steps"
    rows = [
        ("(a) plain Python loop (baseline)", f"{1e3 * tp['plain_loop_s_per_run']:.1f} ms per run", "", ""),
        ("(b) engine alone", f"{tp['engine_ratio']:.0f}x the plain loop ({1e6 * tp['engine_s_per_run']:.1f} us per "
         f"run, {results['backend']} backend, {runs})", target_text("engine_ratio"), mark(v["engine_ratio"])),
        ("    numpy backend", f"{tp['numpy_backend_ratio']:.0f}x the plain loop "
         f"({1e6 * tp['numpy_backend_s_per_run']:.0f} us per run)", "", ""),
        ("    engine vs reference simulator", f"{tp['engine_over_reference']:.0f}x the literal oracle "
         f"({1e3 * tp['reference_s_per_run']:.0f} ms per run; not the baseline)", "", ""),
        ("(c) whole bcast simulate process", f"{pr['ratio']:.0f}x the plain loop ({pr['seconds']:.2f} s for {runs}, "
         f"start-up and JIT included; first run {pr['first_seconds']:.2f} s)", target_text("process_ratio"), mark(v["process_ratio"])),
        ("(d) start-up", f"bcast simulate {results['startup']['numba']['seconds']:.2f} s (--backend numba), "
         f"{results['startup']['numpy']['seconds']:.2f} s (--backend numpy); bcast --version "
         f"{results['startup']['version']['seconds']:.2f} s", "", ""),
        ("(e) role assignment", f"{results['role_assignment']['seconds']:.2f} s "
         f"({s['role_runs']} runs x {s['role_iters']} steps)", target_text("role_assignment_s"), mark(v["role_assignment_s"])),
        ("(f) swarm", f"{results['swarm']['seconds']:.2f} s (N={s['swarm_N']}, {s['swarm_iters']} steps)",
         target_text("swarm_s"), mark(v["swarm_s"])),
        ("(g) peak memory", f"{results['memory']['peak_MiB']:.0f} MiB resident "
         f"({s['memory_runs']} runs x {s['memory_iters']} steps, cost history kept)", target_text("peak_memory_MiB"),
         mark(v["peak_memory_MiB"])),
        ("(h) bcast repro", f"{results['repro']['seconds']:.2f} s ({results['repro']['preset']})", target_text("repro_full_s"),
         mark(v["repro_full_s"])),
        ("(i) bcast check role-assignment", f"{results['check']['role-assignment']['seconds']:.2f} s",
         target_text("check_role_assignment_s"), mark(v["check_role_assignment_s"])),
        ("(i) bcast check consensus", f"{results['check']['consensus']['seconds']:.2f} s",
         target_text("check_consensus_s"), mark(v["check_consensus_s"])),
    ]
    from bcast.theory.conditions.sums import swarm_check_rows
    rows += swarm_check_rows(results)
    for N in ("10", "20"):
        rows.append((f"(l) bcast check pairwise N={N}, n=2", f"{results['check_pairwise'][N]['seconds']:.2f} s "
                     "(attraction to grid targets plus pairwise Gaussian repulsion, C1-C5 decided or not)",
                     target_text(f"check_pairwise_{N}_s"), mark(v[f"check_pairwise_{N}_s"])))
    from bcast.sim.swarm_bench import structured_simulate_rows
    rows += structured_simulate_rows(results, mark, target_text)
    from bcast.theory.conditions.decide_bench import structured_check_rows
    rows += structured_check_rows(results)
    first = results["first_run"]
    sim, repro = first["simulate"], first["repro"]
    rows += [
        ("(k) first bcast simulate, cold cache", f"{sim['ratio']:.1f}x its warm time ({sim['cold_seconds']:.2f} s cold, "
         f"{sim['warm_seconds']:.2f} s warm; {sim['command'].split(' ', 1)[1]})", target_text("cold_simulate_ratio"),
         mark(v["cold_simulate_ratio"])),
        ("    backend it ran on", f"cold: {sim['cold_backend'].split(' ', 1)[0]}, warm: "
         f"{sim['warm_backend'].split(' ', 1)[0]} (auto, by cost; the JSON has auto's notes)", "", ""),
        ("(k) first bcast repro, cold cache", f"{repro['ratio']:.1f}x its warm time ({repro['cold_seconds']:.2f} s cold, "
         f"{repro['warm_seconds']:.2f} s warm, {repro['preset']})", target_text("cold_repro_ratio"),
         mark(v["cold_repro_ratio"])),
    ]
    from bcast.sim.bench_validity import rows as validity_rows

    rows += validity_rows(results)
    width = [max(len(r[i]) for r in rows) for i in range(4)]
    lines = [f"bcast bench ({'quick' if results['quick'] else 'full'}, median of {results['repeats']})"]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, width)).rstrip() for r in rows]
    if results.get("note"):
        lines.append("note: " + results["note"])
    return "\n".join(lines)


__all__ = ["TARGETS", "format_table", "run_all"]
