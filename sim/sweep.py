"""``bcast sweep``: many gain sets (cells) x many runs, in chunks, locally or on a Dask cluster.

A sweep is a :class:`SweepSpec` (:func:`make_sweep` validates every input
before anything runs) executed by :func:`run_sweep` into a :class:`SweepResult`
whose :meth:`~SweepResult.rows` are the per-cell table.  The cells and their
numbering are :mod:`bcast.sim.sweep_grid`'s.

Random streams.  Cell c's run r is run r of ``make_config(..., stream_key=(c,),
first_run=r)``, i.e. it draws from ``SeedSequence(seed, spawn_key=(c, r))``
(:func:`bcast.sim.config.run_streams`), whatever the chunking, the number of
workers or the scheduler.  ``streams="common"`` (used by ``bcast design``)
gives every cell the same streams, ``spawn_key=(*stream_base, r)``: common
random numbers, so cells are compared on the same perturbation draws.

Chunks (:func:`plan_chunks`).  The work is cut into chunks of (consecutive
cells) x (a range of runs), each meant to take about :data:`CHUNK_TARGET_SECONDS`
(0.1-1 s).  The rule uses a fixed model of the engine's cost, measured on a
2-core machine (never the current machine's speed, so the same arguments always
give the same chunks and the same store keys):

    seconds(cells, runs) = cells * iters * (STEP_SECONDS + runs * W * ELEMENT_SECONDS)

with W = :func:`bcast.sim.config.state_work`, the elements one evaluation of J
touches (N n, and N N n for role assignment, whose J multiplies over all
targets).  Runs per chunk: the most that fit in the target (at least
1, at most the cell's runs), then evened out over the pieces.  When a whole
cell takes less than :data:`CHUNK_MIN_SECONDS`, a chunk holds as many
consecutive cells as fit in the target.  Steps are never split, so with very
long runs (iters above ~ 25,000) one run alone can exceed 1 s.
``chunk_runs`` overrides the rule (and so the store keys).

Execution.  Chunks run in this process by default, in a local process pool with
``workers > 1`` (``concurrent.futures.ProcessPoolExecutor``), or on an existing
Dask cluster with ``client`` (a ``distributed.Client``; Dask is the optional
extra ``pip install -e '.[dask]'`` and is imported only then).  A chunk's result
is a pure function of its inputs, and chunks are assembled by position, so the
result is bit-identical whatever runs them.

Store (:class:`ChunkStore`).  Each finished chunk is written to
``DIR/<key[:2]>/<key>.npz`` (atomically) under the SHA-256 of its *key text*
(:func:`chunk_key`): canonical JSON of the format version
:data:`SWEEP_FORMAT`, a digest of the simulation code (the ``.py`` files of
``bcast.sim`` and ``bcast.theory``, all but figures, statistics and checks applied after
assembly: :data:`NOT_IN_CODE_DIGEST`), the engine, the task (name, N, n, params,
reading, SHA-256 of x0 and of the targets), the feedback, iters, seed,
threshold, bound, radius, the run range (first run and count) and, per cell,
its stream key (the cell index), controller and resolved keywords,
perturbation and parameters, and exact gains.  The key text is stored in the
file and compared on reading.  A re-run with the same arguments loads the
stored chunks and computes only the missing ones; the result is identical to
an uninterrupted run.

Limits (one-line InputError naming the limit, before anything runs):
:data:`~bcast.sim.sweep_grid.MAX_CELLS` cells, :data:`MAX_TOTAL_RUNS` runs,
:data:`MAX_CORE_HOURS` core-hours by the cost model, :data:`MAX_CHUNKS` chunks.
Per-cell figures and their intervals: :meth:`SweepResult.cell_summary` and
:mod:`bcast.sim.stats`; on common streams, cells compared run by run:
:meth:`SweepResult.paired` (:mod:`bcast.sim.paired`).
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import time
import zipfile
from dataclasses import dataclass, field, replace
from fractions import Fraction
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from bcast.errors import InputError, refuse_unknown_keywords
from bcast.jsonio import to_jsonable
from bcast.sim import stats
from bcast.sim.paired import METHODS as PAIRED_METHODS
from bcast.sim.paired import paired_comparison
from bcast.sim.config import state_work
from bcast.sim.sweep_grid import GAIN_KEYS, Axis, build_cells, check_cell_count, decimal_text, parse_fixed, \
    parse_grid, read_gain_sets

#: Version of the chunk files and of their key text; bump it when either changes.
SWEEP_FORMAT = 1
#: Cost model of the engine (seconds), measured on a 2-core machine: per step, and per run x element x step.
STEP_SECONDS = 40e-6
ELEMENT_SECONDS = 25e-9
#: A chunk aims at this many seconds; cells cheaper than CHUNK_MIN_SECONDS are grouped.
CHUNK_TARGET_SECONDS = 0.3
CHUNK_MIN_SECONDS = 0.1
#: Refused above these sizes (one-line InputError naming the limit).
MAX_TOTAL_RUNS = 10_000_000
MAX_CORE_HOURS = 1000.0
MAX_CHUNKS = 200_000
STREAMS = ("cell", "common")

CELL_ORDER = ("row-major over the swept axes in the canonical order controller, perturbation, controller "
              "keywords, gains (file), a0, av, ap, c0, cp; the last varies fastest")


# ---------------------------------------------------------------- task recipes (picklable)


class TaskRecipe(NamedTuple):
    """How to rebuild a task in a worker: a built-in by name, or an expression, with its arrays."""

    kind: str  # "builtin" or "expression"
    name: str  # the task name, or the expression text
    N: int
    n: int
    x0: tuple | None  # None: the default layout
    targets: tuple | None
    lam: float | None


def _as_tuple(array) -> tuple:
    return tuple(tuple(float(v) for v in row) for row in np.asarray(array, dtype=float))


def task_recipe(task) -> TaskRecipe:
    """The recipe of a task built by ``make_task`` or ``task_from_expression`` (checked by rebuilding it)."""
    from bcast.theory.tasks import EXPRESSION_TASK, TASK_NAMES, default_layout

    if task.name == EXPRESSION_TASK and "expression" in (task.params or {}):
        targets = None if task.targets is None else _as_tuple(task.targets)
        recipe = TaskRecipe("expression", task.params["expression"], task.N, task.n, _as_tuple(task.x0), targets, None)
    elif task.name in TASK_NAMES:
        x0, targets = default_layout(task.N, task.n)
        recipe = TaskRecipe(
            "builtin", task.name, task.N, task.n,
            None if np.array_equal(task.x0, x0) else _as_tuple(task.x0),
            None if np.array_equal(task.targets, targets) else _as_tuple(task.targets),
            (task.params or {}).get("lam"),
        )
    else:
        raise InputError(f"a sweep needs a task from make_task or task_from_expression, got {task.name!r}")
    rebuilt = build_task(recipe)
    same = (np.array_equal(rebuilt.x0, task.x0) and rebuilt.reading == task.reading
            and rebuilt.params == task.params
            and (rebuilt.targets is None) == (task.targets is None)
            and (task.targets is None or np.array_equal(rebuilt.targets, task.targets)))
    if not same:
        raise InputError("this task cannot be rebuilt from its name and arrays; a sweep cannot ship it to workers")
    return recipe


@lru_cache(maxsize=16)
def build_task(recipe: TaskRecipe):
    """The task of ``recipe`` (cached per process: workers rebuild it once)."""
    from bcast.theory.tasks import make_task, task_from_expression

    if recipe.kind == "expression":
        return task_from_expression(recipe.name, N=recipe.N, n=recipe.n, x0=recipe.x0, targets=recipe.targets)
    return make_task(recipe.name, N=recipe.N, n=recipe.n, x0=recipe.x0, targets=recipe.targets, lam=recipe.lam)


def _digest(array) -> str | None:
    if array is None:
        return None
    return hashlib.sha256(np.ascontiguousarray(array, dtype="<f8").tobytes()).hexdigest()


def task_key(task) -> dict:
    """The task's part of a chunk key: what determines its J and start."""
    return {"name": task.name, "N": int(task.N), "n": int(task.n), "params": dict(task.params or {}),
            "reading": task.reading, "x0_sha256": _digest(task.x0),
            "targets_sha256": _digest(getattr(task, "targets", None))}


