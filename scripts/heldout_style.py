"""A held-out-style adversarial set of tasks and schedules (issue 27's follow-up), and its runner.

Neighbours of each class of issue 27 (other exponents, shifted and scaled wells, saddles of other
polynomials, other removable singularities, other periodic factors and iterated logarithms in
schedules, tilted rings with other tilts, robust losses), each at N = 1, 4 and 10 written with sums,
and the per-robot kinds also written out term by term at N = 4 and 10.  The truth of every entry is
argued beside it; nothing here is tuned to bcast's answers.  This set is deliberately kept apart from
the kinds tables of ``bcast.theory.conditions.decide_bench`` (which the tests pin): it is what a
held-out run looks like.

Run: ``python scripts/heldout_style.py [--out rows.jsonl] [--budget 120] [--only NAME,...]``.  Each
row is one (kind, N, form) with bcast's C1 and C3 (or one schedule's C4) and the truth; the summary
counts the decided, the unknown and the wrong verdicts.  A wrong verdict is a soundness bug.
"""
from __future__ import annotations

import argparse
import json
import math
import re
import sys
import time
from typing import NamedTuple


class Kind(NamedTuple):
    """A task for N robots in R^n: its text (with sums), the truth (C1, C3), and the truth where N changes it."""

    name: str
    text: str
    n: int
    truth: tuple
    targets: bool = False
    at: dict = {}  # N -> (C1, C3) where the truth depends on N


H, F = "holds", "fails"

