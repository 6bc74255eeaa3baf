"""Theorem 1's C1: J is twice continuously differentiable and its Hessian is bounded.

``|nabla^2 J(x)| <= omega_0`` for all x, checked as printed ("for all x"), on
R^{nN} or on a user box.  ``omega_0`` is reported (``data["omega_0"]``) as an
upper bound on the spectral norm ``||nabla^2 J(x)||_2`` (for a symmetric matrix
the spectral norm is at most the maximum absolute row sum, which is what a bound
on the entries gives).  Sub-checks: ``twice_differentiable``,
``hessian_bounded`` (and ``hessian_bounded_at_infinity`` when a singular set and
growth at infinity are both found).
"""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import sympy

from bcast.theory.conditions.boxes import domain_text, normalise_box
from bcast.theory.conditions.common import SEED, fmt, is_polynomial, point_text, simplified_task
from bcast.theory.conditions.c1_witness import verified_growth_witness, verified_singular_witness
from bcast.theory.conditions.hessian_terms import whole_space_bound
from bcast.theory.conditions.singular import infinity_witness, singular_bases
from bcast.theory.conditions.certify_c1 import certify_c1, prepass_c1
from bcast.theory.conditions.spec import Condition
from bcast.theory.intervals import IntervalProgram, Unresolved, interval_bounds, interval_number, upper_float
from bcast.theory.verdicts import Verdict, combine

__all__ = ["check_c1", "check_c1_expanded", "CONDITION"]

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


def _c1_reading() -> str:
    return "checked as printed: |nabla^2 J(x)| <= omega_0 for all x of the domain"


def _c1_result(checks, detail, witness=None, omega_0=None, norm=None, domain="R^{nN}") -> Verdict:
    verdict = combine("C1", checks).verdict
    data = {"domain": domain, "reading": _c1_reading()}
    if omega_0 is not None:
        data["omega_0"] = omega_0
        data["omega_0_norm"] = norm
    method = "; ".join(dict.fromkeys(c.method for c in checks))
    return Verdict("C1", verdict, method, detail, checks=checks, witness=witness, data=data)


def _polynomial_witness(entry, symbols, r, c):
    """Exact values of a nonconstant polynomial Hessian entry at t v, t = 10, 100, 1000."""
    used = sorted(entry.free_symbols, key=symbols.index)
    poly = sympy.Poly(entry, *used)
    degree = poly.total_degree()
    top = sympy.Add(*[coef * sympy.Mul(*[s**e for s, e in zip(used, monom)])
                      for monom, coef in poly.terms() if sum(monom) == degree])
    rng = np.random.default_rng(SEED)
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


def _c1_polynomial(task, box) -> Verdict:
    symbols, m = task.symbols, task.N * task.n
    smooth = Verdict("twice_differentiable", "holds", "exact: polynomial", "J is a polynomial, hence C^infinity")
    entries = task.symbolic_hessian
    if all(e.is_number for e in entries.values()):
        diagonal = all(r == c for r, c in entries)
        if diagonal:
            omega_0 = max((_row_sum_bound({key: e}, m) for key, e in entries.items()), default=0.0)
            norm = "spectral norm (exact: the Hessian is constant and diagonal; rounded up to a float)"
        else:
            omega_0 = _row_sum_bound(entries, m)
            norm = "spectral norm, bounded by the exact max absolute row sum of the constant Hessian"
        bounded = Verdict(
            "hessian_bounded",
            "holds",
            "exact: constant Hessian",
            f"the Hessian is constant; ||nabla^2 J||_2 <= omega_0 = {fmt(omega_0)} everywhere",
            data={"omega_0": omega_0},
        )
        return _c1_result((smooth, bounded), f"J is a polynomial with constant Hessian: omega_0 = {fmt(omega_0)} "
                          f"({norm})", omega_0=omega_0, norm=norm, domain=domain_text(box))
    if box is None:
        (r, c), entry = next((k, e) for k, e in sorted(entries.items()) if not e.is_number)
        witness = _polynomial_witness(entry, list(symbols), r, c)
        detail = (f"Hessian entry ({r + 1},{c + 1}) = {sympy.sstr(entry)[:80]} is a nonconstant polynomial, "
                  f"unbounded on R^{{nN}}; exact values along t v: "
                  + ", ".join(fmt(v) for v in witness["hessian_entry"]))
        bounded = Verdict("hessian_bounded", "fails", "exact: nonconstant polynomial Hessian entry", detail,
                       witness=witness)
        return _c1_result((smooth, bounded), "no omega_0 exists on R^{nN}: " + detail, witness=witness)
    keys = sorted(entries)
    program = IntervalProgram([entries[k] for k in keys], symbols)
    bounds, boxes, unresolved = interval_bounds(program, box[0], box[1])
    if bounds is None:
        detail = f"interval enclosure of the polynomial Hessian not finite on {domain_text(box)} ({unresolved[2]})"
        bounded = Verdict("hessian_bounded", "unknown", "interval arithmetic (mpmath.iv)", detail)
        return _c1_result((smooth, bounded), detail, domain=domain_text(box))
    omega_0 = _row_sum_bound(dict(zip(keys, bounds)), m)
    norm = "spectral norm, bounded by the max absolute row sum of interval bounds on the entries"
    bounded = Verdict(
        "hessian_bounded",
        "holds",
        "rigorous interval arithmetic (mpmath.iv) on the symbolic Hessian",
        f"on {domain_text(box)}: ||nabla^2 J||_2 <= omega_0 = {fmt(omega_0)}",
        data={"omega_0": omega_0, "boxes": boxes},
    )
    return _c1_result((smooth, bounded), f"polynomial on a compact box: omega_0 = {fmt(omega_0)} ({norm})",
                      omega_0=omega_0, norm=norm, domain=domain_text(box))


