"""Gain schedules a(k), c(k): plain callables of the step k.

Every schedule ``s`` is called as ``s(k)`` with ``k`` an int or an int ndarray
(``k >= 0``) and returns a float or a float ndarray.  It carries

- ``kind``: ``"paired-power-law"``, ``"constant"`` or ``"expression"``;
- ``spec``: a JSON-friendly dict of its parameters (for reports);
- ``expr``: the schedule as an exact sympy expression in the symbol ``K``
  (``k``, integer, nonnegative), for the symbolic checks of C4.

Power laws also carry ``exact``: their parameters as :class:`fractions.Fraction`,
read from the decimal the user typed (or the shortest repr of a float), so the
C4 rules compare exponents exactly (``2*(0.95 - 0.45) == 1`` exactly).

Table 1's gains (reading, docs/readings.md): a(k) = a0/(k/2 + 1 + av)^ap on even k,
held on odd k, with k/2 integer division; c(k) = c0/(k/2 + 1)^cp likewise.
That is ``PairedPowerLaw(a0, av, ap)`` and ``PairedPowerLaw(c0, 0, cp)``.

sympy is imported only when a symbolic form is asked for (``.expr``, ``K``,
expression schedules), so reading the printed gain sets and evaluating power
laws numerically (``bcast simulate`` on a built-in task) never loads it.
"""
from __future__ import annotations

import functools
import math
import re
from fractions import Fraction
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from bcast.errors import InputError

if TYPE_CHECKING:
    import sympy


@functools.lru_cache(maxsize=None)
def step_symbol() -> "sympy.Symbol":
    """``K``: the step symbol ``k`` (integer, nonnegative) of expression schedules and of every ``.expr``."""
    import sympy

    return sympy.Symbol("k", integer=True, nonnegative=True)


def __getattr__(name: str):
    # ``K`` is built on first use so that importing this module does not import sympy.
    if name == "K":
        return step_symbol()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

# Printed numbers of the paper (a0, av, ap, c0, cp), each as a dict.
GAIN_KEYS = ("a0", "av", "ap", "c0", "cp")
TABLE1_GAINS = {"a0": 2.1, "av": 150, "ap": 1.55, "c0": 6, "cp": 0.86}
TABLE2_GAINS = [
    dict(zip(GAIN_KEYS, row))
    for row in (
        (3, 16.5, 0.7, 2, 0.6),
        (4.1, 32, 0.95, 5, 0.36),
        (3.34, 50, 1.2, 7, 0.46),
        (1.1, 12, 0.8, 1.4, 0.26),
        (2.3, 120, 1.8, 1.8, 0.26),
    )
]
CONSENSUS_GAINS = {"a0": 2.2, "av": 450, "ap": 0.95, "c0": 0.26, "cp": 0.16}
TABLE1_E = 0.5
CONSENSUS_E = 1.0
#: All seven printed gain sets, in the paper's order.
PAPER_GAIN_SETS = {
    "table1": TABLE1_GAINS,
    **{f"table2-row{i}": row for i, row in enumerate(TABLE2_GAINS, start=1)},
    "consensus": CONSENSUS_GAINS,
}


def exact_number(name: str, value) -> Fraction:
    """``value`` as an exact Fraction: a str is read as typed, a float by its shortest repr.

    Raises InputError for NaN, infinities and non-numbers.
    """
    if isinstance(value, Fraction):
        return value
    if isinstance(value, (bool, np.bool_)):
        raise InputError(f"{name} must be a number, got {value!r}")
    if isinstance(value, (int, np.integer)):
        return Fraction(int(value))
    if isinstance(value, str):
        return _decimal_fraction(name, value.strip())
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(number):
        raise InputError(f"{name} must be finite, got {value!r}")
    return Fraction(repr(number))


_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d{1,3})?$")
_MAX_NUMBER_CHARS = 40  # typed numbers only; bounds the exact Fraction's size


