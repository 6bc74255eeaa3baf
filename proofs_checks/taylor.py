"""The constants delta_0 (eq. (17)) and omega_0 (C1) of the Taylor bound, eq. (18).

For a set of pairs (a :class:`bcast.proofs_checks.trace.StepSample`):

- ``grad_inf`` = ||grad J(x(2k))||_inf per row, exact up to rounding
  (``task.gradient``); ``delta_0`` = its maximum over the set, the smallest
  delta_0 that satisfies eq. (17) at every visited x(2k) (a finite set).
- ``grad_dot_beta`` = grad J(x(2k)) . beta(2k).
- The Hessian on the segment [x(2k), x(2k) + c(2k) beta(2k)] of each row:
  for a task with a constant Hessian (consensus, or a user polynomial of
  degree <= 2) it is exact and ``rigorous`` is True; otherwise it is
  estimated by central differences of the exact gradient at t = 0, 1/2, 1 on
  the segment, a *lower* estimate of the supremum (``rigorous`` False).
  Per row: the spectral norm ``spec`` (largest |eigenvalue|), the Frobenius
  norm ``frob`` and the largest entry ``maxabs`` (maxabs <= spec <= frob).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Points t on the segment x + t c beta where a non-constant Hessian is sampled.
SEGMENT_POINTS = (0.0, 0.5, 1.0)
#: Central-difference step relative to max(1, |x|) (truncation ~h^2, rounding ~eps/h).
FD_RELATIVE_STEP = 1e-5
#: Most rows whose Hessians are estimated (a strided subset beyond this).
MAX_HESSIAN_ROWS = 4000
#: Relative outward padding of the box of all segments (covers the float rounding of x + c beta).
BOX_PAD = 2.0**-40


@dataclass
class TaylorData:
    grad_inf: np.ndarray  # (M,)
    grad_dot_beta: np.ndarray  # (M,)
    delta_0: float
    spec: np.ndarray  # (M,) sup over the segment (estimate unless rigorous), NaN if not estimated
    frob: np.ndarray
    maxabs: np.ndarray
    rigorous: bool
    method: str

    @property
    def omega_spec(self) -> float:
        return _nanmax(self.spec)

    @property
    def omega_frob(self) -> float:
        return _nanmax(self.frob)

    @property
    def omega_maxabs(self) -> float:
        return _nanmax(self.maxabs)


def _nanmax(values) -> float:
    values = np.asarray(values, dtype=float)
    finite = values[np.isfinite(values)]
    return float(finite.max()) if finite.size else float("nan")


def constant_hessian(task):
    """The Hessian (nN, nN) when it is provably constant, else None.

    Asked of the task's family (:meth:`bcast.theory.tasks.Task.constant_hessian`):
    consensus and formation have constant closed forms; a user expression has one
    when it is a polynomial of total degree <= 2 (its exact Hessian).
    """
    return task.constant_hessian()


def _norms(H):
    with np.errstate(all="ignore"):
        sym = 0.5 * (H + np.swapaxes(H, -1, -2))
        finite = np.isfinite(sym).all(axis=(-2, -1))
        spec = np.full(H.shape[:-2], np.nan)
        if finite.any():
            spec[finite] = np.abs(np.linalg.eigvalsh(sym[finite])).max(axis=-1)
        frob = np.sqrt((H * H).sum(axis=(-2, -1)))
        maxabs = np.abs(H).max(axis=(-2, -1))
    return spec, frob, maxabs


def _fd_hessian(task, x):
    """Central differences of the exact gradient: (M, nN, nN)."""
    M, N, n = x.shape
    m = N * n
    h = FD_RELATIVE_STEP * np.maximum(1.0, np.abs(x).max(axis=(1, 2)))
    H = np.empty((M, m, m))
    with np.errstate(all="ignore"):
        for col in range(m):
            step = np.zeros((M, N, n))
            step.reshape(M, m)[:, col] = h
            g_plus = task.gradient(x + step).reshape(M, m)
            g_minus = task.gradient(x - step).reshape(M, m)
            H[:, :, col] = (g_plus - g_minus) / (2.0 * h[:, None])
    return H


#: Hessian entries a structured task's segment norms may touch in all (rows x points x nonzeros):
#: the rows are strided beyond this.
STRUCTURED_HESSIAN_WORK = 2 * 10**7


def _structured_norms(task, points):
    """(spec, frob, maxabs) of the structure's own Hessian (its templates' derivatives, in floats) at
    each point (M, N, n): dense below 400 coordinates, else sparse (eigsh for the spectral norm)."""
    from scipy.sparse.linalg import ArpackError, eigsh

    structure = task.structure
    m = task.N * task.n
    out = np.full((3, points.shape[0]), np.nan)
    with np.errstate(all="ignore"):
        for row, point in enumerate(points):
            H = structure.hessian_sparse(point)
            data = H.data
            if not np.isfinite(data).all():
                continue
            out[1, row] = np.sqrt((data * data).sum())
            out[2, row] = np.abs(data).max() if data.size else 0.0
            if m <= 400 or data.size == 0:
                out[0, row] = np.abs(np.linalg.eigvalsh(H.toarray())).max() if data.size else 0.0
                continue
            try:
                out[0, row] = float(np.abs(eigsh(H, k=1, which="LM", return_eigenvectors=False)).max())
            except (ArpackError, ValueError):
                pass
    return out


def _hessian_rows(task, M: int) -> int:
    """Rows whose segment Hessians are estimated: :data:`MAX_HESSIAN_ROWS`, fewer for a structured task
    whose Hessian has many entries (:data:`STRUCTURED_HESSIAN_WORK`)."""
    structure = getattr(task, "structure", None)
    if structure is None:
        return MAX_HESSIAN_ROWS
    entries = sum(term.size(task.N) * len(term.variables) ** 2 for term in structure.terms)
    return int(max(8, min(MAX_HESSIAN_ROWS, STRUCTURED_HESSIAN_WORK // max(1, entries * len(SEGMENT_POINTS)))))


def taylor_data(task, sample) -> TaylorData:
    """delta_0, grad . beta and the segment Hessian norms of every row of ``sample``."""
    x, beta = sample.x, sample.beta
    M = x.shape[0]
    with np.errstate(all="ignore"):
        grad = np.asarray(task.gradient(x), dtype=float)
        grad_inf = np.abs(grad).max(axis=(1, 2)) if M else np.empty(0)
        grad_dot_beta = (grad * beta).sum(axis=(1, 2))
    delta_0 = _nanmax(grad_inf)
    H0 = constant_hessian(task)
    if H0 is not None:
        spec, frob, maxabs = (np.full(M, float(np.ravel(v)[0])) for v in _norms(H0.reshape((1,) + H0.shape[-2:])))
        return TaylorData(grad_inf, grad_dot_beta, delta_0, spec, frob, maxabs, True,
                          "constant Hessian, exact (closed form)")
    spec = np.full(M, np.nan)
    frob = np.full(M, np.nan)
    maxabs = np.full(M, np.nan)
    rows = np.arange(M)
    limit = _hessian_rows(task, M)
    if M > limit:
        rows = np.linspace(0, M - 1, limit).astype(int)
    structured = getattr(task, "structure", None) is not None
    if rows.size:
        for t in SEGMENT_POINTS:
            point = x[rows] + t * sample.c_even[rows, None, None] * beta[rows]
            s, f, mx = _structured_norms(task, point) if structured else _norms(_fd_hessian(task, point))
            spec[rows] = np.fmax(spec[rows], s)
            frob[rows] = np.fmax(frob[rows], f)
            maxabs[rows] = np.fmax(maxabs[rows], mx)
    how = ("the templates' Hessians (sympy derivatives of each template, in floats)" if structured else
           "central differences of the exact gradient")
    method = (
        f"estimate: {how} at t = {SEGMENT_POINTS} on each segment"
        + (f" ({rows.size} of {M} rows)" if rows.size < M else "")
        + "; a lower estimate of the supremum, not a rigorous bound"
    )
    return TaylorData(grad_inf, grad_dot_beta, delta_0, spec, frob, maxabs, False, method)


def segment_box(samples):
    """(lower, upper) of length nN containing every segment [x, x + c beta] of ``samples`` (None if empty).

    Padded outward by :data:`BOX_PAD` (relative), so it also contains the exact segments
    (the exact c(2k) and the exact sum, not their floats) that a re-verified witness uses.
    """
    lows, highs = [], []
    for sample in samples:
        if len(sample) == 0:
            continue
        with np.errstate(all="ignore"):
            end = sample.x + sample.c_even[:, None, None] * sample.beta
            both = np.concatenate([sample.x, end]).reshape(2 * len(sample), -1)
        both = both[np.isfinite(both).all(axis=1)]
        if both.size:
            lows.append(both.min(axis=0))
            highs.append(both.max(axis=0))
    if not lows:
        return None
    lower, upper = np.min(lows, axis=0), np.max(highs, axis=0)
    # Padded outward so that the exact segments (exact c(2k), not its float) lie inside too.
    pad = BOX_PAD * np.maximum(np.abs(lower), np.abs(upper)) + np.finfo(float).tiny
    return lower - pad, upper + pad


def box_omega(task, samples):
    """C1 on the box of all sampled segments, as ``bcast check --box`` decides it (the condition's
    search and the kernel's certificate; per template for a task written with sums).

    Returns (omega_0 or None, Verdict): omega_0 is the certified upper bound on the Hessian's
    spectral norm over the box when C1 holds there.
    """
    from bcast.theory.conditions import CONDITIONS

    box = segment_box(samples)
    if box is None:
        return None, None
    result = CONDITIONS["C1"].run({"task": task, "box": box})
    omega = (result.data or {}).get("omega_0") if result.verdict == "holds" else None
    return (float(omega) if omega is not None else None), result
