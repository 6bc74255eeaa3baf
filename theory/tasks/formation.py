"""Formation (not in the paper; its introduction names formation control as a target
application): robot i holds offset d_i from robot 1, and robot 1 goes to an anchor a.

    J = ||x_1 - a||^2 + sum_{i>=2} ||x_i - x_1 - d_i||^2

Offsets are from robot 1 (not from the centroid).  The task's targets p fix both:
the anchor a = p_1 and the offsets d_i = p_i - p_1, so the formation is the target
shape and its unique minimiser is x* = p (J = 0), which is what the success radius
of ``bcast simulate`` measures, as for the other tasks.  The targets are Table 1's
at N = 6, n = 2, else :func:`~bcast.theory.tasks.default_layout`'s.

J = ||L (x - p)||^2 with L the N x N matrix of rows e_1 and e_i - e_1 (applied per
coordinate), lower triangular with unit diagonal, so invertible: J is a sum of N*n
squared linearly independent linear forms.  Its Hessian is the constant
H = 2 (L^T L) (x) I_n, positive definite, so C1 holds (omega_0 = ||H||_2) and C3 holds
(the unique critical point x* = p has a positive definite Hessian).  Per coordinate,
A = L^T L has A_11 = N, A_1i = A_i1 = -1, A_ii = 1 (i >= 2) and zeros elsewhere; its
eigenvalues are 1 (N - 2 times) and (N + 1 -+ sqrt((N + 1)^2 - 4)) / 2.  The small
one belongs to an almost rigid translation of the whole formation, which only the
anchor term resists.

Default gains (bcast's choice, not from the paper): the paper's consensus gains
with a0 rescaled for formation's slowest mode.  Consensus' Hessian is 2I; under the
same schedule a(k), the mean SPSA step a(k) grad J shrinks formation's slowest mode
at the rate a(k) * 2 lambda_min(A) instead of a(k) * 2.  Scaling a0 by
1 / lambda_min(A) at Table 1's N = 6 (lambda_min = (7 - sqrt(45))/2 = 0.1459) gives
a0 = 2.2 / 0.1459 = 15.08, rounded to :data:`FORMATION_A0` = 15.  The exponents are
the consensus ones, so C4 holds (ap = 0.95 <= 1, 2 (ap - cp) = 1.58 > 1), and the
fastest mode stays far from the stability edge a(0) lambda_max(H) = 2:
a(0) = 15 / 451^0.95 = 0.0452 and lambda_max(H) = 13.7 at N = 6 give 0.62.  e is the
consensus e = 1 (same spatial scale: Table 1's layout).  At larger N the slowest
mode (lambda_min ~ 1/(N + 1)) is slower; pass --gains for such runs.
"""
from __future__ import annotations

from fractions import Fraction

import numpy as np

from bcast.theory.gains import CONSENSUS_E, CONSENSUS_GAINS
from bcast.theory.tasks.base import QuadraticTerm, TaskFamily, exact_targets, robot_symbols, row_square_sums, squared_distance

#: a0 of formation's default gains: the consensus a0 = 2.2 over lambda_min(A) at N = 6, rounded.
FORMATION_A0 = 15
FORMATION_GAINS = {**CONSENSUS_GAINS, "a0": FORMATION_A0}


def coupling(N: int) -> np.ndarray:
    """A = L^T L (N x N): J = sum over coordinates d of (x - p)[:, d]^T A (x - p)[:, d]."""
    A = np.eye(N)
    A[0, 0] = N
    A[0, 1:] = A[1:, 0] = -1.0
    return A


def expr(task):
    """J = ||x_1 - p_1||^2 + sum_{i>=2} ||(x_i - x_1) - (p_i - p_1)||^2 over ``task.symbols``."""
    import sympy

    x, p = robot_symbols(task), exact_targets(task)
    anchor = squared_distance(x[0], p[0])
    offsets = [squared_distance([xi - x1 for xi, x1 in zip(x[i], x[0])], [pi - p1 for pi, p1 in zip(p[i], p[0])])
               for i in range(1, task.N)]
    return sympy.Add(anchor, *offsets)


def _parts(task, x):
    """(x_1 - a, x_i - x_1 - d_i for i >= 2) = (e_1, e_i - e_1) with e = x - p."""
    error = x - task.targets
    return error[..., 0, :], error[..., 1:, :] - error[..., :1, :]


def cost(task, x):
    # One einsum over the error vector w = (e_1, e_i - e_1): the compiled kernel sums in its order.
    w = x - task.targets
    w[..., 1:, :] -= w[..., :1, :]
    return row_square_sums(w.reshape(x.shape[:-2] + (-1,)))


def gradient(task, x):
    anchor, offsets = _parts(task, x)
    out = np.empty(x.shape)
    out[..., 0, :] = 2.0 * (anchor - offsets.sum(-2))
    out[..., 1:, :] = 2.0 * offsets
    return out


def terms(task):
    """J as a sum: the anchor ||x_1 - p_1||^2 and one term ||x_i - x_1 - (p_i - p_1)||^2 per robot i >= 2.

    The offsets p_i - p_1 are exact differences of the targets' decimals (as in ``expr``).
    """
    p = [[Fraction(repr(float(v))) for v in row] for row in task.targets]
    anchor = QuadraticTerm((0,), (1,), tuple(p[0]))
    offsets = tuple(QuadraticTerm((i, 0), (1, -1), tuple(a - b for a, b in zip(p[i], p[0]))) for i in range(1, task.N))
    return (anchor,) + offsets


def constant_hessian(task):
    """H = 2 A (x) I_n, robot-major, exactly (small integers)."""
    return 2.0 * np.kron(coupling(task.N), np.eye(task.n))


def hessian(task, x):
    H = constant_hessian(task)
    return np.broadcast_to(H, x.shape[:-2] + H.shape).copy()


def text(task) -> str:
    """J as written for the kernel: the i = 1 term of the sum is ||0||^2 = 0, so this is :func:`expr`'s J."""
    return "norm2(x_1 - p_1) + sum(i, norm2(x_i - x_1 - p_i + p_1))"


FAMILY = TaskFamily(
    text=text,
    name="formation",
    description=(
        "formation (not in the paper), offsets from robot 1: J = ||x_1 - a||^2 + sum_{i>=2} ||x_i - x_1 - d_i||^2 "
        "with anchor a = p_1 and offsets d_i = p_i - p_1"
    ),
    reading=None,
    expr=expr,
    default_gains=FORMATION_GAINS,
    default_e=CONSENSUS_E,
    defaults_source=(
        "bcast's default for formation (the paper's consensus gains and e, a0 = 15 for formation's slowest mode; "
        "not from the paper)"
    ),
    defaults_from_paper=False,
    cost=cost,
    gradient=gradient,
    hessian=hessian,
    constant_hessian=constant_hessian,
    terms=terms,
)
