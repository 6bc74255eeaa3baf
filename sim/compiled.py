"""The compiled backend of :mod:`bcast.sim.engine`: numba kernels, one per specialisation.

Same system, same records, same streams as the numpy backend (eqs. (1)-(5),
(7)-(8); the module docstring of :mod:`bcast.sim.engine` gives the step order
and the divergence rule).  A kernel moves a range of lane groups of a block of
runs through a range of steps; :func:`run_config` spreads the groups over the
cores on Python threads (the kernels release the GIL), and each run rebuilds its
own PCG64 streams inside the kernel (the stream contract in kernels, below), so
there is no per-run Python work and no pre-drawn randomness: memory is the state
(runs x N n, three arrays) and the records asked for.

Compile only what a request uses.  The kernel is specialised by
:class:`bcast.sim.kernels.KernelSpec` (the task's kernel cost, the law kind and the
feedback kind): :func:`kernel` builds the kernel of a spec from one template,
:func:`_advance`, whose pieces (``LANE_COST``, ``SIGNS``, ``FEEDBACK``, ``NOISE``)
are module globals of the spec's own copy, picked from the lowering tables below,
so numba prunes every branch the spec does not take before typing (a default
consensus kernel never types role assignment's cost, another law's draws or the
quantised feedback).  Each specialisation has its own name, hence its own numba
cache files (``cache=True``); what is cheap to keep (the controllers' limits,
c_bar, thresholds, records) stays a run-time switch.  Kernels compile on first
use, not at import.

The lowering tables, keyed by the registered names (a test requires them to cover
every registry and to match :mod:`bcast.sim.kernels`' names, which need no numba):

- :data:`KERNEL_COSTS`: family name -> :class:`KernelCost` (the one-run cost and
  ``params``) and :data:`LANE_COSTS`: kernel cost -> the piece over the lanes.  A
  user expression task's cost is codegen's numba backend
  (:func:`bcast.theory.codegen.compile_expression`) behind the kernel's
  function-pointer argument (signature :data:`COST_SIGNATURE`);
- :data:`KERNEL_PERTURBATIONS`: law name -> :class:`KernelLaw`;
- :data:`KERNEL_FEEDBACKS`: feedback name -> :class:`KernelFeedback`;
- :data:`KERNEL_LIMITS` (the modified controller's limits), :data:`KERNEL_STEP_LIMITS`
  and :data:`KERNEL_CONTROLLERS` (controller -> its step's limit, e and c_bar).

Arithmetic follows the numpy backend operation for operation (d = ((1/xi1)
(Delta J / c)) a, gamma = clip, the same eq. (13); the consensus cost sums in the
order of numpy's einsum), so the two backends agree to the last bit (with the log
feedback to 1e-12: numpy's vectorised log and libm's differ by an ulp at times);
the tests require that, and the reference's ``ENGINE_VS_REFERENCE_RTOL`` where
numpy's einsum sums in another order (another numpy build or CPU).

numba's cache is keyed by the file that defines a kernel, so everything the kernel
inlines lives in this one module (a change elsewhere would leave a stale kernel).
"""
from __future__ import annotations

import contextlib
import math
import sys
import threading
import time
from types import FunctionType
from typing import Any, Callable, NamedTuple

#: numba probes for BLAS by importing scipy.linalg.cython_blas when it first loads its
#: lowering registries (about 0.25 s of start-up, on the first kernel loaded); the kernels use
#: no BLAS, so that probe is skipped while numba imports and loads them
#: (:func:`_without_blas_probe`; numba checks again, and finds BLAS, wherever np.dot is compiled).
_BLAS_PROBE = "scipy.linalg.cython_blas"


@contextlib.contextmanager
def _without_blas_probe():
    skip = _BLAS_PROBE not in sys.modules
    if skip:
        sys.modules[_BLAS_PROBE] = None  # "import scipy.linalg.cython_blas" fails fast
    try:
        yield
    finally:
        if skip and sys.modules.get(_BLAS_PROBE, 0) is None:
            del sys.modules[_BLAS_PROBE]


with _without_blas_probe():
    import numpy as np
    from llvmlite import ir
    from numba import njit, types
    from numba.extending import intrinsic

from bcast.sim import kernels
from bcast.sim.kernels import KernelSpec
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

