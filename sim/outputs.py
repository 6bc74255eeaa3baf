"""The figures of a simulation and what ``simulate --out DIR`` writes.

``histories.npz`` holds every field of the :class:`~bcast.sim.result.SimulationResult`
that is not None, plus ``config_json``.  The two figures, built as
:class:`matplotlib.figure.Figure` objects (no pyplot state; also what
``SimulationResult.plot`` returns):

- :func:`cost_figure`: J(x(k)) on a log scale (the even-k, unperturbed states x(2j)
  as the line, every k faintly behind);
- :func:`paths_figure`: run 0's robot paths on equal axes, start circles (drawn over
  every path, rings of growing size where starts coincide), end squares, the targets
  as stars and x* as crosses when the caller gives it (a minimiser proven by C3,
  :func:`star_positions`; never guessed here).

Titles name the task as the user wrote it (``config["task"]["label"]``, shortened).
:func:`write_outputs` publishes ``histories.npz``, ``cost.<format>`` and
``paths.<format>`` together (:class:`bcast.files.StagedOutput`); :data:`FORMATS`
are the figure formats.
"""
from __future__ import annotations

import os

import numpy as np

from bcast.errors import InputError
from bcast.files import StagedOutput

#: Figure formats of every figure-writing command (``--format``).
FORMATS = ("png", "svg", "pdf")
DPI = 120
#: Robots named one by one in the paths legend (more are described, not listed).
LEGEND_ROBOTS = 10
#: Characters of the task's text shown in a title.
TITLE_TEXT = 70
#: Characters per line of the task's text in the figures' titles (wider ones are cut off at the edges);
#: the paths figure's axes share the figure with the legend.
COST_TITLE_WIDTH = 100
PATHS_TITLE_WIDTH = 48


def figure_format(format) -> str:
    """``format`` when it is one of :data:`FORMATS`; InputError (one line) otherwise."""
    if format not in FORMATS:
        raise InputError(f"format must be one of {', '.join(FORMATS)}, got {format!r}")
    return format


def output_files(format: str = "png") -> tuple[str, ...]:
    """The files of ``simulate --out`` in publishing order: histories.npz, cost.<format>, paths.<format>."""
    figure_format(format)
    return ("histories.npz", f"cost.{format}", f"paths.{format}")


#: The files of ``simulate --out`` with the default format.
OUTPUT_FILES = output_files()


def wrapped(text: str, width: int) -> str:
    """``text`` on lines of at most ``width`` characters (a title that fits its figure)."""
    import textwrap

    return "\n".join(textwrap.wrap(text, width)) or text


def task_title(task: dict) -> str:
    """The task of a configuration's ``task`` entry as written (the text, shortened), with its sizes."""
    from bcast.display import short_label

    text = short_label(task.get("label") or task.get("params", {}).get("expression") or task["name"], TITLE_TEXT)
    label = f"J = {text}" if task.get("name") == "expression" else text
    return f"{label} (N={task['N']}, n={task['n']})"


def save(fig, handle, format: str = "png") -> None:
    """Write ``fig`` to the binary ``handle`` in ``format`` (reproducible: no creation date in the file)."""
    metadata = {"Software": None} if format == "png" else {"Creator": None} if format == "svg" else {
        "Creator": None, "Producer": None, "CreationDate": None}
    fig.savefig(handle, format=format, dpi=DPI, bbox_inches="tight", metadata=metadata)


def write_outputs(result, task, out_dir, *, format: str = "png", x_star=None) -> None:
    """histories.npz, cost.<format> and paths.<format> in ``out_dir``, published together.

    ``x_star`` (N, n), optional: the minimiser to mark on the paths (:func:`star_positions`).
    """
    names = output_files(format)
    if result.final_cost.size == 0:  # a budget ended the simulation before its first run: no figure to draw
        names = names[:1]
    with StagedOutput(out_dir, names) as staging:
        with open(os.path.join(staging, names[0]), "wb") as handle:
            result.save(handle)
        if result.final_cost.size == 0:
            return
        if result.cost is not None:
            with open(os.path.join(staging, names[1]), "wb") as handle:
                save(cost_figure(result), handle, format)
        if result.positions is not None:
            with open(os.path.join(staging, names[2]), "wb") as handle:
                save(paths_figure(result, targets=getattr(task, "targets", None), x_star=x_star), handle, format)


