"""Role assignment, eq. (6), in its two readings of the overlap term.

- ``role-assignment`` (docs/readings.md's reading):
  J = sum_i prod_j ||x_i - p_j|| + lam / prod_{i<j} ||x_i - x_j||
  (a robot-to-robot distance, which is what keeps robots apart);
- ``role-assignment-as-printed`` (eq. (6) literally):
  J = sum_i prod_j ||x_i - p_j|| + lam / prod_{i<j} ||x_i - p_j||
  (i < j over robot i and target j).

``lam`` defaults to Table 1's :data:`TABLE1_LAMBDA` = 1e30 and enters ``expr``
exactly (10**30).  The cost is hand-written vectorised numpy; the gradient and
Hessian are compiled from ``expr`` by :mod:`bcast.theory.codegen`.  The Hessian is
never constant.  Defaults: Table 1's gains and e = 0.5.
"""
from __future__ import annotations

import numpy as np

from bcast.errors import require_positive
from bcast.theory.gains import TABLE1_E, TABLE1_GAINS
from bcast.theory.tasks.base import Parameter, TaskFamily, exact, exact_targets, robot_symbols, squared_distance

TABLE1_LAMBDA = 1e30
#: Largest N of a role-assignment task's symbolic J (products over the N^2 robot/target
#: pairs).  Measured ``bcast check --task role-assignment --box=0,100``: N = 6: 1.8 s,
#: N = 7: 2.6 s (n = 3: 2.2 s), N = 8: 44 s, N = 9 and N = 12 (n = 1): over 60 s; without
#: --box N = 12: 3.7 s, N = 20: 10 s, N = 40: 52 s.  The limit covers the --box path.
MAX_SYMBOLIC_ROLE_N = 7

LAM = Parameter(
    name="lam",
    default=TABLE1_LAMBDA,
    validate=require_positive,
    help="weight lam > 0 of eq. (6)'s overlap term (Table 1: 1e30)",
)


def _expr(task, robots_apart: bool):
    import sympy

    x, p, N = robot_symbols(task), exact_targets(task), task.N
    attraction = sympy.Add(*[sympy.Mul(*[sympy.sqrt(squared_distance(x[i], p[j])) for j in range(N)])
                             for i in range(N)])
    other = x if robots_apart else p
    overlap = sympy.Mul(*[sympy.sqrt(squared_distance(x[i], other[j])) for i in range(N) for j in range(i + 1, N)])
    return attraction + exact(task.params["lam"]) / overlap


def _text(task, robots_apart: bool) -> str:
    """Eq. (6) as written for the kernel (the same J as :func:`_expr`; lam as the decimal it prints as)."""
    other = "x_j" if robots_apart else "p_j"
    return f"sum(i, prod(j, norm(x_i - p_j))) + {float(task.params['lam'])!r}/prod(i<j, norm(x_i - {other}))"


def text_robots_apart(task) -> str:
    return _text(task, True)


def text_as_printed(task) -> str:
    return _text(task, False)


def _cost(task, x, robots_apart: bool):
    """Eq. (6), vectorised over the batch."""
    N = task.N
    to_targets = np.sqrt(((x[..., :, None, :] - task.targets) ** 2).sum(-1))  # (..., i, j)
    attraction = to_targets.prod(-1).sum(-1)
    upper_i, upper_j = np.triu_indices(N, 1)
    if robots_apart:
        pairs = np.sqrt(((x[..., upper_i, :] - x[..., upper_j, :]) ** 2).sum(-1))
    else:
        pairs = to_targets[..., upper_i, upper_j]
    return attraction + task.params["lam"] / pairs.prod(-1)


def expr_robots_apart(task):
    """Eq. (6) with the overlap term lam / prod_{i<j} ||x_i - x_j|| (docs/readings.md)."""
    return _expr(task, True)


def cost_robots_apart(task, x):
    return _cost(task, x, True)


def expr_as_printed(task):
    """Eq. (6) as printed: overlap term lam / prod_{i<j} ||x_i - p_j||."""
    return _expr(task, False)


def cost_as_printed(task, x):
    return _cost(task, x, False)


_SHARED = dict(
    default_gains=TABLE1_GAINS,
    default_e=TABLE1_E,
    defaults_source="Table 1's",
    defaults_from_paper=True,
    parameters=(LAM,),
    max_symbolic_N=MAX_SYMBOLIC_ROLE_N,
    symbolic_growth="products over N^2 = {N2} pairs",
    state_work=lambda N, n: N * N * n,  # the N^2 robot/target and robot/robot distances of eq. (6)
)

FAMILY = TaskFamily(
    name="role-assignment",
    description="role assignment, eq. (6): J = sum_i prod_j ||x_i - p_j|| + lam / prod_{i<j} ||x_i - x_j||",
    reading="eq. (6) with the overlap term read as lam / prod_{i<j} ||x_i - x_j|| (docs/readings.md: overlap-term)",
    expr=expr_robots_apart,
    cost=cost_robots_apart,
    text=text_robots_apart,
    **_SHARED,
)

AS_PRINTED = TaskFamily(
    name="role-assignment-as-printed",
    description=(
        "role assignment, eq. (6) as printed: J = sum_i prod_j ||x_i - p_j|| + lam / prod_{i<j} ||x_i - p_j||"
    ),
    reading="eq. (6) as printed: overlap term lam / prod_{i<j} ||x_i - p_j||",
    expr=expr_as_printed,
    cost=cost_as_printed,
    text=text_as_printed,
    **_SHARED,
)
