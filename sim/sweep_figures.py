"""Figures of ``bcast sweep`` (the heatmap) and ``bcast design`` (the search).

The heatmap shows one metric over two swept axes, one panel per combination of
the other swept axes (at most :data:`MAX_PANELS`).  Cells where C4 fails are
hatched ``xx`` (``..`` where it is unknown); cells with no value (e.g. no run
converged) are grey.  Text is at least 9 pt.
"""
from __future__ import annotations

import math
from itertools import product

import numpy as np

from bcast.errors import InputError

#: Heatmap metrics: column of the sweep table -> colour-bar label.
METRICS = {
    "median_time": "median convergence time (steps k, converged runs)",
    "mean_time": "mean convergence time (steps k, converged runs)",
    "converged_fraction": "fraction of runs converged",
    "diverged_fraction": "fraction of runs diverged",
    "final_J_median": "median final J (runs not diverged)",
}
#: Most panels of one heatmap figure.
MAX_PANELS = 12
#: Cells per panel up to which each cell's value is written in it.
ANNOTATE_UP_TO = 144
FONT = 10

AXIS_MEANING = {
    "a0": "a0, scale of a(k)", "av": "av, shift of a(k)", "ap": "ap, exponent of a(k)",
    "c0": "c0, scale of c(k)", "cp": "cp, exponent of c(k)", "e": "e, saturation level",
    "gains": "gain set", "controller": "controller", "perturbation": "perturbation",
    "c_bar": "c_bar (CDRM)", "limit": "limit",
}


def choose_axes(spec, requested: str | None = None) -> tuple[str, str | None]:
    """(x, y) axis names for the heatmap: ``requested`` ``"X,Y"`` or the two swept axes with most values."""
    names = [axis.name for axis in spec.axes]
    if requested is not None:
        parts = [part.strip() for part in requested.split(",")]
        if len(parts) != 2 or not all(parts) or parts[0] == parts[1]:
            raise InputError(f"--heatmap must name two different axes X,Y, got {requested!r}")
        for part in parts:
            if part not in names:
                raise InputError(f"--heatmap: {part!r} is not a swept axis; the sweep's axes are "
                                 f"{', '.join(names) or 'none'}")
        return parts[0], parts[1]
    ranked = sorted(spec.axes, key=lambda axis: -len(axis.values))  # stable: canonical order on ties
    if not ranked:
        return None, None
    if len(ranked) == 1:
        return ranked[0].name, None
    x, y = ranked[0].name, ranked[1].name
    order = names.index
    return (x, y) if order(x) > order(y) else (y, x)  # the faster-varying axis across


def panel_count(spec, x, y) -> int:
    return math.prod(len(axis.values) for axis in spec.axes if axis.name not in (x, y))


def check_heatmap(spec, x, y, metric: str) -> None:
    """Refuse a heatmap that cannot be drawn, before the sweep runs."""
    if metric not in METRICS:
        raise InputError(f"--metric must be one of {', '.join(METRICS)}, got {metric!r}")
    if metric in ("median_time", "mean_time", "converged_fraction") and spec.threshold is None:
        raise InputError(f"--metric {metric} needs --threshold (convergence times)")
    panels = panel_count(spec, x, y)
    if panels > MAX_PANELS:
        raise InputError(f"the heatmap over {x},{y} needs {panels} panels (one per value of the other axes; "
                         f"limit {MAX_PANELS}); choose --heatmap X,Y, sweep fewer values, or use --no-heatmap")


def _value(row, metric):
    value = row.get(metric)
    return np.nan if value is None else float(value)


def heatmap(result, handle, *, x=None, y=None, metric="median_time", format="png") -> None:
    """Write the heatmap of ``result`` (a SweepResult) to the binary ``handle`` in ``format``."""
    import matplotlib

    with matplotlib.rc_context(_RC):
        save(heatmap_figure(result, x=x, y=y, metric=metric), handle, format)


#: Text sizes and hatch width of the sweep and design figures (drawn and saved within these settings).
_RC = {"font.size": FONT, "hatch.linewidth": 0.8}


def heatmap_figure(result, *, x=None, y=None, metric="median_time"):
    """The heatmap of ``result`` (a SweepResult) as a :class:`matplotlib.figure.Figure` (no pyplot state)."""
    import matplotlib

    with matplotlib.rc_context(_RC):
        return _heatmap_figure(result, x=x, y=y, metric=metric)


