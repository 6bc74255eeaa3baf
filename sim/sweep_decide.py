"""``bcast sweep --decide``: each cell runs until its question is answered (:class:`bcast.sim.sequential.Question`).

The runs come in rounds of ``spec.batch`` runs per cell still open (runs
``[0, batch)``, ``[batch, 2 batch)``, ... of the cell's own streams, at most
``spec.runs``).  A round's chunks are (one open cell) x (the round's run range),
the same content-addressed pure functions as every sweep chunk
(:func:`bcast.sim.sweep.run_chunk`, :class:`bcast.sim.sweep.ChunkKeys`), so a
stored chunk is reused and any scheduler computes the same numbers.  After a
round, each open cell's anytime-valid interval of the asked proportion
(:class:`bcast.sim.confseq.Sequence`, one look per round) is read: the cell
stops when the interval lies on one side of the level (``holds`` / ``fails``),
else it stays open (``unknown``) until ``spec.runs``.  The stopping rule is a
deterministic function of the chunks' results and of the fixed rounds, so every
scheduler stops every cell at the same run count.
"""
from __future__ import annotations

import time

import numpy as np

from bcast.sim import confseq
from bcast.sim.sequential import OUTCOMES, batches
from bcast.sim.sweep import FIELDS, Chunk, ChunkKeys, SweepResult, _execute, cell_seconds

__all__ = ["run_deciding"]


def run_deciding(spec, *, workers: int = 1, client=None, store=None) -> SweepResult:
    """The sweep of ``spec`` (with a question) in rounds, each cell stopping when decided (module docstring)."""
    started = time.perf_counter()
    C, R = len(spec.cells), spec.runs
    arrays = {name: np.zeros((C, R), dtype=dtype) for name, dtype in FIELDS.items()}
    used = np.zeros(C, dtype=np.int64)
    sequences = [confseq.Sequence(alpha=spec.alpha) for _ in range(C)]
    decisions = [{"decision": "unknown", "runs": 0, "interval": [0.0, 1.0]} for _ in range(C)]
    keyer = ChunkKeys(spec)
    open_cells, counts, how = list(range(C)), {"chunks": 0, "from_store": 0, "computed": 0}, "in-process"
    outcome = OUTCOMES[spec.question.outcome]
    for start, count in batches(R, spec.batch):
        if not open_cells:
            break
        r0 = spec.first_run + start
        chunks = [Chunk(c, c + 1, r0, r0 + count, cell_seconds(spec.task, spec.iters, count)) for c in open_cells]
        keys = [keyer(chunk) for chunk in chunks]
        todo = []
        for i, (chunk, (key, text)) in enumerate(zip(chunks, keys)):
            values = None if store is None else store.get(key, text)
            if values is None:
                todo.append((i, spec.job(chunk)))
            else:
                _place(arrays, chunk, start, values)
                counts["from_store"] += 1
        results, how = _execute(todo, workers, client, [key for key, _ in keys])
        try:
            for i, values in results:
                _place(arrays, chunks[i], start, values)
                if store is not None:
                    store.put(*keys[i], values)
        finally:
            results.close()
        counts["chunks"] += len(chunks)
        counts["computed"] += len(todo)
        for c in open_cells:
            used[c] = start + count
            window = {name: arrays[name][c, start:start + count] for name in FIELDS}
            interval = sequences[c].add(outcome(window).astype(float))
            decisions[c] = {"decision": spec.question.decide(interval), "runs": int(used[c]),
                            "interval": list(interval)}
        open_cells = [c for c in open_cells if decisions[c]["decision"] == "unknown"]
    execution = {**counts, "executor": how, "seconds": round(time.perf_counter() - started, 3),
                 "store": None if store is None else store.root, "runs_total": int(used.sum()),
                 "runs_fixed": C * R}
    return SweepResult(spec, arrays, execution, runs_used=used, decisions=decisions)


def _place(arrays, chunk, start: int, values) -> None:
    for name in FIELDS:
        arrays[name][chunk.cell_start, start:start + values[name].shape[1]] = values[name][0]
