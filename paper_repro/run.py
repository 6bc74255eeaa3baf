"""``reproduce(out, quick=..., seed=...)``: every numerical result of the paper.

Writes ``report.md``, ``tables.json`` and ``fig4.png`` .. ``fig9.png`` into
``out``.  ``out`` is checked before computing, and the files are published
together by :class:`bcast.files.StagedOutput` (report.md last), so a failed or
interrupted run leaves an existing report untouched.
"""
from __future__ import annotations

import json
import os
import time

import numpy as np

from bcast import files
from bcast.jsonio import to_jsonable
from bcast.errors import InputError
from bcast.paper_repro import experiments, figures, report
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

#: Every file reproduce writes, in publishing order (report.md last).
FILES = (*(f"fig{i}.png" for i in range(4, 10)), TABLES, REPORT)


def check_out_dir(out) -> str:
    """The absolute output directory for :data:`FILES`; InputError (one line) when it cannot be one.

    :func:`bcast.files.check_out_dir`: refuses a dangling symlink, a file in place of the
    directory, a directory (or anything but a regular file) where one of the files goes,
    and an unwritable directory or parent -- before anything is computed.
    """
    return files.check_out_dir(out, FILES)


def background_work(config: ReproConfig) -> tuple[dict, dict, dict]:
    """The symbolic work that needs no simulation result: the shared conditions (C1, C3, C5 per task)
    and the proof checks.  Returns (shared conditions, proofs, timings); runs in a worker process."""
    tasks = experiments.make_tasks()
    timings = {}
    start = time.perf_counter()
    shared = experiments.shared_conditions(tasks)
    timings["conditions (C1, C3, C5 per task)"] = time.perf_counter() - start
    start = time.perf_counter()
    proofs = experiments.proofs(config, tasks)
    timings["proof checks"] = time.perf_counter() - start
    return shared, proofs, timings


def _start_background(config):
    """The background work on a second core (a spawned process: forking after the compiled kernels
    started their threads is unsafe), or None when no process can be started (then it runs inline)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    try:
        pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))
        return pool, pool.submit(background_work, config)
    except (OSError, NotImplementedError, PermissionError):  # e.g. no /dev/shm: the same work, inline
        return None, None


def compute(config: ReproConfig, log=None) -> dict:
    """Run every experiment; plain data (arrays only inside ``figure_data``).

    The symbolic checks that need no simulation (:func:`background_work`) run in a worker
    process while the simulations run here; every result is a deterministic function of the
    config, so the outcome is the same as running them one after the other.
    """
    log = log or (lambda message: None)
    tasks = experiments.make_tasks()
    results = {"seeds": config.seeds()}
    pool, pending = _start_background(config)
    steps = (
        ("role-assignment figures (4-7)", "role", experiments.role_assignment_figures),
        ("consensus figures (8-9)", "consensus", experiments.consensus_figures),
        ("Table 2", "table2", experiments.table2),
        ("Table 3", "table3", experiments.table3),
        ("reading sensitivity", "reading_sensitivity", experiments.reading_sensitivity),
    )
    timings = {}
    try:
        for label, key, fn in steps:
            start = time.perf_counter()
            results[key] = fn(config, tasks)
            timings[key] = time.perf_counter() - start
            log(f"{label}: {timings[key]:.1f} s")
        start = time.perf_counter()
        shared, results["proofs"], background = pending.result() if pending is not None else background_work(config)
        for label, seconds in background.items():
            log(f"{label}: {seconds:.1f} s" + (" (in parallel)" if pending is not None else ""))
        results["conditions"] = experiments.conditions(config, tasks, _collect_c2_evidence(results), shared)
        timings["conditions and proofs (after the simulations)"] = time.perf_counter() - start
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    results["timings"] = {**timings, **background}
    results["figure_data"] = {"role": results.pop("role"), "consensus": results.pop("consensus")}
    results["figure_sentences"] = report.figure_sentences(**results["figure_data"])
    return results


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


def write_outputs(directory: str, results, config) -> list[str]:
    """Write every file into directory; returns the file names (report.md last)."""
    figure_files = figures.draw_all(directory, results["figure_data"]["role"], results["figure_data"]["consensus"],
                                    TABLE1["x0"], TABLE1["targets"], config.cost_rule)
    with open(os.path.join(directory, TABLES), "w", encoding="utf-8") as handle:
        json.dump(tables_json(results, config), handle, indent=2, allow_nan=False)
        handle.write("\n")
    with open(os.path.join(directory, REPORT), "w", encoding="utf-8") as handle:
        handle.write(report.render(results, config, figure_files))
    return [*figure_files.values(), TABLES, REPORT]


def publish(staging: str, out: str, names) -> None:
    """Move the staged files into out, report.md last (:class:`bcast.files.StagedOutput` does it for reproduce)."""
    os.makedirs(out, exist_ok=True)
    ordered = [name for name in names if name != REPORT] + [REPORT]
    for name in ordered:
        os.replace(os.path.join(staging, name), os.path.join(out, name))


def reproduce(out, *, quick: bool = False, seed: int = 0, log=None) -> dict:
    """Regenerate the paper's numerical results into ``out``; returns the results.

    ``out`` is checked before anything is computed (:func:`check_out_dir`); the files are
    written into a staging directory beside it and published together
    (:class:`bcast.files.StagedOutput`: a new directory appears at once, into an existing
    one report.md moves last), so a failed or interrupted run leaves ``out`` as it was, and
    a killed run's staging directory is removed by the next run.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"--seed must be a non-negative integer, got {seed!r}")
    check_out_dir(out)
    config = ReproConfig.make(quick=bool(quick), seed=int(seed))
    with np.errstate(all="ignore"):
        results = compute(config, log)
    with files.StagedOutput(out, FILES) as staging:
        names = write_outputs(staging, results, config)
        unexpected = set(names) - set(FILES)
        if unexpected:  # a programming error: FILES must list every file
            raise RuntimeError(f"reproduce wrote undeclared files {sorted(unexpected)}")
    return results
