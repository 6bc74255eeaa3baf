"""Batched simulator of the broadcast control system, eqs. (1)-(5), (7)-(8).

All runs advance together as (runs, N, n) arrays; the update law is the
controller's pure ``step`` (:mod:`bcast.sim.controllers`), so this module only holds
the loop, the random streams, the divergence bookkeeping and the records.

Per step k = 0..K (K = ``iters``):

1. the global controller measures J(x(k)) and broadcasts y(k) = f(J(x(k))), eq. (5);
2. the divergence check: a run diverges at k when x(k) or J(x(k)) is not
   finite or max_ij |x_ij(k)| > ``bound``; it is then frozen (its state stops
   being used, its J history after k is NaN);
3. every robot applies u_i(k) (eq. (4) or (7)) and x(k+1) = x(k) + u(k), eq. (1).

Randomness: run r draws from its own stream (:func:`bcast.sim.config.run_streams`),
so run r's result does not depend on ``runs``.  Perturbations are drawn per run
in chunks of even steps, ``perturbation.sample(rng_r, (chunk, N, n))``, which
by the stream contract (:mod:`bcast.theory.perturbations`) equals drawing step by
step (what :mod:`bcast.sim.reference` does).  The same seed gives bit-identical output.

Backends (``backend=`` of :func:`simulate`, ``--backend`` on the CLI):

- ``numba``: :mod:`bcast.sim.compiled`, njit kernels parallel over runs, each run
  rebuilding its streams inside the kernel (numba is imported only then), one kernel
  per :class:`bcast.sim.kernels.KernelSpec`, compiled on first use and cached;
- ``numpy``: the loop below, batched numpy over (runs, N, n), the portable path;
- ``auto`` (default): by cost (:func:`choose_backend`): numpy while it is cheaper than
  the kernel's one-time price here (compiling it when numba's cache does not hold it,
  loading numba), then the kernel; numpy for anything without a kernel or without
  numba.  The backends agree bit for bit, so the choice, which may depend on the sizes
  and on the cache, never changes run r's result; where they do not (the log feedback, a
  cost calling exp, log, ... or an integer power other than 2 and -1: to 1e-12) auto never
  picks by cost.

The result's ``config["backend"]`` names the backend that ran (and
``config["backend_note"]`` why ``auto`` chose numpy).  Before a kernel compiles, stderr
gets one line saying so, with the measured estimate (:func:`compiling_notice`).
"""
from __future__ import annotations

import contextlib
import sys
import time
from typing import NamedTuple

import numpy as np

from bcast.errors import InputError
from bcast.sim import kernels
# the block sizes live beside the estimate that counts them
from bcast.sim.config import BLOCK_ELEMENTS, DEFAULT_BOUND, DEFAULT_RADIUS, DRAW_BUFFER_BYTES, MAX_DRAW_CHUNK, \
    simulator, state_work
from bcast.sim.progress import ProgressBar
from bcast.sim.result import SimulationResult

__all__ = ["simulate", "run_config", "resolve_backend", "DEFAULT_BOUND", "DEFAULT_RADIUS", "SimulationResult"]

#: Steps of cost / ahat buffered before writing them (runs-major) to the result.
RECORD_CHUNK = 256


class _Table:
    """A gain schedule precomputed for k = 0..K-1, looked up by index."""

    def __init__(self, schedule, table):
        self.values = table.tolist()
        self.kind = getattr(schedule, "kind", None)
        self.spec = getattr(schedule, "spec", {})

    def __call__(self, k):
        return self.values[k]


class _Gains:
    def __init__(self, a, c):
        self.a, self.c = a, c


class _ColumnRecorder:
    """Collects one row of values per step for the block's live runs and writes
    them, runs-major, into columns of ``out`` (NaN for frozen runs)."""

    def __init__(self, out, rows):
        self.out, self.rows = out, rows
        self.buf = None if out is None else np.empty((RECORD_CHUNK, rows.stop - rows.start))
        self.start, self.fill = 0, 0

    def add(self, values, live):
        if self.out is None:
            return
        if live is None:
            self.buf[self.fill] = values
        else:
            self.buf[self.fill] = np.nan
            self.buf[self.fill, live] = values
        self.fill += 1
        if self.fill == RECORD_CHUNK:
            self.flush()

    def flush(self):
        if self.out is None or self.fill == 0:
            return
        self.out[self.rows, self.start:self.start + self.fill] = self.buf[: self.fill].T
        self.start += self.fill
        self.fill = 0

    def finish(self):
        """Flush, and NaN for the columns never reached (every run frozen)."""
        self.flush()
        if self.out is not None:
            self.out[self.rows, self.start:] = np.nan


