"""``bcast compare``: two configurations of one task, paired run by run, until the sign of the mean difference is decided.

Run r of both configurations draws the same beta(k) (common random numbers: the
same seed and stream key, :func:`bcast.sim.config.run_streams`), so the
per-run values of a metric (:data:`bcast.sim.sequential.METRICS`) form pairs,
and the paired differences ``first - second`` are a bounded variable (on
[-K, K] for the convergence time).  Runs are added in batches
(:func:`bcast.sim.sequential.batches`); after each batch the anytime-valid
interval of the mean difference (:mod:`bcast.sim.confseq`) is read, and the
procedure stops as soon as it excludes 0:

- interval entirely > 0: ``first-larger`` (e.g. "modified converges later than standard");
- entirely < 0: ``first-smaller``;
- neither by ``max_runs``: ``undecided``.

Because the interval is valid at every number of runs at once, stopping when it
excludes 0 keeps the level: comparing a configuration with itself (or with an
equal one) is decided either way with probability <= alpha.  With
``streams="independent"`` the second configuration draws its own streams
(``spawn_key=(1, r)``), for comparisons where common random numbers are not
wanted (the test of the type I error on a genuinely random null uses it).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from bcast.errors import InputError
from bcast.jsonio import to_jsonable
from bcast.sim import confseq
from bcast.sim.sequential import METRICS, batches, check_sequential, level_text

#: How the two configurations draw: the same streams (paired), or each its own.
STREAMS = ("common", "independent")
VERDICTS = ("first-larger", "first-smaller", "undecided")


def parse_configuration(entry) -> tuple[str, dict]:
    """``(controller, own keywords)`` of ``"modified"``, ``"modified:e=0.5:limit=euclidean"`` or a dict
    ``{"controller": "modified", "e": 0.5}``; the values are validated by the controller's keywords later."""
    if isinstance(entry, dict):
        keywords = dict(entry)
        if "controller" not in keywords:
            raise InputError(f"a configuration needs a controller, got {entry!r}")
        return str(keywords.pop("controller")), keywords
    if not isinstance(entry, str) or not entry.strip():
        raise InputError(f"a configuration is a controller name, 'NAME:key=value:...' or a dict, got {entry!r}")
    name, *parts = [part.strip() for part in entry.split(":")]
    keywords = {}
    for part in parts:
        key, sep, value = part.partition("=")
        if not sep or not key.strip():
            raise InputError(f"configuration {entry!r}: expected key=value after the controller, got {part!r}")
        keywords[key.strip()] = _value(value.strip())
    return name, keywords


def _value(text: str):
    try:
        return float(text)
    except ValueError:
        return text


def configurations(controllers, keywords: dict) -> list[dict]:
    """The two configurations' ``make_config`` keywords: each controller with its own keywords, and each of
    the common ``keywords`` given to every configuration whose controller takes it (refused if neither does)."""
    from bcast.sim.controllers import CONTROLLERS
    from bcast.sim.config import component_keywords

    controllers = _split_top(controllers) if isinstance(controllers, str) else list(controllers)
    if len(controllers) != 2:
        raise InputError(f"controllers (--controllers) names exactly two configurations, A,B; got {len(controllers)}")
    parsed = [parse_configuration(entry) for entry in controllers]
    known = component_keywords()
    owned = {}
    for name, own in parsed:
        spec = CONTROLLERS[name]  # unknown names refused with the choices
        takes = {kw.name for kw in spec.keywords}
        for key in own:
            if key not in takes:
                raise InputError(f"configuration {name!r}: the {name} controller does not take {key!r}"
                                 + (f"; it takes {', '.join(sorted(takes))}" if takes else "; it takes no keywords"))
        owned[name] = takes
    out = [{"controller": name, **own} for name, own in parsed]
    for key, value in keywords.items():
        if value is None:
            continue
        if key in known and known[key][1][0] not in CONTROLLERS:  # a feedback keyword: every configuration
            for config in out:
                config[key] = value
            continue
        takers = [config for config in out if key in owned[config["controller"]]]
        if not takers:
            names = " and ".join(dict.fromkeys(config["controller"] for config in out))
            raise InputError(f"{key} is taken by neither configuration ({names}); drop it")
        for config in takers:
            config.setdefault(key, value)  # a configuration's own value wins
    return out


