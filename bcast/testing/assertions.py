"""Assertions for a user's task, gains and e: each raises AssertionError with a repro snippet.

Use them in your own pytest suite (see the docs' tutorial "Gate CI on Theorem 1"), directly or under
hypothesis with the strategies of :mod:`bcast.testing.strategies`.  Each hides its
own frame from pytest's traceback (``__tracebackhide__``), as hypothesis does, so a
failure shows your test's line and the message with its repro snippet.
"""
from __future__ import annotations

import numpy as np

__all__ = ["assert_conditions", "assert_saturation_bound", "assert_engines_agree", "assert_ahat_sum_tracks"]

#: Relative agreement asked of the engines (the reference does the same arithmetic in another order).
ENGINES_RTOL = 1e-12
#: Rounding allowed in |u_ij| <= c |beta_ij| + e, in units of eps * (|x| + c|beta| + e).
SATURATION_ULPS = 8.0


def _resolved_e(task, gains, e):
    """e as the modified controller's keyword resolves it (declared, defaulted and validated there)."""
    from bcast.sim.config import make_config

    return make_config(task, controller="modified", gains=gains, e=e, runs=1, iters=0).e


def _repro(call: str, **keywords) -> str:
    args = ", ".join(f"{key}={value!r}" for key, value in keywords.items() if value is not None)
    return f"\nrepro: import bcast; {call}({args})"


def _task_text(task):
    return task.label


def assert_conditions(task, gains=None, *, require=("C1", "C3", "C4", "C5"), allow_unknown=False,
                      perturbation=None, box=None):
    """Assert that Theorem 1's conditions ``require`` hold for ``task`` and ``gains``.

    Parameters
    ----------
    task : str or Task
        A task name or an expression over ``x_<i>_<d>`` (see :func:`bcast.task`).
    gains : Gains, str or dict, optional
        The schedules a(k), c(k); default: the task's own.
    require : sequence of str, default ("C1", "C3", "C4", "C5")
        The conditions that must hold (C2 is a closed-loop property that no check of J decides).
    allow_unknown : bool, default False
        Accept "unknown" as well as "holds".
    perturbation : str, optional
        The law of beta_ij (C5); default Bernoulli +-1, eq. (9).
    box : str or (lower, upper), optional
        Check C1 on a box instead of R^{nN}.

    Returns
    -------
    ConditionReport
        The report, when every required condition is met.
    """
    __tracebackhide__ = True  # a failure shows the caller's test and the message, not this source
    from bcast.api import check

    report = check(task, gains=gains, perturbation=perturbation, box=box)
    try:
        report.require(*require, allow_unknown=allow_unknown)
    except AssertionError as exc:
        raise AssertionError(str(exc) + _repro("bcast.check", task=_task_text(report.task),
                                               gains=_gains_text(gains), perturbation=perturbation,
                                               box=box)) from None
    return report


def _gains_text(gains):
    return gains if gains is None or isinstance(gains, (str, dict)) else repr(gains)


