"""Where the searchers meet the kernel: proposals become certificates, and only certificates decide.

A condition's check (the searcher) returns a :class:`~bcast.theory.verdicts.Verdict` built from
whatever it found; its certifier (``Condition.certify``) proposes kernel proofs for it through a
:class:`bcast.kernel.Session`, and :func:`reconcile` makes the verdict say exactly what the
kernel established:

- a decided sub-check stays decided only if the kernel concluded it; otherwise it becomes
  ``unknown``, saying what the searcher saw and why no certificate checked;
- the condition's verdict is the one the kernel's conclusions give (:func:`bcast.kernel.decided`);
  a searcher's ``holds``/``fails`` without such conclusions becomes ``unknown``, and a proof the
  certifier found on its own may decide an undecided condition;
- the verdict carries the certificate (``Verdict.certificate``), which ``bcast verify`` re-checks.
"""
from __future__ import annotations

import numpy as np

from bcast.kernel import Session, statement
from bcast.theory.verdicts import Verdict, combine

__all__ = ["session", "reconcile", "written_box", "uncertified"]


#: The parts whose statements make a condition's own detail when the kernel decides it (the rest are sub-checks).
HEADLINE = {"C1": ("hessian_bounded", "twice_differentiable"),
            "C3": ("asymptotically_stable", "minimiser_global", "minimiser_differentiable")}


def written_box(box) -> list | None:
    """A normalised box ``(lower, upper)`` as ``[[lo, hi], ...]`` exact decimals (None: R^{nN})."""
    if box is None:
        return None
    lower, upper = (np.asarray(b, dtype=float) for b in box)
    return [[repr(float(lo)), repr(float(hi))] for lo, hi in zip(lower, upper)]


def session(condition: str, *, task=None, box=None, gains=None, perturbation=None, seconds: float = 60.0):
    """A kernel session for ``condition`` on the written task / gains / law, or None when one cannot be written."""
    base = {"condition": condition}
    if task is not None:
        written = task.written()
        if written is None:
            return None
        base["task"] = {**written, "box": written_box(box)}
    if gains is not None:
        texts = {key: getattr(getattr(gains, key), "text", None) for key in ("a", "c")}
        if None in texts.values():
            return None
        base["gains"] = texts
    if perturbation is not None:
        base["perturbation"] = perturbation.written()
    return Session(base, seconds)


def _why(session, part=None) -> str:
    if session is None:
        return "the task or gains have no written form for the kernel"
    reasons = [reason for aim, reason in session.rejections if part is None or not aim or part in aim]
    if not reasons:
        return "no certificate was proposed"
    return "the kernel rejected the proposal: " + "; ".join(dict.fromkeys(reasons))[:400]


def _demote(verdict: Verdict, reason: str) -> Verdict:
    data = dict(verdict.data)
    if verdict.witness is not None:
        data["uncertified_witness"] = verdict.witness
    return verdict.with_changes(verdict="unknown", witness=None, data=data,
                                detail=f"not certified ({reason}); the search found: {verdict.detail}")


def _from_kernel(check: Verdict, session, conclusion) -> Verdict:
    """A sub-check as the kernel concluded it (the search's words kept when they agree)."""
    if check.verdict == conclusion.verdict:
        return check
    said = f" (the search had said {check.verdict}: {check.detail[:160]})" if check.verdict != "unknown" else ""
    return check.with_changes(verdict=conclusion.verdict, method="kernel: " + _rule_of(session, conclusion),
                              detail=_statement(session, conclusion) + said, witness=None)


def _reconcile_checks(checks, session, reason):
    by_part = {} if session is None else {c.part: c for c in session.conclusions}
    out = []
    for check in checks:
        inner = tuple(_reconcile_checks(check.checks, session, reason))
        check = check.with_changes(checks=inner)
        if check.name in by_part:
            check = _from_kernel(check, session, by_part[check.name])
        elif check.verdict in ("holds", "fails"):
            check = _demote(check, _why(session, check.name) if session is not None else reason)
        out.append(check)
    return out