#: Modules that never change a chunk's numbers (figures, statistics and checks applied after
#: the chunks are assembled); every other module of bcast.sim and bcast.theory is in the digest,
#: so a new module counts by default.
NOT_IN_CODE_DIGEST = (
    "bcast.sim/bench.py", "bcast.sim/bench_validity.py", "bcast.sim/compare.py", "bcast.sim/confseq.py",
    "bcast.sim/design.py", "bcast.sim/sequential.py", "bcast.sim/sweep_decide.py", "bcast.sim/outputs.py", "bcast.sim/paired.py",
    "bcast.sim/reference.py", "bcast.sim/stats.py", "bcast.sim/sweep_figures.py", "bcast.sim/sweep_outputs.py",
    "bcast.theory/conditions/",
    "bcast.theory/intervals.py", "bcast.theory/verdicts.py",
)


@lru_cache(maxsize=1)
def code_digest() -> str:
    """SHA-256 over the ``.py`` files of bcast.sim and bcast.theory (path and bytes; all but
    :data:`NOT_IN_CODE_DIGEST`), and bcast's version."""
    import bcast
    import bcast.sim
    import bcast.theory

    digest = hashlib.sha256(f"bcast {bcast.__version__}\n".encode())
    for package in (bcast.sim, bcast.theory):
        root = os.path.dirname(package.__file__)
        files = sorted(os.path.relpath(os.path.join(d, f), root) for d, _, names in os.walk(root)
                       for f in names if f.endswith(".py"))
        for rel in files:
            if f"{package.__name__}/{rel}".startswith(NOT_IN_CODE_DIGEST):  # a file, or a directory/
                continue
            digest.update(f"{package.__name__}/{rel}\n".encode())
            with open(os.path.join(root, rel), "rb") as handle:
                digest.update(handle.read())
    return digest.hexdigest()


# ---------------------------------------------------------------- the work of one chunk (runs in a worker)


class CellJob(NamedTuple):
    """One cell's settings inside a chunk (all picklable)."""

    stream_key: tuple
    gains: tuple  # Fractions, GAIN_KEYS order
    controller: str
    options: tuple  # resolved (name, value) pairs
    perturbation: str


class ChunkJob(NamedTuple):
    """Everything a worker needs to compute one chunk."""

    task: TaskRecipe
    cells: tuple
    feedback: str
    feedback_options: tuple
    first_run: int
    runs: int
    iters: int
    threshold: float | None
    seed: int
    bound: float


#: Per-run arrays of a chunk (and of a result), with their dtypes.
FIELDS = {"convergence_time": np.int64, "divergence_step": np.int64, "final_cost": np.float64,
          "saturation_fraction": np.float64, "success": np.int8}


def run_chunk(job: ChunkJob) -> dict:
    """Simulate one chunk: ``{field: array (cells, runs)}`` (:data:`FIELDS`; success is -1 without targets)."""
    from bcast.sim.config import make_config
    from bcast.sim.engine import run_config
    from bcast.theory.gains import paper_gains

    task = build_task(job.task)
    out = {name: np.empty((len(job.cells), job.runs), dtype=dtype) for name, dtype in FIELDS.items()}
    for i, cell in enumerate(job.cells):
        cfg = make_config(
            task, controller=cell.controller, gains=paper_gains(*cell.gains), feedback=job.feedback,
            perturbation=cell.perturbation, runs=job.runs, iters=job.iters, seed=job.seed,
            threshold=job.threshold, bound=job.bound, record_cost=False, record_ahat=False,
            stream_key=cell.stream_key, first_run=job.first_run, **dict(cell.options), **dict(job.feedback_options),
        )
        result = run_config(cfg)
        out["convergence_time"][i] = -1 if result.convergence_time is None else result.convergence_time
        out["divergence_step"][i] = result.divergence_step
        out["final_cost"][i] = result.final_cost
        out["saturation_fraction"][i] = result.saturation_fraction
        out["success"][i] = -1 if result.success is None else result.success.astype(np.int8)
    return out


# ---------------------------------------------------------------- the specification


