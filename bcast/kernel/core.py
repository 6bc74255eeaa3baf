"""The kernel's core: certificates, the rules that check them, and what a condition's verdict needs.

A **bundle** is the certificate of one condition's verdict (``Verdict.certificate``)::

    {"kernel": 1, "condition": "C1", "verdict": "holds",
     "task": {"J": text, "N": N, "n": n, "targets": [[decimal, ...], ...] | null, "box": [[lo, hi], ...] | null},
     "gains": {"a": text, "c": text},            # C4
     "perturbation": {"law": name, ...},          # C5
     "proofs": [{"rule": name, "statement": text, "proves": [[part, verdict], ...], "data": {...}}, ...]}

J and the schedules are the user's own text, parsed here by the whitelist parser
(:mod:`.syntax`); numbers are exact rationals written as text (``"21/10"``, ``"0.5"``).  Each
proof names a rule of :data:`RULES`; the rule re-derives everything from the text and its data
and returns the **conclusions** it establishes, ``(part, verdict, facts)``.  The proof's
``proves`` must be exactly those conclusions, and its ``statement`` exactly the kernel's own
wording of them (:func:`statement`), so a certificate cannot claim in words more than it proves.

The verdict of the condition then follows from the conclusions by :data:`CONDITIONS`: e.g. C4
holds when all nine parts hold and fails when one part fails.  :func:`check_bundle` returns the
conclusions or raises :class:`Rejected` with the reason; it never trusts the searchers: it takes
only text and numbers from the bundle.
"""
from __future__ import annotations

import time
from fractions import Fraction
from typing import Callable, NamedTuple

from flint import fmpq

from bcast.errors import InputError
from bcast.kernel import syntax
from bcast.kernel.reals import Iv, NotCertain, precision

__all__ = ["KERNEL_VERSION", "Rejected", "Conclusion", "Rule", "RULES", "CONDITIONS", "Context", "check_bundle",
           "statement", "number", "rule", "Session", "decided"]

KERNEL_VERSION = 1
#: Seconds the kernel may spend on one bundle.
BUNDLE_SECONDS = 120.0


class Rejected(Exception):
    """A certificate that does not check; the message says which and why."""


class Conclusion(NamedTuple):
    """What a rule establishes: ``part`` (a sub-check's name) ``verdict`` ("holds"/"fails"), with ``facts``."""

    part: str
    verdict: str
    facts: dict


class Rule(NamedTuple):
    """A named rule: which condition it serves, ``check(data, ctx) -> [Conclusion]``, and its title."""

    name: str
    condition: str
    check: Callable
    title: str = ""


RULES: dict = {}


def rule(name: str, condition: str, title: str = ""):
    """Register a rule (used by the rule modules); ``title`` says in a few words how it decides."""
    def register(function):
        if name in RULES:
            raise ValueError(f"rule {name} registered twice")
        RULES[name] = Rule(name, condition, function, title)
        return function
    return register


# ------------------------------------------------------------------ what each verdict needs

def _all_hold(parts):
    return lambda conclusions: all((p, "holds") in conclusions for p in parts)


def _any_fails(parts):
    return lambda conclusions: any((p, "fails") in conclusions for p in parts)


C4_PARTS = ("a_paired", "c_paired", "a_positive", "c_positive", "a_to_zero", "c_to_zero", "sum_a_diverges",
            "sum_c_diverges", "sum_a_over_c_sq_converges")
C5_PARTS = ("iid", "symmetric", "bounded", "E_abs_inv_finite", "E_inv_sq_finite")

#: condition -> {verdict: test on the set of (part, verdict) pairs the proofs established}.
CONDITIONS = {
    "C1": {"holds": _all_hold(("twice_differentiable", "hessian_bounded")),
           "fails": _any_fails(("twice_differentiable", "hessian_bounded"))},
    "C3": {"holds": lambda c: ("asymptotically_stable", "holds") in c and ("minimiser_global", "holds") in c,
           "fails": _any_fails(("asymptotically_stable", "minimiser_global", "minimiser_differentiable",
                                "each_minimiser_stable"))},
    "C4": {"holds": _all_hold(C4_PARTS), "fails": _any_fails(C4_PARTS)},
    "C5": {"holds": _all_hold(C5_PARTS), "fails": _any_fails(C5_PARTS)},
}

