"""Theorem 1's conditions C1-C5, each checked to a three-valued verdict.

- C1: J is twice continuously differentiable and its Hessian is bounded,
  ``|nabla^2 J(x)| <= omega_0`` for all x.  Checked as printed ("for all x"), on
  R^{nN} or on a user box.  ``omega_0`` is reported as an upper bound on the
  spectral norm ``||nabla^2 J(x)||_2`` (for a symmetric matrix the spectral norm
  is at most the maximum absolute row sum, which is what a bound on the entries
  gives).
- C2: ``||x(k)|| < inf`` for all k -- a property of the closed loop, not of J;
  simulation evidence can only refute it.
- C3: x* is an asymptotically stable equilibrium of the gradient flow
  ``z' = -nabla J(z)``.  The paper's sufficient condition ("the Hessian must be
  nonsingular at each x with nabla J(x) = 0") is reported as a sub-check.
- C4, C5: :mod:`bcast.theory.conditions_gains`.

Verdicts (CONTRIBUTING.md): ``holds`` only with a proof (exact symbolic fact,
rigorous interval bound, exhaustive argument); samples alone give ``unknown``;
a counterexample found -- even by sampling -- gives ``fails`` with a witness.
"""
from __future__ import annotations

import math
import time
from fractions import Fraction

import numpy as np
import sympy

from bcast.errors import InputError
from bcast.theory import codegen
from bcast.theory.intervals import IntervalProgram, Unresolved, interval_bounds, interval_number, upper_float
from bcast.theory.verdicts import CheckResult, combine
from bcast.theory.conditions_gains import check_c4, check_c5  # the public path: bcast.theory.conditions

__all__ = [
    "CheckResult",
    "combine",
    "check_c1",
    "check_c2",
    "check_c3",
    "check_c4",
    "check_c5",
    "check_all",
    "normalise_box",
    "c2_evidence_from_simulation",
]

# Functions whose kinks/jumps make C^2 doubtful (checked away from the kinks on a box only).
_NONSMOOTH = (
    sympy.Abs,
    sympy.sign,
    sympy.floor,
    sympy.ceiling,
    sympy.Heaviside,
    sympy.DiracDelta,
    sympy.Piecewise,
    sympy.Max,
    sympy.Min,
)
# Functions that are C^infinity on all of R.
_ENTIRE = (sympy.exp, sympy.sin, sympy.cos, sympy.atan, sympy.tanh)

_SEED = 20240501  # fixed: every sampled search is deterministic
_GROWTH_RATIO = 3.0  # a Hessian "grows" when it gains at least this factor per decade of t
_FD_REL_STEP = 1e-3  # central-difference step, relative to the distance t to the singular set
_C3_TIME_BUDGET = 20.0  # seconds: safety cap on the numerical search (normally never reached)
_MAX_ITERATIONS = 300  # BFGS iterations per start of the search for minimisers
_STATIONARY = 1e-4  # |grad of the scaled objective| * max(1, |x|) below which a local minimiser counts as found


# ----------------------------------------------------------------------------- helpers


def _sub(name, verdict, method, detail, witness=None, data=None) -> CheckResult:
    return CheckResult(name=name, verdict=verdict, method=method, detail=detail, witness=witness, data=data)


def _floats(values) -> list:
    return [float(v) for v in np.ravel(values)]


def _fmt(value: float) -> str:
    return f"{value:.6g}"


def _point_text(task, point) -> str:
    """A flat state as 'x_1=(..), x_2=(..)' (robot-major)."""
    x = np.asarray(point, dtype=float).reshape(task.N, task.n)
    return ", ".join(f"x_{i + 1}=(" + ", ".join(_fmt(v) for v in row) + ")" for i, row in enumerate(x))


def _is_polynomial(expr, symbols) -> bool:
    return bool(expr.is_polynomial(*symbols))


def normalise_box(box, m: int):
    """``None`` or ``(lower, upper)`` float arrays of length ``m``.

    ``box`` is ``"LO,HI"``, a pair of scalars (the same interval for every
    coordinate) or a pair ``(lower, upper)`` of length-``m`` sequences
    (robot-major).  Bad boxes raise InputError.
    """
    if box is None:
        return None
    if isinstance(box, str):
        parts = box.split(",")
        if len(parts) != 2:
            raise InputError(f"box must be LO,HI, got {box!r}")
        box = parts
    try:
        lower, upper = box
        lower = np.array(lower, dtype=float)
        upper = np.array(upper, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"box must be LO,HI or a pair (lower, upper), got {box!r}") from None
    lower = np.broadcast_to(lower, (m,)).copy() if lower.ndim == 0 else lower
    upper = np.broadcast_to(upper, (m,)).copy() if upper.ndim == 0 else upper
    if lower.shape != (m,) or upper.shape != (m,):
        raise InputError(f"box bounds must be scalars or have length N*n = {m}")
    if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
        raise InputError("box bounds must be finite numbers")
    if np.any(lower >= upper):
        raise InputError("box needs LO < HI in every coordinate")
    return lower, upper


def _in_box(point, box) -> bool:
    return box is None or bool(np.all(point >= box[0]) and np.all(point <= box[1]))


def _domain_text(box) -> str:
    if box is None:
        return "R^{nN}"
    lo, hi = box
    if np.all(lo == lo[0]) and np.all(hi == hi[0]):
        return f"the box [{_fmt(lo[0])}, {_fmt(hi[0])}]^{lo.size}"
    return "the given box"



# ----------------------------------------------------------------------------- Hessians


def _exact_upper(value) -> Fraction:
    """An exact rational >= |value|: floats as they are, sympy rationals exactly, other constants by intervals."""
    if isinstance(value, (float, int, np.floating, np.integer)):
        return Fraction(abs(float(value)))
    value = abs(value)
    if value.is_Rational:
        return Fraction(int(value.p), int(value.q))
    return Fraction(upper_float(interval_number(value)))


def _row_sum_bound(entry_bounds: dict, m: int) -> float:
    """max_r sum_c |H_rc| from bounds on the upper triangle (>= the spectral norm of symmetric H).

    Summed exactly and rounded up to a float, so the reported omega_0 is a true bound.
    """
    rows = [Fraction(0)] * m
    for (r, c), bound in entry_bounds.items():
        bound = _exact_upper(bound)
        rows[r] += bound
        if c != r:
            rows[c] += bound
    best = max(rows, default=Fraction(0))
    value = float(best)
    return math.nextafter(value, math.inf) if Fraction(value) < best else value


