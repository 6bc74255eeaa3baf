"""Timing and coverage of the realistic smooth tasks of issue 19 (for ``bcast bench`` and the report).

- :func:`pairwise_task`: N robots in the plane, attraction to targets on a grid plus pairwise
  Gaussian repulsion, ``sum(i, norm2(x_i - p_i)) + sum(i<j, exp(-norm2(x_i - x_j)))``;
- :func:`time_pairwise`: the seconds C1 and C3 take on it (search, certificate and the kernel's
  re-check), with their verdicts; ``bcast bench`` can call it for N = 10 and 20;
- :data:`KINDS` and :func:`kinds_table`: one task per kind of the issue at any N, with the verdicts
  a careful analyst would give (``truth``), and C1/C3 as bcast decides them; :data:`ADVERSARIAL`
  and :data:`SCHEDULES`: issue 27's kinds and gain schedules, each truth argued in a comment;
- issue 26, swarm size: :data:`STRUCTURED_CHECKS` (the pairwise task at N = 50 and 100, the
  pseudo-Huber task at N = 1000, the relative-offset formation at N = 200 with and without its
  anchor, targets 6 apart on a circle (:func:`bcast.theory.tasks.base.circle_targets`), a
  ``--budget 30`` run, and the 20-robot pairwise task written out term by term), each timed as a fresh
  ``bcast check --json`` process with its own peak memory (:func:`time_check`, :mod:`bcast.theory.peak_memory`), for
  ``bcast bench``'s rows (p) (:func:`structured_check_bench`, :func:`structured_check_rows`);
  :func:`written_out` is the pairwise task written out term by term, as a script would.

Nothing here decides anything: it runs :func:`bcast.theory.conditions.check_all`'s C1 and C3.
"""
from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np

__all__ = ["Kind", "KINDS", "ADVERSARIAL", "AT_SCALE", "AT_SCALE_NS", "AT_SCALE_UNDECIDED", "SCHEDULES",
           "pairwise_task", "time_pairwise", "kinds_table", "kind_task",
           "PAIRWISE", "written_out", "CheckRow", "STRUCTURED_CHECKS", "check_command", "time_check",
           "structured_check_bench", "structured_check_rows"]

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