def _heatmap_figure(result, *, x, y, metric):
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import LogNorm, Normalize
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch, Rectangle
    from matplotlib.patheffects import withStroke

    spec = result.spec
    rows = result.rows()
    axes_by_name = {axis.name: axis for axis in spec.axes}
    x_axis = axes_by_name.get(x)
    y_axis = axes_by_name.get(y)
    x_labels = list(x_axis.labels) if x_axis else [""]
    y_labels = list(y_axis.labels) if y_axis else [""]
    others = [axis for axis in spec.axes if axis.name not in (x, y)]
    panels = list(product(*(range(len(axis.values)) for axis in others))) or [()]
    values = np.array([_value(row, metric) for row in rows])
    finite = values[np.isfinite(values)]
    log = metric == "final_J_median" and finite.size and finite.min() > 0 and finite.max() / finite.min() > 100
    if finite.size:
        lo, hi = float(finite.min()), float(finite.max())
        if lo == hi:
            lo, hi = (lo / 2, hi * 2) if log else (lo - 0.5, hi + 0.5)
        norm = LogNorm(lo, hi) if log else Normalize(lo, hi)
    else:
        norm = Normalize(0, 1)
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.82")

    def coords_of(row):
        return dict(spec.cells[row["cell"]].coords)

    ncols = min(len(panels), 3)
    nrows = -(-len(panels) // ncols)
    width = max(4.8, 0.62 * len(x_labels) + 2.2)
    height = max(3.6, 0.42 * len(y_labels) + 1.9)
    fig = Figure(figsize=(width * ncols + 1.2, height * nrows + 1.3), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.subplots(nrows, ncols, squeeze=False)
    x_ticks, y_ticks = [_tick(v) for v in x_labels], [_tick(v) for v in y_labels]
    tilt = max(map(len, x_ticks), default=0) * len(x_ticks) > 40
    image = None
    for p, combo in enumerate(panels):
        ax = grid[p // ncols][p % ncols]
        fixed = {axis.name: axis.labels[i] for axis, i in zip(others, combo)}
        field = np.full((len(y_labels), len(x_labels)), np.nan)
        c4 = np.full(field.shape, "", dtype=object)
        for row, value in zip(rows, values):
            coords = coords_of(row)
            if any(coords.get(name) != label for name, label in fixed.items()):
                continue
            i = y_labels.index(coords[y]) if y_axis else 0
            j = x_labels.index(coords[x]) if x_axis else 0
            field[i, j] = value
            c4[i, j] = row["c4"]
        image = ax.imshow(np.ma.masked_invalid(field), origin="lower", cmap=cmap, norm=norm, aspect="auto",
                          interpolation="nearest")
        for i in range(field.shape[0]):
            for j in range(field.shape[1]):
                if c4[i, j] in ("fails", "unknown"):
                    ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, lw=0.0, ec="white",
                                           hatch="xx" if c4[i, j] == "fails" else ".."))
                if field.size <= ANNOTATE_UP_TO and len(panels) <= 4 and np.isfinite(field[i, j]):
                    dark = norm(field[i, j]) < 0.55
                    ax.text(j, i, _short(field[i, j], metric), ha="center", va="center", fontsize=9,
                            color="white" if dark else "black",
                            path_effects=[withStroke(linewidth=2.2, foreground="black" if dark else "white")])
        ax.set_xticks(range(len(x_labels)), x_ticks, rotation=40 if tilt else 0, ha="right" if tilt else "center")
        ax.set_yticks(range(len(y_labels)), y_ticks)
        ax.set_xlabel(AXIS_MEANING.get(x, x) if x_axis else "")
        ax.set_ylabel(AXIS_MEANING.get(y, y) if y_axis else "")
        if fixed:
            ax.set_title(", ".join(f"{k}={v}" for k, v in fixed.items()), fontsize=FONT)
    for p in range(len(panels), nrows * ncols):
        grid[p // ncols][p % ncols].set_visible(False)
    bar = fig.colorbar(image, ax=grid.ravel().tolist(), shrink=0.9)
    bar.set_label(METRICS[metric])
    handles = [Patch(facecolor="0.55", edgecolor="white", hatch="xx", label="C4 fails (bcast.theory)"),
               Patch(facecolor="0.82", label="no value (e.g. no run converged)")]
    if any(row["c4"] == "unknown" for row in rows):
        handles.insert(1, Patch(facecolor="0.55", edgecolor="white", hatch="..", label="C4 unknown"))
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), frameon=False, fontsize=FONT)
    task = spec.task
    swept = {axis.name for axis in spec.axes}
    gains = ", ".join(f"{k}={v}" for k, v in zip(("a0", "av", "ap", "c0", "cp"), _gain_text(spec.cells[0]))
                      if k not in swept)
    thr = f", J <= {spec.threshold:g}" if spec.threshold is not None else ""
    fig.suptitle(f"bcast sweep: {_task_text(task)}, {spec.runs} runs per cell, "
                 f"{spec.iters} steps{thr}\n{_controllers_text(spec)}" + (f"; {gains}" if gains else ""),
                 fontsize=FONT + 1)
    return fig