KINDS = (
    # ---- costs written with exp rather than cosh
    # log cosh 3x: J'' = 9 sech^2 3x in (0, 9] (C1 holds); J' = 3 tanh 3x has one zero, J''(0) = 9 (C3 holds)
    Kind("exp-cosh-3", "sum(i, log((exp(3*x_i_1)+exp(-3*x_i_1))/2))", 1, (H, H)),
    # log 2 + log cosh(x - 1): J'' = sech^2(x - 1) <= 1; one minimiser x = 1, J'' = 1
    Kind("exp-cosh-shift", "sum(i, log(exp(x_i_1 - 1) + exp(1 - x_i_1)))", 1, (H, H)),
    # log(2 + 2 cosh x): J' = tanh(x/2), J'' = sech^2(x/2)/2 in (0, 1/2]; one minimiser 0
    Kind("softplus-pair", "sum(i, log(1 + exp(x_i_1)) + log(1 + exp(-x_i_1)))", 1, (H, H)),
    # ---- double wells, shifted and scaled
    # x^4 - 2x^2: J'' = 12x^2 - 4 unbounded (C1 fails); minima +-1, J'' = 8, both global (C3 holds)
    Kind("well-1", "sum(i, x_i_1**4 - 2*x_i_1**2)", 1, (F, H)),
    # (x^2 - 4)^2: minima +-2, J'' = 12x^2 - 16 = 32 there, both global; C1 fails
    Kind("well-square", "sum(i, (x_i_1**2 - 4)**2)", 1, (F, H)),
    # 3x^4 - 4x^3 - 12x^2: J' = 12x(x - 2)(x + 1); J(-1) = -5, J(0) = 0, J(2) = -32: one global minimum at 2,
    # J''(2) = 72
    Kind("well-asymmetric", "sum(i, 3*x_i_1**4 - 4*x_i_1**3 - 12*x_i_1**2)", 1, (F, H)),
    # x^6 - 3x^2: J' = 6x(x^4 - 1): minima +-1 (J = -2, J'' = 24), 0 a maximum
    Kind("well-sextic", "sum(i, x_i_1**6 - 3*x_i_1**2)", 1, (F, H)),
    # a scaled, shifted well: 2((x - 3)^2 - 1)^2 / 5, minima 2 and 4 (J'' = 16/5 * ... > 0), both global
    Kind("well-shift-scale", "sum(i, 2*((x_i_1 - 3)**2 - 1)**2/5)", 1, (F, H)),
    # ---- monotone costs, no minimiser
    # J' = 3 + cos x >= 2: no critical point, no minimiser (C3 fails); |J''| = |sin x| <= 1 (C1 holds)
    Kind("monotone-3", "sum(i, 3*x_i_1 + sin(x_i_1))", 1, (H, F)),
    # J' = 1 + cos x >= 0 with isolated zeros: J strictly increasing, no minimiser (its critical points are
    # inflections); |J''| <= 1
    Kind("monotone-flat", "sum(i, x_i_1 + sin(x_i_1))", 1, (H, F)),
    # J' = e^x + 1 > 0: no minimiser; J'' = e^x unbounded (C1 fails)
    Kind("monotone-exp", "sum(i, exp(x_i_1) + x_i_1)", 1, (F, F)),
    # x - log(1 + e^x) = -log(1 + e^-x) -> -oo as x -> -oo: unbounded below (C3 fails); |J''| <= 1/4 (C1 holds)
    Kind("neg-softplus", "sum(i, x_i_1 - log(1 + exp(x_i_1)))", 1, (H, F)),
    # 2x + cos(2x): J' = 2 - 2 sin 2x >= 0, zeros isolated: strictly increasing, no minimiser; |J''| <= 4
    Kind("monotone-cos2", "sum(i, 2*x_i_1 + cos(2*x_i_1))", 1, (H, F)),
    # ---- removable singularities, as written (J undefined where a divisor vanishes)
    # (x^2 - 1)/(x - 1) = x + 1 off 1: unbounded below (C3 fails); undefined at 1 (C1 fails)
    Kind("hole-linear", "sum(i, (x_i_1**2 - 1)/(x_i_1 - 1))", 1, (F, F)),
    # (x^3 - x)/x = x^2 - 1 off 0: inf -1 is approached only at the hole 0, not attained (C3 fails)
    Kind("hole-at-min", "sum(i, (x_i_1**3 - x_i_1)/x_i_1)", 1, (F, F)),
    # ((x + 2)^3 - 4 (x + 2))/(x + 2) = (x + 2)^2 - 4 off -2: the hole is the minimum (C3 fails)
    Kind("hole-shifted", "sum(i, ((x_i_1 + 2)**3 - 4*(x_i_1 + 2))/(x_i_1 + 2))", 1, (F, F)),
    # (x^3 - 6x^2 + 9x)/x = (x - 3)^2 off 0: minimum at 3, defined (C3 holds); undefined at 0 (C1 fails)
    Kind("hole-away", "sum(i, (x_i_1**3 - 6*x_i_1**2 + 9*x_i_1)/x_i_1)", 1, (F, H)),
    # (x^4 - 1)/(x^2 + 1) = x^2 - 1 everywhere (x^2 + 1 > 0): J'' = 2 (C1 holds); one minimum 0 (C3 holds)
    Kind("no-hole", "sum(i, (x_i_1**4 - 1)/(x_i_1**2 + 1))", 1, (H, H)),
    # sin(x)/x: undefined at 0 (C1 fails); its global minima are the two points +-4.4934 (tan x = x, J = -0.217),
    # where J'' = -2J'/x - J = -J = 0.217 > 0: both nondegenerate (C3 holds)
    Kind("sinc", "sum(i, sin(x_i_1)/x_i_1)", 1, (F, H)),
    # ---- one variable, several minima
    # e^{x^2} - 2x^2: J' = 2x(e^{x^2} - 2): minima +-sqrt(log 2) (J'' = 8 log 2 > 0), 0 a maximum; C1 fails
    Kind("exp-square-well", "sum(i, exp(x_i_1**2) - 2*x_i_1**2)", 1, (F, H)),
    # x^2/10 + cos x: minima +-2.5957 (sin x = x/5), J = -0.182, J'' = 1/5 - cos x > 0; |J''| <= 6/5 (C1 holds)
    Kind("cos-bowl", "sum(i, x_i_1**2/10 + cos(x_i_1))", 1, (H, H)),
    # ---- saddles of other polynomials (two variables)
    # x^4 + y^4 - 3xy: critical points 0 (saddle) and +-(a, a), a^2 = 3/4, Hessian [[9, -3], [-3, 9]]: holds
    Kind("quartic-saddle-3", "sum(i, x_i_1**4 + x_i_2**4 - 3*x_i_1*x_i_2)", 2, (F, H)),
    # the saddle of issue 27 moved by (1, -1): holds
    Kind("quartic-saddle-moved", "sum(i, (x_i_1 - 1)**4 + (x_i_2 + 1)**4 - 4*(x_i_1 - 1)*(x_i_2 + 1))", 2, (F, H)),
    # (x^2 - 1)^2 + (y - x)^2: critical points y = x, 4x(x^2 - 1) = 0: (0, 0) a saddle, (+-1, +-1) minima with
    # Hessian [[10, -2], [-2, 2]] > 0: holds
    Kind("well-coupled", "sum(i, (x_i_1**2 - 1)**2 + (x_i_2 - x_i_1)**2)", 2, (F, H)),
    # four global minima (+-1, +-1), Hessian 8 I each
    Kind("four-wells", "sum(i, (x_i_1**2 - 1)**2 + (x_i_2**2 - 1)**2)", 2, (F, H)),
    # x^2 - y^2 + y^4/4: minima (0, +-sqrt 2), J = -1, Hessian diag(2, 4); (0, 0) a saddle
    Kind("saddle-quartic", "sum(i, x_i_1**2 - x_i_2**2 + x_i_2**4/4)", 2, (F, H)),
    # x^3 - 3x + y^2 -> -oo as x -> -oo: no global minimiser
    Kind("cubic-fall", "sum(i, x_i_1**3 - 3*x_i_1 + x_i_2**2)", 2, (F, F)),
    # the monkey saddle x^3 - 3xy^2: unbounded below
    Kind("monkey-saddle", "sum(i, x_i_1**3 - 3*x_i_1*x_i_2**2)", 2, (F, F)),
    # (xy - 1)^2 + x^2 > 0 everywhere, -> 0 along x = 1/t, y = t: inf 0 not attained (C3 fails); quartic
    Kind("hyperbola-gap", "sum(i, (x_i_1*x_i_2 - 1)**2 + x_i_1**2)", 2, (F, F)),
    # ---- rings, spheres and tilts
    # (|x - p|^2 - 1)^2: a circle of minimisers, none isolated (C3 fails); quartic (C1 fails)
    Kind("ring-1", "sum(i, (norm2(x_i - p_i) - 1)**2)", 2, (F, F), True),
    # r^2 + 3 e^{-r^2}: g(s) = s + 3 e^{-s} least at s = log 3 > 0: a circle (C3 fails); bounded curvature
    Kind("ring-exp-3", "sum(i, norm2(x_i - p_i) + 3*exp(-norm2(x_i - p_i)))", 2, (H, F), True),
    # (s - 1)^2/(1 + s) at s = |x - p|^2: least (0) on the circle s = 1 (C3 fails); g' and s g'' bounded (C1 holds)
    Kind("ring-rational", "sum(i, (norm2(x_i - p_i) - 1)**2/(1 + norm2(x_i - p_i)))", 2, (H, F), True),
    # s/4 - e^{-s}: g' = 1/4 + e^{-s} > 0, not a ring: one minimiser p, Hessian (5/2) I (C3 holds); C1 holds
    Kind("not-a-ring", "sum(i, norm2(x_i - p_i)/4 - exp(-norm2(x_i - p_i)))", 2, (H, H), True),
    # (|x - p|^2 - 2)^2 in R^3: a sphere of minimisers
    Kind("sphere-2", "sum(i, (norm2(x_i - p_i) - 2)**2)", 3, (F, F), True),
    # The tilted rings: on each circle |x - p| = r the tilt is least at the point opposite the tilt, so every
    # global minimiser lies on that ray; along it h(r) = g(r^2) - |t| r has one critical point r* (h' < 0
    # before, > 0 after: 2 r g'(r^2) increases past the ring), and the tangential curvature 2 g'(r*^2) > 0:
    # one strict global minimiser (C3 holds).
    # g(s) = s + 5 e^{-s}, tilt (1/3, 0)
    Kind("tilted-ring-x", "sum(i, norm2(x_i - p_i) + 5*exp(-norm2(x_i - p_i)) + (x_i_1 - p_i_1)/3)", 2, (H, H), True),
    # tilt (1/4, 1/4)
    Kind("tilted-ring-diagonal",
         "sum(i, norm2(x_i - p_i) + 5*exp(-norm2(x_i - p_i)) + (x_i_1 - p_i_1 + x_i_2 - p_i_2)/4)", 2, (H, H), True),
    # g(s) = (s - 1)^2, tilt (0, 1/4): h'(r) = 4r(r^2 - 1) - 1/4 has one root r* > 1; quartic (C1 fails)
    Kind("tilted-quartic-ring", "sum(i, (norm2(x_i - p_i) - 1)**2 + (x_i_2 - p_i_2)/4)", 2, (F, H), True),
    # ---- robust losses, per robot
    # sqrt(1 + u^2) per coordinate: strictly convex, one minimiser p, g'' = (1 + u^2)^(-3/2) <= 1
    Kind("huber-coords", "sum(i, sqrt(1 + (x_i_1 - p_i_1)**2) + sqrt(1 + (x_i_2 - p_i_2)**2))", 2, (H, H), True),
    # 2 sqrt(4 + s/9): increasing in s, one minimiser p, bounded curvature
    Kind("huber-scaled", "sum(i, 2*sqrt(4 + norm2(x_i - p_i)/9))", 2, (H, H), True),
    # log cosh per coordinate: strictly convex (sech^2 > 0), one minimiser p, |J''| <= 1
    Kind("log-cosh", "sum(i, log(cosh(x_i_1 - p_i_1)) + log(cosh(x_i_2 - p_i_2)))", 2, (H, H), True),
    # Cauchy log(1 + s): increasing, one minimiser p, Hessian 2 I there; g' <= 1, s g'' bounded (C1 holds)
    Kind("cauchy", "sum(i, log(1 + norm2(x_i - p_i)))", 2, (H, H), True),
    # Cauchy per coordinate: log(1 + u^2) least only at u = 0 (J'' = 2), |g''| <= 2
    Kind("cauchy-coords", "sum(i, log(1 + (x_i_1 - p_i_1)**2) + log(1 + (x_i_2 - p_i_2)**2))", 2, (H, H), True),
    # Geman-McClure s/(1 + s): increasing, one minimiser p
    Kind("geman-mcclure", "sum(i, norm2(x_i - p_i)/(1 + norm2(x_i - p_i)))", 2, (H, H), True),
    # Welsch 1 - e^{-s}: increasing, one minimiser p
    Kind("welsch", "sum(i, 1 - exp(-norm2(x_i - p_i)))", 2, (H, H), True),
    # log(1 + e^{u}) + log(1 + e^{-u}) per coordinate: the softplus pair, one minimiser p
    Kind("softplus-coords", "sum(i, log(1 + exp(x_i_1 - p_i_1)) + log(1 + exp(p_i_1 - x_i_1)) + norm2(x_i - p_i)/8)",
         2, (H, H), True),
    # ---- robust losses coupled by pairs: J >= 0 = J(p), and the robust term is 0 only at x_i = p_i, so p is
    # the only global minimiser; its Hessian is 2I (or I) plus a PSD Laplacian part (C3 holds)
    # quadratic pairs: bounded curvature (C1 holds)
    Kind("cauchy-formation", "sum(i, log(1 + norm2(x_i - p_i))) + sum(i<j, norm2(x_i - x_j - (p_i - p_j)))/10",
         2, (H, H), True),
    # quartic pairs: unbounded Hessian once there is a pair (C1 fails for N >= 2, holds for N = 1)
    Kind("huber-quartic-pairs",
         "sum(i, sqrt(1 + norm2(x_i - p_i))) + sum(i<j, (x_i_1 - x_j_1 - (p_i_1 - p_j_1))**4)", 2, (F, H), True,
         {1: (H, H)}),
    # log-cosh with quadratic pairs in the second coordinate
    Kind("log-cosh-pairs",
         "sum(i, log(cosh(x_i_1 - p_i_1)) + log(cosh(x_i_2 - p_i_2))) + sum(i<j, (x_i_2 - x_j_2 - (p_i_2 - p_j_2))**2)",
         2, (H, H), True),
    # Welsch with Cauchy pairs: every term bounded curvature (C1 holds)
    Kind("welsch-cauchy-pairs",
         "sum(i, 1 - exp(-norm2(x_i - p_i))) + sum(i<j, log(1 + norm2(x_i - x_j - (p_i - p_j))))", 2, (H, H), True),
    # ---- kinks
    # |x - p|^2 + |x_1 - p_1|/2: the minimiser p sits on the kink, no equilibrium (C3 fails); not C^1 (C1 fails)
    Kind("kink-abs-first", "sum(i, norm2(x_i - p_i) + abs(x_i_1 - p_i_1)/2)", 2, (F, F), True),
    # max(u - 1, 0)^2 is C^1 and convex: one minimiser p, away from the kink x_1 = p_1 + 1 (C3 holds); J'' jumps
    Kind("kink-max-away", "sum(i, norm2(x_i - p_i) + max(x_i_1 - p_i_1 - 1, 0)**2)", 2, (F, H), True),
    # |x - p|^2 + |x_2 - p_2 - 3|: convex, least at x_2 = p_2 + 1/2, off the kink (C3 holds); not C^1 (C1 fails)
    Kind("kink-abs-away", "sum(i, norm2(x_i - p_i) + abs(x_i_2 - p_i_2 - 3))", 2, (F, H), True),
    # ---- wells of a Gaussian, scaled
    # -2 e^{-s/4}: increasing in s, one minimiser p, Hessian I there; bounded curvature
    Kind("gaussian-well-wide", "sum(i, -2*exp(-norm2(x_i - p_i)/4))", 2, (H, H), True),
)

