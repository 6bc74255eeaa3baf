"""The compiled backend of :mod:`bcast.sim.engine`: numba kernels, parallel over runs.

Same system, same records, same streams as the numpy backend (eqs. (1)-(5),
(7)-(8); the module docstring of :mod:`bcast.sim.engine` gives the step order
and the divergence rule).  One kernel, :func:`advance`, moves a block of runs
through a range of steps; ``prange`` spreads the runs over the cores, and each
run rebuilds its own PCG64 streams inside the kernel (the stream contract in
kernels, below), so there is no per-run Python work and no pre-drawn randomness:
memory is the state (runs x N n, three arrays) and the records asked for.

What is compiled where:

- the task's cost J is a first-class function argument of the kernel with the
  fixed signature :data:`COST_SIGNATURE` ``cost(x (N n,), targets (N n,), params) -> J``
  (flat, robot-major), so the kernel compiles once and is cached (``cache=True``)
  for every task;
- built-in task families have hand-written costs, :data:`KERNEL_COSTS`
  (family name -> :class:`KernelCost`: code, one-run cost and ``params``), which
  the kernel calls directly over its lanes instead (a pointer call costs about a
  fifth of a consensus step); a user expression task gets its cost from
  :func:`bcast.theory.codegen.compile_expression` with ``backend="numba"``;
- controllers, limits, feedbacks and perturbation laws are selected by codes:
  :data:`KERNEL_CONTROLLERS`, :data:`KERNEL_LIMITS`, :data:`KERNEL_FEEDBACKS`
  and :data:`KERNEL_PERTURBATIONS`.  A registered component without an entry has
  no kernel: :func:`unsupported` says so and the ``auto`` backend uses numpy.

Arithmetic follows the numpy backend operation for operation (d = ((1/xi1)
(Delta J / c)) a, gamma = clip, the same eq. (13); the consensus cost sums in the
order of numpy's einsum), so the two backends agree to the last bit; the tests
require that, and the reference's ``ENGINE_VS_REFERENCE_RTOL`` where numpy's
einsum sums in another order (another numpy build or CPU).

numba's cache is keyed by the file that defines a kernel, so everything the kernel
inlines lives in this one module (a change elsewhere would leave a stale kernel).
"""
from __future__ import annotations

import math
import threading
from typing import Any, Callable, NamedTuple

import numpy as np
from llvmlite import ir
from numba import njit, prange, types
from numba.extending import intrinsic

from bcast.sim.result import SimulationResult

#: The signature every kernel cost has: ``cost(x, targets, params) -> J``, ``x`` the flat
#: robot-major state (N n,), ``targets`` flat the same way (or empty), ``params`` the family's
#: numbers (:attr:`KernelCost.params`).
COST_SIGNATURE = types.float64(types.float64[::1], types.float64[::1], types.float64[::1])
_COST_TYPE = types.FunctionType(COST_SIGNATURE)
_OPTS = dict(cache=True, nogil=True, error_model="numpy")

# ---------------------------------------------------------------- the stream contract in kernels
#
# One module on purpose: numba's cache is invalidated by a change of the file that defines a
# kernel, not of the files its callees come from, so everything the kernel inlines lives here.
#
# The stream contract (:mod:`bcast.theory.perturbations`) inside numba kernels.
#
# Each run's generators are rebuilt inside the kernel from the seed, bit for bit
# the ones :func:`bcast.sim.config.run_streams` builds with numpy, so a kernel
# needs no per-run Python work and no pre-drawn buffers:
#
# - :func:`seed_sequence_state` is ``SeedSequence(entropy, spawn_key).generate_state(4, uint64)``
#   (numpy's hash mixing of the entropy words into a pool of four 32-bit words);
# - :func:`pcg64_seeded` is ``PCG64``'s seeding of its 128-bit state from those
#   words, :func:`pcg64_next` its ``random_raw()`` (128-bit LCG step, XSL-RR output),
#   with the 128-bit state in two 64-bit halves (the high half of 64 x 64-bit
#   products from one widening multiply, an LLVM intrinsic);
# - :func:`next_double` is ``Generator.random()``: ``(w >> 11) * 2**-53``;
# - :func:`draw_step` draws one step's block (N n values) of a perturbation law, and
#   :func:`ndtri` is scipy's (Cephes) inverse normal CDF, operation for operation,
#   for the ``normal`` law and the measurement noise.
#
# tests/test_compiled_random.py checks every piece against numpy and scipy.
# All integer arithmetic is on uint64 with explicit masks: numba would turn a
# mix of signed and unsigned integers into floats.

u64 = np.uint64
_M32 = u64(0xFFFFFFFF)
_S16 = u64(16)
_S32 = u64(32)
_ONE = u64(1)
_ZERO = u64(0)

# numpy.random.SeedSequence's constants (bit_generator.pyx).
_INIT_A = u64(0x43B0D7E5)
_MULT_A = u64(0x931E8875)
_INIT_B = u64(0x8B51F9DD)
_MULT_B = u64(0x58F38DED)
_MIX_MULT_L = u64(0xCA01F9DD)
_MIX_MULT_R = u64(0x4973F715)
_POOL_SIZE = 4

# PCG64's default 128-bit multiplier (pcg64.h), high and low halves.
_PCG_MULT_HI = u64(2549297995355413924)
_PCG_MULT_LO = u64(4865540595714422341)

_DOUBLE_UNIT = 1.0 / 9007199254740992.0  # 2**-53

# Codes of the perturbation laws in kernels (names as in PERTURBATION_NAMES).
BERNOULLI, SEGMENTED_UNIFORM, UNIFORM, NORMAL = 0, 1, 2, 3
#: Law name -> kernel code; a law without an entry has no compiled kernel.
KERNEL_PERTURBATIONS = {"bernoulli": BERNOULLI, "segmented-uniform": SEGMENTED_UNIFORM,
                        "uniform": UNIFORM, "normal": NORMAL}



def int_words(value: int) -> list[int]:
    """numpy's ``_int_to_uint32_array``: 0 -> [0], else base-2**32 digits, least significant first."""
    if value == 0:
        return [0]
    out = []
    while value > 0:
        out.append(value & 0xFFFFFFFF)
        value >>= 32
    return out


