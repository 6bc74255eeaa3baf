"""Theorem 1's gain condition C4, three-valued.

C4: a(k) = a(k+1) > 0, c(k) = c(k+1) > 0 for even k; a -> 0, c -> 0;
sum a = ∞, sum c = ∞; sum (a/c)^2 < ∞.  Sub-checks, in this order:
``a_paired, c_paired, a_positive, c_positive, a_to_zero, c_to_zero,
sum_a_diverges, sum_c_diverges, sum_a_over_c_sq_converges``.

- Paired power laws s(k) = s0/(k//2 + 1 + v)^p (and constants, p = 0) are
  decided by closed-form rules with exact rational exponents: the p-series
  sum_j (j + 1 + v)^-p diverges iff p <= 1 (p = 1: harmonic), and the
  ratio's terms behave like (a0/c0)^2 j^-2(ap - cp), so sum (a/c)^2 < ∞ iff
  2(ap - cp) > 1.  A sum over all k of a paired schedule is twice the sum
  over j = k//2, so it converges exactly when the j-series does.
- Expression schedules are decided symbolically: the series over k is split
  into its even and odd parts (k = 2j, 2j + 1, so floor(k/2) becomes j); a
  series is decided by exact asymptotic comparison with a Bertrand series
  sum_j j^-p (log j)^-q (:mod:`.series`: sympy limits for p, q and the
  comparison ratio), which covers power laws, products of powers and logs, and
  1/((k//2+2) log(k//2+2)); sympy's ``Sum.is_convergent`` (known to answer
  wrongly at times) is consulted only as a check -- a disagreement gives
  "unknown".  Anything else is "unknown", with numerical partial sums as
  evidence only.
"""
from __future__ import annotations

from fractions import Fraction

import numpy as np
import sympy

from bcast.theory.conditions.exact import exact_sign
from bcast.theory.conditions.series import bertrand_comparison
from bcast.theory.conditions.certify_c45 import certify_c4
from bcast.theory.conditions.spec import Condition
from bcast.theory.conditions.sympy_guard import guarded
from bcast.theory.gains import K, decimal_text, rationalize
from bcast.theory.verdicts import Verdict, combine

__all__ = ["check_c4", "CONDITION"]

#: Even k searched for a pairing counterexample, k searched for a non-positive value.
COUNTEREXAMPLE_SEARCH = 2000
#: Partial sums reported as numerical evidence (never as proof).
PARTIAL_SUM_LENGTHS = (10**2, 10**3, 10**4, 10**5, 10**6)

_J = sympy.Symbol("j", integer=True, nonnegative=True)


def _power_law(schedule):
    """``(scale, shift, exponent)`` as Fractions for power-law and constant schedules, else None."""
    kind = getattr(schedule, "kind", None)
    exact = getattr(schedule, "exact", None)
    if kind == "paired-power-law" and exact is not None:
        return exact["scale"], exact["shift"], exact["exponent"]
    if kind == "constant" and exact is not None:
        return exact["value"], Fraction(0), Fraction(0)
    return None


def _exact_text(value: Fraction) -> str:
    """Exact text: the decimal when it terminates (1.55), else n/d in parentheses."""
    text = decimal_text(value)
    return f"({text})" if "/" in text else text


def _partial_sums(terms) -> dict:
    """Numerical partial sums sum_{k < K} terms(k) for K in PARTIAL_SUM_LENGTHS (evidence only)."""
    k = np.arange(PARTIAL_SUM_LENGTHS[-1])
    with np.errstate(all="ignore"):
        cumulative = np.cumsum(np.asarray(terms(k), dtype=float))
    return {str(length): float(cumulative[length - 1]) for length in PARTIAL_SUM_LENGTHS}


def _exact_value(expr, k0: int):
    """The schedule expression at the integer k0, exactly (a sympy number, possibly zoo/nan)."""
    return sympy.simplify(expr.subs(K, k0))


# ---------------------------------------------------------------- power laws (closed form)