def _fit_inside(fig, ax, texts, rounds: int = 4) -> None:
    """Widen ``ax``'s x-range until every text ends inside the axes (a label like "297/300 converged"
    used to run past the frame and out of the figure); measured on the drawn layout, a few rounds
    because the layout moves when the ticks change."""
    for _ in range(rounds):
        fig.draw_without_rendering()
        renderer = fig.canvas.get_renderer()
        inverse = ax.transData.inverted()
        needed = max(inverse.transform((text.get_window_extent(renderer).x1, 0))[0] for text in texts)
        low, high = ax.get_xlim()
        if needed <= high:
            return
        ax.set_xlim(low, low + (needed - low) * 1.04)


def _task_text(task) -> str:
    from bcast.sim.outputs import task_title

    return task_title(task.describe())


def save(fig, handle, format: str = "png") -> None:
    """Write a sweep or design figure in ``format`` (reproducible metadata)."""
    from bcast.sim.outputs import save as save_figure

    save_figure(fig, handle, format)


def _gain_text(cell):
    from bcast.sim.sweep_grid import decimal_text

    return [decimal_text(v) for v in cell.gains]


def _controllers_text(spec) -> str:
    names = sorted({cell.controller for cell in spec.cells})
    options = {}
    for opts, _ in spec.resolved:
        for name, value in opts:
            options.setdefault(name, set()).add(value)
    shown = [f"{name}={next(iter(v))}" for name, v in options.items() if len(v) == 1]
    return f"controller {'/'.join(names)}" + (f" ({', '.join(shown)})" if shown else "")


def _tick(label: str) -> str:
    """A long decimal label shortened to 4 significant digits for the ticks (the table keeps it whole)."""
    try:
        value = float(label)
    except ValueError:
        return label
    return label if len(label) <= 6 else f"{value:.4g}"


def _short(value, metric) -> str:
    if metric.endswith("fraction"):
        return f"{value:.2f}"
    if metric == "final_J_median":
        return f"{value:.2g}"
    return f"{value:.0f}"




# ---------------------------------------------------------------- bcast design


def design_figure(result, handle, format: str = "png") -> None:
    """Write the figure of ``bcast design`` (:func:`design_plot`) to the binary ``handle`` in ``format``."""
    import matplotlib

    with matplotlib.rc_context(_RC):
        save(design_plot(result), handle, format)


def design_plot(result):
    """The search of ``bcast design`` (a DesignResult) as a :class:`matplotlib.figure.Figure`: first rung over
    (cp, ap), the successive halving, and the final evaluation of the best set against the task's and Spall's
    gains."""
    import matplotlib

    with matplotlib.rc_context(_RC):
        return _design_plot(result)