#: Issue 27's table: adversarial kinds a textbook argument settles, each truth argued beside it.
#: Sums over the robots are sums of parts in disjoint variables: a part fails iff J fails.
ADVERSARIAL = (
    # log cosh(2x) written with exp: J'' = 4 sech^2(2x) in (0, 4]: C1 holds; J' = 2 tanh 2x, one zero: holds
    Kind("exp-cosh", "sum(i, log((exp(2*x_i_1)+exp(-2*x_i_1))/2))", 1, ("holds", "holds")),
    # x^4 - 8x^2: J'' = 12x^2 - 16 unbounded (C1 fails); minima x = +-2, J'' = 32 > 0, each global: holds
    Kind("double-well", "sum(i, x_i_1**4 - 8*x_i_1**2)", 1, ("fails", "holds")),
    # a tilted, shifted well: one global minimum among two local ones, J'' > 0 there; quartic: C1 fails
    Kind("tilted-well", "sum(i, (x_i_1 - 1)**4 - 2*(x_i_1 - 1)**2 + x_i_1/4)", 1, ("fails", "holds")),
    # J' = 2 - sin x >= 1: no critical point, no minimiser (C3 fails); |J''| = |cos x| <= 1 (C1 holds)
    Kind("monotone", "sum(i, 2*x_i_1 + cos(x_i_1))", 1, ("holds", "fails")),
    # ((x-1)^3 - (x-1))/(x-1) = (x-1)^2 - 1 where defined, undefined at 1 (C1 fails), inf -1 not attained (C3 fails)
    Kind("removable-hole", "sum(i, ((x_i_1-1)**3-(x_i_1-1))/(x_i_1-1))", 1, ("fails", "fails")),
    # (x^3 - 4x^2 + 4x)/x = (x-2)^2 for x != 0: undefined at 0 (C1 fails); minimum at 2, in the domain: holds
    Kind("removable-away", "sum(i, (x_i_1**3 - 4*x_i_1**2 + 4*x_i_1)/x_i_1)", 1, ("fails", "holds")),
    # x^4 + y^4 - 4xy: critical points 0 (saddle), +-(1, 1) (minima, Hessian [[12, -4], [-4, 12]] > 0): holds
    Kind("quartic-saddle", "sum(i, x_i_1**4 + x_i_2**4 - 4*x_i_1*x_i_2)", 2, ("fails", "holds")),
    # x^3 + y^3 - 3xy -> -oo as x -> -oo: no global minimiser (C3 fails); cubic: C1 fails
    Kind("cubic-saddle", "sum(i, x_i_1**3 + x_i_2**3 - 3*x_i_1*x_i_2)", 2, ("fails", "fails")),
    # (|x - p|^2 - 4)^2: minimisers on the circle of radius 2 around p, none isolated (C3 fails); quartic: C1 fails
    Kind("ring", "sum(i, (norm2(x_i - p_i) - 4)**2)", 2, ("fails", "fails"), True),
    # r^2 + 5 e^(-r^2): minimum at r^2 = log 5 > 0, a circle (C3 fails); g(s) = s + 5e^-s, bounded curvature (C1 holds)
    Kind("ring-exp", "sum(i, norm2(x_i - p_i) + 5*exp(-norm2(x_i - p_i)))", 2, ("holds", "fails"), True),
    # the ring tilted by y/5: one strict global minimum at the bottom of the ring (C3 holds); C1 as ring-exp
    Kind("tilted-ring", "sum(i, norm2(x_i - p_i) + 5*exp(-norm2(x_i - p_i)) + (x_i_2 - p_i_2)/5)", 2,
         ("holds", "holds"), True),
    # (|x|^2 - 1)^2 in R^3: minimisers on the unit sphere (C3 fails); quartic (C1 fails)
    Kind("sphere", "sum(i, (norm2(x_i) - 1)**2)", 3, ("fails", "fails")),
    # 1 - cos x: minima 2 pi k, J'' = 1 at each (C3 holds, every one); |J''| <= 1 (C1 holds)
    Kind("one-minus-cos", "sum(i, 1 - cos(x_i_1))", 1, ("holds", "holds")),
    # sin(x^2): minima where x^2 = 3 pi / 2 + 2 pi k, J'' = 4x^2 > 0 (C3 holds); J'' = 2 cos x^2 - 4x^2 sin x^2 (C1 fails)
    Kind("sin-of-square", "sum(i, sin(x_i_1**2))", 1, ("fails", "holds")),
    # x^2 e^(x^2): unique minimum at 0 (C3 holds); J'' = (2 + 10x^2 + 4x^4) e^(x^2) unbounded (C1 fails)
    Kind("x2-exp-x2", "sum(i, x_i_1**2*exp(x_i_1**2))", 1, ("fails", "holds")),
    # (xy - 1)^2: minimisers on the hyperbola xy = 1 (C3 fails); quartic (C1 fails)
    Kind("hyperbola", "sum(i, (x_i_1*x_i_2 - 1)**2)", 2, ("fails", "fails")),
    # -e^(-|x - p|^2): unique minimum at p, Hessian 2I (C3 holds); bounded curvature (C1 holds)
    Kind("gaussian-well", "sum(i, -exp(-norm2(x_i - p_i)))", 2, ("holds", "holds"), True),
    # atan(x): J' = 1/(1+x^2) > 0, no minimiser (C3 fails); |J''| = 2|x|/(1+x^2)^2 <= 3 sqrt(3)/8 (C1 holds)
    Kind("arctangent", "sum(i, atan(x_i_1))", 1, ("holds", "fails")),
    # |x - p|^2 + max(p_1 - x_1, 0)^2: C^1, strictly convex, minimum at p (C3 holds); J'' jumps at x_1 = p_1 (C1 fails)
    Kind("kink-max", "sum(i, norm2(x_i - p_i) + max(p_i_1 - x_i_1, 0)**2)", 2, ("fails", "holds"), True),
    # |x - p|^2 + |x_2 - p_2|: the global minimiser p sits on the kink, where J is not differentiable, so it is no
    # equilibrium (C3 fails); not C^1 there (C1 fails)
    Kind("kink-abs", "sum(i, norm2(x_i - p_i) + abs(x_i_2 - p_i_2))", 2, ("fails", "fails"), True),
    # pseudo-Huber sqrt(1 + |x - p|^2): g(s) = sqrt(1 + s) increasing (C3 holds); bounded curvature (C1 holds)
    Kind("pseudo-huber", "sum(i, sqrt(1 + norm2(x_i - p_i)))", 2, ("holds", "holds"), True),
    # Cauchy loss log(1 + |x - p|^2) per robot (not convex, not coercive) plus squared offsets of pairs: J >= 0,
    # = 0 only where every log term is 0, i.e. x = p (log(1 + s) strictly increasing): one global minimiser,
    # Hessian 2I + the pairs' PSD part there: C3 holds; the Hessians of both are bounded: C1 holds
    Kind("cauchy-pairs", "sum(i, log(1 + norm2(x_i - p_i))) + sum(i<j, (x_i_1 - x_j_1 - (p_i_1 - p_j_1))**2)", 2,
         ("holds", "holds"), True),
    # pseudo-Huber plus a quartic in u = y_1 - y_2 (y = x_i - p_i): J >= N, = N only where every y = 0 (sqrt
    # strictly increasing), so one global minimiser, Hessian I there (C3 holds); along x_1_1 = m the quartic's
    # entry 12 m^2 grows while sqrt's Hessian stays <= 1 (C1 fails)
    Kind("huber-own-quartic", "sum(i, sqrt(1 + norm2(x_i - p_i)) + (x_i_1 - p_i_1 - (x_i_2 - p_i_2))**4)", 2,
         ("fails", "holds"), True),
    # log cosh per coordinate plus the same quartic: log cosh u >= 0, = 0 only at u = 0 (strictly convex), so
    # one global minimiser p, Hessian I there (C3 holds); the quartic's entry grows (C1 fails)
    Kind("logcosh-quartic",
         "sum(i, log(cosh(x_i_1 - p_i_1)) + log(cosh(x_i_2 - p_i_2)) + (x_i_1 - x_i_2 - p_i_1 + p_i_2)**4)", 2,
         ("fails", "holds"), True),
    # 3x + cos 3x: J' = 3 - 3 sin 3x >= 0 (zeros isolated), J -> -oo as x -> -oo: no minimiser (C3 fails);
    # |J''| = 9 |cos 3x| <= 9 (C1 holds)
    Kind("linear-cos", "sum(i, 3*x_i_1 + cos(3*x_i_1))", 1, ("holds", "fails")),
)