def _fd_hessian_max(task, points) -> np.ndarray:
    """max |entry| of the Hessian at each point (P, m), by central differences of the gradient.

    The step is ``_FD_REL_STEP`` times the point's ``scale`` column (distance to the
    feature being probed), so the difference resolves the local curvature.
    """
    points, steps = points
    P, m = points.shape
    eye = np.eye(m)
    plus = points[:, None, :] + steps[:, None, None] * eye
    minus = points[:, None, :] - steps[:, None, None] * eye
    X = np.concatenate([plus, minus], axis=1).reshape(P, 2 * m, task.N, task.n)
    with np.errstate(all="ignore"):
        G = np.asarray(task.gradient(X), dtype=float).reshape(P, 2, m, m)
        H = (G[:, 0] - G[:, 1]) / (2 * steps[:, None, None])
        H = 0.5 * (H + np.swapaxes(H, 1, 2))
        return np.abs(H).max(axis=(1, 2))


def _grows(values) -> bool:
    """Each value at least ``_GROWTH_RATIO`` times the previous (inf counts as growth, nan never)."""
    values = np.asarray(values, dtype=float)
    if np.any(np.isnan(values)) or not np.isfinite(values[0]) or values[0] <= 0:
        return False
    for a, b in zip(values[:-1], values[1:]):
        if b == np.inf:
            continue
        if not (np.isfinite(a) and b >= _GROWTH_RATIO * a):
            return False
    return True


# ----------------------------------------------------------------------------- singular sets


def _singular_bases(expr, symbols) -> list:
    """[(u, kind)]: expressions u whose zero set is singular for J.

    ``pole``: u is the base of a negative power (J or a derivative blows up at u = 0);
    ``branch``: u is the base of a fractional power or a log argument (not smooth at
    u = 0, undefined below).  Poles first, small bases first.
    """
    wanted = set(symbols)
    found = {}
    for power in expr.atoms(sympy.Pow):
        base, exponent = power.base, power.exp
        if not (base.free_symbols & wanted):
            if exponent.free_symbols & wanted and not (base.is_number and base.is_positive):
                found.setdefault(base, "branch")
            continue
        if exponent.is_Integer and exponent >= 0:
            continue
        kind = "pole" if (exponent.is_number and exponent.is_negative) else "branch"
        if found.get(base) != "pole":
            found[base] = kind
    for function in expr.atoms(sympy.log):
        found.setdefault(function.args[0], "branch")
    for function in expr.atoms(sympy.tan):
        found.setdefault(sympy.cos(function.args[0]), "pole")
    return sorted(found.items(), key=lambda item: (item[1] != "pole", sympy.count_ops(item[0]), sympy.sstr(item[0])))


def _linear_parts(u, symbols):
    """The linear forms L_k if u = sum_k c_k L_k^(e_k) with c_k > 0 and even e_k (or u = L^e); else None."""
    terms = sympy.Add.make_args(u)
    parts = []
    for term in terms:
        coeff, rest = term.as_coeff_Mul()
        if coeff <= 0 and len(terms) > 1:
            return None
        base, exponent = rest.as_base_exp()
        if not (exponent.is_Integer and exponent > 0):
            return None
        if len(terms) > 1 and exponent % 2:
            return None
        if not (base.free_symbols and base.is_polynomial(*symbols)):
            return None
        if sympy.Poly(base, *symbols).total_degree() != 1:
            return None
        parts.append(base)
    return parts


def _zero_point(u, symbols, reference, box):
    """A point where u = 0 near ``reference`` (and inside ``box``), or None.

    Returns ``(point, exact)``; ``exact`` when the point has rational coordinates
    with u = 0 exactly.
    """
    index = {s: k for k, s in enumerate(symbols)}
    used = sorted(u.free_symbols & set(symbols), key=lambda s: index[s])
    exact_ref = {s: sympy.Rational(repr(float(reference[index[s]]))) for s in used}
    point = np.array(reference, dtype=float)
    parts = _linear_parts(u, symbols)
    if parts is not None:
        solutions = sympy.linsolve(parts, used)
        if not solutions:
            return None
        (solution,) = list(solutions)[:1]
        free = set().union(*[v.free_symbols for v in solution]) if solution else set()
        values = {s: v.xreplace({f: exact_ref[f] for f in free}) for s, v in zip(used, solution)}
        if u.xreplace(values) != 0:
            return None
        for s, v in values.items():
            point[index[s]] = float(v)
        return (point, True) if _in_box(point, box) else None
    if not u.is_polynomial(*used) or not used:
        return None
    # One variable free, the others at the reference: real roots of a univariate polynomial.
    variable = min(used, key=lambda s: (sympy.degree(u, s), index[s]))
    univariate = u.xreplace({s: exact_ref[s] for s in used if s != variable})
    poly = sympy.Poly(univariate, variable)
    if poly.degree() < 1:
        return None
    roots = [complex(r) for r in poly.nroots(n=20)]
    real = sorted((r.real for r in roots if abs(r.imag) < 1e-12), key=lambda r: abs(r - point[index[variable]]))
    for root in real:
        candidate = point.copy()
        candidate[index[variable]] = root
        if _in_box(candidate, box):
            return candidate, False
    return None


def _approach(task, x_s, box, rng, ts):
    """Points x_s + t d (t in ts) inside the box, with d a unit direction; or None."""
    m = x_s.size
    for _ in range(8):
        d = rng.standard_normal(m)
        if box is not None:
            centre = (box[0] + box[1]) / 2
            d = np.abs(d) * np.where(centre >= x_s, 1.0, -1.0)
        d /= np.linalg.norm(d)
        points = x_s + ts[:, None] * d
        if all(_in_box(p, box) for p in points):
            return points, d
    return None


def _singularity_witness(task, u, kind, box, rng):
    """A verified blow-up of the Hessian approaching {u = 0}, as a witness dict, or None."""
    symbols = task.symbols
    reference = np.asarray(task.x0, float).ravel()
    if box is not None:
        reference = np.clip(reference, box[0], box[1])
    found = _zero_point(u, symbols, reference, box)
    if found is None:
        return None
    x_s, exact = found
    scale = max(1.0, float(np.max(np.abs(x_s))))
    ts = scale * 10.0 ** -np.arange(2, 6)
    approach = _approach(task, x_s, box, rng, ts)
    if approach is None:
        return None
    points, d = approach
    with np.errstate(all="ignore"):
        costs = np.asarray(task.cost(points.reshape(-1, task.N, task.n)), dtype=float)
        cost_at = float(np.asarray(task.cost(x_s.reshape(task.N, task.n))))
    hmax = _fd_hessian_max(task, (points, ts * _FD_REL_STEP))
    witness = {
        "kind": "singularity",
        "singular_set": f"{sympy.sstr(u)} = 0",
        "singular_point": _floats(x_s),
        "singular_point_exact": exact,
        "J_at_singular_point": cost_at if math.isfinite(cost_at) else str(cost_at),
        "direction": _floats(d),
        "t": _floats(ts),
        "points": [_floats(p) for p in points],
        "J": _floats(costs),
        "hessian_max_abs_entry": _floats(hmax),
        "hessian_method": "central differences of the compiled gradient, step 1e-3 t",
    }
    if np.any(np.isnan(costs)):
        witness["kind"] = "undefined"
        return witness
    if np.all(np.isfinite(costs)) and _grows(hmax):
        return witness
    return None


