"""The public Python API, one import away: ``import bcast``.

Each function here is what the matching ``bcast`` subcommand does, with the
same defaults (they come from one place: the task's family for gains and e,
:data:`bcast.sim.config.DEFAULTS` for the simulation) and the same refusals
(:class:`bcast.InputError`, with the CLI's one-line message).

>>> import bcast
>>> report = bcast.check("consensus")
>>> report["C4"].verdict
'holds'
>>> report.require("C1", "C3", "C4", "C5")      # raises bcast.ConditionsNotMet otherwise

This module is the layer where theory meets sim (the C2 evidence of
:func:`check` comes from a simulation); the command line sits above it.
"""
from __future__ import annotations

import json
import re

import numpy as np

from bcast.errors import InputError

__all__ = [
    "task", "check", "simulate", "proofs", "repro", "verify",
    "VerdictReport", "ConditionReport", "ProofReport", "ConditionsNotMet",
]

_SYMBOL = re.compile(r"(?<![A-Za-z0-9_])x_([0-9]{1,6})_([0-9]{1,6})(?![A-Za-z0-9_])")


# ---------------------------------------------------------------- tasks


def infer_sizes(text: str) -> tuple[int, int]:
    """The smallest (N, n) covering every symbol ``x_<i>_<d>`` named in ``text`` (1, 1 when none).

    A plain scan of the names; the expression itself is parsed, and any bad name
    refused, by :func:`bcast.theory.parser.parse_expression`.
    """
    pairs = [(int(i), int(d)) for i, d in _SYMBOL.findall(text)]
    if not pairs:
        return 1, 1
    return max(1, max(i for i, _ in pairs)), max(1, max(d for _, d in pairs))


def parse_positions(text: str, option: str = "x0") -> np.ndarray:
    """``'x11,x12;x21,x22'`` as an (N, n) array: robot by robot, every group the same length, all finite."""
    import math

    groups = [g.strip() for g in text.strip().strip(";").split(";")]
    rows = []
    for g in groups:
        try:
            row = [float(v) for v in g.split(",")]
        except ValueError:
            raise InputError(f"{option}: expected numbers like '90,60;80,80', got {g!r}") from None
        if not all(math.isfinite(v) for v in row):
            raise InputError(f"{option}: every coordinate must be finite, got {g!r}")
        rows.append(row)
    if not rows or len({len(r) for r in rows}) != 1:
        raise InputError(f"{option}: every robot needs the same number of coordinates, got {text!r}")
    return np.array(rows, dtype=float)


def task(spec, *, N=None, n=None, x0=None, **params):
    """A coordination task: a built-in name or a cost expression, as ``--task`` / ``--task-expr``.

    Parameters
    ----------
    spec : str or Task
        A registered task name (``bcast.theory.tasks.TASK_NAMES``: ``"consensus"``, eq. (21);
        ``"role-assignment"``, eq. (6); ...), or your own J as text over the symbols
        ``x_<i>_<d>`` (robot i, coordinate d, both from 1), e.g. ``"(x_1_1-3)**2 + x_1_2**2"``.
        A Task is returned unchanged.
    N, n : int, optional
        Robots and dimensions per robot.  Default: the task's own (Table 1's 6 and 2 for the
        built-ins), or for an expression the smallest sizes covering its symbols (or x0's shape).
    x0 : array_like (N, n) or str, optional
        Initial positions x(0); text as ``'x11,x12;x21,x22;...'``.  Default: Table 1's for the
        built-ins at N=6, n=2, a documented layout otherwise, the origin for an expression.
    **params
        The family's parameters, e.g. ``lam`` for role assignment (eq. (6)'s lambda).

    Returns
    -------
    Task
        With ``cost``, ``gradient``, ``hessian`` over (..., N, n) batches and ``family`` (defaults).
    """
    from bcast.theory.tasks import FAMILIES, Task, make_task, task_from_expression

    if isinstance(spec, Task):
        if N is not None or n is not None or x0 is not None or params:
            raise InputError("task: a Task is used as it is; give N, n, x0 or parameters with a name instead")
        return spec
    if not isinstance(spec, str) or not spec.strip():
        raise InputError(f"task must be a task name ({', '.join(FAMILIES.names)}) or an expression, got {spec!r}")
    if isinstance(x0, str):
        x0 = parse_positions(x0)
    if spec in FAMILIES:
        if x0 is not None:
            shape = np.shape(x0)
            N = shape[0] if N is None and len(shape) == 2 else N
            n = shape[1] if n is None and len(shape) == 2 else n
        return make_task(spec, N=N, n=n, x0=x0, **params)
    if params:
        raise InputError(f"an expression task takes no parameters, got {', '.join(sorted(params))}")
    inferred_N, inferred_n = infer_sizes(spec)
    if x0 is not None and len(np.shape(x0)) == 2:
        inferred_N, inferred_n = np.shape(x0)
    return task_from_expression(spec, N=inferred_N if N is None else N, n=inferred_n if n is None else n, x0=x0)


