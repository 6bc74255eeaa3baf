"""The compiled (numba) backend against the numpy backend and the reference, on every registered component."""
import json
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bcast.errors import InputError
from bcast.sim import engine, reference
from bcast.sim.controllers import CONTROLLERS, LIMITS
from bcast.sim.feedback import FEEDBACKS
from bcast.theory.gains import CONSENSUS_GAINS, TABLE1_GAINS, paper_gains
from bcast.theory.perturbations import PERTURBATION_NAMES
from bcast.sim import kernels
from bcast.theory.tasks import EXPRESSION_TASK, TASK_NAMES, make_task, task_from_expression
from bcast.testing.strategies import sim_configs
from tests.test_sim_engine import CONTROLLER_CASES, _same_result

compiled = pytest.importorskip("bcast.sim.compiled")

#: Each registry entry is a case; the rest of the configuration is drawn.
CASES = {
    **{f"controller:{name}": kwargs for name, kwargs in CONTROLLER_CASES.items()},
    **{f"feedback:{name}": {"feedback": name} for name in FEEDBACKS.names},
    **{f"perturbation:{name}": {"perturbation": name} for name in PERTURBATION_NAMES},
}


def _einsum_order_is_emulated():
    """The kernel's consensus cost sums in the order of numpy's einsum on x86-64 (its baseline loop);
    elsewhere (another numpy build or CPU) the sums may round differently and only the tolerance holds."""
    task = make_task("consensus", N=7, n=3)
    x = task.targets + np.random.default_rng(0).normal(size=(50, 7, 3)) * 37.0
    expected = task.cost(x)
    targets = np.array(task.targets).reshape(-1)
    return all(compiled.consensus_cost(np.ascontiguousarray(x[r]).reshape(-1), targets, np.zeros(0)) == expected[r]
               for r in range(50))


EINSUM_EMULATED = _einsum_order_is_emulated()


def _bit_identical_expected(task, kwargs):
    # Every cost is evaluated in the same order by both backends (consensus: see above). The log
    # feedback is not: numpy's vectorised log and libm's (the kernel's) differ by an ulp at times;
    # nor is a structured task's template that calls exp, log, ... (Structure.exact).
    exact_cost = engine._bit_identical_cost(task)
    return (task.name != "consensus" or EINSUM_EMULATED) and kwargs.get("feedback") != "log" and exact_cost


@pytest.mark.parametrize("which", sorted(CASES))
@settings(max_examples=20)
@given(data=st.data())
def test_compiled_matches_numpy_and_reference(which, data):
    task, kwargs = data.draw(sim_configs(**CASES[which]))
    fast = engine.simulate(task, record_positions="all", backend="numba", **kwargs)
    portable = engine.simulate(task, record_positions="all", backend="numpy", **kwargs)
    oracle = reference.simulate(task, record_positions="all", **kwargs)
    assert fast.config["backend"] == "numba" and portable.config["backend"] == "numpy"
    _same_result(fast, oracle)
    _same_result(fast, portable, exact=_bit_identical_expected(task, kwargs))
    assert {k: v for k, v in fast.config.items() if k != "backend"} == \
        {k: v for k, v in portable.config.items() if k != "backend"}


@settings(max_examples=30)
@given(sim_configs(max_iters=30, max_runs=4), st.integers(1, 3), st.integers(1, 7), st.integers(1, 3))
def test_run_does_not_depend_on_batch_blocks_step_chunks_or_lanes(case, block, chunk, lanes):
    task, kwargs = case
    kwargs = {**kwargs, "backend": "numba"}
    full = engine.simulate(task, record_positions="all", **kwargs)
    alone = engine.simulate(task, record_positions="all", **{**kwargs, "runs": 1})
    for name in ("cost", "positions", "ahat"):
        assert np.array_equal(getattr(full, name)[:1], getattr(alone, name), equal_nan=True), name
    old = compiled.STATE_ELEMENTS, compiled.PROGRESS_STEPS, compiled.LANES
    try:
        # blocks of `block` runs, a kernel call every `chunk` steps (what a progress bar does),
        # and groups of `lanes` runs advanced side by side
        compiled.STATE_ELEMENTS, compiled.PROGRESS_STEPS = block * task.N * task.n, chunk
        compiled.LANES = lanes
        from bcast.sim.config import make_config

        cfg = make_config(task, record_positions="all", **kwargs)
        seams = compiled.run_config(cfg, bar=_SilentBar())
    finally:
        compiled.STATE_ELEMENTS, compiled.PROGRESS_STEPS, compiled.LANES = old
    _same_result(full, seams, exact=True)


