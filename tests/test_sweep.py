"""bcast sweep (issue 13): grids, cells, streams, chunks, the store, executors, outputs, bad input."""
import json
import os
import signal
import subprocess
import sys
import time
from fractions import Fraction

import numpy as np
import pytest

from bcast import cli
from bcast.errors import InputError
from bcast.sim import stats
from bcast.sim.config import make_config
from bcast.sim.engine import run_config
from bcast.sim.sweep import ChunkStore, chunk_key, make_sweep, plan_chunks, run_sweep
from bcast.sim.sweep_figures import check_heatmap, choose_axes, heatmap
from bcast.sim.sweep_grid import decimal_text, parse_grid
from bcast.theory.gains import paper_gains
from bcast.theory.tasks import make_task

SMALL = make_task("consensus", N=2, n=1)  # robots at 90 and 10, targets 70 and 30


def small_sweep(**overrides):
    keywords = dict(grid="ap=0.6:1.0:3,cp=0.1|0.45", fixed="a0=2,av=10,c0=0.5", runs=8, iters=200, threshold=1.0)
    keywords.update(overrides)
    return make_sweep(SMALL, **keywords)


def same_arrays(a, b):
    return all(np.array_equal(a.arrays[k], b.arrays[k]) for k in a.arrays)


# ---------------------------------------------------------------- grid and cells


def test_ranges_are_exact_decimals_with_both_ends():
    (axis,) = parse_grid("cp=0.05:0.4:8")
    assert axis.values == tuple(Fraction(5 * i + 5, 100) for i in range(8))
    assert axis.labels[0] == "0.05" and axis.labels[-1] == "0.4"
    (thirds,) = parse_grid("ap=0:1:4")
    assert thirds.labels == ("0", "0.333333333333", "0.666666666667", "1")  # 12 significant digits, shown as used


def test_cells_are_numbered_in_the_canonical_order_whatever_the_written_order():
    one = small_sweep(grid="ap=0.6|0.8,cp=0.1|0.2,e=0.5|1")
    two = small_sweep(grid="e=0.5|1,cp=0.1|0.2,ap=0.6|0.8")
    assert [c.coords for c in one.cells] == [c.coords for c in two.cells]
    # e (a controller keyword) is slower than ap, ap slower than cp; the last axis varies fastest
    assert [dict(c.coords)["e"] for c in one.cells[:4]] == ["0.5"] * 4
    assert [(dict(c.coords)["ap"], dict(c.coords)["cp"]) for c in one.cells[:4]] == [
        ("0.6", "0.1"), ("0.6", "0.2"), ("0.8", "0.1"), ("0.8", "0.2")]
    assert [c.index for c in one.cells] == list(range(8))


def test_unswept_gains_come_from_fixed_then_from_the_task():
    spec = small_sweep(grid="ap=0.7|0.8", fixed="a0=3")
    cell = spec.cells[0].gain_dict()
    assert cell["a0"] == 3 and cell["ap"] == Fraction("0.7")
    assert (cell["av"], cell["c0"], cell["cp"]) == (450, Fraction("0.26"), Fraction("0.16"))  # the paper's consensus
    assert any("task's own gains" in note for note in spec.notes)


