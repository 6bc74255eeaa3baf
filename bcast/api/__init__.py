"""The public Python API, one import away: ``import bcast``; also the one front door of the command line.

Each function here is what the matching ``bcast`` subcommand does, with the
same defaults (they come from one place: the task's family for gains and e,
:data:`bcast.sim.config.DEFAULTS` for the simulation, the controller and
feedback specs for their keywords) and the same refusals
(:class:`bcast.InputError`, with the CLI's one-line message).  Every CLI verb
(but ``bench``) parses its options, makes one call here and renders the result.

>>> import bcast
>>> report = bcast.check("consensus")
>>> report["C4"].verdict
'holds'
>>> report.require("C1", "C3", "C4", "C5")      # raises bcast.ConditionsNotMet otherwise

The facade: :func:`task` and :func:`symbols` (inputs), :func:`check`,
:func:`check_schedule` (C4 alone), :func:`simulate`, :func:`compare`, :func:`proofs`,
:func:`sweep`, :func:`design`, :func:`repro`; the gains :class:`Gains` with the
schedule constructors :class:`PairedPowerLaw`, :class:`Constant`,
:class:`ExpressionSchedule`, :func:`paper_gains`.  Every function that takes a
task also takes ``N``, ``n``, ``x0`` and ``targets`` (as :func:`task`); every
function that writes files takes ``out`` (checked before anything is computed)
and ``format`` (``png``, ``svg`` or ``pdf`` for the figures).

This package is the layer where theory meets sim (the C2 evidence of
:func:`check` comes from a simulation); the command line sits above it.
"""
from __future__ import annotations

import json

import numpy as np

from bcast.api.reports import ConditionReport, ConditionsNotMet, ProofReport, VerdictReport
from bcast.api.tools import bench, warmup
from bcast.api.compare import compare
from bcast.api.tasks import as_task, infer_sizes, parse_positions, require_finite_start, symbols, task, unknown_task
from bcast.errors import InputError, refuse_unknown_keywords

__all__ = [
    "task", "symbols", "check", "check_schedule", "simulate", "compare", "proofs", "sweep", "design", "repro",
    "verify", "bench", "warmup",
    "Gains", "PairedPowerLaw", "Constant", "ExpressionSchedule", "paper_gains", "resolve_gains",
    "VerdictReport", "ConditionReport", "ProofReport", "ConditionsNotMet",
    "infer_sizes", "parse_positions", "unknown_task",
]

#: The keywords of :func:`task` that every facade function taking a task accepts too.
TASK_KEYWORDS = ("N", "n", "x0", "targets")


