"""``bcast simulate`` and ``bcast bench``.

``simulate`` runs the batched engine (:mod:`sim.engine`) and prints a readable
summary (the gains and e in force, defaults labelled; convergence-time stats
with the sample std, ddof=1), or with ``--json`` one JSON object (full
configuration, per-run convergence times / divergence, stats).  ``--out DIR``
writes ``histories.npz``, ``cost.png`` (J(x(k)) on a log scale: the even-k,
unperturbed states x(2j) as the line, every k faintly behind) and ``paths.png``
(run 0's robot paths with a legend, start circles, end squares and the targets
as stars); each file is written atomically.
"""
from __future__ import annotations

import json
import os
import sys
import tempfile

import numpy as np

from bcast.errors import InputError
from bcast.options import (
    add_gain_options,
    add_perturbation_option,
    add_task_options,
    default_e,
    default_gains_spec,
    gains_from_args,
    nonnegative_int,
    perturbation_from_args,
    positive_int,
    task_from_args,
)
from sim.config import DEFAULT_BOUND, DEFAULT_RADIUS, EQ13_NOTE
from sim.controllers import CDRM_READING, CONTROLLER_NAMES, FEEDBACK_NAMES, LIMIT_NAMES

#: Bytes of positions recorded for the --out path plot (steps subsampled to fit).
PLOT_POSITION_BYTES = 128 * 2**20


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="simulate the broadcast control system (eqs. (1)-(8)), many runs at once",
        description="Simulate the standard (eq. (4)), modified (eqs. (7)-(8)) or CDRM "
        "controller. " + CDRM_READING + ". Axis order of every array: (runs, steps, robots, dims).",
    )
    add_task_options(p)
    add_gain_options(p)
    p.add_argument("--controller", choices=CONTROLLER_NAMES, default="modified",
                   help="standard = eq. (4); modified = eqs. (7)-(8), needs --e; "
                   "cdrm = constant-distance random movement (an interpretation, READING.md)")
    p.add_argument("--e", type=float, default=None,
                   help="saturation level e of gamma, eq. (7) (> 0; modified only; default the paper's: "
                   "1 for consensus, Table 1's 0.5 otherwise)")
    p.add_argument("--c-bar", dest="c_bar", type=float, default=None,
                   help="CDRM constant random-movement length (cdrm only; interpretation; default c(0) = c0)")
    p.add_argument("--limit", choices=LIMIT_NAMES, default=None,
                   help="modified only: elementwise (default) = the paper's gamma; euclidean = project each "
                   "robot's d onto the ball of radius e (beyond the paper)")
    p.add_argument("--feedback", choices=FEEDBACK_NAMES, default="identity",
                   help="global controller f of eq. (5): identity, log, quantize (--q), noise (--sigma)")
    p.add_argument("--q", type=float, default=None, help="quantisation step (> 0), --feedback quantize only")
    p.add_argument("--sigma", type=float, default=None, help="measurement-noise std (>= 0), --feedback noise only")
    add_perturbation_option(p)
    p.add_argument("--runs", type=positive_int, default=1, help="independent runs (default 1)")
    p.add_argument("--iters", type=nonnegative_int, default=2000, help="steps K (default 2000)")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="seed of SeedSequence(seed).spawn(runs)")
    p.add_argument("--threshold", type=float, default=None,
                   help="convergence time = first k with J(x(k)) <= threshold (Table 3 uses 5); the summary "
                   "gives min, median, mean, std (sample, ddof=1; n/a below 2 converged runs) and max")
    p.add_argument("--radius", type=float, default=None,
                   help=f"role-assignment success radius (default {DEFAULT_RADIUS}); only for tasks with "
                   "targets (refused for --task-expr)")
    p.add_argument("--bound", type=float, default=DEFAULT_BOUND,
                   help=f"a run diverges when max|x| exceeds this (default {DEFAULT_BOUND:g})")
    p.add_argument("--json", action="store_true",
                   help="print one JSON summary object (stats.std is the sample std, ddof=1; null below 2 "
                   "converged runs)")
    p.add_argument("--out", metavar="DIR",
                   help="write histories.npz, cost.png (J at even k, every k faintly), paths.png (run 0) into DIR")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)

    b = subparsers.add_parser(
        "bench",
        help="measure engine speed and memory as ratios/medians within one run",
        description="Batch throughput vs a per-run loop, role assignment, a 10,000-robot swarm, "
        "and peak memory for 10,000 runs.",
    )
    b.add_argument("--quick", action="store_true",
                   help="small sizes (seconds, not minutes); the full-size targets are then not judged")
    b.add_argument("--repeats", type=positive_int, default=3, help="repeats per timing (median)")
    b.add_argument("--json", action="store_true", help="print the results as JSON")
    b.set_defaults(func=run_bench)


