"""Issue 20: results draw themselves (matplotlib Figures), in png, svg or pdf; what the figures show;
and every figure-writing verb refuses an unusable output location before it computes.
"""
import io
import json
import os
import time

import numpy as np
import pytest
from matplotlib.figure import Figure

import bcast
from bcast.cli import main
from bcast.errors import InputError
from bcast.files import check_out_dir

QUADRATIC = "(x_1_1 - 3)**2 + (x_1_2 + 1)**2 + (x_2_1 - x_1_1 - 2)**2 + (x_2_2 - x_1_2)**2"
LONG = " + ".join(f"(x_1_1 - {i})**2" for i in range(1, 30))
MAGIC = {"png": b"\x89PNG", "svg": b"<?xml", "pdf": b"%PDF"}


def _texts(fig) -> str:
    parts = [t.get_text() for t in fig.texts]
    for ax in fig.axes:
        parts += [ax.get_title(), ax.title.get_text()]
    return " ".join(parts)


@pytest.fixture(scope="module")
def quadratic():
    report = bcast.check(QUADRATIC)
    result = bcast.simulate(QUADRATIC, x0=[[0.0, 0.0], [0.05, 0.0]], runs=2, iters=300, record_positions="all")
    return report, result


def test_a_simulation_result_plots_its_cost_and_paths(quadratic):
    report, result = quadratic
    for kind in ("cost", "paths"):
        fig = result.plot(kind)
        assert isinstance(fig, Figure) and QUADRATIC[:40] in _texts(fig) and "expression" not in _texts(fig)
    with pytest.raises(InputError, match="plot kind must be one of cost, paths"):
        result.plot("heatmap")
    bare = bcast.simulate("consensus", iters=10)
    with pytest.raises(InputError, match="record_positions"):
        bare.plot("paths")


def test_a_long_expression_is_shortened_in_titles():
    result = bcast.simulate(LONG, iters=20, record_positions="all")
    title = _texts(result.plot("paths"))
    assert LONG[:40] in title and "..." in title and LONG not in title


def test_the_paths_are_drawn_on_equal_axes_with_every_start_visible(quadratic):
    _, result = quadratic
    fig = result.plot("paths")
    ax = fig.axes[0]
    assert ax.get_aspect() == 1.0
    lines = ax.get_lines()
    starts = [line for line in lines if line.get_marker() == "o"]
    paths = [line for line in lines if line.get_marker() in ("None", None, "")]
    assert len(starts) == 2 and min(s.get_zorder() for s in starts) > max(p.get_zorder() for p in paths)
    # the two starts are 0.05 apart: the later one is a larger ring around the earlier one
    assert starts[1].get_markersize() > starts[0].get_markersize()
    assert all(s.get_markerfacecolor() == "none" for s in starts)


def test_x_star_is_marked_only_when_given_and_only_when_proven(quadratic):
    report, result = quadratic
    crosses = lambda fig: [line for line in fig.axes[0].get_lines() if line.get_marker() == "X"]  # noqa: E731
    assert crosses(result.plot("paths")) == []
    marked = crosses(result.plot("paths", x_star=report))
    assert [(line.get_xdata()[0], line.get_ydata()[0]) for line in marked] == [(3.0, -1.0), (5.0, -1.0)]
    assert len(crosses(result.plot("paths", x_star=[[3, -1], [5, -1]]))) == 2
    unproven = bcast.check("role-assignment")
    assert unproven["C3"].verdict != "holds"
    task = bcast.task("role-assignment")
    role = bcast.simulate(task, iters=20, record_positions="all")
    with pytest.raises(InputError, match="no proven x"):
        role.plot("paths", x_star=unproven)
    with pytest.raises(InputError, match="x_star must be 4 finite coordinates"):
        result.plot("paths", x_star=[1, 2, 3])


@pytest.mark.parametrize("format", ["png", "svg", "pdf"])
def test_simulate_writes_its_figures_in_the_format_asked(capsys, tmp_path, format):
    out = tmp_path / "sim"
    argv = ["simulate", "--task-expr", QUADRATIC, "--x0", "0,0;0.05,0", "--iters", "40", "--quiet", "--out", str(out),
            "--format", format, "--x-star", "3,-1;5,-1"]
    assert main(argv) == 0, capsys.readouterr().err
    assert sorted(os.listdir(out)) == sorted(["histories.npz", f"cost.{format}", f"paths.{format}"])
    for name in ("cost", "paths"):
        assert (out / f"{name}.{format}").read_bytes().startswith(MAGIC[format])


