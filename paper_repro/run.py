"""``reproduce(out, quick=..., seed=...)``: every numerical result of the paper.

Writes ``report.md``, ``tables.json`` and ``fig4.png`` .. ``fig9.png`` into
``out``.  ``out`` is checked before computing, and the files are published
together by :class:`bcast.files.StagedOutput` (report.md last), so a failed or
interrupted run leaves an existing report untouched.
"""
from __future__ import annotations

import contextlib
import functools
import json
import os
import sys
import time

import numpy as np

from bcast import files
from bcast.jsonio import to_jsonable
from bcast.errors import InputError
from bcast.paper_repro import experiments, figures, report
from bcast.sim import engine
from bcast.sim.kernels import KernelSpec
from bcast.paper_repro.config import CHOICES, ReproConfig
from bcast.paper_repro.paper_numbers import TABLE1

REPORT = "report.md"
TABLES = "tables.json"
#: The JSON Schema (draft 2020-12) of tables.json, shipped as package data.
TABLES_SCHEMA = "schemas/tables.schema.json"


def tables_schema() -> dict:
    """The JSON Schema of tables.json (``bcast/schemas/tables.schema.json``)."""
    from importlib.resources import files

    return json.loads(files("bcast").joinpath(TABLES_SCHEMA).read_text(encoding="utf-8"))

def files_for(format: str = "png") -> tuple[str, ...]:
    """Every file reproduce writes with figures in ``format``, in publishing order (report.md last)."""
    return (*(f"fig{i}.{format}" for i in range(4, 10)), TABLES, REPORT)


#: Every file reproduce writes (PNG figures), in publishing order (report.md last).
FILES = files_for()


def check_out_dir(out, format: str = "png") -> str:
    """The absolute output directory for :func:`files_for` ``(format)``; InputError (one line) when it cannot be one.

    :func:`bcast.files.check_out_dir`: refuses a dangling symlink, a file in place of the
    directory, a directory (or anything but a regular file) where one of the files goes,
    and an unwritable directory or parent (probed by creating an entry) -- before anything
    is computed.
    """
    return files.check_out_dir(out, files_for(format))


def symbolic_jobs() -> list[tuple]:
    """The symbolic work that needs no simulation result, costliest first: ("proofs", label) per
    case of :data:`experiments.PROOF_CASES`, then ("condition", scope, key) per
    :func:`experiments.condition_jobs`."""
    return [("proofs", label) for label in experiments.PROOF_CASES] + \
        [("condition", scope, key) for scope, key in experiments.condition_jobs()]


@functools.cache
def _process_tasks() -> dict:
    """The tasks, once per worker process (their derivatives are then derived once)."""
    return experiments.make_tasks()


#: The compiled kernels the simulations run on, in the order they are first needed (role
#: assignment's figures, then consensus's); every experiment uses the Bernoulli law and the identity
#: feedback, and every controller and limit runs on these (tests/test_repro_run.py checks the list
#: against what a reproduction asks the engine for).
KERNELS = (KernelSpec("role-assignment", "bernoulli", "identity"), KernelSpec("consensus", "bernoulli", "identity"))


def run_symbolic_job(config: ReproConfig, job: tuple, tasks: dict | None = None):
    """One entry of :func:`symbolic_jobs`: a proofs dict or a condition's Verdict (a deterministic
    function of the job, in whichever process it runs); or ("kernel", spec): compile a kernel into
    numba's cache (the seconds it took)."""
    if job[0] == "kernel":
        from bcast.sim.warmup import compile_specs

        return compile_specs([job[1]])[0][1]
    tasks = _process_tasks() if tasks is None else tasks
    if job[0] == "proofs":
        return experiments.proof_case(config, tasks, job[1])
    return experiments.run_condition_job(tasks, job[1], job[2])


