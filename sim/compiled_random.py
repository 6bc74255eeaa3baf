"""The stream contract (:mod:`bcast.theory.perturbations`) inside numba kernels.

Each run's generators are rebuilt inside the kernel from the seed, bit for bit
the ones :func:`bcast.sim.config.run_streams` builds with numpy, so a kernel
needs no per-run Python work and no pre-drawn buffers:

- :func:`seed_sequence_state` is ``SeedSequence(entropy, spawn_key).generate_state(4, uint64)``
  (numpy's hash mixing of the entropy words into a pool of four 32-bit words);
- :func:`pcg64_seeded` is ``PCG64``'s seeding of its 128-bit state from those
  words, :func:`pcg64_next` its ``random_raw()`` (128-bit LCG step, XSL-RR output),
  with the 128-bit state in two 64-bit halves (the high half of 64 x 64-bit
  products from one widening multiply, an LLVM intrinsic);
- :func:`next_double` is ``Generator.random()``: ``(w >> 11) * 2**-53``;
- :func:`draw_step` draws one step's block (N n values) of a perturbation law, and
  :func:`ndtri` is scipy's (Cephes) inverse normal CDF, operation for operation,
  for the ``normal`` law and the measurement noise.

tests/test_compiled_random.py checks every piece against numpy and scipy.
All integer arithmetic is on uint64 with explicit masks: numba would turn a
mix of signed and unsigned integers into floats.
"""
from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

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

_OPTS = dict(cache=True, nogil=True, error_model="numpy")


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


@njit(**_OPTS)
def mulhi_by_halves(a, b):
    """:func:`_mulhi` in 32-bit halves (the test's independent check of the intrinsic)."""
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


@njit(**_OPTS)
def pcg64_next(state):
    """``random_raw()``: advance ``state`` (uint64 array [hi, lo, inc_hi, inc_lo]) in place, return the word."""
    hi, lo = _pcg_step(state[0], state[1], state[2], state[3])
    state[0], state[1] = hi, lo
    x = hi ^ lo
    rot = hi >> u64(58)
    return (x >> rot) | (x << ((u64(64) - rot) & u64(63)))


@njit(**_OPTS)
def next_double(state):
    """``Generator.random()``: one word as a double on the grid k 2**-53, k < 2**53."""
    return float(pcg64_next(state) >> u64(11)) * _DOUBLE_UNIT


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


@njit(**_OPTS)
def standard_normal(state):
    """The ``normal`` law's draw: ``ndtri(u)`` with u = 0 mapped to 2**-54."""
    u = next_double(state)
    return ndtri(u if u > 0.0 else 2.0**-54)


@njit(**_OPTS)
def draw_step(state, law, a, b, out):
    """One step's block of a perturbation law into ``out`` (m,), robot-major (contract item 3)."""
    m = out.size
    if law == BERNOULLI:
        word = _ZERO
        for e in range(m):
            if e % 64 == 0:
                word = pcg64_next(state)
            out[e] = float((word >> u64(e % 64)) & _ONE) * 2.0 - 1.0  # branch-free: bit 1 -> +1, 0 -> -1
    elif law == SEGMENTED_UNIFORM:
        for e in range(m):
            sign = -1.0 if next_double(state) < 0.5 else 1.0
            out[e] = sign * (a + (b - a) * next_double(state))
    elif law == UNIFORM:
        for e in range(m):
            out[e] = (2.0 * next_double(state) - 1.0) + 2.0**-53
    else:
        for e in range(m):
            out[e] = standard_normal(state)