# Codes of the perturbation laws in kernels (:data:`KERNEL_PERTURBATIONS`).
BERNOULLI, SEGMENTED_UNIFORM, UNIFORM, NORMAL = 0, 1, 2, 3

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
def stream_state(prefix, run_key, child, out, entropy):
    """Fill ``out`` (4 uint64) with the PCG64 state of ``SeedSequence(seed, spawn_key=(*key, run_key[, 0]))``.

    ``prefix`` holds :func:`entropy_prefix`'s words; ``child`` adds the noise
    stream's trailing spawn-key entry 0; ``entropy`` is scratch of at least
    ``prefix.size + 3`` words (no allocation in a kernel: numba's checks of an
    allocation's size cost seconds of compiling).
    """
    extra = 1
    value = run_key
    while value >= u64(1) << _S32:
        extra += 1
        value >>= _S32
    size = prefix.size + extra + (1 if child else 0)
    for i in range(prefix.size):
        entropy[i] = prefix[i]
    value = run_key
    for i in range(extra):
        entropy[prefix.size + i] = value & _M32
        value >>= _S32
    if child:
        entropy[size - 1] = _ZERO
    hi, lo, inc_hi, inc_lo = pcg64_seeded(seed_sequence_state(entropy[:size]))
    out[0], out[1], out[2], out[3] = hi, lo, inc_hi, inc_lo


def entropy_scratch(prefix: np.ndarray) -> np.ndarray:
    """Scratch words for :func:`stream_state` with this ``prefix`` (a run key takes at most 2 words)."""
    return np.empty(prefix.size + 3, dtype=np.uint64)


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


# The laws' draws of one step's block (N n values) from row r of ``states`` into
# ``out[start + e stride]``, e < m (contract item 3); :data:`KERNEL_PERTURBATIONS`.  In a
# kernel, Bernoulli signs come 64 per word straight from the lanes' streams instead.


@njit(**_OPTS)
def _draw_bernoulli(states, r, a, b, out, start, stride, m):
    word = _ZERO
    for e in range(m):
        if e % 64 == 0:
            word = _pcg64_next_row(states, r)
        out[_u(start + e * stride)] = _sign(word, e)


@njit(**_OPTS)
def _draw_segmented_uniform(states, r, a, b, out, start, stride, m):
    for e in range(m):
        sign = -1.0 if _next_double_row(states, r) < 0.5 else 1.0
        out[_u(start + e * stride)] = sign * (a + (b - a) * _next_double_row(states, r))


@njit(**_OPTS)
def _draw_uniform(states, r, a, b, out, start, stride, m):
    for e in range(m):
        out[_u(start + e * stride)] = (2.0 * _next_double_row(states, r) - 1.0) + 2.0**-53


@njit(**_OPTS)
def _draw_normal(states, r, a, b, out, start, stride, m):
    for e in range(m):
        out[_u(start + e * stride)] = _standard_normal_row(states, r)


class KernelLaw(NamedTuple):
    """A perturbation law in the kernel: its ``code`` (what an any-law kernel switches on) and its
    ``draw`` (one step's block from one run's stream).  A Bernoulli kernel draws the signs straight
    from the lanes' words instead (eq. (9), contract item 4)."""

    code: int
    draw: Any


#: Law name -> :class:`KernelLaw`; a law without an entry has no compiled kernel.
KERNEL_PERTURBATIONS = {
    "bernoulli": KernelLaw(BERNOULLI, _draw_bernoulli),
    "segmented-uniform": KernelLaw(SEGMENTED_UNIFORM, _draw_segmented_uniform),
    "uniform": KernelLaw(UNIFORM, _draw_uniform),
    "normal": KernelLaw(NORMAL, _draw_normal),
}


@njit(**_OPTS)
def _draw_row(law, states, r, a, b, out, start, stride, m):
    """The draw of the law with code ``law`` (an any-law kernel's)."""
    if law == SEGMENTED_UNIFORM:
        _draw_segmented_uniform(states, r, a, b, out, start, stride, m)
    elif law == UNIFORM:
        _draw_uniform(states, r, a, b, out, start, stride, m)
    elif law == NORMAL:
        _draw_normal(states, r, a, b, out, start, stride, m)
    else:
        _draw_bernoulli(states, r, a, b, out, start, stride, m)


def draw_step(state, name, a, b, out):
    """One step's block of the law ``name`` into ``out`` (m,), robot-major (contract item 3),
    advancing ``state`` (uint64 [hi, lo, inc_hi, inc_lo]) in place."""
    KERNEL_PERTURBATIONS[name].draw(state.reshape((1, 4)), 0, float(a), float(b), out, 0, 1, out.size)


