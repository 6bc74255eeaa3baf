"""``check_proofs``: every claim of the proof of Theorem 1 for one task, gains, e, perturbation.

The evidence, shared by the claims:

1. ``runs`` trajectories of the modified controller (eqs. (3), (7), (8)) traced
   by :func:`bcast.proofs_checks.trace.trace`, which reproduces
   :func:`bcast.sim.reference.simulate` (the oracle) bit for bit on the same seed;
2. ``DRAWN_STATES`` drawn pairs (:func:`bcast.proofs_checks.trace.drawn_steps`):
   states near the visited ones, fresh beta, even k log-uniform up to
   ``DRAWN_K_FACTOR * iters`` (the claims are for every k >= 0);
3. the standard controller (eq. (4)) on the same draws, for ``instability``;
4. C4's verdicts (:func:`bcast.theory.conditions.check_c4`).
"""
from __future__ import annotations

import numpy as np

from bcast.jsonio import to_jsonable
from bcast.errors import InputError, require_positive
from bcast.proofs_checks import claims
from bcast.proofs_checks.taylor import box_omega, taylor_data
from bcast.proofs_checks.trace import drawn_steps, trace

#: Number of drawn (not visited) pairs checked besides the trajectories.
DRAWN_STATES = 2000
#: Drawn k go up to this multiple of iters.
DRAWN_K_FACTOR = 10_000
#: Offset of drawn states around visited ones, relative to the visited bounding box.
DRAWN_SPREAD = 0.1


def _perturbation(perturbation):
    if isinstance(perturbation, str):
        from bcast.theory.perturbations import make_perturbation

        return make_perturbation(perturbation)
    return perturbation


def check_proofs(task, gains, e, perturbation="bernoulli", *, runs=4, iters=2000, seed=0) -> dict:
    """``{claim name: ClaimResult}`` for every claim in :data:`bcast.proofs_checks.claims.CLAIM_NAMES`."""
    from bcast.theory.conditions import check_c4

    e = require_positive("e", e)
    perturbation = _perturbation(perturbation)
    if iters < 2:
        raise InputError(f"iters must be >= 2 (one pair of steps) for the proof checks, got {iters}")
    modified = trace(task, gains, controller="modified", e=e, perturbation=perturbation,
                     runs=runs, iters=iters, seed=seed)
    standard = trace(task, gains, controller="standard", perturbation=perturbation,
                     runs=runs, iters=iters, seed=seed)
    visited = modified.steps()
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(2**31,)))
    centres = visited.x if len(visited) else np.asarray(task.x0, dtype=float)[None]
    drawn = drawn_steps(task, gains, e, perturbation, rng, DRAWN_STATES, centres=centres,
                        k_max=DRAWN_K_FACTOR * iters, spread=DRAWN_SPREAD)
    samples = [visited, drawn]
    taylors = [taylor_data(task, s) for s in samples]
    c4 = check_c4(gains)
    # A rigorous omega_0 only matters when the Hessian is not constant (computed on demand).
    box_c1 = None if all(t.rigorous for t in taylors) else (lambda: box_omega(task, samples))
    sums = claims.partial_sums(modified)
    n, N = task.n, task.N
    states = [np.asarray(task.x0, dtype=float)]
    if len(visited):
        live = modified.x_even[0][np.isfinite(modified.x_even[0]).all(axis=(1, 2))]
        if live.shape[0] > 2:
            states += [live[live.shape[0] // 2], live[-1]]
    out = {
        "eq13": claims.check_eq13(samples, e, perturbation),
        "eq14": claims.check_eq14(samples, e, perturbation),
        "eq15": claims.check_eq15(samples, e, perturbation),
        "eq16": claims.check_eq16(samples, e, perturbation),
        "ahat_bounds": claims.check_ahat_bounds(samples, e),
        "eq18": claims.check_eq18(samples, taylors, n, N, box_c1),
        "eq19": claims.check_eq19(samples, taylors, n, N, e),
        "eq20": claims.check_eq20(samples, taylors, n, N, e, c4, gains, sums),
        "C4prime": claims.check_c4prime(c4, sums),
        "eq3A": claims.check_eq3a(task, perturbation, states, rng),
        "saturation_bound": claims.check_saturation_bound(samples, e, n),
        "ahat_sum_diverges": claims.check_ahat_sum_diverges(modified, c4, gains),
        "instability": claims.check_instability(standard, modified, e, task, gains, perturbation),
    }
    return out


def jsonable(value):
    """JSON-safe ``value``; NaN/inf become the strings "nan", "inf", "-inf"."""
    return to_jsonable(value)


def to_json(results: dict) -> dict:
    """The CLI's JSON object: ``{"claims": {name: {verdict, method, detail, witness, corrected, data}}}``."""
    return {"claims": {name: jsonable(result.to_json()) for name, result in results.items()}}