def _nonsmooth_names(expr) -> list:
    return sorted({type(a).__name__ for a in expr.atoms(*_NONSMOOTH)})


def _witness_text(task, witness) -> str:
    where = point_text(task, witness["singular_point"]) if "singular_point" in witness else ""
    kind = witness["kind"]
    if kind == "undefined":
        return (f"J is not a finite real number at {where} on {witness['singular_set']} (exact: J = "
                f"{witness['J_at_singular_point'][:60]})")
    if kind == "kink":
        certificate = witness["certificate"]
        return (f"J has a kink at {where} on {witness['singular_set']}: exact one-sided derivatives "
                f"D+(d) = {certificate['D_plus_d'][:40]}, D+(-d) = {certificate['D_plus_minus_d'][:40]} along "
                f"d = ({', '.join(certificate['direction'])}), whose sum is not 0, so J is not differentiable there")
    if kind == "blow-up":
        certificate = witness["certificate"]
        return (f"approaching {where} on {witness['singular_set']}, {certificate['limit']}, confirmed by interval "
                "enclosures")
    certificate = witness["certificate"]
    return (f"{certificate['limit']} along v = ({', '.join(witness['exact_direction'])}), confirmed by interval "
            f"enclosures at t = 2^10, 2^30")


def _verified_singular(task, bases, box, rng):
    """Certified singular witnesses (:mod:`.c1_witness`), at most one per kind of base (pole, branch)."""
    found, seen = [], set()
    for u, kind in bases[:40]:
        if kind in seen:
            continue
        witness = verified_singular_witness(task, u, kind, box, rng)
        if witness is not None:
            found.append(witness)
            seen.add(kind)
        if len(seen) == 2:
            break
    return found


def _smooth_everywhere(task, bases):
    """(True, reason) when J is C^infinity on R^{nN}: analytic functions only, every singular base bounded away from 0."""
    from bcast.theory.intervals import IntervalProgram, Unresolved

    expr, symbols = task.expr, task.symbols
    if _nonsmooth_names(expr):
        return False, ""
    if not all(isinstance(f, _ENTIRE + (sympy.log,)) for f in expr.atoms(sympy.Function)):
        return False, ""
    if not bases:
        return True, "J is a composition of C^infinity functions (polynomials, exp, sin, cos, atan, tanh)"
    m = len(symbols)
    for u, kind in bases:
        try:
            (box,) = IntervalProgram([u], symbols, unbounded=True)(np.full(m, -np.inf), np.full(m, np.inf))
        except Unresolved:
            return False, ""
        if not (box.a > 0 or (kind == "pole" and box.b < 0)):
            return False, ""
    return True, (f"J is C^infinity on R^{{nN}}: every base of a fractional or negative power and every log argument "
                  f"({len(bases)}) is bounded away from 0 on R^{{nN}} (interval arithmetic)")


