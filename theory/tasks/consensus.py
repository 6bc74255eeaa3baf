"""Consensus, eq. (21) in the reading of docs/readings.md: J = sum_i ||x_i - p_i||^2.

The paper prints eq. (21) for one robot; docs/readings.md reads it as the sum over
robots, robot i going to its own target p_i.  The closed forms are 2(x - p) and
the constant Hessian 2I, so consensus works at any N (N = 10,000 is cheap).
Defaults: the paper's consensus gains and e = 1 (the paragraph after eq. (21)).
"""
from __future__ import annotations

import numpy as np

from bcast.theory.gains import CONSENSUS_E, CONSENSUS_GAINS
from bcast.theory.tasks.base import QuadraticTerm, TaskFamily, exact_targets, robot_symbols, row_square_sums, squared_distance


def expr(task):
    """J = sum_i ||x_i - p_i||^2 over ``task.symbols``, the targets as exact rationals."""
    import sympy

    x, p = robot_symbols(task), exact_targets(task)
    return sympy.Add(*[squared_distance(x[i], p[i]) for i in range(task.N)])


def cost(task, x):
    # einsum on the flattened difference: ~2x faster than a reduction over two
    # short trailing axes, and the same for every batch size.
    diff = (x - task.targets).reshape(x.shape[:-2] + (-1,))
    return row_square_sums(diff)


def gradient(task, x):
    return 2.0 * (x - task.targets)


def hessian(task, x):
    m = task.N * task.n
    out = np.zeros(x.shape[:-2] + (m, m))
    out[..., np.arange(m), np.arange(m)] = 2.0
    return out


def terms(task):
    """J as a sum of one term per robot: ||x_i - p_i||^2."""
    return tuple(QuadraticTerm((i,), (1,), tuple(task.targets[i])) for i in range(task.N))


def constant_hessian(task):
    """2I, exactly."""
    return 2.0 * np.eye(task.N * task.n)


def text(task) -> str:
    """J as written for the kernel (the same sum as :func:`expr`)."""
    return "sum(i, norm2(x_i - p_i))"


FAMILY = TaskFamily(
    name="consensus",
    text=text,
    description="consensus, eq. (21): J = sum_i ||x_i - p_i||^2",
    reading="eq. (21) read as J = sum_i ||x_i - p_i||^2 (docs/readings.md: consensus-cost)",
    expr=expr,
    default_gains=CONSENSUS_GAINS,
    default_e=CONSENSUS_E,
    defaults_source="the paper's consensus gains and e (the paragraph after eq. (21))",
    defaults_from_paper=True,
    cost=cost,
    gradient=gradient,
    hessian=hessian,
    constant_hessian=constant_hessian,
    terms=terms,
)