def _power_law_paired(name, law):
    return Verdict(
        f"{name}_paired", "holds", "closed form",
        f"{name}(k) depends on k only through k//2, so {name}(2j) = {name}(2j+1) for every j",
    )


def _power_law_positive(name, law):
    scale, shift, _ = law
    if scale > 0:
        return Verdict(
            f"{name}_positive", "holds", "closed form",
            f"scale {_exact_text(scale)} > 0 and base k//2 + 1 + {_exact_text(shift)} > 0 for all k",
        )
    return Verdict(
        f"{name}_positive", "fails", "closed form", f"scale {_exact_text(scale)} <= 0, so {name}(0) <= 0",
        witness={"k": 0, "value": float(scale) / float(1 + shift) ** float(law[2]), "scale": _exact_text(scale)},
    )


def _power_law_to_zero(name, law):
    scale, _, exponent = law
    if scale == 0 or exponent > 0:
        why = f"{name} is identically 0" if scale == 0 else f"exponent {_exact_text(exponent)} > 0"
        return Verdict(f"{name}_to_zero", "holds", "closed form", f"{name}(k) -> 0: {why}")
    if exponent == 0:
        detail = f"exponent 0: {name}(k) = {_exact_text(scale)} for every k"
    else:
        detail = f"exponent {_exact_text(exponent)} < 0: |{name}(k)| grows like (k//2)^{_exact_text(-exponent)}"
    return Verdict(
        f"{name}_to_zero", "fails", "closed form", detail,
        witness={"exponent": _exact_text(exponent), "limit": "oo" if exponent < 0 else _exact_text(scale)},
    )


def _power_law_sum_diverges(name, law):
    scale, shift, exponent = law
    check = f"sum_{name}_diverges"
    if scale <= 0:
        return Verdict(
            check, "fails", "closed form", f"every term has the sign of scale {_exact_text(scale)} <= 0, so the sum is not +oo",
            witness={"scale": _exact_text(scale)},
        )
    if exponent <= 1:
        kind = "harmonic (p = 1)" if exponent == 1 else f"p-series with p = {_exact_text(exponent)} <= 1"
        return Verdict(
            check, "holds", "closed form (p-series)",
            f"sum_k {name}(k) = 2*{_exact_text(scale)}*sum_j (j+1+{_exact_text(shift)})^(-{_exact_text(exponent)}): {kind}, diverges",
        )
    import mpmath

    total = float(2 * float(scale) * mpmath.zeta(float(exponent), float(1 + shift)))
    return Verdict(
        check, "fails", "closed form (p-series)",
        f"p = {_exact_text(exponent)} > 1: sum_k {name}(k) = 2*{_exact_text(scale)}*zeta({_exact_text(exponent)}, {_exact_text(1 + shift)})"
        f" = {total:.6g} < oo",
        witness={
            "series": f"sum_k {name}(k) = 2*{_exact_text(scale)}*sum_j (j+1+{_exact_text(shift)})^(-{_exact_text(exponent)})",
            "p": _exact_text(exponent),
            "value": total,
        },
    )


def _power_law_ratio(a_law, c_law):
    check = "sum_a_over_c_sq_converges"
    (a0, av, ap), (c0, cv, cp) = a_law, c_law
    if c0 == 0:
        return Verdict(check, "fails", "closed form", "c is identically 0, so a/c is undefined", witness={"c0": "0"})
    if a0 == 0:
        return Verdict(check, "holds", "closed form", "a is identically 0, so every term is 0")
    p = 2 * (ap - cp)
    series = (
        f"sum_k (a/c)^2 = 2*({_exact_text(a0)}/{_exact_text(c0)})^2*sum_j (j+1+{_exact_text(cv)})^{_exact_text(2 * cp)}"
        f"/(j+1+{_exact_text(av)})^{_exact_text(2 * ap)}"
    )
    comparison = f"terms ~ ({_exact_text(a0)}/{_exact_text(c0)})^2 * j^(-{_exact_text(p)}) (limit comparison), p = 2*(ap - cp) = {_exact_text(p)}"
    if p > 1:
        return Verdict(check, "holds", "closed form (p-series)", f"{comparison} > 1: converges", data={"p": _exact_text(p)})
    return Verdict(
        check, "fails", "closed form (p-series)", f"{comparison} <= 1: diverges",
        witness={"series": series, "p": _exact_text(p)},
    )


