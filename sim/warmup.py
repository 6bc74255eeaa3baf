"""``bcast warmup`` / ``bcast.warmup()``: compile the numba kernels ahead (CI images, containers).

A kernel compiles on first use (seconds each: :mod:`bcast.sim.kernels`) and numba
caches it; :func:`warm_up` compiles the ones not cached yet, so that no later run
waits.  With ``workers > 1`` the kernels compile in that many spawned processes
at once (each compile is one core's work); the results are the same kernels.

:func:`compile_specs` is the piece the compile-ahead workers of ``bcast repro``
and ``bcast sweep`` use: compile a few kernels in this process, each timed.
"""
from __future__ import annotations

import time
from typing import NamedTuple

from bcast.errors import InputError
from bcast.sim import kernels


class Warmed(NamedTuple):
    """One kernel of a warm-up: its ``spec``, whether it was already ``cached`` and the ``seconds``
    compiling (or loading) it took."""

    spec: kernels.KernelSpec
    cached: bool
    seconds: float

    def to_dict(self) -> dict:
        return {"kernel": self.spec.label, "name": self.spec.name, "cached": self.cached,
                "seconds": round(self.seconds, 3)}


def compile_specs(specs, notice: bool = False) -> list:
    """Compile (or load) each kernel of ``specs`` in this process: ``[(spec, seconds)]``; with
    ``notice``, stderr is told first of each kernel that is not cached (the engine's notice)."""
    import sys

    from bcast.sim.engine import compiled_backend, compiling_notice

    compiled, why = compiled_backend()
    if compiled is None:
        raise InputError(f"cannot compile the kernels: {why}")
    done = []
    for spec in map(kernels.KernelSpec._make, specs):
        if notice and spec not in compiled.compiled_specs() and not kernels.is_cached(spec):
            print(compiling_notice(spec, kernels.compile_estimate(spec)), file=sys.stderr, flush=True)
        started = time.perf_counter()
        compiled.kernel(spec)
        done.append((spec, time.perf_counter() - started))
    return done


def _compile_one(spec) -> tuple:
    return compile_specs([spec])[0]


def _compile_and_report(specs, connection) -> None:
    """A compile-ahead process: compile each spec, then send it back."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's; it ends us
    for spec in specs:
        compile_specs([spec])
        connection.send(tuple(spec))
    connection.close()


class CompileAhead:
    """Compile the kernels of ``specs`` that numba's cache lacks in a spawned process, while this one
    goes on (a long ``bcast sweep``): each is announced to the engine
    (:func:`bcast.sim.engine.compiling_elsewhere`), which meanwhile runs a request on numpy when that
    is cheaper than waiting, and otherwise waits for the kernel rather than compiling it twice; other
    processes find it in the cache when it lands.  Nothing starts without numba or with every kernel
    cached (``process`` is then None).  :meth:`close` ends the process if it is still compiling.
    """

    def __init__(self, specs, notice: bool = True):
        import multiprocessing
        import sys
        import threading

        from bcast.sim import engine

        self.process, self.pending = None, {}
        if engine.compiled_backend_missing() is not None:
            return
        specs = [spec for spec in dict.fromkeys(map(kernels.KernelSpec._make, specs)) if kernels.is_cached(spec) is False]
        if not specs:
            return
        context = multiprocessing.get_context("spawn")  # never fork a process with kernel threads
        ours, theirs = context.Pipe(duplex=False)
        try:
            self.process = context.Process(target=_compile_and_report, args=(tuple(map(tuple, specs)), theirs),
                                           daemon=True, name="bcast-compile-ahead")
            self.process.start()
        except (OSError, NotImplementedError, PermissionError):  # no second process here: compiled on use
            self.process = None
            return
        finally:
            theirs.close()
        for spec in specs:
            estimate = kernels.compile_estimate(spec)
            self.pending[spec] = engine.compiling_elsewhere(spec, estimate.seconds)
            if notice:
                print(engine.compiling_notice(spec, estimate, where="in another process, meanwhile"),
                      file=sys.stderr, flush=True)
        self.watcher = threading.Thread(target=self._watch, args=(ours,), daemon=True, name="bcast-compile-watch")
        self.watcher.start()

    def _watch(self, connection) -> None:
        try:
            while True:
                self.pending[kernels.KernelSpec(*connection.recv())].done()
        except (EOFError, OSError):  # finished, or gone: what it did not compile compiles on use
            pass
        finally:
            connection.close()
            for pending in self.pending.values():
                pending.done()

    def close(self) -> None:
        if self.process is not None:
            if self.process.is_alive():
                self.process.terminate()
            self.process.join()
            self.process = None


def warm_up(everything: bool = False, *, workers: int = 1, progress=None) -> list:
    """Compile every kernel of :func:`bcast.sim.kernels.warmup_specs` that numba's cache does not hold.

    Parameters
    ----------
    everything : bool, default False
        Also the kernels of the other perturbation laws and feedbacks (16 in all, instead of the
        4 default ones every controller, limit and ``bcast repro`` run on).
    workers : int, default 1
        Compile in this many spawned processes at once (one core each); 1 compiles here.
    progress : callable, optional
        Called with a line per kernel as it is done.

    Returns
    -------
    list of Warmed
        Every kernel, in order, cached before or compiled now, with its seconds.
    """
    specs = kernels.warmup_specs(everything)
    cached = {spec: bool(kernels.is_cached(spec)) for spec in specs}
    todo = [spec for spec in specs if not cached[spec]]
    results = {}

    def finished(spec, seconds):
        results[spec] = Warmed(spec, cached[spec], seconds)
        if progress is not None:
            what = "cached already" if cached[spec] else f"compiled in {seconds:.1f} s"
            progress(f"bcast warmup: {spec.label}: {what}")

    for spec in specs:
        if cached[spec]:
            finished(spec, 0.0)
    if workers > 1 and len(todo) > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=min(workers, len(todo)),
                                 mp_context=multiprocessing.get_context("spawn")) as pool:
            for future in as_completed([pool.submit(_compile_one, tuple(spec)) for spec in todo]):
                finished(*future.result())
    else:
        for spec in todo:
            finished(*_compile_one(spec))
    return [results[spec] for spec in specs]


__all__ = ["CompileAhead", "Warmed", "compile_specs", "warm_up"]