def _infinity_witness(task, rng):
    """Hessian growth along t v, t = 10, 100, 1000 (scaled by |x0|), as a witness dict, or None."""
    m = task.N * task.n
    scale = max(1.0, float(np.max(np.abs(task.x0))))
    ts = np.array([10.0, 100.0, 1000.0])
    for k in range(6):  # three directions, each both ways
        if k % 2 == 0:
            v = rng.standard_normal(m)
            v /= np.linalg.norm(v)
        else:
            v = -v
        points = scale * ts[:, None] * v
        steps = 1e-6 * scale * ts
        hmax = _fd_hessian_max(task, (points, steps))
        if _grows(hmax):
            return {
                "kind": "growth at infinity",
                "direction": _floats(v),
                "t": _floats(scale * ts),
                "points": [_floats(p) for p in points],
                "hessian_max_abs_entry": _floats(hmax),
                "hessian_method": "central differences of the compiled gradient, step 1e-6 |x|",
            }
    return None


# ----------------------------------------------------------------------------- C1


def _c1_reading() -> str:
    return "checked as printed: |nabla^2 J(x)| <= omega_0 for all x of the domain"


def _c1_result(checks, detail, witness=None, omega_0=None, norm=None, domain="R^{nN}") -> CheckResult:
    verdict = combine("C1", checks).verdict
    data = {"domain": domain, "reading": _c1_reading()}
    if omega_0 is not None:
        data["omega_0"] = omega_0
        data["omega_0_norm"] = norm
    method = "; ".join(dict.fromkeys(c.method for c in checks))
    return CheckResult("C1", verdict, method, detail, checks=checks, witness=witness, data=data)


def _polynomial_witness(entry, symbols, r, c):
    """Exact values of a nonconstant polynomial Hessian entry at t v, t = 10, 100, 1000."""
    used = sorted(entry.free_symbols, key=symbols.index)
    poly = sympy.Poly(entry, *used)
    degree = poly.total_degree()
    top = sympy.Add(*[coef * sympy.Mul(*[s**e for s, e in zip(used, monom)])
                      for monom, coef in poly.terms() if sum(monom) == degree])
    rng = np.random.default_rng(_SEED)
    candidates = [np.ones(len(symbols), dtype=int)]
    candidates += [rng.integers(-3, 4, len(symbols)) for _ in range(20)]
    for v in candidates:
        values = {s: sympy.Integer(int(v[symbols.index(s)])) for s in used}
        if top.xreplace(values) != 0:
            break
    else:  # pragma: no cover - a nonzero polynomial vanishes on few integer points
        return None
    ts = (10, 100, 1000)
    points, entries = [], []
    for t in ts:
        point = {s: sympy.Integer(int(t * v[symbols.index(s)])) for s in used}
        entries.append(entry.xreplace(point))
        points.append([float(t * vi) for vi in v])
    return {
        "kind": "polynomial growth",
        "entry": [r + 1, c + 1],
        "entry_expr": sympy.sstr(entry),
        "degree": degree,
        "direction": [int(vi) for vi in v],
        "t": list(ts),
        "points": points,
        "hessian_entry": [float(e) for e in entries],
        "exact": True,
    }


def _c1_polynomial(task, box) -> CheckResult:
    symbols, m = task.symbols, task.N * task.n
    smooth = _sub("twice_differentiable", "holds", "exact: polynomial", "J is a polynomial, hence C^infinity")
    entries = task.symbolic_hessian
    if all(e.is_number for e in entries.values()):
        diagonal = all(r == c for r, c in entries)
        if diagonal:
            omega_0 = max((_row_sum_bound({key: e}, m) for key, e in entries.items()), default=0.0)
            norm = "spectral norm (exact: the Hessian is constant and diagonal; rounded up to a float)"
        else:
            omega_0 = _row_sum_bound(entries, m)
            norm = "spectral norm, bounded by the exact max absolute row sum of the constant Hessian"
        bounded = _sub(
            "hessian_bounded",
            "holds",
            "exact: constant Hessian",
            f"the Hessian is constant; ||nabla^2 J||_2 <= omega_0 = {_fmt(omega_0)} everywhere",
            data={"omega_0": omega_0},
        )
        return _c1_result((smooth, bounded), f"J is a polynomial with constant Hessian: omega_0 = {_fmt(omega_0)} "
                          f"({norm})", omega_0=omega_0, norm=norm, domain=_domain_text(box))
    if box is None:
        (r, c), entry = next((k, e) for k, e in sorted(entries.items()) if not e.is_number)
        witness = _polynomial_witness(entry, list(symbols), r, c)
        detail = (f"Hessian entry ({r + 1},{c + 1}) = {sympy.sstr(entry)[:80]} is a nonconstant polynomial, "
                  f"unbounded on R^{{nN}}; exact values along t v: "
                  + ", ".join(_fmt(v) for v in witness["hessian_entry"]))
        bounded = _sub("hessian_bounded", "fails", "exact: nonconstant polynomial Hessian entry", detail,
                       witness=witness)
        return _c1_result((smooth, bounded), "no omega_0 exists on R^{nN}: " + detail, witness=witness)
    keys = sorted(entries)
    program = IntervalProgram([entries[k] for k in keys], symbols)
    bounds, boxes, unresolved = interval_bounds(program, box[0], box[1])
    if bounds is None:
        detail = f"interval enclosure of the polynomial Hessian not finite on {_domain_text(box)} ({unresolved[2]})"
        bounded = _sub("hessian_bounded", "unknown", "interval arithmetic (mpmath.iv)", detail)
        return _c1_result((smooth, bounded), detail, domain=_domain_text(box))
    omega_0 = _row_sum_bound(dict(zip(keys, bounds)), m)
    norm = "spectral norm, bounded by the max absolute row sum of interval bounds on the entries"
    bounded = _sub(
        "hessian_bounded",
        "holds",
        "rigorous interval arithmetic (mpmath.iv) on the symbolic Hessian",
        f"on {_domain_text(box)}: ||nabla^2 J||_2 <= omega_0 = {_fmt(omega_0)}",
        data={"omega_0": omega_0, "boxes": boxes},
    )
    return _c1_result((smooth, bounded), f"polynomial on a compact box: omega_0 = {_fmt(omega_0)} ({norm})",
                      omega_0=omega_0, norm=norm, domain=_domain_text(box))


def _nonsmooth_names(expr) -> list:
    return sorted({type(a).__name__ for a in expr.atoms(*_NONSMOOTH)})


