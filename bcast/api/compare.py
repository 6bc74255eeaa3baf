"""``bcast.compare``: two configurations of one task, paired run by run until the sign is decided (``bcast compare``)."""
from __future__ import annotations

__all__ = ["compare", "COMPARE_DEFAULTS"]

#: What :func:`compare` uses when a keyword is not given (the sequential ones: bcast.sim.sequential.DEFAULTS).
COMPARE_DEFAULTS = {"metric": "convergence-time", "streams": "common"}


def compare(task, *, controllers, N=None, n=None, x0=None, targets=None, gains=None, feedback=None,
            perturbation=None, bound=None, backend=None, metric=None, threshold=None, iters=None, seed=None,
            alpha=None, max_runs=None, batch=None, streams=None, progress=None, budget=None, **keywords):
    """Compare two configurations of one task run by run, until the sign of the mean difference is decided.

    Run r of both draws the same beta(k) (common random numbers), so the per-run values pair up; runs
    are added in batches and, after each, the anytime-valid interval of mean(first - second)
    (:mod:`bcast.sim.confseq`: Waudby-Smith & Ramdas's hedged-capital betting confidence sequence) is
    read.  It stops when the interval excludes 0, or at ``max_runs``; the verdict keeps its level
    however early it stops.

    Parameters
    ----------
    task : str, sympy expression or Task
        A task name or an expression (see :func:`bcast.task`).
    controllers : str or pair
        The two configurations, ``"A,B"`` or a pair: a controller name, ``"modified:e=0.5"`` (a
        configuration's own keywords), or a dict ``{"controller": "modified", "e": 0.5}``.
    N, n, x0, targets : optional
        The task's sizes, start and targets, as for :func:`bcast.task`.
    gains, feedback, perturbation, bound, backend : optional
        As for :func:`bcast.simulate`, the same for both.
    metric : str, default "convergence-time"
        ``bcast.sim.sequential.METRICS``: ``convergence-time`` (never within iters counts as iters),
        ``converged``, ``diverged``.
    threshold : float
        The convergence level (>= 0), for the convergence metrics.
    iters, seed : int, optional
        Steps K per run (default 2000) and the seed (0).
    alpha : float, default 0.05
        The level: the interval is a 1 - alpha confidence sequence; alpha in (0, 1).
    max_runs, batch : int, optional
        The most paired runs (default 1000) and the runs per batch, a look after each (default 20).
    streams : {"common", "independent"}, default "common"
        ``independent``: the second configuration draws its own streams (no pairing of the draws).
    progress : callable, optional
        Called with each look (``{"runs", "interval", "mean"}``).
    budget : float, optional
        Seconds for the whole call (``bcast compare --budget``): the comparison stops at the batch the budget
        ends in, with the paired runs both configurations finished; the interval stays anytime-valid, so a
        decided sign stands, and ``settings["ended_by_budget"]`` says so.
    **keywords
        Controller and feedback keywords: each goes to the configurations whose controller takes it
        (``e=1`` with ``modified,standard`` limits the modified one); one that neither takes is refused.

    Returns
    -------
    ComparisonResult
        ``verdict`` (``first-larger``, ``first-smaller``, ``undecided``), ``runs``, ``interval``,
        ``alpha``, ``method``, ``claim`` (the sentence decided), ``looks``; ``to_dict()`` is
        ``bcast compare --json``.
    """
    from bcast.api import _budget
    from bcast.theory.budget import use_budget

    with use_budget(_budget(budget)):
        return _compare(task, controllers=controllers, N=N, n=n, x0=x0, targets=targets, gains=gains,
                        feedback=feedback, perturbation=perturbation, bound=bound, backend=backend, metric=metric,
                        threshold=threshold, iters=iters, seed=seed, alpha=alpha, max_runs=max_runs, batch=batch,
                        streams=streams, progress=progress, **keywords)


def _compare(task, *, controllers, N, n, x0, targets, gains, feedback, perturbation, bound, backend, metric, threshold,
             iters, seed, alpha, max_runs, batch, streams, progress, **keywords):
    from bcast.api import _refuse_unknown, _task_of, require_finite_start, resolve_gains
    from bcast.sim.compare import configurations, labels_of, run_comparison
    from bcast.sim.config import DEFAULTS, _int_option, component_keywords
    from bcast.sim.sequential import check_sequential

    known = component_keywords()
    _refuse_unknown(compare, {key: value for key, value in keywords.items() if key not in known},
                    f"; and the controller and feedback keywords {', '.join(known)}")
    chosen = check_sequential(alpha, max_runs, batch)  # bad input refused before any work
    configs = configurations(controllers, keywords)
    labels = labels_of(controllers)
    task = _task_of(task, {"N": N, "n": n, "x0": x0, "targets": targets})
    require_finite_start(task)
    iters = _int_option("iters", DEFAULTS["iters"] if iters is None else iters, 0)
    seed = _int_option("seed", DEFAULTS["seed"] if seed is None else seed, 0)
    common = {"gains": resolve_gains(task, gains)}
    for key, value in (("feedback", feedback), ("perturbation", perturbation), ("bound", bound),
                       ("backend", backend)):
        if value is not None:
            common[key] = value
    from bcast.sim.config import check_simulation_size

    check_simulation_size(task, runs=chosen["max_runs"], iters=iters, record_cost=False, record_ahat=False,
                          what="the comparison (each configuration)")
    return run_comparison(task, configs, labels, metric=COMPARE_DEFAULTS["metric"] if metric is None else metric,
                          iters=iters, threshold=threshold, seed=seed, streams=COMPARE_DEFAULTS["streams"]
                          if streams is None else streams, common=common, progress=progress, **chosen)

