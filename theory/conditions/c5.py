"""Theorem 1's perturbation condition C5, three-valued.

C5 (i.i.d., symmetric, bounded, E|beta^-1| < ∞, E|beta^-2| < ∞): moments are
computed exactly by sympy integrals over the law's support and must agree
with the hand-derived closed form of the built-in distribution.  Sub-checks, in
this order: ``iid, symmetric, bounded, E_abs_inv_finite, E_inv_sq_finite``.
"""
from __future__ import annotations

import sympy
import sympy.stats

from bcast.theory.conditions.certify_c45 import certify_c5
from bcast.theory.conditions.spec import Condition
from bcast.theory.conditions.sympy_guard import guarded
from bcast.theory.verdicts import Verdict, combine

__all__ = ["check_c5", "CONDITION"]


def _hand_moments(perturbation):
    """Hand-derived (E|1/beta|, E beta^-2) of the built-in laws, the second method for C5."""
    name = getattr(perturbation, "name", None)
    if name == "bernoulli":
        return sympy.Integer(1), sympy.Integer(1)
    if name == "segmented-uniform":
        a = sympy.Rational(str(perturbation.a))
        b = sympy.Rational(str(perturbation.b))
        return sympy.log(b / a, evaluate=False) / (b - a), 1 / (a * b)
    if name in ("uniform", "normal"):
        return sympy.oo, sympy.oo  # the density is positive and continuous at 0: int dx/|x| diverges
    return None


def _pieces(interval_set):
    if isinstance(interval_set, sympy.Union):
        return list(interval_set.args)
    if interval_set is sympy.EmptySet:
        return []
    return [interval_set]


def _sympy_inverse_moment(variable, power: int):
    """E|beta|^-power by sympy: a finite law's sum, or integrals of pdf/|x|^power over support halves.

    Returns (value, divergent_integral_or_None).
    """
    space = sympy.stats.pspace(variable)
    if isinstance(space, sympy.stats.frv.FinitePSpace) or hasattr(space, "distribution") and hasattr(
        space.distribution, "dict"
    ):
        return sympy.stats.E(1 / sympy.Abs(variable) ** power), None
    x = sympy.Symbol("x", real=True)
    pdf = sympy.stats.density(variable)(x)
    support = space.domain.set
    total = sympy.Integer(0)
    for half, magnitude in ((sympy.Interval.open(0, sympy.oo), x), (sympy.Interval.open(-sympy.oo, 0), -x)):
        for piece in _pieces(sympy.Intersection(support, half)):
            if not isinstance(piece, sympy.Interval):
                raise ValueError(f"support piece {piece} is not an interval")
            integral = sympy.Integral(pdf / magnitude**power, (x, piece.start, piece.end))
            value = integral.doit()
            if value.has(sympy.Integral):
                raise ValueError(f"sympy left {integral} unevaluated")
            if value == sympy.oo:
                return sympy.oo, integral
            total += value
    return total, None  # no simplify: it factors large rationals inside log()


def _same_value(value, expected) -> bool:
    """Both +oo, or both finite and equal to 30 significant digits (the cross-check of two methods)."""
    if value == sympy.oo or expected == sympy.oo:
        return value == expected
    if not (value.is_finite and expected.is_finite):
        return False
    difference = abs(sympy.N(value - expected, 40))
    return bool(difference <= sympy.Float(10) ** -30 * max(1, abs(sympy.N(expected, 40))))


def _c5_moment(check, perturbation, variable, power):
    label = "E|1/beta|" if power == 1 else "E[beta^-2]"
    hand = _hand_moments(perturbation)
    result, error = guarded(_sympy_inverse_moment, variable, power)
    if result is None:
        return Verdict(check, "unknown", "sympy integral", f"sympy could not compute {label} ({error})")
    value, divergent = result
    if hand is None:
        return Verdict(check, "unknown", "sympy integral", f"{label} = {value} by sympy only (no second method)")
    expected = hand[power - 1]
    agree, _ = guarded(_same_value, value, expected)
    data = {
        "value": str(value),
        "closed_form": str(expected),
        "value_float": float(value) if value.is_finite else float("inf"),
    }
    method = "sympy integral over the support, checked against the closed form"
    if not agree:
        return Verdict(check, "unknown", method, f"sympy gives {label} = {value}, closed form {expected}: disagree", data=data)
    if value.is_finite:
        shown = f"{expected}" if str(expected) == f"{float(value):.6g}" else f"{expected} = {float(value):.6g}"
        return Verdict(check, "holds", method, f"{label} = {shown} < oo", data=data)
    witness = {"integral": str(divergent) if divergent is not None else f"{label}", "value": "oo"}
    return Verdict(check, "fails", method, f"{label} = oo: {divergent} diverges", witness=witness, data=data)


