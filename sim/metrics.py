"""Outcome measures of a run that both simulators and the reproduction share."""
from __future__ import annotations

import numpy as np

#: Robot-target pairs per block of the dense distance computation (bounds its memory).
DENSE_PAIRS = 2**20
#: Above this many robot-target pairs per state, a k-d tree per state replaces the dense distances.
TREE_ABOVE = 4096


def assignment_success(positions, targets, radius) -> np.ndarray:
    """Each target has exactly one robot within ``radius``: positions (..., N, n) -> bool (...).

    A state with a non-finite coordinate is never a success.  Dense distances in
    blocks of states for small N; a k-d tree per state for large N (so N = 10,000
    stays within memory).
    """
    x = np.asarray(positions, dtype=float)
    p = np.asarray(targets, dtype=float)
    batch, (N, n) = x.shape[:-2], x.shape[-2:]
    flat = x.reshape((-1, N, n))
    ok = np.zeros(flat.shape[0], dtype=bool)
    live = np.flatnonzero(np.isfinite(flat).all(axis=(1, 2)))
    if N * p.shape[0] <= TREE_ABOVE:
        block = max(1, DENSE_PAIRS // max(1, N * p.shape[0] * n))
        for start in range(0, live.size, block):
            idx = live[start:start + block]
            with np.errstate(all="ignore"):  # huge finite positions overflow to inf: far from every target
                dist = np.sqrt(((flat[idx, :, None, :] - p[None, None, :, :]) ** 2).sum(axis=-1))
            ok[idx] = ((dist <= radius).sum(axis=1) == 1).all(axis=1)
        return ok.reshape(batch)
    from scipy.spatial import cKDTree

    for r in live:
        counts = cKDTree(flat[r]).query_ball_point(p, radius, return_length=True)
        ok[r] = bool((counts == 1).all())
    return ok.reshape(batch)