#: Elements per state array in one block of runs (bounds the state's memory).
STATE_ELEMENTS = 2**21
#: Steps per kernel call when a progress bar is drawn between calls.
PROGRESS_STEPS = 256
#: One simulation's kernels at a time (e.g. a thread pool of simulations): each launch already
#: uses every core (:func:`kernel_threads`).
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
def _role_assignment_lanes(xs, L, targets, params, m, w0, w1, w2, w3, J):
    """Eq. (6): sum_i prod_j ||x_i - p_j|| + lam / prod_{i<j} ||x_i - q_j||, q = x (the reading)
    or q = p (as printed); params (n, lam, 1 if as printed else 0), so that both readings run on
    one kernel.  w0: the overlap product, then the attraction's running sum; w1: one robot's
    product; w2, w3: a distance."""
    n = int(params[0])
    as_printed = params[2] != 0.0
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
    """Eq. (6) (reading): sum_i prod_j ||x_i - p_j|| + lam / prod_{i<j} ||x_i - x_j||; params (n, lam, 0)."""
    w0, w1, w2, w3, J = _one_lane()
    _role_assignment_lanes(x, 1, targets, params, x.size, w0, w1, w2, w3, J)
    return J[0]


@njit(**_OPTS)
def role_assignment_as_printed_cost(x, targets, params):
    """Eq. (6) as printed: sum_i prod_j ||x_i - p_j|| + lam / prod_{i<j} ||x_i - p_j||; params (n, lam, 1)."""
    w0, w1, w2, w3, J = _one_lane()
    _role_assignment_lanes(x, 1, targets, params, x.size, w0, w1, w2, w3, J)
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


# The kernel's view of a cost: ``piece(cost, xs, L, targets, params, m, w0, w1, w2, w3, J, column, live)``
# sets J[g] for the L lanes (``cost`` is the kernel's function pointer, ``column`` scratch of m
# values, ``live`` the lanes still running).


@njit(inline="always", **_OPTS)
def _consensus_piece(cost, xs, L, targets, params, m, w0, w1, w2, w3, J, column, live):
    _consensus_lanes(xs, L, targets, params, m, w0, w1, w2, w3, J)


@njit(inline="always", **_OPTS)
def _role_assignment_piece(cost, xs, L, targets, params, m, w0, w1, w2, w3, J, column, live):
    _role_assignment_lanes(xs, L, targets, params, m, w0, w1, w2, w3, J)


@njit(inline="always", **_OPTS)
def _formation_piece(cost, xs, L, targets, params, m, w0, w1, w2, w3, J, column, live):
    _formation_lanes(xs, L, targets, params, m, w0, w1, w2, w3, J)


@njit(inline="always", **_OPTS)
def _pointer_piece(cost, xs, L, targets, params, m, w0, w1, w2, w3, J, column, live):
    """Any other cost, through the function pointer: one live lane at a time, its coordinates
    gathered into ``column``."""
    for g in range(L):
        if live[g]:
            for i in range(m):
                column[i] = xs[_u(i * L + g)]
            J[g] = cost(column, targets, params)


#: Kernel cost name (:data:`bcast.sim.kernels.COSTS`' values) -> the piece the kernel inlines (a
#: pointer call costs about a fifth of a consensus step, so the built-ins are called directly).
LANE_COSTS = {
    "consensus": _consensus_piece,
    "role-assignment": _role_assignment_piece,
    "formation": _formation_piece,
    kernels.POINTER: _pointer_piece,
}


class KernelCost(NamedTuple):
    """A built-in family's cost in the kernel: the one-run njit ``cost`` (signature
    :data:`COST_SIGNATURE`; the reference the tests hold the lanes to) and ``params(task)``, the
    numbers the kernel's cost reads; which piece runs it is :data:`bcast.sim.kernels.COSTS`'."""

    cost: Any
    params: Callable


def _no_params(task):
    return np.zeros(0)


def _role_params(as_printed):
    return lambda task: np.array([float(task.n), float(task.params["lam"]), float(as_printed)])