@pytest.mark.parametrize("text, fragment", [
    ("ap=0.6:1.0", "START:STOP:COUNT"),
    ("ap=1.0:0.6:5", "empty range"),
    ("ap=0.6:1.0:0", "empty range"),
    ("ap=", "no values"),
    ("zz=1|2", "unknown key 'zz'"),
    ("a0=-1|2", "a0 must be > 0"),
    ("cp=-0.1|0.2", "cp must be >= 0"),
    ("e=0|1", "e must be > 0"),
    ("controller=foo", "unknown controller"),
    ("ap=0.5|0.5", "twice"),
    ("ap=0.6:1:100000", "limit 10000"),
    ("ap=0.6|0.7,ap=0.8", "given twice"),
    ("controller=modified:standard:2", "list"),
    ("ap=0.6:1.0:x", "whole number"),
])
def test_bad_grids_are_one_line_input_errors(capsys, text, fragment):
    assert cli.main(["sweep", "--task", "consensus", "--grid", text, "--runs", "2", "--iters", "4"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("bcast: error: ") and err.count("\n") == 1
    assert fragment in err


@pytest.mark.parametrize("argv, fragment", [
    (["--grid", ""], "empty"),
    (["--fixed", "e=1"], "--e"),
    (["--fixed", "ap=1", "--grid", "ap=0.6|0.7"], "both --grid and --fixed"),
    (["--grid", "e=0.5|1", "--e", "1"], "both a --grid axis and --e"),
    (["--grid", "e=0.5|1,controller=standard|modified"], "used only by the modified controller"),
    (["--grid", "ap=0.6:1:10000,cp=0:0.5:10000"], "limit is 100,000 cells"),
    (["--grid", "ap=0.6:1:100", "--runs", "1000000"], "limit is 10,000,000 runs"),
    (["--grid", "ap=0.6:1:1000", "--runs", "1000", "--iters", "100000000"], "core-hours"),
    (["--grid", "ap=0.6:1:1000", "--runs", "1000", "--chunk-runs", "1"], "limit 200,000"),
    (["--gain-sets", "/no/such/file.json"], "cannot read"),
    (["--heatmap", "ap,cp"], "need out (--out)"),
    (["--scheduler", "tcp://127.0.0.1:1"], "cannot reach the Dask scheduler"),
    (["--scheduler", "nosuch:://x"], "not a Dask scheduler address"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "not allowed with"),
])
def test_bad_sweep_options_are_one_line_input_errors(capsys, argv, fragment):
    pytest.importorskip("distributed")
    assert cli.main(["sweep", "--task", "consensus", "--runs", "2", "--iters", "4", *argv]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and fragment in err, err


def test_unusable_out_and_cache_are_refused_before_running(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for argv in (["--out", str(blocker / "x")], ["--cache", str(blocker)], ["--out", str(blocker)]):
        assert cli.main(["sweep", "--task", "consensus", "--runs", "2", "--iters", "4", *argv]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "not a directory" in err


def test_gain_set_files_json_and_csv(tmp_path):
    rows = [{"name": "paper", "a0": 2.2, "av": 450, "ap": "0.95", "c0": 0.26, "cp": 0.16},
            {"name": "fast", "a0": 2, "av": 10, "ap": 0.7, "c0": 0.5, "cp": 0.1}]
    (tmp_path / "sets.json").write_text(json.dumps(rows))
    (tmp_path / "sets.csv").write_text("name,a0,av,ap,c0,cp\npaper,2.2,450,0.95,0.26,0.16\nfast,2,10,0.7,0.5,0.1\n")
    one = make_sweep(SMALL, gain_sets=str(tmp_path / "sets.json"), runs=6, iters=100, threshold=1.0)
    two = make_sweep(SMALL, gain_sets=str(tmp_path / "sets.csv"), runs=6, iters=100, threshold=1.0)
    assert [c.gains for c in one.cells] == [c.gains for c in two.cells]
    assert [dict(c.coords)["gains"] for c in one.cells] == ["paper", "fast"]
    (tmp_path / "bad.csv").write_text("a0,zz\n1,2\n")
    with pytest.raises(InputError, match="unknown key 'zz'"):
        make_sweep(SMALL, gain_sets=str(tmp_path / "bad.csv"))
    (tmp_path / "short.csv").write_text("a0,ap\n1\n")
    with pytest.raises(InputError, match="line 2"):
        make_sweep(SMALL, gain_sets=str(tmp_path / "short.csv"))


# ---------------------------------------------------------------- streams, chunks, executors


def test_cell_c_run_r_is_the_engine_run_with_stream_key_c():
    spec = small_sweep()
    result = run_sweep(spec)
    for c, r in ((0, 0), (3, 5), (5, 7)):
        cell = spec.cells[c]
        cfg = make_config(SMALL, gains=paper_gains(*cell.gains), runs=1, iters=spec.iters, threshold=1.0,
                          stream_key=(c,), first_run=r)
        alone = run_config(cfg)
        assert result.arrays["convergence_time"][c, r] == alone.convergence_time[0]
        assert result.arrays["final_cost"][c, r] == alone.final_cost[0]  # bit for bit


def test_results_do_not_depend_on_the_chunking():
    whole = run_sweep(small_sweep())
    pieces = small_sweep(chunk_runs=3)
    assert len(pieces.chunks) > len(whole.spec.chunks)
    assert same_arrays(whole, run_sweep(pieces))
    assert whole.csv_text() == run_sweep(pieces).csv_text()


def test_chunk_rule_aims_at_the_target_and_groups_cheap_cells():
    task = make_task("consensus")  # N*n = 12
    chunks = plan_chunks(task, n_cells=4, runs=2000, iters=4000)
    assert all(0.1 <= c.seconds <= 1.0 for c in chunks)
    assert {c.cell_stop - c.cell_start for c in chunks} == {1}
    cheap = plan_chunks(task, n_cells=100, runs=5, iters=100)
    assert max(c.cell_stop - c.cell_start for c in cheap) > 1 and all(c.seconds <= 1.0 for c in cheap)
    covered = sorted((c.cell_start, c.run_start) for c in chunks)
    assert covered[0] == (0, 0) and sum((c.cell_stop - c.cell_start) * (c.run_stop - c.run_start)
                                        for c in chunks) == 4 * 2000


def test_local_processes_and_dask_with_one_and_two_workers_are_bit_identical():
    """processes=False: a LocalCluster of threads starts in well under a second, processes take several
    (tests/test_sweep.py::test_dask_process_workers_are_bit_identical runs them with --run-slow)."""
    distributed = pytest.importorskip("distributed")
    spec = small_sweep(chunk_runs=3)
    local = run_sweep(spec)
    pool = run_sweep(spec, workers=2)
    assert same_arrays(local, pool) and local.csv_text() == pool.csv_text()
    for workers in (1, 2):
        with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=False,
                                      dashboard_address=None) as cluster, distributed.Client(cluster) as client:
            remote = run_sweep(spec, client=client)
        assert remote.execution["executor"] == "dask"
        assert same_arrays(local, remote) and local.csv_text() == remote.csv_text()


@pytest.mark.slow
def test_dask_process_workers_are_bit_identical(tmp_path):
    pytest.importorskip("distributed")
    script = tmp_path / "run.py"
    script.write_text(
        "import distributed, numpy as np\n"
        "from bcast.theory.tasks import make_task\n"
        "from bcast.sim.sweep import make_sweep, run_sweep\n"
        "if __name__ == '__main__':\n"
        "    spec = make_sweep(make_task('consensus', N=2, n=1), grid='ap=0.6:1.0:3,cp=0.1|0.45',\n"
        "                      fixed='a0=2,av=10,c0=0.5', runs=8, iters=200, threshold=1.0, chunk_runs=3)\n"
        "    local = run_sweep(spec)\n"
        "    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as c, "
        "distributed.Client(c) as client:\n"
        "        remote = run_sweep(spec, client=client)\n"
        "    print(local.csv_text() == remote.csv_text())\n")
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert done.stdout.strip().endswith("True"), done.stderr[-2000:]


def test_sweep_cli_on_a_dask_scheduler_matches_the_local_run(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    argv = ["sweep", "--task", "consensus", "--N", "2", "--n", "1", "--grid", "ap=0.6|0.9,cp=0.1|0.45",
            "--fixed", "a0=2,av=10,c0=0.5", "--runs", "6", "--iters", "150", "--threshold", "1", "--csv"]
    assert cli.main(argv) == 0
    local = capsys.readouterr().out
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        assert cli.main([*argv, "--scheduler", cluster.scheduler_address]) == 0
    assert capsys.readouterr().out == local


# ---------------------------------------------------------------- the store and resuming


def test_chunk_keys_cover_every_input():
    base = small_sweep()
    key = chunk_key(base, base.chunks[0])[0]
    assert chunk_key(small_sweep(), small_sweep().chunks[0])[0] == key
    for change in (dict(seed=1), dict(iters=201), dict(threshold=2.0), dict(fixed="a0=2.5,av=10,c0=0.5"),
                   dict(e=0.5), dict(perturbation="segmented-uniform"), dict(bound=1e6)):
        other = small_sweep(**change)
        assert chunk_key(other, other.chunks[0])[0] != key, change
    moved = make_sweep(make_task("consensus", N=2, n=1, x0=[[80.0], [10.0]]), grid="ap=0.6:1.0:3,cp=0.1|0.45",
                       fixed="a0=2,av=10,c0=0.5", runs=8, iters=200, threshold=1.0)
    assert chunk_key(moved, moved.chunks[0])[0] != key


def test_a_damaged_or_foreign_chunk_file_is_recomputed(tmp_path):
    spec = small_sweep(chunk_runs=4)
    store = ChunkStore(tmp_path)
    first = run_sweep(spec, store=store)
    key, text = chunk_key(spec, spec.chunks[0])
    with open(store.path(key), "wb") as handle:
        handle.write(b"not a zip file")
    other_key, other_text = chunk_key(spec, spec.chunks[1])
    store.put(other_key, "some other key text", store.get(other_key, other_text))
    again = run_sweep(spec, store=store)
    assert again.execution["computed"] == 2 and again.execution["from_store"] == len(spec.chunks) - 2
    assert same_arrays(first, again)


def test_an_interrupted_sweep_resumes_with_only_the_missing_chunks(tmp_path):
    """SIGKILL a sweep subprocess once some chunks are stored; the re-run computes the rest only
    and writes exactly what an uninterrupted run writes."""
    argv = ["sweep", "--task", "consensus", "--grid", "ap=0.6|0.8|1,cp=0.1|0.2", "--fixed", "a0=2.2,av=450,c0=0.26",
            "--runs", "20", "--chunk-runs", "5", "--iters", "1000", "--threshold", "5", "--quiet"]
    out = tmp_path / "killed"
    store = ChunkStore(out / "chunks")
    total = 6 * 4
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.Popen([sys.executable, "-m", "bcast", *argv, "--out", str(out)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while (not os.path.isdir(store.root) or store.count() < 3) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    stored = store.count()
    assert 3 <= stored < total, f"the sweep was not interrupted midway ({stored} of {total} chunks stored)"
    assert not (out / "sweep.csv").exists()
    done = subprocess.run([sys.executable, "-m", "bcast", *argv, "--out", str(out), "--json"], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    execution = json.loads(done.stdout)["execution"]
    assert execution["from_store"] == stored and execution["computed"] == total - stored
    fresh = tmp_path / "fresh"
    assert cli.main([*argv, "--out", str(fresh)]) == 0
    assert (out / "sweep.csv").read_bytes() == (fresh / "sweep.csv").read_bytes()
    resumed, clean = (json.loads((d / "sweep.json").read_text()) for d in (out, fresh))
    resumed.pop("execution"), clean.pop("execution")
    assert resumed == clean


# ---------------------------------------------------------------- the table, C4 and the statistics


def test_c4_verdict_and_exact_margin_per_cell():
    spec = make_sweep(SMALL, grid="ap=0.95|1.55,cp=0.45|0.16", fixed="a0=2,av=10,c0=0.5", runs=6, iters=50,
                      threshold=1.0)
    rows = {(decimal_text(r["ap"]), decimal_text(r["cp"])): r for r in run_sweep(spec).rows()}
    assert rows[("0.95", "0.45")]["c4"] == "fails" and rows[("0.95", "0.45")]["c4_margin"] == 0  # exactly 1: fails
    assert rows[("0.95", "0.45")]["c4_failing"] == "sum_a_over_c_sq_converges"
    assert rows[("0.95", "0.16")]["c4"] == "holds" and rows[("0.95", "0.16")]["c4_margin"] == Fraction("0.58")
    assert rows[("1.55", "0.16")]["c4"] == "fails" and "sum_a_diverges" in rows[("1.55", "0.16")]["c4_failing"]


def test_cell_figures_match_the_runs():
    result = run_sweep(small_sweep())
    row = result.rows()[0]
    times = result.arrays["convergence_time"][0]
    done = np.sort(times[times >= 0])
    assert row["runs"] == 8 and row["converged"] == done.size
    assert row["median_time"] == float(np.median(done))
    lo, hi = stats.median_interval(done)
    assert (row["median_lo"], row["median_hi"]) == (lo, hi) == (done[0], done[-1])  # n = 8: l = 1
    assert row["mean_time"] == pytest.approx(done.mean())


@pytest.mark.parametrize("n", [6, 7, 10, 20, 51, 100, 1000, 2500])
def test_median_interval_rank_is_the_largest_with_95_percent_coverage(n):
    from scipy.stats import binom

    l = stats.median_rank(n)
    assert 1 - 2 * binom.cdf(l - 1, n, 0.5) >= 0.95
    assert 1 - 2 * binom.cdf(l, n, 0.5) < 0.95


def test_interval_edges():
    assert stats.median_rank(5) is None and stats.median_interval([1, 2, 3, 4, 5]) is None
    assert stats.mean_interval([3.0]) is None
    assert stats.proportion_interval(0, 20)[0] == 0.0 and stats.proportion_interval(20, 20)[1] == 1.0
    lo, hi = stats.proportion_interval(3, 10)
    assert lo == pytest.approx(0.0667, abs=1e-4) and hi == pytest.approx(0.6525, abs=1e-4)  # Clopper-Pearson
    assert stats.median([1.0, np.inf]) == np.inf and stats.median([]) is None


# ---------------------------------------------------------------- outputs


def test_sweep_out_writes_csv_json_and_a_heatmap(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["sweep", "--task", "consensus", "--N", "2", "--n", "1", "--grid", "ap=0.6|0.8|0.95,cp=0.1|0.45",
            "--fixed", "a0=2,av=10,c0=0.5", "--runs", "6", "--iters", "150", "--threshold", "1", "--out", str(out)]
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    assert "C4" in text and "order-statistic" in text
    assert sorted(os.listdir(out)) == ["chunks", "heatmap.png", "sweep.csv", "sweep.json"]
    header = (out / "sweep.csv").read_text().splitlines()[0].split(",")
    assert header[:2] == ["cell", "controller"] and {"c4", "c4_margin", "median_lo", "median_hi"} <= set(header)
    data = json.loads((out / "sweep.json").read_text())
    assert len(data["cells"]) == 6 and data["sweep"]["cell_order"].startswith("row-major")
    assert (out / "heatmap.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert cli.main([*argv, "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["execution"]["computed"] == 0 and again["cells"] == data["cells"]


def test_heatmap_axes_and_panel_limit(tmp_path):
    spec = small_sweep(grid="ap=0.6|0.8,cp=0.1|0.2|0.3,e=0.5|1")
    assert choose_axes(spec) == ("cp", "ap")
    with pytest.raises(InputError, match="limit 12"):
        check_heatmap(small_sweep(grid="ap=0.6|0.8,a0=1:2:4,c0=1:2:13", fixed="av=10"), "ap", "a0", "median_time")
    with pytest.raises(InputError, match="needs --threshold"):
        check_heatmap(small_sweep(threshold=None), "ap", "cp", "median_time")
    with open(tmp_path / "h.png", "wb") as handle:
        heatmap(run_sweep(spec), handle, x="cp", y="ap", metric="median_time")
    assert (tmp_path / "h.png").stat().st_size > 10_000


def test_only_sweep_and_design_with_a_scheduler_import_dask():
    code = ("import sys; from bcast import cli; "
            "cli.main(['simulate', '--task', 'consensus', '--runs', '1', '--iters', '4', '--json']); "
            "cli.main(['sweep', '--task', 'consensus', '--runs', '2', '--iters', '4', '--json']); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed', 'tqdm')))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "MPLBACKEND": "Agg"})
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "[]"


def test_a_default_that_depends_on_the_gains_follows_each_cell():
    """CDRM's c_bar defaults to c(0) = c0: per cell, not the task's."""
    spec = make_sweep(SMALL, grid="c0=0.5|2", controller="cdrm", runs=6, iters=50, threshold=1.0)
    assert [dict(options)["c_bar"] for options, _ in spec.resolved] == [0.5, 2.0]
    result = run_sweep(spec)
    for c, c0 in enumerate((0.5, 2.0)):
        cfg = make_config(SMALL, controller="cdrm", gains=paper_gains(*spec.cells[c].gains), runs=6, iters=50,
                          threshold=1.0, stream_key=(c,))
        assert cfg.c_bar == c0
        assert np.array_equal(run_config(cfg).final_cost, result.arrays["final_cost"][c])