def _as_task(value):
    return task(value) if isinstance(value, str) else value


# ---------------------------------------------------------------- reports of verdicts


class ConditionsNotMet(AssertionError):
    """A required verdict does not hold; the message names each one with its witness.

    Attributes ``failed`` and ``unknown`` list the offending :class:`~bcast.theory.verdicts.Verdict` s.
    """

    def __init__(self, message: str, failed=(), unknown=()):
        super().__init__(message)
        self.failed = list(failed)
        self.unknown = list(unknown)


def _witness_text(verdict) -> str:
    """The witness of a failed verdict in one short phrase (its sub-checks' when it has none)."""
    witness = verdict.witness
    if witness is None:
        for sub in verdict.checks:
            if sub.verdict == verdict.verdict and sub.witness is not None:
                return _witness_text(sub)
        return ""
    text = " ".join(json.dumps(witness, default=str).split())
    return "; witness: " + (text if len(text) <= 160 else text[:157] + "...")


def _reason(verdict) -> str:
    """A failed verdict's reason: its first failing sub-check's, when its own detail only lists them."""
    failing = [sub for sub in verdict.checks if sub.verdict == "fails"]
    if failing and verdict.detail.startswith("fails:"):
        return f"{failing[0].name}: {failing[0].detail}"
    return verdict.detail


def _short(text: str, width: int = 200) -> str:
    text = " ".join(text.split())
    return text if len(text) <= width else text[: width - 3] + "..."


class VerdictReport:
    """Named verdicts (conditions or claims) with a CI gate; a mapping ``name -> Verdict``.

    ``require(*names, allow_unknown=False)`` raises :class:`ConditionsNotMet` unless
    every named verdict holds (or is unknown, when allowed); ``exit_code(names,
    allow_unknown)`` gives the CLI's 0 / 3 / 4; ``gate_lines(names, allow_unknown)``
    the one line per offending verdict that the CLI prints first.
    """

    kind = "verdict"

    def __init__(self, verdicts: dict, names: tuple):
        self.verdicts = dict(verdicts)
        self._names = tuple(names)

    def __getitem__(self, name):
        try:
            return self.verdicts[name]
        except KeyError:
            raise InputError(f"unknown {self.kind} {name!r}; choose from {', '.join(self._names)}") from None

    def __iter__(self):
        return iter(self.verdicts)

    def __len__(self):
        return len(self.verdicts)

    def items(self):
        return self.verdicts.items()

    def _required(self, names) -> list:
        names = list(names) or list(self.verdicts)
        unknown_names = [name for name in names if name not in self.verdicts]
        if unknown_names:
            raise InputError(f"unknown {self.kind} {unknown_names[0]!r}; choose from {', '.join(self._names)}")
        return names

    def offending(self, names=(), *, allow_unknown: bool = False) -> tuple[list, list]:
        """(failed, unknown) Verdicts among ``names`` (all when empty); unknown is empty when allowed."""
        names = self._required(names)
        failed = [self.verdicts[name] for name in names if self.verdicts[name].verdict == "fails"]
        unknown = [] if allow_unknown else [self.verdicts[name] for name in names
                                            if self.verdicts[name].verdict == "unknown"]
        return failed, unknown

    def gate_lines(self, names=(), *, allow_unknown: bool = False) -> list[str]:
        """One line per required verdict that is not met, naming it and its witness."""
        failed, unknown = self.offending(names, allow_unknown=allow_unknown)
        lines = [f"{v.name} fails: {_short(_reason(v))}{_witness_text(v)}" for v in failed]
        lines += [f"{v.name} unknown: {_short(v.detail)}" for v in unknown]
        return lines

    def exit_code(self, names=(), *, allow_unknown: bool = False) -> int:
        """0 when every required verdict holds, 3 when one fails, 4 when one is unknown (not allowed)."""
        from bcast.errors import EXIT_OK, EXIT_REQUIRED_FAILS, EXIT_REQUIRED_UNKNOWN

        failed, unknown = self.offending(names, allow_unknown=allow_unknown)
        return EXIT_REQUIRED_FAILS if failed else EXIT_REQUIRED_UNKNOWN if unknown else EXIT_OK

    def require(self, *names, allow_unknown: bool = False):
        """Raise :class:`ConditionsNotMet` unless each of ``names`` (default: all) holds; returns self.

        Parameters
        ----------
        *names : str
            The verdicts required, e.g. ``"C1", "C3", "C4", "C5"``.
        allow_unknown : bool, default False
            Accept "unknown" as well as "holds".
        """
        failed, unknown = self.offending(names, allow_unknown=allow_unknown)
        if failed or unknown:
            lines = self.gate_lines(names, allow_unknown=allow_unknown)
            raise ConditionsNotMet(f"{len(lines)} required {self.kind}(s) not met:\n" + "\n".join(lines),
                                   failed, unknown)
        return self

    def to_json(self, **kwargs) -> str:
        """:meth:`to_dict` as a JSON string."""
        return json.dumps(self.to_dict(), allow_nan=False, **kwargs)

    def __repr__(self):
        inner = ", ".join(f"{name}={v.verdict}" for name, v in self.verdicts.items())
        return f"{type(self).__name__}({inner})"