def reconcile(verdict: Verdict, session, combined: bool = False) -> Verdict:
    """``verdict`` made to say exactly what the kernel concluded in ``session`` (see the module docstring).

    ``combined``: the condition is the conjunction of its sub-checks (C4, C5), so its verdict and
    detail are recomputed from the reconciled sub-checks.
    """
    conclusions = [] if session is None else session.conclusions
    if len({(c.part, c.verdict) for c in conclusions}) != len({c.part for c in conclusions}):
        raise AssertionError("the kernel concluded a part both ways")  # a kernel bug, never a verdict
    reason = _why(session)
    checks = tuple(_reconcile_checks(verdict.checks, session, reason))
    kernel = None if session is None else session.verdict
    result = verdict.with_changes(checks=checks)
    if kernel is None:
        if verdict.verdict in ("holds", "fails"):
            result = _demote(result, reason)
    elif kernel != verdict.verdict:
        headline = [c for c in conclusions if c.part in HEADLINE.get(verdict.name, ()) and c.verdict == kernel] or \
            [c for c in conclusions if c.verdict == kernel]
        shown = {c.name for c in checks}
        extra = tuple(Verdict(c.part, c.verdict, "kernel: " + _rule_of(session, c), _statement(session, c))
                      for c in conclusions if c.part not in shown)
        result = result.with_changes(
            verdict=kernel, checks=checks + extra, witness=_witness(session, headline) if kernel == "fails" else None,
            method="; ".join(dict.fromkeys("kernel: " + _rule_of(session, c) for c in headline)),
            detail="; ".join(dict.fromkeys(statement([c], session.ctx.domain_text if verdict.name in ("C1", "C3")
                                                     else "") for c in headline))
            + (f" (the search had said {verdict.verdict}: {verdict.detail[:200]})" if verdict.verdict != "unknown"
               else ""))
    if combined:
        joined = combine(verdict.name, result.checks, verdict.method)
        if joined.verdict != result.verdict:  # pragma: no cover - the kernel's table and combine agree
            raise AssertionError("the reconciled sub-checks disagree with the kernel's verdict")
        result = result.with_changes(detail=joined.detail)
    if session is not None and result.verdict in ("holds", "fails") and not result.method.startswith("kernel:"):
        result = result.with_changes(method=_rules_method(session, result.verdict))
    bundle = None if session is None else session.bundle()
    return result.with_changes(certificate=bundle)


def _rules_method(session, verdict: str) -> str:
    """The method a decided verdict shows: the kernel rules its conclusions rest on, not the search's words
    (one rule with its title; several by name)."""
    parts = {c.part for c in session.conclusions if c.verdict == verdict}
    rules = list(dict.fromkeys(proof["rule"] for proof in session.proofs
                               if any(p in parts and v == verdict for p, v in proof["proves"])))
    return "kernel: " + (_titled(rules[0]) if len(rules) == 1 else ", ".join(rules))


def _witness(session, conclusions) -> dict | None:
    """A failure's witness: the certified proof's rule and data (the point, the direction, the k ...)."""
    for proof in session.proofs:
        if any([c.part, c.verdict] in proof["proves"] for c in conclusions):
            return {"rule": proof["rule"], "statement": proof["statement"], **proof["data"]}
    return None


def _rule_of(session, conclusion) -> str:
    """The rule that concluded ``conclusion``, with its title: ``c3.quadratic (quadratic J, ...)``."""
    for proof in session.proofs:
        if [conclusion.part, conclusion.verdict] in proof["proves"]:
            return _titled(proof["rule"])
    return "?"  # pragma: no cover - every conclusion comes from a proof


def _titled(rule: str) -> str:
    """``rule (its title)``, or the bare name for a rule without one."""
    from bcast.kernel import RULES

    title = RULES[rule].title
    return f"{rule} ({title})" if title else rule


def _statement(session, conclusion) -> str:
    """The kernel's wording of one conclusion."""
    return statement([conclusion], session.ctx.domain_text if session.condition in ("C1", "C3") else "")


def uncertified(verdict: Verdict, **_) -> Verdict:
    """The certifier of a condition the kernel never decides (C2): anything decided becomes unknown."""
    return reconcile(verdict, None)
