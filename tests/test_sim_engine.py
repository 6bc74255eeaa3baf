"""Batched engine vs the literal reference, streams, reproducibility, divergence."""
import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bcast.sim import engine, reference
from bcast.testing.strategies import sim_configs
from tests.tolerances import ENGINE_VS_REFERENCE_ATOL_SCALE, ENGINE_VS_REFERENCE_RTOL, GAMMA_FROM_POSITIONS_ULPS
from bcast.theory.gains import CONSENSUS_E, CONSENSUS_GAINS, TABLE1_E, TABLE1_GAINS, paper_gains
from bcast.theory.tasks import make_task


def _close(a, b):
    if a is None or b is None:
        assert a is None and b is None
        return
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
    finite = np.isfinite(a) & np.isfinite(b)
    np.testing.assert_array_equal(a[~finite & ~np.isnan(a)], b[~finite & ~np.isnan(b)])  # same infinities
    scale = np.abs(a[finite]).max() if finite.any() else 0.0
    np.testing.assert_allclose(a[finite], b[finite], rtol=ENGINE_VS_REFERENCE_RTOL,
                               atol=ENGINE_VS_REFERENCE_ATOL_SCALE * scale)


def _same_result(a, b, exact=False):
    check = (lambda u, v: np.testing.assert_array_equal(u, v)) if exact else _close
    for name in ("cost", "positions", "final_positions", "final_cost", "ahat", "saturation_fraction"):
        u, v = getattr(a, name), getattr(b, name)
        if exact and u is not None:
            assert np.array_equal(u, v, equal_nan=True), name
        else:
            check(u, v)
    for name in ("diverged", "divergence_step", "convergence_time", "success", "position_steps"):
        u, v = getattr(a, name), getattr(b, name)
        assert (u is None) == (v is None), name
        if u is not None:
            np.testing.assert_array_equal(u, v, err_msg=name)


def _controller_cases():
    """Every registered controller, and for one with choice keywords (the modified controller's
    limit) every choice: a new controller or limit becomes a test case automatically."""
    from bcast.sim.controllers import CONTROLLERS

    cases = {}
    for name, spec in CONTROLLERS.items():
        choices = [kw for kw in spec.keywords if kw.choices]
        if not choices:
            cases[name] = dict(controller=name)
        for kw in choices:
            for value in kw.choices:
                cases[f"{name}-{kw.name}={value}"] = {"controller": name, kw.name: value}
    return cases


CONTROLLER_CASES = _controller_cases()


@pytest.mark.parametrize("which", sorted(CONTROLLER_CASES))
@given(data=st.data())
def test_engine_matches_reference(which, data):
    """The numpy backend against the oracle (the compiled backend: tests/test_compiled.py)."""
    task, kwargs = data.draw(sim_configs(**CONTROLLER_CASES[which]))
    a = engine.simulate(task, record_positions="all", backend="numpy", **kwargs)
    b = reference.simulate(task, record_positions="all", **kwargs)
    _same_result(a, b)
    assert a.config["engine"] == "batched" and b.config["engine"] == "reference"
    assert a.config["backend"] == "numpy" and b.config["backend"] is None


@given(sim_configs(max_iters=30, max_runs=4))
def test_run_does_not_depend_on_batch_or_blocking(case):
    task, kwargs = case
    kwargs = {**kwargs, "backend": "numpy"}  # the numpy backend's blocks and draw chunks
    full = engine.simulate(task, record_positions="all", **kwargs)
    R = kwargs["runs"]
    # Run r alone (first r+1 runs) and with a tiny block / draw chunk (many chunk seams).
    small = engine.simulate(task, record_positions="all", **{**kwargs, "runs": 1})
    for name in ("cost", "positions", "ahat"):
        u, v = getattr(full, name), getattr(small, name)
        assert np.array_equal(u[:1], v, equal_nan=True), name
    old = engine.BLOCK_ELEMENTS, engine.MAX_DRAW_CHUNK, engine.RECORD_CHUNK
    try:
        engine.BLOCK_ELEMENTS, engine.MAX_DRAW_CHUNK, engine.RECORD_CHUNK = 1, 3, 5
        seams = engine.simulate(task, record_positions="all", **kwargs)
    finally:
        engine.BLOCK_ELEMENTS, engine.MAX_DRAW_CHUNK, engine.RECORD_CHUNK = old
    _same_result(full, seams, exact=True)
    assert full.cost.shape == (R, kwargs["iters"] + 1)