def entropy_prefix(seed: int, stream_key: tuple = ()) -> np.ndarray:
    """The entropy words of ``SeedSequence(seed, spawn_key=(*stream_key, ...))`` before the run's own key.

    With a spawn key, numpy pads the seed's words with zeros to the pool size (4).
    """
    words = int_words(int(seed))
    words += [0] * (_POOL_SIZE - len(words))
    for entry in stream_key:
        words += int_words(int(entry))
    return np.array(words, dtype=np.uint64)


@njit(**_OPTS)
def _hashmix(value, hash_const):
    value = (value ^ hash_const) & _M32
    hash_const = (hash_const * _MULT_A) & _M32
    value = (value * hash_const) & _M32
    value ^= value >> _S16
    return value, hash_const


@njit(**_OPTS)
def _mix(x, y):
    result = (_MIX_MULT_L * x - _MIX_MULT_R * y) & _M32
    result ^= result >> _S16
    return result


@njit(**_OPTS)
def seed_sequence_state(entropy):
    """``SeedSequence`` with assembled entropy words ``entropy`` (uint64 holding 32-bit words):
    ``generate_state(4, np.uint64)`` as four uint64."""
    pool = np.zeros(_POOL_SIZE, dtype=np.uint64)
    hash_const = _INIT_A
    for i in range(_POOL_SIZE):
        word = entropy[i] if i < entropy.size else _ZERO
        pool[i], hash_const = _hashmix(word, hash_const)
    for i_src in range(_POOL_SIZE):
        for i_dst in range(_POOL_SIZE):
            if i_src != i_dst:
                hashed, hash_const = _hashmix(pool[i_src], hash_const)
                pool[i_dst] = _mix(pool[i_dst], hashed)
    for i_src in range(_POOL_SIZE, entropy.size):
        for i_dst in range(_POOL_SIZE):
            hashed, hash_const = _hashmix(entropy[i_src], hash_const)
            pool[i_dst] = _mix(pool[i_dst], hashed)
    out = np.empty(4, dtype=np.uint64)
    hash_const = _INIT_B
    low = _ZERO
    for i_dst in range(8):
        value = pool[i_dst % _POOL_SIZE]
        value = (value ^ hash_const) & _M32
        hash_const = (hash_const * _MULT_B) & _M32
        value = (value * hash_const) & _M32
        value ^= value >> _S16
        if i_dst % 2 == 0:
            low = value
        else:
            out[i_dst // 2] = low | (value << _S32)
    return out


@intrinsic
def _mulhi(typingctx, a, b):
    """High 64 bits of the 128-bit product a * b (one widening multiply instruction)."""
    signature = types.uint64(types.uint64, types.uint64)

    def codegen(context, builder, sig, args):
        wide = ir.IntType(128)
        product = builder.mul(builder.zext(args[0], wide), builder.zext(args[1], wide))
        return builder.trunc(builder.lshr(product, ir.Constant(wide, 64)), ir.IntType(64))

    return signature, codegen


@intrinsic
def _u(typingctx, index):
    """An int64 index as uint64, unchanged: numba then adds no negative-index wraparound
    (a select per access, which also keeps LLVM from vectorizing the lane loops)."""
    signature = types.uint64(types.int64)

    def codegen(context, builder, sig, args):
        return args[0]

    return signature, codegen


@intrinsic
def _borrowed(typingctx, array):
    """``array`` without its reference count (meminfo and parent NULL): numba increfs and decrefs
    an array (an atomic instruction each) wherever an inlined helper receives it, hundreds per
    step; on a borrowed array those vanish.  The owner must outlive every use (a caller's array)."""

    def codegen(context, builder, sig, args):
        value = builder.insert_value(args[0], ir.Constant(args[0].type.elements[0], None), 0)
        return builder.insert_value(value, ir.Constant(args[0].type.elements[1], None), 1)

    return array(array), codegen


@njit(inline="always", **_OPTS)
def mulhi_by_halves(a, b):
    """:func:`_mulhi` in 32-bit halves (for lanes: it vectorizes; and the test's check of the intrinsic)."""
    a0, a1 = a & _M32, a >> _S32
    b0, b1 = b & _M32, b >> _S32
    p00, p01, p10, p11 = a0 * b0, a0 * b1, a1 * b0, a1 * b1
    middle = (p00 >> _S32) + (p01 & _M32) + (p10 & _M32)
    return p11 + (p01 >> _S32) + (p10 >> _S32) + (middle >> _S32)


@njit(**_OPTS)
def mulhi(a, b):
    return _mulhi(a, b)


@njit(**_OPTS)
def _pcg_step(state_hi, state_lo, inc_hi, inc_lo):
    """state * MULT + inc (mod 2**128)."""
    lo = state_lo * _PCG_MULT_LO
    hi = _mulhi(state_lo, _PCG_MULT_LO) + state_hi * _PCG_MULT_LO + state_lo * _PCG_MULT_HI
    new_lo = lo + inc_lo
    carry = _ONE if new_lo < lo else _ZERO
    return hi + inc_hi + carry, new_lo


@njit(**_OPTS)
def pcg64_seeded(words):
    """PCG64 seeded from ``generate_state(4, uint64)`` words: its state as (state_hi, state_lo, inc_hi, inc_lo)."""
    init_hi, init_lo, seq_hi, seq_lo = words[0], words[1], words[2], words[3]
    inc_hi = (seq_hi << _ONE) | (seq_lo >> u64(63))
    inc_lo = (seq_lo << _ONE) | _ONE
    state_hi, state_lo = _pcg_step(_ZERO, _ZERO, inc_hi, inc_lo)
    lo = state_lo + init_lo
    carry = _ONE if lo < state_lo else _ZERO
    state_hi, state_lo = _pcg_step(state_hi + init_hi + carry, lo, inc_hi, inc_lo)
    return state_hi, state_lo, inc_hi, inc_lo


@njit(inline="always", **_OPTS)
def _pcg64_next_row(states, r):
    """:func:`pcg64_next` of row r of ``states`` (runs x 4): no array view per draw."""
    hi, lo = _pcg_step(states[r, 0], states[r, 1], states[r, 2], states[r, 3])
    states[r, 0], states[r, 1] = hi, lo
    x = hi ^ lo
    rot = hi >> u64(58)
    return (x >> rot) | (x << ((u64(64) - rot) & u64(63)))


@njit(inline="always", **_OPTS)
def _pcg64_next_lanes(states, L, words):
    """:func:`pcg64_next` of L generators side by side: ``states`` holds their (hi, lo, inc_hi,
    inc_lo) as four rows of L; words[g] = lane g's next word.  The high product in 32-bit halves
    (:func:`mulhi_by_halves`, which vectorizes; the 128-bit one does not), the same numbers."""
    for g in range(L):
        hi, lo = states[_u(g)], states[_u(L + g)]
        low = lo * _PCG_MULT_LO
        high = mulhi_by_halves(lo, _PCG_MULT_LO) + hi * _PCG_MULT_LO + lo * _PCG_MULT_HI
        lo = low + states[_u(3 * L + g)]
        hi = high + states[_u(2 * L + g)] + (_ONE if lo < low else _ZERO)
        states[_u(g)], states[_u(L + g)] = hi, lo
        x = hi ^ lo
        rot = hi >> u64(58)
        words[_u(g)] = (x >> rot) | (x << ((u64(64) - rot) & u64(63)))


@njit(inline="always", **_OPTS)
def _next_double_row(states, r):
    return float(_pcg64_next_row(states, r) >> u64(11)) * _DOUBLE_UNIT


@njit(**_OPTS)
def pcg64_next(state):
    """``random_raw()``: advance ``state`` (uint64 array [hi, lo, inc_hi, inc_lo]) in place, return the word."""
    return _pcg64_next_row(state.reshape((1, 4)), 0)


@njit(**_OPTS)
def next_double(state):
    """``Generator.random()``: one word as a double on the grid k 2**-53, k < 2**53."""
    return _next_double_row(state.reshape((1, 4)), 0)


@njit(**_OPTS)
def stream_state(prefix, run_key, child, out):
    """Fill ``out`` (4 uint64) with the PCG64 state of ``SeedSequence(seed, spawn_key=(*key, run_key[, 0]))``.

    ``prefix`` holds :func:`entropy_prefix`'s words; ``child`` adds the noise
    stream's trailing spawn-key entry 0.
    """
    extra = 1
    value = run_key
    while value >= u64(1) << _S32:
        extra += 1
        value >>= _S32
    entropy = np.empty(prefix.size + extra + (1 if child else 0), dtype=np.uint64)
    entropy[: prefix.size] = prefix
    value = run_key
    for i in range(extra):
        entropy[prefix.size + i] = value & _M32
        value >>= _S32
    if child:
        entropy[entropy.size - 1] = _ZERO
    hi, lo, inc_hi, inc_lo = pcg64_seeded(seed_sequence_state(entropy))
    out[0], out[1], out[2], out[3] = hi, lo, inc_hi, inc_lo


# scipy.special.ndtri (Cephes ndtri.c): rational approximations on three ranges.
_S2PI = 2.50662827463100050242e0
_P0 = np.array([-5.99633501014107895267e1, 9.80010754185999661536e1, -5.66762857469070293439e1,
                1.39312609387279679503e1, -1.23916583867381258016e0])
_Q0 = np.array([1.95448858338141759834e0, 4.67627912898881538453e0, 8.63602421390890590575e1,
                -2.25462687854119370527e2, 2.00260212380060660359e2, -8.20372256168333339912e1,
                1.59056225126211695515e1, -1.18331621121330003142e0])
_P1 = np.array([4.05544892305962419923e0, 3.15251094599893866154e1, 5.71628192246421288162e1,
                4.40805073893200834700e1, 1.46849561928858024014e1, 2.18663306850790267539e0,
                -1.40256079171354495875e-1, -3.50424626827848203418e-2, -8.57456785154685413611e-4])
_Q1 = np.array([1.57799883256466749731e1, 4.53907635128879210584e1, 4.13172038254672030440e1,
                1.50425385692907503408e1, 2.50464946208309415979e0, -1.42182922854787788574e-1,
                -3.80806407691578277194e-2, -9.33259480895457427372e-4])
_P2 = np.array([3.23774891776946035970e0, 6.91522889068984211695e0, 3.93881025292474443415e0,
                1.33303460815807542389e0, 2.01485389549179081538e-1, 1.23716634817820021358e-2,
                3.01581553508235416007e-4, 2.65806974686737550832e-6, 6.23974539184983293730e-9])
_Q2 = np.array([6.02427039364742014255e0, 3.67983563856160859403e0, 1.37702099489081330271e0,
                2.16236993594496635890e-1, 1.34204006088543189037e-2, 3.28014464682127739104e-4,
                2.89247864745380683936e-6, 6.79019408009981274425e-9])
_EXP_MINUS_2 = 0.13533528323661269189


@njit(**_OPTS)
def _polevl(x, coef):
    result = coef[0]
    for i in range(1, coef.size):
        result = result * x + coef[i]
    return result


@njit(**_OPTS)
def _p1evl(x, coef):
    result = x + coef[0]
    for i in range(1, coef.size):
        result = result * x + coef[i]
    return result


@njit(**_OPTS)
def ndtri(y0):
    """The inverse of the standard normal CDF, Cephes' algorithm as in scipy.special.ndtri."""
    if y0 == 0.0:
        return -np.inf
    if y0 == 1.0:
        return np.inf
    if y0 < 0.0 or y0 > 1.0 or y0 != y0:
        return np.nan
    negate = True
    y = y0
    if y > 1.0 - _EXP_MINUS_2:
        y = 1.0 - y
        negate = False
    if y > _EXP_MINUS_2:
        y = y - 0.5
        y2 = y * y
        x = y + y * (y2 * _polevl(y2, _P0) / _p1evl(y2, _Q0))
        return x * _S2PI
    x = math.sqrt(-2.0 * math.log(y))
    x0 = x - math.log(x) / x
    z = 1.0 / x
    if x < 8.0:
        x1 = z * _polevl(z, _P1) / _p1evl(z, _Q1)
    else:
        x1 = z * _polevl(z, _P2) / _p1evl(z, _Q2)
    x = x0 - x1
    return -x if negate else x


@njit(inline="always", **_OPTS)
def _standard_normal_row(states, r):
    u = _next_double_row(states, r)
    return ndtri(u if u > 0.0 else 2.0**-54)


@njit(inline="always", **_OPTS)
def _sign(word, e):
    """Bit e % 64 of ``word`` as a sign, branch-free: bit 1 -> +1, 0 -> -1."""
    return float((word >> u64(e % 64)) & _ONE) * 2.0 - 1.0


@njit(**_OPTS)
def _draw_step_row(states, r, law, a, b, out, start, stride, m):
    """:func:`draw_step` from row r of ``states`` into ``out[start + e stride]``, e < m."""
    if law == BERNOULLI:
        word = _ZERO
        for e in range(m):
            if e % 64 == 0:
                word = _pcg64_next_row(states, r)
            out[_u(start + e * stride)] = _sign(word, e)
    elif law == SEGMENTED_UNIFORM:
        for e in range(m):
            sign = -1.0 if _next_double_row(states, r) < 0.5 else 1.0
            out[_u(start + e * stride)] = sign * (a + (b - a) * _next_double_row(states, r))
    elif law == UNIFORM:
        for e in range(m):
            out[_u(start + e * stride)] = (2.0 * _next_double_row(states, r) - 1.0) + 2.0**-53
    else:
        for e in range(m):
            out[_u(start + e * stride)] = _standard_normal_row(states, r)


@njit(**_OPTS)
def draw_step(state, law, a, b, out):
    """One step's block of a perturbation law into ``out`` (m,), robot-major (contract item 3)."""
    _draw_step_row(state.reshape((1, 4)), 0, law, a, b, out, 0, 1, out.size)

#: Elements per state array in one block of runs (bounds the state's memory).
STATE_ELEMENTS = 2**21
#: Steps per kernel call when a progress bar is drawn between calls.
PROGRESS_STEPS = 256
#: One kernel launch at a time: numba's default (workqueue) threading layer must not be
#: entered from two Python threads at once (e.g. a thread pool of simulations); each launch
#: already uses every core.
_LAUNCH = threading.Lock()


# ---------------------------------------------------------------- built-in costs


#: Elements numpy's einsum sums per inner-loop call (its iterator's buffer size).
EINSUM_BUFFER = 8192

# The built-in costs are written once, over lanes (the kernel's layout: element e of lane g at
# ``xs[e L + g]``, see :func:`advance`): ``_<name>_lanes(xs, L, targets, params, m, w0, w1, w2, w3, J)``
# sets J[g] for the L lanes, with w0..w3 scratch of L values.  Every lane gets the same operations
# in the same order as the one-run cost; the public ``<name>_cost(x, targets, params)`` is the
# lane code with one lane.


@njit(inline="always", **_OPTS)
def _einsum_square_sum(xs, L, p, start, stop, lane0, lane1, J):
    """J[g] += sum of (x_e - p_e)^2 over e in [start, stop), in the order of numpy's einsum inner
    loop on x86-64 (baseline SSE: two lanes, a 4x unrolled multiply-add, then the lanes added):
    per block of 8, lane0 = s_e + (s_e+2 + (s_e+4 + (s_e+6 + lane0))), lane1 the odd e."""
    for g in range(L):
        lane0[_u(g)] = 0.0
        lane1[_u(g)] = 0.0
    e = start
    while stop - e >= 8:
        p0, p1, p2, p3, p4, p5, p6, p7 = p[e], p[e + 1], p[e + 2], p[e + 3], p[e + 4], p[e + 5], p[e + 6], p[e + 7]
        for g in range(L):
            d0, d2 = xs[_u(e * L + g)] - p0, xs[_u((e + 2) * L + g)] - p2
            d4, d6 = xs[_u((e + 4) * L + g)] - p4, xs[_u((e + 6) * L + g)] - p6
            lane0[_u(g)] = d0 * d0 + (d2 * d2 + (d4 * d4 + (d6 * d6 + lane0[_u(g)])))
            d1, d3 = xs[_u((e + 1) * L + g)] - p1, xs[_u((e + 3) * L + g)] - p3
            d5, d7 = xs[_u((e + 5) * L + g)] - p5, xs[_u((e + 7) * L + g)] - p7
            lane1[_u(g)] = d1 * d1 + (d3 * d3 + (d5 * d5 + (d7 * d7 + lane1[_u(g)])))
        e += 8
    while e < stop:
        for g in range(L):
            d0 = xs[_u(e * L + g)] - p[e]
            lane0[_u(g)] = d0 * d0 + lane0[_u(g)]
        if e + 1 < stop:
            for g in range(L):
                d1 = xs[_u((e + 1) * L + g)] - p[e + 1]
                lane1[_u(g)] = d1 * d1 + lane1[_u(g)]
        e += 2
    for g in range(L):
        J[_u(g)] = J[_u(g)] + (lane0[_u(g)] + lane1[_u(g)])


@njit(inline="always", **_OPTS)
def _consensus_lanes(xs, L, targets, params, m, w0, w1, w2, w3, J):
    for g in range(L):
        J[_u(g)] = 0.0
    for start in range(0, m, EINSUM_BUFFER):
        _einsum_square_sum(xs, L, targets, start, min(m, start + EINSUM_BUFFER), w0, w1, J)


@njit(inline="always", **_OPTS)
def _one_lane():
    """Scratch and result arrays for a cost on one run (one lane)."""
    return np.empty(1), np.empty(1), np.empty(1), np.empty(1), np.empty(1)


@njit(**_OPTS)
def consensus_cost(x, targets, params):
    """Eq. (21) (reading): J = sum_i ||x_i - p_i||^2, summed as the numpy cost's einsum does
    (so the backends agree bit for bit where numpy's einsum is the x86-64 baseline loop)."""
    w0, w1, w2, w3, J = _one_lane()
    _consensus_lanes(x, 1, targets, params, x.size, w0, w1, w2, w3, J)
    return J[0]


@njit(inline="always", **_OPTS)
def _distances(xs, L, i, point, point_is_x, j, n, total, dist):
    """dist[g] = ||x_i - point_j|| of lane g (point: the lanes' x when ``point_is_x``, else the
    flat robot-major ``point``), the squares summed over the n coordinates in order."""
    for g in range(L):
        total[_u(g)] = 0.0
    for d in range(n):
        e = i * n + d
        f = j * n + d
        for g in range(L):
            other = xs[_u(f * L + g)] if point_is_x else point[_u(f)]
            diff = xs[_u(e * L + g)] - other
            total[_u(g)] += diff * diff
    for g in range(L):
        dist[_u(g)] = math.sqrt(total[_u(g)])


@njit(**_OPTS)
def _role_assignment_lanes(xs, L, targets, params, m, w0, w1, w2, w3, J, as_printed):
    """Eq. (6): sum_i prod_j ||x_i - p_j|| + lam / prod_{i<j} ||x_i - q_j||, q = x (the reading)
    or q = p (``as_printed``); params (n, lam).  w0: the overlap product, then the attraction's
    running sum; w1: one robot's product; w2, w3: a distance."""
    n = int(params[0])
    N = m // n
    for g in range(L):
        w0[_u(g)] = 1.0
    for i in range(N):
        for j in range(i + 1, N):
            _distances(xs, L, i, xs if not as_printed else targets, not as_printed, j, n, w2, w3)
            for g in range(L):
                w0[_u(g)] *= w3[_u(g)]
    for g in range(L):
        J[_u(g)] = params[1] / w0[_u(g)]  # the repulsion; the attraction is added to it below
        w0[_u(g)] = 0.0
    for i in range(N):
        for g in range(L):
            w1[_u(g)] = 1.0
        for j in range(N):
            _distances(xs, L, i, targets, False, j, n, w2, w3)
            for g in range(L):
                w1[_u(g)] *= w3[_u(g)]
        for g in range(L):
            w0[_u(g)] += w1[_u(g)]
    for g in range(L):
        J[_u(g)] = w0[_u(g)] + J[_u(g)]


@njit(**_OPTS)
def role_assignment_cost(x, targets, params):
    """Eq. (6) (reading): sum_i prod_j ||x_i - p_j|| + lam / prod_{i<j} ||x_i - x_j||; params (n, lam)."""
    w0, w1, w2, w3, J = _one_lane()
    _role_assignment_lanes(x, 1, targets, params, x.size, w0, w1, w2, w3, J, False)
    return J[0]


@njit(**_OPTS)
def role_assignment_as_printed_cost(x, targets, params):
    """Eq. (6) as printed: sum_i prod_j ||x_i - p_j|| + lam / prod_{i<j} ||x_i - p_j||; params (n, lam)."""
    w0, w1, w2, w3, J = _one_lane()
    _role_assignment_lanes(x, 1, targets, params, x.size, w0, w1, w2, w3, J, True)
    return J[0]


@njit(inline="always", **_OPTS)
def _offset_square(xs, L, g, p, e, n):
    """w_e^2 of formation's error vector w = (x_1 - p_1, (x_i - p_i) - (x_1 - p_1)), e in robot-major order."""
    diff = xs[_u(e * L + g)] - p[_u(e)]
    if e >= n:
        diff = diff - (xs[_u((e % n) * L + g)] - p[_u(e % n)])
    return diff * diff


@njit(**_OPTS)
def _formation_lanes(xs, L, targets, params, m, w0, w1, w2, w3, J):
    """Formation: ||x_1 - p_1||^2 + sum_{i>=2} ||x_i - x_1 - (p_i - p_1)||^2 (offsets from robot 1),
    summed as the numpy cost's einsum over w does (see :func:`_einsum_square_sum`); params (n,)."""
    n = int(params[0])
    for g in range(L):
        J[_u(g)] = 0.0
    for start in range(0, m, EINSUM_BUFFER):
        stop = min(m, start + EINSUM_BUFFER)
        for g in range(L):
            w0[_u(g)] = 0.0
            w1[_u(g)] = 0.0
        e = start
        while e < stop:
            # a block of 8: w0 = s_e + (s_e+2 + (s_e+4 + (s_e+6 + w0))), i.e. the pairs last to first;
            # the tail: pair by pair, first to last (w1 only where e + 1 < stop)
            pairs = 4 if stop - e >= 8 else 1
            for pair in range(pairs - 1, -1, -1):
                f = e + 2 * pair
                for g in range(L):
                    w0[_u(g)] = _offset_square(xs, L, g, targets, f, n) + w0[_u(g)]
                if f + 1 < stop:
                    for g in range(L):
                        w1[_u(g)] = _offset_square(xs, L, g, targets, f + 1, n) + w1[_u(g)]
            e += 2 * pairs
        for g in range(L):
            J[_u(g)] = J[_u(g)] + (w0[_u(g)] + w1[_u(g)])


@njit(**_OPTS)
def formation_cost(x, targets, params):
    """Formation: ||x_1 - p_1||^2 + sum_{i>=2} ||x_i - x_1 - (p_i - p_1)||^2 (offsets from robot 1); params (n,)."""
    w0, w1, w2, w3, J = _one_lane()
    _formation_lanes(x, 1, targets, params, x.size, w0, w1, w2, w3, J)
    return J[0]


class KernelCost(NamedTuple):
    """A built-in family's cost in the kernel: its ``code`` (the kernel calls that cost inlined,
    over its lanes: a pointer call costs about a fifth of a consensus step), the one-run njit
    ``cost`` (signature :data:`COST_SIGNATURE`; the kernel's function-pointer argument, unused
    for these), and ``params(task)``, the numbers it reads."""

    code: int
    cost: Any
    params: Callable


CONSENSUS_CODE, ROLE_ASSIGNMENT_CODE, ROLE_ASSIGNMENT_AS_PRINTED_CODE, FORMATION_CODE = 1, 2, 3, 4
#: Task family name -> its :class:`KernelCost`; an expression task's cost (code 0) goes through the pointer.
KERNEL_COSTS = {
    "consensus": KernelCost(CONSENSUS_CODE, consensus_cost, lambda task: np.zeros(0)),
    "role-assignment": KernelCost(ROLE_ASSIGNMENT_CODE, role_assignment_cost,
                                  lambda task: np.array([float(task.n), float(task.params["lam"])])),
    "role-assignment-as-printed": KernelCost(ROLE_ASSIGNMENT_AS_PRINTED_CODE, role_assignment_as_printed_cost,
                                             lambda task: np.array([float(task.n), float(task.params["lam"])])),
    "formation": KernelCost(FORMATION_CODE, formation_cost, lambda task: np.array([float(task.n)])),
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
 I_RECORD_POSITIONS, I_USE_C_BAR, I_NEEDS_NOISE, I_COST_CODE, I_LANES) = range(15)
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
        entry = KERNEL_COSTS[family]
        entry.cost.compile(COST_SIGNATURE)  # on first use only (loads from the cache): start-up pays for one cost
        return entry.cost, targets, entry.params(task)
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


#: Runs one thread advances side by side, step by step ("lanes").  One run is a serial chain
#: (cost, y, Delta J / c, d, gamma, x, cost, ...) of a few operations per coordinate, so a core
#: running it alone waits on latencies; lanes hold the same coordinate of L runs next to each
#: other and every operation is a loop over the lanes, which LLVM turns into vector instructions.
#: Each lane's operations are the run's own, in the run's order: no result depends on L.
LANES = 64
#: At most this many state values (m L) per lane group and array: the group's state stays in
#: the cache, and a big swarm runs with few lanes (memory: 3 arrays of this size per thread).
LANE_ELEMENTS = 2**14
#: Largest finite double: |x| <= it is |x| < inf, the bound check when the bound is inf.
_MAX_DOUBLE = np.finfo(np.float64).max

_KERNEL_SIGNATURE = types.void(
    _COST_TYPE, types.float64[::1], types.float64[::1], types.float64[::1],  # cost, targets, params, x0
    types.int64[::1], types.float64[::1], types.float64[::1], types.float64[::1],  # ints, floats, a, c
    types.uint64[::1], types.uint64[::1],  # entropy prefix, run keys
    types.float64[:, ::1], types.float64[:, ::1], types.float64[:, ::1], types.float64[::1],  # x, xi1, xi2, xi3
    types.uint64[:, ::1], types.uint64[:, ::1], types.int64[:, ::1], types.float64[::1],  # streams, status, J
    types.float64[:, ::1], types.float64[:, ::1], types.int64[::1], types.float64[:, :, ::1],  # records
)


@njit(inline="always", **_OPTS)
def _gamma(d, e):
    """Eq. (7)'s elementwise gamma: d clipped to [-e, e] (NaN stays NaN)."""
    clipped = e if d > e else d
    return -e if d < -e else clipped


@njit(inline="always", **_OPTS)
def _move(xs, inside, j, g, u, lim):
    """x(k+1) = x(k) + u at element j (eq. (1)); lane g stays inside while |x_j| <= lim."""
    xn = xs[j] + u
    xs[j] = xn
    inside[g] &= np.int64(abs(xn) <= lim)


@njit(inline="always", **_OPTS)
def _lane_costs(code, cost, xs, L, targets, params, m, w0, w1, w2, w3, J, column, live):
    """J[g] = J(x) of each lane: the built-in costs over the lanes, any other through the
    function pointer, one live lane at a time (its coordinates gathered into ``column``)."""
    if code == CONSENSUS_CODE:
        _consensus_lanes(xs, L, targets, params, m, w0, w1, w2, w3, J)
    elif code == ROLE_ASSIGNMENT_CODE:
        _role_assignment_lanes(xs, L, targets, params, m, w0, w1, w2, w3, J, False)
    elif code == ROLE_ASSIGNMENT_AS_PRINTED_CODE:
        _role_assignment_lanes(xs, L, targets, params, m, w0, w1, w2, w3, J, True)
    elif code == FORMATION_CODE:
        _formation_lanes(xs, L, targets, params, m, w0, w1, w2, w3, J)
    else:
        for g in range(L):
            if live[g]:
                for i in range(m):
                    column[i] = xs[_u(i * L + g)]
                J[g] = cost(column, targets, params)


@njit(**_OPTS)
def _store_lane(g, r, L, m, xs, b1, b2, y3, conv, nsat, nodd, x, xi1, xi2, xi3, status,
                bernoulli, streams, beta_state):
    """Lane g's state and counters (and Bernoulli: its beta stream) back into run r's rows."""
    if bernoulli:
        for s in range(4):
            beta_state[r, s] = streams[s * L + g]
    for i in range(m):
        x[r, i] = xs[_u(i * L + g)]
        xi1[r, i] = b1[_u(i * L + g)]
        xi2[r, i] = b2[_u(i * L + g)]
    xi3[r] = y3[g]
    status[r, S_CONVERGED_AT] = conv[g]
    status[r, S_SATURATED] = nsat[g]
    status[r, S_ODD] = nodd[g]


@njit(**_OPTS)
def _advance_lanes(r0, L, cost, targets, params, x0, ints, floats, a_table, c_table, prefix, run_keys,
                   x, xi1, xi2, xi3, beta_state, noise_state, status, last_J,
                   cost_out, ahat_out, position_index, positions_out):
    """:func:`advance` for runs r0 .. r0 + L - 1 as L lanes: the runs' start at step 0, and the
    lanes' arrays for :func:`_run_lanes` (its own function: the parallel loop stays small, and
    numba compiles it in seconds)."""
    m, needs_noise = x.shape[1], ints[I_NEEDS_NOISE]
    if ints[I_K0] == 0:
        for r in range(r0, r0 + L):
            x[r, :] = x0
            xi1[r, :] = 1.0
            xi2[r, :] = 0.0
            xi3[r] = 0.0
            stream_state(prefix, run_keys[r], False, beta_state[r])
            if needs_noise:
                stream_state(prefix, run_keys[r], True, noise_state[r])
            status[r, S_ALIVE] = 1
            status[r, S_DIVERGED_AT] = -1
            status[r, S_CONVERGED_AT] = -1
            status[r, S_SATURATED] = 0
            status[r, S_ODD] = 0
    _run_lanes(r0, L, cost, targets, params, ints, floats, a_table, c_table, x, xi1, xi2, xi3, beta_state,
               noise_state, status, last_J, cost_out, ahat_out, position_index, positions_out,
               np.empty(3 * m * L + 9 * L), np.empty(6 * L, np.int64), np.zeros(5 * L, np.uint64), np.empty(m))


@njit(**_OPTS)
def _run_lanes(r0, L, cost, targets, params, ints, floats, a_table, c_table, x, xi1, xi2, xi3, beta_state,
               noise_state, status, last_J, cost_out, ahat_out, position_index, positions_out,
               work, counts, words, column):
    """The steps of :func:`_advance_lanes` (which owns the lanes' arrays ``work``, ``counts``,
    ``words`` and ``column``), on borrowed arrays."""
    targets, params, ints, floats = _borrowed(targets), _borrowed(params), _borrowed(ints), _borrowed(floats)
    a_table, c_table, x, xi1, xi2 = _borrowed(a_table), _borrowed(c_table), _borrowed(x), _borrowed(xi1), _borrowed(xi2)
    xi3, beta_state, noise_state, status = _borrowed(xi3), _borrowed(beta_state), _borrowed(noise_state), _borrowed(status)
    last_J, cost_out, ahat_out = _borrowed(last_J), _borrowed(cost_out), _borrowed(ahat_out)
    position_index, positions_out = _borrowed(position_index), _borrowed(positions_out)
    work, counts, words, column = _borrowed(work), _borrowed(counts), _borrowed(words), _borrowed(column)
    limit, feedback, law = ints[I_LIMIT], ints[I_FEEDBACK], ints[I_LAW]
    has_threshold, K, k0, k1, n = ints[I_HAS_THRESHOLD], ints[I_ITERS], ints[I_K0], ints[I_K1], ints[I_DIMS]
    record_cost, record_ahat, record_positions = ints[I_RECORD_COST], ints[I_RECORD_AHAT], ints[I_RECORD_POSITIONS]
    use_c_bar, needs_noise, cost_code = ints[I_USE_C_BAR], ints[I_NEEDS_NOISE], ints[I_COST_CODE]
    e, c_bar, q, sigma = floats[F_E], floats[F_C_BAR], floats[F_Q], floats[F_SIGMA]
    bound, threshold, law_a, law_b = floats[F_BOUND], floats[F_THRESHOLD], floats[F_LAW_A], floats[F_LAW_B]
    m = x.shape[1]
    lim = _MAX_DOUBLE if bound == math.inf else bound  # |x| <= lim: |x| <= bound and |x| < inf (NaN fails)
    ml = m * L
    xs, b1, b2 = work[:ml], work[ml:2 * ml], work[2 * ml:3 * ml]  # x, xi1, xi2 of the lanes
    lane = work[3 * ml:]  # one value per lane from here on, slot s at s L .. s L + L - 1
    y3, J, y, t, dJ = lane[:L], lane[L:2 * L], lane[2 * L:3 * L], lane[3 * L:4 * L], lane[4 * L:5 * L]
    w0, w1, w2, w3 = lane[5 * L:6 * L], lane[6 * L:7 * L], lane[7 * L:8 * L], lane[8 * L:9 * L]  # costs' scratch
    inside, live, sat = counts[:L], counts[L:2 * L], counts[2 * L:3 * L]
    conv, nsat, nodd = counts[3 * L:4 * L], counts[4 * L:5 * L], counts[5 * L:6 * L]
    streams = words[L:]  # Bernoulli: the lanes' beta streams, 4 rows of L (:func:`_pcg64_next_lanes`)
    words = words[:L]
    bernoulli = law == BERNOULLI
    for g in range(L):
        r = r0 + g
        y3[g] = xi3[r]
        live[g] = status[r, S_ALIVE]
        conv[g] = status[r, S_CONVERGED_AT]
        nsat[g] = status[r, S_SATURATED]
        nodd[g] = status[r, S_ODD]
        inside[g] = 1
        for i in range(m):
            xs[_u(i * L + g)] = x[r, i]
            b1[_u(i * L + g)] = xi1[r, i]
            b2[_u(i * L + g)] = xi2[r, i]
            inside[g] &= np.int64(abs(x[r, i]) <= lim)
        if bernoulli:
            for s in range(4):
                streams[_u(s * L + g)] = beta_state[r, s]
    n_live = 0
    for g in range(L):
        n_live += live[g]
    for k in range(k0, k1):
        if n_live == 0:
            break
        _lane_costs(cost_code, cost, xs, L, targets, params, m, w0, w1, w2, w3, J, column, live)
        # inside[g] from here: lane g has not diverged at k (x and J finite, max |x_ij| <= bound)
        diverging = 0  # live lanes that have
        for g in range(L):
            inside[_u(g)] &= np.int64(abs(J[_u(g)]) < math.inf)
            diverging |= live[_u(g)] & (inside[_u(g)] ^ 1)
        if has_threshold:
            for g in range(L):
                hit = (live[_u(g)] & inside[_u(g)]) != 0 and conv[_u(g)] < 0 and J[_u(g)] <= threshold
                conv[_u(g)] = k if hit else conv[_u(g)]
        if record_cost:
            for g in range(L):
                if live[g]:
                    cost_out[r0 + g, k] = J[g]
        if record_positions and position_index[k] >= 0:
            for g in range(L):
                if live[g]:
                    for i in range(m):
                        positions_out[r0 + g, position_index[k], i] = xs[_u(i * L + g)]
        if diverging or k == K:
            for g in range(L):
                bad = inside[g] == 0
                if live[g] and (bad or k == K):
                    r = r0 + g
                    last_J[r] = J[g]
                    status[r, S_ALIVE] = 0
                    if bad:
                        status[r, S_DIVERGED_AT] = k
                        if record_cost:
                            cost_out[r, k + 1:] = math.nan
                        if record_ahat:
                            ahat_out[r, k // 2:] = math.nan
                    _store_lane(g, r, L, m, xs, b1, b2, y3, conv, nsat, nodd, x, xi1, xi2, xi3, status,
                                bernoulli, streams, beta_state)
                    live[g] = 0
                    n_live -= 1
            if n_live == 0:
                break
        if needs_noise:  # y = f(J), eq. (5)
            for g in range(L):
                z = _standard_normal_row(noise_state, r0 + g) if live[g] else 0.0
                y[g] = _feedback(feedback, J[g], z, q, sigma)
        elif feedback == FEEDBACK_IDENTITY:
            for g in range(L):
                y[_u(g)] = J[_u(g)]
        else:
            for g in range(L):
                y[_u(g)] = _feedback(feedback, J[_u(g)], 0.0, q, sigma)
        c = c_bar if use_c_bar else c_table[k]
        for g in range(L):
            inside[_u(g)] = 1
        if k % 2 == 0:  # eq. (4)/(7), even k: random movement; memory (beta, c beta, y), eq. (3)
            if bernoulli:  # the signs straight from the words (contract item 4), 64 per word
                for i64 in range(0, m, 64):
                    _pcg64_next_lanes(streams, L, words)
                    for i in range(i64, min(m, i64 + 64)):
                        for g in range(L):
                            j = _u(i * L + g)
                            beta = _sign(words[_u(g)], i)
                            b1[j] = beta
                            u = c * beta
                            b2[j] = u
                            _move(xs, inside, j, _u(g), u, lim)
            else:
                for g in range(L):
                    if live[g]:
                        _draw_step_row(beta_state, r0 + g, law, law_a, law_b, b1, g, L, m)
                for i in range(m):
                    for g in range(L):
                        j = _u(i * L + g)
                        u = c * b1[j]
                        b2[j] = u
                        _move(xs, inside, j, _u(g), u, lim)
            for g in range(L):
                y3[_u(g)] = y[_u(g)]
            continue
        a = a_table[k]  # odd k: u = -xi2 - gamma(d), d = a (Delta J / c) xi1^-1, eq. (8)
        for g in range(L):
            dJ[_u(g)] = y[_u(g)] - y3[_u(g)]
            t[_u(g)] = dJ[_u(g)] / c
            sat[_u(g)] = 0
        if limit == LIMIT_EUCLIDEAN:
            for i0 in range(0, m, n):
                for g in range(L):
                    w0[_u(g)] = 0.0
                for i in range(i0, i0 + n):
                    for g in range(L):
                        d = (1.0 / b1[_u(i * L + g)]) * t[_u(g)] * a
                        w0[_u(g)] += d * d
                for g in range(L):
                    norm = math.sqrt(w0[_u(g)])
                    over = norm > e
                    sat[_u(g)] |= np.int64(over)
                    w1[_u(g)] = e / norm if over else 1.0
                for i in range(i0, i0 + n):
                    for g in range(L):
                        j = _u(i * L + g)
                        d = (1.0 / b1[j]) * t[_u(g)] * a
                        _move(xs, inside, j, _u(g), -b2[j] - d * w1[_u(g)], lim)
        elif bernoulli:
            # beta = +-1: (1/beta) s a = ((+-1) s) a = +-(s a) exactly, one product per element
            for g in range(L):
                w1[_u(g)] = t[_u(g)] * a
            for i in range(m):
                for g in range(L):
                    j = _u(i * L + g)
                    d = b1[j] * w1[_u(g)]
                    if limit == LIMIT_ELEMENTWISE:
                        sat[_u(g)] |= np.int64(abs(d) > e)
                        d = _gamma(d, e)
                    _move(xs, inside, j, _u(g), -b2[j] - d, lim)
        else:
            for i in range(m):
                for g in range(L):
                    j = _u(i * L + g)
                    d = (1.0 / b1[j]) * t[_u(g)] * a
                    if limit == LIMIT_ELEMENTWISE:
                        sat[_u(g)] |= np.int64(abs(d) > e)
                        d = _gamma(d, e)
                    _move(xs, inside, j, _u(g), -b2[j] - d, lim)
        for g in range(L):
            nodd[_u(g)] += 1
            nsat[_u(g)] += sat[_u(g)]
        if record_ahat:  # eq. (13)
            for g in range(L):
                if live[g]:
                    if limit == LIMIT_NONE:
                        ahat_out[r0 + g, k // 2] = a
                    else:
                        size = abs(dJ[g])
                        ahat_out[r0 + g, k // 2] = e * c / size if size > c * e / a else a
    for g in range(L):
        if live[g]:
            _store_lane(g, r0 + g, L, m, xs, b1, b2, y3, conv, nsat, nodd, x, xi1, xi2, xi3, status,
                        bernoulli, streams, beta_state)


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

    ``prange`` runs over groups of ``ints[I_LANES]`` runs (:data:`LANES`), each group
    advanced step by step as lanes: element i of lane g (run r0 + g) at ``i L + g`` of
    the group's arrays, loaded from the run rows at the start and stored back when a
    run stops and at the end.  A stopped lane goes on computing, unread.
    """
    lanes, B = ints[I_LANES], x.shape[0]
    for group in prange((B + lanes - 1) // lanes):
        r0 = group * lanes
        _advance_lanes(r0, min(lanes, B - r0), cost, targets, params, x0, ints, floats, a_table, c_table,
                       prefix, run_keys, x, xi1, xi2, xi3, beta_state, noise_state, status, last_J,
                       cost_out, ahat_out, position_index, positions_out)


# ---------------------------------------------------------------- driver


def _options(cfg):
    limit, e, c_bar = KERNEL_CONTROLLERS[cfg.controller](cfg.options)
    fb = cfg.feedback
    law = cfg.perturbation
    ints = np.zeros(15, dtype=np.int64)
    built_in = KERNEL_COSTS.get(task_family(cfg.task))
    ints[I_COST_CODE] = 0 if built_in is None else built_in.code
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
    ints[I_LANES] = max(1, min(LANES, LANE_ELEMENTS // max(1, cfg.task.N * cfg.task.n)))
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
    prefix = entropy_prefix(cfg.seed, cfg.stream_key)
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
            with _LAUNCH:
                advance(cost, targets, params, x0, ints, floats, cfg.a_table, cfg.c_table, prefix, run_keys,
                        x, xi1, xi2, xi3, beta_state, noise_state, status, last_J,
                        cost_out, ahat_out, position_index, positions_out)
            if bar is not None:
                bar.update(r0 * (K + 1) + ints[I_K1] * B)
        final_x[rows] = x
    odd = status_all[:, S_ODD]
    with np.errstate(all="ignore"):
        saturation = np.where(odd > 0, status_all[:, S_SATURATED] / np.maximum(odd, 1), np.nan)
    return SimulationResult.from_runs(
        cfg, cfg.to_dict("batched", backend="numba"),
        cost=cost_all, positions=None if positions is None else positions.reshape(R, steps.size, N, n),
        position_steps=steps, final_positions=final_x.reshape(R, N, n), final_cost=final_J,
        convergence_time=status_all[:, S_CONVERGED_AT].copy(), divergence_step=status_all[:, S_DIVERGED_AT].copy(),
        saturation_fraction=saturation, ahat=ahat_all,
    )
