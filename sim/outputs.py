"""What ``simulate --out DIR`` writes: ``histories.npz``, ``cost.png`` and ``paths.png``.

``histories.npz`` holds every field of the :class:`~bcast.sim.result.SimulationResult`
that is not None, plus ``config_json``.  ``cost.png`` shows J(x(k)) on a log scale
(the even-k, unperturbed states x(2j) as the line, every k faintly behind);
``paths.png`` run 0's robot paths with start circles, end squares and the targets
as stars.  The files are published together (:class:`bcast.files.StagedOutput`).
"""
from __future__ import annotations

import os

import numpy as np

from bcast.files import StagedOutput

OUTPUT_FILES = ("histories.npz", "cost.png", "paths.png")


def write_outputs(result, task, out_dir) -> None:
    """histories.npz, cost.png and paths.png in ``out_dir``, published together."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with StagedOutput(out_dir, OUTPUT_FILES) as staging:
        with open(os.path.join(staging, "histories.npz"), "wb") as handle:
            result.save(handle)
        if result.cost is not None:
            with open(os.path.join(staging, "cost.png"), "wb") as handle:
                _cost_figure(plt, result)(handle)
        if result.positions is not None:
            with open(os.path.join(staging, "paths.png"), "wb") as handle:
                _paths_figure(plt, result, task)(handle)


#: Robots named one by one in the paths legend (more are described, not listed).
LEGEND_ROBOTS = 10


def _save(plt, fig):
    def write(handle):
        fig.savefig(handle, format="png", dpi=120, bbox_inches="tight")
        plt.close(fig)

    return write


def _cost_figure(plt, result):
    """J(x(k)) on a log scale: x(2j) (even k, unperturbed) as the line, every k faintly behind it.

    The odd-k states x(2j) + c(2j) beta(2j) are perturbed, so J at every k zigzags into a band;
    the even-k line is the trajectory the deterministic steps drive.
    """
    from matplotlib.lines import Line2D
    from matplotlib.ticker import MaxNLocator

    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    R, steps = result.cost.shape
    shown = min(R, 50)
    k = np.arange(steps)
    even = k[::2]
    handles = [
        Line2D([], [], color="0.2", lw=1.3, label="J(x(k)) at even k: the unperturbed x(2j)"),
        Line2D([], [], color="0.2", lw=0.6, alpha=0.3, label="J(x(k)) at every k (odd k: perturbed x(2j) + c beta)"),
    ]
    marked = False
    with np.errstate(all="ignore"):
        for r in range(shown):
            J = np.where(np.isfinite(result.cost[r]) & (result.cost[r] > 0), result.cost[r], np.nan)
            (line,) = ax.plot(k, J, lw=0.6, alpha=0.3, zorder=1)
            ax.plot(even, J[::2], lw=1.3, color=line.get_color(), zorder=2)
            k_div = int(result.divergence_step[r])
            if k_div >= 0:
                # NaN after divergence; mark k_div at the last plottable J before it.
                seen = np.flatnonzero(np.isfinite(J[: k_div + 1]))
                if seen.size:
                    ax.plot([k_div], [J[seen[-1]]], "x", ms=7, mew=1.5, color=line.get_color(), zorder=3)
                    marked = True
    if marked:
        handles.append(Line2D([], [], color="0.2", ls="none", marker="x", ms=7, mew=1.5,
                              label="diverged at k (frozen, NaN after)"))
    ax.set_yscale("log")
    shown_div = result.divergence_step[:shown]
    # All shown runs diverged: zoom onto the steps that exist rather than an empty 0..K.
    k_max = steps - 1 if (shown_div < 0).any() else int(shown_div.max())
    ax.set_xlim(0, max(1, k_max) * 1.03 + 0.3)  # room for a divergence mark at k_max
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("k" if k_max == steps - 1 else f"k (every shown run diverged by k={k_max}; K={steps - 1})")
    ax.set_ylabel("J(x(k))")
    n_div = int(result.diverged.sum())
    cfg = result.config
    ax.set_title(f"{cfg['task']['name']}, {cfg['controller']} controller: {shown} of {R} runs shown (one colour "
                 f"each), {n_div} of {R} diverged\nline: J at even k (unperturbed); faint: every k", fontsize=9)
    if cfg.get("threshold") is not None and cfg["threshold"] > 0:
        ax.axhline(cfg["threshold"], color="k", ls="--", lw=0.8)
        handles.append(Line2D([], [], color="k", ls="--", lw=0.8, label=f"threshold {cfg['threshold']:g}"))
    ax.legend(handles=handles, loc="best", fontsize=7)
    fig.tight_layout()
    return _save(plt, fig)


def _last_finite(track):
    """Index of the last step of ``track`` (steps, dims) with a finite position, or None."""
    seen = np.flatnonzero(np.isfinite(track).all(axis=-1))
    return int(seen[-1]) if seen.size else None


def _paths_figure(plt, result, task):
    """Run 0's robot paths: one colour per robot, start (circle) and end (square) markers, targets (stars)."""
    from matplotlib.lines import Line2D

    pos = result.positions[0]  # run 0: (steps, robots, dims)
    ks = np.asarray(result.position_steps)
    N = pos.shape[1]
    shown = min(N, 200)
    named = shown <= LEGEND_ROBOTS
    two_d = task.n >= 2
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    robot_handles = []
    with np.errstate(all="ignore"):
        for i in range(shown):
            track = pos[:, i, :]
            last = _last_finite(track)
            xs, ys = (track[:, 0], track[:, 1]) if two_d else (ks, track[:, 0])
            color = plt.cm.tab10(i) if shown <= 10 else plt.cm.turbo(i / max(1, shown - 1))
            (line,) = ax.plot(xs, ys, lw=0.9, color=color, label=f"robot {i + 1}" if named else None)
            ax.plot(xs[0], ys[0], "o", ms=6, color=color, mfc="white", mec=color, mew=1.5, zorder=3)
            if last is not None:
                ax.plot(xs[last], ys[last], "s", ms=6, color=color, mec="k", mew=0.5, zorder=5)
            if named:
                robot_handles.append(line)
    targets = getattr(task, "targets", None)
    handles = list(robot_handles)
    if not named:
        handles.append(Line2D([], [], color="0.4", lw=0.9, label=f"{shown} robots, one colour each"))
    handles += [
        Line2D([], [], ls="none", marker="o", ms=6, mfc="white", mec="0.2", mew=1.5, label="start x_i(0)"),
        Line2D([], [], ls="none", marker="s", ms=6, color="0.5", mec="k", mew=0.5,
               label=f"end x_i({int(ks[-1])})" if result.divergence_step[0] < 0 else "end: last finite position"),
    ]
    if targets is not None:
        t = np.asarray(targets)[:shown]  # the shown robots' targets (p_j for j <= shown)
        tx, ty = (t[:, 0], t[:, 1]) if two_d else (np.full(t.shape[0], ks[-1]), t[:, 0])
        ax.plot(tx, ty, "*", ms=13, color="gold", mec="k", mew=0.8, zorder=4)  # under the end squares
        if t.shape[0] <= 20:
            for j, (u, v) in enumerate(zip(tx, ty)):
                ax.annotate(f"p{j + 1}", (u, v), textcoords="offset points", xytext=(6, 6), fontsize=8, zorder=6)
        handles.append(Line2D([], [], ls="none", marker="*", ms=13, color="gold", mec="k", mew=0.8,
                              label="targets p_j"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0)
    ax.set_xlabel("x_1" if two_d else "k")
    ax.set_ylabel("x_2" if two_d else "x_1")
    k_div = int(result.divergence_step[0])
    ax.set_title(f"{result.config['task']['name']}: robot paths, run 0" + (" (first 200 robots)" if N > 200 else "")
                 + (f", diverged at k={k_div}" if k_div >= 0 else "")
                 + (", coordinates 1-2" if task.n > 2 else ""), fontsize=10)
    fig.tight_layout()
    return _save(plt, fig)