def _only_entire(expr) -> bool:
    functions = expr.atoms(sympy.Function)
    return all(isinstance(f, _ENTIRE) for f in functions)


def _singular_search(task, bases, box, rng):
    """Verified singular witnesses, at most one per kind (pole, branch)."""
    witnesses = {}
    for u, kind in bases[:40]:
        if kind in witnesses:
            continue
        witness = _singularity_witness(task, u, kind, box, rng)
        if witness is not None:
            witnesses[kind] = witness
        if len(witnesses) == 2:
            break
    return list(witnesses.values())


def _witness_text(task, witness) -> str:
    if witness["kind"] == "undefined":
        where = _point_text(task, witness["points"][0])
        return f"J is not real-valued next to {witness['singular_set']} (NaN at {where})"
    if witness["kind"] == "growth at infinity":
        return ("Hessian max |entry| grows along t v: "
                + ", ".join(_fmt(h) for h in witness["hessian_max_abs_entry"]) + f" at |x| = "
                + ", ".join(_fmt(t) for t in witness["t"]))
    value = witness["J_at_singular_point"]
    value = value if isinstance(value, str) else _fmt(value)
    return (f"at {witness['singular_set']} (e.g. {_point_text(task, witness['singular_point'])}, J = {value}) "
            "the Hessian blows up: max |entry| = " + ", ".join(_fmt(h) for h in witness["hessian_max_abs_entry"])
            + " at distance t = " + ", ".join(_fmt(t) for t in witness["t"]))


def _c1_general(task, box) -> CheckResult:
    expr, symbols = task.expr, task.symbols
    rng = np.random.default_rng(_SEED)
    bases = _singular_bases(expr, symbols)
    nonsmooth = _nonsmooth_names(expr)
    domain = _domain_text(box)
    singular = _singular_search(task, bases, box, rng)
    if singular:
        smooth = _sub(
            "twice_differentiable",
            "fails",
            "singular set from the expression structure, blow-up verified along a sequence",
            "; ".join(_witness_text(task, w) for w in singular),
            witness={"sequences": singular},
        )
        bounded = _sub(
            "hessian_bounded",
            "fails",
            "Hessian along a sequence approaching the singular set",
            f"no omega_0 on {domain}: " + _witness_text(task, singular[0]),
            witness=singular[0],
        )
        checks = [smooth, bounded]
        if box is None:
            far = _infinity_witness(task, rng)
            if far is not None:
                checks.append(_sub("hessian_bounded_at_infinity", "fails", "Hessian along t v, t -> infinity",
                                   _witness_text(task, far), witness=far))
        return _c1_result(tuple(checks), f"J is not C^2 with bounded Hessian on {domain}: "
                          + _witness_text(task, singular[0]), witness=singular[0], domain=domain)
    if box is not None:
        return _c1_box(task, box)
    if not bases and not nonsmooth and _only_entire(expr):
        smooth = _sub("twice_differentiable", "holds", "exact: expression structure",
                      "J is a composition of C^infinity functions (polynomials, exp, sin, cos, atan, tanh)")
    else:
        what = [f"{len(bases)} singular base(s) such as {sympy.sstr(bases[0][0])[:60]} = 0" if bases else ""]
        what += [f"non-smooth functions {', '.join(nonsmooth)}" if nonsmooth else ""]
        smooth = _sub("twice_differentiable", "unknown", "expression structure",
                      "C^2 in doubt: " + "; ".join(w for w in what if w) + "; no singular point located")
    if smooth.verdict == "holds":
        whole = _interval_on_whole_space(task)
        if whole is not None:
            omega_0, method = whole
            norm = "spectral norm, bounded by the max absolute row sum of interval bounds on the entries"
            bounded = _sub("hessian_bounded", "holds", method,
                           f"on R^{{nN}}: ||nabla^2 J||_2 <= omega_0 = {_fmt(omega_0)}", data={"omega_0": omega_0})
            return _c1_result((smooth, bounded), f"J is C^infinity with omega_0 = {_fmt(omega_0)} on R^{{nN}} "
                              f"({norm})", omega_0=omega_0, norm=norm)
    far = _infinity_witness(task, rng)
    if far is not None:
        bounded = _sub("hessian_bounded", "fails", "Hessian along t v, t -> infinity (sampled)",
                       "no omega_0 on R^{nN}: " + _witness_text(task, far), witness=far)
        return _c1_result((smooth, bounded), bounded.detail, witness=far)
    bounded = _sub("hessian_bounded", "unknown", "sampled growth along 6 directions",
                   "no Hessian growth found along 6 sampled directions to |x| ~ 1000 |x0|; boundedness on R^{nN} "
                   "not proven (give --box for a rigorous interval bound)")
    return _c1_result((smooth, bounded), bounded.detail)


def _interval_on_whole_space(task, max_ops=400):
    """(omega_0, method) from one interval evaluation of the Hessian on [-inf, inf]^{nN}, or None."""
    expr, symbols, m = task.expr, task.symbols, task.N * task.n
    if sympy.count_ops(expr) > max_ops:
        return None
    hessian = task.symbolic_hessian
    keys = sorted(hessian)
    program = IntervalProgram([hessian[k] for k in keys], symbols)
    try:
        values = program(np.full(m, -np.inf), np.full(m, np.inf))
    except Unresolved:
        return None
    bounds = [upper_float(v) for v in values]
    return _row_sum_bound(dict(zip(keys, bounds)), m), "rigorous interval arithmetic (mpmath.iv) on R^{nN}"


def _c1_box(task, box) -> CheckResult:
    expr, symbols, m = task.expr, task.symbols, task.N * task.n
    domain = _domain_text(box)
    gradient, hessian = task.symbolic_gradient, task.symbolic_hessian
    keys = sorted(hessian)
    program = IntervalProgram([expr, *gradient, *[hessian[k] for k in keys]], symbols)
    bounds, boxes, unresolved = interval_bounds(program, box[0], box[1])
    method = "rigorous interval arithmetic (mpmath.iv) on the symbolic J, gradient and Hessian, bisection"
    if bounds is not None:
        omega_0 = _row_sum_bound(dict(zip(keys, bounds[1 + m:])), m)
        norm = "spectral norm, bounded by the max absolute row sum of interval bounds on the entries"
        smooth = _sub("twice_differentiable", "holds", method,
                      f"every operation of J, its gradient and Hessian stays inside its smooth domain on {domain} "
                      f"({boxes} sub-boxes)")
        bounded = _sub("hessian_bounded", "holds", method,
                       f"on {domain}: ||nabla^2 J||_2 <= omega_0 = {_fmt(omega_0)}", data={"omega_0": omega_0})
        return _c1_result((smooth, bounded), f"on {domain}: J is C^2 with omega_0 = {_fmt(omega_0)} ({norm})",
                          omega_0=omega_0, norm=norm, domain=domain)
    lo, hi, reason = unresolved
    detail = (f"interval enclosure not resolved after {boxes} sub-boxes ({reason}) near "
              f"[{_fmt(float(lo.min()))}, {_fmt(float(hi.max()))}]; no singular point located in the box")
    checks = (_sub("twice_differentiable", "unknown", method, detail),
              _sub("hessian_bounded", "unknown", method, detail))
    return _c1_result(checks, detail, domain=domain)


