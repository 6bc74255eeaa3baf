"""Which path a task's C1 and C3 take: per template (a structured task) or on the expanded tree.

A task whose written J keeps its sums (``task.structure``, :mod:`bcast.theory.tasks.structure`)
is checked by the per-template proposers (:mod:`.templates_c1`, :mod:`.templates_c3`), whose
kernel rules read J per template (:mod:`bcast.kernel.templates`) and never build the expanded
tree or the sympy J.  When they leave a condition undecided and the expansion is small
(:func:`expansion_affordable`), the expanded path runs as before (the sum form and its expansion
are one task), so no earlier verdict is lost.
"""
from __future__ import annotations

from bcast.kernel import Rejected, syntax
from bcast.theory.verdicts import Verdict

__all__ = ["is_structured", "expansion_affordable", "reading", "session_for", "seconds_left", "EXPANSION_NODES", "EXPANSION_COORDINATES",
           "MANY_TERMS_COORDINATES", "many_terms", "kernel_tree", "placeholder"]

#: Nodes of the expanded tree, and coordinates, up to which the expanded path may follow an undecided
#: structured one (about 20 robots in the plane with all their pairs: the expanded path's sympy search
#: takes seconds there and grows quickly beyond).
EXPANSION_NODES = 6_000
EXPANSION_COORDINATES = 40


def is_structured(task) -> bool:
    """Whether the task's written J is a sum of templates over index sets and plain terms."""
    return getattr(task, "structure", None) is not None


def expansion_affordable(task) -> bool:
    """Whether the expanded path can follow: at most :data:`EXPANSION_COORDINATES` coordinates and an expansion
    of at most :data:`EXPANSION_NODES` nodes."""
    from bcast.theory.tasks.base import MAX_EXPRESSION_SYMBOLS

    if task.N * task.n > min(MAX_EXPRESSION_SYMBOLS, EXPANSION_COORDINATES):
        return False
    try:
        tree = kernel_tree(task)
    except Exception:  # noqa: BLE001 - a text the kernel cannot parse has no expanded path either
        return False
    return syntax.expanded_size(tree.template, task.N) <= EXPANSION_NODES


#: Coordinates beyond which a written-out J (no sums) also tries the per-template rules, each of its terms a
#: template of one instance (their statements name a point of this many coordinates by a digest).
MANY_TERMS_COORDINATES = 24


def many_terms(task) -> bool:
    """Whether a task without sums is large enough to try the per-template rules first (a written-out swarm)."""
    return not is_structured(task) and task.written() is not None and \
        task.N * task.n > MANY_TERMS_COORDINATES


def kernel_tree(task):
    """The kernel's written tree of the task's text (the parse is cached), for float evaluations by the search."""
    written = task.written()
    return syntax.parse(written["J"], robots=(task.N, task.n), targets=_targets(written))


def _targets(written):
    from fractions import Fraction

    targets = written.get("targets")
    return None if targets is None else [[Fraction(v) for v in row] for row in targets]


def seconds_left(limit: float) -> float:
    """``limit`` seconds, or fewer when the command's budget (``--budget``) ends sooner."""
    from bcast.theory.budget import remaining

    left = remaining()
    return limit if left is None else max(0.0, min(limit, left))


def session_for(condition: str, task, box=None):
    """A kernel session on the written task: the kernel's clock (``Context.tick``) stops it when the ambient
    budget's time for one condition, or the command's, is spent."""
    from bcast.theory.budget import current_budget
    from bcast.theory.conditions.certify import session

    return session(condition, task=task, box=box, seconds=seconds_left(current_budget().condition))


def reading(s):
    """The kernel's per-template reading of the session's task, or None (the reason kept in ``s.rejections``)."""
    from bcast.kernel.templates import written
    from bcast.kernel.reals import precision

    try:
        with precision():
            return written(s.ctx)
    except (Rejected, ArithmeticError, ValueError) as why:
        s.rejections.append(((), f"not read per template: {why}"))
        return None


def placeholder(name: str) -> Verdict:
    """The verdict a certifier starts from when no search ran."""
    return Verdict(name, "unknown", "kernel", "no certificate from the kernel's own proposals")
