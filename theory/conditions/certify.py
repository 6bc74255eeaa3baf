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

from bcast.kernel import Session
from bcast.kernel.printed import PRINTED, SEARCH_LABEL, expected, titled
from bcast.theory.verdicts import Verdict, combine

__all__ = ["session", "reconcile", "written_box", "uncertified"]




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


def _from_kernel(check: Verdict, printed) -> Verdict:
    """A sub-check as the kernel concluded it, in the kernel's words (:mod:`bcast.kernel.printed`); what the search
    had said is kept, labelled, in ``data["search"]`` (and after the detail when it said otherwise)."""
    verdict, method, detail = printed
    said = f" (the search had said {check.verdict}: {check.detail[:160]})" if check.verdict not in ("unknown",
                                                                                                     verdict) else ""
    search = {"method": check.method, "detail": check.detail, **({"witness": check.witness} if check.witness else {}),
              **check.data}
    return check.with_changes(verdict=verdict, method=method, detail=detail + said, witness=None,
                              data={"search": search})


def _labelled(check: Verdict) -> Verdict:
    """An undecided sub-check of a certified verdict: its words are the search's, and its method says so."""
    if check.method.startswith(SEARCH_LABEL):
        return check
    return check.with_changes(method=SEARCH_LABEL + check.method)


def _reconcile_checks(checks, session, reason, printed):
    out = []
    for check in checks:
        inner = tuple(_reconcile_checks(check.checks, session, reason, printed))
        check = check.with_changes(checks=inner)
        if check.name in printed:
            check = _from_kernel(check, printed[check.name])
        elif check.verdict in ("holds", "fails"):
            check = _demote(check, _why(session, check.name) if session is not None else reason)
        elif session is not None and session.proofs:
            check = _labelled(check)
        out.append(check)
    return out


def _domain_of(session) -> str:
    return session.ctx.domain_text if session.condition in ("C1", "C3") else ""


def reconcile(verdict: Verdict, session, combined: bool = False) -> Verdict:
    """``verdict`` made to say exactly what the kernel concluded in ``session`` (see the module docstring).

    ``combined``: the condition is the conjunction of its sub-checks (C4, C5), so its verdict and
    detail are recomputed from the reconciled sub-checks.
    """
    conclusions = [] if session is None else session.conclusions
    if len({(c.part, c.verdict) for c in conclusions}) != len({c.part for c in conclusions}):
        raise AssertionError("the kernel concluded a part both ways")  # a kernel bug, never a verdict
    reason = _why(session)
    kernel = None if session is None else session.verdict
    printed = {} if session is None else expected(verdict.name, kernel or "partial", session.proofs, conclusions,
                                                  _domain_of(session)).checks
    checks = tuple(_reconcile_checks(verdict.checks, session, reason, printed))
    shown = {c.name for c in checks}  # every conclusion is shown, as a sub-check in the kernel's words
    checks += tuple(Verdict(part, *printed[part]) for part in dict.fromkeys(c.part for c in conclusions)
                    if part not in shown)
    result = verdict.with_changes(checks=checks)
    if kernel is None:
        if verdict.verdict in ("holds", "fails"):
            result = _demote(result, reason)
    else:
        whole = expected(verdict.name, kernel, session.proofs, conclusions, _domain_of(session),
                         parts=[c.name for c in checks])
        said = f" (the search had said {verdict.verdict}: {verdict.detail[:200]})" if verdict.verdict not in (
            "unknown", kernel) else ""
        if verdict.name in PRINTED:
            result = result.with_changes(verdict=kernel, checks=checks, witness=whole.witness, method=whole.method,
                                         detail=whole.detail + said, data=_search_data(verdict, result.data))
        else:  # a claim of the proof: its prose stays (its certificate's statement is the kernel's)
            result = result.with_changes(verdict=kernel, checks=checks, witness=whole.witness if kernel == "fails"
                                         and verdict.verdict != kernel else result.witness,
                                         method=result.method if verdict.verdict == kernel else whole.method,
                                         detail=result.detail if verdict.verdict == kernel else whole.detail + said)
    if combined:
        joined = combine(verdict.name, result.checks, verdict.method)
        if joined.verdict != result.verdict:  # pragma: no cover - the kernel's table and combine agree
            raise AssertionError("the reconciled sub-checks disagree with the kernel's verdict")
        if kernel is None:
            result = result.with_changes(detail=joined.detail)
    if session is not None and result.verdict in ("holds", "fails") and not result.method.startswith("kernel:"):
        result = result.with_changes(method=_rules_method(session, result.verdict))
    bundle = None if session is None else session.bundle()
    return result.with_changes(certificate=bundle)


def _search_data(verdict: Verdict, data: dict) -> dict:
    """A decided condition's data: what the search found, labelled, under ``search`` (the certified numbers are
    added by the certifiers from the certificate: :func:`certified_data`)."""
    search = {key: value for key, value in data.items() if key != "search"}
    if verdict.witness is not None:
        search["witness"] = verdict.witness
    search["detail"] = verdict.detail
    return {"search": search} if search else {}


def certified_data(result: Verdict, **numbers) -> Verdict:
    """``result`` with certified ``numbers`` in its data (each re-derived by ``bcast verify``)."""
    return result.with_changes(data={**result.data, **numbers})


def _rules_method(session, verdict: str) -> str:
    """The method of a decided claim whose search said the same: the kernel rules its conclusions rest on."""
    parts = {c.part for c in session.conclusions if c.verdict == verdict}
    rules = list(dict.fromkeys(proof["rule"] for proof in session.proofs
                               if any(p in parts and v == verdict for p, v in proof["proves"])))
    return "kernel: " + (titled(rules[0]) if len(rules) == 1 else ", ".join(rules))


def uncertified(verdict: Verdict, **_) -> Verdict:
    """The certifier of a condition the kernel never decides (C2): anything decided becomes unknown."""
    return reconcile(verdict, None)