def test_same_seed_bit_identical_and_seeds_differ():
    task = make_task("consensus")
    g = paper_gains(**CONSENSUS_GAINS)
    kw = dict(controller="modified", gains=g, e=CONSENSUS_E, runs=4, iters=300, threshold=5.0,
              record_positions=[0, 150, 300])
    a = engine.simulate(task, seed=7, **kw)
    b = engine.simulate(task, seed=7, **kw)
    _same_result(a, b, exact=True)
    assert a.to_json() == b.to_json()
    c = engine.simulate(task, seed=8, **kw)
    assert not np.array_equal(a.cost, c.cost)
    # Runs of one batch use different streams.
    assert not np.array_equal(a.cost[0], a.cost[1])


def test_stream_is_seed_sequence_spawn():
    from bcast.sim.config import run_streams

    spawned = np.random.SeedSequence(11).spawn(5)
    for r in (0, 4):
        beta_rng, noise_rng = run_streams(11, r)
        np.testing.assert_array_equal(beta_rng.random(4), np.random.default_rng(spawned[r]).random(4))
        child = np.random.SeedSequence(11).spawn(5)[r].spawn(1)[0]
        np.testing.assert_array_equal(noise_rng.random(4), np.random.default_rng(child).random(4))


def test_standard_role_assignment_diverges_frozen_without_warnings():
    task = make_task("role-assignment")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = engine.simulate(task, controller="standard", gains=paper_gains(**TABLE1_GAINS), runs=3,
                              iters=100, seed=0, record_positions="all")
    assert res.diverged.all()
    for r in range(3):
        k = res.divergence_step[r]
        assert k >= 0
        assert np.isfinite(res.cost[r, :k]).all()
        assert np.isnan(res.cost[r, k + 1:]).all()
        assert np.isnan(res.positions[r, k + 1:]).all()
        np.testing.assert_array_equal(res.final_positions[r], res.positions[r, k])
    assert res.success is not None and not res.success.any()
    assert res.to_dict()["divergence_step"] == [int(k) for k in res.divergence_step]


def test_divergence_by_bound_freezes_only_that_run():
    task = make_task("consensus")
    g = paper_gains(**CONSENSUS_GAINS)
    kw = dict(controller="standard", gains=g, runs=6, iters=200, seed=3, record_positions="all")
    free = engine.simulate(task, **kw)
    peak = np.abs(free.positions).max(axis=(2, 3))  # (runs, steps)
    per_run = peak.max(axis=1)
    bound = float(np.median(per_run))
    res = engine.simulate(task, bound=bound, **kw)
    ref = reference.simulate(task, bound=bound, **kw)
    _same_result(res, ref)
    assert res.diverged.any() and not res.diverged.all()
    for r in range(6):
        over = np.flatnonzero(peak[r] > bound)
        if over.size == 0:
            assert not res.diverged[r]
            np.testing.assert_array_equal(res.cost[r], free.cost[r])
        else:
            k = over[0]
            assert res.divergence_step[r] == k
            np.testing.assert_array_equal(res.cost[r, : k + 1], free.cost[r, : k + 1])
            assert np.isnan(res.cost[r, k + 1:]).all()