class _SilentBar:
    def __init__(self):
        self.calls = []

    def update(self, done):
        self.calls.append(done)


def test_progress_bar_is_drawn_and_changes_nothing(capsys):
    task = make_task("consensus")
    kw = dict(runs=3, iters=2000, seed=1, threshold=5.0, backend="numba")
    quiet = engine.simulate(task, **kw)
    shown = engine.simulate(task, progress=True, **kw)
    _same_result(quiet, shown, exact=True)
    bar = _SilentBar()
    from bcast.sim.config import make_config

    compiled.run_config(make_config(task, **kw), bar=bar)
    assert len(bar.calls) > 2 and bar.calls == sorted(bar.calls) and bar.calls[-1] == 3 * 2001


def test_divergence_freezes_the_run_in_the_compiled_backend():
    task = make_task("role-assignment")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = engine.simulate(task, controller="standard", gains=paper_gains(**TABLE1_GAINS), runs=3,
                              iters=100, seed=0, record_positions="all", backend="numba")
    assert res.config["backend"] == "numba" and res.diverged.all()
    for r in range(3):
        k = res.divergence_step[r]
        assert np.isfinite(res.cost[r, :k]).all() and np.isnan(res.cost[r, k + 1:]).all()
        assert np.isnan(res.positions[r, k + 1:]).all() and np.isnan(res.ahat[r, k // 2:]).all()
        np.testing.assert_array_equal(res.final_positions[r], res.positions[r, k])
    # a bound hit by some runs only: the others go on, as in the numpy backend
    kw = dict(controller="standard", gains=paper_gains(**CONSENSUS_GAINS), runs=6, iters=200, seed=3,
              record_positions="all")
    free = engine.simulate(make_task("consensus"), backend="numba", **kw)
    bound = float(np.median(np.abs(free.positions).max(axis=(1, 2, 3))))
    fast = engine.simulate(make_task("consensus"), bound=bound, backend="numba", **kw)
    portable = engine.simulate(make_task("consensus"), bound=bound, backend="numpy", **kw)
    assert fast.diverged.any() and not fast.diverged.all()
    _same_result(fast, portable)


def test_einsum_emulation_holds_on_this_machine():
    """Where this fails, numpy's einsum changed its order here: the backends then agree to the tolerance only."""
    assert EINSUM_EMULATED


def test_kernel_registries_cover_every_registered_component():
    """A new controller, limit, feedback, perturbation or built-in task needs a kernel entry
    (or the numba backend refuses it, and auto falls back to numpy); the numba-free names of
    bcast.sim.kernels and the lowering tables of bcast.sim.compiled are the same."""
    assert set(CONTROLLERS.names) == set(compiled.KERNEL_CONTROLLERS) == set(kernels.CONTROLLERS)
    assert set(LIMITS.names) == set(compiled.KERNEL_LIMITS) == set(kernels.STEP_LIMITS) - {"none"}
    assert set(kernels.STEP_LIMITS) == set(compiled.KERNEL_STEP_LIMITS)
    assert set(FEEDBACKS.names) == set(compiled.KERNEL_FEEDBACKS) == set(kernels.FEEDBACKS)
    assert set(PERTURBATION_NAMES) == set(compiled.KERNEL_PERTURBATIONS) == set(kernels.LAWS)
    assert set(TASK_NAMES) == set(compiled.KERNEL_COSTS) == set(kernels.COSTS) - {EXPRESSION_TASK}
    assert set(kernels.COSTS.values()) == set(compiled.LANE_COSTS)


def _spec_pieces(spec):
    """The names of the pieces a specialised kernel was built from (its own globals)."""
    namespace = compiled._specialised(spec).py_func.__globals__
    return {name: getattr(namespace[name], "__name__", namespace[name]) for name in ("LANE_COST", "SIGNS", "FEEDBACK",
                                                                                     "NOISE")}


def test_a_kernel_holds_only_the_pieces_its_spec_uses():
    """Specialisation: a default consensus kernel is built from consensus's cost, the Bernoulli signs
    and the identity feedback only (never role assignment's cost or the quantised feedback); each
    spec is its own function (and numba cache entry) by name; 16 kernels in all."""
    spec = kernels.KernelSpec("consensus", "bernoulli", "identity")
    assert _spec_pieces(spec) == {"LANE_COST": "_consensus_piece", "SIGNS": True, "FEEDBACK": "_identity_piece",
                                  "NOISE": False}
    other = _spec_pieces(kernels.KernelSpec("role-assignment", "any-law", "any-feedback"))
    assert other == {"LANE_COST": "_role_assignment_piece", "SIGNS": False, "FEEDBACK": "_any_feedback_piece",
                     "NOISE": True}
    every = kernels.warmup_specs(everything=True)
    assert len({s.name for s in every}) == len(every) == 16
    assert kernels.warmup_specs() == [kernels.KernelSpec(cost, "bernoulli", "identity")
                                      for cost in ("consensus", "role-assignment", "formation", "pointer")]


def test_every_configuration_runs_on_the_kernel_of_its_spec():
    task = make_task("role-assignment-as-printed")
    from bcast.sim.config import make_config

    cfg = make_config(task, controller="modified", limit="euclidean", perturbation="uniform", feedback="quantize",
                      q=0.5, iters=20, backend="numba")
    assert compiled.spec_of(cfg) == kernels.KernelSpec("role-assignment", "any-law", "any-feedback")
    result = engine.simulate(task, controller="modified", limit="euclidean", perturbation="uniform",
                             feedback="quantize", q=0.5, iters=20, backend="numba")
    assert compiled.spec_of(cfg) in compiled.compiled_specs() and result.config["backend"] == "numba"


def test_auto_decides_by_cost_and_says_so(monkeypatch):
    """auto rents numpy while that is cheaper than the kernel's one-time price here (compiling it,
    loading numba), then buys the kernel; the results are the same bits either way, and the
    choice is in the config."""
    task = make_task("consensus", N=2, n=2)
    from bcast.sim.config import make_config

    spec = kernels.KernelSpec("consensus", "bernoulli", "identity")
    monkeypatch.setattr(engine, "_SPENT", {})
    monkeypatch.setattr(engine, "_cached", lambda s: False)
    monkeypatch.setattr(kernels, "compile_estimate", lambda s: kernels.CompileEstimate(2.0, "as planted"))
    small = make_config(task, runs=2, iters=400, seed=4)
    choice = engine.choose_backend(small)
    assert choice.backend == "numpy" and "not in numba's cache" in choice.note and "about 2 s as planted" in choice.note
    large = make_config(task, runs=20000, iters=4000, seed=4, record_cost=False, record_ahat=False)
    assert engine.numpy_seconds(large) > 2.0 and engine.choose_backend(large) == ("numba", None, spec,
                                                                                   kernels.CompileEstimate(2.0, "as planted"))
    # many small requests: numpy until what they cost adds up to the price, then the kernel
    backends = [engine.choose_backend(small).backend for _ in range(400)]
    assert backends[0] == "numpy" and backends[-1] == "numba" and sorted(backends, reverse=True) == backends
    assert sum(engine.numpy_seconds(small) for b in backends if b == "numpy") < 2.0 + engine.NUMBA_LOAD_SECONDS
    # the log feedback, where the backends differ by an ulp at times: never numpy by cost
    logged = make_config(task, runs=2, iters=400, feedback="log")
    assert engine.choose_backend(logged).backend == "numba"
    monkeypatch.setattr(engine, "_SPENT", {})
    by_cost = engine.simulate(task, runs=3, iters=400, seed=4, threshold=1.0)
    assert by_cost.config["backend"] == "numpy" and "by cost" in by_cost.config["backend_note"]
    forced = engine.simulate(task, runs=3, iters=400, seed=4, threshold=1.0, backend="numba")
    _same_result(by_cost, forced, exact=True)


def test_auto_never_picks_by_cost_where_a_user_cost_is_not_bit_identical(monkeypatch):
    """A user expression calling exp, log, ... or a power numpy leaves to pow: numpy and numba differ
    by an ulp at times, so auto runs numba whatever the cost, and the same seed gives the same bits
    as backend='numba'; an expression of correctly rounded operations is still chosen by cost."""
    from bcast.sim.config import make_config

    monkeypatch.setattr(engine, "_SPENT", {})
    monkeypatch.setattr(engine, "_cached", lambda s: False)
    monkeypatch.setattr(kernels, "compile_estimate", lambda s: kernels.CompileEstimate(50.0, "as planted"))
    x0 = np.array([[0.5, -1.0], [2.0, 1.5]])
    for text in ("exp(-(x_1_1 - 1)**2) + (x_1_2 + 1)**2 + (x_2_1 - 2)**2 + log(1 + x_2_2**2)",
                 "(x_1_1 - 1)**4 + (x_1_2 + 1)**2 + (x_2_1 - 2)**2 + x_2_2**2"):
        task = task_from_expression(text, N=2, n=2, x0=x0)
        choice = engine.choose_backend(make_config(task, runs=2, iters=50, seed=3))
        assert choice.backend == "numba", (text, choice)
        auto = engine.simulate(task, runs=3, iters=50, seed=3, record_positions="all")
        forced = engine.simulate(task, runs=3, iters=50, seed=3, record_positions="all", backend="numba")
        assert auto.config["backend"] == "numba"
        _same_result(auto, forced, exact=True)
    plain = task_from_expression("(x_1_1 - 1)**2 + (x_1_2 + 1)**2 + Abs(x_2_1 - 2) + x_2_2**2/(1 + x_1_1**2)",
                                 N=2, n=2, x0=x0)
    choice = engine.choose_backend(make_config(plain, runs=2, iters=50, seed=3))
    assert choice.backend == "numpy" and "by cost" in choice.note


def test_a_kernel_compiled_elsewhere_is_waited_for_or_rented_around(monkeypatch):
    task = make_task("consensus", N=2, n=2)
    from bcast.sim.config import make_config

    spec = kernels.KernelSpec("consensus", "bernoulli", "identity")
    monkeypatch.setattr(engine, "_SPENT", {})
    monkeypatch.setattr(engine, "_PENDING", {})
    cached = [False]
    monkeypatch.setattr(engine, "_cached", lambda s: cached[0])
    pending = engine.compiling_elsewhere(spec, 5.0)
    choice = engine.choose_backend(make_config(task, runs=2, iters=100))
    assert choice.backend == "numpy" and "another process is compiling" in choice.note
    import threading

    def finish():
        cached[0] = True
        pending.done()

    timer = threading.Timer(0.2, finish)
    timer.start()
    big = make_config(task, runs=50000, iters=4000, record_cost=False, record_ahat=False)
    assert engine.numpy_seconds(big) > 5.0
    choice = engine.choose_backend(big)  # waits, then loads
    assert choice.backend == "numba" and choice.compile is None and cached[0]


def test_the_cache_is_read_as_numba_reads_it(tmp_path, monkeypatch):
    """is_cached: numba's index for the spec, naming this numba and the source's SHA-256; any other
    index (an older source, another numba) is no cache; found without importing numba."""
    import hashlib
    import pickle

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    spec = kernels.KernelSpec("formation", "any-law", "any-feedback")
    assert kernels.is_cached(spec) is False
    directory = kernels.cache_dir()
    assert directory.startswith(str(tmp_path))
    os.makedirs(directory)
    index = os.path.join(directory, f"compiled.{spec.name}-1.py{sys.version_info[0]}{sys.version_info[1]}.nbi")
    source = os.path.join(os.path.dirname(kernels.__file__), "compiled.py")
    with open(source, "rb") as handle:
        stamp = hashlib.sha256(handle.read()).digest()

    def write(version, stamp):
        with open(index, "wb") as handle:
            pickle.dump(version, handle)
            handle.write(pickle.dumps((stamp, {})))

    import numba

    write(numba.__version__, stamp)
    assert kernels.is_cached(spec) is True
    write(numba.__version__, hashlib.sha256(b"an older compiled.py").digest())
    assert kernels.is_cached(spec) is False
    write("0.1", stamp)
    assert kernels.is_cached(spec) is False
    assert kernels.is_cached(kernels.KernelSpec("consensus", "any-law", "any-feedback")) is False


def test_compile_times_measured_here_make_the_estimate(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    spec = kernels.KernelSpec("consensus", "any-law", "any-feedback")
    other = kernels.KernelSpec("formation", "any-law", "identity")
    assert kernels.compile_estimate(spec) == (kernels.REFERENCE_COMPILE_SECONDS, "as on the 2-core reference machine")
    kernels.record_compile(other, 2.5)
    assert kernels.compile_estimate(spec) == (2.5, "as kernels compiled here took")
    kernels.record_compile(spec, 3.25)
    assert kernels.compile_estimate(spec) == (3.25, "as its last compile here took")
    assert kernels.compile_estimate(spec).text() == "about 3 s as its last compile here took"


def test_a_component_without_kernel_falls_back_or_is_refused():
    class Custom:
        name = "bernoulli"  # same name, not the registered law: no kernel
        params = {}

        def sample(self, rng, shape):
            return np.ones(shape)

    task = make_task("consensus", N=2, n=2)
    result = engine.simulate(task, iters=4, perturbation=Custom())
    assert result.config["backend"] == "numpy" and "no compiled kernel" in result.config["backend_note"]
    with pytest.raises(InputError) as info:
        engine.simulate(task, iters=4, perturbation=Custom(), backend="numba")
    assert "no compiled kernel" in str(info.value) and "\n" not in str(info.value)


def test_bad_backend_is_an_input_error():
    with pytest.raises(InputError) as info:
        engine.simulate(make_task("consensus", N=2, n=2), iters=4, backend="gpu")
    assert "auto, numba, numpy" in str(info.value)
    with pytest.raises(InputError):
        reference.simulate(make_task("consensus", N=2, n=2), iters=4, backend="numba")


def test_without_numba_everything_runs_on_numpy(monkeypatch):
    """numba that cannot be imported: auto runs numpy (and says why), backend numba is a one-line InputError."""
    import bcast.sim

    # numba itself stays loaded (unloading a compiler segfaults); only a fresh import of it fails
    for name in ("bcast.sim.compiled",):
        monkeypatch.delitem(sys.modules, name)
        monkeypatch.delattr(bcast.sim, name.rsplit(".", 1)[1])
    monkeypatch.setitem(sys.modules, "numba", None)  # import numba -> ImportError
    task = make_task("consensus", N=2, n=2)
    result = engine.simulate(task, iters=10, threshold=1.0)
    assert result.config["backend"] == "numpy"
    assert "numba cannot be imported" in result.config["backend_note"]
    with pytest.raises(InputError) as info:
        engine.simulate(task, iters=10, backend="numba")
    message = str(info.value)
    assert "numba cannot be imported" in message and "\n" not in message


def test_cli_backend_numba_without_numba_is_one_line_exit_2():
    code = ("import sys; sys.modules['numba'] = None; from bcast.cli import main; "
            "sys.exit(main(['simulate', '--task', 'consensus', '--iters', '10', '--backend', 'numba', '--json']))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "numba cannot be imported" in lines[0]
    code = code.replace("'--backend', 'numba', ", "")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert '"backend": "numpy"' in done.stdout


def test_simulations_from_several_threads_agree_with_one_at_a_time():
    """A thread pool of simulations (a sweep) is safe: kernel launches are serialised."""
    from concurrent.futures import ThreadPoolExecutor

    task = make_task("consensus")
    kw = dict(runs=20, iters=300, threshold=5.0, backend="numba")
    alone = [engine.simulate(task, seed=s, **kw) for s in range(4)]
    with ThreadPoolExecutor(4) as pool:
        together = list(pool.map(lambda s: engine.simulate(task, seed=s, **kw), range(4)))
    for a, b in zip(alone, together):
        _same_result(a, b, exact=True)


_COLD_PROBE = """
import json, sys
from bcast.sim import engine, kernels
from bcast.theory.tasks import make_task
spec = kernels.KernelSpec("formation", "bernoulli", "identity")
before = kernels.is_cached(spec)
small = engine.simulate(make_task("formation"), runs=2, iters=50)
print("---", file=sys.stderr, flush=True)
forced = engine.simulate(make_task("formation"), runs=2, iters=50, backend="numba")
print(json.dumps({"before": before, "after": kernels.is_cached(spec), "small": small.config["backend"],
                  "note": small.config.get("backend_note"), "forced": forced.config["backend"],
                  "estimate": list(kernels.compile_estimate(spec))}))
"""


def test_a_cold_cache_a_true_notice_and_a_measured_estimate(tmp_path):
    """With an empty numba cache, off a terminal: a small request runs on numpy (the note says why);
    a kernel that compiles says so first, in one line on stderr with its estimate; the compile's
    time is kept for the next estimate, and the kernel is cached afterwards."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    done = subprocess.run([sys.executable, "-c", _COLD_PROBE], capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["before"] is False and report["after"] is True
    assert report["small"] == "numpy" and "not in numba's cache" in report["note"]
    assert report["forced"] == "numba" and report["estimate"][1] == "as its last compile here took"
    quiet, notice = done.stderr.split("---\n")
    assert quiet == ""
    lines = notice.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bcast: compiling the numba kernel for formation, bernoulli, identity")
    assert "as on the 2-core reference machine" in lines[0]
    again = subprocess.run([sys.executable, "-c", _COLD_PROBE], capture_output=True, text=True, env=env)
    assert again.returncode == 0 and again.stderr == "---\n", again.stderr