# ---------------------------------------------------------------- expressions (symbolic)


def _parity_parts(expr):
    """(expr at k = 2j, expr at k = 2j + 1), with floor(k/2) reduced to j."""
    return sympy.simplify(expr.subs(K, 2 * _J)), sympy.simplify(expr.subs(K, 2 * _J + 1))


def _symbolic_paired(name, expr, schedule):
    check = f"{name}_paired"
    method = "sympy simplify of a(2j) - a(2j+1); exact search of even k"
    parts, error = guarded(_parity_parts, expr)
    if parts is not None:
        difference, error = guarded(lambda: sympy.simplify(parts[0] - parts[1]))
        if difference is not None and difference == 0:
            return Verdict(check, "holds", "sympy simplify", f"{name}(2j) - {name}(2j+1) simplifies to 0 for integer j >= 0")
    k = np.arange(0, 2 * COUNTEREXAMPLE_SEARCH, 2)
    with np.errstate(all="ignore"):
        even, odd = schedule(k), schedule(k + 1)
    candidates = k[~(even == odd)]
    for k0 in candidates[:20]:
        k0 = int(k0)
        exact, _ = guarded(lambda: _exact_value(expr, k0) - _exact_value(expr, k0 + 1))
        if exact is not None and exact_sign(exact) in (-1, 1):  # decided exactly or rigorously, never by evalf
            return Verdict(
                check, "fails", method, f"{name}({k0}) != {name}({k0 + 1}) (exact)",
                witness={"k": k0, f"{name}(k)": str(_exact_value(expr, k0)), f"{name}(k+1)": str(_exact_value(expr, k0 + 1))},
            )
    reason = f" ({error})" if error else ""
    return Verdict(
        check, "unknown", method,
        f"the difference did not simplify to 0{reason}; no counterexample among even k < {2 * COUNTEREXAMPLE_SEARCH}",
    )


def _symbolic_positive(name, expr, schedule):
    check = f"{name}_positive"
    positive, error = guarded(lambda: expr.is_positive)
    if positive is True:
        return Verdict(check, "holds", "sympy assumptions", f"sympy proves {name}(k) > 0 for integer k >= 0")
    k = np.arange(COUNTEREXAMPLE_SEARCH)
    with np.errstate(all="ignore"):
        values = schedule(k)
    candidates = k[~(values > 0)]
    for k0 in candidates[:20]:
        k0 = int(k0)
        exact, _ = guarded(_exact_value, expr, k0)
        if exact is not None and (exact.has(sympy.zoo, sympy.nan) or exact_sign(exact) in (-1, 0)):
            return Verdict(
                check, "fails", "exact evaluation", f"{name}({k0}) = {exact} is not > 0",
                witness={"k": k0, "value": str(exact)},
            )
    reason = f" ({error})" if error else ""
    return Verdict(
        check, "unknown", "sympy assumptions; exact search",
        f"sympy could not prove {name}(k) > 0{reason}; {name}(k) > 0 for k < {COUNTEREXAMPLE_SEARCH} (sampled only)",
    )


def _limit_at_infinity(expr):
    return sympy.limit(expr, _J, sympy.oo)


def _symbolic_to_zero(name, expr):
    check = f"{name}_to_zero"
    parts, error = guarded(_parity_parts, expr)
    limits = []
    if parts is not None:
        for part in parts:
            value, error = guarded(_limit_at_infinity, part)
            if value is None:
                break
            limits.append(value)
    if len(limits) == 2:
        if all(value == 0 for value in limits):
            return Verdict(check, "holds", "sympy limit", f"{name}(2j) -> 0 and {name}(2j+1) -> 0 as j -> oo")
        for value in limits:
            if value.is_number and value.is_finite is not None and (value.is_infinite or exact_sign(value) in (-1, 1)):
                if not value.has(sympy.AccumBounds):
                    return Verdict(
                        check, "fails", "sympy limit", f"a parity subsequence of {name}(k) tends to {value}, not 0",
                        witness={"limit": str(value)},
                    )
        error = f"limits {[str(v) for v in limits]} are not definite"
    return Verdict(check, "unknown", "sympy limit", f"could not decide the limit of {name}(k) ({error})")