#: The wording of each conclusion: part -> (holds, fails); {D} is the domain, {facts} the facts.
WORDING = {
    "twice_differentiable": ("J is C^2 on {D}", "J is not C^2 on {D} {where}"),
    "hessian_bounded": ("||nabla^2 J(x)||_2 <= {omega_0} for all x in {D}",
                        "no omega_0 bounds ||nabla^2 J(x)||_2 on {D} {where}"),
    "critical_points_found": ("x* is the only critical point of J", "J has no isolated critical point"),
    "critical_point_in_box": ("nabla J has exactly one zero x* {where}", "nabla J has no zero {where}"),
    "gradient_zero": ("nabla J(x*) = 0", "nabla J(x*) != 0"),
    "minimiser_positive_definite": ("nabla^2 J(x*) is positive definite", "nabla^2 J(x*) is not PSD"),
    "hessian_nonsingular": ("nabla^2 J(x*) is nonsingular", "nabla^2 J(x*) is singular"),
    "asymptotically_stable": ("x* {where} is an asymptotically stable equilibrium of z' = -nabla J(z)",
                              "no equilibrium of z' = -nabla J(z) is asymptotically stable {where}"),
    "minimiser_global": ("x* is a global minimiser of J{unique}", "J has no global minimiser {where}"),
    "minimiser_differentiable": ("J is differentiable at its minimiser", "J is not differentiable at its global "
                                 "minimiser x* {where}, which is therefore not an equilibrium"),
    "each_minimiser_stable": ("every global minimiser of J is an asymptotically stable equilibrium of z' = -nabla J(z) "
                              "{where}", "J has no global minimiser, or one that is not an asymptotically stable "
                              "equilibrium of z' = -nabla J(z) {where}"),
    "a_paired": ("a(2j) = a(2j+1) for every j (a depends on k only through k//2)", "a is not paired {where}"),
    "c_paired": ("c(2j) = c(2j+1) for every j (c depends on k only through k//2)", "c is not paired {where}"),
    "a_positive": ("a(k) > 0 for every k >= 0", "a(k) > 0 fails {where}"),
    "c_positive": ("c(k) > 0 for every k >= 0", "c(k) > 0 fails {where}"),
    "a_to_zero": ("a(k) -> 0 {where}", "a(k) does not tend to 0 {where}"),
    "c_to_zero": ("c(k) -> 0 {where}", "c(k) does not tend to 0 {where}"),
    "sum_a_diverges": ("sum_k a(k) = oo {where}", "sum_k a(k) < oo {where}"),
    "sum_c_diverges": ("sum_k c(k) = oo {where}", "sum_k c(k) < oo {where}"),
    "sum_a_over_c_sq_converges": ("sum_k (a(k)/c(k))^2 < oo {where}", "sum_k (a(k)/c(k))^2 = oo {where}"),
    "iid": ("the beta_ij(k) are i.i.d. (bcast's draws, an axiom of the trusted base)", "the beta_ij(k) are not i.i.d."),
    "symmetric": ("the law of beta is symmetric {where}", "the law of beta is not symmetric {where}"),
    "bounded": ("beta is bounded {where}", "beta is not bounded {where}"),
    "E_abs_inv_finite": ("E|1/beta| < oo {where}", "E|1/beta| = oo {where}"),
    "E_inv_sq_finite": ("E beta^-2 < oo {where}", "E beta^-2 = oo {where}"),
}


def statement(conclusions, domain: str) -> str:
    """The kernel's wording of a list of conclusions (the ``statement`` every proof must carry)."""
    parts = []
    for c in conclusions:
        holds, fails = WORDING.get(c.part, (f"{c.part} holds {{where}}", f"{c.part} fails {{where}}"))
        facts = {"D": domain, "where": "", "unique": "", **{k: v for k, v in c.facts.items() if isinstance(v, str)}}
        facts["unique"] = ", the only one" if c.facts.get("unique") == "yes" else ""
        text = holds if c.verdict == "holds" else fails
        try:
            parts.append(text.format(**facts).strip())
        except (KeyError, IndexError):
            parts.append(text)
    return "; ".join(parts)