#: The numpy backend's cost model (the 2-core reference machine; an order of magnitude, which is
#: all ``auto`` needs): seconds per step and block of runs (its Python loop), and per element a
#: step touches (runs x :func:`bcast.sim.config.state_work`).  Measured: consensus, 100 runs x
#: 4,000 steps 0.20 s (model 0.22 s), 10,000 x 4,000 5.4 s (model 10 s); role assignment, 200 x
#: 2,000 0.72 s (model 0.64 s).
NUMPY_STEP_SECONDS = 30e-6
NUMPY_ELEMENT_SECONDS = 20e-9
#: What numba costs a process before its first kernel runs, with the kernel cached: importing
#: numba, building its typing and lowering registries, loading the kernel (about 0.4 s measured
#: on the reference machine).
NUMBA_LOAD_SECONDS = 0.4
#: A user expression's own cost for the kernel compiles in each process (codegen's numba
#: backend, not cached): about 0.3 s measured on the reference machine for the README's tasks,
EXPRESSION_COMPILE_SECONDS = 0.3
#: and for a long text written out term by term about this per character more (LLVM on one long
#: function: the 20-robot pairwise task, 11,000 characters, 16 s; 56,000 characters, 89 s; measured on
#: the 2-core machine under load).  A task written with sums compiles its templates' fused loop instead.
EXPRESSION_COMPILE_SECONDS_PER_CHARACTER = 1.5e-3


def expression_compile_seconds(task) -> float:
    """The estimated seconds of compiling ``task``'s cost for the kernel's pointer in this process."""
    if getattr(task, "structure", None) is not None:
        return EXPRESSION_COMPILE_SECONDS
    text = getattr(task, "params", {}).get("expression", "")
    return EXPRESSION_COMPILE_SECONDS + EXPRESSION_COMPILE_SECONDS_PER_CHARACTER * len(text)
#: Where the backends do not agree bit for bit, ``auto`` never picks by cost (the log
#: feedback: numpy's vectorised log and libm's differ by an ulp at times), so the same
#: request always gives the same bits.
NOT_BIT_IDENTICAL = frozenset({"log"})


def compiled_backend():
    """``(bcast.sim.compiled, None)``, or ``(None, why)`` when numba cannot be imported (one line)."""
    try:
        from bcast.sim import compiled
    except ImportError as exc:  # numba missing or broken on this platform
        return None, f"numba cannot be imported ({type(exc).__name__}: {exc})"
    return compiled, None


def compiled_backend_missing() -> str | None:
    """Why numba cannot run here (one line), or None; without importing numba when it is not installed."""
    return _numba_missing()


def _numba_missing() -> str | None:
    """Why numba cannot run (one line), found without importing it when it is not installed."""
    import importlib.util

    if "bcast.sim.compiled" in sys.modules:
        return None
    try:
        found = importlib.util.find_spec("numba") is not None
    except (ImportError, ValueError):  # e.g. sys.modules["numba"] = None
        found = False
    return None if found else compiled_backend()[1]


@contextlib.contextmanager
def kernel_threads(count: int):
    """Inside the block, the compiled kernels run on at most ``count`` threads.  For a caller
    that keeps the other cores busy: the kernels split runs evenly over their threads, so a
    shared core slows them all."""
    previous = kernels.set_threads(count)
    try:
        yield
    finally:
        kernels.set_threads(previous)


