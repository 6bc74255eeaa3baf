"""The one evidence object every proof claim reads (:class:`ProofEvidence`).

``check_proofs`` (:mod:`bcast.proofs_checks.run`) builds one ProofEvidence for a
task, gains, saturation level e and perturbation, and hands it to every claim
of :data:`bcast.proofs_checks.claims.CLAIMS`.  What it holds:

1. ``modified``: ``runs`` trajectories of the modified controller (eqs. (3),
   (7), (8)) traced by :func:`bcast.proofs_checks.trace.trace`, which reproduces
   :func:`bcast.sim.reference.simulate` (the oracle) bit for bit on the same seed;
2. ``samples``: ``[trajectory, drawn]``, the executed pairs (2k, 2k+1) of those
   trajectories and ``DRAWN_STATES`` drawn pairs
   (:func:`bcast.proofs_checks.trace.drawn_steps`): states near the visited
   ones, fresh beta, even k log-uniform up to ``DRAWN_K_FACTOR * iters`` (the
   claims are for every k >= 0);
3. ``taylors``: delta_0 (eq. (17)) and the segment Hessian norms of each sample
   (:func:`bcast.proofs_checks.taylor.taylor_data`), and ``omega_box``, C1's
   rigorous omega_0 on the box of all segments (needed only when a Hessian is
   not constant);
4. ``c4``: C4's verdict (:func:`bcast.theory.conditions.check_c4`);
5. ``ahat_sums``: the partial sums of ahat and a along the trajectories;
6. ``standard``: the standard controller (eq. (4)) on the same draws, for the
   instability claim;
7. ``states``: the fixed states at which eq. (3A)'s mean is computed;
8. ``rng``: the generator eq. (3A)'s Monte Carlo draws from;
9. ``exact``: the :class:`bcast.proofs_checks.certify.ExactModel` that re-verifies a
   float candidate at exact inputs before any claim reports it as a witness
   (floats may search, only exact or interval arithmetic decides).

Every part is computed on first use and cached, so a claim pays only for what
it reads and the costly parts (traces, Hessian estimates, interval bounds) are
computed at most once.  Any part can instead be given to the constructor (a
test checking one claim on a hand-made sample passes ``samples=[sample]``).
"""
from __future__ import annotations

from functools import cached_property

import numpy as np

from bcast.errors import InputError
from bcast.proofs_checks.taylor import box_omega, taylor_data
from bcast.proofs_checks.trace import drawn_steps, trace
from bcast.sim.config import _int_option
from bcast.theory.perturbations import as_perturbation

#: The simulated evidence's size and seed when not given (``bcast proofs``, ``bcast.proofs`` and
#: :func:`bcast.proofs_checks.run.check_proofs` read it).
PROOF_DEFAULTS = {"runs": 4, "iters": 2000, "seed": 0}

#: Number of drawn (not visited) pairs checked besides the trajectories.
DRAWN_STATES = 2000
#: Drawn k go up to this multiple of iters.
DRAWN_K_FACTOR = 10_000
#: Offset of drawn states around visited ones, relative to the visited bounding box.
DRAWN_SPREAD = 0.1

#: The parts computed on first use (or given to the constructor).
LAZY_PARTS = ("modified", "standard", "samples", "taylors", "c4", "omega_box", "ahat_sums", "states", "rng",
              "exact")

__all__ = ["ProofEvidence", "ahat_partial_sums", "estimate_proof_bytes", "DRAWN_STATES", "DRAWN_K_FACTOR",
           "DRAWN_SPREAD", "LAZY_PARTS"]


