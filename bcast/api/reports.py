"""The reports of the facade: named verdicts with a CI gate (:class:`ConditionReport`, :class:`ProofReport`).

A report is a mapping ``name -> Verdict`` (:mod:`bcast.theory.verdicts`) in its
registry's order, with ``require(*names, allow_unknown=False)`` (raises
:class:`ConditionsNotMet`), ``exit_code`` (the CLI's 0 / 3 / 4) and
``gate_lines`` (the one line per unmet verdict the CLI prints first).  A name
may also be a group: ``"all"`` (every verdict) and, for conditions,
``"all-decidable"`` (every condition that a check can make hold: all but C2,
which is a property of the closed loop; ``Condition.decidable``).
"""
from __future__ import annotations

import json

from bcast.display import short_label, shortened
from bcast.errors import InputError

__all__ = ["ConditionReport", "ConditionsNotMet", "ProofReport", "VerdictReport"]


class ConditionsNotMet(AssertionError):
    """A required verdict does not hold; the message names each one with its witness.

    An ``AssertionError``, so that a failed ``require`` fails a test.

    Parameters
    ----------
    message : str
        One line per unmet verdict (``VerdictReport.gate_lines``), after a count.
    failed, unknown : sequence of Verdict
        The required verdicts that fail, and those that are unknown (when not allowed).

    Attributes
    ----------
    failed, unknown : list of Verdict
        As given.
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


class VerdictReport:
    """Named verdicts (conditions or claims) with a CI gate; a mapping ``name -> Verdict``.

    ``require(*names, allow_unknown=False)`` raises :class:`ConditionsNotMet` unless
    every named verdict holds (or is unknown, when allowed); ``exit_code(names,
    allow_unknown)`` gives the CLI's 0 / 3 / 4; ``gate_lines(names, allow_unknown)``
    the one line per offending verdict that the CLI prints first.  A name may be a
    group of :meth:`groups` (``"all"``; ``"all-decidable"`` for conditions).
    """

    kind = "verdict"

    def __init__(self, verdicts: dict, names: tuple):
        self.verdicts = dict(verdicts)
        self._names = tuple(names)

    @classmethod
    def groups(cls) -> dict:
        """``{group name: (member names)}``: ``"all"`` is every registered name."""
        return {"all": cls.registered()}

    @classmethod
    def registered(cls) -> tuple:  # pragma: no cover - every report kind overrides it
        """The registered names, in their registry's order.

        Returns
        -------
        tuple of str
            Every name this kind of report holds.
        """
        return ()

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
        """The (name, Verdict) pairs, in the registry's order.

        Returns
        -------
        ItemsView
            As ``dict.items()``.
        """
        return self.verdicts.items()

    def _required(self, names) -> list:
        names = list(names) or list(self.verdicts)
        groups = self.groups()
        expanded = []
        for name in names:
            for member in groups.get(name, (name,)):
                if member not in expanded:
                    expanded.append(member)
        unknown_names = [name for name in expanded if name not in self.verdicts]
        if unknown_names:
            raise InputError(f"unknown {self.kind} {unknown_names[0]!r}; choose from {', '.join(self._names)} "
                             f"(or {' / '.join(repr(group) for group in groups)})")
        return expanded

    def offending(self, names=(), *, allow_unknown: bool = False) -> tuple[list, list]:
        """The (failed, unknown) Verdicts among ``names``; unknown is empty when allowed.

        Parameters
        ----------
        names : sequence of str, optional
            The verdicts required (names or groups of :meth:`groups`); all of them when empty.
        allow_unknown : bool, default False
            Accept "unknown" as well as "holds".

        Returns
        -------
        failed : list of Verdict
            The required verdicts that fail.
        unknown : list of Verdict
            Those that are unknown (empty with ``allow_unknown``).
        """
        names = self._required(names)
        failed = [self.verdicts[name] for name in names if self.verdicts[name].verdict == "fails"]
        unknown = [] if allow_unknown else [self.verdicts[name] for name in names
                                            if self.verdicts[name].verdict == "unknown"]
        return failed, unknown

    def gate_lines(self, names=(), *, allow_unknown: bool = False) -> list[str]:
        """One line per required verdict that is not met, naming it and its witness.

        Parameters
        ----------
        names : sequence of str, optional
            The verdicts required (names or groups of :meth:`groups`); all of them when empty.
        allow_unknown : bool, default False
            Accept "unknown" as well as "holds".

        Returns
        -------
        list of str
            What ``bcast check --require`` prints first: ``"C4 fails: ...; witness: ..."``.
        """
        failed, unknown = self.offending(names, allow_unknown=allow_unknown)
        lines = [f"{v.name} fails: {shortened(_reason(v), 200)}{_witness_text(v)}" for v in failed]
        lines += [f"{v.name} unknown: {shortened(v.detail, 200)}" for v in unknown]
        return lines

    def exit_code(self, names=(), *, allow_unknown: bool = False) -> int:
        """The CI gate's exit code: 0 when every required verdict holds, 3 when one fails, 4 when one is unknown.

        Parameters
        ----------
        names : sequence of str, optional
            The verdicts required (names or groups of :meth:`groups`); all of them when empty.
        allow_unknown : bool, default False
            Accept "unknown" as well as "holds".

        Returns
        -------
        int
            0, 3 (``bcast.errors.EXIT_REQUIRED_FAILS``) or 4 (``EXIT_REQUIRED_UNKNOWN``).
        """
        from bcast.errors import EXIT_OK, EXIT_REQUIRED_FAILS, EXIT_REQUIRED_UNKNOWN

        failed, unknown = self.offending(names, allow_unknown=allow_unknown)
        return EXIT_REQUIRED_FAILS if failed else EXIT_REQUIRED_UNKNOWN if unknown else EXIT_OK

    def require(self, *names, allow_unknown: bool = False):
        """Raise :class:`ConditionsNotMet` unless each of ``names`` (default: all) holds; returns self.

        Parameters
        ----------
        *names : str
            The verdicts required, e.g. ``"C1", "C3", "C4", "C5"``, or a group of :meth:`groups`
            (``"all-decidable"``: every condition but C2, which no check decides).
        allow_unknown : bool, default False
            Accept "unknown" as well as "holds".

        Returns
        -------
        VerdictReport
            This report, so that ``bcast.check(...).require(...)`` chains.

        Raises
        ------
        ConditionsNotMet
            When a required verdict fails, or is unknown and ``allow_unknown`` is False.
        """
        failed, unknown = self.offending(names, allow_unknown=allow_unknown)
        if failed or unknown:
            lines = self.gate_lines(names, allow_unknown=allow_unknown)
            raise ConditionsNotMet(f"{len(lines)} required {self.kind}(s) not met:\n" + "\n".join(lines),
                                   failed, unknown)
        return self

    def to_json(self, **kwargs) -> str:
        """:meth:`to_dict` as a JSON string.

        Parameters
        ----------
        **kwargs
            Passed to ``json.dumps`` (``indent=2``, ...).

        Returns
        -------
        str
            Strict JSON (no NaN or infinities).
        """
        return json.dumps(self.to_dict(), allow_nan=False, **kwargs)

    def __repr__(self):
        inner = ", ".join(f"{name}={v.verdict}" for name, v in self.verdicts.items())
        return f"{type(self).__name__}({inner})"

    def _repr_html_(self) -> str:
        """A table in Jupyter: one row per verdict (name, verdict, method, detail), as ``bcast check`` prints."""
        from bcast.display import html_table

        rows = [(name, v.verdict, v.method, shortened(v.detail, 300)) for name, v in self.verdicts.items()]
        return html_table((self.kind, "verdict", "method", "detail"), rows, caption=self._caption())

    def _caption(self) -> str:
        task = getattr(self, "task", None)
        return f"{type(self).__name__}" + (f" of {short_label(task.label)}" if task is not None else "")


class ConditionReport(VerdictReport):
    """Theorem 1's conditions C1-C5 for one task, gains and perturbation (:func:`bcast.check`).

    A mapping from the condition's name to its Verdict, in the registry's order
    (``bcast.theory.conditions.CONDITIONS``); each verdict's ``statement`` is the
    condition as the paper states it and as bcast reads it.  ``to_dict()`` is exactly
    the object ``bcast check --json`` prints: ``{"task", "gains", "perturbation", "box",
    "conditions"}``; ``task.label`` is the task as the user wrote it.

    Parameters
    ----------
    verdicts : dict
        ``{"C1": Verdict, ...}``, as ``bcast.theory.conditions.check_all`` gives them.
    task : bcast.theory.tasks.Task
        The task checked.
    gains : bcast.Gains
        The gains checked (C4).
    gains_summary : dict
        The gains as the output shows them, with where they came from.
    perturbation : object
        The law of beta checked (C5), a ``bcast.theory.perturbations`` law.
    box, box_text : object
        C1's domain (None: R^{nN}) and its text.
    domain : str
        C1's domain in words.

    Attributes
    ----------
    task, gains, gains_summary, perturbation, box, box_text, domain
        As given.
    """

    kind = "condition"

    def __init__(self, verdicts, *, task, gains, gains_summary, perturbation, box, box_text, domain):
        super().__init__(verdicts, self.registered())
        self.task = task
        self.gains = gains
        self.gains_summary = gains_summary
        self.perturbation = perturbation
        self.box = box
        self.box_text = box_text
        self.domain = domain

    @classmethod
    def registered(cls) -> tuple:
        """The conditions' names, C1 ... C5.

        Returns
        -------
        tuple of str
            ``bcast.theory.conditions.CONDITIONS.names``.
        """
        from bcast.theory.conditions import CONDITIONS

        return CONDITIONS.names

    @classmethod
    def groups(cls) -> dict:
        """The groups a requirement may name.

        Returns
        -------
        dict
            ``"all"`` and ``"all-decidable"`` (the conditions whose spec is ``decidable``: all but C2).
        """
        from bcast.theory.conditions import CONDITIONS

        return {"all": CONDITIONS.names,
                "all-decidable": tuple(name for name, spec in CONDITIONS.items() if spec.decidable)}

    def to_dict(self) -> dict:
        """The report as ``bcast check --json`` prints it.

        Returns
        -------
        dict
            ``{"task", "gains", "perturbation", "box", "conditions": {name: Verdict.to_dict()}}``.
        """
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
    """Every claim of the proof of Theorem 1 (:func:`bcast.proofs`); ``to_dict()`` is ``bcast proofs --json``.

    Parameters
    ----------
    verdicts : dict
        ``{claim name: Verdict}``, as ``bcast.proofs_checks.run.check_proofs`` gives them.
    task : bcast.theory.tasks.Task, optional
        The task the claims were checked on.
    """

    kind = "claim"

    def __init__(self, verdicts, *, task=None):
        super().__init__(verdicts, self.registered())
        self.task = task

    @classmethod
    def registered(cls) -> tuple:
        """The claims' names, in the proof's order.

        Returns
        -------
        tuple of str
            ``bcast.proofs_checks.claims.CLAIMS.names``.
        """
        from bcast.proofs_checks.claims import CLAIMS

        return CLAIMS.names

    def to_dict(self) -> dict:
        """The report as ``bcast proofs --json`` prints it.

        Returns
        -------
        dict
            ``{"claims": {name: Verdict.to_dict()}}``.
        """
        return {"claims": {name: verdict.to_dict() for name, verdict in self.verdicts.items()}}


# They are the facade's: shown (in tracebacks, reprs, help) by where users import them.
for _public in (ConditionsNotMet, VerdictReport, ConditionReport, ProofReport):
    _public.__module__ = "bcast.api"
del _public