class Chunk(NamedTuple):
    """Cells ``[cell_start, cell_stop)`` x runs ``[run_start, run_stop)``, and its estimated seconds."""

    cell_start: int
    cell_stop: int
    run_start: int
    run_stop: int
    seconds: float


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep (build it with :func:`make_sweep`)."""

    task: object
    recipe: TaskRecipe
    axes: tuple
    cells: tuple
    resolved: tuple  # per cell: (resolved options pairs, perturbation params dict)
    runs: int
    iters: int
    threshold: float | None
    seed: int
    bound: float
    radius: float | None
    feedback: str
    feedback_options: tuple
    streams: str = "cell"
    stream_base: tuple = ()
    first_run: int = 0
    chunk_runs: int | None = None
    notes: tuple = ()
    chunks: tuple = field(default=(), repr=False)
    #: ``decide``: a cell stops when this :class:`~bcast.sim.sequential.Question` is decided (``runs`` is then
    #: the most per cell), read after every ``batch`` runs at level 1 - ``alpha``; None: every cell runs ``runs``.
    question: object = None
    alpha: float | None = None
    batch: int | None = None

    def stream_key(self, cell: int) -> tuple:
        """The stream key of cell ``cell`` (module docstring)."""
        return (*self.stream_base, cell) if self.streams == "cell" else tuple(self.stream_base)

    def cell_job(self, c: int) -> CellJob:
        cell = self.cells[c]
        return CellJob(self.stream_key(c), cell.gains, cell.controller, self.resolved[c][0], cell.perturbation)

    def job(self, chunk: Chunk) -> ChunkJob:
        return ChunkJob(self.recipe, tuple(self.cell_job(c) for c in range(chunk.cell_start, chunk.cell_stop)),
                        self.feedback, self.feedback_options, chunk.run_start, chunk.run_stop - chunk.run_start,
                        self.iters, self.threshold, self.seed, self.bound)

    @property
    def estimated_seconds(self) -> float:
        return float(sum(chunk.seconds for chunk in self.chunks))

    def describe(self) -> dict:
        """The sweep's inputs, JSON-able."""
        from bcast.sim.controllers import CONTROLLERS

        return to_jsonable({
            "task": {**task_key(self.task), "label": self.task.label, "description": getattr(self.task, "description", "")},
            "axes": [{"name": a.name, "values": list(a.labels)} for a in self.axes],
            "cells": len(self.cells),
            "cell_order": CELL_ORDER,
            "runs_per_cell": self.runs,
            "first_run": self.first_run,
            "iters": self.iters,
            "threshold": self.threshold,
            "seed": self.seed,
            "bound": self.bound,
            "radius": self.radius,
            "feedback": {"name": self.feedback, **dict(self.feedback_options)},
            "streams": self.streams_text(),
            "decide": None if self.question is None else {
                "question": self.question.text, "alpha": self.alpha, "batch": self.batch, "max_runs": self.runs,
                "rule": DECIDE_RULE},
            "chunks": {"count": len(self.chunks), "estimated_core_seconds": round(self.estimated_seconds, 3),
                       "rule": CHUNK_RULE if self.chunk_runs is None else f"chunk_runs = {self.chunk_runs}"},
            "controllers": {name: CONTROLLERS[name].note for name in sorted({c.controller for c in self.cells})
                            if CONTROLLERS[name].note},
            "notes": list(self.notes),
        })

    def streams_text(self) -> str:
        base = ", ".join(str(v) for v in self.stream_base)
        base = f"{base}, " if base else ""
        if self.streams == "cell":
            return f"cell c, run r: SeedSequence(seed, spawn_key=({base}c, r))"
        return f"every cell, run r: SeedSequence(seed, spawn_key=({base}r)) (common random numbers)"


DECIDE_RULE = ("rounds of `batch` runs per open cell (runs [0, batch), [batch, 2 batch), ...); after each round a "
               "cell's anytime-valid interval of the proportion (bcast.sim.confseq) is read and the cell stops once it "
               "lies on one side of the level; the rounds are fixed, so every scheduler stops at the same runs")

CHUNK_RULE = (f"runs per chunk = most that fit in {CHUNK_TARGET_SECONDS} s by the model iters*({STEP_SECONDS:g} + "
              f"runs*W*{ELEMENT_SECONDS:g}) s (W = the elements one J evaluation touches: N*n, N*N*n for role "
              f"assignment), evened out; cells cheaper "
              f"than {CHUNK_MIN_SECONDS} s grouped up to {CHUNK_TARGET_SECONDS} s")


def cell_seconds(task, iters: int, runs: int) -> float:
    """The cost model's seconds for one cell of ``runs`` runs (module docstring)."""
    return iters * (STEP_SECONDS + runs * state_work(task) * ELEMENT_SECONDS)


