"""The one result object of a simulation, python-control style.

Axis order everywhere: (runs, steps, robots, dims).  Steps k run 0..K with
K = ``iters``; every k (even and odd) is a step of eq. (1).
"""
from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np


@dataclass(repr=False)
class SimulationResult:
    """Outcome of ``simulate`` for ``runs`` independent runs (``bcast.simulate``).

    Axis order of every array: (runs, steps, robots, dims); R = runs, K = iters, S = recorded
    position steps, N robots, n dims. The fields, in the order they are stored:

    Parameters
    ----------
    cost : ndarray (R, K+1) or None
        J(x(k)) for k = 0..K (None with ``record_cost=False``); NaN after a run's divergence step
        (the run is frozen).
    positions : ndarray (R, S, N, n) or None
        The states x(k) at the steps ``position_steps``; NaN after the divergence step.
    position_steps : ndarray (S,) or None
        The steps k at which ``positions`` were recorded.
    final_positions : ndarray (R, N, n)
        The last state: x(K), or x(k_div) for a diverged run.
    final_cost : ndarray (R,)
        J at the last step reached (K or k_div).
    convergence_time : ndarray (R,) of int or None
        The first k with J(x(k)) <= threshold, ``bcast.NEVER`` (-1) if never, in Python and in
        JSON; None when no threshold was given.
    diverged : ndarray (R,) of bool
        Whether the run diverged: at the first k where x(k) or J(x(k)) is not finite or
        ``max_ij |x_ij(k)| > bound``.
    divergence_step : ndarray (R,) of int
        That k, ``NEVER`` (-1) if the run did not diverge.
    success : ndarray (R,) of bool or None
        Each target has exactly one robot within ``radius`` at the final step (False for a
        diverged run); None for tasks without targets.
    saturation_fraction : ndarray (R,)
        The fraction of the deterministic (odd) steps where the limit of eq. (7) was active (any
        element clipped); NaN if none ran.
    ahat : ndarray (R, K//2) or None
        Eq. (13)'s effective gain of pair j (steps 2j, 2j+1), NaN after divergence; None if not
        recorded.
    config : dict
        The full configuration (JSON-able), with the backend that ran and which values were defaults.

    Notes
    -----
    ``converged`` (R,) bool; ``stats()`` the convergence-time statistics, with the anytime-valid
    interval of the mean convergence time (never = K); ``to_dict()`` / ``to_json()`` the JSON
    summary (no histories); ``save(path)`` / ``SimulationResult.load(path)`` the npz that
    ``bcast simulate --out`` writes as ``histories.npz`` (every field); ``plot(kind)`` a matplotlib
    Figure (``"cost"`` or ``"paths"``); ``SimulationResult.concatenate(parts)`` joins batches of
    consecutive runs (``bcast simulate --halfwidth``); ``repr`` is one short line and
    ``_repr_html_`` a table of the summary (Jupyter).
    """

    cost: np.ndarray | None
    positions: np.ndarray | None
    position_steps: np.ndarray | None
    final_positions: np.ndarray
    final_cost: np.ndarray
    convergence_time: np.ndarray | None
    diverged: np.ndarray
    divergence_step: np.ndarray
    success: np.ndarray | None
    saturation_fraction: np.ndarray
    ahat: np.ndarray | None
    config: dict

    #: Array fields that may be None (absent from the npz then).
    OPTIONAL = ("cost", "positions", "position_steps", "convergence_time", "success", "ahat")
    REQUIRED = ("final_positions", "final_cost", "diverged", "divergence_step", "saturation_fraction")

    @classmethod
    def from_runs(cls, cfg, config: dict, *, final_positions, divergence_step, convergence_time, **arrays):
        """The result of a simulator's arrays (what the engines and the reference simulator return).

        Parameters
        ----------
        cfg : bcast.sim.config.SimulationConfig
            The configuration simulated (its task, threshold and radius).
        config : dict
            Its JSON-able description, stored as ``config``.
        final_positions : ndarray (R, N, n)
            The last state: x(K), or x(k_div) for a diverged run; ``success`` is computed from it (tasks with
            targets; False when diverged).
        divergence_step : ndarray (R,) of int
            ``NEVER`` (-1) for runs that did not diverge; ``diverged`` is computed from it.
        convergence_time : ndarray (R,) of int
            Kept only when ``cfg.threshold`` was given.
        **arrays
            The other fields: cost, positions, position_steps, final_cost, saturation_fraction, ahat.

        Returns
        -------
        SimulationResult
            The result.
        """
        from bcast.sim.metrics import assignment_success

        diverged = divergence_step >= 0
        targets = getattr(cfg.task, "targets", None)
        success = None if targets is None else assignment_success(final_positions, targets, cfg.radius) & ~diverged
        return cls(final_positions=final_positions, divergence_step=divergence_step, diverged=diverged,
                   convergence_time=convergence_time if cfg.threshold is not None else None, success=success,
                   config=config, **arrays)

    def save(self, path) -> None:
        """Write every field to ``path`` as a compressed npz.

        The fields that are None are left out; ``config`` is stored as JSON text in ``config_json``.

        Parameters
        ----------
        path : str, path-like or binary file object
            Where to write (``bcast simulate --out`` writes ``histories.npz``).
        """
        arrays = {name: getattr(self, name) for name in self.REQUIRED}
        arrays.update({name: getattr(self, name) for name in self.OPTIONAL if getattr(self, name) is not None})
        arrays["config_json"] = np.array(json.dumps(self.config))
        np.savez_compressed(path, **arrays)

    @classmethod
    def load(cls, path) -> "SimulationResult":
        """The result :meth:`save` (or ``bcast simulate --out``'s ``histories.npz``) wrote.

        Parameters
        ----------
        path : str, path-like or binary file object
            The npz file.

        Returns
        -------
        SimulationResult
            Equal, field by field, to the one saved.

        Raises
        ------
        InputError
            When the file cannot be read or is not a bcast simulation result.
        """
        from bcast.errors import InputError

        try:
            with np.load(path, allow_pickle=False) as data:
                fields = {name: data[name] for name in data.files}
        except (OSError, ValueError) as exc:
            raise InputError(f"cannot read a simulation result from {path!r}: {exc}") from None
        missing = [name for name in (*cls.REQUIRED, "config_json") if name not in fields]
        if missing:
            raise InputError(f"{path!r} is not a bcast simulation result (missing {', '.join(missing)})")
        config = json.loads(str(fields.pop("config_json")))
        for name in cls.OPTIONAL:
            fields.setdefault(name, None)
        return cls(config=config, **fields)

    @property
    def converged(self) -> np.ndarray | None:
        """(R,) bool: J reached the threshold at some step (None without threshold)."""
        return None if self.convergence_time is None else self.convergence_time >= 0

    def stats(self) -> dict:
        """Convergence-time statistics over the converged runs, and counts.

        Returns
        -------
        dict
            ``min, max, mean, median`` (None when no run converged or no threshold) and ``std``,
            the *sample* standard deviation (``ddof=1``, the same estimator as ``bcast repro``'s
            Table 3), None when fewer than 2 runs converged; ``converged``, ``diverged``,
            ``runs``, and ``success`` (count or None).  With a threshold also ``capped_mean``,
            the mean convergence time over *all* runs with never (not within K = iters) as K,
            and ``interval``, its anytime-valid interval (:mod:`bcast.sim.confseq`, at the level
            of ``config["sequential"]``, default 95%: valid however the run count was chosen);
            ``halfwidth_met`` says whether ``simulate(halfwidth=...)`` met its target (None when
            none was asked).
        """
        out = {"runs": int(self.diverged.size), "diverged": int(self.diverged.sum())}
        times = None if self.convergence_time is None else self.convergence_time[self.convergence_time >= 0]
        out["converged"] = None if times is None else int(times.size)
        some = times is not None and times.size > 0
        out["min"] = float(times.min()) if some else None
        out["max"] = float(times.max()) if some else None
        out["mean"] = float(times.mean()) if some else None
        out["std"] = float(np.std(times, ddof=1)) if some and times.size >= 2 else None  # sample std
        out["median"] = float(np.median(times)) if some else None
        out["success"] = None if self.success is None else int(self.success.sum())
        out.update(self._anytime_interval())
        return out

    def _anytime_interval(self) -> dict:
        """``capped_mean``, ``interval`` and ``halfwidth_met`` of :meth:`stats` (computed once)."""
        cached = self.__dict__.get("_anytime")
        if cached is None:
            cached = self.__dict__["_anytime"] = self._compute_anytime_interval()
        return dict(cached)

    def _compute_anytime_interval(self) -> dict:
        sequential = self.config.get("sequential") or {}
        iters = self.config.get("iters")
        times = None if self.convergence_time is None else np.asarray(self.convergence_time)
        if times is None or not times.size or iters is None or times.max() > iters:
            # no threshold, no runs, or a result built by hand without its horizon: no bound, no interval
            return {"capped_mean": None, "interval": None, "halfwidth_met": None}
        from bcast.sim import confseq
        from bcast.sim.sequential import DEFAULTS, capped_times

        iters = int(iters)
        times = capped_times(times, iters)
        sequence = confseq.Sequence(alpha=sequential.get("alpha", DEFAULTS["alpha"]), lower=0.0,
                                    upper=float(max(iters, 1)))
        # the interval of the batches a sequential run looked at, or of one look at all runs
        for start, count in _looks(times.size, sequential.get("batch")):
            sequence.add(times[start:start + count])
        return {"capped_mean": float(times.mean()), "interval": list(sequence.interval),
                "halfwidth_met": sequential.get("halfwidth_met")}

    @classmethod
    def concatenate(cls, parts) -> "SimulationResult":
        """Join consecutive batches of runs of one configuration into one result.

        Parameters
        ----------
        parts : iterable of SimulationResult
            Batches of the same configuration, runs ``first_run`` ... in order.

        Returns
        -------
        SimulationResult
            Equal field by field to one simulation of all the runs; ``config`` is the first part's
            with ``runs`` the total (and without its ``first_run``).
        """
        parts = list(parts)
        if len(parts) == 1:
            return parts[0]
        joined = {}
        for name in (*cls.REQUIRED, *cls.OPTIONAL):
            values = [getattr(part, name) for part in parts]
            if name == "position_steps" or values[0] is None:
                joined[name] = values[0]
            else:
                joined[name] = np.concatenate(values, axis=0)
        config = dict(parts[0].config)
        config["runs"] = int(joined["diverged"].size)
        config.pop("first_run", None)
        if config.get("stream_key") == []:
            config.pop("stream_key", None)
        return cls(config=config, **joined)

    def __repr__(self) -> str:
        cfg = self.config
        from bcast.display import short_label

        task = short_label((cfg.get("task") or {}).get("label") or (cfg.get("task") or {}).get("name"))
        st = self.stats()
        converged = "" if st["converged"] is None else f", converged={st['converged']}"
        return (f"SimulationResult(task={task!r}, controller={cfg.get('controller')!r}, runs={st['runs']}, "
                f"iters={cfg.get('iters')}{converged}, diverged={st['diverged']})")

    def _repr_html_(self) -> str:
        """The summary as a table in Jupyter: the configuration's main settings and :meth:`stats`."""
        from bcast.display import html_table, short_label

        cfg, st = self.config, self.stats()

        def number(value):
            return "n/a" if value is None else f"{value:.6g}" if isinstance(value, float) else str(value)

        rows = [("task", short_label((cfg.get("task") or {}).get("label"))), ("controller", cfg.get("controller")),
                ("runs x iters", f"{st['runs']} x {cfg.get('iters')}"), ("seed", cfg.get("seed")),
                ("threshold", number(cfg.get("threshold"))), ("diverged", st["diverged"]),
                ("converged", number(st["converged"]))]
        for key in ("min", "median", "mean", "std", "max"):
            rows.append((f"convergence time {key}", number(st[key])))
        if st["interval"] is not None:
            level = 100 * (1 - (cfg.get("sequential") or {}).get("alpha", 0.05))
            rows.append((f"mean time, never = K (anytime-valid {level:g}%)",
                         f"{st['capped_mean']:.6g} [{st['interval'][0]:.6g}, {st['interval'][1]:.6g}]"))
        if st["success"] is not None:
            rows.append(("success", st["success"]))
        return html_table(("", "SimulationResult"), rows)

    def to_dict(self) -> dict:
        """The JSON-able summary that ``bcast simulate --json`` prints (no histories).

        Returns
        -------
        dict
            The configuration, the per-run lists (``convergence_times``, ``divergence_step``,
            ``diverged``, ``success``, ``final_cost``, ``saturation_fraction``) and ``stats``.
        """

        def steps(values):
            return np.asarray(values, dtype=np.int64).tolist()  # NEVER (-1) stays -1, in Python and JSON

        def finite_or_none(values):  # NaN and infinities are null (tolist: Python floats, fast)
            values = np.asarray(values, dtype=float)
            out = values.astype(object)
            out[~np.isfinite(values)] = None
            return out.tolist()

        sat = self.saturation_fraction
        finite_sat = sat[np.isfinite(sat)]
        return {
            "config": self.config,
            "convergence_times": None if self.convergence_time is None else steps(self.convergence_time),
            "diverged": np.asarray(self.diverged, dtype=bool).tolist(),
            "divergence_step": steps(self.divergence_step),
            "success": None if self.success is None else np.asarray(self.success, dtype=bool).tolist(),
            "saturation_fraction": finite_or_none(sat),
            "final_cost": finite_or_none(self.final_cost),
            "stats": self.stats(),
            "saturation_summary": {
                "min": float(finite_sat.min()) if finite_sat.size else None,
                "mean": float(finite_sat.mean()) if finite_sat.size else None,
                "max": float(finite_sat.max()) if finite_sat.size else None,
            },
        }

    def to_json(self, **kwargs) -> str:
        """:meth:`to_dict` as a JSON string (NaN and inf never appear: they are null).

        Parameters
        ----------
        **kwargs
            Passed to ``json.dumps`` (``indent=2``, ...).

        Returns
        -------
        str
            Strict JSON.
        """
        return json.dumps(self.to_dict(), allow_nan=False, **kwargs)

    #: The figures :meth:`plot` draws (the two of ``bcast simulate --out``).
    PLOTS = ("cost", "paths")

    def plot(self, kind: str = "cost", *, x_star=None, targets=None):
        """A :class:`matplotlib.figure.Figure` of this result (the figures of ``bcast simulate --out``).

        Parameters
        ----------
        kind : {"cost", "paths"}, default "cost"
            ``"cost"``: J(x(k)) of the runs on a log scale (needs ``record_cost``); ``"paths"``: run 0's
            robot paths on equal axes (needs ``record_positions``).
        x_star : array_like (N, n), ConditionReport or Verdict, optional
            For ``"paths"``: the minimiser to mark, given as positions or as the report of
            :func:`bcast.check` (its C3 verdict's ``x_star``, only when C3 holds).
        targets : array_like (N, n), optional
            For ``"paths"``: the targets to draw; default the configuration's (kept when N*n <= 200).

        Returns
        -------
        matplotlib.figure.Figure
            Not attached to pyplot; ``fig.savefig(path)`` writes it.
        """
        from bcast.errors import InputError
        from bcast.sim.outputs import cost_figure, paths_figure

        if kind == "cost":
            if x_star is not None or targets is not None:
                raise InputError("x_star and targets are drawn on the 'paths' plot, not on 'cost'")
            return cost_figure(self)
        if kind == "paths":
            return paths_figure(self, targets=targets, x_star=x_star)
        raise InputError(f"plot kind must be one of {', '.join(self.PLOTS)}, got {kind!r}")


def _looks(runs: int, batch):
    """The looks of :meth:`SimulationResult.stats`' interval: every batch of a sequential run, else all runs."""
    if not batch:
        return [(0, runs)] if runs else []
    from bcast.sim.sequential import batches

    return list(batches(runs, int(batch)))