def test_overflow_is_data_not_warning():
    # A huge step gain: the state overflows to inf/nan within a few steps.
    task = make_task("consensus", N=2, n=2)
    g = paper_gains(1e300, 0, 0.6, 1.0, 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = engine.simulate(task, controller="standard", gains=g, runs=2, iters=20, bound=np.inf)
        ref = reference.simulate(task, controller="standard", gains=g, runs=2, iters=20, bound=np.inf)
    assert res.diverged.all()
    _same_result(res, ref)
    res.to_json()  # no NaN/inf leaks into JSON


@given(sim_configs(max_iters=30))
def test_modified_deterministic_step_is_limited(case):
    task, kwargs = case
    if kwargs["controller"] != "modified":
        kwargs = {**kwargs, "controller": "modified", "e": 0.5, "limit": "elementwise"}
    kwargs.pop("c_bar", None)
    res = engine.simulate(task, record_positions="all", **kwargs)
    x = res.positions  # (runs, K+1, N, n)
    e = kwargs["e"]
    for k in range(1, kwargs["iters"], 2):
        # Odd k: u = -xi2 - gamma(d) and xi2 = c beta = x(k) - x(k-1).
        gamma = -(x[:, k + 1] - x[:, k]) - (x[:, k] - x[:, k - 1])
        live = np.isfinite(gamma).all(axis=(1, 2))
        if not live.any():
            continue
        scale = np.abs(x[live, k - 1:k + 2]).max()
        slack = GAMMA_FROM_POSITIONS_ULPS * np.spacing(max(scale, e))
        g = gamma[live]
        if kwargs["limit"] == "elementwise":
            assert np.abs(g).max() <= e + slack
        else:
            assert np.sqrt((g * g).sum(axis=-1)).max() <= e + slack


def test_consensus_threshold_and_stats():
    task = make_task("consensus")
    g = paper_gains(**CONSENSUS_GAINS)
    res = engine.simulate(task, controller="modified", gains=g, e=CONSENSUS_E, runs=3, iters=2000, seed=0,
                          threshold=5.0)
    t = res.convergence_time
    for r in range(3):
        if t[r] >= 0:
            assert res.cost[r, t[r]] <= 5.0 and (res.cost[r, : t[r]] > 5.0).all()
        else:
            assert (res.cost[r] > 5.0).all()
    st = res.stats()
    conv = t[t >= 0]
    assert st["converged"] == conv.size and st["diverged"] == 0
    if conv.size:
        assert st["min"] == conv.min() and st["median"] == np.median(conv)
    d = res.to_dict()
    assert d["convergence_times"] == [None if v < 0 else int(v) for v in t]


def test_memory_guard_is_input_error():
    from bcast.errors import InputError

    with pytest.raises(InputError):
        engine.simulate(make_task("consensus"), runs=10_000, iters=4000, record_positions="all")


@pytest.mark.parametrize("simulator", [engine.simulate, reference.simulate])
@pytest.mark.parametrize(
    "kwargs",
    [
        dict(controller="standard", e=0.5),  # e would be ignored
        dict(controller="cdrm", e=0.5),
        dict(controller="standard", limit="euclidean"),
        dict(controller="standard", limit="elementwise"),
        dict(controller="modified", e=0.5, c_bar=1.0),  # c_bar would be ignored
        dict(controller="standard", q=0.1),  # q without feedback quantize
        dict(controller="standard", feedback="quantize", q=0.1, sigma=0.1),
        dict(controller="modified", e=0.5, limit="manhattan"),
        dict(controller="standard", runs=0),
        dict(controller="standard", iters=-1),
        dict(controller="standard", threshold=float("nan")),
        dict(controller="standard", bound=float("nan")),
    ],
)
def test_unused_or_bad_keywords_are_input_errors(simulator, kwargs):
    from bcast.errors import InputError

    with pytest.raises(InputError) as info:
        simulator(make_task("consensus", N=2, n=2), **{"iters": 4, **kwargs})
    assert "\n" not in str(info.value)


def _result_with_times(times):
    """A SimulationResult whose only content is the given convergence times (-1 = not converged)."""
    from bcast.sim.result import SimulationResult

    t = np.asarray(times, dtype=np.int64)
    R = t.size
    return SimulationResult(cost=None, positions=None, position_steps=None, final_positions=np.zeros((R, 1, 1)),
                            final_cost=np.zeros(R), convergence_time=t, diverged=np.zeros(R, dtype=bool),
                            divergence_step=np.full(R, -1), success=None, saturation_fraction=np.full(R, np.nan),
                            ahat=None, config={})


def test_stats_std_is_the_sample_std_and_null_below_two_runs():
    st = _result_with_times([10, 20, -1, 40]).stats()
    assert st["converged"] == 3 and st["mean"] == pytest.approx(70 / 3)
    assert st["std"] == pytest.approx(np.std([10, 20, 40], ddof=1))  # ddof=1, as in bcast repro's Table 3
    assert st["std"] != pytest.approx(np.std([10, 20, 40]))
    one = _result_with_times([-1, 7])
    assert one.stats()["std"] is None and one.stats()["min"] == 7.0 and one.stats()["mean"] == 7.0
    assert _result_with_times([-1, -1]).stats()["std"] is None
    assert '"std": null' in one.to_json()
    assert "ddof=1" in type(one).stats.__doc__


@pytest.mark.parametrize("simulator", [engine.simulate, reference.simulate])
def test_a_task_name_instead_of_a_task_is_an_input_error(simulator):
    from bcast.errors import InputError

    with pytest.raises(InputError) as info:
        simulator("consensus", iters=4)
    assert str(info.value) == ("task must be a task object, e.g. bcast.theory.tasks.make_task('consensus'); got str")


@pytest.mark.parametrize("name", ["consensus", "role-assignment"])
def test_python_defaults_are_the_tasks_own(name):
    """No controller, gains or e given: the modified controller with the task's gains and e, as on the CLI."""
    task = make_task(name)
    res = engine.simulate(task, iters=4)
    cfg = res.config
    assert cfg["controller"] == "modified" and cfg["e"] == task.family.default_e
    assert cfg["gains"] == engine.simulate(task, iters=4, gains=task.family.default_gains).config["gains"]


@pytest.mark.parametrize("simulator", [engine.simulate, reference.simulate])
def test_radius_without_targets_is_an_input_error(simulator):
    from bcast.errors import InputError
    from bcast.theory.tasks import task_from_expression

    task = task_from_expression("x_1_1**2", N=2, n=1)
    with pytest.raises(InputError) as info:
        simulator(task, iters=4, radius=3.0)
    assert "radius" in str(info.value) and "\n" not in str(info.value)
    result = simulator(task, iters=4)
    assert result.success is None and result.config["radius"] is None
    # A task with targets still takes it.
    assert simulator(make_task("consensus", N=2, n=2), iters=4, radius=3.0).config["radius"] == 3.0


@pytest.mark.parametrize("simulator", [engine.simulate, reference.simulate])
def test_help_documents_keywords_inputs_and_result(simulator):
    from bcast.sim.config import make_config
    from bcast.sim.result import SimulationResult

    doc = simulator.__doc__
    assert " ".join(make_config.__doc__.split()) in " ".join(doc.split())  # the full keyword documentation
    for text in ("bcast.theory.tasks.make_task(name, N=, n=, x0=)", "task_from_expression(text, N=, n=)",
                 "bcast.theory.gains.paper_gains(a0, av, ap, c0, cp)", "Gains(a, c)", "(runs, steps, robots, dims)",
                 "convergence_time", "divergence_step", "saturation_fraction"):
        assert text in doc, text
    for line in SimulationResult.__doc__.strip().splitlines()[2:]:
        assert line.strip() in doc


@pytest.mark.parametrize("name", ["consensus", "formation"])
@pytest.mark.parametrize("backend", ["numpy", "auto"])
def test_long_states_do_not_depend_on_the_batch(name, backend):
    """N*n beyond numpy's einsum buffer (8192): run r's J is the same alone and batched."""
    task = make_task(name, N=4200, n=2)
    batched = engine.simulate(task, runs=3, iters=12, seed=5, backend=backend)
    for r in range(3):
        alone = engine.simulate(task, runs=1, iters=12, seed=5, backend=backend, first_run=r)
        np.testing.assert_array_equal(batched.cost[r], alone.cost[0])
