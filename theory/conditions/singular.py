"""The singular-set search behind C1's (and C3's) witnesses.

The singular sets of J are read from its expression (:func:`singular_bases`:
bases of negative or fractional powers, log arguments, poles of tan); a point
on such a set is located where possible (:func:`zero_point`; the certified
witnesses are :mod:`bcast.theory.conditions.c1_witness`'s), and the Hessian's
growth is searched along a sequence approaching it (:func:`approach`) or along a
ray to infinity (:func:`infinity_witness`).  The Hessian along the sequences comes from central
differences of the compiled gradient (:func:`fd_hessian_max`); growth means a
factor :data:`GROWTH_RATIO` per step of the sequence (:func:`grows`).
"""
from __future__ import annotations


import numpy as np
import sympy

from bcast.theory.conditions.boxes import in_box
from bcast.theory.conditions.common import floats

__all__ = [
    "GROWTH_RATIO",
    "FD_REL_STEP",
    "fd_hessian_max",
    "grows",
    "singular_bases",
    "linear_parts",
    "zero_point",
    "infinity_witness",
]

GROWTH_RATIO = 3.0  # a Hessian "grows" when it gains at least this factor per decade of t
FD_REL_STEP = 1e-3  # central-difference step, relative to the distance t to the singular set


def fd_hessian_max(task, points) -> np.ndarray:
    """max |entry| of the Hessian at each point (P, m), by central differences of the gradient.

    The step is ``FD_REL_STEP`` times the point's ``scale`` column (distance to the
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


def grows(values) -> bool:
    """Each value at least ``GROWTH_RATIO`` times the previous (inf counts as growth, nan never)."""
    values = np.asarray(values, dtype=float)
    if np.any(np.isnan(values)) or not np.isfinite(values[0]) or values[0] <= 0:
        return False
    for a, b in zip(values[:-1], values[1:]):
        if b == np.inf:
            continue
        if not (np.isfinite(a) and b >= GROWTH_RATIO * a):
            return False
    return True


def singular_bases(expr, symbols) -> list:
    """[(u, kind)]: expressions u whose zero set is singular for J.

    ``pole``: u is the base of a negative power (J or a derivative blows up at u = 0);
    ``branch``: u is the base of a fractional power or a log argument (not smooth at
    u = 0, undefined below), or the argument of Abs (a kink).  Poles first, small bases first.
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
    for function in expr.atoms(sympy.Abs):
        if function.args[0].free_symbols & wanted:
            found.setdefault(function.args[0], "branch")  # the kink of Abs
    return sorted(found.items(), key=lambda item: (item[1] != "pole", sympy.count_ops(item[0]), sympy.sstr(item[0])))


def linear_parts(u, symbols):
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


def zero_point(u, symbols, reference, box):
    """A point where u = 0 near ``reference`` (and inside ``box``), or None.

    Returns ``(point, exact)``; ``exact`` when the point has rational coordinates
    with u = 0 exactly.
    """
    index = {s: k for k, s in enumerate(symbols)}
    used = sorted(u.free_symbols & set(symbols), key=lambda s: index[s])
    exact_ref = {s: sympy.Rational(repr(float(reference[index[s]]))) for s in used}
    point = np.array(reference, dtype=float)
    parts = linear_parts(u, symbols)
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
        return (point, True) if in_box(point, box) else None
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
        if in_box(candidate, box):
            return candidate, False
    return None


def approach(task, x_s, box, rng, ts):
    """Points x_s + t d (t in ts) inside the box, with d a unit direction; or None."""
    m = x_s.size
    for _ in range(8):
        d = rng.standard_normal(m)
        if box is not None:
            centre = (box[0] + box[1]) / 2
            d = np.abs(d) * np.where(centre >= x_s, 1.0, -1.0)
        d /= np.linalg.norm(d)
        points = x_s + ts[:, None] * d
        if all(in_box(p, box) for p in points):
            return points, d
    return None


def infinity_witness(task, rng):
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
        hmax = fd_hessian_max(task, (points, steps))
        if grows(hmax):
            return {
                "kind": "growth at infinity",
                "direction": floats(v),
                "t": floats(scale * ts),
                "points": [floats(p) for p in points],
                "hessian_max_abs_entry": floats(hmax),
                "hessian_method": "central differences of the compiled gradient, step 1e-6 |x|",
            }
    return None