def __getattr__(name: str):
    # The gain classes live in bcast.theory.gains; loaded on first use so that ``import bcast.api`` stays light.
    if name in ("Gains", "PairedPowerLaw", "Constant", "ExpressionSchedule", "SpallSchedule", "paper_gains",
                "spall_gains"):
        from bcast.theory import gains

        return getattr(gains, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# ---------------------------------------------------------------- shared resolution of the inputs


def _task_of(spec, sizes: dict):
    """The task of ``spec`` with the task keywords ``sizes`` (N, n, x0, targets; None = not given)."""
    given = {key: value for key, value in sizes.items() if value is not None}
    return task(spec, **given) if given else as_task(spec)


def resolve_gains(task_value, gains=None):
    """The gains in force for a task: the task's own when None; a text or dict over the task's own
    (``"ap=0.9"`` changes only ap); :class:`Gains` of bcast schedules as they are (plain callables refused)."""
    from bcast.theory.gains import as_gains, paper_gains

    family = task_value.family
    if gains is None:
        return paper_gains(**family.default_gains)
    return as_gains(gains, defaults=family.default_gains)


def schedule(text: str):
    """A schedule a(k) or c(k) from an expression in k (``--a-expr``), through the whitelist parser."""
    from bcast.theory.gains import ExpressionSchedule

    return ExpressionSchedule(text)


def gains_summary(gains, task_value) -> dict:
    """The gains in force for reports: the ``--gains`` text when they have Table 1's form, their specs,
    each expression's text (``a_expr``, ``c_expr``), and which schedules are the task's defaults
    (``default``: "default: ...", "default a: ..." or "default c: ...", else None)."""
    from bcast.theory.gains import default_note, gains_spec, gains_spec_string

    specs = gains_spec(gains)
    a, c = specs["a"], specs["c"]
    text = None
    if a.get("kind") == c.get("kind") == "paired-power-law" and not a.get("family") and c.get("shift") == 0:
        text = gains_spec_string({"a0": f"{a['scale']:g}", "av": f"{a['shift']:g}", "ap": f"{a['exponent']:g}",
                                  "c0": f"{c['scale']:g}", "cp": f"{c['exponent']:g}"})
    family = task_value.family
    note = default_note(gains, family.default_gains, family.defaults_source)
    expressions = {f"{name}_expr": specs[name]["expression"] for name in ("a", "c")
                   if specs[name].get("kind") == "expression"}
    return {"spec": text, "default": note, "paper_default": note is not None and family.defaults_from_paper,
            **specs, **expressions}


def _refuse_unknown(function, unknown: dict, hint: str = "") -> None:
    """The facade's refusal of keywords ``function`` does not take (:func:`bcast.errors.refuse_unknown_keywords`)."""
    import inspect

    taken = [p.name for p in inspect.signature(function).parameters.values() if p.kind is p.KEYWORD_ONLY]
    refuse_unknown_keywords(unknown, taken, function.__name__, hint)


def _budget(seconds, started=None):
    """The budget of ``budget`` seconds for a whole call (:func:`bcast.theory.budget.command_budget`: a
    deadline that many seconds after ``started``, default now, and every symbolic step within it); None:
    the budget in force."""
    from bcast.theory.budget import command_budget, current_budget

    if seconds is None:
        return current_budget()
    from bcast.errors import require_finite

    if require_finite("budget (--budget)", seconds) <= 0:
        raise InputError(f"budget (--budget) must be > 0 seconds, got {seconds!r}")
    return command_budget(float(seconds), started)


def budget(seconds=None, *, started=None):
    """A context whose whole work ends within ``seconds`` (None: the budget in force, no deadline by default).

    Inside it every symbolic step (parsing an expression too) is limited as ``--budget`` limits it, no
    step runs past the deadline, and the simulations, sweeps and designs stop at their next whole batch
    of runs once it has passed.  :func:`check`, :func:`proofs`, :func:`simulate`, :func:`sweep` and
    :func:`design` take ``budget=`` for their own call; this context also covers building their inputs
    (``with bcast.api.budget(30): r = bcast.check(bcast.task(text))``).  A budget inside another never
    extends it.  ``started`` (``time.monotonic()``): when the budget began, if before now (the command
    line passes the start of the process's work, so its imports count too).
    """
    from bcast.theory.budget import use_budget

    return use_budget(_budget(seconds, started))


def _out_files(out, files):
    """Check ``out`` for ``files`` before any work (None: nothing is written)."""
    if out is None:
        return None
    from bcast.files import check_out_dir

    return check_out_dir(out, files)


def _format(format) -> str:
    from bcast.sim.outputs import figure_format

    return figure_format(format)


# ---------------------------------------------------------------- check


#: C2 evidence defaults: runs and steps of the simulation, and the positions recorded at most.
C2_DEFAULTS = {"runs": 10, "iters": 2000, "seed": 0}
C2_MAX_RECORDED = 2**23  # recorded position elements (64 MiB) above which only final positions are kept
#: The least value of each C2 integer, as ``bcast check``'s --runs, --iters (positive_int), --seed.
C2_MINIMA = {"runs": 1, "iters": 1, "seed": 0}


def check(task, *, N=None, n=None, x0=None, targets=None, gains=None, perturbation=None, box=None, c2=None,
          budget=None, **unknown) -> ConditionReport:
    """Check Theorem 1's conditions C1-C5, each to a verdict with its method and evidence.

    Parameters
    ----------
    task : str, sympy expression or Task
        A task name or an expression (see :func:`task`).
    N, n, x0, targets : optional
        The task's sizes, start and targets, as for :func:`task`.
    gains : Gains, str or dict, optional
        The schedules a(k), c(k) of eqs. (4)/(8): ``bcast.Gains(a, c)`` of bcast schedules,
        ``"a0=..,av=..,ap=..,c0=..,cp=.."`` or a dict of those keys (keys left out keep the task's
        values).  Default: the task's own (the paper's for its tasks; a schedule that meets C4 for
        an expression).
    perturbation : str or Perturbation, optional
        The law of beta_ij (C5); ``bcast.theory.perturbations.PERTURBATION_NAMES``; default
        Bernoulli +-1, eq. (9).
    box : str or (lower, upper), optional
        Check C1 on this box instead of R^{nN}: ``"LO,HI"`` or bounds per coordinate.
    c2 : str or dict, optional
        Gather C2 evidence by simulating: a controller name, or a dict of :func:`simulate` keywords
        (``controller``, ``runs``, ``iters``, ``seed``, ``e``, ...).  Without it C2 is "unknown":
        C2 is a property of the closed loop, not of J.  Defaults: 10 runs of 2000 steps, seed 0
        (``runs`` and ``iters`` integers >= 1, ``seed`` >= 0, as ``bcast check --runs/--iters/--seed``).
    budget : float, optional
        Seconds for the whole call (``bcast check --budget``): it ends within them plus a small overhead,
        each condition that runs out being ``unknown (budget: ...)``; each symbolic step also gets at most
        that many seconds.  Default: no deadline, 10 s per step.
    **unknown
        Refused: any other keyword is an InputError (simulation keywords such as ``e`` go in ``c2``).

    Returns
    -------
    ConditionReport
        ``report["C1"]`` ... ``report["C5"]`` are Verdicts (holds / fails / unknown, method, detail,
        statement, sub-checks, witness); ``report.require(...)`` is a CI gate (``"all-decidable"``:
        every condition but C2).
    """
    import warnings

    from bcast.theory.budget import use_budget
    from bcast.theory.conditions import check_all, normalise_box, require_checkable
    from bcast.theory.perturbations import as_perturbation

    _refuse_unknown(check, unknown, "; simulation keywords go in c2, e.g. c2={'controller': 'modified', ...}"
                    if unknown.keys() & _simulate_keywords() else "")
    with use_budget(_budget(budget)):
        task = _task_of(task, {"N": N, "n": n, "x0": x0, "targets": targets})
        require_checkable(task)  # before any simulation: C1/C3 need J symbolically, or as a sum of terms
        gains = resolve_gains(task, gains)
        perturbation = as_perturbation(perturbation)
        box_text = box if isinstance(box, str) or box is None else "given"
        box = normalise_box(box, task.N * task.n)
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")  # numeric/sympy warnings are data here, never output
            evidence = None if c2 is None else _c2_evidence(task, gains, perturbation, c2)
            results = check_all(task, gains, perturbation, box=box, c2_evidence=evidence)
    return ConditionReport(results, task=task, gains=gains, gains_summary=gains_summary(gains, task),
                           perturbation=perturbation, box=box, box_text=box_text,
                           domain=_domain(box, task.N * task.n))


def check_schedule(a, c=None):
    """C4 alone: Theorem 1's gain condition for a pair of schedules, no task needed.

    Parameters
    ----------
    a : schedule, str or number; or Gains, gains text or dict when ``c`` is None
        The schedule a(k): a bcast schedule (``bcast.PairedPowerLaw``, ``bcast.Constant``,
        ``bcast.ExpressionSchedule``), an expression in k (``"2.1/(k//2+151)**1.55"``) or a constant.
        With ``c`` None, the pair as ``bcast.Gains(a, c)``, ``"a0=..,av=..,ap=..,c0=..,cp=.."`` (all five
        keys) or a dict of the five keys.
    c : schedule, str or number, optional
        The schedule c(k), as ``a``.

    Returns
    -------
    Verdict
        C4's verdict (holds / fails / unknown) with its nine sub-checks and its statement.
    """
    from bcast.theory.conditions import CONDITIONS
    from bcast.theory.gains import Gains, as_gains

    if c is None:
        gains = as_gains(a)
    else:
        gains = as_gains(Gains(_schedule_of("a", a), _schedule_of("c", c)))
    return CONDITIONS["C4"].run({"gains": gains})


def _schedule_of(name: str, value):
    from bcast.theory.gains import Constant, is_schedule

    if isinstance(value, str):
        from bcast.theory.gains import ExpressionSchedule

        try:
            return ExpressionSchedule(value)
        except InputError as exc:
            raise InputError(f"{name}(k): {exc}") from None
    if isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool):
        return Constant(value)
    if is_schedule(value):
        return value
    return value  # as_gains refuses it, saying what to pass


