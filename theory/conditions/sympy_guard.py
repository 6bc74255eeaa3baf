"""Budgets for sympy calls: a step that raises or runs out of budget is inconclusive, never a verdict.

The limits come from the ambient :class:`bcast.theory.budget.Budget`
(:func:`bcast.theory.budget.use_budget`; ``bcast check --budget SECONDS``), so a
caller only says which step it runs:

- :func:`guarded` ``(function, *args, step="solve")`` runs one sympy step within
  the budget's limit for that step and returns ``(value, None)`` or
  ``(None, reason)``; a step that ran out gives the reason
  ``"budget: solve exhausted 10 s"``;
- :func:`time_limit` is the same limit as a ``with`` block (raises
  :class:`Timeout`);
- :func:`within_budget` ``(name, check)`` runs one whole condition check within
  the budget's ``condition`` limit; if it runs out, the result is the Verdict
  ``unknown`` "unknown (budget: C3 exhausted 30 s (in solve))" instead of a hang.
  :meth:`bcast.theory.conditions.spec.Condition.run` calls it, so every condition
  of the registry is bounded.
"""
from __future__ import annotations

from bcast.theory.budget import STEPS, Timeout, current_budget, time_limit

__all__ = ["STEPS", "Timeout", "time_limit", "guarded", "within_budget"]


def guarded(function, *args, step: str = "sympy"):
    """``(function(*args), None)``, or ``(None, reason)`` if sympy raised or ``step``'s budget ran out.

    ``step`` is a step kind of :data:`~bcast.theory.budget.STEPS` (``"simplify"``,
    ``"solve"``, ``"derivative"``, ``"interval"``, ``"series"``; default ``"sympy"``);
    its limit is read from the ambient budget.  A Timeout of an *outer* limit (the
    whole condition's) is not caught here: it ends the condition, not just this step.
    """
    limit = time_limit(step=step)
    try:
        with limit:
            return function(*args), None
    except Timeout as timeout:
        if timeout.token is not limit:
            raise
        return None, timeout.reason
    except RecursionError:
        return None, "RecursionError: the expression is nested too deeply for sympy"
    except Exception as error:  # noqa: BLE001 - any sympy failure makes the method inconclusive
        return None, f"{type(error).__name__}: {' '.join(str(error).split())[:200]}"


def within_budget(name: str, check):
    """``check()`` (a Verdict named ``name``), or an ``unknown`` Verdict if the condition's budget ran out."""
    from bcast.theory.verdicts import Verdict

    seconds = current_budget().condition
    limit = time_limit(seconds, step="condition", label=name)
    try:
        with limit:
            return check()
    except Timeout as timeout:
        if timeout.token is not limit:
            raise
        detail = f"unknown ({timeout.reason}); raise the budget (--budget SECONDS) for a longer attempt"
        return Verdict(name, "unknown", "budget", detail,
                       data={"budget": {"step": timeout.where, "seconds": seconds, "limit": "condition"}})