#: Kinds also written out term by term at N = 4 and 10 (a sum of one body per robot and per pair).
WRITTEN_OUT_NS = (4, 10)

#: (a, c, truth of C4), each argued beside it: Bertrand's series and Cauchy condensation.
C_DEFAULT = "0.26/(k//2+1)**0.16"
SCHEDULES = (
    # 2 + sin in [1, 3]: a between 1/j and 3/j: sum a = oo, (a/c)^2 ~ j^-1.68
    ("(2 + sin(k//2))/(k//2+1)", C_DEFAULT, H),
    # a <= 3/j^2: sum a < oo
    ("(2 + cos(k//2))/(k//2+1)**2", C_DEFAULT, F),
    # 1 + cos^2 in [1, 2]
    ("(1 + cos(k//2)**2)/(k//2+1)", C_DEFAULT, H),
    # 1/sqrt 2 = 0.7071 <= 1: sum a = oo; 2 (0.7071 - 0.16) = 1.094 > 1
    ("1/(k//2+1)**(1/sqrt(2))", C_DEFAULT, H),
    # pi/3 = 1.047 > 1: sum a < oo
    ("1/(k//2+1)**(pi/3)", C_DEFAULT, F),
    # log 2 = 0.693: 2 (0.533) = 1.066 > 1
    ("1/(k//2+1)**log(2)", C_DEFAULT, H),
    # e^-1 + 1/2 = 0.868
    ("1/(k//2+1)**(exp(-1) + 0.5)", C_DEFAULT, H),
    # sum 1/(j log j) = oo; (a/c)^2 ~ j^-1.68 / log^2
    ("1/((k//2+3)*log(k//2+3))", C_DEFAULT, H),
    # sum 1/(j log^2 j) < oo
    ("1/((k//2+16)*log(k//2+16)**2)", C_DEFAULT, F),
    # three iterated logs (log log log 20 = 0.093 > 0): sum = oo; (a/c)^2 converges
    ("1/((k//2+20)*log(k//2+20)*log(log(k//2+20))*log(log(log(k//2+20))))", C_DEFAULT, H),
    # 1/floor(sqrt(j + 1)) ~ j^-1/2: sum a = oo, but (a/c)^2 ~ j^-0.68: diverges
    ("1/floor(sqrt(k//2+1))", C_DEFAULT, F),
    # floor(sqrt(j + 4))^2 + 1 ~ j: a ~ 1/j
    ("1/(floor(sqrt(k//2+4))**2 + 1)", C_DEFAULT, H),
    # 2 - tanh in (1, 2]
    ("(2 - tanh(k//2))/(k//2+1)", C_DEFAULT, H),
    # atan(j + 1)/(j + 1)^2 <= (pi/2)/j^2: sum a < oo
    ("atan(k//2+1)/(k//2+1)**2", C_DEFAULT, F),
    # c = 0.3 atan(1/(j+1))^0.2 ~ 0.3 j^-0.2: sum c = oo, (a/c)^2 ~ j^-1.6 converges, c -> 0
    ("0.5/(k//2+1)", "0.3*atan(1/(k//2+1))**0.2", H),
    # c = 1/log(j + 2): sum c = oo, (a/c)^2 = log^2 / j^2 converges
    ("1/(k//2+1)", "1/log(k//2+2)", H),
    # 2 (1 - 1/2) = 1: (a/c)^2 ~ 1/j diverges
    ("1/(k//2+1)", "0.26/(k//2+1)**0.5", F),
    # geometric factor: sum a < oo
    ("exp(-(k//2)/100)/(k//2+1)", C_DEFAULT, F),
    # 1 + cos j > 0 for every integer j (pi is irrational); (1 + cos j) + (1 + cos(j + 1)) >= c0 > 0, so
    # a(j) + a(j + 1) >= c0/(j + 2): sum a = oo; a <= 2/j (the remaining unknown)
    ("(1 + cos(k//2))/(k//2+1)", C_DEFAULT, H),
)