def assert_saturation_bound(task, gains=None, e=None, *, limit="elementwise", runs=4, iters=200, seed=0,
                            states=None, perturbation=None, backend="auto"):
    """Assert that every deterministic step of the modified controller is limited, eq. (7).

    Elementwise (the paper's gamma): ``|u_ij(2k+1)| <= c(2k) |beta_ij(2k)| + e``, since
    ``u = -xi2 - gamma(d)`` and ``|gamma(d)_ij| <= e``.  Euclidean limit: ``||u_i + c beta_i||_2 <= e``.

    Parameters
    ----------
    task : str or Task
        A task name or an expression (see :func:`bcast.task`).
    gains : Gains, str or dict, optional
        Default: the task's own.
    e : float, optional
        The saturation level; default: the task's.
    limit : str, default "elementwise"
        The modified controller's limit (``bcast.sim.controllers.LIMITS``).
    runs, iters, seed : int
        The simulated trajectories checked, when ``states`` is not given.
    states : array_like (M, N, n), optional
        Check one pair of steps (2k, 2k+1) from each of these states instead (e.g. drawn by
        hypothesis), with fresh beta from ``perturbation`` and k = 0.
    perturbation : str, optional
        The law of beta_ij; default Bernoulli +-1, eq. (9).
    backend : str, default "auto"
        The engine's backend for the trajectories (``auto``, ``numba``, ``numpy``).

    Returns
    -------
    dict
        ``{"checked": number of deterministic steps, "largest_margin_used": max (|u| - c|beta|) / e}``.
    """
    __tracebackhide__ = True  # a failure shows the caller's test and the message, not this source
    from bcast.api import as_task, resolve_gains
    from bcast.sim.config import make_config

    task = as_task(task)
    gains = resolve_gains(task, gains)
    e = _resolved_e(task, gains, e)
    if states is not None:
        before, perturbed, after = _one_pair(task, gains, e, limit, np.asarray(states, float), perturbation, seed)
    else:
        from bcast.sim.engine import run_config

        config = make_config(task, controller="modified", gains=gains, e=e, limit=limit, runs=runs, iters=iters,
                             seed=seed, perturbation=perturbation, record_positions="all", backend=backend)
        x = run_config(config).positions  # (runs, K+1, N, n)
        pairs = (x.shape[1] - 1) // 2
        before, perturbed, after = x[:, 0:2 * pairs:2], x[:, 1:2 * pairs:2], x[:, 2:2 * pairs + 1:2]
    with np.errstate(all="ignore"):
        random_step = perturbed - before  # c(2k) beta(2k), eq. (10)
        deterministic = after - perturbed  # u(2k+1) = -c beta - gamma(d), eq. (11)
        limited = deterministic + random_step  # = -gamma(d)
        if limit == "euclidean":
            size = np.sqrt((limited * limited).sum(axis=-1))
        else:
            size = np.abs(limited)
        slack = SATURATION_ULPS * np.finfo(float).eps * (np.abs(after) + np.abs(perturbed) + np.abs(before) + e)
        if limit == "euclidean":
            slack = slack.sum(axis=-1)
        finite = np.isfinite(size)
        bad = finite & (size > e + slack)
    if bad.any():
        where = tuple(int(i) for i in np.argwhere(bad)[0])
        raise AssertionError(
            f"the deterministic step exceeds its limit at {where}: {float(size[where])!r} > e = {e!r} "
            f"({int(bad.sum())} of {int(finite.sum())} elements)"
            + _repro("bcast.testing.assert_saturation_bound", task=_task_text(task), gains=_gains_text(gains),
                     e=e, limit=limit, runs=runs, iters=iters, seed=seed, backend=backend))
    used = float(np.max(size[finite]) / e) if finite.any() else 0.0
    return {"checked": int(finite.sum()), "largest_margin_used": used}


def _one_pair(task, gains, e, limit, states, perturbation, seed):
    """x(2k), x(2k+1), x(2k+2) of one pair of the modified controller from each state (k = 0)."""
    from bcast.sim.config import make_config

    states = states.reshape((-1, task.N, task.n))
    config = make_config(task, controller="modified", gains=gains, e=e, limit=limit, runs=1, iters=2,
                         seed=seed, perturbation=perturbation)
    controller = config.spec.build(config.gains, **config.options)
    rng, _ = config.streams(0)
    beta = config.perturbation.sample(rng, states.shape)
    state = controller.init(states)
    with np.errstate(all="ignore"):
        y0 = np.asarray(task.cost(states), dtype=float)
        u0, state, _ = controller.step(0, state, y0, beta)
        perturbed = states + u0
        y1 = np.asarray(task.cost(perturbed), dtype=float)
        u1, _, _ = controller.step(1, state, y1, None)
    return states[None], perturbed[None], (perturbed + u1)[None]


def assert_engines_agree(task, *, rtol=ENGINES_RTOL, **keywords):
    """Assert that the batched engine and the reference simulator agree on ``task`` with ``keywords``.

    Parameters
    ----------
    task : str or Task
        A task name or an expression (see :func:`bcast.task`).
    rtol : float, default 1e-12
        Relative agreement of every recorded array (NaN where both are NaN).
    **keywords
        :func:`bcast.simulate`'s keywords (``controller``, ``e``, ``gains``, ``runs``, ``iters``, ...).

    Returns
    -------
    SimulationResult
        The batched engine's result.
    """
    __tracebackhide__ = True  # a failure shows the caller's test and the message, not this source
    from bcast.api import as_task
    from bcast.sim import engine, reference

    task = as_task(task)
    keywords.setdefault("record_positions", "all")
    fast = engine.simulate(task, **keywords)
    slow = reference.simulate(task, **keywords)
    for name in ("cost", "positions", "ahat", "final_positions", "final_cost", "saturation_fraction"):
        a, b = getattr(fast, name), getattr(slow, name)
        if a is None and b is None:
            continue
        try:
            np.testing.assert_allclose(a, b, rtol=rtol, atol=0, equal_nan=True, err_msg=name)
        except AssertionError as exc:
            raise AssertionError(f"the engines disagree on {name}: {exc}"
                                 + _repro("bcast.testing.assert_engines_agree", task=_task_text(task),
                                          **{k: v for k, v in keywords.items() if k != "gains"})) from None
    for name in ("divergence_step", "convergence_time", "diverged", "success"):
        a, b = getattr(fast, name), getattr(slow, name)
        if not (a is None and b is None) and not np.array_equal(a, b):
            raise AssertionError(f"the engines disagree on {name}: {a} vs {b}"
                                 + _repro("bcast.testing.assert_engines_agree", task=_task_text(task),
                                          **{k: v for k, v in keywords.items() if k != "gains"}))
    return fast