def _split_top(text: str) -> list[str]:
    return [part.strip() for part in text.split(",") if part.strip()]


def labels_of(controllers) -> tuple[str, str]:
    """How the result names the two configurations: as written; the same text twice gets (first)/(second)."""
    if isinstance(controllers, str):
        controllers = _split_top(controllers)
    texts = [entry if isinstance(entry, str) else ":".join(
        [str(entry.get("controller"))] + [f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                                          for k, v in entry.items() if k != "controller"]) for entry in controllers]
    if len(texts) == 2 and texts[0] == texts[1]:
        return f"{texts[0]} (first)", f"{texts[1]} (second)"
    return tuple(texts)


@dataclass
class ComparisonResult:
    """The outcome of :func:`bcast.compare` (``bcast compare``), python-control style.

    Parameters
    ----------
    verdict : {"first-larger", "first-smaller", "undecided"}
        The sign of the mean difference (first - second), decided when the anytime-valid interval at
        the stopping time excludes 0; ``undecided`` when ``max_runs`` came first.
    runs : int
        The paired runs used (the stopping time).
    interval : list of float
        ``[lo, hi]``, the anytime-valid interval of mean(first - second) at the stopping time, in the
        metric's unit.
    alpha : float
        The level: the intervals form a 1 - alpha confidence sequence.
    method : str
        The construction (:data:`bcast.sim.confseq.METHOD`).
    metric : str
        The compared quantity (``bcast.sim.sequential.METRICS``).
    labels : tuple of str
        The two configurations' names (first, second).
    means : dict
        Each configuration's mean of the metric over the runs used.
    never : dict or None
        Per configuration, the runs that never reached the threshold within K (counted as K in the
        convergence time); None for the 0/1 metrics.
    looks : list of dict
        One row per batch: ``runs``, ``interval``, ``mean`` (of first - second).
    configs : list of dict
        Each configuration's simulation config.
    settings : dict
        ``max_runs``, ``batch``, ``streams``, ``seed``, ``iters``, ``threshold``.
    first_values, second_values : ndarray, optional
        The per-run values of the metric (runs,), not shown in ``repr`` nor in JSON.

    Notes
    -----
    ``claim`` is the sentence the verdict decides; ``to_dict()`` / ``to_json()`` are exactly
    ``bcast compare --json``; ``rows()`` the looks; ``_repr_html_()`` a table in Jupyter.
    """

    verdict: str
    runs: int
    interval: list
    alpha: float
    method: str
    metric: str
    labels: tuple
    means: dict
    never: dict | None
    looks: list
    configs: list
    settings: dict
    first_values: np.ndarray = field(repr=False, default=None)
    second_values: np.ndarray = field(repr=False, default=None)

    @property
    def claim(self) -> str:
        """The claim the verdict decides, in words (e.g. "modified converges later than standard ...").

        Returns
        -------
        str
            One sentence naming both configurations, the run count and the level.
        """
        metric = METRICS[self.metric]
        first, second = self.labels
        level = level_text(self.alpha)
        if self.verdict == "undecided":
            stopped = ("the command's budget ended it" if self.settings.get("ended_by_budget")
                       else f"max-runs {self.settings['max_runs']}")
            return (f"undecided whether {first} or {second} is larger in {self.metric} after {self.runs} paired runs "
                    f"({stopped}): the anytime-valid {level} interval of the mean difference contains 0")
        words = metric.larger if self.verdict == "first-larger" else metric.smaller
        return f"{first} {words} {second} (decided after {self.runs} paired runs, anytime-valid at {level})"

    def rows(self) -> list[dict]:
        """The looks, one row per batch.

        Returns
        -------
        list of dict
            ``runs``, ``lo``, ``hi`` (the interval after that batch) and ``mean`` (of first - second).
        """
        return [{"runs": look["runs"], "lo": look["interval"][0], "hi": look["interval"][1], "mean": look["mean"]}
                for look in self.looks]

    def to_dict(self) -> dict:
        """The result as JSON-able data (``bcast compare --json``; schema ``compare.schema.json``).

        Returns
        -------
        dict
            ``verdict``, ``runs``, ``interval``, ``alpha``, ``method``, ``metric``, ``claim``, the two
            labels, ``means``, ``never``, ``difference``, ``settings``, ``looks`` and ``configs``.
        """
        return to_jsonable({
            "verdict": self.verdict, "runs": self.runs, "interval": list(self.interval), "alpha": self.alpha,
            "method": self.method, "metric": self.metric, "claim": self.claim,
            "first": self.labels[0], "second": self.labels[1], "means": self.means, "never": self.never,
            "difference": {"what": f"mean of {self.labels[0]} - {self.labels[1]} ({METRICS[self.metric].unit})",
                           "mean": None if not self.looks else self.looks[-1]["mean"]},
            "settings": self.settings, "looks": self.looks, "configs": self.configs,
        })

    def to_json(self, **kwargs) -> str:
        """:meth:`to_dict` as JSON text.

        Parameters
        ----------
        **kwargs
            Passed to ``json.dumps`` (e.g. ``indent``).

        Returns
        -------
        str
            The JSON text.
        """
        return json.dumps(self.to_dict(), allow_nan=False, **kwargs)

    def __repr__(self) -> str:
        lo, hi = self.interval
        return (f"ComparisonResult({self.verdict}, runs={self.runs}, interval=[{lo:.6g}, {hi:.6g}], "
                f"alpha={self.alpha:g}, metric={self.metric!r})")

    def _repr_html_(self) -> str:
        from bcast.display import html_table

        lo, hi = self.interval
        mean = self.looks[-1]["mean"] if self.looks else None
        rows = [("claim", self.claim), ("verdict", self.verdict), ("paired runs", self.runs),
                (f"mean of {self.labels[0]} - {self.labels[1]}", "n/a" if mean is None else f"{mean:.6g}"),
                (f"anytime-valid {level_text(self.alpha)} interval", f"[{lo:.6g}, {hi:.6g}]"),
                ("means", ", ".join(f"{k}: {v:.6g}" for k, v in self.means.items() if v is not None)),
                ("method", self.method)]
        return html_table(("", "ComparisonResult"), rows)


