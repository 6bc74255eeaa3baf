"""The compiled backend of :mod:`bcast.sim.engine`: numba kernels, parallel over runs.

Same system, same records, same streams as the numpy backend (eqs. (1)-(5),
(7)-(8); the module docstring of :mod:`bcast.sim.engine` gives the step order
and the divergence rule).  One kernel, :func:`advance`, moves a block of runs
through a range of steps; ``prange`` spreads the runs over the cores, and each
run rebuilds its own PCG64 streams inside the kernel
(:mod:`bcast.sim.compiled_random`), so there is no per-run Python work and no
pre-drawn randomness: memory is the state (runs x N n, three arrays) and the
records asked for.

What is compiled where:

- the task's cost J is a first-class function argument of the kernel with the
  fixed signature :data:`COST_SIGNATURE` ``cost(x (N n,), targets (N, n), params) -> J``,
  so the kernel compiles once and is cached (``cache=True``) for every task;
- built-in task families have hand-written costs, :data:`KERNEL_COSTS`
  (family name -> njit cost, with :data:`KERNEL_COST_PARAMS` giving their
  ``params``); a user expression task gets its cost from
  :func:`bcast.theory.codegen.compile_expression` with ``backend="numba"``;
- controllers, limits, feedbacks and perturbation laws are selected by codes:
  :data:`KERNEL_CONTROLLERS`, :data:`KERNEL_LIMITS`, :data:`KERNEL_FEEDBACKS`
  and :data:`bcast.sim.compiled_random.KERNEL_PERTURBATIONS`.  A registered
  component without an entry has no kernel: :func:`unsupported` says so and the
  ``auto`` backend uses numpy.

Arithmetic follows the numpy backend operation for operation (d = ((1/xi1)
(Delta J / c)) a, gamma = clip, the same eq. (13)), so the two agree to the last
bit except where numpy sums in another order (the consensus cost's einsum); the
tests hold them to ``ENGINE_VS_REFERENCE_RTOL``.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange, types

from bcast.sim import compiled_random as cr
from bcast.sim.compiled_random import KERNEL_PERTURBATIONS
from bcast.sim.metrics import assignment_success
from bcast.sim.result import SimulationResult

#: The signature every kernel cost has: ``cost(x, targets, params) -> J``, ``x`` the flat
#: robot-major state (N n,), ``targets`` flat the same way (or empty), ``params`` the family's
#: numbers (:data:`KERNEL_COST_PARAMS`).
COST_SIGNATURE = types.float64(types.float64[::1], types.float64[::1], types.float64[::1])
_COST_TYPE = types.FunctionType(COST_SIGNATURE)
_OPTS = dict(cache=True, nogil=True, error_model="numpy")

#: Elements per state array in one block of runs (bounds the state's memory).
STATE_ELEMENTS = 2**21
#: Steps per kernel call when a progress bar is drawn between calls.
PROGRESS_STEPS = 256


# ---------------------------------------------------------------- built-in costs


#: Elements numpy's einsum sums per inner-loop call (its iterator's buffer size).
EINSUM_BUFFER = 8192


@njit(inline="always", **_OPTS)
def _square(x, p, e):
    diff = x[e] - p[e]
    return diff * diff


@njit(**_OPTS)
def _einsum_square_sum(x, p, start, stop):
    """sum of (x_e - p_e)^2 over e in [start, stop), in the order of numpy's einsum inner loop
    on x86-64 (baseline SSE: two lanes, a 4x unrolled multiply-add, then the lanes added)."""
    lane0 = 0.0
    lane1 = 0.0
    e = start
    while stop - e >= 8:
        lane0 = _square(x, p, e) + (_square(x, p, e + 2) + (
            _square(x, p, e + 4) + (_square(x, p, e + 6) + lane0)))
        lane1 = _square(x, p, e + 1) + (_square(x, p, e + 3) + (
            _square(x, p, e + 5) + (_square(x, p, e + 7) + lane1)))
        e += 8
    while e < stop:
        lane0 = _square(x, p, e) + lane0
        if e + 1 < stop:
            lane1 = _square(x, p, e + 1) + lane1
        e += 2
    return lane0 + lane1


@njit(COST_SIGNATURE, **_OPTS)
def consensus_cost(x, targets, params):
    """Eq. (21) (reading): J = sum_i ||x_i - p_i||^2, summed as the numpy cost's einsum does
    (so the backends agree bit for bit where numpy's einsum is the x86-64 baseline loop)."""
    total = 0.0
    for start in range(0, x.size, EINSUM_BUFFER):
        total = total + _einsum_square_sum(x, targets, start, min(x.size, start + EINSUM_BUFFER))
    return total


@njit(**_OPTS)
def _distance(x, i, point, j, n):
    """||x_i - point_j|| over flat robot-major arrays."""
    total = 0.0
    for d in range(n):
        diff = x[i * n + d] - point[j * n + d]
        total += diff * diff
    return math.sqrt(total)


@njit(**_OPTS)
def _attraction(x, targets, N, n):
    total = 0.0
    for i in range(N):
        product = 1.0
        for j in range(N):
            product *= _distance(x, i, targets, j, n)
        total += product
    return total


@njit(COST_SIGNATURE, **_OPTS)
def role_assignment_cost(x, targets, params):
    """Eq. (6) (reading): sum_i prod_j ||x_i - p_j|| + lam / prod_{i<j} ||x_i - x_j||; params (n, lam)."""
    n = int(params[0])
    N = x.size // n
    overlap = 1.0
    for i in range(N):
        for j in range(i + 1, N):
            overlap *= _distance(x, i, x, j, n)
    return _attraction(x, targets, N, n) + params[1] / overlap


@njit(COST_SIGNATURE, **_OPTS)
def role_assignment_as_printed_cost(x, targets, params):
    """Eq. (6) as printed: sum_i prod_j ||x_i - p_j|| + lam / prod_{i<j} ||x_i - p_j||; params (n, lam)."""
    n = int(params[0])
    N = x.size // n
    overlap = 1.0
    for i in range(N):
        for j in range(i + 1, N):
            overlap *= _distance(x, i, targets, j, n)
    return _attraction(x, targets, N, n) + params[1] / overlap


#: Task family name -> hand-written kernel cost (signature :data:`COST_SIGNATURE`).
KERNEL_COSTS = {
    "consensus": consensus_cost,
    "role-assignment": role_assignment_cost,
    "role-assignment-as-printed": role_assignment_as_printed_cost,
}
#: Costs the kernel calls directly (inlined) instead of through its function-pointer
#: argument, by code (a pointer call costs about a fifth of a consensus step); the rest
#: of :data:`KERNEL_COSTS` and the expression costs go through the pointer.
CONSENSUS_CODE, ROLE_ASSIGNMENT_CODE = 1, 2
INLINED_COSTS = {"consensus": CONSENSUS_CODE, "role-assignment": ROLE_ASSIGNMENT_CODE}
#: Task family name -> ``params`` of its kernel cost, from the task.
KERNEL_COST_PARAMS = {
    "consensus": lambda task: np.zeros(0),
    "role-assignment": lambda task: np.array([float(task.n), float(task.params["lam"])]),
    "role-assignment-as-printed": lambda task: np.array([float(task.n), float(task.params["lam"])]),
}

# ---------------------------------------------------------------- components

LIMIT_NONE, LIMIT_ELEMENTWISE, LIMIT_EUCLIDEAN = 0, 1, 2
#: Modified controller's limit name -> kernel code.
KERNEL_LIMITS = {"elementwise": LIMIT_ELEMENTWISE, "euclidean": LIMIT_EUCLIDEAN}
FEEDBACK_IDENTITY, FEEDBACK_LOG, FEEDBACK_QUANTIZE, FEEDBACK_NOISE = 0, 1, 2, 3
#: Feedback name (eq. (5)) -> kernel code.
KERNEL_FEEDBACKS = {"identity": FEEDBACK_IDENTITY, "log": FEEDBACK_LOG, "quantize": FEEDBACK_QUANTIZE,
                    "noise": FEEDBACK_NOISE}
#: Controller name -> ``options -> (limit code, e, c_bar)``; e and c_bar NaN when unused
#: (c_bar given: the random movement has that constant length instead of c(k)).
KERNEL_CONTROLLERS = {
    "standard": lambda options: (LIMIT_NONE, math.nan, math.nan),
    "modified": lambda options: (KERNEL_LIMITS[options["limit"]], float(options["e"]), math.nan),
    "cdrm": lambda options: (LIMIT_NONE, math.nan, float(options["c_bar"])),
}

# Layout of the kernel's integer and float options.
(I_LIMIT, I_FEEDBACK, I_LAW, I_HAS_THRESHOLD, I_ITERS, I_K0, I_K1, I_DIMS, I_RECORD_COST, I_RECORD_AHAT,
 I_RECORD_POSITIONS, I_USE_C_BAR, I_NEEDS_NOISE, I_COST_CODE) = range(14)
F_E, F_C_BAR, F_Q, F_SIGMA, F_BOUND, F_THRESHOLD, F_LAW_A, F_LAW_B = range(8)
# Columns of the per-run status.
S_ALIVE, S_DIVERGED_AT, S_CONVERGED_AT, S_SATURATED, S_ODD = range(5)


def task_family(task) -> str:
    """The name the kernel costs are keyed by: the task's family (its name for the built-ins)."""
    family = getattr(task, "family", None)
    return getattr(family, "name", None) or task.name


def unsupported(cfg) -> str | None:
    """Why ``cfg`` has no compiled kernel (one line), or None when it has one."""
    family = task_family(cfg.task)
    if family not in KERNEL_COSTS and family != "expression":
        return f"task family {family!r} has no compiled kernel cost"
    if cfg.controller not in KERNEL_CONTROLLERS:
        return f"controller {cfg.controller!r} has no compiled kernel"
    if cfg.limit is not None and cfg.limit not in KERNEL_LIMITS:
        return f"limit {cfg.limit!r} has no compiled kernel"
    if cfg.feedback.name not in KERNEL_FEEDBACKS:
        return f"feedback {cfg.feedback.name!r} has no compiled kernel"
    name = getattr(cfg.perturbation, "name", None)
    if name not in KERNEL_PERTURBATIONS or type(cfg.perturbation).__module__ != "bcast.theory.perturbations":
        return f"perturbation {name!r} has no compiled kernel"
    return None


def kernel_cost(task):
    """(njit cost, targets, params) of ``task`` for :func:`advance`."""
    family = task_family(task)
    if family in KERNEL_COSTS:
        targets = np.array(task.targets, dtype=float).reshape(-1)  # a writable flat copy
        return KERNEL_COSTS[family], targets, KERNEL_COST_PARAMS[family](task)
    return _expression_cost(task), np.zeros(0), np.zeros(0)


_EXPRESSION_COSTS: dict = {}


def _expression_cost(task):
    """The user expression compiled by codegen's numba backend, wrapped to :data:`COST_SIGNATURE`."""
    key = (task.params["expression"], task.N, task.n)
    if key not in _EXPRESSION_COSTS:
        from bcast.theory.codegen import compile_expression

        scalar = compile_expression(task.expr, task.symbols, backend="numba").scalar

        def cost(x, targets, params):
            return scalar(x)

        _EXPRESSION_COSTS[key] = njit(COST_SIGNATURE, nogil=True, error_model="numpy")(cost)
    return _EXPRESSION_COSTS[key]


# ---------------------------------------------------------------- the kernel


@njit(inline="always", **_OPTS)
def _feedback(code, J, z, q, sigma):
    """y = f(J), eq. (5)."""
    if code == FEEDBACK_IDENTITY:
        return J
    if code == FEEDBACK_LOG:
        return math.log(J) if J > 0.0 else (-math.inf if J == 0.0 else math.nan)
    if code == FEEDBACK_QUANTIZE:
        return q * np.rint(J / q)
    return J + sigma * z


_KERNEL_SIGNATURE = types.void(
    _COST_TYPE, types.float64[::1], types.float64[::1], types.float64[::1],  # cost, targets, params, x0
    types.int64[::1], types.float64[::1], types.float64[::1], types.float64[::1],  # ints, floats, a, c
    types.uint64[::1], types.uint64[::1],  # entropy prefix, run keys
    types.float64[:, ::1], types.float64[:, ::1], types.float64[:, ::1], types.float64[::1],  # x, xi1, xi2, xi3
    types.uint64[:, ::1], types.uint64[:, ::1], types.int64[:, ::1], types.float64[::1],  # streams, status, J
    types.float64[:, ::1], types.float64[:, ::1], types.int64[::1], types.float64[:, :, ::1],  # records
)


@njit(_KERNEL_SIGNATURE, parallel=True, **_OPTS)
def advance(cost, targets, params, x0, ints, floats, a_table, c_table, prefix, run_keys,
            x, xi1, xi2, xi3, beta_state, noise_state, status, last_J,
            cost_out, ahat_out, position_index, positions_out):
    """Steps ``ints[I_K0] .. ints[I_K1] - 1`` of every live run of the block (rows of ``x``).

    At step 0 a run is initialised: x = x0, xi = (1, 0, 0) (never read before the
    first even step), its two streams seeded.  Per step k: J(x(k)); the
    divergence check (x or J not finite, or max |x_ij| > bound: the run freezes
    at k); the records; y = f(J) (eq. (5)); even k: u = c(k) beta(k) and the
    memory (beta, u, y) (eq. (3)); odd k: u = -xi2 - gamma(d), d of eq. (8), and
    eq. (13)'s ahat; x(k+1) = x(k) + u (eq. (1)).
    """
    limit, feedback, law = ints[I_LIMIT], ints[I_FEEDBACK], ints[I_LAW]
    has_threshold, K, k0, k1, n = ints[I_HAS_THRESHOLD], ints[I_ITERS], ints[I_K0], ints[I_K1], ints[I_DIMS]
    record_cost, record_ahat, record_positions = ints[I_RECORD_COST], ints[I_RECORD_AHAT], ints[I_RECORD_POSITIONS]
    use_c_bar, needs_noise, cost_code = ints[I_USE_C_BAR], ints[I_NEEDS_NOISE], ints[I_COST_CODE]
    e, c_bar, q, sigma = floats[F_E], floats[F_C_BAR], floats[F_Q], floats[F_SIGMA]
    bound, threshold, law_a, law_b = floats[F_BOUND], floats[F_THRESHOLD], floats[F_LAW_A], floats[F_LAW_B]
    m = x.shape[1]
    for r in prange(x.shape[0]):
        xr, b1, b2 = x[r], xi1[r], xi2[r]
        bstate, nstate = beta_state[r], noise_state[r]
        if k0 == 0:
            xr[:] = x0
            b1[:] = 1.0
            b2[:] = 0.0
            xi3[r] = 0.0
            cr.stream_state(prefix, run_keys[r], False, bstate)
            if needs_noise:
                cr.stream_state(prefix, run_keys[r], True, nstate)
            status[r, S_ALIVE] = 1
            status[r, S_DIVERGED_AT] = -1
            status[r, S_CONVERGED_AT] = -1
            status[r, S_SATURATED] = 0
            status[r, S_ODD] = 0
        if status[r, S_ALIVE] == 0:
            continue
        beta = np.empty(m)
        converged_at, saturated_steps, odd_steps = status[r, S_CONVERGED_AT], status[r, S_SATURATED], status[r, S_ODD]
        x_inside = True  # max |x_ij(k)| <= bound and finite; checked while x(k) is computed, after the first step
        for i in range(m):  # branch-free: NaN fails both comparisons
            size = abs(xr[i])
            x_inside &= (size <= bound) & (size < math.inf)
        for k in range(k0, k1):
            # the built-in costs called directly (inlined); any other through the function pointer
            if cost_code == CONSENSUS_CODE:
                J = consensus_cost(xr, targets, params)
            elif cost_code == ROLE_ASSIGNMENT_CODE:
                J = role_assignment_cost(xr, targets, params)
            else:
                J = cost(xr, targets, params)
            bad = not (math.isfinite(J) and x_inside)
            if record_cost:
                cost_out[r, k] = J
            if record_positions and position_index[k] >= 0:
                positions_out[r, position_index[k], :] = xr
            if has_threshold and converged_at < 0 and J <= threshold and not bad:
                converged_at = k
            if bad or k == K:
                last_J[r] = J
                status[r, S_ALIVE] = 0
                if bad:
                    status[r, S_DIVERGED_AT] = k
                    if record_cost:
                        cost_out[r, k + 1:] = math.nan
                    if record_ahat:
                        ahat_out[r, k // 2:] = math.nan
                break
            z = cr.standard_normal(nstate) if needs_noise else 0.0
            y = _feedback(feedback, J, z, q, sigma)
            c = c_bar if use_c_bar else c_table[k]
            x_inside = True
            if k % 2 == 0:  # eq. (4)/(7), even k: random movement; memory (beta, c beta, y), eq. (3)
                cr.draw_step(bstate, law, law_a, law_b, beta)
                for i in range(m):
                    u = c * beta[i]
                    b1[i] = beta[i]
                    b2[i] = u
                    xr[i] += u
                    size = abs(xr[i])
                    x_inside &= (size <= bound) & (size < math.inf)
                xi3[r] = y
                continue
            a = a_table[k]  # odd k: u = -xi2 - gamma(d), d = a (Delta J / c) xi1^-1, eq. (8)
            delta_J = y - xi3[r]
            scaled = delta_J / c
            saturated = False
            if limit == LIMIT_EUCLIDEAN:
                for i0 in range(0, m, n):
                    norm_sq = 0.0
                    for i in range(i0, i0 + n):
                        d = (1.0 / b1[i]) * scaled * a
                        norm_sq += d * d
                    norm = math.sqrt(norm_sq)
                    over = norm > e
                    saturated |= over
                    factor = e / norm if over else 1.0
                    for i in range(i0, i0 + n):
                        d = (1.0 / b1[i]) * scaled * a
                        xr[i] += -b2[i] - d * factor
                        size = abs(xr[i])
                        x_inside &= (size <= bound) & (size < math.inf)
            elif limit == LIMIT_ELEMENTWISE and law == cr.BERNOULLI:  # 1/beta = beta exactly for beta = +-1
                for i in range(m):
                    d = b1[i] * scaled * a
                    saturated |= abs(d) > e
                    g = e if d > e else d
                    g = -e if d < -e else g
                    xr[i] += -b2[i] - g
                    size = abs(xr[i])
                    x_inside &= (size <= bound) & (size < math.inf)
            elif limit == LIMIT_ELEMENTWISE:  # gamma, eq. (7): clip to [-e, e] (NaN stays NaN)
                for i in range(m):
                    d = (1.0 / b1[i]) * scaled * a
                    saturated |= abs(d) > e
                    g = e if d > e else d
                    g = -e if d < -e else g
                    xr[i] += -b2[i] - g
                    size = abs(xr[i])
                    x_inside &= (size <= bound) & (size < math.inf)
            else:
                for i in range(m):
                    xr[i] += -b2[i] - (1.0 / b1[i]) * scaled * a
                    size = abs(xr[i])
                    x_inside &= (size <= bound) & (size < math.inf)
            odd_steps += 1
            saturated_steps += saturated
            if record_ahat:  # eq. (13)
                if limit == LIMIT_NONE:
                    ahat_out[r, k // 2] = a
                else:
                    size = abs(delta_J)
                    ahat_out[r, k // 2] = e * c / size if size > c * e / a else a
        status[r, S_CONVERGED_AT] = converged_at
        status[r, S_SATURATED] = saturated_steps
        status[r, S_ODD] = odd_steps


# ---------------------------------------------------------------- driver


def _options(cfg):
    limit, e, c_bar = KERNEL_CONTROLLERS[cfg.controller](cfg.options)
    fb = cfg.feedback
    law = cfg.perturbation
    ints = np.zeros(14, dtype=np.int64)
    ints[I_COST_CODE] = INLINED_COSTS.get(task_family(cfg.task), 0)
    ints[I_LIMIT] = limit
    ints[I_FEEDBACK] = KERNEL_FEEDBACKS[fb.name]
    ints[I_LAW] = KERNEL_PERTURBATIONS[law.name]
    ints[I_HAS_THRESHOLD] = cfg.threshold is not None
    ints[I_ITERS] = cfg.iters
    ints[I_DIMS] = cfg.task.n
    ints[I_RECORD_COST] = cfg.record_cost
    ints[I_RECORD_AHAT] = cfg.record_ahat
    ints[I_RECORD_POSITIONS] = cfg.position_steps is not None
    ints[I_USE_C_BAR] = not math.isnan(c_bar)
    ints[I_NEEDS_NOISE] = fb.needs_noise
    floats = np.array([
        e, c_bar, math.nan if fb.q is None else fb.q, math.nan if fb.sigma is None else fb.sigma, cfg.bound,
        math.nan if cfg.threshold is None else cfg.threshold,
        float(getattr(law, "a", math.nan)), float(getattr(law, "b", math.nan)),
    ])
    return ints, floats


def run_config(cfg, bar=None) -> SimulationResult:
    """Run a validated configuration with the compiled kernel (``cfg`` must pass :func:`unsupported`)."""
    reason = unsupported(cfg)
    if reason is not None:
        raise ValueError(reason)
    task = cfg.task
    N, n, R, K = task.N, task.n, cfg.runs, cfg.iters
    m = N * n
    cost, targets, params = kernel_cost(task)
    ints, floats = _options(cfg)
    x0 = np.array(task.x0, dtype=float).reshape(m)
    prefix = cr.entropy_prefix(cfg.seed, cfg.stream_key)
    steps = cfg.position_steps
    position_index = np.full(K + 1 if steps is not None else 0, -1, dtype=np.int64)
    if steps is not None:
        position_index[steps] = np.arange(steps.size)
    cost_all = np.empty((R, K + 1)) if cfg.record_cost else None
    ahat_all = np.empty((R, K // 2)) if cfg.record_ahat else None
    positions = None if steps is None else np.full((R, steps.size, m), np.nan)
    final_x = np.empty((R, m))
    final_J = np.empty(R)
    status_all = np.empty((R, 5), dtype=np.int64)
    block = max(1, min(R, STATE_ELEMENTS // max(1, m)))
    chunk = PROGRESS_STEPS if bar is not None else K + 1
    empty2, empty3 = np.zeros((0, 0)), np.zeros((0, 0, 0))
    for r0 in range(0, R, block):
        rows = slice(r0, min(R, r0 + block))
        B = rows.stop - rows.start
        run_keys = np.arange(cfg.first_run + r0, cfg.first_run + r0 + B, dtype=np.uint64)
        x, xi1, xi2 = np.empty((B, m)), np.empty((B, m)), np.empty((B, m))
        xi3 = np.empty(B)
        beta_state = np.empty((B, 4), dtype=np.uint64)
        noise_state = np.empty((B, 4), dtype=np.uint64)
        status = status_all[rows]
        last_J = final_J[rows]
        cost_out = cost_all[rows] if cost_all is not None else empty2
        ahat_out = ahat_all[rows] if ahat_all is not None else empty2
        positions_out = positions[rows] if positions is not None else empty3
        for k0 in range(0, K + 1, chunk):
            ints[I_K0], ints[I_K1] = k0, min(K + 1, k0 + chunk)
            advance(cost, targets, params, x0, ints, floats, cfg.a_table, cfg.c_table, prefix, run_keys,
                    x, xi1, xi2, xi3, beta_state, noise_state, status, last_J,
                    cost_out, ahat_out, position_index, positions_out)
            if bar is not None:
                bar.update(r0 * (K + 1) + ints[I_K1] * B)
        final_x[rows] = x
    divergence_step = status_all[:, S_DIVERGED_AT].copy()
    diverged = divergence_step >= 0
    odd = status_all[:, S_ODD]
    with np.errstate(all="ignore"):
        saturation = np.where(odd > 0, status_all[:, S_SATURATED] / np.maximum(odd, 1), np.nan)
    final_positions = final_x.reshape(R, N, n)
    targets_of_task = getattr(task, "targets", None)
    success = (None if targets_of_task is None
               else assignment_success(final_positions, targets_of_task, cfg.radius) & ~diverged)
    return SimulationResult(
        cost=cost_all,
        positions=None if positions is None else positions.reshape(R, steps.size, N, n),
        position_steps=steps,
        final_positions=final_positions,
        final_cost=final_J,
        convergence_time=status_all[:, S_CONVERGED_AT].copy() if cfg.threshold is not None else None,
        diverged=diverged,
        divergence_step=divergence_step,
        success=success,
        saturation_fraction=saturation,
        ahat=ahat_all,
        config=cfg.to_dict("batched", backend="numba"),
    )
