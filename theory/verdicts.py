"""The one three-valued result type, for Theorem 1's conditions and the proof's claims alike.

A check answers ``"holds"`` only with a proof (closed form, exact symbolic
result, rigorous interval bound, exhaustive argument), ``"fails"`` only with a
certified counterexample (the ``witness``, re-verified exactly or rigorously),
and ``"unknown"`` otherwise -- in particular when the only evidence is
numerical sampling, which the ``detail`` then states.

:class:`Verdict` fields:

- ``name``: ``"C1"``, ``"hessian_bounded"``, ``"eq18"``, ...;
- ``verdict``: one of :data:`VERDICTS`;
- ``method``: how it was decided; ``detail``: the evidence in words;
- ``checks``: sub-verdicts (a condition's sub-conditions);
- ``witness``: the counterexample or proof certificate (JSON-friendly dict);
- ``corrected``: where a printed claim fails, the corrected statement's own
  Verdict (with ``statement`` set);
- ``statement``: the statement checked, when it is not implied by the name;
- ``data``: further numbers worth reporting (exact values, partial sums, ...);
- ``certificate``: for a condition, the kernel's bundle (:mod:`bcast.kernel.core`) on which every
  ``holds``/``fails`` in this verdict and its sub-checks rests; None when nothing is decided.

``to_dict()`` returns a dict with every field (``checks`` a list, ``corrected``
a dict or None, ``data`` a dict); ``to_json()`` returns the same as a JSON
string.  Non-finite numbers follow :mod:`bcast.jsonio`'s single policy.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from typing import Iterable

from bcast.jsonio import to_jsonable

VERDICTS = ("holds", "fails", "unknown")

__all__ = ["VERDICTS", "Verdict", "combine"]


@dataclass(frozen=True)
class Verdict:
    """A verdict with its method and evidence: holds, fails or unknown.

    Frozen; conditions (C1-C5) and the proof's claims both return it.

    Parameters
    ----------
    name : str
        ``"C1"``, ``"hessian_bounded"``, ``"eq18"``, ...
    verdict : {"holds", "fails", "unknown"}
        The answer.
    method : str
        How it was decided (``"kernel: c4.bertrand"``, ...).
    detail : str
        The evidence, in words; for "unknown", what was seen and why nothing was decided.
    checks : tuple of Verdict, default ()
        Sub-verdicts (a condition's sub-conditions).
    witness : dict, optional
        The counterexample of a "fails" (JSON-friendly).
    corrected : Verdict, optional
        Where a printed claim fails, the corrected statement's own verdict.
    statement : str, optional
        The statement checked (a condition's: the paper's words and bcast's reading).
    data : dict, optional
        Further numbers worth reporting (omega_0, exact values, partial sums, ...).
    certificate : dict, optional
        For a condition, the kernel's bundle on which every holds and fails in this verdict and
        its sub-checks rests (``bcast verify`` re-checks it); None when nothing is decided.
    """

    name: str
    verdict: str
    method: str
    detail: str
    checks: tuple = ()
    witness: dict | None = None
    corrected: "Verdict | None" = None
    statement: str | None = None
    data: dict = field(default_factory=dict)
    certificate: dict | None = None

    def __post_init__(self):
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}")
        object.__setattr__(self, "checks", tuple(self.checks))
        object.__setattr__(self, "data", dict(self.data or {}))
        if self.corrected is not None and not isinstance(self.corrected, Verdict):
            raise TypeError("corrected must be a Verdict or None")

    @property
    def holds(self) -> bool:
        """Whether the verdict is "holds"."""
        return self.verdict == "holds"

    @property
    def fails(self) -> bool:
        """Whether the verdict is "fails"."""
        return self.verdict == "fails"

    def with_changes(self, **changes) -> "Verdict":
        """A copy with some fields replaced (Verdicts are immutable).

        Parameters
        ----------
        **changes
            Fields and their new values.

        Returns
        -------
        Verdict
            The copy.
        """
        return replace(self, **changes)

    def sub(self, name: str) -> "Verdict | None":
        """The sub-verdict called ``name``.

        Parameters
        ----------
        name : str
            A sub-check's name, e.g. ``"sum_a_diverges"``.

        Returns
        -------
        Verdict or None
            The sub-verdict, or None when there is none of that name.
        """
        return next((c for c in self.checks if c.name == name), None)

    def to_dict(self) -> dict:
        """Every field as plain JSON types.

        Returns
        -------
        dict
            ``{name, verdict, method, detail, statement, checks, witness, corrected, data,
            certificate}``, ``checks`` a list and ``corrected`` a dict or None.
        """
        return to_jsonable({
            "name": self.name,
            "verdict": self.verdict,
            "method": self.method,
            "detail": self.detail,
            "statement": self.statement,
            "checks": [c.to_dict() for c in self.checks],
            "witness": self.witness,
            "corrected": None if self.corrected is None else self.corrected.to_dict(),
            "data": self.data,
            "certificate": self.certificate,
        })

    def to_json(self, **kwargs) -> str:
        """:meth:`to_dict` as a JSON string.

        Parameters
        ----------
        **kwargs
            Passed to ``json.dumps`` (``indent=2``, ...).

        Returns
        -------
        str
            Strict JSON (NaN and infinities as null).
        """
        return json.dumps(self.to_dict(), allow_nan=False, **kwargs)


def combine(name: str, checks: Iterable[Verdict], method: str = "all sub-checks", **fields) -> Verdict:
    """Conjunction of sub-checks: fails if any fails, holds if all hold, else unknown.

    An empty list proves nothing, so it gives unknown.  ``fields`` (``data``,
    ``witness``, ...) are passed on to the Verdict.
    """
    checks = tuple(checks)
    failed = [c.name for c in checks if c.verdict == "fails"]
    unknown = [c.name for c in checks if c.verdict == "unknown"]
    if failed:
        verdict = "fails"
        detail = "fails: " + ", ".join(failed)
        if unknown:
            detail += "; unknown: " + ", ".join(unknown)
    elif unknown:
        verdict = "unknown"
        detail = "unknown: " + ", ".join(unknown)
    else:
        verdict = "holds"
        detail = f"all {len(checks)} sub-checks hold" if checks else "no sub-checks"
    if not checks:
        verdict = "unknown"
    return Verdict(name=name, verdict=verdict, method=method, detail=detail, checks=checks, **fields)
