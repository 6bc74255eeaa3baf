"""Perturbation samplers (theory/perturbations.py): the stream contract, supports, symmetry."""
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bcast.errors import InputError
from bcast.testing import strategies as S
from tests.tolerances import SAMPLE_MEAN_SIGMAS
from bcast.theory.perturbations import PERTURBATION_NAMES, make_perturbation


def _words_consumed(perturbation, shape):
    """Words a draw of ``shape`` takes by the contract: a fixed number per (N, n) block."""
    blocks = int(np.prod(shape[:-2], dtype=np.int64))
    return blocks * perturbation.words_per_step(*shape[-2:])


@given(S.perturbation_specs(), st.integers(0, 2**32 - 1), st.integers(0, 6), S.step_shapes)
def test_chunked_draws_equal_step_by_step_draws_bit_for_bit(spec, seed, chunks, shape):
    name, params = spec
    perturbation = make_perturbation(name, **params)
    chunked_rng, stepped_rng = np.random.default_rng(seed), np.random.default_rng(seed)
    chunked = perturbation.sample(chunked_rng, (chunks, *shape))
    stepped = [perturbation.sample(stepped_rng, shape) for _ in range(chunks)]
    assert chunked.shape == (chunks, *shape)
    assert chunked.dtype == np.float64
    stacked = np.stack(stepped) if stepped else np.empty((0, *shape))
    assert np.array_equal(chunked, stacked)
    # both consumed exactly the contract's words, so the next words agree with a generator advanced by them
    expected = np.random.default_rng(seed).bit_generator.advance(chunks * _words_consumed(perturbation, shape))
    word = chunked_rng.bit_generator.random_raw()
    assert word == stepped_rng.bit_generator.random_raw() == expected.random_raw()


@given(S.perturbation_specs(), st.integers(0, 2**32 - 1), st.integers(0, 6), st.integers(0, 6), S.block_shapes)
def test_any_split_of_the_steps_agrees(spec, seed, first, second, block):
    """Steps drawn as (first, N, n) then (second, N, n) equal (first + second, N, n) at once:
    a batch may be cut into chunks of steps anywhere (the engines' draw buffers)."""
    name, params = spec
    perturbation = make_perturbation(name, **params)
    whole = perturbation.sample(np.random.default_rng(seed), (first + second, *block))
    rng = np.random.default_rng(seed)
    parts = np.concatenate([perturbation.sample(rng, (first, *block)), perturbation.sample(rng, (second, *block))])
    assert np.array_equal(whole, parts)


def test_bernoulli_signs_are_the_bits_of_raw_words():
    """Contract item 4: sign e of a step is bit e % 64 (least significant first) of word e // 64; 1 -> +1."""
    bernoulli = make_perturbation("bernoulli")
    assert bernoulli.words_per_step(6, 2) == 1 and bernoulli.words_per_step(32, 2) == 1
    assert bernoulli.words_per_step(65, 1) == 2 and bernoulli.words_per_step(0, 2) == 0
    words = np.random.default_rng(5).bit_generator.random_raw(3 * 2)
    beta = bernoulli.sample(np.random.default_rng(5), (3, 35, 2))  # 70 signs: 2 words per step
    for step in range(3):
        for e in range(70):
            bit = (int(words[2 * step + e // 64]) >> (e % 64)) & 1
            assert beta[step].reshape(-1)[e] == (1.0 if bit else -1.0)


@given(S.perturbation_specs(), st.integers(0, 2**32 - 1))
def test_same_seed_same_draws(spec, seed):
    name, params = spec
    perturbation = make_perturbation(name, **params)
    first = perturbation.sample(np.random.default_rng(seed), (3, 4, 2))
    second = perturbation.sample(np.random.default_rng(seed), (3, 4, 2))
    assert np.array_equal(first, second)


def test_doubles_per_element_is_the_documented_layout():
    rng = np.random.default_rng(7)
    u = rng.random((5, 2))
    expected = np.where(u[:, 0] < 0.5, -1.0, 1.0) * (0.5 + 1.0 * u[:, 1])
    assert np.array_equal(make_perturbation("segmented-uniform").sample(np.random.default_rng(7), 5), expected)
    word = int(np.random.default_rng(7).bit_generator.random_raw())
    expected = [1.0 if (word >> e) & 1 else -1.0 for e in range(5)]  # a 1-d shape is one block
    assert make_perturbation("bernoulli").sample(np.random.default_rng(7), 5).tolist() == expected


@given(S.perturbation_specs(), st.integers(0, 2**32 - 1))
def test_supports(spec, seed):
    name, params = spec
    perturbation = make_perturbation(name, **params)
    beta = perturbation.sample(np.random.default_rng(seed), 4000)
    assert np.all(np.isfinite(beta)) and np.all(beta != 0)
    if name == "bernoulli":
        assert set(np.unique(beta)) <= {-1.0, 1.0}
    elif name == "uniform":
        assert np.all(np.abs(beta) < 1)
    elif name == "segmented-uniform":
        assert np.all((np.abs(beta) >= perturbation.a) & (np.abs(beta) <= perturbation.b))
    assert perturbation.bounded == (name != "normal")


@given(S.perturbation_specs(), st.integers(0, 2**32 - 1))
def test_symmetric_laws_have_mean_zero(spec, seed):
    name, params = spec
    perturbation = make_perturbation(name, **params)
    assert perturbation.symmetric
    beta = perturbation.sample(np.random.default_rng(seed), 20000)
    standard_error = np.std(beta) / math.sqrt(beta.size)
    assert abs(np.mean(beta)) <= SAMPLE_MEAN_SIGMAS * standard_error
    # the sign is a fair coin for every law
    positive = np.mean(beta > 0)
    assert abs(positive - 0.5) <= SAMPLE_MEAN_SIGMAS * 0.5 / math.sqrt(beta.size)


def test_uniform_grid_is_exactly_symmetric():
    # u and its mirror 1 - 2**-53 - u on rng.random's grid map to exact negatives
    u = np.random.default_rng(3).random(1000)
    mirror = (1.0 - 2.0**-53) - u
    uniform = make_perturbation("uniform")
    assert np.array_equal(uniform._transform(u), -uniform._transform(mirror))
    assert uniform._transform(np.array([0.0]))[0] > -1.0


def test_normal_maps_zero_safely():
    normal = make_perturbation("normal")
    value = normal._transform(np.array([0.0, 0.5]))
    assert np.isfinite(value[0]) and value[0] < -8 and value[1] == 0.0


def test_names():
    assert PERTURBATION_NAMES == ("bernoulli", "segmented-uniform", "uniform", "normal")
    for name in PERTURBATION_NAMES:
        assert make_perturbation(name).name == name


@pytest.mark.parametrize(
    "name, params",
    [
        ("gaussian", {}),
        ("bernoulli", {"p": 0.3}),
        ("segmented-uniform", {"a": 1.5, "b": 0.5}),
        ("segmented-uniform", {"a": 0.0, "b": 1.0}),
        ("segmented-uniform", {"a": 1.0, "b": 1.0}),
        ("segmented-uniform", {"a": float("nan")}),
        ("segmented-uniform", {"c": 1.0}),
    ],
)
def test_bad_perturbations_are_input_errors(name, params):
    with pytest.raises(InputError):
        make_perturbation(name, **params)
