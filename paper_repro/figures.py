"""Figures 4-9 as PNG files, drawn with matplotlib's Agg canvas.

Uses the object API (``matplotlib.figure.Figure`` + ``FigureCanvasAgg``), so
no global pyplot state and no display are involved.  PNG metadata is fixed
(no ``Software`` stamp) so the same data gives the same bytes.

Every figure is readable without the report: a title that says what it shows
and a second line naming the run, its seed and the readings; axis labels with
units; a legend; integer ticks on every k axis; text of at least ``MIN_FONT``
points at the saved size.  A divergence at step 2-4 gets its own panel of the
first steps, and curves that coincide are told apart by line style and marker,
with a note saying how close they are.  :func:`make_figures` builds the
``Figure`` objects (the tests inspect them), :func:`draw_all` saves them.
"""
from __future__ import annotations

import io
import os

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from matplotlib.ticker import MaxNLocator

from bcast.paper_repro import stats
from bcast.sim.controllers import CONTROLLERS as CONTROLLER_SPECS

#: Smallest font size (points) of any text at the saved size; the test checks it.
MIN_FONT = 9
FONT = 10
TITLE_FONT = 11
DPI = 90

COLOURS = {"modified": "tab:blue", "standard": "tab:red", "cdrm": "tab:green"}
# Distinct styles, so curves that coincide stay distinguishable in print and in grey.
STYLES = {"modified": {"linestyle": "-", "marker": "o"},
          "standard": {"linestyle": "--", "marker": "s"},
          "cdrm": {"linestyle": ":", "marker": "^"}}
#: Steps shown in the panel of the first steps (a divergence at k = 2-4 is visible there).
EARLY_STEPS = 8
#: Width (steps) of the running median drawn over the noisy cost curves.
SMOOTH_STEPS = 50
K_LABEL = "step k (iterations)"
POSITION_UNIT = "Table 1 units"


def label(controller: str) -> str:
    """The controller's label, from its spec (bcast.sim.controllers.CONTROLLERS)."""
    return CONTROLLER_SPECS[controller].label


def _save(fig: Figure, target, format: str = "png") -> None:
    """Save as ``format`` (PNG by default) to a path or a binary file object."""
    FigureCanvasAgg(fig)
    if format == "png":
        fig.savefig(target, format="png", dpi=DPI, metadata={"Software": None})
    else:
        from bcast.sim.outputs import save

        save(fig, target, format)


