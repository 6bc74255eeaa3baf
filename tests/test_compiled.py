"""The compiled (numba) backend against the numpy backend and the reference, on every registered component."""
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
from bcast.theory.tasks import TASK_NAMES, make_task, task_from_expression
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
    # feedback is not: numpy's vectorised log and libm's (the kernel's) differ by an ulp at times.
    return (task.name != "consensus" or EINSUM_EMULATED) and kwargs.get("feedback") != "log"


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
    (or the numba backend refuses it, and auto falls back to numpy)."""
    assert set(CONTROLLERS.names) == set(compiled.KERNEL_CONTROLLERS)
    assert set(LIMITS.names) == set(compiled.KERNEL_LIMITS)
    assert set(FEEDBACKS.names) == set(compiled.KERNEL_FEEDBACKS)
    assert set(PERTURBATION_NAMES) == set(compiled.KERNEL_PERTURBATIONS)
    assert set(TASK_NAMES) == set(compiled.KERNEL_COSTS)


def test_auto_uses_numba_and_says_so():
    task = make_task("consensus", N=2, n=2)
    assert engine.simulate(task, iters=4).config["backend"] == "numba"
    assert engine.simulate(task, iters=4, backend="numpy").config["backend"] == "numpy"
    expression = task_from_expression("(x_1_1 - 1)**2 + x_1_2**2", N=1, n=2)
    assert engine.simulate(expression, iters=4).config["backend"] == "numba"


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


def test_a_cold_kernel_cache_is_detected_for_the_terminal_note(tmp_path, monkeypatch):
    """The first import compiles for about 20 s: a terminal is told (engine.COMPILING_NOTE), once."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert engine._kernel_cache_missing()
    index = tmp_path / "work" / "main" / "sim" / "compiled.advance-1051.py311.nbi"
    index.parent.mkdir(parents=True)
    index.write_bytes(b"")
    assert not engine._kernel_cache_missing()


def test_no_compiling_note_once_the_kernels_are_imported(monkeypatch, capsys):
    class Terminal:
        def isatty(self):
            return True

        def write(self, text):
            raise AssertionError(f"unexpected note {text!r}")

        def flush(self):
            pass

    monkeypatch.setattr(engine, "_kernel_cache_missing", lambda: True)
    monkeypatch.setattr("sys.stderr", Terminal())
    assert engine.compiled_backend()[0] is compiled  # already imported: nothing to compile, no note