def check_c1(task, box=None) -> CheckResult:
    """C1: J is C^2 with |nabla^2 J(x)| <= omega_0 for all x (on R^{nN}, or on ``box``).

    ``box``: None (R^{nN}), ``"LO,HI"``, ``(lo, hi)`` for every coordinate, or
    ``(lower, upper)`` arrays of length N*n.  ``omega_0`` (in ``data``) bounds the
    spectral norm of the Hessian.

    Methods: a constant Hessian is exact; a polynomial Hessian of positive degree
    is unbounded on R^{nN} (exact witness along t v) and bounded on a box (interval
    arithmetic); otherwise singular sets are read from the expression (bases of
    negative/fractional powers, log arguments) and a blow-up of the Hessian is
    verified along a sequence approaching them; on a box, interval arithmetic
    (mpmath.iv) over a bisection of the box gives a rigorous omega_0.
    """
    m = task.N * task.n
    box = normalise_box(box, m)
    if _is_polynomial(task.expr, task.symbols):
        return _c1_polynomial(task, box)
    return _c1_general(task, box)


# ----------------------------------------------------------------------------- C2


def c2_evidence_from_simulation(result) -> dict:
    """The C2 evidence dict from a ``bcast.sim.result.SimulationResult``."""
    config = dict(result.config or {})
    diverged = [bool(v) for v in np.asarray(result.diverged).ravel()]
    steps = [int(v) for v in np.asarray(result.divergence_step).ravel()]
    evidence = {
        "controller": config.get("controller"),
        "runs": int(config.get("runs", len(diverged))),
        "iters": config.get("iters"),
        "seed": config.get("seed"),
        "diverged": diverged,
        "divergence_step": steps,
        "bound": config.get("bound"),
    }
    arrays = [np.asarray(result.final_positions, dtype=float)]
    if result.positions is not None:
        arrays.append(np.asarray(result.positions, dtype=float))
    finite = [np.abs(a[np.isfinite(a)]) for a in arrays]
    finite = [a for a in finite if a.size]
    evidence["max_abs_state"] = float(max(a.max() for a in finite)) if finite else None
    evidence["max_abs_state_over"] = "over all recorded steps" if result.positions is not None \
        else "over final positions only"
    return evidence


def check_c2(task, evidence=None) -> CheckResult:
    """C2: ||x(k)|| < inf for all k -- a closed-loop property, never proven by J alone or by samples.

    ``evidence`` (see :func:`c2_evidence_from_simulation`): a diverged run gives
    ``fails`` with the run and step as witness; otherwise ``unknown`` saying what
    was sampled.
    """
    if evidence is None:
        return CheckResult(
            "C2", "unknown", "not decidable from J",
            "C2 (||x(k)|| < inf for all k) is a property of the closed-loop trajectories, not of J alone; "
            "no simulation evidence given (bcast check --c2-controller ...)",
        )
    try:
        diverged = np.asarray(evidence["diverged"], dtype=bool).ravel()
        steps = np.asarray(evidence.get("divergence_step", [-1] * diverged.size), dtype=int).ravel()
    except (KeyError, TypeError, ValueError):
        raise InputError("C2 evidence needs 'diverged' (list of bool) and 'divergence_step'") from None
    runs = int(evidence.get("runs", diverged.size))
    iters = evidence.get("iters")
    controller = evidence.get("controller")
    method = f"simulation ({controller} controller, {runs} runs of {iters} steps)"
    data = {key: evidence.get(key) for key in ("controller", "runs", "iters", "seed", "max_abs_state",
                                               "max_abs_state_over")}
    if diverged.any():
        r = int(np.flatnonzero(diverged)[0])
        k = int(steps[r]) if r < steps.size else -1
        witness = {"run": r, "step": k, "controller": controller, "seed": evidence.get("seed"),
                   "iters": iters, "bound": evidence.get("bound"), "diverged_runs": int(diverged.sum())}
        detail = f"run {r} diverged at step {k} ({int(diverged.sum())} of {runs} runs diverged)"
        return CheckResult("C2", "fails", method, detail, witness=witness, data=data)
    biggest = evidence.get("max_abs_state")
    over = evidence.get("max_abs_state_over")
    detail = (f"bounded in {runs} runs of {iters} steps (max |x| = "
              f"{_fmt(biggest) if biggest is not None else 'n/a'}{', ' + over if over else ''}); "
              "samples cannot prove C2 for all k")
    return CheckResult("C2", "unknown", method, detail, data=data)


# ----------------------------------------------------------------------------- C3


def _exact_eigen_summary(matrix: sympy.Matrix):
    """(eigenvalues as floats, positive_definite, singular, exact) for a constant symmetric matrix."""
    m = matrix.shape[0]
    if matrix.is_diagonal():
        diag = [matrix[k, k] for k in range(m)]
        return [float(d) for d in diag], all(d > 0 for d in diag), any(d == 0 for d in diag), True
    numeric = np.linalg.eigvalsh(np.array(matrix.evalf(), dtype=float))
    if m <= 12:
        singular = matrix.det() == 0
        pd = bool(matrix.is_positive_definite)
        return [float(v) for v in numeric], pd, singular, True
    return [float(v) for v in numeric], bool(numeric.min() > 0), False, False