def _new_figure(size) -> Figure:
    fig = Figure(figsize=size, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _title(fig: Figure, title: str, provenance: str) -> None:
    """Title on one line, which run / seed / readings it shows on the next."""
    fig.suptitle(f"{title}\n{provenance}", fontsize=TITLE_FONT)


def _integer_k_axis(ax) -> None:
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel(K_LABEL, fontsize=FONT)
    ax.tick_params(labelsize=FONT)


def _shown(cost):
    """J for a log axis: non-finite and non-positive values are gaps."""
    cost = np.asarray(cost, dtype=float)
    with np.errstate(all="ignore"):
        return np.where(np.isfinite(cost) & (cost > 0), cost, np.nan)


def coincidence(a, b, tolerance: float = 0.01) -> int | None:
    """The first k where two cost curves differ by more than ``tolerance`` relative (None: never,
    over the steps where both are finite)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    with np.errstate(all="ignore"):
        both = np.isfinite(a) & np.isfinite(b)
        apart = both & (np.abs(a - b) > tolerance * np.maximum(np.abs(a), np.abs(b)))
    hits = np.flatnonzero(apart)
    return int(hits[0]) if hits.size else None


def _coincidence_note(curves: dict) -> str:
    """Where the standard and CDRM curves (often nearly equal) part, in words."""
    same = coincidence(curves["standard"], curves["cdrm"])
    pair = f"{label('standard')} and {label('cdrm')}"
    if same is None:
        return f"{pair} agree within 1% at every step where both are finite"
    return f"{pair} agree within 1% up to k = {same - 1}" if same else f"{pair} differ by > 1% from k = 0"


def _divergence_step(cost) -> int | None:
    bad = np.flatnonzero(~np.isfinite(np.asarray(cost, dtype=float)))
    return int(bad[0]) if bad.size else None


def _early_panel(ax, curves: dict, steps: int) -> None:
    """J over the first steps, every step marked; a divergence is drawn at the top edge."""
    top = np.nanmax([np.nanmax(_shown(c)[: steps + 1]) for c in curves.values()])
    for controller, cost in curves.items():
        cost = np.asarray(cost, dtype=float)[: steps + 1]
        k = np.arange(cost.size)
        style = STYLES[controller]
        ax.plot(k, _shown(cost), color=COLOURS[controller], linestyle=style["linestyle"], marker=style["marker"],
                markersize=6, linewidth=1.5, label=label(controller))
        div = _divergence_step(cost)
        if div is not None:
            ax.plot([div], [top * 1e3], marker=style["marker"], markersize=11, color=COLOURS[controller],
                    markerfacecolor="none", linestyle="none",
                    label=f"{label(controller)}: diverged at k = {div} (J or x not finite, or |x| > 1e8)")
            ax.annotate("not finite", (div, top * 1e3), textcoords="offset points", xytext=(10, -4),
                        fontsize=MIN_FONT)
    ax.set_yscale("log")
    ax.set_xlim(-0.3, steps + 0.3)
    _integer_k_axis(ax)
    ax.set_ylabel("cost J(x(k)) (log scale)", fontsize=FONT)
    ax.grid(True, which="major", alpha=0.3)


SMOOTH_NOTE = f"bold: running median of {SMOOTH_STEPS} steps; faint: J(x(k)) at every step"


def _whole_panel(ax, curves: dict, threshold=None, reference=None, rule_tail=None, bounded_only=False) -> None:
    """J over the whole horizon: the raw curve faint, its running median bold (one style per controller).

    ``bounded_only``: a curve that diverges is left out (the panel of the first steps shows it)
    and named in the legend, so the bounded curves keep a readable scale."""
    for controller, cost in curves.items():
        cost = np.asarray(cost, dtype=float)
        k = np.arange(cost.size)
        shown = _shown(cost)
        style = STYLES[controller]
        div = _divergence_step(cost)
        if div is not None and bounded_only:
            ax.plot([], [], color=COLOURS[controller], linestyle=style["linestyle"], marker=style["marker"],
                    label=f"{label(controller)}: diverged at k = {div}, not drawn (see (a))")
            continue
        finite = np.isfinite(shown).sum()
        ax.plot(k, shown, color=COLOURS[controller], linewidth=0.5, alpha=0.35)
        if finite > SMOOTH_STEPS:
            smooth = stats.running_median(shown[:finite], SMOOTH_STEPS)
            ax.plot(k[SMOOTH_STEPS - 1:finite], smooth, color=COLOURS[controller], linestyle=style["linestyle"],
                    linewidth=2.2, label=label(controller))
        else:
            ax.plot(k[:finite], shown[:finite], color=COLOURS[controller], linestyle=style["linestyle"],
                    marker=style["marker"], linewidth=1.5,
                    label=f"{label(controller)}" + (f" (diverged at k = {div})" if div is not None else ""))
    if threshold is not None:
        ax.axhline(threshold, color="black", linestyle="-.", linewidth=1, label=f"J = {threshold:g} (Table 3)")
    if reference is not None:
        ax.axhline(reference, color="grey", linestyle="-.", linewidth=1,
                   label=f"J(p) = {reference:.3g}: every robot on its own target")
    if rule_tail is not None:
        start, end = rule_tail
        ax.axvspan(start, end, color="gold", alpha=0.25, label="last tenth: where Table 2's cost-curve rule looks")
    ax.set_yscale("log")
    _integer_k_axis(ax)
    ax.set_ylabel("cost J(x(k)) (log scale)", fontsize=FONT)
    ax.grid(True, which="major", alpha=0.3)


def _legend(ax, **kwargs) -> None:
    """The axes' legend below it, where it covers no data."""
    ax.legend(fontsize=MIN_FONT, title_fontsize=MIN_FONT, loc="upper center", bbox_to_anchor=(0.5, -0.16),
              **kwargs)


def fig4(role: dict) -> Figure:
    """Fig 4: the standard controller on role assignment, the first steps (it diverges within a few)."""
    entry = role["controllers"]["standard"]
    fig = _new_figure((7.6, 5.6))
    ax = fig.add_subplot(1, 1, 1)
    div = entry["divergence_step"]
    steps = EARLY_STEPS if div is None else max(div + 2, 5)
    _early_panel(ax, {"standard": entry["cost"]}, steps)
    _legend(ax, title="the run is stopped at the first step where\nJ or x is not finite, "
            "or |x| > 1e8 (the engine's rule)" if div is not None else None)
    _title(fig, f"Fig 4: {label('standard')} controller (eq. (4)) on role assignment, Table 1 gains",
           f"run 0 of seed {role['seed']}; overlap term ||x_i - x_j|| (reading); k = 0..{steps} of "
           f"K = {role['iters']}")
    return fig


def _positions_axes(ax, positions, targets, radius=None, numbered_targets=False):
    positions = np.asarray(positions, dtype=float)
    targets = np.asarray(targets, dtype=float)
    if radius is not None:
        for j, p in enumerate(targets):
            ax.add_patch(Circle(p, radius, fill=False, linestyle="--", edgecolor="grey", linewidth=0.8,
                                label=f"r = {radius:g} around each target" if j == 0 else None))
    finite = np.isfinite(positions).all(axis=-1)
    if finite.any():
        ax.scatter(positions[finite, 0], positions[finite, 1], s=110, color="lightgrey", edgecolors="dimgrey",
                   zorder=2, label="robot x_i (number i)")
    for i in np.flatnonzero(finite):
        ax.annotate(str(i + 1), positions[i], ha="center", va="center", fontsize=MIN_FONT, zorder=3)
    if targets.size:
        # Hollow squares on top, so a robot sitting on its target does not hide it.
        ax.scatter(targets[:, 0], targets[:, 1], marker="s", s=160, facecolors="none", edgecolors="black",
                   linewidths=1.4, zorder=4, label="target p_j")
        if numbered_targets:
            for j, p in enumerate(targets):
                ax.annotate(f"p{j + 1}", p, textcoords="offset points", xytext=(8, 6), fontsize=MIN_FONT)
    ax.set_xlabel(f"x_i1 ({POSITION_UNIT})", fontsize=FONT)
    ax.set_ylabel(f"x_i2 ({POSITION_UNIT})", fontsize=FONT)
    ax.tick_params(labelsize=FONT)
    ax.grid(True, alpha=0.3)


def positions_figure(snapshots: dict, targets, title: str, provenance: str, radius=None) -> Figure:
    """One panel per snapshot step, 2 x 2 (Figs 6 and 8), one legend for the figure."""
    steps = sorted(snapshots)
    cols = 2
    rows = int(np.ceil(len(steps) / cols))
    fig = _new_figure((8.4, 4.0 * rows + 1.0))
    points = np.concatenate([np.asarray(snapshots[k], dtype=float) for k in steps] + [np.asarray(targets)])
    points = points[np.isfinite(points).all(axis=1)]
    lo, hi = points.min(axis=0) - 8, points.max(axis=0) + 8
    for index, k in enumerate(steps):
        ax = fig.add_subplot(rows, cols, index + 1)
        _positions_axes(ax, snapshots[k], targets, radius)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(f"({'abcdefgh'[index]}) k = {k}", fontsize=FONT)
    handles, labels = fig.axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=MIN_FONT)
    _title(fig, title, provenance)
    # the layout's default 3 pt between rows let a panel's title touch the x-label above it (Fig 6's
    # (c) and (d) by 2 px, found by measuring the drawn extents); 6 pt keeps them apart
    fig.get_layout_engine().set(h_pad=6 / 72)
    return fig