def plan_chunks(task, n_cells: int, runs: int, iters: int, first_run: int = 0,
                chunk_runs: int | None = None, max_chunks: int | None = None) -> tuple:
    """The chunks of a sweep (module docstring): cell-group-major, run ranges within.

    More than ``max_chunks`` chunks is an InputError (raised before they are built).
    """
    per_run = iters * state_work(task) * ELEMENT_SECONDS
    fixed = iters * STEP_SECONDS
    if chunk_runs is not None:
        per = max(1, min(runs, int(chunk_runs)))
    else:
        per = int((CHUNK_TARGET_SECONDS - fixed) / per_run) if per_run > 0 else runs
        per = max(1, min(runs, per))
    pieces = -(-runs // per)
    per = -(-runs // pieces)
    ranges = [(first_run + i * per, first_run + min(runs, (i + 1) * per)) for i in range(pieces)]
    group = 1
    whole = cell_seconds(task, iters, runs)
    if pieces == 1 and chunk_runs is None and whole < CHUNK_MIN_SECONDS:
        group = max(1, int(CHUNK_TARGET_SECONDS / max(whole, 1e-9)))
    count = -(-n_cells // group) * pieces
    if max_chunks is not None and count > max_chunks:
        raise InputError(f"the sweep would be cut into {count:,} chunks (limit {max_chunks:,}); "
                         "use fewer cells or runs, or larger --chunk-runs")
    chunks = []
    for start in range(0, n_cells, group):
        stop = min(n_cells, start + group)
        for r0, r1 in ranges:
            chunks.append(Chunk(start, stop, r0, r1, (stop - start) * cell_seconds(task, iters, r1 - r0)))
    return tuple(chunks)


def check_size(task, n_cells: int, runs: int, iters: int) -> float:
    """Refuse absurd sweeps before anything runs; returns the estimated core-seconds."""
    total_runs = n_cells * runs
    if total_runs > MAX_TOTAL_RUNS:
        raise InputError(f"the sweep has {n_cells} cells x {runs} runs = {total_runs:,} runs; "
                         f"the limit is {MAX_TOTAL_RUNS:,} runs")
    seconds = n_cells * cell_seconds(task, iters, runs)
    if seconds > MAX_CORE_HOURS * 3600:
        raise InputError(f"the sweep would take about {seconds / 3600:,.0f} core-hours ({n_cells} cells x {runs} runs "
                         f"x {iters} iters, N*n = {task.N * task.n}); the limit is {MAX_CORE_HOURS:,.0f} core-hours")
    return seconds


def make_sweep(task, *, grid=None, gain_sets=None, fixed=None, controller=None, perturbation=None,
               runs=20, iters=2000, threshold=None, seed=0, bound=None, feedback="identity",
               streams="cell", stream_base=(), first_run=0, chunk_runs=None, decide=None, alpha=None, batch=None,
               **options) -> SweepSpec:
    """Validate a sweep: cells, every cell's configuration, its size; see the module docstring.

    ``grid``: grid text or a list of :class:`~bcast.sim.sweep_grid.Axis`;
    ``gain_sets``: a file path, an Axis named ``gains``, or a list of dicts
    (``{"a0": .., "name": ..}``); ``fixed``: ``--fixed`` text or ``{key: value}``;
    ``controller``, ``perturbation``: the values when they are not axes (defaults:
    modified, bernoulli); ``options``: fixed controller and feedback keywords
    (``e=0.5``, ``sigma=0.1``); ``decide``: a question such as ``"converged>=0.9"``
    (:func:`bcast.sim.sequential.parse_question`): each cell stops when its anytime-valid interval
    answers it (``runs`` is then the most per cell; ``alpha`` and ``batch`` as in
    :data:`bcast.sim.sequential.DEFAULTS`).  The rest as for ``bcast.sim.config.make_config``.
    """
    from bcast.sim.config import DEFAULT_BOUND, DEFAULTS, component_keywords, make_config
    from bcast.sim.controllers import CONTROLLERS

    if streams not in STREAMS:
        raise InputError(f"streams must be one of {', '.join(STREAMS)}, got {streams!r}")
    axes = list(parse_grid(grid) if isinstance(grid, str) else (grid or []))
    if gain_sets is not None:
        axes.append(_gain_set_axis(gain_sets))
    if isinstance(fixed, str) or fixed is None:
        fixed = parse_fixed(fixed)
    else:
        fixed = parse_fixed(",".join(f"{k}={v}" for k, v in fixed.items())) if fixed else {}
    known = component_keywords()
    refuse_unknown_keywords([name for name in options if name not in known], known, "a sweep")
    feedback_names = {kw.name for spec in _feedbacks().values() for kw in spec.keywords}
    controller_options = {k: v for k, v in options.items() if k not in feedback_names and v is not None}
    feedback_options = tuple(sorted((k, v) for k, v in options.items() if k in feedback_names and v is not None))
    defaults = dict(task.family.default_gains)
    missing = [k for k in GAIN_KEYS if k not in fixed and not any(a.name == k for a in axes)
               and not any(a.name == "gains" and all(k in v for v in a.values) for a in axes)]
    notes = (f"{', '.join(missing)} from the task's own gains ({task.family.defaults_source})",) if missing else ()
    n_cells = check_cell_count(axes)
    runs = _whole("runs", runs, 1)
    iters = _whole("iters", iters, 0)
    seed = _whole("seed", seed, 0)
    first_run = _whole("first_run", first_run, 0)
    if chunk_runs is not None:
        chunk_runs = _whole("chunk_runs", chunk_runs, 1)
    check_size(task, n_cells, runs, iters)
    question, sequential = _decide(decide, alpha, batch, runs, threshold, task)
    cells = build_cells(axes, fixed=fixed, defaults=defaults,
                        controller=DEFAULTS["controller"] if controller is None else controller,
                        perturbation=DEFAULTS["perturbation"] if perturbation is None else perturbation,
                        options=controller_options)
    bound = DEFAULT_BOUND if bound is None else bound
    # Every distinct (controller, keywords, perturbation) is validated once, by make_config itself;
    # each cell's keywords are then resolved with its own gains (a default may depend on them: CDRM's c_bar).
    params_by_combo, resolved, radius = {}, [], None
    for cell in cells:
        combo = (cell.controller, cell.options, cell.perturbation)
        if combo not in params_by_combo:
            CONTROLLERS[cell.controller]  # one-line InputError naming the choices
            cfg = make_config(task, controller=cell.controller, feedback=feedback, perturbation=cell.perturbation,
                              runs=1, iters=0, seed=seed, threshold=threshold, bound=bound, record_cost=False,
                              record_ahat=False, **dict(cell.options), **dict(feedback_options))
            params_by_combo[combo] = dict(getattr(cfg.perturbation, "params", {}) or {})
            threshold, bound, radius = cfg.threshold, cfg.bound, cfg.radius
        resolved.append((resolve_options(task, cell), params_by_combo[combo]))
    chunks = plan_chunks(task, len(cells), runs, iters, first_run, chunk_runs, max_chunks=MAX_CHUNKS)
    return SweepSpec(task=task, recipe=task_recipe(task), axes=tuple(axes), cells=tuple(cells),
                     resolved=tuple(resolved), runs=runs, iters=iters, threshold=threshold, seed=seed, bound=bound,
                     radius=radius, feedback=feedback, feedback_options=feedback_options, streams=streams,
                     stream_base=tuple(int(v) for v in stream_base), first_run=first_run, chunk_runs=chunk_runs,
                     notes=notes, chunks=chunks, question=question, **sequential)


def _decide(decide, alpha, batch, runs: int, threshold, task):
    """The question of ``decide`` and its level and batch (each validated once), or (None, Nones)."""
    from bcast.sim.sequential import check_sequential, parse_question

    if decide is None:
        if alpha is not None or batch is not None:
            raise InputError("alpha and batch (--alpha, --batch) go with decide (--decide)")
        return None, {"alpha": None, "batch": None}
    question = parse_question(decide)
    if question.outcome == "converged" and threshold is None:
        raise InputError(f"decide {question.text}: convergence needs a threshold (--threshold)")
    if question.outcome == "success" and getattr(task, "targets", None) is None:
        raise InputError(f"decide {question.text}: success needs a task with targets")
    chosen = check_sequential(alpha, runs, batch)
    return question, {"alpha": chosen["alpha"], "batch": chosen["batch"]}


def resolve_options(task, cell) -> tuple:
    """The cell's controller keywords with their defaults filled in for its own gains, as make_config does."""
    from bcast.sim.controllers import CONTROLLERS, DefaultContext
    from bcast.theory.gains import paper_gains

    given = dict(cell.options)
    spec = CONTROLLERS[cell.controller]
    context = None
    values = {}
    for kw in spec.keywords:
        if given.get(kw.name) is not None:
            values[kw.name] = kw.parse(given[kw.name])
        else:
            context = context or DefaultContext(task, paper_gains(*cell.gains))
            values[kw.name] = kw.parse(kw.default(context))
    return tuple(sorted(values.items()))


def _feedbacks():
    from bcast.sim.feedback import FEEDBACKS

    return FEEDBACKS


def _whole(name, value, minimum) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InputError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _gain_set_axis(gain_sets) -> Axis:
    from bcast.sim.sweep_grid import gain_set_entry

    if isinstance(gain_sets, Axis):
        return gain_sets
    if isinstance(gain_sets, (str, os.PathLike)):
        return read_gain_sets(gain_sets)
    values, labels = [], []
    for i, entry in enumerate(gain_sets):
        name, gains = gain_set_entry(dict(entry), f"gain set {i}")
        values.append(gains)
        labels.append(name if name is not None else f"set{i}")
    if not values:
        raise InputError("gain_sets is empty")
    if len(set(labels)) != len(labels):
        raise InputError("two gain sets share a name")
    return Axis("gains", tuple(values), tuple(labels))


# ---------------------------------------------------------------- keys and the store


def chunk_key(spec: SweepSpec, chunk: Chunk) -> tuple[str, str]:
    """``(sha256 hex, key text)`` of a chunk (module docstring)."""
    return ChunkKeys(spec)(chunk)


class ChunkKeys:
    """The chunk keys of one sweep; the parts shared by its chunks are built once."""

    def __init__(self, spec: SweepSpec):
        self.spec = spec
        self.common = {"format": SWEEP_FORMAT, "code": code_digest(), "engine": "batched",
                       "task": task_key(spec.task), "feedback": {"name": spec.feedback, **dict(spec.feedback_options)},
                       "iters": spec.iters, "seed": spec.seed, "threshold": spec.threshold, "bound": spec.bound,
                       "radius": spec.radius}
        self.cells = {}

    def cell(self, c: int) -> dict:
        if c not in self.cells:
            cell, (options, params) = self.spec.cells[c], self.spec.resolved[c]
            self.cells[c] = {"stream_key": list(self.spec.stream_key(c)), "controller": cell.controller,
                             "options": dict(options), "perturbation": {"name": cell.perturbation, "params": params},
                             "gains": {k: decimal_text(v) for k, v in zip(GAIN_KEYS, cell.gains)}}
        return self.cells[c]

    def __call__(self, chunk: Chunk) -> tuple[str, str]:
        payload = {**self.common, "first_run": chunk.run_start, "runs": chunk.run_stop - chunk.run_start,
                   "cells": [self.cell(c) for c in range(chunk.cell_start, chunk.cell_stop)]}
        text = json.dumps(to_jsonable(payload), sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode()).hexdigest(), text


class ChunkStore:
    """Finished chunks on disk: ``root/<key[:2]>/<key>.npz`` with the key text inside (module docstring)."""

    def __init__(self, root):
        self.root = os.path.abspath(os.fspath(root))

    def path(self, key: str) -> str:
        return os.path.join(self.root, key[:2], key + ".npz")

    def get(self, key: str, text: str) -> dict | None:
        """The stored arrays, or None when absent, unreadable or stored under another key text."""
        path = self.path(key)
        if not os.path.isfile(path):
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                if str(data["key"]) != text:
                    return None
                return {name: data[name].astype(dtype, copy=False) for name, dtype in FIELDS.items()}
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
            return None  # a damaged file is recomputed

    def put(self, key: str, text: str, arrays: dict) -> None:
        from bcast.files import atomic_write

        os.makedirs(os.path.dirname(self.path(key)), exist_ok=True)
        atomic_write(self.path(key), lambda handle: np.savez(handle, key=np.array(text), **arrays))

    def count(self) -> int:
        """How many chunk files the store holds."""
        total = 0
        for _, _, names in os.walk(self.root):
            total += sum(1 for name in names if name.endswith(".npz") and not name.startswith("."))
        return total


# ---------------------------------------------------------------- execution


def connect(address: str, timeout: float = 10.0):
    """A ``distributed.Client`` for the scheduler at ``address``; InputError if Dask is missing or unreachable.

    A ``tcp://`` address is first probed with a plain socket, so an unreachable scheduler is one
    line at once (and no half-built Client is left to time out on its own).
    """
    import socket

    try:
        from distributed import Client
        from distributed.comm.addressing import parse_address, parse_host_port
        from distributed.comm.registry import backends
    except ImportError:
        raise InputError("--scheduler needs Dask's distributed: pip install -e '.[dask]'") from None
    try:
        scheme, location = parse_address(address)
        if scheme not in backends:
            raise ValueError(f"unknown scheme {scheme!r}; known: {', '.join(sorted(backends))}")
        host, port = parse_host_port(location, default_port=8786) if scheme == "tcp" else (None, None)
    except (ValueError, TypeError) as exc:
        raise InputError(f"--scheduler {address!r} is not a Dask scheduler address "
                         f"({' '.join(str(exc).split())[:120]}); e.g. tcp://10.0.0.5:8786") from None
    if scheme == "tcp":
        try:
            socket.create_connection((host, port), timeout=min(timeout, 5.0)).close()
        except OSError as exc:
            raise InputError(f"cannot reach the Dask scheduler at {address!r}: "
                             f"{exc.strerror or type(exc).__name__}") from None
    try:
        return Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        reason = " ".join(str(exc).split())[:160] or type(exc).__name__
        raise InputError(f"cannot reach the Dask scheduler at {address!r}: {reason}") from None


def _run_local(jobs):
    from bcast.theory.budget import current_budget, use_budget

    whole = current_budget()._replace(deadline=None, command=None)  # a chunk runs whole: the budget stops between
    for index, job in jobs:
        with use_budget(whole):
            values = run_chunk(job)
        yield index, values


def _one_thread_each():
    """Worker initializer: each process simulates on one thread (the processes share the cores)."""
    from bcast.sim import kernels

    kernels.set_threads(1)


def _run_processes(jobs, workers: int):
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    # spawn, not fork: a fork copies this process's locks (numba's compiler lock, a kernel launch's
    # threads) in whatever state they are.
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_one_thread_each)
    try:
        pending = {pool.submit(run_chunk, job): index for index, job in jobs}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                yield pending.pop(future), future.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _run_dask(jobs, client, keys):
    from distributed import as_completed

    jobs = list(jobs)
    futures = client.map(run_chunk, [job for _, job in jobs], key=[f"bcast-chunk-{keys[i]}-{i}" for i, _ in jobs],
                         pure=False)
    index_of = {future.key: index for future, (index, _) in zip(futures, jobs)}
    try:
        for future, arrays in as_completed(futures, with_results=True, loop=client.loop):
            yield index_of[future.key], arrays
    finally:
        client.cancel(futures)


def _execute(todo, workers: int, client, keys):
    """The results of the chunk jobs ``todo`` [(index, job)] as they finish, and how they run."""
    if client is not None:
        return _run_dask(todo, client, keys), "dask"
    if workers > 1:
        return (_run_processes(todo, workers) if len(todo) > 1 else _run_local(todo)), f"{workers} local processes"
    return _run_local(todo), "in-process"


def run_sweep(spec: SweepSpec, *, workers: int = 1, client=None, store: ChunkStore | None = None,
              progress: bool = False) -> "SweepResult":
    """Compute every chunk not in ``store`` (in this process, a process pool, or on ``client``) and assemble them."""
    if spec.question is not None:
        from bcast.sim.sweep_decide import run_deciding

        return run_deciding(spec, workers=workers, client=client, store=store)
    started = time.perf_counter()
    C, R = len(spec.cells), spec.runs
    arrays = {name: np.empty((C, R), dtype=dtype) for name, dtype in FIELDS.items()}
    keyer = ChunkKeys(spec)
    keys = [keyer(chunk) for chunk in spec.chunks]
    todo, loaded = [], 0

    def place(index, values):
        chunk = spec.chunks[index]
        rows = slice(chunk.cell_start, chunk.cell_stop)
        runs = slice(chunk.run_start - spec.first_run, chunk.run_stop - spec.first_run)
        for name in FIELDS:
            arrays[name][rows, runs] = values[name]

    from bcast.theory.budget import budget_ended, remaining

    budgeted = remaining() is not None
    finished = set()
    for index, (key, text) in enumerate(keys):
        values = None if store is None else store.get(key, text)
        if values is None:
            todo.append((index, spec.job(spec.chunks[index])))
        else:
            place(index, values)
            finished.add(index)
            loaded += 1
    if budgeted:  # whole rounds of runs first, so that a budget's end leaves every cell with the same runs
        todo.sort(key=lambda job: (spec.chunks[job[0]].run_start, spec.chunks[job[0]].cell_start))
    bar = None
    from bcast.sim.progress import ProgressBar, on_terminal

    if progress and on_terminal():  # off a terminal not even tqdm is imported
        bar = ProgressBar(C * R, "sweep", delay=0.0)
        done = C * R - sum(_chunk_runs(spec.chunks[i]) for i, _ in todo)  # the stored chunks
        bar.update(done)
    ahead = _compile_ahead(spec, todo) if client is None else None
    results, how = _execute(todo, workers, client, [key for key, _ in keys])
    try:
        for index, values in results:
            place(index, values)
            finished.add(index)
            if store is not None:
                store.put(*keys[index], values)
            if bar is not None:
                done += _chunk_runs(spec.chunks[index])
                bar.update(done)
            if budgeted and budget_ended() and len(finished) < len(keys):
                break  # the rest is not run (a pool's or Dask's pending chunks are cancelled below)
    finally:
        results.close()  # stops a pool or cancels Dask futures when interrupted
        if bar is not None:
            bar.close()
        if ahead is not None:
            ahead.close()
    execution = {"chunks": len(keys), "from_store": loaded, "computed": len(finished) - loaded, "executor": how,
                 "seconds": round(time.perf_counter() - started, 3),
                 "store": None if store is None else store.root}
    if len(finished) < len(keys):
        return _budget_prefix(spec, arrays, execution, finished)
    return SweepResult(spec, arrays, execution)


def _budget_prefix(spec: SweepSpec, arrays: dict, execution: dict, finished: set) -> "SweepResult":
    """The sweep the finished chunks make whole when the command's budget ended it: every cell's first
    runs (whole rounds) or, if that holds fewer runs, the first cells with all their runs; each run is the
    one it would be without a budget.  ``execution["budget"]`` says what was left out."""
    from bcast.theory.budget import current_budget

    C, R = len(spec.cells), spec.runs
    done = np.zeros((C, R), dtype=bool)
    for index in finished:
        chunk = spec.chunks[index]
        done[chunk.cell_start:chunk.cell_stop, chunk.run_start - spec.first_run:chunk.run_stop - spec.first_run] = True
    whole_runs = int(np.argmin(np.append(done.all(axis=0), False)))  # runs done in every cell
    whole_cells = int(np.argmin(np.append(done.all(axis=1), False)))  # cells done with every run
    if whole_runs * C >= whole_cells * R:
        cells, runs = C, whole_runs
    else:
        cells, runs = whole_cells, R
    kept = tuple(chunk for chunk in spec.chunks if chunk.cell_stop <= cells and chunk.run_stop - spec.first_run <= runs)
    reduced = replace(spec, cells=spec.cells[:cells], resolved=spec.resolved[:cells], runs=runs, chunks=kept)
    seconds = current_budget().command
    execution = {**execution, "budget": {
        "seconds": seconds, "cells_requested": C, "runs_requested": R, "cells_done": cells, "runs_done": runs,
        "note": f"the budget of {seconds:g} s ended the sweep: {cells} of {C} cells x {runs} of {R} runs are "
                "reported (each run as without a budget; finished chunks stay in the cache, --cache resumes)"}}
    return SweepResult(reduced, {name: values[:cells, :runs].copy() for name, values in arrays.items()}, execution)


def kernel_specs(spec: SweepSpec) -> list:
    """The compiled kernels the sweep's cells run on (none without one: numpy runs them)."""
    from bcast.sim import kernels
    from bcast.sim.config import make_config

    found = []
    for combo in dict.fromkeys((cell.controller, cell.options, cell.perturbation) for cell in spec.cells):
        cfg = make_config(spec.task, controller=combo[0], feedback=spec.feedback, perturbation=combo[2], runs=1,
                          iters=1, **dict(combo[1]), **dict(spec.feedback_options))
        kernel = kernels.kernel_spec(cfg)[0]
        if kernel is not None and kernel not in found:
            found.append(kernel)
    return found


def _compile_ahead(spec: SweepSpec, todo: list):
    """A long sweep's kernels compile in another process while its first chunks run (on numpy,
    while that is cheaper: :func:`bcast.sim.engine.choose_backend`); None for a sweep whose
    chunks cost less, by the cost model, than compiling its kernels would."""
    from bcast.sim import kernels
    from bcast.sim.warmup import CompileAhead

    specs = [kernel for kernel in kernel_specs(spec) if kernels.is_cached(kernel) is False]
    work = sum(spec.chunks[index].seconds for index, _ in todo)
    if not specs or work < sum(kernels.compile_estimate(kernel).seconds for kernel in specs):
        return None
    return CompileAhead(specs)


def _chunk_runs(chunk: Chunk) -> int:
    return (chunk.cell_stop - chunk.cell_start) * (chunk.run_stop - chunk.run_start)


# ---------------------------------------------------------------- C4 of a cell


@lru_cache(maxsize=4096)
def c4_of(gains: tuple):
    """C4's verdict (its spec's run: with its statement) of Table 1-form gains (five Fractions, GAIN_KEYS order); cached."""
    from bcast.theory.conditions import CONDITIONS
    from bcast.theory.gains import paper_gains

    return CONDITIONS["C4"].run({"gains": paper_gains(*gains)})


def c4_margin(gains: tuple) -> Fraction:
    """2(ap - cp) - 1, exactly: sum (a/c)^2 < oo iff it is > 0 (C4's ratio condition for power laws)."""
    values = dict(zip(GAIN_KEYS, gains))
    return 2 * (values["ap"] - values["cp"]) - 1


def failing_checks(verdict) -> list[str]:
    """Names of the sub-checks that do not hold."""
    return [sub.name for sub in verdict.checks if sub.verdict != "holds"]


# ---------------------------------------------------------------- the result


@dataclass
class SweepResult:
    """A sweep's outcome (``bcast.sweep``): per-run arrays over (cells, runs) and how they were computed.

    Parameters
    ----------
    spec : SweepSpec
        The sweep: task, axes, cells (in order), runs, iters, seed, threshold.
    arrays : dict
        ``{field: ndarray (cells, runs)}`` for each of ``bcast.sim.sweep.FIELDS`` (convergence_time,
        divergence_step, final_cost, ...; ``NEVER`` = -1 for never).
    execution : dict
        Where and how the chunks ran (executor, workers, chunks computed and from the store, seconds).
    figure_options : dict, optional
        The heatmap's x, y and metric, when ``bcast.sweep`` chose them for ``out``.
    written : tuple of str, default ()
        The files ``bcast.sweep(out=...)`` wrote, in publishing order.
    runs_used : ndarray (cells,) of int, optional
        With ``decide`` (:mod:`bcast.sim.sweep_decide`): the runs each cell used (its first
        ``runs_used[c]`` columns of ``arrays`` hold them); None otherwise.
    decisions : list of dict, optional
        With ``decide``: each cell's ``{"decision", "runs", "interval"}``; None otherwise.

    Notes
    -----
    :meth:`rows` is the table (one dict per cell), :meth:`to_dict` ``bcast sweep --json``,
    :meth:`csv_text` ``sweep.csv``, and :meth:`plot` the heatmap as a matplotlib Figure.
    """

    spec: SweepSpec
    arrays: dict
    execution: dict
    figure_options: dict = field(default_factory=dict)
    #: The files ``bcast.sweep(out=...)`` wrote, in publishing order (empty without out).
    written: tuple = ()
    #: With ``decide`` (:mod:`bcast.sim.sweep_decide`): the runs each cell used (its first ``runs_used[c]``
    #: columns of ``arrays`` hold them) and its decision ``{"decision", "runs", "interval"}``; else None.
    runs_used: np.ndarray | None = None
    decisions: list | None = None

    def plot(self, *, x=None, y=None, metric=None):
        """The heatmap of one metric over two swept axes as a :class:`matplotlib.figure.Figure`.

        Cells where C4 fails are hatched.

        Parameters
        ----------
        x, y : str, optional
            Swept axes (default: the two with most values).
        metric : str, optional
            A key of ``bcast.sim.sweep_figures.METRICS`` (default median_time with a threshold, else
            diverged_fraction).

        Returns
        -------
        matplotlib.figure.Figure
            Not attached to pyplot; ``fig.savefig(path)`` writes it.
        """
        from bcast.sim.sweep_figures import check_heatmap, choose_axes, heatmap_figure

        if not self.spec.axes:
            raise InputError("a sweep with no swept axis has no heatmap")
        names = [axis.name for axis in self.spec.axes]
        if x is None and y is None:
            chosen = self.figure_options.get("x")
            x, y = (chosen, self.figure_options.get("y")) if chosen is not None else choose_axes(self.spec)
        elif x is not None and y is not None:
            x, y = choose_axes(self.spec, f"{x},{y}")
        elif (x or y) not in names:
            raise InputError(f"{x or y!r} is not a swept axis; the sweep's axes are {', '.join(names)}")
        else:
            x, y = x or y, None
        metric = metric or self.figure_options.get("metric") or (
            "median_time" if self.spec.threshold is not None else "diverged_fraction")
        check_heatmap(self.spec, x, y, metric)
        return heatmap_figure(self, x=x, y=y, metric=metric)

    def cell_summary(self, c: int) -> dict:
        """One cell's figures: counts, fractions and convergence-time statistics with 95% intervals.

        Parameters
        ----------
        c : int
            The cell's index, in cell order.

        Returns
        -------
        dict
            ``runs``, ``diverged``, ``converged``, their fractions with Clopper-Pearson intervals,
            the median and mean times with their intervals (``bcast.sim.stats.METHODS``), the median
            final J.
        """
        spec = self.spec
        used = slice(None) if self.runs_used is None else slice(0, int(self.runs_used[c]))
        times = self.arrays["convergence_time"][c][used]
        diverged = self.arrays["divergence_step"][c][used] >= 0
        runs = int(times.size)
        out = {"runs": runs, "diverged": int(diverged.sum())}
        out["diverged_fraction"] = out["diverged"] / runs
        out["diverged_lo"], out["diverged_hi"] = stats.proportion_interval(out["diverged"], runs)
        if spec.threshold is None:
            for name in ("converged", "converged_fraction", "converged_lo", "converged_hi", "median_time",
                         "median_lo", "median_hi", "mean_time", "mean_lo", "mean_hi"):
                out[name] = None
        else:
            done = times[times >= 0]
            out["converged"] = int(done.size)
            out["converged_fraction"] = done.size / runs
            out["converged_lo"], out["converged_hi"] = stats.proportion_interval(int(done.size), runs)
            out["median_time"] = stats.median(done)
            out["median_lo"], out["median_hi"] = stats.median_interval(done) or (None, None)
            out["mean_time"] = float(done.mean()) if done.size else None
            out["mean_lo"], out["mean_hi"] = stats.mean_interval(done) or (None, None)
        final = self.arrays["final_cost"][c][used][~diverged]
        final = final[np.isfinite(final)]
        out["final_J_median"] = stats.median(final)
        success = self.arrays["success"][c][used]
        if (success >= 0).all():
            out["success"] = int(success.sum())
            out["success_fraction"] = out["success"] / runs
        if self.decisions is not None:
            decided = self.decisions[c]
            out["decision"] = decided["decision"]
            out["decision_lo"], out["decision_hi"] = decided["interval"]
        return out

    def paired(self, first: int, second: int) -> dict:
        """Compare cells ``first`` and ``second`` run by run (``bcast.sim.paired.paired_comparison``).

        Only on common streams (``streams="common"``): there run r of every cell draws the same
        beta(k), so the runs pair up; with per-cell streams they are independent samples and an
        InputError says so.

        Parameters
        ----------
        first, second : int
            The cells' indices.

        Returns
        -------
        dict
            Who converged earlier (with Clopper-Pearson shares and the exact sign test), the paired
            differences' t interval and Fieller's interval of the ratio of paired means.
        """
        if self.spec.streams != "common":
            raise InputError("cells of a sweep with per-cell streams draw different random numbers, so their runs "
                             "are not paired; sweep with streams='common' to compare cells run by run")
        if self.spec.threshold is None:
            raise InputError("a paired comparison compares convergence times: the sweep needs a threshold")
        times = self.arrays["convergence_time"]
        return paired_comparison(times[first], times[second], labels=(f"cell {first}", f"cell {second}"))

    def paired_with_first(self) -> list[dict] | None:
        """Every other cell against cell 0, run by run, on common streams with a threshold.

        Returns
        -------
        list of dict or None
            ``{"first": 0, "second": c, ...}`` of :meth:`paired` per cell c >= 1; None on per-cell
            streams, without a threshold, or with one cell.
        """
        if (self.spec.streams != "common" or self.spec.threshold is None or len(self.spec.cells) < 2
                or self.runs_used is not None):  # cells that stopped on their own are not paired run for run
            return None
        return [{"first": 0, "second": c, **self.paired(0, c)} for c in range(1, len(self.spec.cells))]

    def rows(self) -> list[dict]:
        """The table: one dict per cell, in cell order (columns in ``columns()``).

        Returns
        -------
        list of dict
            Per cell: its coordinates (the gains as exact fractions), C4's verdict and margin, and
            :meth:`cell_summary`'s figures.
        """
        spec = self.spec
        option_names = _option_names(spec)
        file_axis = next((a for a in spec.axes if a.name == "gains"), None)
        out = []
        for c, cell in enumerate(spec.cells):
            options = dict(spec.resolved[c][0])
            row = {"cell": c, "controller": cell.controller}
            row.update({name: options.get(name) for name in option_names})
            row["perturbation"] = cell.perturbation
            if file_axis is not None:
                row["gain_set"] = dict(cell.coords)["gains"]
            row.update({k: v for k, v in zip(GAIN_KEYS, cell.gains)})
            verdict = c4_of(cell.gains)
            row["c4"] = verdict.verdict
            row["c4_margin"] = c4_margin(cell.gains)
            row["c4_failing"] = " ".join(failing_checks(verdict))
            row.update(self.cell_summary(c))
            out.append(row)
        return out

    def to_dict(self) -> dict:
        """The JSON-able sweep that ``bcast sweep --json`` prints.

        Returns
        -------
        dict
            The inputs, the interval methods, one entry per cell, and the execution.
        """
        cells = []
        for row in self.rows():
            entry = {k: (float(v) if isinstance(v, Fraction) else v) for k, v in row.items()}
            entry["c4_failing"] = row["c4_failing"].split() if row["c4_failing"] else []
            entry["coords"] = dict(self.spec.cells[row["cell"]].coords)
            cells.append(entry)
        out = {"sweep": self.spec.describe(), "methods": {**stats.METHODS, "over": (
            "convergence times over the converged runs (counts given); final J median over the runs that did "
            "not diverge; C4 from bcast.theory (closed-form p-series rules), c4_margin = 2(ap - cp) - 1 exactly")},
            "cells": cells, "execution": self.execution}
        compared = self.paired_with_first()
        if compared is not None:  # common random numbers: the cells' runs pair up
            out["paired"] = compared
            out["methods"]["paired"] = {"over": "every other cell against cell 0, run r with run r (common random "
                                                "numbers)", **PAIRED_METHODS}
        return to_jsonable(out)

    def csv_text(self) -> str:
        """The table as CSV, as ``sweep.csv`` holds it.

        Returns
        -------
        str
            Exact decimals for gains and margins, shortest repr for floats, empty for none.
        """
        import csv
        import io

        rows = self.rows()
        handle = io.StringIO()
        writer = csv.writer(handle, lineterminator="\n")
        if rows:
            writer.writerow(list(rows[0]))
            for row in rows:
                writer.writerow([_csv_value(v) for v in row.values()])
        return handle.getvalue()


def _option_names(spec) -> list:
    names = []
    for options, _ in spec.resolved:
        for name, _ in options:
            if name not in names:
                names.append(name)
    return names


def _csv_value(value) -> str:
    if value is None:
        return ""
    if isinstance(value, Fraction):
        return decimal_text(value)
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf" if value < 0 else "nan")
    return str(value)


__all__ = ["CHUNK_RULE", "CELL_ORDER", "ChunkStore", "SweepResult", "SweepSpec", "SWEEP_FORMAT", "c4_margin",
           "c4_of", "check_size", "chunk_key", "code_digest", "connect", "make_sweep", "plan_chunks", "run_chunk",
           "run_sweep", "task_recipe"]