#: Built-in task family -> its :class:`KernelCost`; any other family's cost (an expression) comes
#: from codegen (:func:`kernel_cost`) through the pointer.
KERNEL_COSTS = {
    "consensus": KernelCost(consensus_cost, _no_params),
    "role-assignment": KernelCost(role_assignment_cost, _role_params(False)),
    "role-assignment-as-printed": KernelCost(role_assignment_as_printed_cost, _role_params(True)),
    "formation": KernelCost(formation_cost, lambda task: np.array([float(task.n)])),
}

# ---------------------------------------------------------------- components

LIMIT_NONE, LIMIT_ELEMENTWISE, LIMIT_EUCLIDEAN = 0, 1, 2
#: The deterministic step's limit (:data:`bcast.sim.kernels.STEP_LIMITS`) -> its code in the kernel
#: (a run-time switch: a few lines of the odd step, not worth a kernel each).
KERNEL_STEP_LIMITS = {"none": LIMIT_NONE, "elementwise": LIMIT_ELEMENTWISE, "euclidean": LIMIT_EUCLIDEAN}
#: Modified controller's limit name -> kernel code.
KERNEL_LIMITS = {"elementwise": LIMIT_ELEMENTWISE, "euclidean": LIMIT_EUCLIDEAN}


@njit(inline="always", **_OPTS)
def _identity_feedback(J, z, q, sigma):
    return J


@njit(inline="always", **_OPTS)
def _log_feedback(J, z, q, sigma):
    return math.log(J) if J > 0.0 else (-math.inf if J == 0.0 else math.nan)


@njit(inline="always", **_OPTS)
def _quantize_feedback(J, z, q, sigma):
    return q * np.rint(J / q)


@njit(inline="always", **_OPTS)
def _noise_feedback(J, z, q, sigma):
    return J + sigma * z


class KernelFeedback(NamedTuple):
    """A global controller's f (eq. (5)) in the kernel: its ``code`` (what an any-feedback kernel
    switches on) and ``apply(J, z, q, sigma) -> y``, z the run's measurement noise (a standard
    normal draw per step) when its spec ``needs_noise``."""

    code: int
    apply: Any


FEEDBACK_IDENTITY, FEEDBACK_LOG, FEEDBACK_QUANTIZE, FEEDBACK_NOISE = 0, 1, 2, 3
#: Feedback name (eq. (5)) -> :class:`KernelFeedback`.
KERNEL_FEEDBACKS = {
    "identity": KernelFeedback(FEEDBACK_IDENTITY, _identity_feedback),
    "log": KernelFeedback(FEEDBACK_LOG, _log_feedback),
    "quantize": KernelFeedback(FEEDBACK_QUANTIZE, _quantize_feedback),
    "noise": KernelFeedback(FEEDBACK_NOISE, _noise_feedback),
}


@njit(inline="always", **_OPTS)
def _identity_piece(code, J, z, q, sigma):
    """An identity kernel's f: y = J."""
    return J


@njit(inline="always", **_OPTS)
def _any_feedback_piece(code, J, z, q, sigma):
    """An any-feedback kernel's f: the one with code ``code``."""
    if code == FEEDBACK_LOG:
        return _log_feedback(J, z, q, sigma)
    if code == FEEDBACK_QUANTIZE:
        return _quantize_feedback(J, z, q, sigma)
    if code == FEEDBACK_NOISE:
        return _noise_feedback(J, z, q, sigma)
    return _identity_feedback(J, z, q, sigma)
#: Controller name -> ``options -> (the step's limit, e, c_bar)`` (pure Python: :mod:`bcast.sim.kernels`).
KERNEL_CONTROLLERS = kernels.CONTROLLERS

# Layout of the kernel's integer and float options.
(I_HAS_THRESHOLD, I_ITERS, I_K0, I_K1, I_DIMS, I_RECORD_COST, I_RECORD_AHAT, I_RECORD_POSITIONS, I_USE_C_BAR,
 I_LANES, I_LIMIT, I_LAW, I_FEEDBACK, I_NEEDS_NOISE) = range(14)
F_E, F_C_BAR, F_Q, F_SIGMA, F_BOUND, F_THRESHOLD, F_LAW_A, F_LAW_B = range(8)
# Columns of the per-run status.
S_ALIVE, S_DIVERGED_AT, S_CONVERGED_AT, S_SATURATED, S_ODD = range(5)


def spec_of(cfg) -> KernelSpec:
    """The kernel ``cfg`` runs on (``cfg`` must have one: :func:`bcast.sim.kernels.kernel_spec`)."""
    spec, reason = kernels.kernel_spec(cfg)
    if spec is None:
        raise ValueError(reason)
    return spec