def _simulate_keywords() -> set:
    from bcast.sim.config import _keyword_names

    return set(_keyword_names())


def _c2_keywords(c2) -> dict:
    """``c2`` (a controller name or a mapping of simulate keywords) as validated keywords over C2_DEFAULTS."""
    from collections.abc import Mapping

    from bcast.sim.config import _int_option

    if isinstance(c2, str):
        keywords = {"controller": c2}
    elif isinstance(c2, Mapping):
        keywords = dict(c2)
    else:
        raise InputError(f"c2 must be a controller name or a dict of simulate keywords "
                         f"(controller, runs, iters, seed, ...), got {c2!r}")
    for key in keywords:
        if not isinstance(key, str):
            raise InputError(f"c2: keywords must be strings, got {key!r}")
    for key in ("task", "gains", "perturbation", "record_positions", "record_ahat", *TASK_KEYWORDS):
        if key in keywords:
            raise InputError(f"c2: {key} is set by check itself; drop it")
    keywords = {**C2_DEFAULTS, **keywords}
    for key, minimum in C2_MINIMA.items():  # before any use (the recorded size below)
        keywords[key] = _int_option(f"c2: {key}", keywords[key], minimum)
    return keywords


def _c2_evidence(task, gains, perturbation, c2):
    from bcast.evidence import c2_evidence_from_simulation
    from bcast.sim.engine import simulate as engine_simulate

    keywords = _c2_keywords(c2)
    require_finite_start(task)
    recorded = keywords["runs"] * (keywords["iters"] + 1) * task.N * task.n
    result = engine_simulate(task, gains=gains, perturbation=perturbation, record_ahat=False,
                             record_positions=recorded <= C2_MAX_RECORDED, **keywords)
    return c2_evidence_from_simulation(result)


def _domain(box, m: int) -> str:
    """``R^{nN}``, or the normalised box as ``[LO, HI]^m`` (one interval per coordinate otherwise)."""
    if box is None:
        return "R^{nN}"
    lower, upper = box
    if np.all(lower == lower[0]) and np.all(upper == upper[0]):
        return f"[{lower[0]:g}, {upper[0]:g}]^{m}"
    return " x ".join(f"[{lo:g}, {hi:g}]" for lo, hi in zip(lower, upper))


# ---------------------------------------------------------------- simulate


#: Bytes of positions recorded for the ``out`` path figure (steps subsampled to fit).
PLOT_POSITION_BYTES = 128 * 2**20


