"""What a certified verdict prints, derived from its certificate alone: the producer prints it, ``bcast verify``
recomputes it and compares.

Part of the trusted kernel.  For a condition with a bundle whose proofs concluded ``conclusions``:

- a decided sub-check named after a part prints that conclusion's verdict, the method
  ``kernel: <rule> (<title>)`` of the proof that concluded it, and the kernel's wording of it
  (:func:`.core.statement`) as its detail;
- a decided condition prints, as its method, the rules of its headline conclusions (C1, C3:
  :data:`HEADLINE`'s parts, ``kernel: <rule> (<title>)`` each) or of all its conclusions of that
  verdict (C4, C5: by name), and as its detail the kernel's wording of the headline conclusions (C1,
  C3) or the conjunction's summary of its sub-checks (C4, C5: "all 9 sub-checks hold", "fails:
  a_positive", ...); a failure's witness is the failing proof's rule, statement and data;
- C1's omega_0 is the certified decimal; C3's x_star (robot-major floats, exact texts) is the
  first proof's rational x_star, and J_at_x_star the value there (exact, else its ball's midpoint);
  without one, a ``c3.templates-region`` proof's box: x_star its centre and x_star_within its radius
  (x* lies within it, :func:`x_star_box_of`).

Anything else a verdict shows is the search's, and is labelled so (``data["search"]``, a sub-check
method starting with ``search:``, a detail's ``(the search had said ...)``).
"""
from __future__ import annotations

from fractions import Fraction
from typing import NamedTuple

from flint import fmpq

from bcast.kernel.core import RULES, number, statement

__all__ = ["HEADLINE", "PRINTED", "Printed", "expected", "titled", "rule_of", "x_star_of", "x_star_box_of",
           "SEARCH_LABEL"]

#: The parts whose statements make a condition's own detail when the kernel decides it (the rest are sub-checks).
HEADLINE = {"C1": ("hessian_bounded", "twice_differentiable"),
            "C3": ("asymptotically_stable", "minimiser_global", "minimiser_differentiable", "each_minimiser_stable")}
#: How a sub-check's method says that its words are the search's.
SEARCH_LABEL = "search: "
#: The conditions whose decided verdicts print only what their certificate fixes (the proof's claims keep their prose).
PRINTED = ("C1", "C3", "C4", "C5")


class Printed(NamedTuple):
    """The fields of a decided verdict that its certificate fixes (``checks``: part -> (verdict, method, detail))."""

    method: str
    detail: str
    checks: dict
    witness: dict | None


def titled(rule: str) -> str:
    """``rule (its title)``, or the bare name for a rule without one."""
    spec = RULES.get(rule)
    return f"{rule} ({spec.title})" if spec is not None and spec.title else rule


def rule_of(proofs, conclusion) -> str:
    """The rule of the first proof that concluded ``conclusion``."""
    for proof in proofs:
        if [conclusion.part, conclusion.verdict] in proof["proves"]:
            return proof["rule"]
    return "?"


def _summary(verdicts: dict, order) -> str:
    """The conjunction's detail (as :func:`bcast.theory.verdicts.combine` words it)."""
    failed = [p for p in order if verdicts.get(p) == "fails"]
    unknown = [p for p in order if verdicts.get(p, "unknown") == "unknown"]
    if failed:
        return "fails: " + ", ".join(failed) + ("; unknown: " + ", ".join(unknown) if unknown else "")
    if unknown:
        return "unknown: " + ", ".join(unknown)
    return f"all {len(order)} sub-checks hold"


def expected(condition: str, verdict: str, proofs, conclusions, domain: str, parts=None) -> Printed:
    """The printed fields of a ``verdict`` of ``condition`` resting on ``proofs`` (their ``conclusions``).

    ``parts``: the sub-checks the verdict shows, in order (for C4 and C5's summary).
    """
    checks = {}
    for c in conclusions:
        checks.setdefault(c.part, (c.verdict, "kernel: " + titled(rule_of(proofs, c)), statement([c], domain)))
    decided = [c for c in conclusions if c.verdict == verdict]
    if condition in HEADLINE:
        headline = [c for c in decided if c.part in HEADLINE[condition]] or decided
        method = "; ".join(dict.fromkeys("kernel: " + titled(rule_of(proofs, c)) for c in headline))
        detail = "; ".join(dict.fromkeys(statement([c], domain) for c in headline))
    else:
        headline = decided
        rules = list(dict.fromkeys(rule_of(proofs, c) for c in decided))
        method = "kernel: " + (titled(rules[0]) if len(rules) == 1 else ", ".join(rules))
        order = list(parts) if parts is not None else list(checks)
        detail = _summary({p: v[0] for p, v in checks.items()}, order)
    witness = None
    if verdict == "fails":
        for proof in proofs:
            if any([c.part, c.verdict] in proof["proves"] for c in headline):
                witness = {"rule": proof["rule"], "statement": proof["statement"], **proof["data"]}
                break
    return Printed(method, detail, checks, witness)


def x_star_of(proofs, names, value_at):
    """``(floats, exact texts, J there)`` of the first proof whose data holds a rational x_star, else None.

    ``value_at(point)`` evaluates J at a point (name -> fmpq): exact fmpq or a ball.
    """
    for proof in proofs:
        star = (proof.get("data") or {}).get("x_star")
        if isinstance(star, list) and len(star) == len(names):
            exact = [number(v) for v in star]
            try:
                value = value_at(dict(zip(names, exact)))
            except ArithmeticError:
                value = None
            level = None if value is None else (float(Fraction(int(value.p), int(value.q))) if isinstance(value, fmpq)
                                                 else float(value.mid()))
            texts = [str(v.p) if v.q == 1 else f"{v.p}/{v.q}" for v in exact]
            return [float(Fraction(int(v.p), int(v.q))) for v in exact], texts, level
    return None


#: Rules whose data ``centre`` and ``radius`` are a box that holds the certified x* (|x* - centre|_oo <= radius).
X_STAR_BOXES = ("c3.templates-region",)


def x_star_box_of(proofs):
    """``(centre floats, radius float)`` of the first proof of :data:`X_STAR_BOXES`, else None."""
    for proof in proofs:
        data = proof.get("data") or {}
        if proof.get("rule") in X_STAR_BOXES and isinstance(data.get("centre"), list):
            centre = [number(v) for v in data["centre"]]
            radius = number(data.get("radius"))
            return [float(Fraction(int(v.p), int(v.q))) for v in centre], float(Fraction(int(radius.p), int(radius.q)))
    return None