def _critical_points_exact(task):
    """Exact real critical points of a polynomial J: (points, continuum_witness) or None (not attempted)."""
    expr, symbols = task.expr, list(task.symbols)
    gradient = list(task.symbolic_gradient)
    degrees = [sympy.Poly(g, *symbols).total_degree() if g != 0 else 0 for g in gradient]
    if max(degrees, default=0) <= 1:
        solutions = sympy.linsolve(gradient, symbols)
        solutions = list(solutions)
        if not solutions:
            return [], None
        (solution,) = solutions
        free = sorted(set().union(*[v.free_symbols for v in solution]), key=str)
        if free:
            a = [v.xreplace({f: 0 for f in free}) for v in solution]
            b = [v.xreplace({f: 1 for f in free}) for v in solution]
            return [a], {"critical_set": [sympy.sstr(v) for v in solution], "free": [str(f) for f in free],
                         "point_a": [float(v) for v in a], "point_b": [float(v) for v in b]}
        return [list(solution)], None
    if len(symbols) == 1:  # univariate: exact real roots, complete
        roots = sympy.Poly(gradient[0], symbols[0]).real_roots()
        return [[r] for r in dict.fromkeys(roots)], None
    if len(symbols) > 2 or max(degrees) > 4:
        return None
    try:
        solutions = sympy.solve(gradient, symbols, dict=True)
    except (NotImplementedError, ValueError, TypeError):
        return None
    points, continua = [], []
    for solution in solutions:
        if len(solution) < len(symbols) or any(v.free_symbols for v in solution.values()):
            missing = [s for s in symbols if s not in solution]  # the family's free parameters
            # A real point of the family (free variables at 0): else it may be a complex-only family.
            at_zero = [sympy.sympify(solution.get(s, s)).xreplace({f: sympy.Integer(0) for f in missing}) for s in symbols]
            if not all(v.is_real for v in at_zero):
                return None
            continua.append({"critical_set": {str(k): sympy.sstr(v) for k, v in solution.items()},
                             "free": [str(s) for s in missing], "exact_point": at_zero})
            continue
        values = [solution[s] for s in symbols]
        real = [v.is_real for v in values]
        if all(real):
            points.append(values)
        elif any(r is None for r in real):
            return None  # realness undecided: leave it to the numerical search
    if continua:
        # Exact only when the least critical value is taken on a continuum (and at no isolated
        # critical point): then every candidate x* has other equilibria arbitrarily close.
        # Otherwise (an isolated critical point as low as any continuum) leave it to the search.
        def value(point):
            return sympy.simplify(expr.xreplace(dict(zip(symbols, point))))

        lowest = min(continua, key=lambda c: float(sympy.N(value(c["exact_point"]))))
        level = value(lowest["exact_point"])
        if all((level - value(p)).is_negative is True for p in points):
            witness = {k: v for k, v in lowest.items() if k != "exact_point"}
            witness["point_on_continuum"] = [float(v) for v in lowest["exact_point"]]
            witness["J_on_continuum"] = float(sympy.N(level))
            return points, witness
        return None
    return points, None


def _c3_exact(task, found) -> CheckResult:
    expr, symbols = task.expr, list(task.symbols)
    points, continuum = found
    method = "exact: sympy solve of nabla J = 0 (polynomial J)"
    if continuum is not None:
        witness = continuum
        level = continuum.get("J_on_continuum")
        detail = ("the critical points form a continuum (free " + ", ".join(continuum["free"])
                  + ("" if level is None else f"; the least critical value J = {_fmt(level)} is taken on it")
                  + "): every candidate x* has other equilibria of z' = -nabla J(z) arbitrarily close, "
                  "so none is asymptotically stable")
        checks = (_sub("critical_points_found", "fails", method, detail, witness=witness),)
        return CheckResult("C3", "fails", method, detail, checks=checks, witness=witness)
    if not points:
        detail = "nabla J = 0 has no real solution: the gradient flow has no equilibrium x*"
        checks = (_sub("critical_points_found", "fails", method, detail),)
        return CheckResult("C3", "fails", method, detail, checks=checks)
    entries = task.symbolic_hessian
    m = len(symbols)

    def hessian_at(point):
        values = dict(zip(symbols, point))
        H = sympy.zeros(m, m)
        for (r, c), e in entries.items():
            H[r, c] = H[c, r] = sympy.nsimplify(e.xreplace(values)) if e.free_symbols else e
        return H

    costs = [expr.xreplace(dict(zip(symbols, p))) for p in points]
    best = min(range(len(points)), key=lambda k: float(sympy.N(costs[k])))
    x_star = points[best]
    grad_values = [sympy.simplify(g.xreplace(dict(zip(symbols, x_star)))) for g in task.symbolic_gradient]
    eig, pd, singular, exact = _exact_eigen_summary(hessian_at(x_star))
    star = [float(sympy.N(v)) for v in x_star]
    info = {"x_star": star, "J_at_x_star": float(sympy.N(costs[best])), "hessian_eigenvalues": eig,
            "critical_points": [[float(sympy.N(v)) for v in p] for p in points]}
    found = _sub("critical_points_found", "holds", method,
                 f"{len(points)} real critical point(s), all of nabla J = 0; x* = the one with least J "
                 f"({_point_text(task, star)})")
    zero = _sub("gradient_zero", "holds" if all(g == 0 for g in grad_values) else "fails",
                "exact substitution", "nabla J(x*) = 0 exactly" if all(g == 0 for g in grad_values)
                else "nabla J(x*) != 0")
    eig_text = ", ".join(_fmt(v) for v in sorted(set(round(v, 12) for v in eig)))
    how = "exact" if exact else "floating-point eigenvalues"
    nonsingular = _sub("hessian_nonsingular", "fails" if singular else ("holds" if exact else "unknown"), how,
                       f"Hessian at x* is {'singular' if singular else 'nonsingular'} (eigenvalues {eig_text}); "
                       "the paper's sufficient condition", witness={"x_star": star, "eigenvalues": eig}
                       if singular else None)
    if pd and exact:
        positive = _sub("minimiser_positive_definite", "holds", how, f"Hessian at x* positive definite "
                        f"(eigenvalues {eig_text}): -nabla^2 J(x*) is Hurwitz, x* is asymptotically stable "
                        "(Lyapunov's indirect method)")
    elif min(eig) < 0 and exact:
        positive = _sub("minimiser_positive_definite", "fails", how,
                        f"Hessian at x* has a negative eigenvalue ({_fmt(min(eig))}): x* is an unstable equilibrium",
                        witness={"x_star": star, "eigenvalues": eig})
    else:
        positive = _sub("minimiser_positive_definite", "unknown", how,
                        f"Hessian at x* positive semidefinite with eigenvalue 0 (eigenvalues {eig_text}): the "
                        "second-order test is inconclusive for asymptotic stability")
    minimal = _global_minimum_check(expr, symbols, linear=continuum is None and _gradient_is_linear(expr, symbols),
                                    pd=pd and exact)
    checks = (found, zero, nonsingular, positive, minimal)
    if any(c.verdict == "fails" for c in (found, zero, positive)):
        verdict = "fails"
        detail = next(c.detail for c in (found, zero, positive) if c.verdict == "fails")
    elif all(c.verdict == "holds" for c in checks):
        verdict = "holds"
        detail = (f"unique minimal critical point x* ({_point_text(task, star)}), Hessian eigenvalues {eig_text} "
                  "> 0: asymptotically stable for z' = -nabla J(z)")
        if len(points) > 1:
            detail = f"{len(points)} critical points; least-J " + detail[7:]
    else:
        verdict = "unknown"
        cause = next(c for c in (positive, nonsingular, minimal) if c.verdict != "holds")
        detail = "x* = " + _point_text(task, star) + ": " + cause.detail
    return CheckResult("C3", verdict, method, detail, checks=checks, data=info)


def _gradient_is_linear(expr, symbols) -> bool:
    return sympy.Poly(expr, *symbols).total_degree() <= 2