def truth(kind: Kind, N: int) -> tuple:
    return kind.at.get(N, kind.truth)


def grid_targets(N: int, n: int, spacing: float = 3.0) -> list:
    """N targets on a grid in the first two coordinates (the rest 0), as decimals a user types."""
    columns = math.ceil(math.sqrt(N))
    return [[spacing * (k % columns), spacing * (k // columns)][:n] + [0.0] * max(0, n - 2) for k in range(N)]


_INDEX = re.compile(r"\b([xp])_([ij])(?=_|\b)")


def _body(text: str, start: int):
    """(binder, index text, body, end) of the ``sum(`` at ``start``."""
    depth, k = 0, start + 4
    head = text.index(",", k)
    index = text[k:head].strip()
    for m in range(head + 1, len(text)):
        if text[m] == "(":
            depth += 1
        elif text[m] == ")":
            if depth == 0:
                return index, text[head + 1:m].strip(), m + 1
            depth -= 1
    raise ValueError("unbalanced sum")


def written_out(text: str, N: int, targets) -> str:
    """The text with every ``sum(i, BODY)`` / ``sum(i<j, BODY)`` written out, the targets as numbers."""
    out, k = [], 0
    while True:
        start = text.find("sum(", k)
        if start < 0:
            out.append(text[k:])
            break
        out.append(text[k:start])
        index, body, end = _body(text, start)
        pairs = [(i,) for i in range(1, N + 1)] if "<" not in index else \
            [(i, j) for i in range(1, N + 1) for j in range(i + 1, N + 1)]
        parts = []
        for robots in pairs:
            slots = dict(zip("ij", robots))
            parts.append("(" + _INDEX.sub(lambda m: f"{m.group(1)}_{slots[m.group(2)]}", body) + ")")
        out.append("(" + (" + ".join(parts) if parts else "0") + ")")
        k = end
    written = "".join(out)
    # targets as numbers: p_a_d and the vector p_a
    n = len(targets[0]) if targets else 0

    def vector(m):
        a = int(m.group(1))
        return "(" + ", ".join(repr(float(v)) for v in targets[a - 1]) + ")"

    written = re.sub(r"\bp_(\d+)_(\d+)\b", lambda m: repr(float(targets[int(m.group(1)) - 1][int(m.group(2)) - 1])),
                     written)
    if re.search(r"\bp_\d+\b", written):
        if n == 0:
            raise ValueError("a target vector without targets")
        written = _expand_vectors(written, n, targets)
    return written


def _expand_vectors(text: str, n: int, targets) -> str:
    """norm2(x_a - p_a ...) written coordinate by coordinate (the vector form with numbers is not in the grammar)."""
    def norm(m):
        inner = m.group(1)
        terms = []
        for d in range(1, n + 1):
            coordinate = re.sub(r"\bx_(\d+)\b", lambda v: f"x_{v.group(1)}_{d}", inner)
            coordinate = re.sub(r"\bp_(\d+)\b", lambda v: repr(float(targets[int(v.group(1)) - 1][d - 1])),
                                coordinate)
            terms.append(f"({coordinate})**2")
        return "(" + " + ".join(terms) + ")"
    return re.sub(r"norm2\(((?:[^()]|\([^()]*\))*)\)", norm, text)


def cases(only=None):
    """Every (kind, N, form) of the set: forms "sum" at N = 1, 4, 10; "written" at N = 4, 10."""
    for kind in KINDS:
        if only and kind.name not in only:
            continue
        for N in (1, 4, 10):
            yield kind, N, "sum"
        for N in WRITTEN_OUT_NS:
            yield kind, N, "written"


def run_kind(kind: Kind, N: int, form: str, budget: float) -> dict:
    import bcast

    targets = grid_targets(N, kind.n) if kind.targets else None
    text = kind.text if form == "sum" else written_out(kind.text, N, targets)
    start = time.perf_counter()
    try:
        report = bcast.check(text, N=N, n=kind.n, targets=targets if form == "sum" else None, budget=budget)
        got = {name: report.verdicts[name].verdict for name in ("C1", "C3")}
        details = {name: report.verdicts[name].detail[:300] for name in ("C1", "C3")}
    except Exception as error:  # noqa: BLE001 - a crash is a finding, recorded
        got = {"C1": "error", "C3": "error"}
        details = {"error": f"{type(error).__name__}: {error}"[:300]}
    want = dict(zip(("C1", "C3"), truth(kind, N)))
    return {"kind": kind.name, "N": N, "form": form, "got": got, "truth": want, "details": details,
            "seconds": round(time.perf_counter() - start, 2)}


def run_schedule(a: str, c: str, want: str) -> dict:
    import bcast

    start = time.perf_counter()
    try:
        verdict = bcast.check_schedule(a, c)
        got = verdict.verdict
        detail = "; ".join(f"{x.name} {x.verdict}" for x in verdict.checks if x.verdict != "holds")
    except Exception as error:  # noqa: BLE001
        got, detail = "error", f"{type(error).__name__}: {error}"[:300]
    return {"kind": f"C4 {a} | {c}", "N": 0, "form": "schedule", "got": {"C4": got}, "truth": {"C4": want},
            "details": {"C4": detail}, "seconds": round(time.perf_counter() - start, 2)}


def summary(rows) -> dict:
    decided = unknown = wrong = errors = 0
    for row in rows:
        for name, want in row["truth"].items():
            got = row["got"][name]
            if got == "unknown":
                unknown += 1
            elif got == "error":
                errors += 1
            elif got != want:
                wrong += 1
            else:
                decided += 1
    return {"verdicts": decided + unknown + wrong + errors, "decided": decided, "unknown": unknown, "wrong": wrong,
            "errors": errors}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="append each row as a JSON line to this file")
    parser.add_argument("--budget", type=float, default=120.0, help="seconds per bcast.check (default 120)")
    parser.add_argument("--only", default="", help="comma-separated kind names (default: all)")
    parser.add_argument("--no-schedules", action="store_true")
    parser.add_argument("--no-tasks", action="store_true")
    args = parser.parse_args(argv)
    only = {name for name in args.only.split(",") if name}
    rows = []
    sink = open(args.out, "a") if args.out else None
    work = []
    if not args.no_tasks:
        work += [("kind", case) for case in cases(only)]
    if not args.no_schedules and not only:
        work += [("schedule", s) for s in SCHEDULES]
    for what, case in work:
        row = run_kind(*case, args.budget) if what == "kind" else run_schedule(*case)
        rows.append(row)
        bad = [name for name, want in row["truth"].items() if row["got"][name] not in (want, "unknown")]
        mark = "WRONG " + ",".join(bad) if bad else ""
        print(f"{row['kind']:<28} N={row['N']:<3} {row['form']:<8} {row['got']} truth {row['truth']} "
              f"{row['seconds']:.1f}s {mark}", flush=True)
        if sink:
            sink.write(json.dumps(row) + "\n")
            sink.flush()
    print(json.dumps(summary(rows)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
