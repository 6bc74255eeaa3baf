"""Coordination tasks: a cost J over the stacked robot positions x = [x_1^T ... x_N^T]^T.

A task family is one module that owns everything about its tasks (the sympy J,
the optional closed-form cost / gradient / Hessian, its reading of the paper, its
description, its parameters, its symbolic size limit and its default gains and e,
see :class:`~bcast.theory.tasks.base.TaskFamily`).  :data:`FAMILIES` lists the
built-ins; a new family is one module plus one line in that list.  Built-ins, with
``p_j`` the target of robot j and ``||.||`` Euclidean:

- ``consensus`` (:mod:`.consensus`), eq. (21) in the reading of docs/readings.md:
  J = sum_i ||x_i - p_i||^2;
- ``role-assignment`` (:mod:`.role_assignment`), eq. (6) with the overlap-term reading
  of docs/readings.md: J = sum_i prod_j ||x_i - p_j|| + lam / prod_{i<j} ||x_i - x_j||;
- ``role-assignment-as-printed`` (:mod:`.role_assignment`), eq. (6) as printed:
  J = sum_i prod_j ||x_i - p_j|| + lam / prod_{i<j} ||x_i - p_j||;
- ``formation`` (:mod:`.formation`, not in the paper), offsets from robot 1:
  J = ||x_1 - p_1||^2 + sum_{i>=2} ||x_i - x_1 - (p_i - p_1)||^2.

The user's own J (``--task-expr``) is the ``expression`` family
(:mod:`.expression`, :func:`task_from_expression`), not a named built-in.

Defaults: Table 1 in the reading of docs/readings.md (:data:`TABLE1_X0`,
:data:`TABLE1_TARGETS`, :data:`TABLE1_LAMBDA` = 1e30, N = 6, n = 2); any other N, n
gets :func:`default_layout`.  Importing this package, building a built-in task and
evaluating its closed forms does not import sympy.
"""
from __future__ import annotations

from bcast.registry import Registry
from bcast.theory.tasks import consensus, expression, formation, role_assignment
from bcast.theory.tasks.base import (
    LAYOUT_READING,
    MAX_EXPRESSION_SYMBOLS,
    MAX_TASK_COORDINATES,
    TABLE1_N,
    TABLE1_READING,
    TABLE1_TARGETS,
    TABLE1_X0,
    Parameter,
    QuadraticTerm,
    Task,
    TaskFamily,
    TABLE1_n,
    build_task,
    default_layout,
    symbols_for,
)
from bcast.theory.tasks.expression import task_from_expression
from bcast.theory.tasks.role_assignment import MAX_SYMBOLIC_ROLE_N, TABLE1_LAMBDA

#: The built-in task families, in the order the CLI lists them.
FAMILIES: Registry[TaskFamily] = Registry(
    "task",
    [
        consensus.FAMILY,
        role_assignment.FAMILY,
        role_assignment.AS_PRINTED,
        formation.FAMILY,
    ],
)
TASK_NAMES = FAMILIES.names
#: The family of user expression tasks (:func:`task_from_expression`); not in :data:`FAMILIES`.
EXPRESSION_FAMILY = expression.FAMILY
EXPRESSION_TASK = EXPRESSION_FAMILY.name


def make_task(name: str, *, N=None, n=None, targets=None, x0=None, **params) -> Task:
    """A built-in task of the family ``name`` (:data:`TASK_NAMES`).

    ``N``, ``n`` default to the shape of the given ``targets``/``x0``, else Table 1's 6, 2;
    ``targets`` and ``x0`` default to :func:`default_layout`.  ``params`` are the
    family's keywords (role assignment: ``lam``, default :data:`TABLE1_LAMBDA`), validated
    by the family; None means not given.  Unknown names, bad sizes, NaN, a keyword the
    family does not take or a bad value (lam <= 0) raise InputError.
    """
    return build_task(FAMILIES[name], N=N, n=n, targets=targets, x0=x0, params=params)


__all__ = [
    "EXPRESSION_FAMILY",
    "EXPRESSION_TASK",
    "FAMILIES",
    "LAYOUT_READING",
    "MAX_EXPRESSION_SYMBOLS",
    "MAX_SYMBOLIC_ROLE_N",
    "MAX_TASK_COORDINATES",
    "Parameter",
    "QuadraticTerm",
    "TABLE1_LAMBDA",
    "TABLE1_N",
    "TABLE1_READING",
    "TABLE1_TARGETS",
    "TABLE1_X0",
    "TABLE1_n",
    "TASK_NAMES",
    "Task",
    "TaskFamily",
    "default_layout",
    "make_task",
    "symbols_for",
    "task_from_expression",
]