def star_positions(x_star, N: int, n: int) -> np.ndarray | None:
    """x* as an (N, n) array from what a caller gives: positions, or a C3 verdict (or a report holding one).

    A verdict gives its ``data["x_star"]`` only when it holds (C3 proved x* a stable minimiser);
    an unknown or failed C3 is refused, so no unproven point is drawn as x*.
    """
    if x_star is None:
        return None
    verdict = x_star["C3"] if hasattr(x_star, "verdicts") else x_star
    if hasattr(verdict, "verdict") and hasattr(verdict, "data"):
        proven = verdict_x_star(verdict, N, n) if verdict.verdict == "holds" else None
        if proven is None:
            raise InputError(f"x_star: C3 is {verdict.verdict}, so there is no proven x* to mark; "
                             "give the positions instead, or none")
        return proven
    try:
        array = np.asarray(x_star, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"x_star must be positions of shape ({N}, {n}) or a C3 verdict that holds") from None
    if array.size != N * n or not np.isfinite(array).all():
        raise InputError(f"x_star must be {N * n} finite coordinates ({N} robots of {n}), got shape {array.shape}")
    return array.reshape(N, n)


def verdict_x_star(verdict, N: int, n: int) -> np.ndarray | None:
    """The x* a C3 verdict that holds proved, as (N, n): its ``data["x_star"]``, else the ``x_star`` of
    its kernel certificate (exact decimals; both robot-major, the order of ``x_<i>_<d>``); None when it
    carries none."""
    from fractions import Fraction

    candidates = [verdict.data.get("x_star")]
    candidates += [(proof.get("data") or {}).get("x_star") for proof in (verdict.certificate or {}).get("proofs", [])]
    for values in candidates:
        if isinstance(values, list) and len(values) == N * n:
            point = np.array([float(Fraction(str(v))) for v in values]).reshape(N, n)
            if np.isfinite(point).all():
                return point
    return None


def _figure(size):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)  # a canvas of its own: no pyplot, no global backend
    return fig


def cost_figure(result):
    """J(x(k)) on a log scale: x(2j) (even k, unperturbed) as the line, every k faintly behind it.

    The odd-k states x(2j) + c(2j) beta(2j) are perturbed, so J at every k zigzags into a band;
    the even-k line is the trajectory the deterministic steps drive.  Needs the cost history.
    """
    from matplotlib.lines import Line2D
    from matplotlib.ticker import MaxNLocator

    if result.cost is None:
        raise InputError("this result has no cost history to plot; simulate with record_cost=True")
    fig = _figure((7.5, 4.2))
    ax = fig.subplots()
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
    ax.set_title(wrapped(f"{task_title(cfg['task'])}, {cfg['controller']} controller", COST_TITLE_WIDTH)
                 + f"\n{shown} of {R} runs shown (one colour each), {n_div} of {R} diverged; line: J at even k "
                 "(unperturbed), faint: every k", fontsize=9)
    if cfg.get("threshold") is not None and cfg["threshold"] > 0:
        ax.axhline(cfg["threshold"], color="k", ls="--", lw=0.8)
        handles.append(Line2D([], [], color="k", ls="--", lw=0.8, label=f"threshold {cfg['threshold']:g}"))
    ax.legend(handles=handles, loc="best", fontsize=7)
    fig.tight_layout()
    return fig


def _last_finite(track):
    """Index of the last step of ``track`` (steps, dims) with a finite position, or None."""
    seen = np.flatnonzero(np.isfinite(track).all(axis=-1))
    return int(seen[-1]) if seen.size else None


def _ring_sizes(points: np.ndarray, span: float, base: float, step: float) -> np.ndarray:
    """Marker sizes so that coinciding points stay visible: each point one ring larger than every earlier
    point within a marker's width of it (points (M, 2) in data units; a marker is about 2% of ``span``,
    the extent of everything drawn)."""
    finite = np.isfinite(points).all(axis=1)
    near = 0.02 * span if span > 0 else 1e-12
    sizes = np.full(len(points), base)
    for i in range(len(points)):
        if not finite[i]:
            continue
        close = [j for j in range(i) if finite[j] and np.abs(points[j] - points[i]).max() <= near]
        if close:
            sizes[i] = max(sizes[j] for j in close) + step
    return sizes


