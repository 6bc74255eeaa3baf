"""Figures 4-9 as PNG files, drawn with matplotlib's Agg canvas.

Uses the object API (``matplotlib.figure.Figure`` + ``FigureCanvasAgg``), so
no global pyplot state and no display are involved.  PNG metadata is fixed
(no ``Software`` stamp) so the same data gives the same bytes.
"""
from __future__ import annotations

import os

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

COLOURS = {"modified": "tab:blue", "standard": "tab:red", "cdrm": "tab:green"}
LABELS = {"modified": "modified (eq. 7)", "standard": "standard (eq. 4)", "cdrm": "CDRM (reading)"}


def _save(fig: Figure, path: str) -> None:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=90, metadata={"Software": None})


def _cost_axes(ax, curves: dict, title: str, threshold=None):
    for controller, cost in curves.items():
        cost = np.asarray(cost, dtype=float)
        with np.errstate(all="ignore"):
            shown = np.where(np.isfinite(cost) & (cost > 0), cost, np.nan)
        k = np.arange(cost.size)
        finite = np.flatnonzero(np.isfinite(shown))
        label = LABELS.get(controller, controller)
        if finite.size < cost.size:
            first_bad = int(finite[-1]) + 1 if finite.size else 0
            label += f" (diverged at k={first_bad})"
        ax.plot(k, shown, color=COLOURS.get(controller), label=label, linewidth=1)
        if finite.size and finite.size < cost.size:
            ax.plot([finite[-1]], [shown[finite[-1]]], marker="x", color=COLOURS.get(controller))
    if threshold is not None:
        ax.axhline(threshold, color="grey", linestyle=":", linewidth=1, label=f"J = {threshold:g}")
    ax.set_yscale("log")
    ax.set_xlabel("k")
    ax.set_ylabel("J(x(k))")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(True, which="major", alpha=0.3)


def cost_figure(path: str, curves: dict, title: str, threshold=None) -> None:
    fig = Figure(figsize=(6.4, 4.0))
    _cost_axes(fig.add_subplot(1, 1, 1), curves, title, threshold)
    fig.tight_layout()
    _save(fig, path)


def _positions_axes(ax, positions, targets, title, numbered=True):
    ax.scatter(targets[:, 0], targets[:, 1], marker="s", s=30, color="black", label="targets p_j")
    positions = np.asarray(positions, dtype=float)
    finite = np.isfinite(positions).all(axis=-1)
    ax.scatter(positions[finite, 0], positions[finite, 1], s=90, color="lightgrey", edgecolors="grey",
               label="robots x_i")
    if numbered:
        for i in np.flatnonzero(finite):
            ax.annotate(str(i + 1), positions[i], ha="center", va="center", fontsize=7)
    ax.set_title(title, fontsize=9)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)


def positions_figure(path: str, snapshots: dict, targets, title: str) -> None:
    """One panel per snapshot step (Figs 6 and 8)."""
    steps = sorted(snapshots)
    fig = Figure(figsize=(3.0 * len(steps), 3.2))
    for index, k in enumerate(steps):
        ax = fig.add_subplot(1, len(steps), index + 1)
        _positions_axes(ax, snapshots[k], np.asarray(targets), f"k = {k}")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    _save(fig, path)


def initial_target_figure(path: str, x0, targets) -> None:
    """Fig 5: (a) initial positions, (b) target positions."""
    fig = Figure(figsize=(7.0, 3.4))
    x0 = np.asarray(x0, dtype=float)
    targets = np.asarray(targets, dtype=float)
    ax = fig.add_subplot(1, 2, 1)
    _positions_axes(ax, x0, targets[:0], "(a) initial positions x_i(0)")
    ax = fig.add_subplot(1, 2, 2)
    ax.scatter(targets[:, 0], targets[:, 1], marker="s", s=30, color="black")
    for j, p in enumerate(targets):
        ax.annotate(f"p{j + 1}", p, textcoords="offset points", xytext=(5, 5), fontsize=7)
    ax.set_title("(b) target positions p_j", fontsize=9)
    ax.grid(True, alpha=0.3)
    for axis in fig.axes:
        axis.set_xlim(0, 100)
        axis.set_ylim(30, 100)
        axis.set_aspect("equal", adjustable="box")
    fig.tight_layout()
    _save(fig, path)


def draw_all(out_dir: str, role: dict, consensus: dict, x0, targets) -> dict:
    """Write fig4..fig9.png into out_dir; returns {figure: file name}."""
    names = {}

    def target(name):
        names[name] = f"{name}.png"
        return os.path.join(out_dir, names[name])

    rc = role["controllers"]
    cost_figure(target("fig4"), {"standard": rc["standard"]["cost"]},
                "Fig 4: standard controller, role assignment (Table 1)")
    initial_target_figure(target("fig5"), x0, targets)
    positions_figure(target("fig6"), {k: v for k, v in rc["modified"]["snapshots"].items() if k},
                     targets, "Fig 6: modified controller, role assignment")
    cost_figure(target("fig7"), {c: rc[c]["cost"] for c in rc},
                "Fig 7: role assignment, three controllers")
    cc = consensus["controllers"]
    positions_figure(target("fig8"), {k: v for k, v in cc["modified"]["snapshots"].items() if k},
                     targets, "Fig 8: modified controller, consensus")
    cost_figure(target("fig9"), {c: cc[c]["cost"] for c in cc},
                "Fig 9: consensus, three controllers", threshold=5.0)
    return names