def _serve(connection, config: ReproConfig) -> None:
    """The worker process: run each job received, send back ("ok", result) or ("error", text)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to report; it ends us
    while (job := connection.recv()) is not None:
        try:
            connection.send(("ok", run_symbolic_job(config, job)))
        except Exception as exc:  # the parent runs the job itself and reports what goes wrong there
            connection.send(("error", f"{type(exc).__name__}: {exc}"))


class _SymbolicWork:
    """:func:`symbolic_jobs` on a second core while this process simulates.

    One spawned worker process (forking after the compiled kernels started their threads is
    unsafe) is fed the jobs one at a time from the costly end by a thread of this process;
    :meth:`finish` runs here, from the cheap end, every job not yet handed out, so the two
    processes meet in the middle.  A job the worker cannot do (it failed, or the worker could
    not start or died) also runs here.  The idle worker is then terminated: its interpreter's
    teardown would only delay the exit.

    Before its symbolic jobs, the worker compiles ``kernels`` (specs numba's cache lacks) while
    this process simulates: each is announced to the engine (:func:`bcast.sim.engine.compiling_elsewhere`),
    which meanwhile runs a request on numpy when that is cheaper than waiting for the kernel, and
    otherwise waits for it rather than compiling it twice.
    """

    def __init__(self, config: ReproConfig, kernels: tuple = ()):
        import collections
        import multiprocessing
        import threading

        self.config, self.lock, self.results, self.handed_back = config, threading.Lock(), {}, []
        self.waiting = collections.deque(symbolic_jobs())
        self.jobs = tuple(self.waiting)
        self.process = self.feeder = None
        self.kernels = collections.deque(kernels)
        self.pending = {}
        try:
            context = multiprocessing.get_context("spawn")
            self.connection, theirs = context.Pipe()
            self.process = context.Process(target=_serve, args=(theirs, config), daemon=True,
                                           name="bcast-repro-symbolic")
            self.process.start()
            theirs.close()
        except (OSError, NotImplementedError, PermissionError):  # e.g. no /dev/shm: all of it here
            self.process = None
            return
        from bcast.sim import kernels as kernel_cache

        for spec in self.kernels:
            estimate = kernel_cache.compile_estimate(spec)
            self.pending[spec] = engine.compiling_elsewhere(spec, estimate.seconds)
            print(engine.compiling_notice(spec, estimate, where="in the worker process, meanwhile"),
                  file=sys.stderr, flush=True)
        self.feeder = threading.Thread(target=self._feed, daemon=True, name="bcast-repro-feeder")
        self.feeder.start()

    def _take(self, costliest: bool):
        with self.lock:
            if not self.waiting:
                return None
            return self.waiting.popleft() if costliest else self.waiting.pop()

    def _compile_kernels(self) -> None:
        """The worker's first jobs: the kernels, each announced done (compiled or not) when it returns."""
        from multiprocessing.connection import wait

        while self.kernels:
            spec = self.kernels.popleft()
            try:
                self.connection.send(("kernel", spec))
                if self.connection in wait([self.connection, self.process.sentinel]):
                    self.connection.recv()  # ("ok", seconds) or ("error", text): this process compiles then
            finally:
                self.pending[spec].done()

    def _feed(self) -> None:
        from multiprocessing.connection import wait

        job = None
        try:
            self._compile_kernels()
            while (job := self._take(costliest=True)) is not None:
                self.connection.send(job)
                if self.connection not in wait([self.connection, self.process.sentinel]):
                    raise EOFError  # the worker died without answering
                status, value = self.connection.recv()
                if status == "ok":
                    self.results[job] = value
                else:
                    self.handed_back.append(job)  # this process runs it (and reports its error)
                job = None
        except (OSError, EOFError, ValueError):  # the worker is gone: this process does the rest
            if job is not None:
                self.handed_back.append(job)
        finally:
            for pending in self.pending.values():  # a kernel never compiled there: compiled here if need be
                pending.done()

    def finish(self, tasks: dict) -> tuple[dict, int]:
        """{job: result} for every job, and how many ran in the worker."""
        done = {}
        while (job := self._take(costliest=False)) is not None:
            done[job] = run_symbolic_job(self.config, job, tasks)
        if self.feeder is not None:
            self.feeder.join()  # the worker's last job
        for job in self.handed_back:
            done[job] = run_symbolic_job(self.config, job, tasks)
        done.update(self.results)
        return {job: done[job] for job in self.jobs}, len(self.results)

    def close(self) -> None:
        if self.process is not None:
            self.process.terminate()  # idle (or interrupted): nothing of it is still wanted
            self.process.join()
            self.process = None
            self.connection.close()


#: The simulation steps of :func:`compute`, in order: (label, results key, experiments function).
SIMULATION_STEPS = (
    ("role-assignment figures (4-7)", "role", "role_assignment_figures"),
    ("consensus figures (8-9)", "consensus", "consensus_figures"),
    ("Table 2", "table2", "table2"),
    ("Table 3", "table3", "table3"),
    ("reading sensitivity", "reading_sensitivity", "reading_sensitivity"),
)
#: How many times :func:`compute` calls ``log``, once per finished step: the simulation steps,
#: then the figures, the symbolic checks and the conditions per gain set.
LOGGED_STEPS = len(SIMULATION_STEPS) + 3


def compute(config: ReproConfig, log=None) -> dict:
    """Run every experiment; plain data (arrays only inside ``figure_data``, PNG bytes in
    ``figure_png``).

    The symbolic checks that need no simulation (:func:`symbolic_jobs`) run in a worker process
    while the simulations run and the figures are drawn here (:class:`_SymbolicWork`); every
    result is a deterministic function of the config, so the outcome is the same as running
    them one after the other.
    """
    log = log or (lambda message: None)
    tasks = experiments.make_tasks()
    results = {"seeds": config.seeds()}
    uncached = _uncached_kernels()
    # the first kernel needed compiles here (the simulations wait for it); the worker compiles the rest
    symbolic = _SymbolicWork(config, kernels=uncached[1:])
    if uncached:
        from bcast.sim.warmup import compile_specs

        compile_specs(uncached[:1], notice=True)
    timings = {}

    def timed(label, key, fn):
        start = time.perf_counter()
        value = fn()
        timings[key] = time.perf_counter() - start
        log(f"{label}: {timings[key]:.1f} s")
        return value

    try:
        with engine.kernel_threads(1) if symbolic.process is not None else contextlib.nullcontext():
            for label, key, name in SIMULATION_STEPS:
                results[key] = timed(label, key, lambda: getattr(experiments, name)(config, tasks))
        results["figure_png"] = timed("drawing fig4-fig9", "figures", lambda: figures.render_all(
            results["role"], results["consensus"], TABLE1["x0"], TABLE1["targets"], config.cost_rule))
        start = time.perf_counter()
        done, in_worker = symbolic.finish(tasks)
        timings["symbolic checks (after the simulations)"] = time.perf_counter() - start
        log(f"symbolic checks (conditions, proofs): {len(done)} jobs, {in_worker} of them run meanwhile in a "
            f"worker process; {timings['symbolic checks (after the simulations)']:.1f} s more here")
    finally:
        symbolic.close()
    precomputed = {job[1:]: value for job, value in done.items() if job[0] == "condition"}
    results["proofs"] = {label: done["proofs", label] for label in experiments.PROOF_CASES}
    results["conditions"] = timed("conditions per gain set", "conditions", lambda: experiments.conditions(
        config, tasks, _collect_c2_evidence(results), precomputed))
    results["timings"] = timings
    results["figure_data"] = {"role": results.pop("role"), "consensus": results.pop("consensus")}
    results["figure_sentences"] = report.figure_sentences(**results["figure_data"])
    return results


def _uncached_kernels() -> tuple:
    """:data:`KERNELS` that numba's cache does not hold (none without numba: numpy runs everything)."""
    from bcast.sim import kernels as kernel_cache

    if engine.compiled_backend_missing():
        return ()
    return tuple(spec for spec in KERNELS if kernel_cache.is_cached(spec) is False)


def _collect_c2_evidence(results) -> dict:
    """C2 evidence per gain-set name (bcast.theory.gains.PAPER_GAIN_SETS), taken out of
    the results (it holds per-run lists that tables.json does not need)."""
    evidence = {"table1": results["role"].pop("c2_evidence"),
                "consensus": results["table3"].pop("c2_evidence")}
    for index, row in enumerate(results["table2"], start=1):
        evidence[f"table2-row{index}"] = row.pop("c2_evidence")
    return evidence


def _figure_summary(figure_data) -> dict:
    """The figures' numbers for tables.json (no arrays)."""
    out = {}
    for task, data in figure_data.items():
        out[task] = {**{k: v for k, v in data.items() if k != "controllers"}, "controllers": {
            c: {k: v for k, v in entry.items() if k not in ("cost", "snapshots")}
            for c, entry in data["controllers"].items()}}
    return out


def _jsonable(value):
    return to_jsonable(value)


def tables_json(results, config) -> dict:
    return _jsonable({
        "table2": results["table2"],
        "table3": results["table3"],
        "conditions": results["conditions"],
        "proofs": results["proofs"],
        "figures": _figure_summary(results["figure_data"]),
        "figure_verdicts": results["figure_sentences"],
        "discrepancies": report.discrepancies(results),
        "seeds": results["seeds"],
        "config": config.to_json(),
        "choices": CHOICES,
        "readings": dict(report.READINGS),
        "reading_sensitivity": results["reading_sensitivity"],
    })


def write_outputs(directory: str, results, config, format: str = "png") -> list[str]:
    """Write every file into directory (figures in ``format``); returns the file names (report.md last)."""
    figure_files = figures.draw_all(directory, results["figure_data"]["role"], results["figure_data"]["consensus"],
                                    TABLE1["x0"], TABLE1["targets"], config.cost_rule,
                                    results.get("figure_png") if format == "png" else None, format=format)
    with open(os.path.join(directory, TABLES), "w", encoding="utf-8") as handle:
        json.dump(tables_json(results, config), handle, indent=2, allow_nan=False)
        handle.write("\n")
    with open(os.path.join(directory, REPORT), "w", encoding="utf-8") as handle:
        handle.write(report.render(results, config, figure_files))
    return [*figure_files.values(), TABLES, REPORT]


def reproduce(out, *, quick: bool = False, seed: int = 0, log=None, format: str = "png") -> dict:
    """Regenerate the paper's numerical results into ``out``; returns the results.

    ``out`` is checked before anything is computed (:func:`check_out_dir`); the files are
    written into a staging directory beside it and published together
    (:class:`bcast.files.StagedOutput`: a new directory appears at once, into an existing
    one report.md moves last), so a failed or interrupted run leaves ``out`` as it was, and
    a killed run's staging directory is removed by the next run.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"--seed must be a non-negative integer, got {seed!r}")
    check_out_dir(out, format)
    config = ReproConfig.make(quick=bool(quick), seed=int(seed))
    with np.errstate(all="ignore"):
        results = compute(config, log)
    declared = files_for(format)
    with files.StagedOutput(out, declared) as staging:
        names = write_outputs(staging, results, config, format=format)
        unexpected = set(names) - set(declared)
        if unexpected:  # a programming error: FILES must list every file
            raise RuntimeError(f"reproduce wrote undeclared files {sorted(unexpected)}")
    return results