def numpy_seconds(cfg) -> float:
    """The numpy backend's time for ``cfg`` by the cost model (:data:`NUMPY_STEP_SECONDS`)."""
    m = cfg.task.N * cfg.task.n
    blocks = -(-cfg.runs // max(1, min(cfg.runs, BLOCK_ELEMENTS // max(1, m))))
    steps = cfg.iters + 1
    return steps * (blocks * NUMPY_STEP_SECONDS + cfg.runs * state_work(cfg.task) * NUMPY_ELEMENT_SECONDS)


class Pending:
    """A kernel another process is compiling (:func:`compiling_elsewhere`): ``done()`` when it has
    finished (or failed), ``remaining()`` seconds by its estimate."""

    def __init__(self, seconds: float):
        import threading

        self._event, self._until = threading.Event(), time.perf_counter() + float(seconds)

    def done(self) -> None:
        self._event.set()

    def finished(self) -> bool:
        return self._event.is_set()

    def remaining(self) -> float:
        return 0.0 if self._event.is_set() else max(0.0, self._until - time.perf_counter())

    def wait(self) -> None:
        self._event.wait()


_PENDING: dict = {}  # KernelSpec -> Pending: compiled elsewhere (repro's worker process)
_SPENT: dict = {}  # KernelSpec -> numpy seconds (by the model) auto ran instead of that kernel here
_KNOWN_CACHED: set = set()  # specs found in numba's cache by this process


def compiling_elsewhere(spec, seconds: float) -> Pending:
    """Tell ``auto`` that another process is compiling ``spec``'s kernel into numba's cache, expected
    to take ``seconds``: meanwhile a request runs on numpy when that is cheaper than waiting, and
    otherwise waits for it instead of compiling it a second time.  Call ``done()`` on the result
    when the other process has finished (or failed)."""
    pending = _PENDING[spec] = Pending(seconds)
    return pending


class Choice(NamedTuple):
    """What :func:`choose_backend` decided: the ``backend``, the ``note`` for the result's config
    (why auto chose numpy, or None), the kernel ``spec`` and, when the kernel must be compiled
    here first, the ``compile`` estimate (:class:`bcast.sim.kernels.CompileEstimate`, else None)."""

    backend: str
    note: str | None
    spec: kernels.KernelSpec | None = None
    compile: kernels.CompileEstimate | None = None


def _cached(spec) -> bool:
    compiled = sys.modules.get("bcast.sim.compiled")
    if spec in _KNOWN_CACHED or (compiled is not None and spec in compiled.compiled_specs()):
        return True
    found = kernels.is_cached(spec)
    if found is None:
        return True  # the cache cannot be told without numba: as if cached (numba then decides)
    if found:
        _KNOWN_CACHED.add(spec)
    return found


def choose_backend(cfg) -> Choice:
    """The backend that runs ``cfg`` (``backend="numba"`` that cannot run is an InputError saying why,
    in one line).

    ``auto`` decides by cost, as a renter decides when to buy: a request runs on numpy while the
    numpy time this process has spent on that kernel's requests, this one included (by
    :func:`numpy_seconds`), stays below the kernel's one-time price here: compiling it when numba's
    cache does not hold it (:func:`bcast.sim.kernels.compile_estimate`, a measured figure), waiting
    for it when another process is compiling it (:func:`compiling_elsewhere`), and loading numba
    when this process has not yet (:data:`NUMBA_LOAD_SECONDS`).  Then it buys: the kernel runs,
    compiled first if need be.  So a small first request never waits for a compile, and no
    process spends more than about twice the best choice.  Only where the backends agree bit for bit
    does auto pick by cost, so the choice changes no result; where they do not (the feedbacks of
    :data:`NOT_BIT_IDENTICAL`, a cost calling exp, log, ... or a power numpy leaves to pow:
    :func:`_bit_identical_cost`) it picks numba whatever the cost.  The choice is in the result's ``config["backend"]`` and ``backend_note``.
    """
    if cfg.backend == "numpy":
        return Choice("numpy", None)
    why = _numba_missing()
    spec = None
    if why is None:
        spec, why = kernels.kernel_spec(cfg)
    if why is not None:
        if cfg.backend == "numba":
            raise InputError(f"backend 'numba' is unavailable: {why}; use backend 'numpy' or 'auto'")
        return Choice("numpy", why)
    cached = _cached(spec)
    estimate = None if cached else kernels.compile_estimate(spec)
    loaded = "bcast.sim.compiled" in sys.modules
    compile_cost = 0.0 if spec.cost != kernels.POINTER or (
        loaded and sys.modules["bcast.sim.compiled"].has_expression_cost(cfg.task)) else expression_compile_seconds(cfg.task)
    from bcast.theory.budget import remaining

    left = remaining()
    compiling = compile_cost + (0.0 if cached else estimate.seconds)
    if left is not None and compiling > left:  # a compile cannot be interrupted: under a budget it must fit
        if cfg.backend == "numba":
            raise InputError(f"backend 'numba' must first compile its kernel (about {compiling:.2g} s here), more than "
                             f"the {max(left, 0):.3g} s left of the budget; use backend 'auto' or 'numpy', a larger "
                             "budget, or bcast warmup first")
        return Choice("numpy", f"auto: numpy: compiling the kernel would not fit the {left:.3g} s left of the budget")
    if cfg.backend == "numba":
        return Choice("numba", None, spec, estimate)
    if cfg.feedback.name in NOT_BIT_IDENTICAL or not _bit_identical_cost(cfg.task):
        return Choice("numba", None, spec, estimate)
    pending = _PENDING.get(spec)
    if pending is not None and (cached or pending.finished()):
        del _PENDING[spec]  # done there: cached now, or (that process failed) to be compiled here
        pending = None
    wait = 0.0 if pending is None else pending.remaining()
    price = (0.0 if loaded else NUMBA_LOAD_SECONDS) + (wait if pending is not None else
                                                        (0.0 if cached else estimate.seconds))
    price += compile_cost
    cost = numpy_seconds(cfg)
    spent = _SPENT.get(spec, 0.0)
    if spent + cost < price:
        _SPENT[spec] = spent + cost
        if pending is not None:
            why = f"another process is compiling the kernel ({spec.label}), about {wait:.1f} s to go"
        elif not cached:
            why = f"the kernel ({spec.label}) is not in numba's cache; compiling it takes {estimate.text()}"
        else:
            parts = [] if loaded else [f"loading numba (about {NUMBA_LOAD_SECONDS:g} s)"]
            if price > (0.0 if loaded else NUMBA_LOAD_SECONDS):
                parts.append(f"compiling your expression's cost (about {compile_cost:.2g} s)")
            why = f"the kernel's one-time price here is {' and '.join(parts)}"
        return Choice("numpy", f"auto: numpy, by cost: {why}, the numpy backend about {cost:.2g} s")
    if pending is not None:
        pending.wait()  # then the kernel loads from the cache (or, should that process have failed, compiles)
        cached = _cached(spec)
        estimate = None if cached else kernels.compile_estimate(spec)
    return Choice("numba", None, spec, estimate)


_BIT_IDENTICAL: dict = {}


def _bit_identical_cost(task) -> bool:
    """Whether the two backends evaluate ``task``'s J to the same bits (numpy's SIMD exp and libm's
    differ by an ulp at times, numpy's pow and numba's products too): a structured task's templates
    by :attr:`bcast.theory.tasks.structure.Structure.exact`, a user expression by
    :func:`bcast.theory.codegen.bit_identical` (once per expression), a built-in cost always (the
    kernel runs numpy's operations in numpy's order)."""
    structure = getattr(task, "structure", None)
    if structure is not None:
        return structure.exact
    if kernels.COSTS.get(kernels.task_family(task)) != kernels.POINTER:
        return True
    key = (task.params["expression"], task.N, task.n)
    if key not in _BIT_IDENTICAL:
        from bcast.theory.codegen import bit_identical

        _BIT_IDENTICAL[key] = bit_identical(task.expr)
    return _BIT_IDENTICAL[key]


def resolve_backend(cfg) -> tuple[str, str | None]:
    """(backend that runs ``cfg``, why ``auto`` chose numpy or None): :func:`choose_backend`."""
    choice = choose_backend(cfg)
    return choice.backend, choice.note


def compiling_notice(spec, estimate, where: str = "") -> str:
    """The line stderr gets before a kernel compiles (on a terminal or not); ``where``: if not here."""
    where = f" {where}" if where else ""
    return (f"bcast: compiling the numba kernel for {spec.label}{where}, {estimate.text()} (once: numba caches "
            "it; bcast warmup compiles every kernel ahead)")


class _BudgetEnded(Exception):
    """The command's budget ran out inside a batch of runs (whose runs are then not returned)."""


class _Deadline:
    """A progress-bar stand-in the kernels' driver calls between chunks of steps: raises
    :class:`_BudgetEnded` once the command's budget has run out (and forwards to a real bar)."""

    def __init__(self, bar=None, offset: int = 0):
        self.bar, self.offset = bar, offset

    def update(self, done):
        from bcast.theory.budget import budget_ended

        if self.bar is not None:
            self.bar.update(self.offset + done)
        if budget_ended():
            raise _BudgetEnded


#: Within a command budget, a batch of runs is sized to take about this share of the time left (at the
#: speed of the batch before it; the first, one run per thread, measures it), so a budget's end drops at
#: most that batch, and a chunk of steps inside it is the most it runs late.
BUDGET_BATCH_SHARE = 0.1


def run_config(cfg) -> SimulationResult:
    """Run a validated :class:`bcast.sim.config.SimulationConfig` with the batched engine
    on the backend :func:`choose_backend` picks.

    Under a command budget (:func:`bcast.theory.budget.command_budget`, ``--budget``) the runs go in
    whole batches, in order, and stop at the first batch the budget ends in: the result holds the runs
    finished before it (each exactly as without a budget: run r never depends on the batching), and
    ``config["budget"]`` says how many of the requested runs were done.
    """
    from bcast.theory.budget import remaining

    if remaining() is None:
        return _run_config(cfg)
    return _run_within_budget(cfg)


def _run_within_budget(cfg) -> SimulationResult:
    import dataclasses

    from bcast.theory.budget import current_budget, remaining

    parts, done = [], 0
    per_run = numpy_seconds(dataclasses.replace(cfg, runs=1))  # the cost model, until a batch is measured
    while done < cfg.runs:
        left = remaining()
        if left <= 0:
            break
        batch = int(max(1, min(cfg.runs - done, (BUDGET_BATCH_SHARE * left) // max(per_run, 1e-9))))
        if not parts:
            batch = min(batch, kernels.threads())  # a first small batch measures the speed here
        part = dataclasses.replace(cfg, runs=batch, first_run=cfg.first_run + done)
        started = time.perf_counter()
        try:
            parts.append(_run_config(part, deadline=True))
        except _BudgetEnded:
            break
        per_run = (time.perf_counter() - started) / batch
        done += batch
    seconds = current_budget().command
    note = (f"the budget of {seconds:g} s ended the simulation after {done} of {cfg.runs} runs (whole runs only: "
            "each is the run it would be without a budget; another machine or load may finish more)"
            if done < cfg.runs else None)
    return _joined(cfg, parts, done, {"seconds": seconds, "runs_requested": cfg.runs, "runs_done": done,
                                      "ended_by_budget": done < cfg.runs, "note": note})


def _joined(cfg, parts, done, budget) -> SimulationResult:
    """One result of the batches ``parts`` (their runs in order), its config saying what the budget did."""
    import dataclasses

    whole = dataclasses.replace(cfg, runs=done)
    if parts:
        config = dict(parts[0].config)
    else:
        config = whole.to_dict("batched", backend=None)
    config["runs"] = done
    config["budget"] = budget

    def joined(name):
        values = [getattr(part, name) for part in parts]
        if not parts or values[0] is None:
            return None if parts else _empty(cfg, name)
        return np.concatenate(values, axis=0)

    return SimulationResult.from_runs(
        whole, config, cost=joined("cost"), positions=joined("positions"), position_steps=cfg.position_steps,
        final_positions=joined("final_positions"), final_cost=joined("final_cost"),
        convergence_time=_times(cfg, parts), divergence_step=joined("divergence_step"),
        saturation_fraction=joined("saturation_fraction"), ahat=joined("ahat"))


def _times(cfg, parts):
    if not parts:
        return np.zeros(0, dtype=np.int64)
    values = [part.convergence_time for part in parts]
    return np.concatenate(values) if values[0] is not None else np.full(sum(p.final_cost.size for p in parts), -1)


def _empty(cfg, name):
    """The field ``name`` of zero runs."""
    N, n, K = cfg.task.N, cfg.task.n, cfg.iters
    shapes = {"final_positions": (0, N, n), "final_cost": (0,), "saturation_fraction": (0,),
              "divergence_step": (0,), "cost": (0, K + 1) if cfg.record_cost else None,
              "ahat": (0, K // 2) if cfg.record_ahat else None,
              "positions": None if cfg.position_steps is None else (0, cfg.position_steps.size, N, n)}
    shape = shapes[name]
    if shape is None:
        return None
    return np.zeros(shape, dtype=np.int64 if name == "divergence_step" else float)


def _run_config(cfg, deadline: bool = False) -> SimulationResult:
    choice = choose_backend(cfg)
    if choice.backend == "numba":
        compiled, why = compiled_backend()
        if compiled is None:  # installed, but it does not import here
            if cfg.backend == "numba":
                raise InputError(f"backend 'numba' is unavailable: {why}; use backend 'numpy' or 'auto'")
            return _run_numpy(cfg, why)
        if choice.compile is not None and sys.stderr is not None:
            print(compiling_notice(choice.spec, choice.compile), file=sys.stderr, flush=True)
        bar = ProgressBar(cfg.runs * (cfg.iters + 1)) if cfg.progress else None
        try:
            result = compiled.run_config(cfg, _Deadline(bar) if deadline else bar)
        finally:
            if bar is not None:
                bar.close()
        _KNOWN_CACHED.add(choice.spec)
        return result
    return _run_numpy(cfg, choice.note, deadline)


def _run_numpy(cfg, note=None, deadline=False) -> SimulationResult:
    task = cfg.task
    N, n, R, K = task.N, task.n, cfg.runs, cfg.iters
    gains = _Gains(_Table(cfg.gains.a, cfg.a_table), _Table(cfg.gains.c, cfg.c_table))
    ctrl = cfg.spec.build(gains, **cfg.options)
    steps = cfg.position_steps
    out = {
        "cost": np.empty((R, K + 1)) if cfg.record_cost else None,
        "ahat": np.empty((R, K // 2)) if cfg.record_ahat else None,
        "positions": None if steps is None else np.full((R, steps.size, N, n), np.nan),
        "final_positions": np.empty((R, N, n)),
        "final_cost": np.empty(R),
        "convergence_time": np.full(R, -1, dtype=np.int64),
        "divergence_step": np.full(R, -1, dtype=np.int64),
        "saturation_fraction": np.empty(R),
    }
    block = max(1, min(R, BLOCK_ELEMENTS // (N * n)))
    shown = ProgressBar(R * (K + 1)) if cfg.progress else None
    bar = _Deadline(shown) if deadline else shown
    try:
        with np.errstate(all="ignore"):
            for r0 in range(0, R, block):
                _run_block(cfg, ctrl, slice(r0, min(R, r0 + block)), out, bar)
    finally:
        if shown is not None:
            shown.close()
    return SimulationResult.from_runs(
        cfg, cfg.to_dict("batched", backend="numpy", backend_note=note),
        cost=out["cost"], positions=out["positions"], position_steps=steps, final_positions=out["final_positions"],
        final_cost=out["final_cost"], convergence_time=out["convergence_time"],
        divergence_step=out["divergence_step"], saturation_fraction=out["saturation_fraction"], ahat=out["ahat"],
    )


def _run_block(cfg, ctrl, rows, out, bar):
    """Simulate the runs ``rows``.  Diverged runs are frozen by removing them
    from the live arrays, so the rest go on at full speed."""
    task = cfg.task
    N, n, K = task.N, task.n, cfg.iters
    R = rows.stop - rows.start
    streams = [cfg.streams(r) for r in range(rows.start, rows.stop)]
    x = np.empty((R, N, n))
    x[:] = np.asarray(task.x0, dtype=float)
    state = ctrl.init(x)
    fb, bound, threshold = cfg.feedback, cfg.bound, cfg.threshold

    live = np.arange(R)  # block indices of the runs still simulated
    all_live = True
    div_step = np.full(R, -1, dtype=np.int64)
    conv = np.full(R, -1, dtype=np.int64)
    final_x = np.empty((R, N, n))
    final_J = np.empty(R)
    sat_count = np.zeros(R, dtype=np.int64)
    odd_count = np.zeros(R, dtype=np.int64)
    cost_rec = _ColumnRecorder(out["cost"], rows)
    ahat_rec = _ColumnRecorder(out["ahat"], rows)
    pos_steps = {} if cfg.position_steps is None else {int(s): i for i, s in enumerate(cfg.position_steps)}

    n_even = (K + 1) // 2  # even steps k < K, each draws beta(k)
    draw_chunk = int(max(1, min(MAX_DRAW_CHUNK, DRAW_BUFFER_BYTES // (8 * R * N * n))))
    betas, beta_start = None, 0
    spare = [None, None]
    noise, noise_start = None, 0
    J = np.zeros(R)
    waiting = True  # some live run has not reached the threshold yet

    for k in range(K + 1):
        J = np.asarray(task.cost(x), dtype=float).reshape(live.size)
        # Divergence check: one fast global reduction; per run only when it trips.
        size = np.abs(x).max() if x.size else 0.0
        if not (size <= bound and np.isfinite(size) and np.isfinite(J).all()):
            per_run = np.abs(x).reshape(live.size, -1).max(axis=1)
            bad = ~(per_run <= bound) | ~np.isfinite(per_run) | ~np.isfinite(J)
        else:
            bad = None
        where = None if all_live else live
        cost_rec.add(J, where)
        if k in pos_steps:
            snap = np.full((R, N, n), np.nan)
            snap[live] = x
            out["positions"][rows, pos_steps[k]] = snap
        if threshold is not None and waiting:
            hit = J <= threshold
            if hit.any():
                hit &= conv[live] < 0
                if bad is not None:
                    hit &= ~bad
                conv[live[hit]] = k
                waiting = bool((conv[live] < 0).any())
        if bad is not None and bad.any():
            gone = live[bad]
            div_step[gone] = k
            final_x[gone] = x[bad]
            final_J[gone] = J[bad]
            keep = ~bad
            live, all_live = live[keep], False
            x, J = x[keep], J[keep]
            state = type(state)(*(field[keep] for field in state))
            streams = [s for s, kept in zip(streams, keep) if kept]
            betas = None if betas is None else betas[:, keep]
            noise = None if noise is None else noise[:, keep]
            if live.size == 0:
                break
        if k == K:
            break
        if fb.needs_noise:
            if noise is None or k - noise_start >= noise.shape[0]:
                noise_start = k
                count = min(RECORD_CHUNK, K - k)
                noise = np.empty((count, live.size))
                for j, (_, noise_rng) in enumerate(streams):
                    noise[:, j] = cfg.noise_sampler.sample(noise_rng, (count,))
            y = fb.apply(J, noise[k - noise_start])
        else:
            y = fb.apply(J)
        if k % 2 == 0:
            j = k // 2
            if betas is None or j - beta_start >= betas.shape[0]:
                beta_start = j
                count = min(draw_chunk, n_even - j)
                # Two buffers in turn: the state's xi1 may still view the other one;
                # reusing them avoids fresh pages (page faults) on every chunk.
                spare.reverse()
                shape = (count, live.size, N, n)
                if spare[0] is None or spare[0].shape != shape:
                    spare[0] = np.empty(shape)
                betas = spare[0]
                for r, (beta_rng, _) in enumerate(streams):
                    betas[:, r] = cfg.perturbation.sample(beta_rng, (count, N, n))
            u, state, _ = ctrl.step(k, state, y, betas[j - beta_start])
        else:
            u, state, info = ctrl.step(k, state, y, None)
            where = None if all_live else live
            ahat_rec.add(info["ahat"], where)
            if all_live:
                sat_count += info["saturated"]
                odd_count += 1
            else:
                sat_count[live] += info["saturated"]
                odd_count[live] += 1
        x += u  # eq. (1)
        if bar is not None and k % 64 == 0:
            bar.update(rows.start * (K + 1) + (k + 1) * R)

    cost_rec.finish()
    ahat_rec.finish()
    final_x[live] = x
    final_J[live] = J
    out["final_positions"][rows] = final_x
    out["final_cost"][rows] = final_J
    out["divergence_step"][rows] = div_step
    out["convergence_time"][rows] = conv
    out["saturation_fraction"][rows] = np.where(odd_count > 0, sat_count / np.maximum(odd_count, 1), np.nan)


simulate = simulator(
    run_config,
    "Simulate ``runs`` independent runs of ``iters`` steps, batched over (runs, N, n); "
    "see :class:`bcast.sim.result.SimulationResult` for the fields and axis order.",
)