def _default_e(args, task_name):
    """The paper's e when --controller modified has no --e (bcast.options.default_e)."""
    if args.e is not None or args.controller != "modified":
        return args.e
    return default_e(task_name)


def _check_out_dir(path) -> None:
    """Refuse an unusable --out before simulating, without creating anything."""
    target = os.path.abspath(path)
    if os.path.exists(target):
        if not os.path.isdir(target):
            raise InputError(f"--out {path!r} exists and is not a directory")
        probe = target
    else:
        probe = os.path.dirname(target)
        while not os.path.exists(probe):
            probe = os.path.dirname(probe)
        if not os.path.isdir(probe):
            raise InputError(f"cannot create --out directory {path!r}: {probe!r} is not a directory")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise InputError(f"cannot write --out directory {path!r}: {probe!r} is not writable")


def run(args) -> int:
    from sim.config import MAX_RECORD_BYTES
    from sim.engine import simulate

    for name in ("e", "c_bar", "q", "sigma", "threshold", "radius", "bound"):
        value = getattr(args, name)
        if value is not None and np.isnan(value):
            raise InputError(f"--{name.replace('_', '-')} must be a number, got nan")
    task = task_from_args(args)
    gains = gains_from_args(args, task.name)
    perturbation = perturbation_from_args(args)
    record = False
    if args.out:
        _check_out_dir(args.out)
        # Histories are kept only for --out (the summaries need none of them).
        history_bytes = 8 * args.runs * ((args.iters + 1) + args.iters // 2)
        budget = min(PLOT_POSITION_BYTES, MAX_RECORD_BYTES - history_bytes)
        if budget < 2 * 8 * args.runs * task.N * task.n:
            raise InputError(
                f"--out would record {history_bytes / 2**20:.0f} MiB of J and ahat histories "
                f"(limit {MAX_RECORD_BYTES / 2**20:.0f} MiB); use fewer --runs or --iters, or drop --out"
            )
        record = list(_plot_steps(args.runs, args.iters, task.N, task.n, budget))
    result = simulate(
        task, controller=args.controller, gains=gains, e=_default_e(args, task.name), c_bar=args.c_bar, limit=args.limit,
        feedback=args.feedback, q=args.q, sigma=args.sigma, perturbation=perturbation, runs=args.runs,
        iters=args.iters, seed=args.seed, threshold=args.threshold, radius=args.radius, bound=args.bound,
        record_positions=record, record_cost=bool(args.out), record_ahat=bool(args.out),
        progress=not (args.json or args.quiet),
    )
    if args.out:
        write_outputs(result, task, args.out)
    if args.json:
        print(result.to_json())
    else:
        print(summary_text(result, gains_note=_gains_note(args, task.name),
                           e_note=_e_note(args, task.name)))
    return 0


def _gains_note(args, task_name):
    """Where the gains came from, when the user did not give them all."""
    if args.gains is not None or (args.a_expr is not None and args.c_expr is not None):
        return None
    from theory.gains import CONSENSUS_GAINS, gains_spec_string

    paper = ("the paper's consensus gains" if default_gains_spec(task_name) == gains_spec_string(CONSENSUS_GAINS)
             else "Table 1's")
    which = "" if args.a_expr is None and args.c_expr is None else (" c" if args.a_expr is not None else " a")
    return f"default{which}: {paper}"


def _e_note(args, task_name):
    if args.controller == "modified" and args.e is None:
        return "default: the paper's e for consensus" if task_name == "consensus" else "default: Table 1's e"
    return None


def _number(value) -> str:
    return f"{value:g}"


def _schedule_text(name, spec) -> str:
    """One schedule of the configuration's ``gains`` as a formula of k."""
    kind = spec.get("kind")
    if kind == "expression":
        return f"{name}(k) = {spec['expression']}"
    if kind == "constant":
        return f"{name}(k) = {_number(spec['value'])}"
    if kind == "paired-power-law":
        shift = f" + {_number(spec['shift'])}" if spec["shift"] else ""
        family = f" ({spec['family']})" if spec.get("family") else ""
        return f"{name}(k) = {_number(spec['scale'])}/(k//2 + 1{shift})^{_number(spec['exponent'])}{family}"
    return f"{name}(k): {kind} {dict((key, v) for key, v in spec.items() if key != 'kind')}"


def gains_text(gains: dict) -> str:
    """The configuration's gains as ``--gains`` text when they are Table 1's form, else as formulas."""
    a, c = gains["a"], gains["c"]
    if (a.get("kind") == c.get("kind") == "paired-power-law" and not a.get("family") and not c.get("family")
            and c["shift"] == 0):
        return ",".join(f"{key}={_number(value)}" for key, value in (
            ("a0", a["scale"]), ("av", a["shift"]), ("ap", a["exponent"]), ("c0", c["scale"]), ("cp", c["exponent"])))
    return f"{_schedule_text('a', a)}; {_schedule_text('c', c)}"


def _plot_steps(runs, iters, N, n, budget=PLOT_POSITION_BYTES):
    per_step = 8 * runs * N * n
    count = int(max(2, min(iters + 1, budget // max(1, per_step))))
    return np.unique(np.linspace(0, iters, count).round().astype(int))


def summary_text(result, gains_note=None, e_note=None) -> str:
    """The readable summary of ``bcast simulate``; the notes say where defaulted gains / e came from."""
    cfg = result.config
    st = result.stats()
    lines = [
        f"task {cfg['task']['name']} (N={cfg['task']['N']}, n={cfg['task']['n']}), controller "
        f"{cfg['controller']}"
        + (f", e={cfg['e']}" + (f" ({e_note})" if e_note else "") if cfg["controller"] == "modified" else "")
        + (f", limit={cfg['limit']}" if cfg["controller"] == "modified" else "")
        + (f", c_bar={cfg['c_bar']}" if cfg["controller"] == "cdrm" else ""),
        f"gains: {gains_text(cfg['gains'])}" + (f" ({gains_note})" if gains_note else ""),
        f"runs {cfg['runs']}, iters {cfg['iters']}, seed {cfg['seed']}, perturbation "
        f"{cfg['perturbation']['name']}, feedback {cfg['feedback']['name']}",
        f"diverged: {st['diverged']} of {st['runs']}"
        + (
            f" (first at k={int(result.divergence_step[result.diverged].min())})"
            if st["diverged"]
            else ""
        ),
    ]
    if st["converged"] is None:
        lines.append("convergence: no --threshold given")
    else:
        lines.append(f"converged (J <= {cfg['threshold']}): {st['converged']} of {st['runs']}")
        if st["converged"]:
            std = "n/a (fewer than 2 converged runs)" if st["std"] is None else f"{st['std']:.1f}"
            lines.append(
                f"convergence time: min {st['min']:.0f}, median {st['median']:.0f}, mean {st['mean']:.1f}, "
                f"std (sample, ddof=1) {std}, max {st['max']:.0f}"
            )
    if result.success is not None:
        lines.append(f"success (each target has exactly one robot within {cfg['radius']}): "
                     f"{st['success']} of {st['runs']}")
    sat = result.saturation_fraction[np.isfinite(result.saturation_fraction)]
    if sat.size and cfg["controller"] == "modified":
        lines.append(f"saturation active on {100 * sat.mean():.1f}% of deterministic steps (mean over runs)")
    finite = result.final_cost[np.isfinite(result.final_cost)]
    if finite.size:
        lines.append(f"final J: median {np.median(finite):.6g} (over {finite.size} runs with finite J)")
    if cfg["controller"] == "cdrm":
        lines.append("note: " + CDRM_READING)
    return "\n".join(lines)


def _atomic_write(path, write):
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=".tmp-", suffix=os.path.basename(path))
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the file ordinary permissions
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_outputs(result, task, out_dir) -> None:
    """histories.npz, cost.png and paths.png in ``out_dir``, each written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create --out directory {out_dir!r}: {exc.strerror}") from None
    arrays = {
        "final_positions": result.final_positions,
        "final_cost": result.final_cost,
        "diverged": result.diverged,
        "divergence_step": result.divergence_step,
        "saturation_fraction": result.saturation_fraction,
        "config_json": np.array(json.dumps(result.config)),
    }
    for name in ("cost", "ahat", "positions", "position_steps", "convergence_time", "success"):
        value = getattr(result, name)
        if value is not None:
            arrays[name] = value
    _atomic_write(os.path.join(out_dir, "histories.npz"), lambda h: np.savez_compressed(h, **arrays))

    if result.cost is not None:
        _atomic_write(os.path.join(out_dir, "cost.png"), _cost_figure(plt, result))
    if result.positions is not None:
        _atomic_write(os.path.join(out_dir, "paths.png"), _paths_figure(plt, result, task))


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


def run_bench(args) -> int:
    from sim.bench import format_table, run_all

    results = run_all(quick=args.quick, repeats=args.repeats, stream=None if args.json else sys.stderr)
    if args.json:
        print(json.dumps(results))
    else:
        print(format_table(results))
    return 0


__all__ = ["register", "run", "run_bench", "summary_text", "write_outputs", "EQ13_NOTE"]