def test_sweep_and_design_plot_and_write_in_the_format_asked(capsys, tmp_path):
    sweep = bcast.sweep("consensus", grid="ap=0.8|0.95,cp=0.1|0.2", runs=2, iters=200, threshold=5,
                        out=tmp_path / "sweep", format="svg")
    assert isinstance(sweep.plot(), Figure) and isinstance(sweep.plot(x="cp", y="ap", metric="diverged_fraction"),
                                                           Figure)
    assert sorted(os.listdir(tmp_path / "sweep")) == ["chunks", "heatmap.svg", "sweep.csv", "sweep.json"]
    assert sweep.written == ("heatmap.svg", "sweep.csv", "sweep.json")
    assert main(["design", "--task", "consensus", "--threshold", "5", "--iters", "300", "--ap", "0.8,0.9", "--cp",
                 "0.16", "--a-scales", "1,4", "--c-scales", "1", "--run-budget", "80", "--out", str(tmp_path / "d"),
                 "--format", "pdf", "--quiet"]) == 0
    capsys.readouterr()
    assert (tmp_path / "d" / "design.pdf").read_bytes().startswith(b"%PDF")
    design = bcast.design("consensus", threshold=5, iters=300, ap="0.8,0.9", cp="0.16", a_scales="1,4", c_scales="1",
                          run_budget=80)
    fig = design.plot()
    assert isinstance(fig, Figure)
    # the bar labels ("30/30 converged") end inside the final-evaluation panel, not past its frame
    fig.draw_without_rendering()
    renderer = fig.canvas.get_renderer()
    panel = fig.axes[2]
    right = panel.get_window_extent(renderer).x1
    labels = [t for t in panel.texts if "converged" in t.get_text() or "median" in t.get_text()]
    assert labels and all(t.get_window_extent(renderer).x1 <= right + 0.5 for t in labels)


def test_repro_writes_its_figures_in_the_format_asked(tmp_path):
    from bcast.paper_repro import figures, run
    from bcast.paper_repro.paper_numbers import TABLE1

    assert run.files_for("svg")[:6] == tuple(f"fig{i}.svg" for i in range(4, 10))
    buffer = io.BytesIO()
    figures._save(figures.fig5(TABLE1["x0"], TABLE1["targets"]), buffer, "pdf")
    assert buffer.getvalue().startswith(b"%PDF")
    names = figures.draw_all(str(tmp_path), None, None, None, None, None, rendered={"fig4": b"<?xml"}, format="svg")
    assert names == {"fig4": "fig4.svg"} and (tmp_path / "fig4.svg").exists()


def test_fig6_panel_titles_clear_the_labels_above():
    from bcast.paper_repro import experiments, figures
    from bcast.paper_repro.config import ReproConfig
    from bcast.paper_repro.paper_numbers import TABLE1

    role = experiments.role_assignment_figures(ReproConfig.make(quick=True, seed=0), experiments.make_tasks())
    fig = figures.fig6(role, TABLE1["targets"])
    fig.draw_without_rendering()
    renderer = fig.canvas.get_renderer()
    boxes = [box for ax in fig.axes for box in (ax.title.get_window_extent(renderer),
                                                ax.xaxis.label.get_window_extent(renderer))]
    boxes += [text.get_window_extent(renderer) for text in fig.texts]
    clashes = [(a, b) for i, a in enumerate(boxes) for b in boxes[i + 1:] if a.overlaps(b)]
    assert clashes == []


# ---------------------------------------------------------------- output locations, checked before any work


@pytest.mark.parametrize("argv, heavy", [
    (["repro", "--quick"], "bcast.paper_repro.run.compute"),
    (["simulate", "--task", "consensus", "--iters", "10", "--quiet"], "bcast.sim.engine.run_config"),
    (["sweep", "--task", "consensus", "--grid", "ap=0.8|0.9", "--runs", "1", "--iters", "10", "--quiet"],
     "bcast.sim.sweep.run_sweep"),
    (["design", "--task", "consensus", "--threshold", "5", "--iters", "20", "--quiet"], "bcast.sim.design.calibrate"),
])
@pytest.mark.parametrize("destination", ["/proc/nope", "/proc/nope/deeper"])
def test_every_verb_refuses_an_unwritable_place_before_computing(capsys, monkeypatch, argv, heavy, destination):
    import importlib

    module, _, name = heavy.rpartition(".")
    calls = []
    monkeypatch.setattr(importlib.import_module(module), name, lambda *a, **k: calls.append(1))
    start = time.monotonic()
    assert main([*argv, "--out", destination]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("bcast: error: ") and "not writable" in err
    assert calls == [] and time.monotonic() - start < 10


def test_the_probe_catches_what_access_does_not(tmp_path, monkeypatch):
    import tempfile

    real = tempfile.mkdtemp

    def read_only(*args, **kwargs):
        if kwargs.get("prefix", "").startswith(".bcast-probe-"):
            raise OSError(30, "Read-only file system")
        return real(*args, **kwargs)

    monkeypatch.setattr(tempfile, "mkdtemp", read_only)
    for place in (tmp_path, tmp_path / "new"):
        with pytest.raises(InputError, match="Read-only file system"):
            check_out_dir(place, ["a.png"])
    monkeypatch.setattr(tempfile, "mkdtemp", real)
    assert check_out_dir(tmp_path / "new", ["a.png"]) == str(tmp_path / "new")
    assert os.listdir(tmp_path) == []  # the probe leaves nothing behind
