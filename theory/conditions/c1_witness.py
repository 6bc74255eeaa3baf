"""C1's counterexamples, each certified exactly or rigorously before it is reported.

The singular sets of J (:func:`~bcast.theory.conditions.singular.singular_bases`:
poles, branch points, and the kinks of Abs) propose where J may fail to be C^2;
:func:`verified_singular_witness` reports one only with a certificate:

- ``undefined``: J at an exact rational point of the domain is not a finite real
  number (sympy evaluates it to zoo, nan, +-oo or a non-real number);
- ``kink``: exact one-sided derivatives with D+(d) + D+(-d) != 0
  (:func:`~bcast.theory.conditions.onesided.kink_at`): J is not differentiable;
- ``blow-up``: a Hessian entry along x_s + t d tends to +-oo as t -> 0+ (sympy's
  limit, confirmed by rigorous interval enclosures at t = 2^-20 and 2^-40 whose
  magnitudes increase).

:func:`verified_growth_witness` certifies Hessian growth at infinity the same
way along t v, t -> oo (enclosures at t = 2^10 and 2^30).  Floating point only
proposes the candidates (and draws the illustrative sequences kept in the
witness); a candidate that does not verify is dropped, and C1 then says
"unknown" with what was seen.
"""
from __future__ import annotations

import numpy as np
import sympy

from bcast.theory.conditions.boxes import in_box
from bcast.theory.conditions.common import floats
from bcast.theory.conditions.exact import exact_sign
from bcast.theory.conditions.onesided import kink_at
from bcast.theory.conditions.singular import FD_REL_STEP, approach, fd_hessian_max, linear_parts
from bcast.theory.conditions.sympy_guard import guarded

__all__ = ["exact_zero_point", "verified_singular_witness", "verified_growth_witness", "undefined_value"]

_T = sympy.Symbol("t", positive=True)


def exact_zero_point(u, symbols, reference, box):
    """An exact rational point with u = 0 near ``reference`` (inside ``box``), or None.

    u must be a sum of even powers of linear forms (or one power of a linear form):
    its zero set is then the solution set of those linear equations.
    """
    index = {s: k for k, s in enumerate(symbols)}
    used = sorted(u.free_symbols & set(symbols), key=lambda s: index[s])
    parts = [u] if u.is_polynomial(*symbols) and used and sympy.Poly(u, *symbols).total_degree() == 1 \
        else linear_parts(u, symbols)
    if parts is None or not used:
        return None
    point = [sympy.Rational(repr(float(v))) for v in reference]
    exact_ref = {s: point[index[s]] for s in used}
    solutions = list(sympy.linsolve(parts, used))
    if not solutions:
        return None
    (solution,) = solutions[:1]
    free = set().union(*[sympy.sympify(v).free_symbols for v in solution])
    for s, v in zip(used, solution):
        point[index[s]] = sympy.sympify(v).xreplace({f: exact_ref[f] for f in free})
    if any(not v.is_Rational for v in point) or u.xreplace(dict(zip(symbols, point))) != 0:
        return None
    return point if in_box(np.array([float(v) for v in point]), box) else None


def undefined_value(expr, symbols, point):
    """The exact value of J at ``point`` if it is not a finite real number, else None."""
    value, _ = guarded(lambda: sympy.sympify(expr).xreplace(dict(zip(symbols, point))))
    if value is None:
        return None
    if value.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
        return value
    if not value.is_number:
        return None
    re, im = value.as_real_imag()
    sign = exact_sign(sympy.expand(im))
    return value if sign not in (0, None) else None


def _entry_along(task, entry, base, direction, t):
    """Hessian entry ``entry`` along x = base + t direction, or None when sympy left derivatives in it
    unevaluated (e.g. of floor): substituted, those are not expressions a limit can be taken of."""
    r, c = entry
    h = task.symbolic_hessian.get((min(r, c), max(r, c)), sympy.Integer(0))
    if h.has(sympy.Derivative, sympy.Subs):
        return None
    return h.xreplace({s: b + t * d for s, b, d in zip(task.symbols, base, direction)})


def _magnitude(expr, t_value):
    """A rigorous lower and upper bound of |expr| at t = t_value (mpmath.iv, 200 bits), or None."""
    from bcast.theory.intervals import IntervalProgram, Unresolved, interval_number, interval_precision

    import math

    try:
        with interval_precision(200):
            (box,) = IntervalProgram([expr], [_T]).evaluate([interval_number(t_value)])
            lo, hi = float(box.a), float(box.b)  # endpoints rounded to nearest: widen by one ulp below
    except (Unresolved, ValueError, TypeError, ZeroDivisionError):
        return None
    lo, hi = math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf)
    if lo > 0:
        return lo, hi
    if hi < 0:
        return -hi, -lo
    return 0.0, max(abs(lo), abs(hi))