class ConditionReport(VerdictReport):
    """Theorem 1's conditions C1-C5 for one task, gains and perturbation (:func:`check`).

    A mapping from the condition's name to its Verdict, in the registry's order
    (``bcast.theory.conditions.CONDITIONS``).  ``to_dict()`` is exactly the object
    ``bcast check --json`` prints: ``{"task", "gains", "perturbation", "box", "conditions"}``.
    """

    kind = "condition"

    def __init__(self, verdicts, *, task, gains, gains_summary, perturbation, box, box_text, domain):
        from bcast.theory.conditions import CONDITIONS

        super().__init__(verdicts, CONDITIONS.names)
        self.task = task
        self.gains = gains
        self.gains_summary = gains_summary
        self.perturbation = perturbation
        self.box = box
        self.box_text = box_text
        self.domain = domain

    def to_dict(self) -> dict:
        """``{"task", "gains", "perturbation", "box", "conditions": {name: Verdict.to_dict()}}``."""
        from bcast.jsonio import to_jsonable

        from bcast.theory.conditions.certify import written_box

        written = self.task.written()
        task = {**self.task.describe(), "written": None if written is None else {**written, "box": written_box(self.box)}}
        schedules = {key: getattr(getattr(self.gains, key), "text", None) for key in ("a", "c")}
        return to_jsonable({
            "task": task,
            "gains": {**self.gains_summary, "written": None if None in schedules.values() else schedules},
            "perturbation": self.perturbation.name,
            "box": self.box_text,
            "conditions": {name: verdict.to_dict() for name, verdict in self.verdicts.items()},
        })


class ProofReport(VerdictReport):
    """Every claim of the proof of Theorem 1 (:func:`proofs`); ``to_dict()`` is ``bcast proofs --json``."""

    kind = "claim"

    def __init__(self, verdicts):
        from bcast.proofs_checks.claims import CLAIMS

        super().__init__(verdicts, CLAIMS.names)

    def to_dict(self) -> dict:
        """``{"claims": {name: Verdict.to_dict()}}``."""
        return {"claims": {name: verdict.to_dict() for name, verdict in self.verdicts.items()}}


# ---------------------------------------------------------------- check, simulate, proofs, repro


def gains_summary(gains, task) -> dict:
    """The gains in force for reports: the ``--gains`` text when they have Table 1's form, their specs,
    each expression's text (``a_expr``, ``c_expr``), and which schedules are the task's defaults
    (``default``: "default: ...", "default a: ..." or "default c: ...", else None)."""
    from bcast.theory.gains import gains_spec, gains_spec_string, paper_gains

    specs = gains_spec(gains)
    a, c = specs["a"], specs["c"]
    text = None
    if a.get("kind") == c.get("kind") == "paired-power-law" and not a.get("family") and c.get("shift") == 0:
        text = gains_spec_string({"a0": f"{a['scale']:g}", "av": f"{a['shift']:g}", "ap": f"{a['exponent']:g}",
                                  "c0": f"{c['scale']:g}", "cp": f"{c['exponent']:g}"})
    default = gains_spec(paper_gains(**task.family.default_gains))
    same = [name for name in ("a", "c") if specs[name] == default[name]]
    which = {("a", "c"): "", ("a",): " a", ("c",): " c"}.get(tuple(same))
    note = None if which is None else f"default{which}: {task.family.defaults_source}"
    expressions = {f"{name}_expr": specs[name]["expression"] for name in ("a", "c")
                   if specs[name].get("kind") == "expression"}
    return {"spec": text, "default": note, "paper_default": note is not None and task.family.defaults_from_paper,
            **specs, **expressions}