def _plot_steps(runs, iters, N, n, budget=PLOT_POSITION_BYTES):
    per_step = 8 * runs * N * n
    count = int(max(2, min(iters + 1, budget // max(1, per_step))))
    return np.unique(np.linspace(0, iters, count).round().astype(int))


def _recording_for_out(task, keywords: dict) -> dict:
    """The histories ``out`` needs (J, ahat, positions at as many steps as fit), unless the caller chose."""
    from bcast.sim.config import DEFAULTS, MAX_RECORD_BYTES, _int_option

    runs = _int_option("runs", keywords.get("runs", DEFAULTS["runs"]), 1)
    iters = _int_option("iters", keywords.get("iters", DEFAULTS["iters"]), 0)
    history_bytes = 8 * runs * ((iters + 1) + iters // 2)
    budget = min(PLOT_POSITION_BYTES, MAX_RECORD_BYTES - history_bytes)
    if "record_positions" not in keywords and budget < 2 * 8 * runs * task.N * task.n:
        raise InputError(f"out (--out) would record {history_bytes / 2**20:.0f} MiB of J and ahat histories "
                         f"(limit {MAX_RECORD_BYTES / 2**20:.0f} MiB); use fewer runs or iters, or no out")
    recording = {"record_cost": True, "record_ahat": True}
    if "record_positions" not in keywords:
        recording["record_positions"] = list(_plot_steps(runs, iters, task.N, task.n, budget))
    return {**recording, **keywords}


def simulate(task, *, N=None, n=None, x0=None, targets=None, out=None, format="png", x_star=None, halfwidth=None,
             max_runs=None, batch=None, alpha=None, budget=None, **keywords):
    """Simulate the broadcast control system, eqs. (1)-(5), (7)-(8): many runs at once.

    Parameters
    ----------
    task : str, sympy expression or Task
        A task name or an expression (see :func:`task`).
    N, n, x0, targets : optional
        The task's sizes, start and targets, as for :func:`task`.
    out : str or path, optional
        Also write ``histories.npz``, ``cost.<format>`` and ``paths.<format>`` there (``bcast simulate
        --out``), published together; the destination is checked before anything is computed.
    format : {"png", "svg", "pdf"}, default "png"
        The figures' format with ``out``.
    x_star : array_like (N, n), ConditionReport or Verdict, optional
        With ``out``: the minimiser to mark on the paths figure (a report's C3 ``x_star``, only when
        C3 holds).
    halfwidth : float, optional
        Instead of ``runs``: add runs in batches until the anytime-valid interval of the mean
        convergence time (a run that never reaches the threshold within ``iters`` counts as iters) has
        half-width <= ``halfwidth`` steps, or ``max_runs`` runs are done (``bcast simulate --halfwidth``;
        needs ``threshold``).  ``stats()["interval"]`` is that interval, ``stats()["halfwidth_met"]``
        whether the target was met.
    max_runs, batch : int, optional
        With ``halfwidth``: the most runs (default 1000) and the runs per batch (default 20;
        :data:`bcast.sim.sequential.DEFAULTS`).
    alpha : float, optional
        The level of ``stats()["interval"]``: 1 - alpha (default 0.05), in (0, 1).
    budget : float, optional
        Seconds for the whole call (``bcast simulate --budget``): the runs go in whole batches and stop at
        the first batch the budget ends in; the result then holds the runs finished (each the run it
        would be without a budget) and ``config["budget"]`` says how many of the requested were done.
    **keywords
        Exactly the keywords of :func:`bcast.sim.engine.simulate` (see ``help(bcast.sim.engine.simulate)``):
        ``controller`` (default ``"modified"``), its own keywords (``e``, ``limit``; ``c_bar``),
        ``gains`` (default: the task's; a text or dict changes only the keys it names), ``feedback``
        (and ``q``, ``sigma``), ``perturbation``, ``runs``, ``iters``, ``seed``, ``threshold`` (>= 0),
        ``radius``, ``bound``, ``record_positions``, ``progress``, ``backend``, ...  Unknown keywords are
        refused.

    Returns
    -------
    SimulationResult
        Arrays in the axis order (runs, steps, robots, dims); ``convergence_time`` and
        ``divergence_step`` use ``bcast.NEVER`` (-1) for "never"; ``config["defaults"]`` says which
        values were defaults; ``plot("cost" | "paths")`` draws it.
    """
    from bcast.sim.engine import simulate as engine_simulate
    from bcast.sim.outputs import output_files, star_positions, write_outputs

    files = output_files(format)
    if out is None and x_star is not None:
        raise InputError("x_star marks x* on the figures of out; without out, pass it to result.plot('paths', "
                         "x_star=...)")
    _out_files(out, files)
    from bcast.theory.budget import use_budget

    with use_budget(_budget(budget)):
        task = _task_of(task, {"N": N, "n": n, "x0": x0, "targets": targets})
        require_finite_start(task)
        stars = star_positions(x_star, task.N, task.n)
        if halfwidth is None:
            if max_runs is not None or batch is not None:
                raise InputError("max_runs and batch (--max-runs, --batch) go with halfwidth (--halfwidth)")
            level = None if alpha is None else {"alpha": _sequential().check_alpha(alpha)}
        else:
            sequential = _sequential()
            sequential.check_halfwidth(halfwidth)  # bad input refused before any work
            most = sequential.check_sequential(alpha, max_runs, batch)["max_runs"]
            if keywords.get("runs") is not None:
                raise InputError("give runs (--runs), or halfwidth (--halfwidth) with max_runs (--max-runs), not both")
            if keywords.get("threshold") is None:
                raise InputError("halfwidth (--halfwidth) is a half-width of the mean convergence time: it needs "
                                 "threshold (--threshold)")
            keywords.pop("runs", None)
        if out is not None:  # the histories are sized for the most runs that may be simulated
            keywords = _recording_for_out(task, keywords if halfwidth is None else {**keywords, "runs": most})
            if halfwidth is not None:
                keywords.pop("runs")
        if halfwidth is None:
            result = engine_simulate(task, **keywords)
            if level is not None:
                result.config["sequential"] = level
        else:
            result = _simulate_until(task, keywords, halfwidth=halfwidth, max_runs=max_runs, alpha=alpha, batch=batch)
    if out is not None:
        write_outputs(result, task, out, format=format, x_star=stars)
    return result


def _sequential():
    from bcast.sim import sequential

    return sequential


def _simulate_until(task, keywords: dict, *, halfwidth, max_runs, alpha, batch):
    """:func:`simulate` with ``halfwidth``: batches until the anytime-valid interval is narrow enough."""
    from bcast.sim.config import DEFAULTS, _int_option, check_simulation_size
    from bcast.sim.engine import simulate as engine_simulate
    from bcast.sim.result import SimulationResult

    sequential = _sequential()
    chosen = sequential.check_sequential(alpha, max_runs, batch)
    iters = _int_option("iters", keywords.get("iters", DEFAULTS["iters"]), 0)
    check_simulation_size(task, runs=chosen["max_runs"], iters=iters)  # the most it may run, before any run
    keywords = {**keywords, "progress": False}  # one bar per batch would be noise
    parts, info = sequential.run_until_halfwidth(
        lambda first_run, runs: engine_simulate(task, first_run=first_run, runs=runs, **keywords),
        halfwidth=halfwidth, iters=iters, **chosen)
    result = SimulationResult.concatenate(parts)
    result.config["sequential"] = info
    return result


# ---------------------------------------------------------------- proofs


def proofs(task, *, N=None, n=None, x0=None, targets=None, gains=None, e=None, perturbation=None, runs=None,
           iters=None, seed=None, budget=None, **unknown) -> ProofReport:
    """Check every claim of the proof of Theorem 1, literally as printed (``bcast proofs``).

    Parameters
    ----------
    task : str, sympy expression or Task
        A task name or an expression (see :func:`task`).
    N, n, x0, targets : optional
        The task's sizes, start and targets, as for :func:`task`.
    gains : Gains, str or dict, optional
        As for :func:`check`; default: the task's own.
    e : float, optional
        The saturation level of gamma, eq. (7): the modified controller's keyword ``e``, declared,
        defaulted and validated there (> 0; default the task's: the paper's 1 for consensus,
        Table 1's 0.5 for role assignment).
    perturbation : str or Perturbation, optional
        The law of beta_ij; default Bernoulli +-1, eq. (9).
    runs, iters, seed : int, optional
        Simulated trajectories of the modified controller (and the standard one, for the
        instability claim) on which the claims are checked; default
        ``bcast.proofs_checks.evidence.PROOF_DEFAULTS``: 4 runs of 2000 steps, seed 0.
    budget : float, optional
        Seconds for the whole call (``bcast proofs --budget``): a claim the budget ends is ``unknown (budget:
        ...)``; each symbolic step also gets at most that many seconds.  Default: no deadline.
    **unknown
        Refused: any other keyword is an InputError (the controller is always the modified one).

    Returns
    -------
    ProofReport
        ``report["eq18"]`` ... are Verdicts; a claim that fails has a witness and, where the paper's
        statement can be corrected, a ``corrected`` Verdict.  ``report.require(...)`` is a CI gate.
    """
    from bcast.proofs_checks.run import PROOF_DEFAULTS, check_proofs
    from bcast.sim.controllers import CONTROLLERS, DefaultContext
    from bcast.theory.budget import use_budget
    from bcast.theory.perturbations import as_perturbation

    _refuse_unknown(proofs, unknown, "; the proof is of the modified controller, eqs. (3), (7), (8)"
                    if "controller" in unknown else "")
    with use_budget(_budget(budget)):
        task = _task_of(task, {"N": N, "n": n, "x0": x0, "targets": targets})
        require_finite_start(task)
        gains = resolve_gains(task, gains)
        e_keyword = next(kw for kw in CONTROLLERS["modified"].keywords if kw.name == "e")
        e = e_keyword.parse(e_keyword.default(DefaultContext(task, gains)) if e is None else e)
        given = {"runs": runs, "iters": iters, "seed": seed}
        sizes = {key: PROOF_DEFAULTS[key] if value is None else value for key, value in given.items()}
        verdicts = check_proofs(task, gains, e, as_perturbation(perturbation), **sizes)
    return ProofReport(verdicts, task=task)


# ---------------------------------------------------------------- sweep and design


def _execution(workers, scheduler, cache, out, out_files, store_dir="chunks"):
    """(workers, a Dask client or None, the chunk store or None), everything checked before any work."""
    import os

    from bcast.files import check_out_dir
    from bcast.sim.config import _int_option
    from bcast.sim.sweep import ChunkStore

    workers = _int_option("workers", workers, 1)
    if scheduler is not None and workers != 1:
        raise InputError("give workers (--workers) or scheduler (--scheduler), not both")
    if out is not None:
        check_out_dir(out, out_files)
    if cache is not None:
        root, option = check_out_dir(cache, option="--cache"), "--cache"
    elif out is not None:
        root, option = check_out_dir(os.path.join(out, store_dir), option="--out"), "--out"
    else:
        root = None
    store = None
    if root is not None:
        try:
            os.makedirs(root, exist_ok=True)
        except OSError as exc:
            raise InputError(f"{option}: cannot create {root!r}: {exc.strerror or exc}") from None
        store = ChunkStore(root)
    return workers, store


class _Client:
    """A Dask client for ``scheduler`` (closed afterwards), or None."""

    def __init__(self, scheduler):
        self.scheduler, self.client = scheduler, None

    def __enter__(self):
        if self.scheduler is not None:
            from bcast.sim.sweep import connect

            self.client = connect(self.scheduler)
        return self.client

    def __exit__(self, *exc):
        if self.client is not None:
            self.client.close()
        return False


def sweep(task, *, N=None, n=None, x0=None, targets=None, grid=None, gain_sets=None, fixed=None, controller=None,
          perturbation=None, feedback=None, runs=None, iters=None, seed=None, threshold=None, bound=None,
          chunk_runs=None, workers=1, scheduler=None, cache=None, out=None, format="png", heatmap=None,
          metric=None, progress=False, decide=None, alpha=None, batch=None, budget=None, **keywords):
    """Many gain sets x many runs on one task: C4 from theory, divergence and convergence statistics (``bcast sweep``).

    Parameters
    ----------
    task : str, sympy expression or Task
        A task name or an expression (see :func:`task`); ``N, n, x0, targets`` as for :func:`task`.
    N, n, x0, targets : optional
        The task's sizes, start and targets, as for :func:`task`.
    grid : str or list of Axis, optional
        ``"ap=0.6:1.0:5,cp=0.1:0.4:4"``: axes KEY=START:STOP:COUNT or KEY=V1|V2 over a0, av, ap, c0, cp,
        e, limit, c_bar, controller, perturbation (``bcast sweep --grid``).
    gain_sets : str, Axis or list of dict, optional
        Gain sets from a JSON/CSV file or a list of dicts, one axis ``gains``.
    fixed : str or dict, optional
        Gain values held fixed; a key neither swept nor fixed takes the task's own value.
    controller, perturbation, feedback : str, optional
        When they are not axes (defaults: modified, Bernoulli, identity).
    runs, iters, seed : int, optional
        Runs per cell (default 20), steps (2000), base seed (0): cell c's run r draws from
        ``SeedSequence(seed, spawn_key=(c, r))``.
    threshold : float, optional
        Convergence level (>= 0) for the convergence-time columns.
    bound, chunk_runs : optional
        The divergence bound; runs per chunk (default: the rule aiming at ~0.3 s per chunk).
    workers, scheduler : optional
        Local processes, or the address of a Dask cluster; results are bit-identical either way.
    cache : str or path, optional
        Keep finished chunks there (default: ``out/chunks`` with ``out``).
    out : str or path, optional
        Write ``sweep.csv``, ``sweep.json`` and ``heatmap.<format>`` there, published together.
    format : {"png", "svg", "pdf"}, default "png"
        The heatmap's format.
    heatmap : str or (str, str), optional
        With ``out``: the two swept axes of the heatmap (default: the two with most values), or
        ``False`` for no heatmap.
    metric : str, optional
        The heatmap's colour (default median_time with a threshold, else diverged_fraction).
    progress : bool, default False
        A progress bar on a terminal.
    decide : str, optional
        A question per cell, ``"converged>=0.9"`` (``converged``, ``diverged`` or ``success``, ``>=`` or
        ``<=``, a level in (0, 1)): each cell runs in batches until its anytime-valid interval of the
        proportion answers it (``holds`` / ``fails``), at most ``runs``; ``unknown`` otherwise.  Each
        cell reports its ``decision`` and its ``runs`` (``bcast.sim.sweep_decide``).
    alpha, batch : optional
        With ``decide``: the level 1 - alpha (default 0.05) and the runs per batch (default 20).
    budget : float, optional
        Seconds for the whole call (``bcast sweep --budget``): chunks go in whole rounds of runs and stop once
        it has ended; the result then holds every cell's first runs (or the first cells' runs) that finished,
        and ``execution["budget"]`` says what was left out (finished chunks stay in the cache).
    **keywords
        Fixed controller and feedback keywords (``e=0.5``, ``sigma=0.1``).

    Returns
    -------
    SweepResult
        Per-run arrays (cells, runs), ``rows()`` / ``to_dict()`` / ``csv_text()`` the table, ``plot()``
        the heatmap as a matplotlib Figure.
    """
    from bcast.sim.sweep import make_sweep, run_sweep
    from bcast.sim.sweep_figures import check_heatmap, choose_axes
    from bcast.sim.sweep_outputs import sweep_files, write_sweep
    from bcast.theory.budget import use_budget

    format = _format(format)
    given = {key: value for key, value in {"runs": runs, "iters": iters, "seed": seed}.items() if value is not None}
    with use_budget(_budget(budget)):
        task = _task_of(task, {"N": N, "n": n, "x0": x0, "targets": targets})
        require_finite_start(task)
        spec = make_sweep(task, grid=grid, gain_sets=gain_sets, fixed=fixed, controller=controller,
                          perturbation=perturbation, threshold=threshold, bound=bound, chunk_runs=chunk_runs,
                          decide=decide, alpha=alpha, batch=batch,
                          **({} if feedback is None else {"feedback": feedback}), **given, **keywords)
        draw = out is not None and heatmap is not False and bool(spec.axes)  # no swept axis: nothing to map
        metric_name = metric or ("median_time" if spec.threshold is not None else "diverged_fraction")
        x = y = None
        if draw:
            x, y = choose_axes(spec, heatmap if isinstance(heatmap, str) or heatmap is None else ",".join(heatmap))
            check_heatmap(spec, x, y, metric_name)
        elif (heatmap not in (None, False)) or metric is not None:
            raise InputError("heatmap and metric (--heatmap, --metric) need out (--out) and a swept axis")
        files = sweep_files(format, draw)
        workers, store = _execution(workers, scheduler, cache, out, files)
        with _Client(scheduler) as client:
            result = run_sweep(spec, workers=workers, client=client, store=store, progress=progress)
    result.figure_options = {"x": x, "y": y, "metric": metric_name}
    if "budget" in result.execution and draw:  # a part of the grid only: no heatmap of it
        files = sweep_files(format, False)
    if out is not None:
        write_sweep(result, out, files, format=format)
        result.written = files
    return result


def design(task, *, N=None, n=None, x0=None, targets=None, threshold=None, run_budget=None, iters=None, seed=None,
           controller=None, perturbation=None, feedback=None, first_step=None, ap=None, cp=None, a_scales=None,
           c_scales=None, min_margin=None, chunk_runs=None, workers=1, scheduler=None, cache=None, out=None,
           format="png", progress=False, budget=None, **keywords):
    """Power-law gains that provably meet C4 and converge fastest (``bcast design``); never a set failing C4.

    Parameters
    ----------
    task : str, sympy expression or Task
        A task name or an expression (see :func:`task`); ``N, n, x0, targets`` as for :func:`task`.
    N, n, x0, targets : optional
        The task's sizes, start and targets, as for :func:`task`.
    threshold : float
        Convergence level (>= 0): the search ranks gain sets by the first k with J(x(k)) <= threshold.
    run_budget, iters, seed : int, optional
        Total simulated runs (default 3000), steps per run (2000), base seed (0).
    controller, perturbation, feedback : str, optional
        Defaults: modified, Bernoulli, identity.
    first_step, ap, cp, a_scales, c_scales, min_margin : optional
        The search space (see ``bcast design --help``; defaults :mod:`bcast.sim.design`'s).
    chunk_runs, workers, scheduler, cache : optional
        As for :func:`sweep`.
    out : str or path, optional
        Write ``design.json`` and ``design.<format>`` there, published together.
    format : {"png", "svg", "pdf"}, default "png"
        The figure's format.
    progress : bool, default False
        As for :func:`sweep`.
    budget : float, optional
        Seconds for the whole call (``bcast design --budget``): the search's rungs stop while the final
        evaluation's estimated time is still left, a rung it ends is dropped, and a final evaluation it ends
        keeps its whole rounds of runs; ``budget["time_budget"]`` says what it did.
    **keywords
        The controller's and feedback's keywords (``e=0.5``).

    Returns
    -------
    DesignResult
        ``best`` (its C4 verdict holds), ``comparison``, ``to_dict()``, ``plot()`` (a matplotlib Figure).
    """
    import inspect

    from bcast.sim import design as search
    from bcast.sim.sweep_outputs import design_files, write_design
    from bcast.theory.budget import use_budget

    format = _format(format)
    with use_budget(_budget(budget)):
        task = _task_of(task, {"N": N, "n": n, "x0": x0, "targets": targets})
        require_finite_start(task)
        chosen = {"run_budget": run_budget, "iters": iters, "seed": seed, "controller": controller,
                  "perturbation": perturbation, "feedback": feedback, "first_step": first_step, "ap": ap, "cp": cp,
                  "a_scales": a_scales, "c_scales": c_scales, "min_margin": min_margin, "chunk_runs": chunk_runs}
        defaults = {name: parameter.default for name, parameter in inspect.signature(search.design).parameters.items()}
        chosen = {name: defaults[name] if value is None else value for name, value in chosen.items()}
        files = design_files(format)
        workers, store = _execution(workers, scheduler, cache, out, files)
        with _Client(scheduler) as client:
            result = search.design(task, threshold=threshold, workers=workers, client=client, store=store,
                                   progress=progress, **chosen, **keywords)
    if out is not None:
        write_design(result, out, files, format=format)
    return result


# ---------------------------------------------------------------- repro


#: Peak memory of ``repro --quick`` and of the full reproduction, rounded up from the measured
#: peak resident sizes (190 MiB and 353 MiB on the 2-core reference machine): checked upfront.
REPRO_PEAK_BYTES = {True: 256 * 2**20, False: 512 * 2**20}


def repro(out_dir, *, quick: bool = False, seed: int = 0, format: str = "png", log=None, progress: bool = False) -> dict:
    """Reproduce the paper's Tables 2-3 and Figures 4-9 into ``out_dir`` (``bcast repro``).

    Parameters
    ----------
    out_dir : str or path
        Where ``report.md``, ``tables.json`` and ``fig4.<format>`` ... ``fig9.<format>`` are published,
        all together; checked (and the memory needed) before anything is computed.
    quick : bool, default False
        Small run counts (seconds), the same experiments.
    seed : int, default 0
        The base seed; the same seed gives an identical tables.json.
    format : {"png", "svg", "pdf"}, default "png"
        The figures' format.
    log : callable, optional
        Called with a line of progress per experiment.
    progress : bool, default False
        A bar over the steps on a terminal (their lines are passed to ``log``, or printed).

    Returns
    -------
    dict
        The computed results (the numbers of tables.json, and the figures' data).
    """
    from bcast.paper_repro.run import LOGGED_STEPS, check_out_dir, reproduce
    from bcast.sim.progress import StepProgress

    format = _format(format)
    check_out_dir(out_dir, format)  # the whole destination, before any computing
    require_memory(REPRO_PEAK_BYTES[bool(quick)], "bcast repro" + (" --quick" if quick else ""),
                    "free some memory" + ("" if quick else ", or run repro --quick"))
    if not progress:
        return reproduce(out_dir, quick=quick, seed=seed, log=log, format=format)
    with StepProgress(LOGGED_STEPS, "repro") as bar:  # a bar only on a terminal
        return reproduce(out_dir, quick=quick, seed=seed, format=format,
                         log=lambda message: (bar(f"bcast repro: {message}"), log and log(message)))


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux MemAvailable), or None where unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def require_memory(needed: int, what: str, advice: str) -> None:
    """InputError (one line) when ``needed`` bytes exceed the memory available now; silent where unknown."""
    available = available_memory()
    if available is not None and needed > available:
        raise InputError(f"{what} needs about {needed / 2**20:.0f} MiB of memory, but only "
                         f"{available / 2**20:.0f} MiB are available; {advice}")


# ---------------------------------------------------------------- verify


def verify(report):
    """Re-check every certificate of a ``bcast check --json`` report with the trusted kernel alone.

    Parameters
    ----------
    report : dict, str or path-like
        The report object, its JSON text, or the path of a file holding it.

    Returns
    -------
    list of bcast.kernel.Finding
        One per decided verdict (``where``, ``ok``, ``reason``), and one per printed field that differs
        from its certificate (``printed`` true, never ``ok``); all ``ok`` when every certificate checks.

    Raises
    ------
    InputError
        When the file cannot be read or is not a report that ``bcast check --json`` wrote.
    """
    import os

    from bcast.kernel import verify as kernel_verify
    from bcast.kernel.verify import MalformedReport

    if isinstance(report, (str, os.PathLike)) and not (isinstance(report, str) and report.lstrip().startswith("{")):
        try:
            with open(report, encoding="utf-8") as handle:
                text = handle.read()
        except OSError as error:
            raise InputError(f"cannot read {os.fspath(report)!r}: {error.strerror or error}") from None
    elif isinstance(report, str):
        text = report
    else:
        text = None
    if text is not None:
        try:
            report = json.loads(text)
        except ValueError as error:
            raise InputError(f"not a JSON report: {error}") from None
    try:
        findings = kernel_verify(report)
    except MalformedReport as error:
        raise InputError(str(error)) from None
    return findings + _printed_words(report)


def _printed_words(report) -> list:
    """What the kernel cannot fix but bcast prints from its own specs: each condition's ``statement`` (its spec's),
    and a certified C1's rule tree (``why``, recomputed from the certificate); a finding for each that differs."""
    from bcast.kernel import Finding

    if not isinstance(report, dict) or not isinstance(report.get("conditions"), dict):
        return []
    from bcast.theory.conditions import CONDITIONS

    out = []
    for name, verdict in report["conditions"].items():
        spec = CONDITIONS.get(name) if name in CONDITIONS.names else None
        if spec is None or not isinstance(verdict, dict):
            continue
        if verdict.get("statement") != spec.statement:
            out.append(Finding(f"{name}/statement", False, "the printed statement is not the condition's",
                                printed=True))
        why = (verdict.get("data") or {}).get("why")
        if name == "C1" and why is not None and verdict.get("verdict") == "holds":
            expected = _rule_tree(verdict.get("certificate"))
            detail = verdict.get("detail") or ""
            shown = detail.split("; why: ", 1)[1].split(" (the search had said ", 1)[0] if "; why: " in detail else None
            if why != expected or shown not in (None, "; ".join(line.strip() for line in expected[1:])):
                out.append(Finding("C1/data/why", False, "the printed rule tree is not the certificate's",
                                   printed=True))
    return out


def _rule_tree(bundle):
    """C1's rule tree recomputed from its certificate (a fresh kernel session replaying its proofs)."""
    from bcast.kernel import Session
    from bcast.theory.conditions.templates_c1 import template_rule_tree
    from bcast.theory.conditions.why import c1_rule_tree

    if not isinstance(bundle, dict):
        return None
    session = Session({k: v for k, v in bundle.items() if k not in ("proofs", "verdict", "kernel")})
    for proof in bundle.get("proofs") or []:
        session.prove(proof.get("rule"), proof.get("data") or {})
    return c1_rule_tree(session) or template_rule_tree(session)  # per term, or per template