# ------------------------------------------------------------------ reading the bundle


def number(text) -> fmpq:
    """An exact rational written as text (``"21/10"``, ``"0.5"``, ``"-3"``); anything else is rejected."""
    if not isinstance(text, str) or len(text) > 2000:
        raise Rejected(f"a number must be text, got {type(text).__name__}")
    try:
        q = Fraction(text)
    except (ValueError, ZeroDivisionError):
        raise Rejected(f"{text[:40]!r} is not an exact rational") from None
    return fmpq(q.numerator, q.denominator)


def rational_text(q) -> str:
    """An fmpq (or Fraction) as the text :func:`number` reads back exactly."""
    return str(q.p) if getattr(q, "q", 2) == 1 else f"{q.p}/{q.q}" if hasattr(q, "p") else str(Fraction(q))


class Context:
    """The written task, schedules, law and domain of one bundle, parsed by the kernel itself."""

    def __init__(self, bundle: dict, seconds: float = BUNDLE_SECONDS):
        self.bundle = bundle
        self.deadline = time.monotonic() + seconds
        self._tree = None
        self._order = None
        self._schedules = {}

    def tick(self) -> None:
        """Reject once the bundle's time is spent (called in every loop that can be long)."""
        if time.monotonic() > self.deadline:
            raise Rejected(f"the kernel's budget of {BUNDLE_SECONDS:g} s for this certificate ran out")

    # -- the task
    @property
    def task(self) -> dict:
        task = self.bundle.get("task")
        if not isinstance(task, dict):
            raise Rejected("the certificate has no task")
        return task

    @property
    def size(self) -> tuple:
        N, n = self.task.get("N"), self.task.get("n")
        if not (isinstance(N, int) and isinstance(n, int) and N >= 1 and n >= 1 and N * n <= 10**6):
            raise Rejected("the task's N and n must be positive integers")
        return N, n

    @property
    def names(self) -> list:
        """The coordinates x_<i>_<d>, robot-major."""
        N, n = self.size
        return [f"x_{i}_{d}" for i in range(1, N + 1) for d in range(1, n + 1)]

    @property
    def order(self) -> dict:
        """Each coordinate's position in the robot-major order."""
        if self._order is None:
            self._order = {name: k for k, name in enumerate(self.names)}
        return self._order

    @property
    def tree(self):
        if self._tree is None:
            targets = self.task.get("targets")
            if targets is not None:
                N, n = self.size
                if not (isinstance(targets, list) and len(targets) == N and all(
                        isinstance(r, list) and len(r) == n for r in targets)):
                    raise Rejected("the targets must be N rows of n numbers")
                targets = [[Fraction(str(number(v))) for v in row] for row in targets]
            text = self.task.get("J")
            try:
                self._tree = syntax.parse(text, robots=self.size, targets=targets)
            except InputError as error:
                raise Rejected(f"the task's text does not parse: {error}") from None
        return self._tree

    @property
    def box(self):
        """The domain as {name: Iv}: R^{nN} when the task has no box."""
        box = self.task.get("box")
        if box is None:
            return {name: Iv.whole() for name in self.names}
        if not (isinstance(box, list) and len(box) == len(self.names)):
            raise Rejected("the box must give [lo, hi] for every coordinate")
        out = {}
        for name, pair in zip(self.names, box):
            lo, hi = number(pair[0]), number(pair[1])
            if not lo <= hi:
                raise Rejected("a box with lo > hi")
            out[name] = Iv.of(lo, hi)
        return out

    @property
    def domain_text(self) -> str:
        box = self.task.get("box")
        m = len(self.names)
        if box is None:
            return f"R^{m}"
        ends = {(str(p[0]), str(p[1])) for p in box}
        if len(ends) == 1:
            lo, hi = ends.pop()
            return f"[{lo}, {hi}]^{m}"
        return "the box " + ", ".join(f"[{p[0]}, {p[1]}]" for p in box)

    def in_domain(self, point: dict) -> bool:
        box = self.task.get("box")
        if box is None:
            return True
        return all(number(p[0]) <= point[name] <= number(p[1]) for name, p in zip(self.names, box))

    def point(self, values, what: str = "point") -> dict:
        """A point of R^{nN} from the data: a list of exact rationals, one per coordinate."""
        if not (isinstance(values, list) and len(values) == len(self.names)):
            raise Rejected(f"the {what} must have one coordinate per variable")
        return dict(zip(self.names, (number(v) for v in values)))

    # -- the schedules
    def schedule(self, which: str):
        if which not in self._schedules:
            gains = self.bundle.get("gains")
            if not isinstance(gains, dict) or not isinstance(gains.get(which), str):
                raise Rejected(f"the certificate has no text for the schedule {which}(k)")
            try:
                self._schedules[which] = syntax.parse(gains[which], variables=("k",))
            except InputError as error:
                raise Rejected(f"the schedule {which}(k) does not parse: {error}") from None
        return self._schedules[which]


