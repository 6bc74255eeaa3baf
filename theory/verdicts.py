"""The three-valued result of a condition check (Theorem 1's C1–C5).

A check answers ``"holds"`` only with a proof (closed form, exact symbolic
result, rigorous bound, exhaustive argument), ``"fails"`` with a
counterexample (the ``witness``), and ``"unknown"`` otherwise -- in particular
when the only evidence is numerical sampling.  ``bcast.theory.conditions`` re-exports
:class:`CheckResult` and :func:`combine`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

VERDICTS = ("holds", "fails", "unknown")


@dataclass(frozen=True)
class CheckResult:
    """One check's verdict with the method used and the evidence.

    ``checks`` holds the sub-checks (each a CheckResult), ``witness`` the
    counterexample or proof certificate (JSON-friendly dict), ``data`` any
    further numbers worth reporting (exact values, partial sums, ...).
    """

    name: str
    verdict: str
    method: str
    detail: str
    checks: tuple = ()
    witness: dict | None = None
    data: dict | None = None

    def __post_init__(self):
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}")
        object.__setattr__(self, "checks", tuple(self.checks))

    def to_json(self) -> dict:
        """A JSON-serialisable dict: verdict, method, detail, checks, witness, data."""
        out = {"verdict": self.verdict, "method": self.method, "detail": self.detail}
        subs = []
        for sub in self.checks:
            entry = {"name": sub.name, "verdict": sub.verdict, "detail": sub.detail}
            if sub.method:
                entry["method"] = sub.method
            if sub.witness is not None:
                entry["witness"] = sub.witness
            if sub.data:
                entry["data"] = sub.data
            if sub.checks:
                entry["checks"] = sub.to_json()["checks"]
            subs.append(entry)
        out["checks"] = subs
        if self.witness is not None:
            out["witness"] = self.witness
        if self.data:
            out.update({key: value for key, value in self.data.items() if key not in out})
        return out


def combine(name: str, checks: Iterable[CheckResult], method: str = "all sub-checks") -> CheckResult:
    """Conjunction of sub-checks: fails if any fails, holds if all hold, else unknown.

    An empty list proves nothing, so it gives unknown.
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
    return CheckResult(name=name, verdict=verdict, method=method, detail=detail, checks=checks)
