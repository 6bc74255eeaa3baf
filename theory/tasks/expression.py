"""The user's own cost J, given as text over x_<i>_<d> (``bcast --task-expr``).

Not a named built-in: :func:`bcast.theory.tasks.task_from_expression` builds these
tasks (the registry :data:`bcast.theory.tasks.FAMILIES` lists only the built-ins).  The
text goes through the safe parser (:mod:`bcast.theory.parser`); cost, gradient and
Hessian are compiled from the parsed expression by :mod:`bcast.theory.codegen`.  There
are no targets, no reading of the paper and no parameters besides the text.  The
Hessian is constant exactly when J is a polynomial of total degree <= 2.

Default gains (bcast's, not the paper's): :data:`EXPRESSION_GAINS`
``a0=0.5,av=10,ap=0.9,c0=0.1,cp=0.2`` and e = 0.5, chosen to meet C4 (ap = 0.9 <= 1,
so sum a(k) diverges; 2 (ap - cp) = 1.4 > 1, so sum (a(k)/c(k))^2 converges), so a
first ``bcast check --task-expr`` reports no C4 failure from gains the user never chose.
"""
from __future__ import annotations

import numpy as np

from fractions import Fraction

from bcast.errors import InputError
from bcast.theory.tasks.base import (
    MAX_EXPRESSION_SYMBOLS,
    MAX_TASK_COORDINATES,
    Task,
    TaskFamily,
    checked_array,
    frozen_array,
    positive_size,
    symbols_for,
)

EXPRESSION_GAINS = {"a0": 0.5, "av": 10, "ap": 0.9, "c0": 0.1, "cp": 0.2}
EXPRESSION_E = 0.5


def exact_target_rows(targets) -> tuple | None:
    """The targets as exact Fractions, each float read as the decimal it prints as (None: no targets)."""
    if targets is None:
        return None
    return tuple(tuple(Fraction(repr(float(v))) for v in row) for row in targets)


def written(task):
    """``(tree, expr)``: the written tree of the text (:mod:`bcast.kernel.syntax`) and its sympy expression."""
    from bcast.theory.parser import parse_tree

    return parse_tree(task.params["expression"], {s.name: s for s in task.symbols}, robots=(task.N, task.n),
                      targets=exact_target_rows(task.targets))


def expr(task):
    """The parsed text (:func:`bcast.theory.parser.parse_tree`) over ``task.symbols``."""
    return written(task)[1]


def written_template(task):
    """The written tree of the text alone (sums kept as templates; no sympy)."""
    from bcast.theory.parser import written_tree

    return written_tree(task.params["expression"], robots=(task.N, task.n), targets=exact_target_rows(task.targets))


def structure(task):
    """J's :class:`~bcast.theory.tasks.structure.Structure` (its templates converted to sympy one by one,
    so bad text fails here), or None when the written J is not a sum of templates."""
    from bcast.theory.tasks.structure import structure_of

    found = structure_of(written_template(task), task.targets)
    if found is not None:
        found.expressions  # noqa: B018 - each template through the parser's limits and constant decisions, now
    return found


def _structured_constant_hessian(task):
    """The Hessian at x0 when every term is a polynomial of total degree <= 2 in its local variables (so the
    Hessian is constant), else None; dense, so only within the symbolic limits."""
    import sympy

    if task.N * task.n > MAX_EXPRESSION_SYMBOLS:
        return None
    for expression, (variables, _) in zip(task.structure.expressions, task.structure.symbols):
        if variables and (not expression.is_polynomial(*variables)
                          or sympy.Poly(expression, *variables).total_degree() > 2):
            return None
    return np.asarray(task.hessian(np.asarray(task.x0, dtype=float)), dtype=float)


def constant_hessian(task):
    """The exact Hessian when J is a polynomial of total degree <= 2 in its symbols, else None."""
    import sympy

    if task.structure is not None:
        return _structured_constant_hessian(task)
    expr, symbols = task.expr, task.symbols
    if not expr.is_polynomial(*symbols):
        return None
    if sympy.Poly(expr, *symbols).total_degree() > 2:
        return None
    return np.asarray(task.hessian(np.asarray(task.x0, dtype=float)), dtype=float)


FAMILY = TaskFamily(
    name="expression",
    description="user cost J over x_<i>_<d> (not from the paper)",
    reading=None,
    expr=expr,
    default_gains=EXPRESSION_GAINS,
    default_e=EXPRESSION_E,
    defaults_source=(
        "bcast's default for expression tasks (meets C4: ap = 0.9 <= 1, 2(ap - cp) = 1.4 > 1; not from the paper)"
    ),
    defaults_from_paper=False,
    has_targets=False,
    constant_hessian=constant_hessian,
    text=lambda task: task.params["expression"],
    structure=structure,
)


def task_from_expression(text: str, *, N: int, n: int, x0=None, targets=None) -> Task:
    """A user task J given as text over x_<i>_<d> (i <= N, d <= n) through :mod:`bcast.theory.parser`.

    The text may use the sum notation of :mod:`bcast.kernel.syntax` (``sum(i, ...)``,
    ``sum(i<j, ...)``, ``x_i``, ``norm2``, ``norm``) and, when ``targets`` (N, n) are given,
    the numbers ``p_<i>_<d>`` / ``p_<i>``.  ``x0`` defaults to zeros (N, n) (the origin; pass
    your own start point otherwise).  Names other than those, pi and E raise InputError.
    """
    from bcast.theory.tasks.structure import MAX_STRUCTURED_COORDINATES

    N = positive_size("N", N, 1)
    n = positive_size("n", n, 1)
    if N * n > min(MAX_STRUCTURED_COORDINATES, MAX_TASK_COORDINATES):  # before any (N, n) array exists
        raise InputError(f"an expression task may have at most {MAX_STRUCTURED_COORDINATES} coordinates "
                         f"(written with sums), got N*n = {N}*{n} = {N * n}")
    x0 = np.zeros((N, n)) if x0 is None else checked_array("x0", x0, N, n)
    targets = None if targets is None else checked_array("targets", targets, N, n)
    task = Task(
        family=FAMILY,
        N=N,
        n=n,
        x0=frozen_array(x0),
        targets=frozen_array(targets),
        params={"expression": text},
        reading=None,
        description=f"user cost J = {text}",
    )
    # cached_property slots: parse once, now, so bad text fails here
    task.__dict__["structure"] = structure(task)
    if task.structure is not None:
        return task  # J's sympy, over all N n symbols, only when asked for (task.expr, within the limits)
    if N * n > MAX_EXPRESSION_SYMBOLS:
        # a symbolic gradient and Hessian over more symbols than this is resource exhaustion
        raise InputError(
            f"an expression task without sums may have at most {MAX_EXPRESSION_SYMBOLS} symbols x_<i>_<d>, "
            f"got N*n = {N}*{n} = {N * n}; write J with sums (sum(i, ...), sum(i<j, ...)) for more"
        )
    symbols = symbols_for(N, n)
    task.__dict__["symbols"] = symbols
    task.__dict__["written_tree"], task.__dict__["expr"] = written(task)
    return task