def run_comparison(task, configs: list, labels, *, metric: str, iters: int, threshold, seed: int, alpha=None,
                   max_runs=None, batch=None, streams: str = "common", common: dict | None = None,
                   progress=None) -> ComparisonResult:
    """Pair ``configs`` (two dicts of make_config keywords) run by run until decided (module docstring).

    ``common``: keywords for both (gains, feedback, perturbation, backend, ...); ``progress``: called with
    each look's row.
    """
    from bcast.sim.engine import simulate

    chosen = check_sequential(alpha, max_runs, batch)
    entry = METRICS[metric]
    if entry.needs_threshold and threshold is None:
        raise InputError(f"metric {metric!r} needs a threshold (--threshold): the first k with J(x(k)) <= threshold")
    if streams not in STREAMS:
        raise InputError(f"streams must be one of {', '.join(STREAMS)}, got {streams!r}")
    lower, upper = entry.bounds(iters)
    paired = PairedSequence(alpha=chosen["alpha"], span=upper - lower)
    keys = [(), ()] if streams == "common" else [(), (1,)]
    common = dict(common or {})
    values, config_dicts = ([], []), [None, None]
    never, ended = [0, 0], False
    for start, count in batches(chosen["max_runs"], chosen["batch"]):
        results = []
        for i, config in enumerate(configs):
            results.append(simulate(task, **common, **config, runs=count, first_run=start, iters=iters, seed=seed,
                                    threshold=threshold, stream_key=keys[i], record_cost=False, record_ahat=False))
            if config_dicts[i] is None:
                config_dicts[i] = results[i].config
        # under a command budget (--budget) a batch may come back short: keep the pairs both finished, then stop
        done = min(len(result.final_cost) for result in results)
        ended = done < count
        batch_values = [np.asarray(entry.values(result, iters))[:done] for result in results]
        for i, result in enumerate(results):
            if result.convergence_time is not None:
                never[i] += int((np.asarray(result.convergence_time)[:done] < 0).sum())
            values[i].append(batch_values[i])
        decided = paired.add(*batch_values) if done else False
        if progress is not None and done:
            progress(paired.looks[-1])
        if decided or ended:
            break
    lo, hi = paired.interval
    first, second = np.concatenate(values[0]), np.concatenate(values[1])
    for config in config_dicts:
        config["runs"] = paired.runs
        config.pop("first_run", None)
    settings = {"max_runs": chosen["max_runs"], "batch": chosen["batch"], "streams": streams, "seed": seed,
                "iters": iters, "threshold": threshold, "bounds": [-paired.span, paired.span],
                "schedule": f"batches of {chosen['batch']} paired runs, a look after each, up to {chosen['max_runs']}",
                "ended_by_budget": ended}
    return ComparisonResult(
        verdict=paired.verdict, runs=paired.runs, interval=[lo, hi], alpha=chosen["alpha"], method=confseq.METHOD,
        metric=metric, labels=tuple(labels),
        means={labels[0]: float(first.mean()) if first.size else None,
               labels[1]: float(second.mean()) if second.size else None},
        never={labels[0]: never[0], labels[1]: never[1]} if entry.needs_threshold else None, looks=paired.looks,
        configs=config_dicts, settings=settings, first_values=first, second_values=second)