def unsupported(cfg) -> str | None:
    """Why ``cfg`` has no compiled kernel (one line), or None when it has one."""
    return kernels.kernel_spec(cfg)[1]


def kernel_cost(task):
    """(the kernel's ``cost`` argument, targets, params) of ``task``: for a built-in cost a placeholder
    0.0 (the kernel inlines the cost), for any other the njit cost behind the function pointer."""
    family = kernels.task_family(task)
    if family in KERNEL_COSTS:
        targets = np.array(task.targets, dtype=float).reshape(-1)  # a writable flat copy
        return 0.0, targets, KERNEL_COSTS[family].params(task)
    structure = getattr(task, "structure", None)
    if structure is not None:  # the templates' fused loop (codegen), not an expression of the expansion
        targets = np.zeros(0) if structure.targets is None else np.array(structure.targets, dtype=float).reshape(-1)
        return structure.numba_cost(), targets, np.zeros(0)
    return _expression_cost(task), np.zeros(0), np.zeros(0)


_EXPRESSION_COSTS: dict = {}


def _expression_key(task) -> tuple:
    return task.params["expression"], task.N, task.n


def has_expression_cost(task) -> bool:
    """Whether this process has compiled the expression task's cost for the kernel's pointer."""
    structure = getattr(task, "structure", None)
    if structure is not None:
        return structure.has_numba_cost()
    return _expression_key(task) in _EXPRESSION_COSTS


def _expression_cost(task):
    """The user expression compiled by codegen's numba backend, wrapped to :data:`COST_SIGNATURE`."""
    key = _expression_key(task)
    if key not in _EXPRESSION_COSTS:
        from bcast.theory.codegen import compile_expression

        scalar = compile_expression(task.expr, task.symbols, backend="numba").scalar

        def cost(x, targets, params):
            return scalar(x)

        _EXPRESSION_COSTS[key] = njit(COST_SIGNATURE, nogil=True, error_model="numpy")(cost)
    return _EXPRESSION_COSTS[key]


# ---------------------------------------------------------------- the kernel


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

def _kernel_signature(cost_type):
    """A kernel's signature; ``cost_type`` the type of its ``cost`` argument: the function pointer's
    for the pointer kernel, a float placeholder for the built-in costs (no first-class function to
    type or load)."""
    return types.void(
        types.int64, types.int64,  # the lane groups [g0, g1)
        cost_type, types.float64[::1], types.float64[::1], types.float64[::1],  # cost, targets, params, x0
        types.int64[::1], types.float64[::1], types.float64[::1], types.float64[::1],  # ints, floats, a, c
        types.uint64[::1], types.uint64[::1],  # entropy prefix, run keys
        types.float64[:, ::1], types.float64[:, ::1], types.float64[:, ::1], types.float64[::1],  # x, xi1, xi2, xi3
        types.uint64[:, ::1], types.uint64[:, ::1], types.int64[:, ::1], types.float64[::1],  # streams, status, J
        types.float64[:, ::1], types.float64[:, ::1], types.int64[::1], types.float64[:, :, ::1],  # records
        types.float64[::1], types.int64[::1], types.uint64[::1], types.float64[::1], types.uint64[::1],  # scratch
    )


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


@njit(**_OPTS)
def _start_runs(r0, L, x0, prefix, run_keys, x, xi1, xi2, xi3, beta_state, noise_state, status, noise, entropy):
    """Runs r0 .. r0 + L - 1 at step 0: x = x0, xi = (1, 0, 0) (never read before the first even
    step), their streams seeded (the noise stream only when ``noise``)."""
    m = x.shape[1]
    for r in range(r0, r0 + L):
        for i in range(m):
            x[r, i] = x0[i]
            xi1[r, i] = 1.0
            xi2[r, i] = 0.0
        xi3[r] = 0.0
        stream_state(prefix, run_keys[r], False, beta_state[r], entropy)
        if noise:
            stream_state(prefix, run_keys[r], True, noise_state[r], entropy)
        status[r, S_ALIVE] = 1
        status[r, S_DIVERGED_AT] = -1
        status[r, S_CONVERGED_AT] = -1
        status[r, S_SATURATED] = 0
        status[r, S_ODD] = 0