def fig5(x0, targets) -> Figure:
    """Fig 5: (a) the initial positions, (b) the targets (Table 1 reading)."""
    fig = _new_figure((8.4, 3.9))
    x0 = np.asarray(x0, dtype=float)
    targets = np.asarray(targets, dtype=float)
    for index, (name, robots, goal) in enumerate((("(a) initial positions x_i(0)", x0, targets[:0]),
                                                  ("(b) target positions p_j", x0[:0], targets))):
        ax = fig.add_subplot(1, 2, index + 1)
        _positions_axes(ax, robots, goal, numbered_targets=True)
        ax.set_xlim(0, 100)
        ax.set_ylim(30, 100)
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(name, fontsize=FONT)
    handles = [h for ax in fig.axes for h in ax.get_legend_handles_labels()[0]]
    labels = [t for ax in fig.axes for t in ax.get_legend_handles_labels()[1]]
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=MIN_FONT)
    _title(fig, "Fig 5: initial positions and targets (Table 1)",
           "no run: Table 1's numbers under the layout reading (docs/readings.md); robots numbered from the right")
    return fig


def fig6(role: dict, targets) -> Figure:
    entry = role["controllers"]["modified"]
    snapshots = {k: v for k, v in entry["snapshots"].items() if k}
    return positions_figure(
        snapshots, targets,
        f"Fig 6: {label('modified')} controller (eq. (7)) on role assignment: positions",
        f"run 0 of seed {role['seed']}; Table 1 gains, e = {role['e']:g}, elementwise gamma; overlap "
        "||x_i - x_j|| (reading)",
        radius=role["radius"])