def _c5_symmetric(variable):
    space = sympy.stats.pspace(variable)
    distribution = getattr(space, "distribution", None)
    if distribution is not None and hasattr(distribution, "dict"):
        law = distribution.dict
        if all(sympy.simplify(p - law.get(-v, 0)) == 0 for v, p in law.items()):
            return Verdict("symmetric", "holds", "exact law", f"P(beta = v) = P(beta = -v) for the law {law}")
        return Verdict("symmetric", "fails", "exact law", f"the law {law} is not symmetric", witness={"law": str(law)})
    x = sympy.Symbol("x", real=True)
    pdf = sympy.stats.density(variable)(x)
    difference, error = guarded(lambda: sympy.simplify(pdf - pdf.subs(x, -x)))
    if difference is not None and difference == 0:
        return Verdict("symmetric", "holds", "sympy simplify", "the density satisfies pdf(x) = pdf(-x)")
    return Verdict("symmetric", "unknown", "sympy simplify", f"could not prove pdf(x) = pdf(-x) ({error or difference})")


def _c5_bounded(variable):
    space = sympy.stats.pspace(variable)
    distribution = getattr(space, "distribution", None)
    if distribution is not None and hasattr(distribution, "dict"):
        values = list(distribution.dict)
        bound = max(abs(v) for v in values)
        return Verdict("bounded", "holds", "exact law", f"finitely many values, |beta| <= {bound}", data={"bound": str(bound)})
    support = space.domain.set
    low, high = support.inf, support.sup
    if low.is_finite and high.is_finite:
        bound = sympy.Max(abs(low), abs(high))
        return Verdict("bounded", "holds", "support", f"support {support} lies in [-{bound}, {bound}]", data={"bound": str(bound)})
    x = sympy.Symbol("x", real=True)
    pdf = sympy.stats.density(variable)(x)
    positive, error = guarded(lambda: pdf.is_positive)
    if positive is True and low == -sympy.oo and high == sympy.oo:
        tail, _ = guarded(
            lambda: sympy.integrate(pdf, (x, 10, sympy.oo)) + sympy.integrate(pdf, (x, -sympy.oo, -10))
        )
        witness = {"support": str(support), "density": str(pdf)}
        if tail is not None:
            witness["P(|beta| > 10)"] = float(tail)
        return Verdict(
            "bounded", "fails", "sympy assumptions",
            f"the density {pdf} is positive on all of R: P(|beta| > t) > 0 for every t", witness=witness,
        )
    return Verdict("bounded", "unknown", "support", f"support {support} is unbounded; could not show mass beyond every t")


def check_c5(perturbation) -> Verdict:
    """Theorem 1's C5 for a ``bcast.theory.perturbations`` law: iid, symmetric, bounded, two inverse moments.

    C5 as printed names the Bernoulli ±1 law of eq. (9) and then lists the SPSA
    conditions it meets (symmetric, bounded, E|beta^-1|, E|beta^-2| finite);
    the sub-checks are those conditions, so other laws can be judged too.
    """
    from bcast.theory.perturbations import Bernoulli, Normal, SegmentedUniform, Uniform

    built_in = type(perturbation) in (Bernoulli, SegmentedUniform, Uniform, Normal)
    if built_in:
        iid = Verdict(
            "iid", "holds", "construction",
            "every beta_ij(k) is the same fixed transform of its own fresh raw 64-bit words "
            "(stream contract, never reused), independent of x(k): one law, independent draws",
        )
    else:
        iid = Verdict("iid", "unknown", "none", f"{perturbation!r} is not a built-in sampler")
    variable, error = guarded(perturbation.sympy_variable)
    if variable is None:
        rest = [Verdict(name, "unknown", "none", f"no sympy law ({error})")
                for name in ("symmetric", "bounded", "E_abs_inv_finite", "E_inv_sq_finite")]
        return combine("C5", [iid, *rest])
    checks = [
        iid,
        _c5_symmetric(variable),
        _c5_bounded(variable),
        _c5_moment("E_abs_inv_finite", perturbation, variable, 1),
        _c5_moment("E_inv_sq_finite", perturbation, variable, 2),
    ]
    data = {"perturbation": perturbation.name, "params": dict(perturbation.params),
            "as_printed_bernoulli": perturbation.name == "bernoulli"}
    return combine("C5", checks, method="exact law (sympy.stats), two methods for the moments", data=data)


CONDITION = Condition(
    name="C5",
    title="beta_ij(k) i.i.d., symmetric, bounded, with E|beta^-1| and E[beta^-2] finite",
    needs=("perturbation",),
    check=check_c5,
    certify=certify_c5,
    paper="beta_ij(k) (i = 1, ..., N; j = 1, ..., n) are i.i.d. random numbers drawn from the Bernoulli "
    "distribution with outcome +-1 and equal probabilities, Pr(beta_ij(k) = 1) = Pr(beta_ij(k) = -1) = 0.5 "
    "(eq. (9)); beta_ij(k) is independent from x(k) and symmetrically distributed close to zero with "
    "|beta_ij(k)| < oo, |beta_ij^-1(k)| < oo and |beta_ij^-2(k)| < oo.",
    reading="for any law of beta, not only eq. (9)'s: the beta_ij(k) are i.i.d. and independent of x(k), "
    "symmetric about 0 and bounded, with E|beta_ij^-1| < oo and E[beta_ij^-2] < oo (the bounds on beta^-1 "
    "and beta^-2 read as bounds on their expectations: Spall's SPSA condition, which the paper says C5 is).",
    reading_name="c5-any-law",
)