# ------------------------------------------------------------------ checking


def _pairs(proves) -> list:
    if not isinstance(proves, list) or not all(isinstance(p, list) and len(p) == 2 for p in proves):
        raise Rejected("'proves' must list [part, verdict] pairs")
    return [tuple(p) for p in proves]


def run_rule(name, data, ctx: Context, condition: str) -> list:
    """The conclusions rule ``name`` establishes from ``data`` (Rejected when it does not)."""
    spec = RULES.get(name)
    if spec is None:
        raise Rejected(f"unknown rule {name!r}")
    if spec.condition != condition:
        raise Rejected(f"rule {name} proves {spec.condition}, not {condition}")
    if not isinstance(data, dict):
        raise Rejected(f"{name}: data must be an object")
    try:
        with precision():
            return spec.check(data, ctx)
    except NotCertain as doubt:
        raise Rejected(f"{name}: not certain: {doubt}") from None
    except (ArithmeticError, ValueError, KeyError, TypeError, IndexError, RecursionError) as error:
        raise Rejected(f"{name}: {type(error).__name__}: {error}") from None


def _domain(ctx: Context, condition: str) -> str:
    return ctx.domain_text if condition in ("C1", "C3") else ""


def check_proof(proof: dict, ctx: Context, condition: str) -> list:
    """The conclusions of one proof, after checking that it says exactly what its rule establishes."""
    if not isinstance(proof, dict):
        raise Rejected("a proof must be an object")
    name = proof.get("rule")
    conclusions = run_rule(name, proof.get("data", {}), ctx, condition)
    claimed = _pairs(proof.get("proves"))
    established = [(c.part, c.verdict) for c in conclusions]
    if sorted(claimed) != sorted(established):
        raise Rejected(f"{name} establishes {established}, but the certificate claims {claimed}")
    wording = statement(conclusions, _domain(ctx, condition))
    if proof.get("statement") != wording:
        raise Rejected(f"{name}: the statement does not match what the rule proves (expected {wording!r})")
    return conclusions


def decided(condition: str, conclusions) -> str | None:
    """The condition's verdict that ``conclusions`` establish ("holds", "fails"), or None."""
    pairs = {(c.part, c.verdict) for c in conclusions}
    for verdict in ("fails", "holds"):
        if CONDITIONS[condition][verdict](pairs):
            if verdict == "holds" and condition == "C3":
                try:
                    _same_minimiser(conclusions)
                except Rejected:
                    continue
            return verdict
    return None