def fig7(role: dict, rule) -> Figure:
    """Fig 7: J of the three controllers on role assignment: (a) the first steps, (b) the whole horizon."""
    rc = role["controllers"]
    curves = {c: rc[c]["cost"] for c in rc}
    fig = _new_figure((12.0, 6.6))
    ax = fig.add_subplot(1, 2, 1)
    _early_panel(ax, curves, EARLY_STEPS)
    ax.set_title(f"(a) the first steps, k = 0..{EARLY_STEPS}", fontsize=FONT)
    _legend(ax, title=_coincidence_note(curves))
    ax = fig.add_subplot(1, 2, 2)
    K = role["iters"]
    w = int(round(rule.tail * K))
    _whole_panel(ax, curves, reference=role.get("reference_cost"), rule_tail=(K - w, K), bounded_only=True)
    ax.set_title(f"(b) the whole horizon, k = 0..{K}", fontsize=FONT)
    _legend(ax, title=SMOOTH_NOTE)
    _title(fig, "Fig 7: cost J(x(k)) of the three controllers on role assignment, Table 1 gains",
           f"run 0 of seed {role['seed']} for each (same random draws); e = {role['e']:g}, elementwise gamma; "
           "readings: overlap ||x_i - x_j||, CDRM c_bar = c0")
    return fig


def fig8(consensus: dict, targets) -> Figure:
    entry = consensus["controllers"]["modified"]
    snapshots = {k: v for k, v in entry["snapshots"].items() if k}
    return positions_figure(
        snapshots, targets,
        f"Fig 8: {label('modified')} controller (eq. (7)) on consensus (robot i goes to target i)",
        f"run 0 of seed {consensus['seed']}; consensus gains, e = {consensus['e']:g}, elementwise gamma; "
        "J = sum_i ||x_i - p_i||^2 (reading of eq. (21))")


def fig9(consensus: dict) -> Figure:
    """Fig 9: J of the three controllers on consensus, with the J = 5 threshold of Table 3."""
    cc = consensus["controllers"]
    curves = {c: cc[c]["cost"] for c in cc}
    fig = _new_figure((8.4, 6.4))
    ax = fig.add_subplot(1, 1, 1)
    _whole_panel(ax, curves, threshold=consensus["threshold"])
    for controller in curves:
        t = cc[controller]["convergence_time"]
        if t is not None:
            ax.axvline(t, color=COLOURS[controller], linestyle=STYLES[controller]["linestyle"], linewidth=1,
                       label=f"{label(controller)}: J <= {consensus['threshold']:g} first at k = {t}")
    _legend(ax, title=SMOOTH_NOTE + "\n" + _coincidence_note(curves), ncols=2)
    _title(fig, "Fig 9: cost J(x(k)) of the three controllers on consensus, consensus gains",
           f"run 0 of seed {consensus['seed']} for each (same random draws); e = {consensus['e']:g}, "
           "elementwise gamma; CDRM c_bar = c0 (reading)")
    return fig


def make_figures(role: dict, consensus: dict, x0, targets, rule) -> dict:
    """{"fig4": Figure, ..., "fig9": Figure} from the figure data of bcast.paper_repro.experiments."""
    return {
        "fig4": fig4(role),
        "fig5": fig5(x0, targets),
        "fig6": fig6(role, targets),
        "fig7": fig7(role, rule),
        "fig8": fig8(consensus, targets),
        "fig9": fig9(consensus),
    }


def render_all(role: dict, consensus: dict, x0, targets, rule, format: str = "png") -> dict:
    """{"fig4": bytes, ..., "fig9": ...} in ``format``: :func:`make_figures` rendered, nothing written."""
    rendered = {}
    for name, fig in make_figures(role, consensus, x0, targets, rule).items():
        buffer = io.BytesIO()
        _save(fig, buffer, format)
        rendered[name] = buffer.getvalue()
    return rendered


def draw_all(out_dir: str, role: dict, consensus: dict, x0, targets, rule, rendered: dict | None = None,
             format: str = "png") -> dict:
    """Write fig4..fig9.<format> into out_dir (``rendered``: :func:`render_all`'s bytes in that format, if
    already drawn); returns {figure: file name}."""
    rendered = render_all(role, consensus, x0, targets, rule, format) if rendered is None else rendered
    names = {}
    for name, png in rendered.items():
        names[name] = f"{name}.{format}"
        with open(os.path.join(out_dir, names[name]), "wb") as handle:
            handle.write(png)
    return names