def _c1_general(task, box) -> Verdict:
    expr, symbols = task.expr, task.symbols
    rng = np.random.default_rng(SEED)
    bases = singular_bases(expr, symbols)
    nonsmooth = _nonsmooth_names(expr)
    domain = domain_text(box)
    singular = _verified_singular(task, bases, box, rng)
    method = "singular set from the expression structure; the failure certified exactly (see the witness)"
    if singular:
        smooth = Verdict("twice_differentiable", "fails", method,
                         "; ".join(_witness_text(task, w) for w in singular), witness={"sequences": singular})
        bounded = Verdict("hessian_bounded", "fails", method,
                          f"no omega_0 on {domain}: " + _witness_text(task, singular[0]), witness=singular[0])
        return _c1_result((smooth, bounded), f"J is not C^2 with bounded Hessian on {domain}: "
                          + _witness_text(task, singular[0]), witness=singular[0], domain=domain)
    if box is not None:
        return _c1_box(task, box)
    is_smooth, reason = _smooth_everywhere(task, bases)
    if is_smooth:
        smooth = Verdict("twice_differentiable", "holds", "exact: expression structure" if not bases else
                         "expression structure and interval arithmetic", reason)
    else:
        what = [f"{len(bases)} singular base(s) such as {sympy.sstr(bases[0][0])[:60]} = 0" if bases else ""]
        what += [f"non-smooth functions {', '.join(nonsmooth)}" if nonsmooth else ""]
        what = [w for w in what if w] or ["functions without a smoothness rule"]
        smooth = Verdict("twice_differentiable", "unknown", "expression structure",
                         "C^2 in doubt: " + "; ".join(what) + "; no certified singular point")
    if smooth.verdict == "holds":
        whole = _interval_on_whole_space(task)
        if whole is None:
            found = whole_space_bound(expr, symbols)
            if found is not None:
                whole = (found[0], "rigorous per-term Hessian bounds on R^{nN} (compact core by interval bisection, "
                         "tails by the substitution u = c +- 1/y)", found[1])
        if whole is not None:
            omega_0, how = whole[0], whole[1]
            norm = ("spectral norm, bounded by the max absolute row sum of interval bounds on the entries"
                    if len(whole) == 2 else "spectral norm, bounded by the sum of per-term spectral-norm bounds")
            data = {"omega_0": omega_0}
            if len(whole) == 3:
                data["certificate"] = {"terms": whole[2]}
            bounded = Verdict("hessian_bounded", "holds", how,
                              f"on R^{{nN}}: ||nabla^2 J||_2 <= omega_0 = {fmt(omega_0)}", data=data)
            result = _c1_result((smooth, bounded), f"J is C^infinity with omega_0 = {fmt(omega_0)} on R^{{nN}} "
                                f"({norm})", omega_0=omega_0, norm=norm)
            if "certificate" in data:
                result = result.with_changes(data={**result.data, "certificate": data["certificate"]})
            return result
    candidate = infinity_witness(task, rng)
    if candidate is not None:
        far = verified_growth_witness(task, candidate)
        if far is not None:
            bounded = Verdict("hessian_bounded", "fails", "Hessian entry along t v, t -> oo: sympy limit, confirmed "
                              "by interval enclosures", "no omega_0 on R^{nN}: " + _witness_text(task, far),
                              witness=far)
            return _c1_result((smooth, bounded), bounded.detail, witness=far)
        seen = ("Hessian max |entry| sampled along t v (floating point): "
                + ", ".join(fmt(h) for h in candidate["hessian_max_abs_entry"]) + " at |x| = "
                + ", ".join(fmt(t) for t in candidate["t"]) + "; the growth was not certified (no exact limit)")
        bounded = Verdict("hessian_bounded", "unknown", "sampled growth, not certified", seen,
                          data={"sampled": candidate})
        return _c1_result((smooth, bounded), seen)
    bounded = Verdict("hessian_bounded", "unknown", "sampled growth along 6 directions",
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


def _c1_box(task, box) -> Verdict:
    expr, symbols, m = task.expr, task.symbols, task.N * task.n
    domain = domain_text(box)
    gradient, hessian = task.symbolic_gradient, task.symbolic_hessian
    keys = sorted(hessian)
    program = IntervalProgram([expr, *gradient, *[hessian[k] for k in keys]], symbols)
    bounds, boxes, unresolved = interval_bounds(program, box[0], box[1])
    method = "rigorous interval arithmetic (mpmath.iv) on the symbolic J, gradient and Hessian, bisection"
    if bounds is not None:
        omega_0 = _row_sum_bound(dict(zip(keys, bounds[1 + m:])), m)
        norm = "spectral norm, bounded by the max absolute row sum of interval bounds on the entries"
        smooth = Verdict("twice_differentiable", "holds", method,
                      f"every operation of J, its gradient and Hessian stays inside its smooth domain on {domain} "
                      f"({boxes} sub-boxes)")
        bounded = Verdict("hessian_bounded", "holds", method,
                       f"on {domain}: ||nabla^2 J||_2 <= omega_0 = {fmt(omega_0)}", data={"omega_0": omega_0})
        return _c1_result((smooth, bounded), f"on {domain}: J is C^2 with omega_0 = {fmt(omega_0)} ({norm})",
                          omega_0=omega_0, norm=norm, domain=domain)
    lo, hi, reason = unresolved
    detail = (f"interval enclosure not resolved after {boxes} sub-boxes ({reason}) near "
              f"[{fmt(float(lo.min()))}, {fmt(float(hi.max()))}]; no singular point located in the box")
    checks = (Verdict("twice_differentiable", "unknown", method, detail),
              Verdict("hessian_bounded", "unknown", method, detail))
    return _c1_result(checks, detail, domain=domain)


def check_c1(task, box=None) -> Verdict:
    """C1: J is C^2 with |nabla^2 J(x)| <= omega_0 for all x (on R^{nN}, or on ``box``).

    ``box``: None (R^{nN}), ``"LO,HI"``, ``(lo, hi)`` for every coordinate, or
    ``(lower, upper)`` arrays of length N*n.  ``omega_0`` (in ``data``) bounds the
    spectral norm of the Hessian.

    Methods: a sum-structured task (a family with ``terms``) has an exact sparse
    constant Hessian (:mod:`.sums`, any N); a J that sympy simplifies exactly to a
    polynomial is checked as that polynomial; a constant Hessian is exact; a
    polynomial Hessian of positive degree is unbounded on R^{nN} (exact witness
    along t v) and bounded on a box (interval arithmetic).  Otherwise singular sets
    are read from the expression (bases of negative/fractional powers, log and Abs
    arguments) and a failure there is reported only when certified
    (:mod:`.c1_witness`: J undefined at an exact point, an exact kink, or a
    verified limit of the Hessian); on a box, interval arithmetic (mpmath.iv) over
    a bisection gives a rigorous omega_0; on R^{nN}, one interval evaluation or
    per-term bounds (:mod:`.hessian_terms`); growth at infinity is reported only
    when a limit certifies it.
    """
    from bcast.theory.conditions.templates_c1 import check_c1_templates

    templated = check_c1_templates(task, box)
    if templated is not None:
        return templated
    return check_c1_expanded(task, box)


def check_c1_expanded(task, box=None) -> Verdict:
    """:func:`check_c1` on the sympy J (the expanded path)."""
    from bcast.theory.conditions.sums import c1_from_terms

    m = task.N * task.n
    box = normalise_box(box, m)
    structured = c1_from_terms(task, box)
    if structured is not None:
        return structured
    task, note = simplified_task(task)
    if is_polynomial(task.expr, task.symbols):
        result = _c1_polynomial(task, box)
    else:
        result = _c1_general(task, box)
    if note:
        result = result.with_changes(detail=f"{note}; {result.detail}", data={**result.data, "simplified": note})
    return result


CONDITION = Condition(
    name="C1",
    title="J is C^2 and its Hessian is bounded, |nabla^2 J(x)| <= omega_0 for all x",
    needs=("task", "box"),
    check=check_c1,
    certify=certify_c1,
    prepass=prepass_c1,
    paper="For almost of x(k) (at each k >= K for some K < oo) and some omega_0, J is assumed to have twice "
    "continuously differentiable, nabla J^(2)(x) bounded by omega_0 for all x.",
    reading="J is twice continuously differentiable on the whole domain (R^{nN}, or the box of --box) and "
    "||nabla^2 J(x)||_2 <= omega_0 for every x in it, as 'for all x' says; the qualifier 'for almost of x(k) "
    "(at each k >= K)', which depends on the trajectory, is not used, so a J that is singular only where "
    "robots meet fails C1 on R^{nN}.",
    reading_name="c1-for-all-x",
)