def _symbolic_series(check, term_expr, terms, *, want_divergence: bool, nonnegative: bool, finite: bool):
    """Sum over k >= 0 of ``term_expr``; verdict only when both methods agree.

    Both methods judge the tail of the series; the sum over every k >= 0 follows only
    when each term is finite (``finite``: proved by sympy for every integer k >= 0),
    since one pole, e.g. 1/(floor(k/2) - 3) at k = 6, makes the sum infinite.
    """
    result = _series_verdict(check, term_expr, terms, want_divergence=want_divergence, nonnegative=nonnegative)
    if result.verdict != "unknown" and not finite:
        return Verdict(check, "unknown", result.method,
                    f"the tail {'converges' if (result.verdict == 'holds') != want_divergence else 'diverges'}, "
                    f"but the terms are not proved finite for every integer k >= 0 (a pole would make the sum "
                    f"infinite): {result.detail}", data=result.data)
    return result


def _proved(prop):
    value, _ = guarded(prop)
    return value is True


def _series_verdict(check, term_expr, terms, *, want_divergence: bool, nonnegative: bool):
    evidence = {"partial_sums": _partial_sums(terms)}
    parts, error = guarded(_parity_parts, term_expr)
    if parts is None:
        return Verdict(check, "unknown", "two methods", f"could not split the series by parity ({error})", data=evidence)
    term, error = guarded(lambda: sympy.simplify(parts[0] + parts[1]))
    if term is None:
        return Verdict(check, "unknown", "two methods", f"could not simplify the series' terms ({error})", data=evidence)
    sympy_answer, sympy_error = guarded(lambda: sympy.Sum(term, (_J, 0, sympy.oo)).is_convergent())
    sympy_answer = {sympy.true: True, sympy.false: False}.get(sympy_answer, None)
    comparison, comparison_reason, exponents = bertrand_comparison(term, _J, nonnegative=nonnegative)
    methods = "asymptotic comparison with Bertrand series (sympy limits), checked against sympy Sum.is_convergent"
    evidence.update(
        {
            "term_over_j": str(term),
            "sympy_is_convergent": sympy_answer if sympy_answer is not None else f"undecided ({sympy_error})",
            "bertrand_comparison": comparison_reason,
            "exponents": exponents,
        }
    )
    summary = (
        f"sum_j ({term}): comparison: {comparison_reason}; sympy's is_convergent says "
        f"{'converges' if sympy_answer else 'diverges' if sympy_answer is False else 'undecided'}"
    )
    if comparison is None:
        return Verdict(check, "unknown", methods, f"the comparison is undecided: {summary}", data=evidence)
    if sympy_answer is not None and sympy_answer != comparison:
        return Verdict(check, "unknown", methods, f"the two methods disagree: {summary}", data=evidence)
    converges = comparison
    if want_divergence:
        if converges:
            return Verdict(check, "fails", methods, summary, witness={"series": f"sum_j {term}", "converges": True}, data=evidence)
        if not nonnegative:
            return Verdict(check, "unknown", methods, f"diverges, but terms not proved positive: {summary}", data=evidence)
        return Verdict(check, "holds", methods, summary, data=evidence)
    if converges:
        return Verdict(check, "holds", methods, summary, data=evidence)
    return Verdict(check, "fails", methods, summary, witness={"series": f"sum_j {term}", "converges": False}, data=evidence)


def _schedule_expr(schedule):
    expr = getattr(schedule, "expr", None)
    return rationalize(expr) if isinstance(expr, sympy.Basic) else None


def _unknown_all(name, schedule):
    detail = f"schedule {schedule!r} has no recognised kind or sympy expression"
    return [
        Verdict(f"{name}_paired", "unknown", "none", detail),
        Verdict(f"{name}_positive", "unknown", "none", detail),
        Verdict(f"{name}_to_zero", "unknown", "none", detail),
        Verdict(f"sum_{name}_diverges", "unknown", "none", detail),
    ]


