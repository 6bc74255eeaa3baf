"""A user's first run (issue 21): bcast warmup, kernels compiled ahead by repro and sweep."""
import json
import os
import subprocess
import sys

import pytest

from bcast.sim import engine, kernels, sweep, warmup
from bcast.theory.tasks import make_task

pytest.importorskip("numba")


def test_warmup_compiles_what_the_cache_lacks_and_says_so(tmp_path):
    """In a cold cache (an empty NUMBA_CACHE_DIR), warmup compiles the default kernels, each named
    with its time; run again, it finds them all cached; the JSON follows its schema."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    first = subprocess.run([sys.executable, "-m", "bcast.cli", "warmup", "--workers", "2", "--json"],
                           capture_output=True, text=True, env=env)
    assert first.returncode == 0, first.stderr
    report = json.loads(first.stdout)
    from bcast import schemas

    assert not list(schemas.validator("warmup").iter_errors(report))
    assert [entry["kernel"] for entry in report["kernels"]] == [spec.label for spec in kernels.warmup_specs()]
    assert report["compiled"] == 4 and not any(entry["cached"] for entry in report["kernels"])
    again = subprocess.run([sys.executable, "-m", "bcast.cli", "warmup"], capture_output=True, text=True, env=env)
    assert again.returncode == 0 and "4 kernels: 0 compiled, 4 cached already" in again.stdout
    assert again.stderr.count("cached already") == 4
    # the compiles measured there are the estimate now
    probe = "from bcast.sim import kernels; print(kernels.compile_estimate(kernels.KernelSpec('consensus', " \
            "'any-law', 'identity')).source)"
    told = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env)
    assert told.stdout.strip() == "as kernels compiled here took"


def test_a_long_sweep_compiles_its_kernels_ahead_and_a_short_one_does_not(monkeypatch):
    started = []

    class Recorded:
        def __init__(self, specs):
            started.append(list(specs))

        def close(self):
            pass

    monkeypatch.setattr(warmup, "CompileAhead", Recorded)
    monkeypatch.setattr(kernels, "is_cached", lambda spec: False)
    task = make_task("consensus", N=3, n=1)
    spec = sweep.make_sweep(task, grid="ap=0.7:0.9:2", fixed="a0=2.2,av=450,c0=0.26,cp=0.1", runs=4, iters=50,
                            threshold=5.0, controller="modified", perturbation="uniform")
    todo = [(index, None) for index in range(len(spec.chunks))]
    assert sweep.kernel_specs(spec) == [kernels.KernelSpec("consensus", "any-law", "identity")]
    assert sweep._compile_ahead(spec, todo) is None and not started  # a fraction of a second of work
    monkeypatch.setattr(kernels, "compile_estimate", lambda spec: kernels.CompileEstimate(1e-9, "as planted"))
    assert isinstance(sweep._compile_ahead(spec, todo), Recorded)
    assert started == [[kernels.KernelSpec("consensus", "any-law", "identity")]]


def test_compile_ahead_announces_and_finishes_its_kernels(monkeypatch, capsys):
    """A kernel compiled in another process is announced to the engine (and on stderr) and marked
    done when that process reports it; cached kernels start nothing."""
    spec = kernels.KernelSpec("formation", "bernoulli", "identity")
    monkeypatch.setattr(engine, "_PENDING", {})
    monkeypatch.setattr(kernels, "is_cached", lambda s: True)
    assert warmup.CompileAhead([spec]).process is None
    monkeypatch.setattr(kernels, "is_cached", lambda s: False)
    ahead = warmup.CompileAhead([spec])  # the real process: this kernel is cached on disk, so it loads fast
    try:
        assert ahead.process is not None and spec in engine._PENDING
        assert "compiling the numba kernel for formation, bernoulli, identity in another process" in \
            capsys.readouterr().err
        ahead.watcher.join(timeout=300)
        assert engine._PENDING[spec].finished()
    finally:
        ahead.close()