def estimate_proof_bytes(task, runs: int, iters: int) -> int:
    """Peak memory of the evidence, before anything is allocated (arithmetic only).

    Two traces (modified and standard), each about 7 arrays of (runs, iters//2, N, n) with
    its perturbations; the flat samples of the trajectory and the drawn pairs (6 such
    arrays); the Taylor data's finite-difference Hessians ((N n)^2 per row, at most
    ``MAX_HESSIAN_ROWS`` rows, 4 temporaries) unless the Hessian is constant in closed
    form; the simulation's own results and gain tables.
    """
    from bcast.proofs_checks.taylor import MAX_HESSIAN_ROWS

    m = task.N * task.n
    pairs = runs * (iters // 2) + DRAWN_STATES
    closed_form = getattr(task.family, "constant_hessian", None) is not None and task.family.name != "expression"
    structure = getattr(task, "structure", None)
    if structure is not None:  # one sparse Hessian at a time (its COO and CSR copies), a dense one below 400
        entries = sum(term.size(task.N) * len(term.variables) ** 2 for term in structure.terms)
        hessians = 8 * 6 * entries + (8 * m * m * 3 if m <= 400 else 0)
    else:
        hessians = 0 if closed_form else 4 * 8 * m * m * min(pairs, MAX_HESSIAN_ROWS)
    return 8 * m * (2 * 7 + 6) * pairs + 16 * runs * (iters + 1) * 2 + 2 * 48 * iters + hessians


def _check_proof_size(task, runs: int, iters: int) -> None:
    from bcast.sim.config import MAX_SIMULATION_BYTES, MAX_SIMULATION_WORK, format_bytes, state_work

    size = estimate_proof_bytes(task, runs, iters)
    shown = f"runs={runs}, iters={iters}, N={task.N}, n={task.n}"
    if size > MAX_SIMULATION_BYTES:
        raise InputError(f"the proof checks would need about {format_bytes(size)} of memory ({shown}), over the "
                         f"limit {format_bytes(MAX_SIMULATION_BYTES)}; use fewer runs (--runs) or steps (--iters)")
    work = 2 * runs * (iters + 1) * state_work(task)
    if work > MAX_SIMULATION_WORK:
        raise InputError(f"the proof checks would touch {work:.3g} state elements ({shown}), over the limit "
                         f"{MAX_SIMULATION_WORK:.3g}; use fewer runs (--runs) or steps (--iters)")


class ProofEvidence:
    """Everything the claims of the proof of Theorem 1 read, for one task, gains, e and perturbation.

    Parameters
    ----------
    task, gains
        The task (cost J, x(0), N robots of n dimensions) and the gain schedules a(k), c(k).
    e : float
        The saturation level of gamma, eq. (7), as resolved by the caller (:func:`bcast.proofs` takes it
        through the modified controller's keyword ``e``, which declares, defaults and validates it).
    perturbation : str or Perturbation, optional
        The distribution of beta (C5); default Bernoulli, eq. (9) (``DEFAULT_PERTURBATION``).
    runs, iters, seed
        The simulated trajectories: ``runs`` runs of ``iters`` steps (iters >= 2: one pair of steps).
    **given
        Parts to use instead of computing them, by the names of :data:`LAZY_PARTS`.

    Attributes (lazy, cached)
    -------------------------
    modified, standard : Trace
        The traced modified (eqs. (7)-(8)) and standard (eq. (4)) controllers, same seed.
    samples : list of StepSample
        ``[trajectory pairs of modified, drawn pairs]``.
    taylors : list of TaylorData
        delta_0 (eq. (17)) and segment Hessian norms, one per sample.
    omega_box : tuple (omega_0 or None, C1 verdict or None)
        C1 on the box of all sampled segments (:func:`bcast.proofs_checks.taylor.box_omega`):
        a rigorous upper bound on the Hessian's spectral norm there.
    c4 : verdict
        :func:`bcast.theory.conditions.check_c4` of ``gains``.
    ahat_sums : dict
        :func:`ahat_partial_sums` of ``modified``.
    states : list of ndarray (N, n)
        x(0) and, when a run lasts long enough, its middle and last visited x(2j): the fixed
        states of eq. (3A).
    rng : numpy Generator
        The stream eq. (3A)'s Monte Carlo continues: it follows the drawn pairs on one
        generator seeded from ``seed``, so it is the same whichever claims ran before.
    exact : ExactModel
        J, grad J, the gains and e at exact inputs (:mod:`bcast.proofs_checks.certify`).
    """

    def __init__(self, task, gains, e, perturbation=None, *, runs=PROOF_DEFAULTS["runs"],
                 iters=PROOF_DEFAULTS["iters"], seed=PROOF_DEFAULTS["seed"], **given):
        unknown = sorted(set(given) - set(LAZY_PARTS))
        if unknown:
            raise TypeError(f"unknown evidence part(s) {', '.join(unknown)}; choose from {', '.join(LAZY_PARTS)}")
        self.task = task
        self.gains = gains
        self.e = float(e)  # resolved and validated by the caller (the modified controller's keyword e)
        self.perturbation = as_perturbation(perturbation)
        runs, seed = _int_option("runs", runs, 1), _int_option("seed", seed, 0)
        if isinstance(iters, (int, np.integer)) and not isinstance(iters, bool) and iters < 2:
            raise InputError(f"iters must be >= 2 (one pair of steps) for the proof checks, got {iters}")
        iters = _int_option("iters", iters, 2)
        if not given.keys() & {"modified", "standard", "samples"}:
            _check_proof_size(task, runs, iters)  # before any trace is allocated
        self.runs, self.iters, self.seed = runs, iters, seed
        self.__dict__.update(given)  # pre-fills the cached properties

    def __repr__(self) -> str:
        done = [name for name in LAZY_PARTS if name in self.__dict__]
        return (f"ProofEvidence(task={getattr(self.task, 'name', self.task)!r}, e={self.e!r}, "
                f"perturbation={getattr(self.perturbation, 'name', self.perturbation)!r}, runs={self.runs}, "
                f"iters={self.iters}, seed={self.seed}; computed: {', '.join(done) or 'nothing'})")

    # ------------------------------------------------------------ trajectories

    @cached_property
    def modified(self):
        return trace(self.task, self.gains, controller="modified", e=self.e, perturbation=self.perturbation,
                     runs=self.runs, iters=self.iters, seed=self.seed)

    @cached_property
    def standard(self):
        return trace(self.task, self.gains, controller="standard", perturbation=self.perturbation,
                     runs=self.runs, iters=self.iters, seed=self.seed)

    # ------------------------------------------------------------ samples and their Taylor data

    @cached_property
    def _stream(self):
        # One stream for the drawn pairs and then eq. (3A); spawn_key keeps it apart from the runs' streams.
        return np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(2**31,)))

    @cached_property
    def samples(self):
        visited = self.modified.steps()
        centres = visited.x if len(visited) else np.asarray(self.task.x0, dtype=float)[None]
        drawn = drawn_steps(self.task, self.gains, self.e, self.perturbation, self._stream, DRAWN_STATES,
                            centres=centres, k_max=DRAWN_K_FACTOR * self.iters, spread=DRAWN_SPREAD)
        return [visited, drawn]

    @cached_property
    def taylors(self):
        return [taylor_data(self.task, sample) for sample in self.samples]

    @cached_property
    def omega_box(self):
        # Costly (interval arithmetic); only a violation with an estimated omega_0 asks for it.
        return box_omega(self.task, self.samples)

    # ------------------------------------------------------------ gains

    @cached_property
    def c4(self):
        from bcast.theory.conditions import check_c4

        return check_c4(self.gains)

    @cached_property
    def ahat_sums(self):
        return ahat_partial_sums(self.modified)

    # ------------------------------------------------------------ eq. (3A)

    @cached_property
    def states(self):
        states = [np.asarray(self.task.x0, dtype=float)]
        if self.modified.alive.any():
            x_even = self.modified.x_even[0]
            live = x_even[np.isfinite(x_even).all(axis=(1, 2))]
            if live.shape[0] > 2:
                states += [live[live.shape[0] // 2], live[-1]]
        return states

    @cached_property
    def exact(self):
        from bcast.proofs_checks.certify import ExactModel

        return ExactModel(self.task, self.gains, self.e)

    @cached_property
    def rng(self):
        if "samples" not in self.__dict__:
            self.samples  # the drawn pairs come first on the stream
        return self._stream


def ahat_partial_sums(trace) -> dict:
    """Per run: sum_j ahat(2j) and sum_j a(2j) over the executed pairs, at a few checkpoints."""
    P = trace.pairs
    if P == 0:
        return {"checkpoints": [], "runs": []}
    points = sorted({max(1, P // 8), max(1, P // 4), max(1, P // 2), P})
    out = []
    for r in range(trace.runs):
        alive = trace.alive[r]
        ahat = np.where(alive, trace.ahat[r], 0.0)
        cum_ahat = np.cumsum(ahat)
        cum_a = np.cumsum(np.where(alive, trace.a, 0.0))
        out.append({
            "run": r,
            "sum_ahat": [float(cum_ahat[p - 1]) for p in points],
            "sum_a": [float(cum_a[p - 1]) for p in points],
            "ratio": [float(cum_ahat[p - 1] / cum_a[p - 1]) if cum_a[p - 1] > 0 else None for p in points],
            "pairs_executed": int(alive.sum()),
        })
    return {"checkpoints_pairs": points, "checkpoints_k": [2 * p for p in points], "runs": out}