def _verified_limit(h, point, near, far):
    """True when lim_{t -> point} h(t) = +-oo by sympy, and |h| rigorously grows from t = far to t = near."""
    limit, _ = guarded(lambda: sympy.limit(h, _T, point, "+") if point == 0 else sympy.limit(h, _T, sympy.oo))
    if limit is None or not (limit == sympy.oo or limit == -sympy.oo):
        return False
    low_near, high_far = _magnitude(h, near), _magnitude(h, far)
    return low_near is not None and high_far is not None and low_near[0] > high_far[1]


def _illustration(task, x_s, box, rng):
    """An approach sequence x_s + t d with float Hessian magnitudes (illustration only), or None."""
    scale = max(1.0, float(np.max(np.abs(x_s))))
    ts = scale * 10.0 ** -np.arange(2, 6)
    found = approach(task, x_s, box, rng, ts)
    if found is None:
        return None
    points, d = found
    hmax = fd_hessian_max(task, (points, ts * FD_REL_STEP))
    return {"direction": floats(d), "t": floats(ts), "points": [floats(p) for p in points],
            "hessian_max_abs_entry": floats(hmax),
            "hessian_method": "central differences of the compiled gradient, step 1e-3 t (illustration "
                              "only; the proof is the certificate)"}


def verified_singular_witness(task, u, kind, box, rng):
    """A certified failure of C^2 at {u = 0} (inside ``box``), as a witness dict, or None."""
    expr, symbols = task.expr, list(task.symbols)
    reference = np.asarray(task.x0, float).ravel()
    if box is not None:
        reference = np.clip(reference, box[0], box[1])
    point = exact_zero_point(u, symbols, reference, box)
    if point is None:
        return None
    x_s = np.array([float(v) for v in point])
    witness = {"singular_set": f"{sympy.sstr(u)} = 0", "singular_point": floats(x_s),
               "singular_point_exact": [sympy.sstr(v) for v in point]}
    value = undefined_value(expr, symbols, point)
    if value is not None:
        witness.update(kind="undefined", J_at_singular_point=sympy.sstr(value),
                       certificate={"J_exact": sympy.sstr(value), "reason": "J is not a finite real number at this "
                                    "point of the domain (exact evaluation), so it is not C^2 there"})
    else:
        used = [k for k, s in enumerate(symbols) if s in u.free_symbols]
        directions = [[1 if k == j else 0 for k in range(len(symbols))] for j in used[:2]]
        kink = kink_at(expr, symbols, point, directions) if kind != "pole" else None
        if kink is not None:
            witness.update(kind="kink", J_at_singular_point=sympy.sstr(kink.J), certificate=kink.certificate())
        else:
            blow = _blow_up(task, point, used, box)
            if blow is None:
                return None
            witness.update(kind="blow-up", J_at_singular_point=sympy.sstr(value) if value else "finite",
                           certificate=blow)
    illustration = _illustration(task, x_s, box, rng)
    if illustration is not None:
        witness.update(illustration)
    return witness


def _blow_up(task, point, used, box):
    """A Hessian entry (r, c) with lim_{t -> 0+} |H_rc(x_s + t e_r)| = oo, verified; certificate or None."""
    for r in used[:2]:
        direction = [1 if k == r else 0 for k in range(len(task.symbols))]
        for c in used[:2]:
            h = _entry_along(task, (r, c), point, direction, _T)
            if h is not None and _verified_limit(h, 0, sympy.Rational(1, 2**40), sympy.Rational(1, 2**20)):
                return {"entry": [r + 1, c + 1], "direction": direction,
                        "limit": f"H_{r + 1}{c + 1}(x_s + t d) -> oo as t -> 0+ (sympy limit)",
                        "enclosures": {"t=2^-20": _magnitude(h, sympy.Rational(1, 2**20)),
                                       "t=2^-40": _magnitude(h, sympy.Rational(1, 2**40))}}
    return None


def verified_growth_witness(task, candidate):
    """Certify a float candidate of Hessian growth at infinity (from sampling) along a rational direction, or None."""
    symbols = list(task.symbols)
    v = np.asarray(candidate["direction"], float)
    rational = [sympy.Rational(round(float(x) * 16), 16) for x in v]
    if all(x == 0 for x in rational):
        return None
    m = len(symbols)
    origin = [sympy.Integer(0)] * m
    order = sorted(task.symbolic_hessian, key=lambda key: -len(task.symbolic_hessian[key].free_symbols))
    for (r, c) in order[:6]:
        h = _entry_along(task, (r, c), origin, rational, _T)
        if h is None or not h.has(_T):
            continue
        if _verified_limit(h, sympy.oo, sympy.Integer(2**30), sympy.Integer(2**10)):
            return {**candidate, "kind": "growth at infinity", "exact_direction": [sympy.sstr(x) for x in rational],
                    "certificate": {"entry": [r + 1, c + 1], "limit": f"H_{r + 1}{c + 1}(t v) -> oo as t -> oo "
                                    "(sympy limit)", "enclosures": {"t=2^10": _magnitude(h, sympy.Integer(2**10)),
                                                                    "t=2^30": _magnitude(h, sympy.Integer(2**30))}}}
    return None
