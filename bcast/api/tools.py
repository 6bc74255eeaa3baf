"""The facade's tool verbs: ``bcast bench`` (speed as ratios within one run) and ``bcast warmup``
(compile the numba kernels ahead).  Like every verb, the CLI parses, makes one call here, renders."""
from __future__ import annotations

import time

__all__ = ["bench", "warmup", "BENCH_PEAK_BYTES", "BENCH_REPEATS"]

#: Peak memory of ``bench(quick=True)`` and of the full bench, rounded up from the measured peak
#: resident sizes (165 MiB and 717 MiB on the 2-core reference machine): checked upfront.
BENCH_PEAK_BYTES = {True: 256 * 2**20, False: 1024 * 2**20}
#: Repeats per timing of :func:`bench` (each figure is their median), for Python and the CLI alike.
BENCH_REPEATS = 3


def _refuse(function, unknown: dict) -> None:
    from bcast.api import _refuse_unknown  # the facade's one refusal (imported late: bcast.api imports us)

    _refuse_unknown(function, unknown)


def bench(*, quick: bool = False, repeats: int | None = None, progress: bool = False, lines: bool = True,
          **unknown) -> dict:
    """Measure bcast's speed and memory as ratios and medians within one run (``bcast bench``).

    Every throughput figure is a ratio to a plain scalar Python loop of eqs. (1)-(5), (7)-(8)
    (:mod:`bcast.sim.plain_loop`), timed in the same run; the first-run rows use a cold numba
    cache (a new empty ``NUMBA_CACHE_DIR``).

    Parameters
    ----------
    quick : bool, default False
        Small sizes (seconds, not minutes); the full-size targets are then not judged.
    repeats : int, optional
        Repeats per timing; each figure is their median (default ``bcast.api.tools.BENCH_REPEATS``, 3).
    progress : bool, default False
        A bar over the steps (drawn only on a terminal), with a line per step above it.
    lines : bool, default True
        With ``progress``, also the step lines (False when stdout carries JSON).
    **unknown
        Refused with :class:`bcast.InputError`: any other keyword is a mistake, named in the message.

    Returns
    -------
    dict
        The measurements, the targets and whether each is met (``bcast.api.rendering.bench_table``
        renders it as the CLI prints it).
    """
    from bcast.api import require_memory
    from bcast.sim.bench import STEPS, run_all
    from bcast.theory.tasks.base import positive_size
    from bcast.sim.progress import StepProgress

    _refuse(bench, unknown)
    repeats = positive_size("repeats", repeats, BENCH_REPEATS)
    require_memory(BENCH_PEAK_BYTES[bool(quick)], "bcast bench" + (" --quick" if quick else ""),
                   "free some memory" + ("" if quick else ", or run bench --quick"))
    if not progress:
        return run_all(quick=bool(quick), repeats=repeats)
    with StepProgress(STEPS, "bench", lines=lines) as bar:  # a bar only on a terminal
        return run_all(quick=bool(quick), repeats=repeats, progress=bar)


def warmup(*, everything: bool = False, workers: int | None = None, log=None, **unknown) -> dict:
    """Compile, ahead, the numba kernels that numba's cache does not hold yet (``bcast warmup``).

    Parameters
    ----------
    everything : bool, default False
        (``--all``) Also the kernels of the other perturbation laws and feedbacks (16 in all, instead of the 4
        that every controller, limit and ``bcast repro`` run on).
    workers : int, optional
        Compile in this many processes at once (default: the cores available).
    log : callable, optional
        Called with a line per kernel as it is done.
    **unknown
        Refused with :class:`bcast.InputError`: any other keyword is a mistake, named in the message.

    Returns
    -------
    dict
        ``{"kernels": [...], "compiled": int, "cached": int, "seconds": float}``: every kernel, cached
        before or compiled now, with its seconds.
    """
    from bcast.sim import kernels
    from bcast.sim.warmup import warm_up
    from bcast.theory.tasks.base import positive_size

    _refuse(warmup, unknown)
    workers = positive_size("workers", workers, kernels.default_threads())
    started = time.perf_counter()
    done = warm_up(bool(everything), workers=workers, progress=log)
    compiled = sum(not entry.cached for entry in done)
    return {"kernels": [entry.to_dict() for entry in done], "compiled": compiled, "cached": len(done) - compiled,
            "seconds": round(time.perf_counter() - started, 3)}
