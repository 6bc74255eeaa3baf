"""Per-step internals of the broadcast control loop, for the proof checks.

:mod:`sim` reports trajectories (cost, positions, ahat) but not the per-step
quantities the proof of Theorem 1 talks about.  :func:`trace` runs the same
loop as :mod:`bcast.sim.engine` -- the controller's own pure ``step``
(:mod:`bcast.sim.controllers`), the same random streams
(:func:`bcast.sim.config.run_streams`: run r's beta(k) drawn at even k from its
own generator) and the same divergence rule -- and keeps, for every pair of
steps (2j, 2j+1) of every run:

- ``x_even`` x(2j) and ``x_odd`` x(2j+1) = x(2j) + c(2j) beta(2j), eq. (10);
- ``beta`` beta(2j), ``y_even`` y(2j) = J(x(2j)), ``y_odd`` y(2j+1), eq. (5);
- ``delta_J`` = y(2j+1) - xi_i3 = J(x(2j) + c beta) - J(x(2j));
- ``d`` the update vector of eq. (8) and ``u_odd`` u(2j+1), eq. (4) or (7);
- ``ahat`` eq. (13)'s effective gain (the controller's ``info``).

Only the identity feedback f of eq. (5) is traced (the paper's choice), so
y = J.  :func:`tests.test_proofs_trace` checks that the traced trajectory
equals :func:`bcast.sim.reference.simulate`'s (the oracle) on the same seed.

:class:`StepSample` is the flat form every claim check reads: one row per
pair (run, j) of a trajectory, or one row per drawn state (see
:func:`drawn_steps`), with the paper's symbols as field names.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bcast.errors import InputError
from bcast.jsonio import to_jsonable
from bcast.sim.config import DEFAULT_BOUND, make_config
from bcast.sim.controllers import effective_gain, gamma


@dataclass
class Trace:
    """Per-pair internals of ``runs`` runs; axis order (runs, pairs, robots, dims).

    P = ``iters // 2`` complete pairs.  Entries of pairs not reached (after a
    run's divergence) are NaN and ``alive`` is False there.  ``cost`` is
    (runs, iters+1) like :class:`bcast.sim.result.SimulationResult`'s.
    """

    controller: str
    e: float | None
    k_even: np.ndarray  # (P,) the even steps 2j
    a: np.ndarray  # (P,) a(2j+1), the gain used at the odd step
    c: np.ndarray  # (P,) c(2j+1), used in d (eq. (8)) and eq. (13)
    c_even: np.ndarray  # (P,) c(2j), the random movement's length, eq. (10)
    x_even: np.ndarray  # (R, P+1, N, n): x(0), x(2), ..., x(2P)
    x_odd: np.ndarray  # (R, P, N, n)
    beta: np.ndarray  # (R, P, N, n)
    y_even: np.ndarray  # (R, P)
    y_odd: np.ndarray  # (R, P)
    delta_J: np.ndarray  # (R, P)
    d: np.ndarray  # (R, P, N, n)
    u_odd: np.ndarray  # (R, P, N, n)
    ahat: np.ndarray  # (R, P)
    alive: np.ndarray  # (R, P) bool: pair j executed (u(2j+1) applied)
    cost: np.ndarray  # (R, iters+1)
    divergence_step: np.ndarray  # (R,) int, -1 if not diverged
    final_positions: np.ndarray  # (R, N, n)
    config: dict = field(default_factory=dict)

    @property
    def runs(self) -> int:
        return int(self.x_odd.shape[0])

    @property
    def pairs(self) -> int:
        return int(self.x_odd.shape[1])

    def steps(self) -> "StepSample":
        """The executed pairs of all runs as one flat :class:`StepSample`."""
        run, j = np.nonzero(self.alive)
        return StepSample(
            source="trajectory",
            run=run,
            k=self.k_even[j],
            x=self.x_even[run, j],
            beta=self.beta[run, j],
            a=self.a[j],
            c=self.c[j],
            c_even=self.c_even[j],
            delta_J=self.delta_J[run, j],
            d=self.d[run, j],
            u_odd=self.u_odd[run, j],
            ahat=self.ahat[run, j],
            x_odd=self.x_odd[run, j],
            x_next=self.x_even[run, j + 1],
        )


FIELDS = ("run", "k", "x", "beta", "a", "c", "c_even", "delta_J", "d", "u_odd", "ahat", "x_odd", "x_next")


@dataclass
class StepSample:
    """M pairs of steps (2k, 2k+1) in the paper's symbols, one row each.

    ``k`` is the even step 2k; ``x`` x(2k) (M, N, n); ``beta`` beta(2k);
    ``a``, ``c`` the gains a(2k+1), c(2k+1); ``c_even`` c(2k);
    ``delta_J`` = J(x + c_even beta) - J(x); ``d`` eq. (8); ``u_odd`` the odd
    input; ``ahat`` eq. (13); ``x_odd`` x(2k+1) and ``x_next`` x(2k+2) as
    the simulation produced them (None for drawn states).  ``run`` is the run index for
    trajectory rows and -1 for drawn rows.
    """

    source: str
    run: np.ndarray
    k: np.ndarray
    x: np.ndarray
    beta: np.ndarray
    a: np.ndarray
    c: np.ndarray
    c_even: np.ndarray
    delta_J: np.ndarray
    d: np.ndarray
    u_odd: np.ndarray | None
    ahat: np.ndarray
    x_odd: np.ndarray | None = None
    x_next: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.k.shape[0])

    def where(self, mask) -> "StepSample":
        """The rows where ``mask`` holds."""
        mask = np.asarray(mask, dtype=bool)
        pick = {}
        for name in FIELDS:
            value = getattr(self, name)
            pick[name] = None if value is None else value[mask]
        return StepSample(source=self.source, **pick)

    def row(self, m: int) -> dict:
        """Row m as a JSON-friendly witness (lists of floats, non-finite as None; robot and coordinate 1-based)."""
        out = {
            "source": self.source,
            "row": int(m),
            "k": int(self.k[m]),
            "x(2k)": to_jsonable(self.x[m]),
            "beta(2k)": to_jsonable(self.beta[m]),
            "a": float(self.a[m]),
            "c": float(self.c[m]),
            "Delta_J": float(self.delta_J[m]),
            "ahat_eq13": float(self.ahat[m]),
        }
        if int(self.run[m]) >= 0:
            out["run"] = int(self.run[m])
        return out


def update_vector(a, c, delta_J, beta):
    """d of eq. (8): ``a (Delta J / c) beta^{-1}`` per robot; a, c, Delta J (M,), beta (M, N, n)."""
    with np.errstate(all="ignore"):
        return a[:, None, None] * ((delta_J / c)[:, None, None] * (1.0 / beta))


def trace(
    task,
    gains,
    *,
    controller="modified",
    e=None,
    c_bar=None,
    perturbation=None,
    runs=1,
    iters=2000,
    seed=0,
    bound=DEFAULT_BOUND,
) -> Trace:
    """Run the control loop and keep the per-pair internals (see the module docstring).

    Validates its input through :func:`bcast.sim.config.make_config` (the
    simulators' own checks), so bad input raises the same InputError.
    """
    cfg = make_config(
        task, controller=controller, gains=gains, e=e, c_bar=c_bar, perturbation=perturbation,
        runs=runs, iters=iters, seed=seed, bound=bound, record_cost=False, record_ahat=False,
    )
    if cfg.limit not in (None, "elementwise"):  # the standard and CDRM controllers have no limit
        raise InputError("the proof checks trace the paper's elementwise gamma only")
    ctrl = cfg.spec.build(cfg.gains, **cfg.options)
    N, n, R, K = task.N, task.n, cfg.runs, cfg.iters
    P = K // 2
    even_draws = (K + 1) // 2
    betas = np.empty((R, even_draws, N, n))
    for r in range(R):
        beta_rng, _ = cfg.streams(r)
        betas[r] = cfg.perturbation.sample(beta_rng, (even_draws, N, n))
    a_tab = np.asarray(cfg.a_table, dtype=float)
    c_tab = np.broadcast_to(np.asarray(cfg.spec.perturbation_gain(cfg.gains, cfg.options)(np.arange(K)), dtype=float),
                            (K,))
    nan_pairs = np.full((R, P), np.nan)
    nan_vectors = np.full((R, P, N, n), np.nan)
    out = dict(
        x_even=np.full((R, P + 1, N, n), np.nan), x_odd=nan_vectors.copy(), beta=nan_vectors.copy(),
        y_even=nan_pairs.copy(), y_odd=nan_pairs.copy(), delta_J=nan_pairs.copy(), d=nan_vectors.copy(),
        u_odd=nan_vectors.copy(), ahat=nan_pairs.copy(),
    )
    alive_pair = np.zeros((R, P), dtype=bool)
    cost = np.full((R, K + 1), np.nan)
    divergence_step = np.full(R, -1, dtype=np.int64)
    x = np.broadcast_to(np.asarray(task.x0, dtype=float), (R, N, n)).copy()
    final = x.copy()
    live = np.ones(R, dtype=bool)
    state = ctrl.init(x)
    with np.errstate(all="ignore"):
        for k in range(K + 1):
            J = np.asarray(task.cost(x), dtype=float).reshape(R)
            bad = ~np.isfinite(J) | ~np.isfinite(x).all(axis=(1, 2)) | (np.abs(x) > cfg.bound).any(axis=(1, 2))
            reached = live.copy()
            divergence_step[live & bad] = k
            cost[reached, k] = J[reached]
            final[reached] = x[reached]
            j = k // 2
            if k % 2 == 0 and j <= P:
                out["x_even"][reached, j] = x[reached]  # x(2j), also the state a run diverged at
            live &= ~bad
            if k == K or not live.any():
                break
            y = J  # eq. (5), f = identity
            beta = betas[:, j] if k % 2 == 0 else state.xi1
            u, state, info = ctrl.step(k, state, y, beta)
            if k % 2 == 0:
                if j < P:
                    out["beta"][live, j] = beta[live]
                    out["y_even"][live, j] = y[live]
            else:
                alive_pair[live, j] = True
                out["x_odd"][live, j] = x[live]
                out["y_odd"][live, j] = y[live]
                out["delta_J"][live, j] = np.asarray(info["delta_J"])[live]
                out["d"][live, j] = np.asarray(info["d"])[live]
                out["u_odd"][live, j] = u[live]
                out["ahat"][live, j] = np.broadcast_to(np.asarray(info["ahat"], dtype=float), (R,))[live]
            x = np.where(live[:, None, None], x + u, x)  # eq. (1); diverged runs stay frozen
    k_even = 2 * np.arange(P)
    return Trace(
        controller=controller,
        e=cfg.e,
        k_even=k_even,
        a=a_tab[k_even + 1] if P else np.empty(0),
        c=c_tab[k_even + 1] if P else np.empty(0),
        c_even=c_tab[k_even] if P else np.empty(0),
        alive=alive_pair,
        cost=cost,
        divergence_step=divergence_step,
        final_positions=final,
        config={"controller": controller, "e": cfg.e, "runs": R, "iters": K, "seed": cfg.seed,
                "perturbation": cfg.perturbation.name, "bound": cfg.bound},
        **out,
    )


def drawn_steps(task, gains, e, perturbation, rng, count, *, centres, k_max, spread=0.1) -> StepSample:
    """``count`` random pairs: a state near ``centres``, a fresh beta, a random even k.

    States: a random centre (a visited state) plus a uniform offset of
    ``spread`` times the centres' bounding-box size per coordinate (at least
    ``spread``).  k: even, log-uniform on [0, k_max] (so late, small-gain steps
    are drawn too).  beta from ``perturbation``; Delta J = J(x + c beta) - J(x),
    d (eq. (8)) and ahat (eq. (13)) computed from the paper's formulas.
    """
    centres = np.asarray(centres, dtype=float).reshape((-1, task.N, task.n))
    centres = centres[np.isfinite(centres).all(axis=(1, 2))]
    if centres.size == 0:
        centres = np.asarray(task.x0, dtype=float)[None]
    size = np.maximum(centres.max(axis=0) - centres.min(axis=0), 1.0)
    pick = rng.integers(0, centres.shape[0], count)
    x = centres[pick] + spread * size * rng.uniform(-1.0, 1.0, (count, task.N, task.n))
    k = 2 * (np.floor(np.expm1(rng.uniform(0.0, np.log1p(k_max / 2), count)))).astype(np.int64)
    beta = perturbation.sample(rng, (count, task.N, task.n))
    return step_sample(task, gains, e, x, beta, k, source="drawn")


def step_sample(task, gains, e, x, beta, k, *, source="drawn") -> StepSample:
    """The pairs (2k, 2k+1) of the modified controller started at states ``x`` with ``beta``.

    ``x``, ``beta`` (M, N, n); ``k`` (M,) even steps.  Computes Delta J =
    J(x + c(2k) beta) - J(x), d (eq. (8)) with a(2k+1), c(2k+1), ahat (eq. (13))
    and u(2k+1) = -c(2k) beta - gamma(d) (eq. (7)) from the paper's formulas.
    """
    x = np.asarray(x, dtype=float)
    beta = np.asarray(beta, dtype=float)
    k = np.asarray(k, dtype=np.int64).reshape(-1)
    count = k.shape[0]
    with np.errstate(all="ignore"):
        a = np.broadcast_to(np.asarray(gains.a(k + 1), dtype=float), (count,)).copy()
        c = np.broadcast_to(np.asarray(gains.c(k + 1), dtype=float), (count,)).copy()
        c_even = np.broadcast_to(np.asarray(gains.c(k), dtype=float), (count,)).copy()
        delta_J = task.cost(x + c_even[:, None, None] * beta) - task.cost(x)
        d = update_vector(a, c, delta_J, beta)
        ahat = effective_gain(a, c, e, delta_J)
        u_odd = -c_even[:, None, None] * beta - gamma(d, e)
    return StepSample(
        source=source, run=np.full(count, -1), k=k, x=x, beta=beta, a=a, c=c, c_even=c_even,
        delta_J=delta_J, d=d, u_odd=u_odd, ahat=ahat,
    )
