"""Theorem 1's gain condition C4 and perturbation condition C5, three-valued.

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
  into its even and odd parts (k = 2j, 2j + 1, so floor(k/2) becomes j), and
  a series verdict needs two independent methods to agree -- sympy's
  ``Sum.is_convergent`` and a limit comparison with a p-series.  Anything
  else is "unknown", with numerical partial sums as evidence only.

C5 (i.i.d., symmetric, bounded, E|beta^-1| < ∞, E|beta^-2| < ∞): moments are
computed exactly by sympy integrals over the law's support and must agree
with the hand-derived closed form of the built-in distribution.
"""
from __future__ import annotations

import contextlib
import signal
import threading
from fractions import Fraction

import numpy as np
import sympy
import sympy.stats

from bcast.theory.gains import K, rationalize
from bcast.theory.verdicts import CheckResult, combine

#: Seconds any single sympy call may take before its method counts as failed.
SYMPY_TIMEOUT = 10.0
#: Even k searched for a pairing counterexample, k searched for a non-positive value.
COUNTEREXAMPLE_SEARCH = 2000
#: Partial sums reported as numerical evidence (never as proof).
PARTIAL_SUM_LENGTHS = (10**2, 10**3, 10**4, 10**5, 10**6)

_J = sympy.Symbol("j", integer=True, nonnegative=True)


# ---------------------------------------------------------------- helpers


class _Timeout(Exception):
    pass