# The pieces a specialisation plugs into the template (module globals of the kernel's own copy;
# :func:`kernel`): the cost over the lanes, the law's draw (or the signs from the lanes' words),
# the feedback and whether it reads noise.  These are the template's defaults.
LANE_COST = _pointer_piece
SIGNS = True
FEEDBACK, NOISE = _identity_piece, False


def _advance(g0, g1, cost, targets, params, x0, ints, floats, a_table, c_table, prefix, run_keys,
             x, xi1, xi2, xi3, beta_state, noise_state, status, last_J,
             cost_out, ahat_out, position_index, positions_out, work, counts, words, column, entropy):
    """Steps ``ints[I_K0] .. ints[I_K1] - 1`` of the live runs of lane groups ``g0 .. g1 - 1`` of the
    block (rows of ``x``; group g is runs g L .. g L + L - 1, L = ``ints[I_LANES]``).

    At step 0 a run is initialised (:func:`_start_runs`).  Per step k: J(x(k)); the
    divergence check (x or J not finite, or max |x_ij| > bound: the run freezes
    at k); the records; y = f(J) (eq. (5)); even k: u = c(k) beta(k) and the
    memory (beta, u, y) (eq. (3)); odd k: u = -xi2 - gamma(d), d of eq. (8), and
    eq. (13)'s ahat; x(k+1) = x(k) + u (eq. (1)).

    A group is advanced step by step as lanes: element i of lane g (run r0 + g) at ``i L + g``
    of the scratch ``work``, loaded from the run rows at the start and stored back when a run
    stops and at the end.  A stopped lane goes on computing, unread.  This is a template:
    :func:`kernel` compiles a copy per :class:`~bcast.sim.kernels.KernelSpec`, its pieces
    (``LANE_COST``, ``SIGNS``, ``FEEDBACK``/``NOISE``) fixed, and every branch on them pruned
    before typing.
    """
    # numba increfs and decrefs an array (an atomic instruction each) wherever an inlined helper
    # receives it, hundreds per step; borrowed arrays have no count (the caller owns them all)
    targets, params, ints, floats = _borrowed(targets), _borrowed(params), _borrowed(ints), _borrowed(floats)
    a_table, c_table, x, xi1, xi2 = _borrowed(a_table), _borrowed(c_table), _borrowed(x), _borrowed(xi1), _borrowed(xi2)
    xi3, beta_state, noise_state, status = _borrowed(xi3), _borrowed(beta_state), _borrowed(noise_state), _borrowed(status)
    last_J, cost_out, ahat_out = _borrowed(last_J), _borrowed(cost_out), _borrowed(ahat_out)
    position_index, positions_out = _borrowed(position_index), _borrowed(positions_out)
    work, counts, words, column = _borrowed(work), _borrowed(counts), _borrowed(words), _borrowed(column)
    has_threshold, K, k0, k1, n = ints[I_HAS_THRESHOLD], ints[I_ITERS], ints[I_K0], ints[I_K1], ints[I_DIMS]
    record_cost, record_ahat, record_positions = ints[I_RECORD_COST], ints[I_RECORD_AHAT], ints[I_RECORD_POSITIONS]
    use_c_bar, lanes = ints[I_USE_C_BAR], ints[I_LANES]
    limit, law, feedback, needs_noise = ints[I_LIMIT], ints[I_LAW], ints[I_FEEDBACK], ints[I_NEEDS_NOISE]
    e, c_bar, q, sigma = floats[F_E], floats[F_C_BAR], floats[F_Q], floats[F_SIGMA]
    bound, threshold, law_a, law_b = floats[F_BOUND], floats[F_THRESHOLD], floats[F_LAW_A], floats[F_LAW_B]
    B, m = x.shape[0], x.shape[1]
    lim = _MAX_DOUBLE if bound == math.inf else bound  # |x| <= lim: |x| <= bound and |x| < inf (NaN fails)
    for group in range(g0, g1):
        r0 = group * lanes
        L = min(lanes, B - r0)
        if k0 == 0:
            _start_runs(r0, L, x0, prefix, run_keys, x, xi1, xi2, xi3, beta_state, noise_state, status, needs_noise,
                        entropy)
        ml = m * L
        xs, b1, b2 = work[:ml], work[ml:2 * ml], work[2 * ml:3 * ml]  # x, xi1, xi2 of the lanes
        lane = work[3 * ml:]  # one value per lane from here on, slot s at s L .. s L + L - 1
        y3, J, y, t, dJ = lane[:L], lane[L:2 * L], lane[2 * L:3 * L], lane[3 * L:4 * L], lane[4 * L:5 * L]
        w0, w1, w2, w3 = lane[5 * L:6 * L], lane[6 * L:7 * L], lane[7 * L:8 * L], lane[8 * L:9 * L]  # costs' scratch
        inside, live, sat = counts[:L], counts[L:2 * L], counts[2 * L:3 * L]
        conv, nsat, nodd = counts[3 * L:4 * L], counts[4 * L:5 * L], counts[5 * L:6 * L]
        draws = words[:L]
        streams = words[L:5 * L]  # Bernoulli: the lanes' beta streams, 4 rows of L (:func:`_pcg64_next_lanes`)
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
            if SIGNS:
                for s in range(4):
                    streams[_u(s * L + g)] = beta_state[r, s]
        n_live = 0
        for g in range(L):
            n_live += live[g]
        for k in range(k0, k1):
            if n_live == 0:
                break
            LANE_COST(cost, xs, L, targets, params, m, w0, w1, w2, w3, J, column, live)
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
                                    SIGNS, streams, beta_state)
                        live[g] = 0
                        n_live -= 1
                if n_live == 0:
                    break
            if NOISE and needs_noise:  # y = f(J), eq. (5)
                for g in range(L):
                    z = _standard_normal_row(noise_state, r0 + g) if live[g] else 0.0
                    y[g] = FEEDBACK(feedback, J[g], z, q, sigma)
            else:
                for g in range(L):
                    y[_u(g)] = FEEDBACK(feedback, J[_u(g)], 0.0, q, sigma)
            c = c_bar if use_c_bar else c_table[k]
            for g in range(L):
                inside[_u(g)] = 1
            if k % 2 == 0:  # eq. (4)/(7), even k: random movement; memory (beta, c beta, y), eq. (3)
                if SIGNS:  # the signs straight from the words (contract item 4), 64 per word
                    for i64 in range(0, m, 64):
                        _pcg64_next_lanes(streams, L, draws)
                        for i in range(i64, min(m, i64 + 64)):
                            for g in range(L):
                                j = _u(i * L + g)
                                beta = _sign(draws[_u(g)], i)
                                b1[j] = beta
                                u = c * beta
                                b2[j] = u
                                _move(xs, inside, j, _u(g), u, lim)
                else:
                    for g in range(L):
                        if live[g]:
                            _draw_row(law, beta_state, r0 + g, law_a, law_b, b1, g, L, m)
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
            elif SIGNS:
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
                            SIGNS, streams, beta_state)


