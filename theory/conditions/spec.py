"""The spec of one of Theorem 1's conditions: its name, what it says, what it needs, its check.

A condition is one module (``c1.py`` ... ``c5.py``) that ends with its
``CONDITION = Condition(...)``; the registry
:data:`bcast.theory.conditions.CONDITIONS` lists them, and everything that needs
"all conditions" (``check_all``, the CLI table, the reproduction report, the
tests) iterates the registry.

What a condition says is written once, in its spec: ``paper`` (the condition as
the paper prints it) and, where bcast checks something other than the printed
words, ``reading`` with the name of its section in docs/readings.md.  Every
verdict of :meth:`Condition.run` carries both in its ``statement``
(:attr:`Condition.statement`), and ``bcast check --help`` and the docs page "C1-C5, as printed and as
read" (generated from these specs) show them.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from bcast.theory.verdicts import Verdict

__all__ = ["INPUTS", "Condition"]

#: The inputs a condition's check may take, by keyword:
#: ``task`` (a ``bcast.theory.tasks.Task``), ``box`` (C1's domain, see
#: :func:`~bcast.theory.conditions.boxes.normalise_box`), ``gains``
#: (``bcast.theory.gains.Gains``), ``perturbation`` (a
#: ``bcast.theory.perturbations`` law) and ``c2_evidence`` (simulation evidence,
#: keys documented in :func:`~bcast.theory.conditions.c2.check_c2`).
INPUTS = ("task", "box", "gains", "perturbation", "c2_evidence")


def _searched(name: str, check, arguments) -> Verdict:
    """The search's verdict; a search that breaks down decides nothing (the kernel decides anyway)."""
    try:
        return check(**arguments)
    except Exception as error:  # noqa: BLE001 - the search is untrusted: its breakdown is "unknown", never a crash
        return Verdict(name, "unknown", "search", f"the search stopped ({type(error).__name__}: "
                       f"{' '.join(str(error).split())[:120]}); only the kernel's own proposals were tried",
                       data={"search_error": type(error).__name__})


def _certified(name: str, certify, found: Verdict, arguments) -> Verdict:
    """The certifier's verdict; a certifier that breaks down leaves nothing decided."""
    from bcast.theory.conditions.certify import reconcile

    try:
        return certify(found, **arguments)
    except Exception as error:  # noqa: BLE001 - proposing is searching: a breakdown decides nothing
        demoted = reconcile(found or Verdict(name, "unknown", "kernel", "no proposal checked"), None)
        return demoted.with_changes(data={**demoted.data, "certifier_error": f"{type(error).__name__}: "
                                          f"{' '.join(str(error).split())[:120]}"})


@dataclass(frozen=True)
class Condition:
    """One condition of Theorem 1.

    Parameters
    ----------
    name : str
        ``"C1"`` ... ``"C5"``; the key of the registry and of ``check_all``'s result.
    title : str
        A short summary of the condition in one line (tables, reports).
    needs : tuple of str
        The inputs (among :data:`INPUTS`) that ``check`` takes, by keyword, in
        its signature's order.
    check : callable
        ``check(**{need: value}) -> Verdict`` named ``name``: the searcher.
    certify : callable
        ``certify(verdict, **{need: value}) -> Verdict``: proposes kernel proofs for the search's
        verdict and returns what the kernel established (:func:`.certify.reconcile`); the
        default, :func:`.certify.uncertified`, decides nothing.
    prepass : callable or None
        ``prepass(**{need: value}) -> Verdict``: the kernel's own cheap proposals, tried before the
        (possibly slow) search; a decided prepass verdict is the answer, and the search is skipped.
    paper : str
        The condition as the paper states it (Theorem 1's list, in plain text).
    reading : str or None
        What bcast checks, where that differs from ``paper``'s words; None when it
        checks the printed statement as it stands.
    reading_name : str or None
        The section of docs/readings.md that gives the reading and its reasons.
    decidable : bool
        False when no check of J, the gains or the law of beta can make the
        condition hold (C2, a property of the closed loop): ``--require
        all-decidable`` leaves it out.
    meaning : str or None
        What a ``holds`` of the condition promises where that is not plain from the statement
        (C3: several global minimisers, or only local ones); ``bcast check --help`` prints it.
    """

    name: str
    title: str
    needs: tuple[str, ...]
    check: Callable[..., Verdict]
    certify: Callable[..., Verdict] | None = None
    prepass: Callable[..., Verdict] | None = None
    paper: str = ""
    reading: str | None = None
    reading_name: str | None = None
    decidable: bool = True
    meaning: str | None = None

    def __post_init__(self):
        object.__setattr__(self, "needs", tuple(self.needs))
        unknown = [need for need in self.needs if need not in INPUTS]
        if unknown:
            raise ValueError(f"condition {self.name}: unknown inputs {unknown}; choose among {INPUTS}")
        if (self.reading is None) != (self.reading_name is None):
            raise ValueError(f"condition {self.name}: a reading needs its docs/readings.md name, and a name its reading")

    @property
    def statement(self) -> str:
        """What is checked, in words: the paper's statement and, where bcast reads it otherwise, the reading.

        ``"paper: <paper>"``, followed by ``" bcast reads it as (docs/readings.md: <name>): <reading>"``
        when the condition has a reading.
        """
        text = f"paper: {self.paper}"
        if self.reading is not None:
            text += f" bcast reads it as (docs/readings.md: {self.reading_name}): {self.reading}"
        return text

    def run(self, inputs: Mapping[str, object]) -> Verdict:
        """The verdict of ``check`` given only the inputs it needs (``inputs`` may hold more).

        Runs within the ambient budget's ``condition`` limit
        (:func:`~bcast.theory.conditions.sympy_guard.within_budget`): a check that runs
        out gives ``unknown`` naming the step and the budget, never a hang.  The search's
        verdict then goes through ``certify``: only what the kernel certifies stays decided.
        Its ``statement`` is :attr:`statement`, whatever decided it.
        """
        return self._decide(inputs).with_changes(statement=self.statement)

    def _decide(self, inputs: Mapping[str, object]) -> Verdict:
        """The prepass, else the search and its certification (:meth:`run`, before the statement)."""
        from bcast.theory.conditions.certify import uncertified
        from bcast.theory.conditions.sympy_guard import within_budget

        arguments = {need: inputs[need] for need in self.needs}
        if self.prepass is not None:
            first = within_budget(self.name, lambda: _certified(self.name, lambda _, **a: self.prepass(**a),
                                                                None, arguments))
            if first.verdict in ("holds", "fails"):
                return first
        found = within_budget(self.name, lambda: _searched(self.name, self.check, arguments))
        certify = self.certify or uncertified
        return within_budget(self.name, lambda: _certified(self.name, certify, found, arguments))
