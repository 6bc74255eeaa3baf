"""Small helpers shared by the condition modules: the fixed search seed and number formatting."""
from __future__ import annotations

import numpy as np

__all__ = ["SEED", "fmt", "floats", "point_text", "is_polynomial", "with_expression", "simplified_task"]

#: Fixed seed of every sampled search in C1 and C3, so each verdict is reproducible.
SEED = 20240501

#: What Theorem 1 promises when C3 holds for several global minimisers (each one a valid x*).
SEVERAL_MINIMISERS = ("Theorem 1 then promises convergence w.p. 1 to one of them, which one depending on the run, "
                      "not to a chosen one")


def floats(values) -> list:
    """``values`` as a flat list of Python floats (JSON-friendly witness coordinates)."""
    return [float(v) for v in np.ravel(values)]


def fmt(value: float) -> str:
    """Six significant digits: every number in a detail text."""
    return f"{value:.6g}"


def point_text(task, point) -> str:
    """A flat state as 'x_1=(..), x_2=(..)' (robot-major)."""
    x = np.asarray(point, dtype=float).reshape(task.N, task.n)
    return ", ".join(f"x_{i + 1}=(" + ", ".join(fmt(v) for v in row) + ")" for i, row in enumerate(x))


def is_polynomial(expr, symbols) -> bool:
    """Whether ``expr`` is a polynomial in ``symbols`` (the exact paths of C1 and C3)."""
    return bool(expr.is_polynomial(*symbols))


#: Largest operation count of a non-polynomial J that sympy's simplify is tried on.
SIMPLIFY_MAX_OPS = 40


def with_expression(task, expr):
    """A copy of ``task`` whose symbolic J is ``expr`` (an exact identity of the task's J): derivatives re-derived."""
    import copy

    twin = copy.copy(task)
    for cached in ("symbolic_gradient", "symbolic_hessian", "compiled", "_simplified"):
        twin.__dict__.pop(cached, None)
    twin.__dict__["expr"] = expr
    return twin


def simplified_task(task):
    """``(task, note)``: when sympy's simplify rewrites a non-polynomial J exactly into a polynomial, the task
    with that polynomial (so the exact polynomial methods apply) and a note saying so; else ``(task, "")``."""
    import sympy

    from bcast.theory.conditions.sympy_guard import guarded

    known = task.__dict__.get("_simplified")  # C1 and C3 both ask: simplify J once per task
    if known is not None:
        return known
    expr, symbols = task.expr, task.symbols
    if is_polynomial(expr, symbols) or sympy.count_ops(expr) > SIMPLIFY_MAX_OPS:
        return task, ""
    simple, _ = guarded(sympy.simplify, expr)
    if simple is None:  # out of budget: not remembered, a larger budget may succeed
        return task, ""
    if not is_polynomial(simple, symbols):
        result = (task, "")
    else:
        result = (with_expression(task, sympy.expand(simple)),
                  f"J = {sympy.sstr(sympy.expand(simple))[:80]} exactly (sympy simplify)")
    task.__dict__["_simplified"] = result  # a frozen dataclass: the cache goes where cached_property's do
    return result