def _top_form_positive_definite(poly, symbols):
    """True/False/None: is the leading homogeneous form of ``poly`` > 0 away from 0 (exact, <= 2 variables)."""
    degree = poly.total_degree()
    if degree % 2:
        return False
    used = [s for s in symbols if poly.degree(s) > 0]
    top = sympy.Add(*[coef * sympy.Mul(*[s**e for s, e in zip(symbols, monom)])
                      for monom, coef in poly.terms() if sum(monom) == degree])
    if len(used) == 1:
        return bool(top.xreplace({used[0]: 1}) > 0) if len(symbols) == 1 else None
    if len(symbols) != 2 or len(used) != 2:
        return None
    x, y = symbols
    t = sympy.Dummy("t")
    on_lines = top.xreplace({x: 1, y: 0}) > 0 and top.xreplace({x: 0, y: 1}) > 0
    dehomogenised = sympy.Poly(top.xreplace({x: t, y: 1}), t)
    return bool(on_lines and dehomogenised.count_roots() == 0)


def _separable_coercive(poly, symbols):
    """True when J = sum_i p_i(x_i) with every p_i of even degree >= 2 and positive leading coefficient."""
    if any(sum(1 for e in monom if e) > 1 for monom in poly.monoms()):
        return False
    for k, s in enumerate(symbols):
        terms = [(monom[k], coef) for monom, coef in poly.terms() if monom[k] > 0]
        if not terms:
            return False
        degree, lead = max(terms)
        if degree % 2 or lead <= 0:
            return False
    return True


def _global_minimum_check(expr, symbols, *, linear: bool, pd: bool) -> CheckResult:
    """Is the least-J critical point the minimiser x* of J (the paper's "optimal solution")?

    Exact arguments only: a quadratic J with positive definite Hessian is strictly
    convex; a coercive polynomial (positive definite leading form, or a sum of
    univariate even-degree polynomials with positive leading coefficients)
    attains its minimum at a critical point, so the least-J point of a complete
    list of critical points is a global minimiser.
    """
    name, method = "minimiser_global", "exact: degree and leading form of the polynomial J"
    if linear:
        if pd:
            return _sub(name, "holds", method, "J is quadratic with positive definite Hessian: strictly convex, "
                        "x* is its unique global minimiser")
        return _sub(name, "unknown", method, "J is quadratic without a positive definite Hessian")
    poly = sympy.Poly(expr, *symbols)
    if poly.total_degree() % 2:
        return _sub(name, "unknown", method, f"J has odd degree {poly.total_degree()}, so it is unbounded below: "
                    "x* is only a local minimiser, and J has no minimiser (the paper's optimal solution x*)")
    if _separable_coercive(poly, symbols) or _top_form_positive_definite(poly, symbols):
        return _sub(name, "holds", method, "J is coercive (positive definite leading form or separable with "
                    "even-degree, positive-leading parts), so its minimum is attained at a critical point: "
                    "the least-J critical point is a global minimiser")
    return _sub(name, "unknown", method, "J is not proven coercive: the least-J critical point is a strict local "
                "minimiser, but it is not proven to be the minimiser of J (the paper's optimal solution x*)")


def _fd_hessian(task, x, step):
    m = x.size
    eye = np.eye(m)
    X = np.concatenate([x + step * eye, x - step * eye]).reshape(2 * m, task.N, task.n)
    with np.errstate(all="ignore"):
        G = np.asarray(task.gradient(X), dtype=float).reshape(2, m, m)
        H = (G[0] - G[1]) / (2 * step)
    return 0.5 * (H + H.T)


def _kink_at(task, bases, x, compiled_bases, rng):
    """If x lies on a branch set {u = 0} where J has a cone, the snapped point and one-sided slopes; else None."""
    symbols = task.symbols
    scale = max(1.0, float(np.max(np.abs(x))))
    for (u, kind), value in zip(bases, compiled_bases):
        if kind != "branch":
            continue
        if abs(float(value(x[None, :])[0])) > (1e-6 * scale) ** 2:
            continue
        found = _zero_point(u, symbols, x, None)
        if found is None:
            continue
        x_s, exact = found
        J0 = float(np.asarray(task.cost(x_s.reshape(task.N, task.n))))
        if not math.isfinite(J0):
            continue
        h = 1e-7 * scale
        coords = [k for k, s in enumerate(symbols) if s in u.free_symbols]
        slopes = []
        for _ in range(4):
            d = np.zeros(x.size)
            d[coords] = rng.standard_normal(len(coords))
            d /= np.linalg.norm(d)
            X = np.stack([x_s + h * d, x_s - h * d]).reshape(2, task.N, task.n)
            Jp, Jm = (float(v) for v in np.asarray(task.cost(X)))
            slopes.append(((Jp - J0) / h, (Jm - J0) / h))
        gap = min(a + b for a, b in slopes)  # D+(d) + D+(-d); 0 for a differentiable J
        level = max(abs(a) + abs(b) for a, b in slopes)
        cone = all(a > 0 and b > 0 for a, b in slopes)  # J rises both ways: a local minimum on the cone
        if cone and gap > 1e-3 * level:
            return {"singular_set": f"{sympy.sstr(u)} = 0", "point": _floats(x_s), "point_exact": exact, "J": J0,
                    "one_sided_slopes": [[float(a), float(b)] for a, b in slopes], "step": h,
                    "min_slope_sum": float(gap)}
    return None


def _start_count(m: int) -> int:
    """Deterministic number of starts for m variables: many for small problems, few for large."""
    return 64 if m <= 4 else 24 if m <= 8 else 8 if m <= 16 else 4