@contextlib.contextmanager
def _time_limit(seconds: float):
    """Raise _Timeout after ``seconds`` (SIGALRM; a no-op off the main thread)."""
    usable = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    if not usable:
        yield
        return

    def _expire(signum, frame):
        raise _Timeout()

    previous = signal.signal(signal.SIGALRM, _expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _guarded(function, *args):
    """``(value, None)`` or ``(None, reason)`` if sympy raised or ran out of time."""
    try:
        with _time_limit(SYMPY_TIMEOUT):
            return function(*args), None
    except _Timeout:
        return None, f"timed out after {SYMPY_TIMEOUT:g} s"
    except Exception as error:  # noqa: BLE001 - any sympy failure makes the method inconclusive
        return None, f"{type(error).__name__}: {' '.join(str(error).split())[:200]}"


def _sub(name, verdict, method, detail, witness=None, data=None) -> CheckResult:
    return CheckResult(name=name, verdict=verdict, method=method, detail=detail, witness=witness, data=data)


def _power_law(schedule):
    """``(scale, shift, exponent)`` as Fractions for power-law and constant schedules, else None."""
    kind = getattr(schedule, "kind", None)
    exact = getattr(schedule, "exact", None)
    if kind == "paired-power-law" and exact is not None:
        return exact["scale"], exact["shift"], exact["exponent"]
    if kind == "constant" and exact is not None:
        return exact["value"], Fraction(0), Fraction(0)
    return None


def _fmt(value: Fraction) -> str:
    """Exact text: the decimal when it terminates (1.55), else n/d in parentheses."""
    denominator, twos, fives = value.denominator, 0, 0
    while denominator % 2 == 0:
        denominator, twos = denominator // 2, twos + 1
    while denominator % 5 == 0:
        denominator, fives = denominator // 5, fives + 1
    if denominator != 1:
        return f"({value.numerator}/{value.denominator})"
    digits = max(twos, fives)
    scaled = abs(value.numerator) * (10**digits // value.denominator)
    text = str(scaled).rjust(digits + 1, "0")
    text = text if digits == 0 else f"{text[:-digits]}.{text[-digits:]}"
    return ("-" if value < 0 else "") + text


def _partial_sums(terms) -> dict:
    """Numerical partial sums sum_{k < K} terms(k) for K in PARTIAL_SUM_LENGTHS (evidence only)."""
    k = np.arange(PARTIAL_SUM_LENGTHS[-1])
    with np.errstate(all="ignore"):
        cumulative = np.cumsum(np.asarray(terms(k), dtype=float))
    return {str(length): float(cumulative[length - 1]) for length in PARTIAL_SUM_LENGTHS}


def _exact_value(expr, k0: int):
    """The schedule expression at the integer k0, exactly (a sympy number, possibly zoo/nan)."""
    return sympy.simplify(expr.subs(K, k0))


# ---------------------------------------------------------------- C4: power laws (closed form)


def _power_law_paired(name, law):
    return _sub(
        f"{name}_paired", "holds", "closed form",
        f"{name}(k) depends on k only through k//2, so {name}(2j) = {name}(2j+1) for every j",
    )


def _power_law_positive(name, law):
    scale, shift, _ = law
    if scale > 0:
        return _sub(
            f"{name}_positive", "holds", "closed form",
            f"scale {_fmt(scale)} > 0 and base k//2 + 1 + {_fmt(shift)} > 0 for all k",
        )
    return _sub(
        f"{name}_positive", "fails", "closed form", f"scale {_fmt(scale)} <= 0, so {name}(0) <= 0",
        witness={"k": 0, "value": float(scale) / float(1 + shift) ** float(law[2]), "scale": _fmt(scale)},
    )


def _power_law_to_zero(name, law):
    scale, _, exponent = law
    if scale == 0 or exponent > 0:
        why = f"{name} is identically 0" if scale == 0 else f"exponent {_fmt(exponent)} > 0"
        return _sub(f"{name}_to_zero", "holds", "closed form", f"{name}(k) -> 0: {why}")
    if exponent == 0:
        detail = f"exponent 0: {name}(k) = {_fmt(scale)} for every k"
    else:
        detail = f"exponent {_fmt(exponent)} < 0: |{name}(k)| grows like (k//2)^{_fmt(-exponent)}"
    return _sub(
        f"{name}_to_zero", "fails", "closed form", detail,
        witness={"exponent": _fmt(exponent), "limit": "oo" if exponent < 0 else _fmt(scale)},
    )


def _power_law_sum_diverges(name, law):
    scale, shift, exponent = law
    check = f"sum_{name}_diverges"
    if scale <= 0:
        return _sub(
            check, "fails", "closed form", f"every term has the sign of scale {_fmt(scale)} <= 0, so the sum is not +oo",
            witness={"scale": _fmt(scale)},
        )
    if exponent <= 1:
        kind = "harmonic (p = 1)" if exponent == 1 else f"p-series with p = {_fmt(exponent)} <= 1"
        return _sub(
            check, "holds", "closed form (p-series)",
            f"sum_k {name}(k) = 2*{_fmt(scale)}*sum_j (j+1+{_fmt(shift)})^(-{_fmt(exponent)}): {kind}, diverges",
        )
    import mpmath

    total = float(2 * float(scale) * mpmath.zeta(float(exponent), float(1 + shift)))
    return _sub(
        check, "fails", "closed form (p-series)",
        f"p = {_fmt(exponent)} > 1: sum_k {name}(k) = 2*{_fmt(scale)}*zeta({_fmt(exponent)}, {_fmt(1 + shift)})"
        f" = {total:.6g} < oo",
        witness={
            "series": f"sum_k {name}(k) = 2*{_fmt(scale)}*sum_j (j+1+{_fmt(shift)})^(-{_fmt(exponent)})",
            "p": _fmt(exponent),
            "value": total,
        },
    )


def _power_law_ratio(a_law, c_law):
    check = "sum_a_over_c_sq_converges"
    (a0, av, ap), (c0, cv, cp) = a_law, c_law
    if c0 == 0:
        return _sub(check, "fails", "closed form", "c is identically 0, so a/c is undefined", witness={"c0": "0"})
    if a0 == 0:
        return _sub(check, "holds", "closed form", "a is identically 0, so every term is 0")
    p = 2 * (ap - cp)
    series = (
        f"sum_k (a/c)^2 = 2*({_fmt(a0)}/{_fmt(c0)})^2*sum_j (j+1+{_fmt(cv)})^{_fmt(2 * cp)}"
        f"/(j+1+{_fmt(av)})^{_fmt(2 * ap)}"
    )
    comparison = f"terms ~ ({_fmt(a0)}/{_fmt(c0)})^2 * j^(-{_fmt(p)}) (limit comparison), p = 2*(ap - cp) = {_fmt(p)}"
    if p > 1:
        return _sub(check, "holds", "closed form (p-series)", f"{comparison} > 1: converges", data={"p": _fmt(p)})
    return _sub(
        check, "fails", "closed form (p-series)", f"{comparison} <= 1: diverges",
        witness={"series": series, "p": _fmt(p)},
    )


# ---------------------------------------------------------------- C4: expressions (symbolic)


def _parity_parts(expr):
    """(expr at k = 2j, expr at k = 2j + 1), with floor(k/2) reduced to j."""
    return sympy.simplify(expr.subs(K, 2 * _J)), sympy.simplify(expr.subs(K, 2 * _J + 1))


def _symbolic_paired(name, expr, schedule):
    check = f"{name}_paired"
    method = "sympy simplify of a(2j) - a(2j+1); exact search of even k"
    parts, error = _guarded(_parity_parts, expr)
    if parts is not None:
        difference, error = _guarded(lambda: sympy.simplify(parts[0] - parts[1]))
        if difference is not None and difference == 0:
            return _sub(check, "holds", "sympy simplify", f"{name}(2j) - {name}(2j+1) simplifies to 0 for integer j >= 0")
    k = np.arange(0, 2 * COUNTEREXAMPLE_SEARCH, 2)
    with np.errstate(all="ignore"):
        even, odd = schedule(k), schedule(k + 1)
    candidates = k[~(even == odd)]
    for k0 in candidates[:20]:
        k0 = int(k0)
        exact, _ = _guarded(lambda: _exact_value(expr, k0) - _exact_value(expr, k0 + 1))
        if exact is not None and exact.is_zero is False:
            return _sub(
                check, "fails", method, f"{name}({k0}) != {name}({k0 + 1}) (exact)",
                witness={"k": k0, f"{name}(k)": str(_exact_value(expr, k0)), f"{name}(k+1)": str(_exact_value(expr, k0 + 1))},
            )
    reason = f" ({error})" if error else ""
    return _sub(
        check, "unknown", method,
        f"the difference did not simplify to 0{reason}; no counterexample among even k < {2 * COUNTEREXAMPLE_SEARCH}",
    )


def _symbolic_positive(name, expr, schedule):
    check = f"{name}_positive"
    positive, error = _guarded(lambda: expr.is_positive)
    if positive is True:
        return _sub(check, "holds", "sympy assumptions", f"sympy proves {name}(k) > 0 for integer k >= 0")
    k = np.arange(COUNTEREXAMPLE_SEARCH)
    with np.errstate(all="ignore"):
        values = schedule(k)
    candidates = k[~(values > 0)]
    for k0 in candidates[:20]:
        k0 = int(k0)
        exact, _ = _guarded(_exact_value, expr, k0)
        if exact is not None and (exact.is_positive is False or exact.has(sympy.zoo, sympy.nan)):
            return _sub(
                check, "fails", "exact evaluation", f"{name}({k0}) = {exact} is not > 0",
                witness={"k": k0, "value": str(exact)},
            )
    reason = f" ({error})" if error else ""
    return _sub(
        check, "unknown", "sympy assumptions; exact search",
        f"sympy could not prove {name}(k) > 0{reason}; {name}(k) > 0 for k < {COUNTEREXAMPLE_SEARCH} (sampled only)",
    )


def _limit_at_infinity(expr):
    return sympy.limit(expr, _J, sympy.oo)


def _symbolic_to_zero(name, expr):
    check = f"{name}_to_zero"
    parts, error = _guarded(_parity_parts, expr)
    limits = []
    if parts is not None:
        for part in parts:
            value, error = _guarded(_limit_at_infinity, part)
            if value is None:
                break
            limits.append(value)
    if len(limits) == 2:
        if all(value == 0 for value in limits):
            return _sub(check, "holds", "sympy limit", f"{name}(2j) -> 0 and {name}(2j+1) -> 0 as j -> oo")
        for value in limits:
            if value.is_number and value.is_finite is not None and (value.is_infinite or value.is_zero is False):
                if not value.has(sympy.AccumBounds):
                    return _sub(
                        check, "fails", "sympy limit", f"a parity subsequence of {name}(k) tends to {value}, not 0",
                        witness={"limit": str(value)},
                    )
        error = f"limits {[str(v) for v in limits]} are not definite"
    return _sub(check, "unknown", "sympy limit", f"could not decide the limit of {name}(k) ({error})")


def _p_series_comparison(term, nonnegative: bool):
    """Limit comparison with j^-p: True (converges), False (diverges) or None, with the reason."""
    logarithm, error = _guarded(lambda: sympy.limit(-sympy.log(sympy.Abs(term)) / sympy.log(_J), _J, sympy.oo))
    if logarithm is None:
        return None, f"limit of -log|t|/log j failed ({error})"
    if logarithm == sympy.oo:
        return True, "terms decay faster than any power of j"
    if not (logarithm.is_number and logarithm.is_real):
        return None, f"-log|t|/log j -> {logarithm}, not a definite number"
    if logarithm.is_infinite:
        return (False, "terms grow faster than any power") if nonnegative else (None, "terms grow; sign unknown")
    if logarithm > 1:
        return True, f"|terms| <= j^-q eventually for every q < p = {logarithm}, p > 1"
    if not nonnegative:
        return None, f"p = {logarithm} <= 1 but the terms are not proved nonnegative"
    if logarithm < 1:
        return False, f"terms >= j^-q eventually for every q > p = {logarithm}, p < 1"
    ratio, error = _guarded(lambda: sympy.limit(term * _J, _J, sympy.oo))
    if ratio is not None and ratio.is_number and (ratio == sympy.oo or ratio.is_positive):
        return False, f"p = 1 and j*t -> {ratio} > 0: harmonic comparison, diverges"
    return None, f"p = 1 and j*t -> {ratio if ratio is not None else error}: inconclusive"


def _symbolic_series(check, term_expr, terms, *, want_divergence: bool, nonnegative: bool, finite: bool):
    """Sum over k >= 0 of ``term_expr``; verdict only when both methods agree.

    Both methods judge the tail of the series; the sum over every k >= 0 follows only
    when each term is finite (``finite``: proved by sympy for every integer k >= 0),
    since one pole, e.g. 1/(floor(k/2) - 3) at k = 6, makes the sum infinite.
    """
    result = _series_verdict(check, term_expr, terms, want_divergence=want_divergence, nonnegative=nonnegative)
    if result.verdict != "unknown" and not finite:
        return _sub(check, "unknown", result.method,
                    f"the tail {'converges' if (result.verdict == 'holds') != want_divergence else 'diverges'}, "
                    f"but the terms are not proved finite for every integer k >= 0 (a pole would make the sum "
                    f"infinite): {result.detail}", data=result.data)
    return result


def _proved(prop):
    value, _ = _guarded(prop)
    return value is True


def _series_verdict(check, term_expr, terms, *, want_divergence: bool, nonnegative: bool):
    evidence = {"partial_sums": _partial_sums(terms)}
    parts, error = _guarded(_parity_parts, term_expr)
    if parts is None:
        return _sub(check, "unknown", "two methods", f"could not split the series by parity ({error})", data=evidence)
    term, error = _guarded(lambda: sympy.simplify(parts[0] + parts[1]))
    if term is None:
        return _sub(check, "unknown", "two methods", f"could not simplify the series' terms ({error})", data=evidence)
    sympy_answer, sympy_error = _guarded(lambda: sympy.Sum(term, (_J, 0, sympy.oo)).is_convergent())
    sympy_answer = {sympy.true: True, sympy.false: False}.get(sympy_answer, None)
    comparison, comparison_reason = _p_series_comparison(term, nonnegative)
    methods = "sympy Sum.is_convergent and p-series limit comparison"
    evidence.update(
        {
            "term_over_j": str(term),
            "sympy_is_convergent": sympy_answer if sympy_answer is not None else f"undecided ({sympy_error})",
            "p_series_comparison": comparison_reason,
        }
    )
    summary = (
        f"sum_j ({term}): sympy says {'converges' if sympy_answer else 'diverges' if sympy_answer is False else 'undecided'}"
        f"; comparison: {comparison_reason}"
    )
    if sympy_answer is None or comparison is None or sympy_answer != comparison:
        return _sub(check, "unknown", methods, f"methods do not agree or are undecided: {summary}", data=evidence)
    converges = comparison
    if want_divergence:
        if converges:
            return _sub(check, "fails", methods, summary, witness={"series": f"sum_j {term}", "converges": True}, data=evidence)
        if not nonnegative:
            return _sub(check, "unknown", methods, f"diverges, but terms not proved positive: {summary}", data=evidence)
        return _sub(check, "holds", methods, summary, data=evidence)
    if converges:
        return _sub(check, "holds", methods, summary, data=evidence)
    return _sub(check, "fails", methods, summary, witness={"series": f"sum_j {term}", "converges": False}, data=evidence)


def _schedule_expr(schedule):
    expr = getattr(schedule, "expr", None)
    return rationalize(expr) if isinstance(expr, sympy.Basic) else None


def _unknown_all(name, schedule):
    detail = f"schedule {schedule!r} has no recognised kind or sympy expression"
    return [
        _sub(f"{name}_paired", "unknown", "none", detail),
        _sub(f"{name}_positive", "unknown", "none", detail),
        _sub(f"{name}_to_zero", "unknown", "none", detail),
        _sub(f"sum_{name}_diverges", "unknown", "none", detail),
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
        nonpositive, _ = _guarded(lambda: expr.is_nonpositive)
        if nonpositive is True:
            series = _sub(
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
        return _sub("sum_a_over_c_sq_converges", "unknown", "none", "a schedule has no sympy expression")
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


def check_c4(gains) -> CheckResult:
    """Theorem 1's C4 for ``gains = Gains(a, c)``; sub-checks named as in the module docstring."""
    a_checks = _schedule_checks("a", gains.a)
    c_checks = _schedule_checks("c", gains.c)
    checks = [a_checks[0], c_checks[0], a_checks[1], c_checks[1], a_checks[2], c_checks[2],
              a_checks[3], c_checks[3], _ratio_check(gains.a, gains.c)]
    result = combine("C4", checks, method="closed-form p-series rules / symbolic (two methods)")
    data = {
        name: {"kind": getattr(schedule, "kind", None), **dict(getattr(schedule, "spec", {}) or {})}
        for name, schedule in (("a", gains.a), ("c", gains.c))
    }
    return CheckResult(result.name, result.verdict, result.method, result.detail, result.checks, data={"gains": data})


# ---------------------------------------------------------------- C5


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
    result, error = _guarded(_sympy_inverse_moment, variable, power)
    if result is None:
        return _sub(check, "unknown", "sympy integral", f"sympy could not compute {label} ({error})")
    value, divergent = result
    if hand is None:
        return _sub(check, "unknown", "sympy integral", f"{label} = {value} by sympy only (no second method)")
    expected = hand[power - 1]
    agree, _ = _guarded(_same_value, value, expected)
    data = {
        "value": str(value),
        "closed_form": str(expected),
        "value_float": float(value) if value.is_finite else float("inf"),
    }
    method = "sympy integral over the support, checked against the closed form"
    if not agree:
        return _sub(check, "unknown", method, f"sympy gives {label} = {value}, closed form {expected}: disagree", data=data)
    if value.is_finite:
        shown = f"{expected}" if str(expected) == f"{float(value):.6g}" else f"{expected} = {float(value):.6g}"
        return _sub(check, "holds", method, f"{label} = {shown} < oo", data=data)
    witness = {"integral": str(divergent) if divergent is not None else f"{label}", "value": "oo"}
    return _sub(check, "fails", method, f"{label} = oo: {divergent} diverges", witness=witness, data=data)


def _c5_symmetric(variable):
    space = sympy.stats.pspace(variable)
    distribution = getattr(space, "distribution", None)
    if distribution is not None and hasattr(distribution, "dict"):
        law = distribution.dict
        if all(sympy.simplify(p - law.get(-v, 0)) == 0 for v, p in law.items()):
            return _sub("symmetric", "holds", "exact law", f"P(beta = v) = P(beta = -v) for the law {law}")
        return _sub("symmetric", "fails", "exact law", f"the law {law} is not symmetric", witness={"law": str(law)})
    x = sympy.Symbol("x", real=True)
    pdf = sympy.stats.density(variable)(x)
    difference, error = _guarded(lambda: sympy.simplify(pdf - pdf.subs(x, -x)))
    if difference is not None and difference == 0:
        return _sub("symmetric", "holds", "sympy simplify", "the density satisfies pdf(x) = pdf(-x)")
    return _sub("symmetric", "unknown", "sympy simplify", f"could not prove pdf(x) = pdf(-x) ({error or difference})")


def _c5_bounded(variable):
    space = sympy.stats.pspace(variable)
    distribution = getattr(space, "distribution", None)
    if distribution is not None and hasattr(distribution, "dict"):
        values = list(distribution.dict)
        bound = max(abs(v) for v in values)
        return _sub("bounded", "holds", "exact law", f"finitely many values, |beta| <= {bound}", data={"bound": str(bound)})
    support = space.domain.set
    low, high = support.inf, support.sup
    if low.is_finite and high.is_finite:
        bound = sympy.Max(abs(low), abs(high))
        return _sub("bounded", "holds", "support", f"support {support} lies in [-{bound}, {bound}]", data={"bound": str(bound)})
    x = sympy.Symbol("x", real=True)
    pdf = sympy.stats.density(variable)(x)
    positive, error = _guarded(lambda: pdf.is_positive)
    if positive is True and low == -sympy.oo and high == sympy.oo:
        tail, _ = _guarded(
            lambda: sympy.integrate(pdf, (x, 10, sympy.oo)) + sympy.integrate(pdf, (x, -sympy.oo, -10))
        )
        witness = {"support": str(support), "density": str(pdf)}
        if tail is not None:
            witness["P(|beta| > 10)"] = float(tail)
        return _sub(
            "bounded", "fails", "sympy assumptions",
            f"the density {pdf} is positive on all of R: P(|beta| > t) > 0 for every t", witness=witness,
        )
    return _sub("bounded", "unknown", "support", f"support {support} is unbounded; could not show mass beyond every t")


def check_c5(perturbation) -> CheckResult:
    """Theorem 1's C5 for a ``bcast.theory.perturbations`` law: iid, symmetric, bounded, two inverse moments.

    C5 as printed names the Bernoulli ±1 law of eq. (9) and then lists the SPSA
    conditions it meets (symmetric, bounded, E|beta^-1|, E|beta^-2| finite);
    the sub-checks are those conditions, so other laws can be judged too.
    """
    from bcast.theory.perturbations import Bernoulli, Normal, SegmentedUniform, Uniform

    built_in = type(perturbation) in (Bernoulli, SegmentedUniform, Uniform, Normal)
    if built_in:
        iid = _sub(
            "iid", "holds", "construction",
            "every beta_ij(k) is the same fixed transform of its own fresh rng.random doubles "
            "(stream contract, never reused), independent of x(k): one law, independent draws",
        )
    else:
        iid = _sub("iid", "unknown", "none", f"{perturbation!r} is not a built-in sampler")
    variable, error = _guarded(perturbation.sympy_variable)
    if variable is None:
        rest = [_sub(name, "unknown", "none", f"no sympy law ({error})")
                for name in ("symmetric", "bounded", "E_abs_inv_finite", "E_inv_sq_finite")]
        return combine("C5", [iid, *rest])
    checks = [
        iid,
        _c5_symmetric(variable),
        _c5_bounded(variable),
        _c5_moment("E_abs_inv_finite", perturbation, variable, 1),
        _c5_moment("E_inv_sq_finite", perturbation, variable, 2),
    ]
    result = combine("C5", checks, method="exact law (sympy.stats), two methods for the moments")
    data = {"perturbation": perturbation.name, "params": dict(perturbation.params),
            "as_printed_bernoulli": perturbation.name == "bernoulli"}
    return CheckResult(result.name, result.verdict, result.method, result.detail, result.checks, data=data)