def _refuse_unknown(function, unknown: dict, hint: str = "") -> None:
    """InputError for the first keyword of ``unknown`` (a ``**`` catch), naming the keywords ``function`` takes.

    The facade's refusal of unknown keywords, worded as :func:`bcast.sim.config.make_config`'s.
    """
    if not unknown:
        return
    import inspect

    taken = [p.name for p in inspect.signature(function).parameters.values() if p.kind is p.KEYWORD_ONLY]
    name = next(iter(unknown))
    raise InputError(f"unknown keyword {name!r}; {function.__name__} takes {', '.join(taken)}{hint}")


def check(task, *, gains=None, perturbation="bernoulli", box=None, c2=None, **unknown) -> ConditionReport:
    """Check Theorem 1's conditions C1-C5, each to a verdict with its method and evidence.

    Parameters
    ----------
    task : str or Task
        A task name or an expression (see :func:`task`).
    gains : Gains, str or dict, optional
        The schedules a(k), c(k) of eqs. (4)/(8): ``Gains(a, c)``, ``"a0=..,av=..,ap=..,c0=..,cp=.."``
        or a dict of those keys.  Default: the task's own (the paper's for its tasks; a schedule that
        meets C4 for an expression).
    perturbation : str or Perturbation, default "bernoulli"
        The law of beta_ij (C5); ``bcast.theory.perturbations.PERTURBATION_NAMES``.
    box : str or (lower, upper), optional
        Check C1 on this box instead of R^{nN}: ``"LO,HI"`` or bounds per coordinate.
    c2 : str or dict, optional
        Gather C2 evidence by simulating: a controller name, or a dict of :func:`simulate` keywords
        (``controller``, ``runs``, ``iters``, ``seed``, ``e``, ...).  Without it C2 is "unknown":
        C2 is a property of the closed loop, not of J.  Defaults: 10 runs of 2000 steps, seed 0
        (``runs`` and ``iters`` integers >= 1, ``seed`` >= 0, as ``bcast check --runs/--iters/--seed``).
    **unknown
        Refused: any other keyword is an InputError (simulation keywords such as ``e`` go in ``c2``).

    Returns
    -------
    ConditionReport
        ``report["C1"]`` ... ``report["C5"]`` are Verdicts (holds / fails / unknown, method, detail,
        sub-checks, witness); ``report.require(...)`` is a CI gate.
    """
    import warnings

    from bcast.theory.conditions import check_all, normalise_box, require_checkable
    from bcast.theory.perturbations import as_perturbation

    _refuse_unknown(check, unknown, "; simulation keywords go in c2, e.g. c2={'controller': 'modified', ...}"
                    if unknown.keys() & _simulate_keywords() else "")
    task = _as_task(task)
    require_checkable(task)  # before any simulation: C1/C3 need J symbolically, or as a sum of terms
    gains = _gains_or_default(gains, task)
    perturbation = as_perturbation(perturbation)
    box_text = box if isinstance(box, str) or box is None else "given"
    box = normalise_box(box, task.N * task.n)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")  # numeric/sympy warnings are data here, never output
        evidence = None if c2 is None else _c2_evidence(task, gains, perturbation, c2)
        results = check_all(task, gains, perturbation, box=box, c2_evidence=evidence)
    return ConditionReport(results, task=task, gains=gains, gains_summary=gains_summary(gains, task),
                           perturbation=perturbation, box=box, box_text=box_text, domain=_domain(box, task.N * task.n))


#: C2 evidence defaults: runs and steps of the simulation, and the positions recorded at most.
C2_DEFAULTS = {"runs": 10, "iters": 2000, "seed": 0}
C2_MAX_RECORDED = 2**23  # recorded position elements (64 MiB) above which only final positions are kept


#: The least value of each C2 integer, as ``bcast check``'s --runs, --iters (positive_int), --seed.
C2_MINIMA = {"runs": 1, "iters": 1, "seed": 0}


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
    for key in ("task", "gains", "perturbation", "record_positions", "record_ahat"):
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
    recorded = keywords["runs"] * (keywords["iters"] + 1) * task.N * task.n
    result = engine_simulate(task, gains=gains, perturbation=perturbation, record_ahat=False,
                             record_positions=recorded <= C2_MAX_RECORDED, **keywords)
    return c2_evidence_from_simulation(result)