def _c3_numeric(task, budget=_C3_TIME_BUDGET) -> CheckResult:
    from scipy.optimize import minimize

    start_time = time.perf_counter()
    N, n, m = task.N, task.n, task.N * task.n
    rng = np.random.default_rng(_SEED)
    x0 = np.asarray(task.x0, float).ravel()
    spread = max(1.0, float(np.ptp(x0)) / 2)
    centre = x0.mean() if task.targets is None else np.asarray(task.targets, float).mean()
    count = _start_count(m)
    starts = [x0] + [centre + spread * rng.standard_normal(m) for _ in range(count - 1)]
    with np.errstate(all="ignore"):
        start_costs = np.asarray(task.cost(np.array(starts).reshape(-1, N, n)), dtype=float)
    use_log = bool(np.all(start_costs[np.isfinite(start_costs)] > 0))
    level = max(1.0, float(np.nanmax(np.abs(start_costs[np.isfinite(start_costs)]), initial=1.0)))

    def objective(z):
        x = z.reshape(N, n)
        with np.errstate(all="ignore"):
            J = float(np.asarray(task.cost(x)))
            g = np.asarray(task.gradient(x), dtype=float).ravel()
        if not (math.isfinite(J) and np.all(np.isfinite(g))) or (use_log and J <= 0):
            return np.inf, np.zeros(m)
        return (math.log(J), g / J) if use_log else (J / level, g / level)

    minimisers, tried, capped = [], 0, False
    for start in starts:
        if tried >= 2 and time.perf_counter() - start_time > budget:
            capped = True  # a safety cap only: the start count is fixed, so output is reproducible
            break
        if not math.isfinite(objective(start)[0]):
            continue
        tried += 1
        # BFGS: pure numpy (L-BFGS-B's Fortran core is slow here under load, ~ms per iteration)
        result = minimize(objective, start, jac=True, method="BFGS", options={"maxiter": _MAX_ITERATIONS})
        if math.isfinite(result.fun):
            stationarity = float(np.linalg.norm(result.jac)) * max(1.0, float(np.linalg.norm(result.x)))
            minimisers.append((float(result.fun), result.x, stationarity))
    scale_text = "log J" if use_log else "J / |J(start)|"
    method = f"numerical: BFGS on {scale_text} from {tried} deterministic starts (seed {_SEED})"
    bases = _singular_bases(task.expr, task.symbols)
    branch = [(u, kind) for u, kind in bases if kind == "branch"]
    compiled = [codegen.compile_expression(u, task.symbols) for u, kind in branch]
    kink_rng = np.random.default_rng(_SEED + 1)
    minimisers.sort(key=lambda item: item[0])
    distinct = []
    for value, x, stationarity in minimisers:
        if any(np.linalg.norm(x - y) <= 1e-3 * max(1.0, np.linalg.norm(y)) for _, y, _ in distinct):
            continue
        kink = _kink_at(task, branch, x, compiled, kink_rng) if branch else None
        if kink is not None or stationarity <= _STATIONARY:
            distinct.append((value, x, kink))
    if not distinct:
        detail = (f"no converged local minimiser found from {tried} starts (J may be unbounded below or "
                  "undefined along the way)")
        return CheckResult("C3", "unknown", method, detail,
                           checks=(_sub("critical_points_found", "unknown", method, detail),))
    reports, kinks = [], 0
    for value, x, kink in distinct:
        J = float(np.asarray(task.cost(x.reshape(N, n))))
        g = np.asarray(task.gradient(x.reshape(N, n)), dtype=float).ravel()
        entry = {"point": _floats(x), "J": J, "gradient_norm": float(np.linalg.norm(g))}
        if kink is not None:
            kinks += 1
            entry["kink"] = kink
        else:
            H = _fd_hessian(task, x, 1e-5 * max(1.0, float(np.max(np.abs(x)))))
            entry["hessian_eigenvalues"] = _floats(np.linalg.eigvalsh(H)) if np.all(np.isfinite(H)) else None
        reports.append(entry)
    best = reports[0]
    data = {"starts": tried, "time_cap_hit": capped, "minimisers": reports}
    found = _sub("critical_points_found", "unknown", method,
                 f"found {len(distinct)} distinct local minimiser(s) from {tried} starts (numerical)")
    if "kink" in best:
        kink = best["kink"]
        detail = (f"the least-J local minimiser found (J = {_fmt(best['J'])}, {kinks} of {len(distinct)} found lie "
                  f"on such sets) sits on {kink['singular_set']}, where J has a cone and is not differentiable "
                  f"(one-sided slopes D+(d) + D+(-d) >= {_fmt(kink['min_slope_sum'])} != 0): x* is not an "
                  "equilibrium of z' = -nabla J(z), so it cannot be asymptotically stable (minimiser found by "
                  "sampling, non-differentiability verified at the exact point)")
        differentiable = _sub("minimiser_differentiable", "fails",
                              "one-sided differences of J at the snapped point", detail, witness=kink)
        checks = (found, differentiable)
        return CheckResult("C3", "fails", method + "; cone test at the minimiser", detail, checks=checks,
                           witness=kink, data=data)
    eig = best.get("hessian_eigenvalues")
    grad_rel = best["gradient_norm"] / max(1.0, abs(best["J"]))
    zero = _sub("gradient_zero", "unknown", "numerical", f"||nabla J|| = {_fmt(best['gradient_norm'])} at the "
                "least-J minimiser found (floating point)")
    if eig is None:
        detail = "Hessian not finite at the least-J minimiser found"
        positive = _sub("minimiser_positive_definite", "unknown", "central differences", detail)
    else:
        lam_min, lam_max = min(eig), max(eig)
        text = "positive definite" if lam_min > 1e-8 * max(1.0, abs(lam_max)) else (
            "near-singular" if lam_min > -1e-8 * max(1.0, abs(lam_max)) else "indefinite")
        detail = f"numerical Hessian at the least-J minimiser {text} (eigenvalues {_fmt(lam_min)} .. {_fmt(lam_max)})"
        positive = _sub("minimiser_positive_definite", "unknown", "central differences (numerical)", detail)
    pd_count = sum(bool(r.get("hessian_eigenvalues")) and min(r["hessian_eigenvalues"]) > 0 for r in reports)
    detail = (f"found {len(distinct)} local minimiser(s) from {tried} starts"
              + (", all with positive definite numerical Hessian" if pd_count == len(reports) else
                 f", {pd_count} of them with positive definite numerical Hessian")
              + f"; least J = {_fmt(best['J'])}, relative ||nabla J|| = {_fmt(grad_rel)}; numerical evidence "
              "only, not a proof")
    return CheckResult("C3", "unknown", method, detail, checks=(found, zero, positive), data=data)


def check_c3(task) -> CheckResult:
    """C3: x* is an asymptotically stable equilibrium of z' = -nabla J(z).

    Exact for polynomial J whose gradient system sympy can solve (linear gradients
    always; up to 3 variables otherwise): ``holds`` when the least-J critical point
    has a positive definite Hessian; ``fails`` for a continuum of critical points,
    no critical point, or an unstable x*.  Otherwise multi-start minimisation
    (deterministic, time-bounded) gives ``unknown``, or ``fails`` when the best
    minimiser found lies on a cone of J (not differentiable, so not an equilibrium).
    """
    if _is_polynomial(task.expr, task.symbols):
        found = _critical_points_exact(task)
        if found is not None:
            return _c3_exact(task, found)
    return _c3_numeric(task)


# ----------------------------------------------------------------------------- all


def check_all(task, gains, perturbation, *, box=None, c2_evidence=None) -> dict:
    """{"C1": ..., "C5": ...}, each a CheckResult (C4, C5 from bcast.theory.conditions_gains)."""
    return {
        "C1": check_c1(task, box=box),
        "C2": check_c2(task, evidence=c2_evidence),
        "C3": check_c3(task),
        "C4": check_c4(gains),
        "C5": check_c5(perturbation),
    }
