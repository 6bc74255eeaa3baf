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
    blocks of states for small N; for large N a k-d tree per state, asked for the two
    nearest robots of each target (so N = 10,000 stays within memory and N = 5,000,000
    takes seconds, not minutes).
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

    # Exactly one robot within radius <=> the nearest is within it and the second nearest is not:
    # two nearest neighbours per target, O(N log N) however crowded the targets are (counting
    # every robot in each ball costs O(N^2) when many robots crowd one target).
    # compact_nodes=False: with shrunk cells, queries far from robots on a curve (the default layout's
    # arc) took 100 s for N = 1e6; with plain cells 0.4 s, and no slower on uniform or clustered robots.
    reach = np.nextafter(radius, np.inf)  # the tree's upper bound is strict; "within" includes the radius
    for r in live:
        distances, _ = cKDTree(flat[r], compact_nodes=False).query(p, k=2, distance_upper_bound=reach)
        ok[r] = bool(np.all(distances[:, 0] <= radius) and not np.any(distances[:, 1] <= radius))
    return ok.reshape(batch)