def _gains_or_default(gains, task):
    from bcast.theory.gains import as_gains, paper_gains

    return paper_gains(**task.family.default_gains) if gains is None else as_gains(gains)


def _domain(box, m: int) -> str:
    """``R^{nN}``, or the normalised box as ``[LO, HI]^m`` (one interval per coordinate otherwise)."""
    if box is None:
        return "R^{nN}"
    lower, upper = box
    if np.all(lower == lower[0]) and np.all(upper == upper[0]):
        return f"[{lower[0]:g}, {upper[0]:g}]^{m}"
    return " x ".join(f"[{lo:g}, {hi:g}]" for lo, hi in zip(lower, upper))


def simulate(task, **keywords):
    """Simulate the broadcast control system, eqs. (1)-(5), (7)-(8): many runs at once.

    Parameters
    ----------
    task : str or Task
        A task name or an expression (see :func:`task`).
    **keywords
        Exactly the keywords of :func:`bcast.sim.engine.simulate` (see ``help(bcast.sim.engine.simulate)``):
        ``controller`` (default ``"modified"``), its own keywords (``e``, ``limit``; ``c_bar``),
        ``gains`` (default: the task's), ``feedback`` (and ``q``, ``sigma``), ``perturbation``,
        ``runs``, ``iters``, ``seed``, ``threshold``, ``radius``, ``bound``, ``record_positions``, ...
        Unknown keywords are refused.

    Returns
    -------
    SimulationResult
        Arrays in the axis order (runs, steps, robots, dims); ``convergence_time`` and
        ``divergence_step`` use ``bcast.NEVER`` (-1) for "never".
    """
    from bcast.sim.engine import simulate as engine_simulate

    return engine_simulate(_as_task(task), **keywords)


def proofs(task, *, gains=None, e=None, perturbation="bernoulli", runs=None, iters=None, seed=None,
           **unknown) -> ProofReport:
    """Check every claim of the proof of Theorem 1, literally as printed (``bcast proofs``).

    Parameters
    ----------
    task : str or Task
        A task name or an expression (see :func:`task`).
    gains : Gains, str or dict, optional
        As for :func:`check`; default: the task's own.
    e : float, optional
        The saturation level of gamma, eq. (7); default: the task's (the paper's 1 for consensus,
        Table 1's 0.5 for role assignment).
    perturbation : str or Perturbation, default "bernoulli"
        The law of beta_ij.
    runs, iters, seed : int, optional
        Simulated trajectories of the modified controller (and the standard one, for the
        instability claim) on which the claims are checked; default
        ``bcast.proofs_checks.evidence.PROOF_DEFAULTS``: 4 runs of 2000 steps, seed 0.
    **unknown
        Refused: any other keyword is an InputError (the controller is always the modified one).

    Returns
    -------
    ProofReport
        ``report["eq18"]`` ... are Verdicts; a claim that fails has a witness and, where the paper's
        statement can be corrected, a ``corrected`` Verdict.  ``report.require(...)`` is a CI gate.
    """
    from bcast.proofs_checks.run import PROOF_DEFAULTS, check_proofs

    _refuse_unknown(proofs, unknown, "; the proof is of the modified controller, eqs. (3), (7), (8)"
                    if "controller" in unknown else "")
    task = _as_task(task)
    gains = _gains_or_default(gains, task)
    e = task.family.default_e if e is None else e
    given = {"runs": runs, "iters": iters, "seed": seed}
    sizes = {key: PROOF_DEFAULTS[key] if value is None else value for key, value in given.items()}
    return ProofReport(check_proofs(task, gains, e, perturbation, **sizes))


def repro(out_dir, *, quick: bool = False, seed: int = 0, log=None) -> dict:
    """Reproduce the paper's Tables 2-3 and Figures 4-9 into ``out_dir`` (``bcast repro``).

    Parameters
    ----------
    out_dir : str or path
        Where ``report.md``, ``tables.json`` and ``fig4.png`` ... ``fig9.png`` are published, all together.
    quick : bool, default False
        Small run counts (seconds), the same experiments.
    seed : int, default 0
        The base seed; the same seed gives an identical tables.json.
    log : callable, optional
        Called with a line of progress per experiment.

    Returns
    -------
    dict
        The computed results (the numbers of tables.json, and the figures' data).
    """
    from bcast.paper_repro.run import reproduce

    return reproduce(out_dir, quick=quick, seed=seed, log=log)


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
        One per decided verdict (``where``, ``ok``, ``reason``); all ``ok`` when every certificate checks.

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
        return kernel_verify(report)
    except MalformedReport as error:
        raise InputError(str(error)) from None