def paths_figure(result, *, targets=None, x_star=None):
    """Run 0's robot paths: one colour per robot, start (circle) and end (square) markers, targets (stars), x*.

    Two or more coordinates: coordinates 1 and 2 on equal axes; one coordinate: x_1 against k.
    ``targets`` default to the configuration's; ``x_star`` (positions or a C3 verdict that holds,
    :func:`star_positions`) is marked only when given.  Needs recorded positions.
    """
    from matplotlib.lines import Line2D

    if result.positions is None:
        raise InputError("this result has no recorded positions to plot; simulate with record_positions='all' "
                         "(or a list of steps)")
    cfg = result.config
    pos = result.positions[0]  # run 0: (steps, robots, dims)
    ks = np.asarray(result.position_steps)
    N, n = pos.shape[1], pos.shape[2]
    if targets is None and isinstance(cfg["task"].get("targets"), (list, np.ndarray)):
        targets = cfg["task"]["targets"]
    stars = star_positions(x_star, N, n)
    shown = min(N, 200)
    named = shown <= LEGEND_ROBOTS
    two_d = n >= 2
    fig = _figure((7.5, 5.5))
    ax = fig.subplots()
    colors = [_robot_color(i, shown) for i in range(shown)]
    starts = np.array([(pos[0, i, 0], pos[0, i, 1]) if two_d else (ks[0], pos[0, i, 0]) for i in range(shown)])
    robot_handles = []
    with np.errstate(all="ignore"):
        for i in range(shown):
            track = pos[:, i, :]
            last = _last_finite(track)
            xs, ys = (track[:, 0], track[:, 1]) if two_d else (ks, track[:, 0])
            (line,) = ax.plot(xs, ys, lw=0.9, color=colors[i], label=f"robot {i + 1}" if named else None, zorder=2)
            if last is not None:
                ax.plot(xs[last], ys[last], "s", ms=6, color=colors[i], mec="k", mew=0.5, zorder=5)
            if named:
                robot_handles.append(line)
        # the starts last, over every path, in rings where they coincide
        # the extent of what is drawn, in the plotted coordinates (x_1, x_2), or (k, x_1) for one coordinate
        values = pos[:, :shown, :2].reshape(-1, 2) if two_d else pos[:, :shown, 0].reshape(-1, 1)
        values = values[np.isfinite(values).all(axis=1)]
        span = float(np.ptp(values, axis=0).max()) if len(values) > 1 else 0.0
        for i, size in enumerate(_ring_sizes(starts, span, 6.0, 3.5)):
            ax.plot(*starts[i], "o", ms=size, mfc="none", mec=colors[i], mew=1.6, zorder=7 + (shown - i) / shown)
    handles = list(robot_handles)
    if not named:
        handles.append(Line2D([], [], color="0.4", lw=0.9, label=f"{shown} robots, one colour each"))
    handles += [
        Line2D([], [], ls="none", marker="o", ms=6, mfc="none", mec="0.2", mew=1.5,
               label="start x_i(0) (rings where starts coincide)"),
        Line2D([], [], ls="none", marker="s", ms=6, color="0.5", mec="k", mew=0.5,
               label=f"end x_i({int(ks[-1])})" if result.divergence_step[0] < 0 else "end: last finite position"),
    ]
    if targets is not None:
        t = np.asarray(targets, dtype=float)[:shown]  # the shown robots' targets (p_j for j <= shown)
        tx, ty = (t[:, 0], t[:, 1]) if two_d else (np.full(t.shape[0], ks[-1]), t[:, 0])
        ax.plot(tx, ty, "*", ms=13, color="gold", mec="k", mew=0.8, zorder=4)  # under the end squares
        if t.shape[0] <= 20:
            for j, (u, v) in enumerate(zip(tx, ty)):
                ax.annotate(f"p{j + 1}", (u, v), textcoords="offset points", xytext=(6, 6), fontsize=8, zorder=6)
        handles.append(Line2D([], [], ls="none", marker="*", ms=13, color="gold", mec="k", mew=0.8,
                              label="targets p_j"))
    if stars is not None:
        s = stars[:shown]
        sx, sy = (s[:, 0], s[:, 1]) if two_d else (np.full(s.shape[0], ks[-1]), s[:, 0])
        for i in range(s.shape[0]):
            ax.plot(sx[i], sy[i], "X", ms=9, color=colors[i], mec="k", mew=0.7, zorder=6)
        handles.append(Line2D([], [], ls="none", marker="X", ms=9, color="0.5", mec="k", mew=0.7,
                              label="x*_i (C3's minimiser)"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0)
    ax.set_xlabel("x_1" if two_d else "k")
    ax.set_ylabel("x_2" if two_d else "x_1")
    if two_d:
        ax.set_aspect("equal", adjustable="datalim")
    k_div = int(result.divergence_step[0])
    # the task's text wrapped on lines of its own: beside the legend the axes are narrow
    ax.set_title(wrapped(task_title(cfg['task']), PATHS_TITLE_WIDTH) + "\nrobot paths, run 0"
                 + (" (first 200 robots)" if N > 200 else "") + (f", diverged at k={k_div}" if k_div >= 0 else "")
                 + (", coordinates 1-2" if n > 2 else ""), fontsize=10)
    fig.tight_layout()
    return fig


def _robot_color(i: int, shown: int):
    import matplotlib

    return matplotlib.colormaps["tab10"](i) if shown <= 10 else matplotlib.colormaps["turbo"](i / max(1, shown - 1))