class Session:
    """A searcher's use of the kernel: each proposed proof is checked as it is made.

    ``base`` is the bundle without its proofs (``kernel``, ``condition``, ``task``/``gains``/
    ``perturbation``).  :meth:`prove` runs a rule and keeps the proof only when it checks;
    :meth:`bundle` is the certificate of what was proven.  Nothing the searcher says is kept
    but the data the rules re-check.
    """

    def __init__(self, base: dict, seconds: float = BUNDLE_SECONDS, ctx=None):
        self.base = {"kernel": KERNEL_VERSION, **base}
        self.condition = self.base["condition"]
        self.ctx = Context(self.base, seconds) if ctx is None else ctx  # ctx: a part of J (rules_separable.Part)
        self.proofs, self.conclusions, self.rejections = [], [], []  # rejections: (aim, reason)

    def prove(self, name: str, data: dict, aim=()):
        """The conclusions of rule ``name`` on ``data`` (the proof is kept), or None (the reason is kept).

        ``aim``: the parts the proposal was for, so a rejection is reported beside them.
        """
        try:
            conclusions = run_rule(name, data, self.ctx, self.condition)
        except Rejected as rejected:
            self.rejections.append((tuple(aim), str(rejected)))
            return None
        self.proofs.append({"rule": name, "statement": statement(conclusions, _domain(self.ctx, self.condition)),
                            "proves": [[c.part, c.verdict] for c in conclusions], "data": data})
        self.conclusions += conclusions
        return conclusions

    @property
    def verdict(self) -> str | None:
        return decided(self.condition, self.conclusions)

    def bundle(self) -> dict | None:
        """The certificate: the condition's verdict if the proofs decide it, else a partial one (None if empty)."""
        if not self.proofs:
            return None
        return {**self.base, "verdict": self.verdict or "partial", "proofs": list(self.proofs)}


def check_bundle(bundle: dict, seconds: float = BUNDLE_SECONDS, partial: bool = False) -> list:
    """The conclusions of a condition's certificate; raises :class:`Rejected` when it does not check.

    ``partial``: the proofs of some sub-checks of an undecided condition (the condition's verdict
    is then not derived).
    """
    if not isinstance(bundle, dict):
        raise Rejected("a certificate must be an object")
    if bundle.get("kernel") != KERNEL_VERSION:
        raise Rejected(f"unknown kernel version {bundle.get('kernel')!r}")
    condition, verdict = bundle.get("condition"), bundle.get("verdict")
    if condition not in CONDITIONS or verdict not in ("holds", "fails"):
        raise Rejected(f"no rule decides {condition!r} {verdict!r}")
    proofs = bundle.get("proofs")
    if not isinstance(proofs, list) or not proofs:
        raise Rejected("the certificate has no proofs")
    ctx = Context(bundle, seconds)
    conclusions = []
    for proof in proofs:
        conclusions += check_proof(proof, ctx, condition)
        ctx.tick()
    pairs = {(c.part, c.verdict) for c in conclusions}
    if partial:
        return conclusions
    if not CONDITIONS[condition][verdict](pairs):
        raise Rejected(f"the proofs establish {sorted(pairs)}, which do not make {condition} {verdict}")
    if condition == "C3" and verdict == "holds":
        _same_minimiser(conclusions)
    return conclusions


def _same_minimiser(conclusions) -> None:
    """C3 holds only when the stable equilibrium and the global minimiser are the same certified point, and that
    minimiser is J's only one or every global minimiser is shown asymptotically stable (docs/readings.md:
    c3-minimiser: "when J has several global minimisers, each one must be")."""
    stable = {c.facts.get("x_star") for c in conclusions if (c.part, c.verdict) == ("asymptotically_stable", "holds")}
    minimal = {c.facts.get("x_star"): c.facts.get("unique") for c in conclusions
               if (c.part, c.verdict) == ("minimiser_global", "holds")}
    shared = stable & set(minimal)
    if not shared or None in shared:
        raise Rejected("the asymptotically stable point and the global minimiser are not shown to be the same x*")
    each = ("each_minimiser_stable", "holds") in {(c.part, c.verdict) for c in conclusions}
    if not each and not any(minimal[x] == "yes" for x in shared):
        raise Rejected("x* is a global minimiser, but not shown to be the only one, and the other global minimisers "
                       "are not shown asymptotically stable")
