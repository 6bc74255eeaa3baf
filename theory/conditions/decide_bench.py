"""Timing and coverage of the realistic smooth tasks of issue 19 (for ``bcast bench`` and the report).

- :func:`pairwise_task`: N robots in the plane, attraction to targets on a grid plus pairwise
  Gaussian repulsion, ``sum(i, norm2(x_i - p_i)) + sum(i<j, exp(-norm2(x_i - x_j)))``;
- :func:`time_pairwise`: the seconds C1 and C3 take on it (search, certificate and the kernel's
  re-check), with their verdicts; ``bcast bench`` can call it for N = 10 and 20;
- :data:`KINDS` and :func:`kinds_table`: one task per kind of the issue at any N, with the verdicts
  a careful analyst would give (``truth``), and C1/C3 as bcast decides them.

Nothing here decides anything: it runs :func:`bcast.theory.conditions.check_all`'s C1 and C3.
"""
from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np

__all__ = ["Kind", "KINDS", "pairwise_task", "time_pairwise", "kinds_table", "kind_task", "PAIRWISE", "written_out"]

#: The pairwise task's text (targets p_i from :func:`grid_targets`).
PAIRWISE = "sum(i, norm2(x_i - p_i)) + sum(i<j, exp(-norm2(x_i - x_j)))"


def grid_targets(N: int, spacing: float = 3.0) -> np.ndarray:
    """N targets in the plane on a square grid (``spacing`` apart), robot-major."""
    columns = math.ceil(math.sqrt(N))
    return np.array([[spacing * (k % columns), spacing * (k // columns)] for k in range(N)], dtype=float)


def pairwise_task(N: int, spacing: float = 3.0):
    """The attraction-plus-repulsion task of N robots in the plane (targets on a grid)."""
    from bcast.theory.tasks import task_from_expression

    return task_from_expression(PAIRWISE, N=N, n=2, targets=grid_targets(N, spacing))


def written_out(targets) -> str:
    """:data:`PAIRWISE` written out term by term, as a script would print it: a square per robot and
    coordinate, an exponential per pair (the targets as decimals)."""
    targets = np.asarray(targets, float)
    N, n = targets.shape

    def square(i, d):
        p = float(targets[i - 1, d - 1])
        return f"(x_{i}_{d} - {p!r})**2" if p >= 0 else f"(x_{i}_{d} + {-p!r})**2"

    parts = [square(i, d) for i in range(1, N + 1) for d in range(1, n + 1)]
    parts += ["exp(-(" + " + ".join(f"(x_{i}_{d} - x_{j}_{d})**2" for d in range(1, n + 1)) + "))"
              for i in range(1, N + 1) for j in range(i + 1, N + 1)]
    return " + ".join(parts)


def _run(task, names=("C1", "C3")) -> dict:
    from bcast.theory.conditions import CONDITIONS

    out = {}
    for name in names:
        start = time.perf_counter()
        verdict = CONDITIONS[name].run({"task": task, "box": None})
        out[name] = (verdict, time.perf_counter() - start)
    return out


def time_pairwise(N: int, spacing: float = 3.0) -> dict:
    """``{"N", "seconds", "C1", "C3", "C1_seconds", "C3_seconds"}`` for :func:`pairwise_task` (wall clock)."""
    start = time.perf_counter()
    task = pairwise_task(N, spacing)
    ran = _run(task)
    return {"N": N, "seconds": time.perf_counter() - start, "C1": ran["C1"][0].verdict, "C3": ran["C3"][0].verdict,
            "C1_seconds": ran["C1"][1], "C3_seconds": ran["C3"][1]}


class Kind(NamedTuple):
    """One kind of task: its text for N robots in R^n, and the true verdicts of C1 and C3."""

    name: str
    text: str
    n: int
    truth: tuple  # (C1, C3)
    targets: bool = False


KINDS = (
    Kind("softplus", "sum(i, log(1+exp(x_i_1)))", 1, ("holds", "fails")),
    Kind("rational", "sum(i, x_i_1**2/(1+x_i_1**2))", 1, ("holds", "holds")),
    Kind("gaussian", "sum(i, exp(-x_i_1**2))", 1, ("holds", "fails")),
    Kind("atan-squared", "sum(i, atan(x_i_1)**2)", 1, ("holds", "holds")),
    Kind("x-tanh", "sum(i, x_i_1*tanh(x_i_1))", 1, ("holds", "holds")),
    Kind("x-atan", "sum(i, x_i_1*atan(x_i_1))", 1, ("holds", "holds")),
    Kind("radial-rational", "sum(i, norm2(x_i)/(1+norm2(x_i)))", 2, ("holds", "holds")),
    Kind("attraction-repulsion", PAIRWISE, 2, ("holds", "holds"), True),
    Kind("x2-sin", "sum(i, x_i_1**2*sin(x_i_1))", 1, ("fails", "fails")),
    Kind("sin-x2", "sum(i, sin(x_i_1**2))", 1, ("fails", "holds")),
    Kind("exp-plus-linear", "sum(i, exp(-x_i_1) + x_i_1)", 1, ("fails", "holds")),
    Kind("rosenbrock", "sum(i, (1-x_i_1)**2 + 100*(x_i_2-x_i_1**2)**2)", 2, ("fails", "holds")),
    Kind("flat-direction", "sum(i, log(1+(x_i_1-x_i_2)**2))", 2, ("holds", "fails")),
)


def kind_task(kind: Kind, N: int):
    from bcast.theory.tasks import task_from_expression

    targets = grid_targets(N) if kind.targets else None
    return task_from_expression(kind.text, N=N, n=kind.n, targets=targets)


def kinds_table(Ns=(1, 4, 10), kinds=KINDS) -> list:
    """``[{"kind", "N", "C1", "C3", "truth", "seconds"}]`` for every kind at every N."""
    rows = []
    for kind in kinds:
        for N in Ns:
            start = time.perf_counter()
            ran = _run(kind_task(kind, N))
            rows.append({"kind": kind.name, "N": N, "C1": ran["C1"][0].verdict, "C3": ran["C3"][0].verdict,
                         "truth": kind.truth, "seconds": time.perf_counter() - start})
    return rows