# ---------------------------------------------------------------- specialisations

_KERNELS: dict = {}
_KERNELS_LOCK = threading.RLock()


def _pieces(spec: KernelSpec) -> dict:
    """The template's globals for ``spec`` (:data:`LANE_COST` and the rest)."""
    identity = spec.feedback == kernels.IDENTITY_FEEDBACK
    return {"LANE_COST": LANE_COSTS[spec.cost], "SIGNS": spec.law == kernels.BERNOULLI_LAW,
            "FEEDBACK": _identity_piece if identity else _any_feedback_piece, "NOISE": not identity}


def _specialised(spec: KernelSpec):
    """A dispatcher of :func:`_advance` with ``spec``'s pieces as its globals, named after the spec
    (numba's cache files are named by the function's qualified name: one entry per spec)."""
    namespace = dict(_advance.__globals__)
    namespace.update(_pieces(spec))
    function = FunctionType(_advance.__code__, namespace, spec.name, _advance.__defaults__, _advance.__closure__)
    function.__qualname__ = spec.name
    function.__doc__ = _advance.__doc__
    return njit(**_OPTS)(function)


def kernel(spec: KernelSpec):
    """The compiled kernel of ``spec``: loaded from numba's cache, or compiled (and cached).

    The first call per process and spec does it; it records how long a compile took
    (:func:`bcast.sim.kernels.record_compile`), for the next estimate.
    """
    with _KERNELS_LOCK:
        found = _KERNELS.get(spec)
        if found is None:
            found = _specialised(spec)
            started = time.perf_counter()
            with _without_blas_probe():
                found.compile(_kernel_signature(_COST_TYPE if spec.cost == kernels.POINTER else types.float64))
            found.disable_compile()  # calls convert to this signature (a cost dispatcher to its pointer)
            seconds = time.perf_counter() - started
            if sum(found.stats.cache_misses.values()):
                kernels.record_compile(spec, seconds)
            _KERNELS[spec] = found
    return found