#: Issue 27's kinds at scale (N = 10 and 100, written with sums): those whose body is one function per robot,
#: decided through ``c3.templates-separable`` (C3 of one robot's part F, any C3 rule about F, lifted to every N).
AT_SCALE = tuple(k for k in ADVERSARIAL if "i<j" not in k.text)
AT_SCALE_NS = (10, 100)
#: (kind, N) whose C3 stays undecided at scale: a ring of exp and the hyperbola are decided at N = 10 by rules
#: on the expanded tree (flow invariance), and F's own reading misses them at N = 100 (the template body's
#: norm2 is read as separate squares, so no profile g(Q) of F is found).
AT_SCALE_UNDECIDED = {("ring-exp", 100), ("hyperbola", 100)}

#: Issue 27's schedules (a, c) with the truth of C4, each argued beside it (Bertrand / Cauchy condensation).
SCHEDULES = (
    # pi/5 ~ 0.628 <= 1: sum a = oo; 2 (0.628 - 0.16) = 0.937 <= 1: sum (a/c)^2 = oo
    ("1/(k//2+1)**(pi/5)", "0.26/(k//2+1)**0.16", "fails"),
    # pi/4 ~ 0.785: sum a = oo; 2 (0.785 - 0.16) = 1.25 > 1: converges
    ("1/(k//2+1)**(pi/4)", "0.26/(k//2+1)**0.16", "holds"),
    # floor(sqrt(j+1)) + 2 ~ j^(1/2): a ~ 1/j (sum = oo), (a/c)^2 ~ j^-1.68
    ("1/(floor(sqrt(k//2+1))+2)**2", "0.26/(k//2+1)**0.16", "holds"),
    # 3 + cos in [2, 4]: a between 2/j and 4/j
    ("(3 + cos(k//2))/(k//2+1)", "0.26/(k//2+1)**0.16", "holds"),
    # sum 1/(j log j (log log j)^2) < oo: sum a < oo
    ("1/((k//2+4)*log(k//2+4)*log(log(k//2+4))**2)", "0.26/(k//2+1)**0.16", "fails"),
    # sum 1/(j log j log log j) = oo; (a/c)^2 ~ 1/(j log log j)^2 converges
    ("1/((k//2+4)*log(k//2+4)*log(log(k//2+4)))", "1/log(k//2+4)", "holds"),
    # atan(j+1) in [pi/4, pi/2): a ~ 1/j
    ("atan(k//2+1)/(k//2+1)", "0.26/(k//2+1)**0.16", "holds"),
    # tanh(j+1) in [tanh 1, 1)
    ("tanh(k//2+1)/(k//2+2)", "0.26/(k//2+1)**0.16", "holds"),
    # atan(1/(j+1)) ~ 1/j
    ("atan(1/(k//2+1))", "0.26/(k//2+1)**0.16", "holds"),
    # geometric decay: sum a < oo
    ("0.9**(k//2)", "0.26/(k//2+1)**0.16", "fails"),
    # 1 + sin^4 j in [1, 2] (an even power of a bounded factor is >= 0): a between 1/j and 2/j, sum a = oo;
    # (a/c)^2 <= 4 j^-1.68 / 0.26^2 converges
    ("(1 + sin(k//2)**4)/(k//2+1)", "0.26/(k//2+1)**0.16", "holds"),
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


# ------------------------------------------------------------------ issue 26: bcast check at swarm size

#: The pairwise task's targets in the issue's timings: on a circle, 6 apart.
CIRCLE_SPACING = 6.0
HUBER = "sum(i, sqrt(1 + norm2(x_i - p_i)))"
FORMATION = "sum(i<j, norm2(x_i - x_j - (p_i - p_j))) + norm2(x_1 - p_1)"
UNANCHORED = "sum(i<j, norm2(x_i - x_j - (p_i - p_j)))"


class CheckRow(NamedTuple):
    """One timed ``bcast check`` of a structured task: what it must decide (None: must not hold) within ``seconds``."""

    name: str
    text: str
    N: int
    seconds: float
    expect: dict
    budget: float | None = None
    written_out: bool = False  # the text is :func:`written_out` of the targets (no --targets, no sums)


#: ``bcast bench``'s rows (p): the targets of issue 26, each a fresh ``bcast check --json`` process.
STRUCTURED_CHECKS = (
    CheckRow("pairwise", PAIRWISE, 50, 20.0, {"C1": "holds", "C3": "holds"}),
    CheckRow("pairwise", PAIRWISE, 100, 60.0, {"C1": "holds", "C3": "holds"}),
    CheckRow("pseudo-Huber", HUBER, 1000, 30.0, {"C1": "holds", "C3": "holds"}),
    CheckRow("formation", FORMATION, 200, 60.0, {"C1": "holds", "C3": "holds"}),
    CheckRow("formation without its anchor", UNANCHORED, 200, 60.0, {"C1": "holds", "C3": None}),
    CheckRow("pairwise", PAIRWISE, 100, 35.0, {}, budget=30.0),
    CheckRow("pairwise written out", PAIRWISE, 20, 60.0, {"C1": "holds", "C3": "holds"}, written_out=True),
)
#: Peak resident memory of each process (MiB).
CHECK_MEMORY_MIB = 2048


def check_command(row: CheckRow) -> list:
    """The ``bcast check`` command line of a row (``python -m bcast.cli``)."""
    import sys

    from bcast.theory.tasks.base import circle_targets

    points = np.round(circle_targets(row.N, CIRCLE_SPACING), 6)  # six decimals, as a user types them
    if row.written_out:
        command = [sys.executable, "-m", "bcast.cli", "check", "--task-expr", written_out(points), "--N",
                   str(row.N), "--n", "2", "--json"]
    else:
        targets = ";".join(",".join(f"{v:.6f}" for v in point) for point in points)
        command = [sys.executable, "-m", "bcast.cli", "check", "--task-expr", row.text, "--N", str(row.N), "--n",
                   "2", "--targets", targets, "--json"]
    return command + (["--budget", repr(row.budget)] if row.budget is not None else [])


def time_check(row: CheckRow) -> dict:
    """One fresh process of the row: wall seconds, its own peak memory (MiB) and the verdicts of C1 and C3."""
    import json
    import subprocess
    import tempfile

    from bcast.theory.peak_memory import run_own_peak

    with tempfile.TemporaryFile() as out:
        start = time.perf_counter()
        returncode, peak = run_own_peak(check_command(row), stdout=out, stderr=subprocess.DEVNULL)
        seconds = time.perf_counter() - start
        out.seek(0)
        text = out.read().decode()
    try:
        conditions = json.loads(text)["conditions"]
        verdicts = {name: conditions[name]["verdict"] for name in ("C1", "C3")}
    except (ValueError, KeyError, TypeError):
        verdicts = {"C1": "error", "C3": "error"}
    return {"seconds": seconds, "peak_MiB": peak, "verdicts": verdicts, "exit": returncode}


def _meets(row: CheckRow, measured: dict) -> bool:
    verdicts = measured["verdicts"]
    decided = all(verdicts.get(name) == want if want is not None else verdicts.get(name) not in ("holds", "error")
                  for name, want in row.expect.items())
    return measured["seconds"] <= row.seconds and measured["peak_MiB"] <= CHECK_MEMORY_MIB and decided \
        and measured["exit"] == 0


def structured_check_bench(repeats: int = 1, quick: bool = False, rows=STRUCTURED_CHECKS) -> list:
    """The measurements behind ``bcast bench``'s rows (p): each row's median time of ``repeats`` processes
    (``quick``: a tenth of the robots, not judged)."""
    import statistics

    if quick:
        rows = tuple(row._replace(N=max(2, row.N // 10)) for row in rows)
    out = []
    for row in rows:
        runs = [time_check(row) for _ in range(repeats)]
        runs.sort(key=lambda r: r["seconds"])
        median = runs[len(runs) // 2]
        entry = {"name": row.name, "text": row.text, "N": row.N, "budget": row.budget, "expect": row.expect,
                 "target_s": row.seconds, **median, "seconds": statistics.median(r["seconds"] for r in runs),
                 "peak_MiB": max(r["peak_MiB"] for r in runs)}
        entry["meets"] = _meets(row, entry)
        out.append(entry)
    return out


def structured_check_rows(results: dict) -> list:
    """The bench table's rows for ``results["check_structured"]`` (none if absent)."""
    entries = results.get("check_structured")
    if not entries:
        return []
    judged = results.get("judged", not results.get("quick"))
    rows = []
    for entry in entries:
        mark = ("meets" if entry["meets"] else "MISSES") if judged else "(quick: not judged)"
        budget = f" --budget {entry['budget']:g}" if entry.get("budget") is not None else ""
        verdicts = ", ".join(f"{name} {v}" for name, v in entry["verdicts"].items())
        want = ", ".join(f"{name} {v or 'not holds'}" for name, v in entry["expect"].items()) or "ends in time"
        rows.append((f"(p) bcast check {entry['name']} N={entry['N']}{budget}",
                     f"{entry['seconds']:.2f} s, {entry['peak_MiB']:.0f} MiB; {verdicts}",
                     f"<= {entry['target_s']:g} s, <= {CHECK_MEMORY_MIB} MiB; {want}", mark))
    return rows
