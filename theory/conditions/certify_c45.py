"""The certifiers of C4 and C5: kernel proofs for the gain schedules and the perturbation law.

The kernel's rules (:mod:`bcast.kernel.rules_c4`, :mod:`bcast.kernel.rules_c4_families`,
:mod:`bcast.kernel.rules_c5`) decide their classes outright, so every part is proposed whatever the
search said; a pairing or positivity failure needs the k the search found (or a k from a short
scan); a limit or a sum that Bertrand's exact shapes miss goes to ``c4.comparison``.
"""
from __future__ import annotations

from bcast.theory.conditions.certify import reconcile, session

__all__ = ["certify_c4", "certify_c5"]

#: The k a failing pairing or positivity proof is looked for at, besides the search's own.
SCAN = tuple(range(0, 41, 2))


def _witness_k(verdict, part):
    check = verdict.sub(part)
    k = None if check is None or not isinstance(check.witness, dict) else check.witness.get("k")
    return [k] if isinstance(k, int) else []


def certify_c4(verdict, gains):
    """Kernel proofs for every part of C4 on the written schedules."""
    s = session("C4", gains=gains)
    if s is None:
        return reconcile(verdict, None)
    for which in ("a", "c"):
        paired, positive = f"{which}_paired", f"{which}_positive"
        if s.prove("c4.paired", {"schedule": which}, aim=(paired,)) is None:
            for k in _witness_k(verdict, paired) + list(SCAN):
                if k % 2 == 0 and s.prove("c4.unpaired", {"schedule": which, "k": k}, aim=("-",)) is not None:
                    break
        if s.prove("c4.positive", {"schedule": which}, aim=(positive,)) is None:
            for k in _witness_k(verdict, positive) + list(range(0, 41)):
                if s.prove("c4.value-at", {"schedule": which, "k": k}, aim=("-",)) is not None:
                    break
        for part in (f"{which}_to_zero", f"sum_{which}_diverges"):
            _limit_or_sum(s, part)
    _limit_or_sum(s, "sum_a_over_c_sq_converges")
    return reconcile(verdict, s, combined=True)


#: Where ``c4.comparison``'s tail may start (its bounds tighten as k0 grows).
TAIL_STARTS = (16, 100, 1000, 10**4, 10**6)


def _limit_or_sum(s, part) -> None:
    """``c4.bertrand`` (exact limits) for a limit or a sum, else ``c4.comparison`` from a few tail starts."""
    if s.prove("c4.bertrand", {"part": part}, aim=(part,)):
        return
    for k0 in TAIL_STARTS:
        if s.prove("c4.comparison", {"part": part, "k0": k0}, aim=(part,)):
            return


def certify_c5(verdict, perturbation):
    """The kernel's law table for every part of C5."""
    s = session("C5", perturbation=perturbation)
    s.prove("c5.law", {})
    return reconcile(verdict, s, combined=True)