def decimal_text(value) -> str:
    """A Fraction as its exact decimal text when it terminates (``0.65``, ``450``); else ``n/d``."""
    value = Fraction(value)
    denominator, twos, fives = value.denominator, 0, 0
    while denominator % 2 == 0:
        denominator, twos = denominator // 2, twos + 1
    while denominator % 5 == 0:
        denominator, fives = denominator // 5, fives + 1
    if denominator != 1:
        return f"{value.numerator}/{value.denominator}"
    digits = max(twos, fives)
    scaled = str(abs(value.numerator) * (10**digits // value.denominator)).rjust(digits + 1, "0")
    text = scaled if digits == 0 else f"{scaled[:-digits]}.{scaled[-digits:]}"
    return ("-" if value < 0 else "") + text


def _decimal_fraction(name: str, text: str) -> Fraction:
    """A typed decimal (``"1.55"``, ``"2e-3"``) as an exact Fraction; finite, short."""
    if len(text) > _MAX_NUMBER_CHARS or not _NUMBER.match(text):
        raise InputError(f"{name} must be a finite decimal number, got {text!r}")
    if not math.isfinite(float(text)):
        raise InputError(f"{name} must be finite, got {text!r}")
    return Fraction(text)


def _rational(value: Fraction) -> sympy.Rational:
    import sympy

    return sympy.Rational(value.numerator, value.denominator)


def _as_output(values):
    """A 0-d result as a Python float, anything else as the float ndarray."""
    values = np.asarray(values, dtype=float)
    return float(values) if values.ndim == 0 else values


def _written_number(value: Fraction) -> str:
    """An exact number as grammar text: its decimal, parenthesised when it is negative or a fraction."""
    text = decimal_text(value)
    return f"({text})" if text.startswith("-") or "/" in text else text


class PairedPowerLaw:
    """``scale / (k//2 + 1 + shift) ** exponent``: held on odd k (Table 1's a(k), c(k)).

    Any finite scale and exponent are accepted (so C4 can say *why* a choice
    fails), but the base ``k//2 + 1 + shift`` must be positive for every k,
    i.e. ``shift > -1``; otherwise the schedule is undefined and InputError is
    raised.  User input goes through :func:`bcast.theory.gains.parse_gains`, which is stricter.

    Parameters
    ----------
    scale : number
        The numerator (a0 or c0); read exactly (``0.95`` is 19/20).
    shift : number
        Added to ``k//2 + 1`` (av; 0 for c(k)); must be > -1.
    exponent : number
        The power (ap or cp).
    """

    kind = "paired-power-law"

    def __init__(self, scale, shift, exponent):
        self.exact = {
            "scale": exact_number("scale", scale),
            "shift": exact_number("shift", shift),
            "exponent": exact_number("exponent", exponent),
        }
        if self.exact["shift"] <= -1:
            raise InputError(f"shift must be > -1 so that k//2 + 1 + shift > 0 for all k, got {shift!r}")
        self.scale = float(self.exact["scale"])
        self.shift = float(self.exact["shift"])
        self.exponent = float(self.exact["exponent"])
        self.spec = {"scale": self.scale, "shift": self.shift, "exponent": self.exponent}

    def __call__(self, k):
        j = np.asarray(k) // 2
        with np.errstate(all="ignore"):
            return _as_output(self.scale / np.power(j + (1.0 + self.shift), self.exponent))

    @property
    def text(self) -> str:
        """The schedule written in the parser's grammar (the form the kernel's certificates carry)."""
        scale, shift, exponent = (_written_number(self.exact[key]) for key in ("scale", "shift", "exponent"))
        return f"{scale}/(k//2 + 1 + {shift})**{exponent}"

    @property
    def expr(self) -> sympy.Expr:
        """The schedule as an exact sympy expression in k (the searchers' form)."""
        import sympy

        scale, shift, exponent = (_rational(self.exact[key]) for key in ("scale", "shift", "exponent"))
        return scale / (sympy.floor(step_symbol() / 2) + 1 + shift) ** exponent

    def __repr__(self):
        return f"PairedPowerLaw(scale={self.scale!r}, shift={self.shift!r}, exponent={self.exponent!r})"


class SpallSchedule(PairedPowerLaw):
    """Spall's practical SPSA gain form, paired: ``scale / (k//2 + 1 + shift) ** exponent``.

    Spall's guideline a_j = a/(j+1+A)^alpha, c_j = c/(j+1)^gamma with
    alpha = 0.602, gamma = 0.101 (the paper's ref. 28, Sections 7.5.1–7.5.2),
    applied with j = k//2 as in Table 1.  Only the ``spec`` differs from
    :class:`PairedPowerLaw` (it names the family).
    """

    def __init__(self, scale, shift, exponent):
        super().__init__(scale, shift, exponent)
        self.spec = {**self.spec, "family": "spall"}


def spall_gains(a, A, c, alpha=0.602, gamma=0.101) -> "Gains":
    """Spall's practical gains a(k) = a/(k//2+1+A)^alpha, c(k) = c/(k//2+1)^gamma."""
    return Gains(SpallSchedule(a, A, alpha), SpallSchedule(c, 0, gamma))


class Constant:
    """``value`` at every k (C4 needs a -> 0, so a constant never satisfies it).

    Parameters
    ----------
    value : number
        The constant; read exactly.
    """

    kind = "constant"

    def __init__(self, value):
        self.exact = {"value": exact_number("value", value)}
        self.value = float(self.exact["value"])
        self.spec = {"value": self.value}

    def __call__(self, k):
        return _as_output(np.full(np.shape(k), self.value))

    @property
    def text(self) -> str:
        """The schedule written in the parser's grammar."""
        return _written_number(self.exact["value"])

    @property
    def expr(self) -> sympy.Expr:
        """The constant as an exact sympy number."""
        return _rational(self.exact["value"])

    def __repr__(self):
        return f"Constant({self.value!r})"


def rationalize(expr: sympy.Expr) -> sympy.Expr:
    """Replace each sympy Float by the exact decimal it prints as (0.95 -> 19/20)."""
    import sympy

    floats = expr.atoms(sympy.Float)
    return expr.xreplace({f: sympy.Rational(str(f)) for f in floats}) if floats else expr


class ExpressionSchedule:
    """A user expression in ``k``, through the safe parser (``bcast.theory.parser``).

    E.g. ``"2.1/(floor(k/2)+151)**1.55"`` (Table 1's a(k)).  ``expr`` is the
    parsed expression with decimals read as exact rationals; the numeric
    callable is compiled by ``bcast.theory.codegen`` (the one place sympy becomes
    numpy).  Evaluation never warns; overflow gives inf/nan as data.

    Parameters
    ----------
    text : str
        The schedule in k, e.g. ``"2.1/(k//2 + 151)**1.55"`` (``//`` is floor division).
    """

    kind = "expression"

    def __init__(self, text: str):
        from bcast.theory.codegen import compile_expression
        from bcast.theory.parser import parse_expression

        if not isinstance(text, str):
            raise InputError(f"gain expression must be text, got {text!r}")
        self.text = text
        k = step_symbol()
        self.expr = rationalize(parse_expression(text, {"k": k}))
        self.spec = {"expression": text}
        self._compiled = compile_expression(self.expr, (k,))

    def __call__(self, k):
        k = np.asarray(k)
        with np.errstate(all="ignore"):
            values = self._compiled(k.astype(float)[..., None])
        return _as_output(np.broadcast_to(np.asarray(values, dtype=float), k.shape))

    def __repr__(self):
        return f"ExpressionSchedule({self.text!r})"


class Gains(NamedTuple):
    """The pair of schedules of eq. (4)/(8): step gain a(k) and perturbation gain c(k).

    Parameters
    ----------
    a, c : schedule
        The schedules, bcast's own (:class:`PairedPowerLaw`, :class:`Constant`, :class:`ExpressionSchedule`);
        a plain callable is refused where C4 is checked, since C4 needs a schedule's exact form.
    """

    a: object
    c: object


def schedule_spec(schedule) -> dict:
    """``{"kind": ..., **schedule.spec}``: one schedule described for reports and JSON."""
    return {**dict(getattr(schedule, "spec", {}) or {}), "kind": getattr(schedule, "kind", None)}


def gains_spec(gains) -> dict:
    """``{"a": schedule_spec(a), "c": schedule_spec(c)}``: the gains described for reports and JSON."""
    return {"a": schedule_spec(gains.a), "c": schedule_spec(gains.c)}


#: What to pass for gains, in refusals (every form :func:`as_gains` takes).
GAINS_FORMS = ("Gains(a, c) of bcast schedules (bcast.PairedPowerLaw(scale, shift, exponent), bcast.Constant(value), "
               "bcast.ExpressionSchedule('2.1/(k//2+151)**1.55')), a text like a0=2.1,av=150,ap=1.55,c0=6,cp=0.86 "
               "(keys left out keep the task's values) or a dict of those keys")


def is_schedule(schedule) -> bool:
    """Whether ``schedule`` is a bcast schedule: callable with ``kind``, ``spec`` and ``expr`` (the module docstring).

    A plain callable (a lambda, a function) is not: C4 needs the exact form ``expr``.
    """
    return callable(schedule) and all(hasattr(schedule, name) for name in ("kind", "spec", "expr"))


def checked_gains(gains: "Gains") -> "Gains":
    """``gains`` when both schedules are bcast schedules (:func:`is_schedule`); InputError (one line) otherwise."""
    for name, schedule in zip(("a", "c"), gains):
        if not is_schedule(schedule):
            what = getattr(schedule, "__name__", None) or type(schedule).__name__
            raise InputError(f"gains: {name}(k) is a plain {'callable' if callable(schedule) else 'value'} ({what}), "
                             f"not a bcast schedule, so C4 could not be checked; pass {GAINS_FORMS}")
    return gains


def as_gains(value, defaults=None) -> "Gains":
    """Gains from what a user may pass (:data:`GAINS_FORMS`).

    ``value``: :class:`Gains` (or a pair) of bcast schedules, ``"a0=..,av=..,ap=..,c0=..,cp=.."``
    or a dict of those keys.  ``defaults`` (a dict of the five keys, the task's default gains)
    fills the keys a text or dict leaves out, so ``"ap=0.9"`` changes only ap; without it all
    five are needed.  A plain callable schedule is refused (:func:`checked_gains`).
    """
    if isinstance(value, tuple) and len(value) == 2:
        return checked_gains(Gains(*value))
    if isinstance(value, str):
        return parse_gains(value, defaults=defaults)
    if isinstance(value, dict):
        unknown = sorted(set(map(str, value)) - set(GAIN_KEYS))
        if unknown:
            raise InputError(f"gains: unknown key {unknown[0]!r}; expected {', '.join(GAIN_KEYS)}")
        if not value:
            raise InputError("gains: the dict is empty; give some of " + ", ".join(GAIN_KEYS))
        return parse_gains(",".join(f"{key}={value[key]}" for key in GAIN_KEYS if key in value), defaults=defaults)
    if callable(value):
        raise InputError(f"gains is one callable ({getattr(value, '__name__', type(value).__name__)}); pass {GAINS_FORMS}")
    raise InputError(f"gains must be {GAINS_FORMS}; got {type(value).__name__}")


def default_note(gains: "Gains", defaults: dict, source: str) -> str | None:
    """Which schedules of ``gains`` are the defaults ``defaults`` (Table 1-form keys), as a report says it:
    ``"default: <source>"`` (both), ``"default a: ..."`` or ``"default c: ..."``, else None."""
    specs = gains_spec(gains)
    default = gains_spec(paper_gains(**defaults))
    same = tuple(name for name in ("a", "c") if specs[name] == default[name])
    which = {("a", "c"): "", ("a",): " a", ("c",): " c"}.get(same)
    return None if which is None else f"default{which}: {source}"


def paper_gains(a0, av, ap, c0, cp) -> Gains:
    """Table 1's form: a(k) = a0/(k//2+1+av)^ap, c(k) = c0/(k//2+1)^cp (reading: k//2).

    The reading of k/2 as integer division is docs/readings.md: integer-k-over-2.

    Parameters
    ----------
    a0, av, ap : number
        The scale, shift and exponent of a(k).
    c0, cp : number
        The scale and exponent of c(k).

    Returns
    -------
    Gains
        Two :class:`PairedPowerLaw` schedules.
    """
    return Gains(PairedPowerLaw(a0, av, ap), PairedPowerLaw(c0, 0, cp))


def gains_spec_string(values: dict) -> str:
    """``{"a0": 2.1, ...}`` -> ``"a0=2.1,av=150,ap=1.55,c0=6,cp=0.86"`` (parse_gains' format)."""
    missing = [key for key in GAIN_KEYS if key not in values]
    if missing:
        raise InputError(f"gains are missing {', '.join(missing)}")
    return ",".join(f"{key}={values[key]}" for key in GAIN_KEYS)


def parse_gains(text: str, defaults=None) -> Gains:
    """Parse ``"a0=2.1,av=150,ap=1.55,c0=6,cp=0.86"`` into Table 1-form :class:`Gains`.

    Each key at most once; plain decimal numbers; a0, c0 > 0 (gains are positive),
    av, ap, cp >= 0 (no negative values: a negative shift or exponent is refused as
    user input).  Exponents outside C4's range (e.g. ap > 1) are accepted: that is for
    ``check_c4`` to report.  Keys left out are taken from ``defaults`` (a dict of the five
    keys, e.g. the task's default gains: ``"ap=0.9"`` changes only ap); without
    ``defaults`` all five are needed.
    """
    if not isinstance(text, str):
        raise InputError(f"gains must be text like a0=2.1,av=150,ap=1.55,c0=6,cp=0.86, got {text!r}")
    values: dict[str, Fraction] = {}
    for item in text.split(","):
        item = item.strip()
        if "=" not in item:
            raise InputError(f"gains: expected key=value, got {item!r} (format a0=..,av=..,ap=..,c0=..,cp=..)")
        key, _, raw = (part.strip() for part in item.partition("="))
        if key not in GAIN_KEYS:
            raise InputError(f"gains: unknown key {key!r}; expected {', '.join(GAIN_KEYS)}")
        if key in values:
            raise InputError(f"gains: duplicate key {key!r}")
        value = _decimal_fraction(f"gains: {key}", raw)
        if key in ("a0", "c0") and value <= 0:
            raise InputError(f"gains: {key} must be > 0, got {raw}")
        if value < 0:
            raise InputError(f"gains: {key} must be >= 0, got {raw}")
        values[key] = value
    missing = [key for key in GAIN_KEYS if key not in values]
    if missing and defaults is None:
        raise InputError(f"gains: missing {', '.join(missing)}")
    for key in missing:
        values[key] = exact_number(f"gains: {key}", defaults[key])
    return paper_gains(*(values[key] for key in GAIN_KEYS))