def _schedule_checks(name, schedule):
    """[paired, positive, to_zero, sum_diverges] for one schedule."""
    law = _power_law(schedule)
    if law is not None:
        return [
            _power_law_paired(name, law),
            _power_law_positive(name, law),
            _power_law_to_zero(name, law),
            _power_law_sum_diverges(name, law),
        ]
    expr = _schedule_expr(schedule)
    if expr is None:
        return _unknown_all(name, schedule)
    paired = _symbolic_paired(name, expr, schedule)
    positive = _symbolic_positive(name, expr, schedule)
    to_zero = _symbolic_to_zero(name, expr)
    series = _symbolic_series(
        f"sum_{name}_diverges", expr, schedule, want_divergence=True, nonnegative=positive.verdict == "holds",
        finite=positive.verdict == "holds" or _proved(lambda: expr.is_finite),
    )
    if series.verdict == "unknown":
        nonpositive, _ = guarded(lambda: expr.is_nonpositive)
        if nonpositive is True:
            series = Verdict(
                series.name, "fails", "sympy assumptions",
                f"sympy proves {name}(k) <= 0 for every k, so the sum is not +oo",
                witness={"k": 0, "value": str(_exact_value(expr, 0))}, data=series.data,
            )
    return [paired, positive, to_zero, series]


def _ratio_check(a, c):
    a_law, c_law = _power_law(a), _power_law(c)
    if a_law is not None and c_law is not None:
        return _power_law_ratio(a_law, c_law)
    a_expr, c_expr = _schedule_expr(a), _schedule_expr(c)
    if a_expr is None or c_expr is None:
        return Verdict("sum_a_over_c_sq_converges", "unknown", "none", "a schedule has no sympy expression")
    ratio = (a_expr / c_expr) ** 2

    def terms(k):
        with np.errstate(all="ignore"):
            return (np.asarray(a(k), dtype=float) / np.asarray(c(k), dtype=float)) ** 2

    # (a/c)^2 is finite at every k when a is finite and c is nonzero (sympy: c > 0, or c finite and != 0).
    finite = _proved(lambda: a_expr.is_finite) and (
        _proved(lambda: c_expr.is_positive) or (_proved(lambda: c_expr.is_finite) and _proved(lambda: c_expr.is_nonzero))
    )
    return _symbolic_series("sum_a_over_c_sq_converges", ratio, terms, want_divergence=False, nonnegative=True,
                            finite=finite)


def check_c4(gains) -> Verdict:
    """Theorem 1's C4 for ``gains = Gains(a, c)``; sub-checks named as in the module docstring."""
    a_checks = _schedule_checks("a", gains.a)
    c_checks = _schedule_checks("c", gains.c)
    checks = [a_checks[0], c_checks[0], a_checks[1], c_checks[1], a_checks[2], c_checks[2],
              a_checks[3], c_checks[3], _ratio_check(gains.a, gains.c)]
    data = {
        name: {"kind": getattr(schedule, "kind", None), **dict(getattr(schedule, "spec", {}) or {})}
        for name, schedule in (("a", gains.a), ("c", gains.c))
    }
    return combine("C4", checks, method="closed-form p-series rules / symbolic (two methods)", data={"gains": data})


CONDITION = Condition(
    name="C4",
    title="a(k), c(k) paired and positive, -> 0, sum a = sum c = oo, sum (a/c)^2 < oo",
    needs=("gains",),
    check=check_c4,
    certify=certify_c4,
    paper="a(k) = a(k+1) > 0, c(k) = c(k+1) > 0 for all k in {0, 2, 4, ...}, lim_{k->oo} a(k) = 0, "
    "sum_{k=0}^oo a(k) = oo, lim_{k->oo} c(k) = 0, sum_{k=0}^oo c(k) = oo, and sum_{k=0}^oo (a(k)/c(k))^2 < oo.",
)