def _design_plot(result):
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    data = result.to_dict()
    fig = Figure(figsize=(16, 6.2), layout="constrained")
    FigureCanvasAgg(fig)  # measured while laid out (_fit_inside)
    ax0, ax1, ax2 = fig.subplots(1, 3, gridspec_kw={"width_ratios": [1.15, 1.1, 0.9]})
    iters = data["settings"]["iters"]

    # 1. first rung: median against the a(1) multiplier, one line per exponent pair
    first = data["rungs"][0]
    curves = {}
    for entry in first["ranking"]:
        key = (entry["ap"], entry["cp"])
        value = np.inf if entry["median_time"] is None else entry["median_time"]
        point = curves.setdefault(key, {})
        point[entry["a_scale"]] = min(point.get(entry["a_scale"], np.inf), value)
    aps = sorted({ap for ap, _ in curves})
    colour_of = {ap: matplotlib.colormaps["viridis"](i / max(1, len(aps) - 1) * 0.9) for i, ap in enumerate(aps)}
    markers = dict(zip(sorted({cp for _, cp in curves}), "osD^v<>ph"))
    best_origin = data["rungs"][-1]["ranking"][0]
    for (ap, cp), points_ in sorted(curves.items()):
        xs = sorted(points_)
        ys = np.array([points_[x] for x in xs], dtype=float)
        ax0.plot(xs, np.where(np.isfinite(ys), ys, np.nan), color=colour_of[ap], marker=markers[cp], ms=5, lw=1.2,
                 label=f"ap={ap:g}, cp={cp:g}")
        never = [x for x, v in zip(xs, ys) if not np.isfinite(v)]
        if never:
            ax0.scatter(never, [iters] * len(never), marker="x", color=colour_of[ap], s=40, zorder=4)
    if any(not np.isfinite(v) for point in curves.values() for v in point.values()):
        ax0.scatter([], [], marker="x", color="0.3", label=f"no median: most runs never converged (drawn at K={iters})")
    mark = curves[(best_origin["ap"], best_origin["cp"])][best_origin["a_scale"]]
    ax0.scatter([best_origin["a_scale"]], [mark if np.isfinite(mark) else np.nan], s=160, facecolors="none",
                edgecolors="crimson", linewidths=2, zorder=5, label="recommended (its rung-0 median)")
    ax0.set_xscale("log", base=2)
    ax0.set_xlabel("a(1) multiplier of the calibrated first step (log scale)")
    ax0.set_ylabel("median convergence time (steps k)")
    ax0.set_title(f"rung 0: {first['candidates']} candidates x {first['runs_each']} runs\n"
                  "(best over the c0 multipliers; all pairs have 1/2 + cp < ap <= 1)", fontsize=FONT)
    ax0.grid(alpha=0.3)
    ax0.legend(fontsize=9, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)

    # 2. successive halving
    history = {}
    for rung in data["rungs"]:
        for entry in rung["ranking"]:
            value = entry["median_time"]
            history.setdefault(entry["name"], []).append((rung["runs_each"], np.inf if value is None else value))
    winner = data["best"]["name"]
    shown = [v for points_ in history.values() for _, v in points_ if np.isfinite(v)]
    for name, points_ in history.items():
        xs, ys = zip(*points_)
        ys = np.array(ys, dtype=float)
        if name == winner:
            continue
        ax1.plot(xs, np.where(np.isfinite(ys), ys, np.nan), color="0.55", lw=0.8, marker="o", ms=3, alpha=0.7)
    xs, ys = zip(*history[winner])
    ax1.plot(xs, ys, color="crimson", lw=2.2, marker="o", ms=5, label=f"recommended: {winner}")
    ax1.set_xscale("log")
    if shown:
        ax1.set_ylim(min(shown) * 0.95, min(max(shown), np.percentile(shown, 90) * 1.3) * 1.02)
    ax1.set_xlabel("runs per candidate (cumulative, log scale)")
    ax1.set_ylabel("median convergence time (steps k)")
    ax1.set_title(f"successive halving (keep the best 1/{data['settings']['eta']} per rung)", fontsize=FONT)
    ax1.legend(fontsize=9, loc="upper right")
    ax1.grid(alpha=0.3)

    # 3. final evaluation
    labels, centres, errors, colours = [], [], [[], []], []
    for i, entry in enumerate(data["comparison"]):
        centre = entry["median_time"]
        interval = entry["median_interval"]
        name = {"design": "recommended", "task": "task's own", "spall": "Spall 0.602/0.101"}[entry["name"]]
        labels.append(f"{name}\nC4 {entry['c4']}, margin {entry['c4_margin']:.3g}")
        centre = np.nan if centre is None else centre
        centres.append(centre)
        if interval is None or None in interval or not np.isfinite(centre):
            errors[0].append(0)
            errors[1].append(0)
        else:
            errors[0].append(centre - interval[0])
            errors[1].append(interval[1] - centre)
        colours.append("crimson" if entry["name"] == "design" else "0.45")
    y = np.arange(len(labels))
    ax2.barh(y, np.nan_to_num(centres), xerr=errors, color=colours, alpha=0.85, capsize=4, height=0.6)
    ends = [(c if np.isfinite(c) else 0.0) + up for c, up in zip(centres, errors[1])]  # bar or interval end
    right = max([e for e in ends if np.isfinite(e)] + [1.0])
    texts = []
    for yi, end, centre, entry in zip(y, ends, centres, data["comparison"]):
        text = f"median {centre:.0f}" if np.isfinite(centre) else "no median"
        texts.append(ax2.text(end + right * 0.03, yi - 0.12, text, va="center", fontsize=9))
        texts.append(ax2.text(end + right * 0.03, yi + 0.16, f"{entry['converged']}/{entry['runs']} converged",
                              va="center", fontsize=9, color="0.3"))
    ax2.set_xlim(0, right * 1.45)
    ax2.set_yticks(y, labels)
    ax2.invert_yaxis()
    ax2.set_xlabel("median convergence time (steps k), 95% interval")
    ax2.set_title(f"final evaluation: {data['budget']['final_runs_per_set']} fresh runs each, same seeds",
                  fontsize=FONT)
    ax2.grid(axis="x", alpha=0.3)
    _fit_inside(fig, ax2, texts)
    opts = ", ".join(f"{k}={v}" for k, v in data["settings"]["options"].items())
    fig.suptitle(f"bcast design: {_task_text(result.task)}, controller "
                 f"{data['settings']['controller']} ({opts}), {iters} steps, J <= {data['settings']['threshold']:g}, "
                 f"budget {data['budget']['run_budget']} runs; recommended {data['best']['gains_text']}",
                 fontsize=FONT + 1)
    return fig


__all__ = ["METRICS", "MAX_PANELS", "check_heatmap", "choose_axes", "design_figure", "design_plot", "heatmap",
           "heatmap_figure", "panel_count", "save"]