def assert_ahat_sum_tracks(task, gains=None, e=None, *, runs=4, iters=2000, seed=0):
    """Assert what a finite horizon can show about the a-hat partial sums of eq. (13), and say what it cannot.

    Checks, on simulated trajectories of the modified controller: every ahat(2j) is positive and at most
    a(2j) (eq. (13): ``ahat = min(a, e c / |Delta J|)``), hence sum_j ahat(2j) <= sum_j a(2j) at every horizon.
    What it cannot show: that sum ahat diverges (Theorem 1's C4'); a finite sum is finite.  If C4's
    sum a(k) converges, sum ahat converges too -- that is a proof, reported in the result.

    Parameters
    ----------
    task : str or Task
        A task name or an expression (see :func:`bcast.task`).
    gains : Gains, str or dict, optional
        Default: the task's own.
    e : float, optional
        The saturation level; default: the task's.
    runs, iters, seed : int
        The simulated trajectories.

    Returns
    -------
    dict
        ``ratio`` (sum ahat / sum a at the horizon, per run), ``sum_a_diverges`` (C4's verdict on
        sum a(k)) and ``conclusion`` (what follows, in words).
    """
    __tracebackhide__ = True  # a failure shows the caller's test and the message, not this source
    from bcast.api import as_task, resolve_gains
    from bcast.sim.engine import simulate
    from bcast.theory.conditions import check_c4

    task = as_task(task)
    gains = resolve_gains(task, gains)
    e = _resolved_e(task, gains, e)
    result = simulate(task, controller="modified", gains=gains, e=e, runs=runs, iters=iters, seed=seed)
    ahat = result.ahat  # (runs, iters//2)
    a = np.asarray(gains.a(2 * np.arange(ahat.shape[1]) + 1), dtype=float)  # eq. (13) uses a(2j+1)
    live = np.isfinite(ahat)
    bad = live & ~((ahat > 0) & (ahat <= a * (1 + 1e-12)))
    if bad.any():
        r, j = (int(i) for i in np.argwhere(bad)[0])
        raise AssertionError(f"ahat(2j) outside (0, a(2j)] at run {r}, j = {j}: ahat = {ahat[r, j]!r}, "
                             f"a = {a[j]!r}" + _repro("bcast.testing.assert_ahat_sum_tracks", task=_task_text(task),
                                                     gains=_gains_text(gains), e=e, runs=runs, iters=iters,
                                                     seed=seed))
    sum_ahat = np.where(live, ahat, 0.0).sum(axis=1)
    sum_a = np.where(live, a, 0.0).sum(axis=1)
    verdict = check_c4(gains).sub("sum_a_diverges")
    if verdict is not None and verdict.verdict == "fails":
        conclusion = "sum a(k) < oo (C4 fails), so sum ahat(k) <= sum a(k) < oo: C4' fails (a proof)"
    elif verdict is not None and verdict.verdict == "holds":
        conclusion = ("sum a(k) = oo (C4); sum ahat = oo would follow only from a bound on the trajectory (C2), "
                      "which no finite simulation gives: the partial sums are evidence, not a proof")
    else:
        conclusion = "C4's sum a(k) is undecided; the partial sums are evidence only"
    return {"sum_ahat": sum_ahat.tolist(), "sum_a": sum_a.tolist(), "ratio": (sum_ahat / sum_a).tolist(),
            "sum_a_diverges": None if verdict is None else verdict.verdict, "conclusion": conclusion}