def compiled_specs() -> tuple:
    """The specs whose kernels this process has loaded or compiled, in that order."""
    with _KERNELS_LOCK:
        return tuple(_KERNELS)


# ---------------------------------------------------------------- threads


def _launch(function, groups, arguments, scratch):
    """``function(g0, g1, *arguments, *scratch[t])`` over the lane groups 0 .. groups - 1, cut into
    pieces that ``len(scratch)`` threads take in turn (the kernels release the GIL).  Each group is
    one group's own work, so neither the pieces nor the threads change a result."""
    count = min(len(scratch), groups)
    if count <= 1:
        function(0, groups, *arguments, *scratch[0])
        return
    size = max(1, groups // (4 * count))  # pieces of about a quarter of a thread's share: even loads
    starts = iter(range(0, groups, size))
    taking, failed = threading.Lock(), []  # failed: the helpers' exceptions, then None to stop them

    def run(t):
        try:
            while not failed:
                with taking:
                    g0 = next(starts, None)
                if g0 is None:
                    return
                function(g0, min(groups, g0 + size), *arguments, *scratch[t])
        except BaseException as exc:  # noqa: BLE001 - handed to the caller's thread
            failed.append(exc)

    helpers = [threading.Thread(target=run, args=(t,), daemon=True, name=f"bcast-kernel-{t}")
               for t in range(1, count)]
    for helper in helpers:
        helper.start()
    try:
        run(0)
        for helper in helpers:
            helper.join()
    finally:
        failed.append(None)  # an interrupted join: the helpers stop after their piece
    errors = [exc for exc in failed if exc is not None]
    if errors:
        raise errors[0]


# ---------------------------------------------------------------- driver


def _options(cfg, lanes):
    limit, e, c_bar = KERNEL_CONTROLLERS[cfg.controller](cfg.options)
    fb = cfg.feedback
    law = cfg.perturbation
    ints = np.zeros(14, dtype=np.int64)
    ints[I_LIMIT] = KERNEL_STEP_LIMITS[limit]
    ints[I_LAW] = KERNEL_PERTURBATIONS[law.name].code
    ints[I_FEEDBACK] = KERNEL_FEEDBACKS[fb.name].code
    ints[I_NEEDS_NOISE] = fb.needs_noise
    ints[I_HAS_THRESHOLD] = cfg.threshold is not None
    ints[I_ITERS] = cfg.iters
    ints[I_DIMS] = cfg.task.n
    ints[I_RECORD_COST] = cfg.record_cost
    ints[I_RECORD_AHAT] = cfg.record_ahat
    ints[I_RECORD_POSITIONS] = cfg.position_steps is not None
    ints[I_USE_C_BAR] = not math.isnan(c_bar)
    ints[I_LANES] = lanes
    floats = np.array([
        e, c_bar, math.nan if fb.q is None else fb.q, math.nan if fb.sigma is None else fb.sigma, cfg.bound,
        math.nan if cfg.threshold is None else cfg.threshold,
        float(getattr(law, "a", math.nan)), float(getattr(law, "b", math.nan)),
    ])
    return ints, floats


def run_config(cfg, bar=None) -> SimulationResult:
    """Run a validated configuration with its compiled kernel (``cfg`` must pass :func:`unsupported`)."""
    spec = spec_of(cfg)
    advance = kernel(spec)
    task = cfg.task
    N, n, R, K = task.N, task.n, cfg.runs, cfg.iters
    m = N * n
    cost, targets, params = kernel_cost(task)
    lanes = max(1, min(LANES, LANE_ELEMENTS // max(1, m)))
    ints, floats = _options(cfg, lanes)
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
    with _LAUNCH:
        count = min(kernels.threads(), -(-min(R, block) // lanes))
        scratch = [(np.empty(3 * m * lanes + 9 * lanes), np.empty(6 * lanes, np.int64), np.zeros(5 * lanes, np.uint64),
                    np.empty(m), entropy_scratch(prefix)) for _ in range(count)]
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
                _launch(advance, -(-B // lanes), (cost, targets, params, x0, ints, floats, cfg.a_table, cfg.c_table,
                                                  prefix, run_keys, x, xi1, xi2, xi3, beta_state, noise_state, status,
                                                  last_J, cost_out, ahat_out, position_index, positions_out), scratch)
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