class PairedSequence:
    """The anytime-valid interval of mean(first - second) of paired values on [-span, span], read after
    each batch (:meth:`add` returns whether the sign is decided); ``looks`` one row per batch."""

    def __init__(self, *, alpha: float, span: float):
        self.span = float(span)
        self.sequence = confseq.Sequence(alpha=alpha, lower=-self.span, upper=self.span)
        self.looks = []

    @property
    def runs(self) -> int:
        return self.sequence.runs

    @property
    def interval(self) -> tuple[float, float]:
        return self.sequence.interval

    @property
    def verdict(self) -> str:
        lo, hi = self.interval
        return "first-larger" if lo > 0 else "first-smaller" if hi < 0 else "undecided"

    def add(self, first, second) -> bool:
        lo, hi = self.sequence.add(np.asarray(first, dtype=float) - np.asarray(second, dtype=float))
        self.looks.append({"runs": self.runs, "interval": [lo, hi], "mean": self.sequence.mean})
        return self.verdict != "undecided"


def runs_to_decide(first, second, *, span: float, alpha: float, batch: int) -> dict:
    """On paired values already simulated (in run order): the paired runs after which the batch schedule
    of :func:`run_comparison` decides, with the verdict and interval there (``undecided`` at the end when
    it never does): what :func:`run_comparison` gives on the same runs."""
    first, second = np.asarray(first, dtype=float), np.asarray(second, dtype=float)
    paired = PairedSequence(alpha=alpha, span=span)
    for start, count in batches(first.size, batch):
        if paired.add(first[start:start + count], second[start:start + count]):
            break
    return {"verdict": paired.verdict, "runs": paired.runs, "interval": list(paired.interval), "alpha": alpha,
            "batch": batch, "method": confseq.METHOD}


__all__ = ["ComparisonResult", "PairedSequence", "STREAMS", "VERDICTS", "configurations", "labels_of", "parse_configuration",
           "run_comparison", "runs_to_decide"]
