"""The certifier of C1: kernel proofs that J (as written) is C^2 with a bounded Hessian, or is not.

Proposals, in order (each checked by the kernel as it is made; the first that decides wins):

1. a rational point where the written J is undefined (``c1.undefined-point``): the zeros of the
   written tree's divisors, log arguments, roots and fractional-power bases (exact zeros from
   sympy, then rational points just beside them where a root's or log's argument is negative);
2. a kink (``c1.kink``) at an exact zero of an abs/min/max argument or of a root's argument,
   along the coordinate axes;
3. for a polynomial J, a Hessian entry that grows along a line (``c1.polynomial-growth``);
4. termwise bounds (``c1.terms``): each written term as a polynomial of degree <= 2, by the
   profile rules, or by interval jets over a bisection of the domain (the whole space first).

The search's own verdict (:mod:`.c1`) supplies further candidate points: its exact singular
point, its kink and its growth direction.
"""
from __future__ import annotations

from fractions import Fraction

import numpy as np

from bcast.kernel import algebra, syntax
from bcast.kernel.evaluate import jets
from bcast.kernel.reals import Iv, NotCertain, precision
from bcast.theory.conditions.certify import reconcile, session

__all__ = ["certify_c1", "certify_c1_expanded", "prepass_c1", "finish_c1", "written_singular_parts", "cover_tree", "MAX_COVER_LEAVES", "TERM_PROPOSERS",
           "FAILURE_PROPOSERS", "C1_EXPLAINERS"]

#: How C1 is read (as printed).
READING = "checked as printed: |nabla^2 J(x)| <= omega_0 for all x of the domain"
#: What the certified omega_0 bounds.
OMEGA_NORM = ("spectral norm, bounded by the largest absolute row sum of the termwise Hessian bounds (exact, "
              "rounded up to a decimal)")
#: Leaves a searched bisection tree may have (the kernel re-checks every one).
MAX_COVER_LEAVES = 256
#: Depth of a searched bisection.
MAX_COVER_DEPTH = 12


def _text(q: Fraction) -> str:
    return str(q.numerator) if q.denominator == 1 else f"{q.numerator}/{q.denominator}"


def _rational(value):
    """A sympy number, a float or text as an exact Fraction when it is rational, else None."""
    try:
        if isinstance(value, float):
            return Fraction(value) if np.isfinite(value) else None
        if getattr(value, "is_Rational", False):
            return Fraction(int(value.p), int(value.q))
        if isinstance(value, str):
            return Fraction(value)
    except (ValueError, ZeroDivisionError):
        return None
    return None


def _point(values) -> list | None:
    out = [_rational(v) for v in values]
    return None if any(v is None for v in out) else [_text(v) for v in out]


def written_singular_parts(tree) -> list:
    """``(node, kind)`` for every place the written tree can leave its domain or its smoothness.

    kind: ``pole`` (a divisor, a negative power's base), ``branch`` (a root's, log's or
    fractional power's argument), ``kink`` (abs, floor; min/max as the difference of two args).
    """
    from bcast.kernel.evaluate import exact_exponent

    found = []
    for node in tree.root.walk():
        if node.op in ("div", "floordiv") and node.args[1].variables():
            found.append((node.args[1], "pole"))
        elif node.op == "pow" and node.args[0].variables():
            e = exact_exponent(node.args[1])
            if e is None or e.q != 1:
                found.append((node.args[0], "branch"))
            elif e < 0:
                found.append((node.args[0], "pole"))
        elif node.op == "call" and node.value in ("sqrt", "log", "log1p") and node.args[0].variables():
            found.append((node.args[0], "branch"))
        elif node.op == "call" and node.value in ("abs", "floor") and node.args[0].variables():
            found.append((node.args[0], "kink"))
        elif node.op == "call" and node.value in ("min", "max"):
            found.append((node, "kink"))
    return found


def _reference(task) -> list:
    return [Fraction(repr(float(v))) for v in np.asarray(task.x0, float).ravel()]


def _rational_roots(expr, symbols, reference):
    """Rational points where the sympy polynomial ``expr`` vanishes: one variable free, the others at ``reference``."""
    import sympy

    used = [s for s in symbols if s in expr.free_symbols]
    for s in used:
        others = {o: sympy.Rational(reference[symbols.index(o)].numerator, reference[symbols.index(o)].denominator)
                  for o in used if o is not s}
        try:
            poly = sympy.Poly(expr.xreplace(others), s)
        except sympy.PolynomialError:
            return
        if poly.degree() < 1 or poly.degree() > 8:
            continue
        for root in sympy.roots(poly, filter="Q"):
            point = [sympy.Rational(r.numerator, r.denominator) for r in reference]
            point[symbols.index(s)] = root
            for o, v in others.items():
                point[symbols.index(o)] = v
            yield [_text(Fraction(int(v.p), int(v.q))) for v in point]


#: Functions f with f(u) = 0 exactly where u = 0 (or, for log, u = 1).
_ZERO_AT = {"sin": 0, "tan": 0, "atan": 0, "tanh": 0, "sinh": 0, "abs": 0, "sqrt": 0, "log": 1, "log1p": 0}


def _zeros(task, node, target=0, depth=0):
    """Exact rational points where the written subtree equals ``target`` (proposals: the kernel decides)."""
    import sympy

    from bcast.theory.parser import to_sympy

    if depth > 6 or not node.variables():
        return
    symbols = list(task.symbols)
    try:
        as_sympy = to_sympy(syntax.Tree(node, "", None, ()), {s.name: s for s in symbols})
    except Exception:  # noqa: BLE001 - a subtree sympy cannot build proposes nothing
        return
    if as_sympy.is_polynomial(*symbols):
        from bcast.theory.conditions.c1_witness import exact_zero_point

        try:
            point = exact_zero_point(as_sympy - target, symbols, np.asarray(task.x0, float).ravel(), None)
        except Exception:  # noqa: BLE001 - the search only proposes
            point = None
        if point is not None and _point(point):
            yield _point(point)
        yield from _rational_roots(sympy.expand(as_sympy - target), symbols, _reference(task))
        return
    op = node.op
    if target == 0 and op == "mul":
        for factor in node.args:
            yield from _zeros(task, factor, 0, depth + 1)
    elif target == 0 and op in ("div", "floordiv"):
        yield from _zeros(task, node.args[0], 0, depth + 1)
    elif op == "neg":
        yield from _zeros(task, node.args[0], -target, depth + 1)
    elif target == 0 and op == "call" and node.value in _ZERO_AT:
        yield from _zeros(task, node.args[0], _ZERO_AT[node.value], depth + 1)
    elif target == 0 and op == "pow":
        yield from _zeros(task, node.args[0], 0, depth + 1)


def _zero_points(task, node, kind):
    """Exact rational points where the written subtree vanishes (or ties, for min/max), and beside them."""
    from bcast.theory.conditions.c1_witness import exact_zero_point
    from bcast.theory.parser import to_sympy

    symbols = list(task.symbols)
    points = []
    if node.op == "call" and node.value in ("min", "max"):
        try:
            a, b = (to_sympy(syntax.Tree(child, "", None, ()), {s.name: s for s in symbols}) for child in node.args[:2])
            point = exact_zero_point(a - b, symbols, np.asarray(task.x0, float).ravel(), None)
        except Exception:  # noqa: BLE001 - the search only proposes
            point = None
        exact = None if point is None else _point(point)
        return [exact] if exact else []
    for point in _zeros(task, node):
        points.append(point)
        if len(points) >= 3:
            break
    out = list(points)
    if kind == "branch":  # beside a zero, where a root's or log's argument may be negative
        for point in points:
            for k in range(len(symbols)):
                for step in (Fraction(1), Fraction(-1), Fraction(1, 16), Fraction(-1, 16)):
                    moved = [Fraction(v) for v in point]
                    moved[k] += step
                    out.append([_text(v) for v in moved])
    return out


def _search_points(verdict) -> list:
    """The exact points the search's own witness names (its singular point, its kink)."""
    witness = verdict.witness or {}
    points = []
    for key in ("singular_point_exact",):
        if key in witness:
            p = _point(witness[key])
            if p:
                points.append(p)
    certificate = witness.get("certificate") if isinstance(witness.get("certificate"), dict) else {}
    if "point" in certificate:
        p = _point(certificate["point"])
        if p:
            points.append(p)
    return points


def _axes(m, used):
    for k in used[:4]:
        yield [("1" if j == k else "0") for j in range(m)]


def _polynomial_terms(tree, names) -> bool:
    try:
        for _, node in algebra.terms(tree.root):
            algebra.polynomial(node, algebra.context(sorted(node.variables()) or ("z",)))
    except algebra.NotPolynomial:
        return False
    return True


def _growth(s, task, tree):
    """A Hessian entry of a polynomial J that is nonconstant along a line (the kernel checks the degree)."""
    import sympy

    names = [sym.name for sym in task.symbols]
    hessian = task.symbolic_hessian
    rng = np.random.default_rng(0)
    for (r, c), entry in sorted(hessian.items()):
        if entry.is_number:
            continue
        for direction in [np.ones(len(names), int)] + [rng.integers(-3, 4, len(names)) for _ in range(6)]:
            data = {"entry": [names[r], names[c]], "point": ["0"] * len(names),
                    "direction": [str(int(v)) for v in direction]}
            if s.prove("c1.polynomial-growth", data, aim=("hessian_bounded",)) is not None:
                return True
        return False
    return False


def cover_tree(node, names, box, depth=0, budget=None):
    """A bisection tree over ``box`` (name -> Iv) on whose leaves the kernel's jets are bounded, or None."""
    budget = budget if budget is not None else [MAX_COVER_LEAVES]
    try:
        with precision():
            jet = jets(node, box, 2)
        if all(not isinstance(v.magnitude(), float) for v in jet.hess.values()):
            budget[0] -= 1
            return None if budget[0] >= 0 else False
    except NotCertain:
        pass
    if depth >= MAX_COVER_DEPTH or budget[0] <= 0:
        return False
    widths = []
    for k, name in enumerate(names):
        iv = box[name]
        if not iv.bounded:
            return False  # an unbounded direction is not bisected into a finite cover
        widths.append((float(iv.hi.mid()) - float(iv.lo.mid()), k))
    width, k = max(widths)
    if width <= 0:
        return False
    iv = box[names[k]]
    mid = Fraction((float(iv.lo.mid()) + float(iv.hi.mid())) / 2).limit_denominator(2**40)
    from flint import fmpq

    m = Iv.point(fmpq(mid.numerator, mid.denominator))
    left = cover_tree(node, names, {**box, names[k]: Iv(iv.lo, m.hi)}, depth + 1, budget)
    if left is False:
        return False
    right = cover_tree(node, names, {**box, names[k]: Iv(m.lo, iv.hi)}, depth + 1, budget)
    if right is False:
        return False
    return [k, _text(mid), left, right]


def _term_methods(s, tree, box_written, proposers):
    """One method per written term: polynomial, a profile, or a searched cover."""
    from bcast.kernel.rules_c1 import canonical

    ctx = s.ctx
    box = ctx.box
    methods, seen = [], {}
    for _, node in algebra.terms(tree.root):
        names = sorted(node.variables(), key=ctx.order.__getitem__)
        if not names:
            methods.append({"method": "polynomial"})
            continue
        key = canonical(node, ctx.order)[0] if box_written is None else None
        if key is not None and key in seen:
            methods.append(seen[key])
            continue
        method = None
        try:
            ring = algebra.context(names)
            if algebra.polynomial(node, ring).total_degree() <= 2:
                method = {"method": "polynomial"}
        except algebra.NotPolynomial:
            pass
        for propose in proposers:
            if method is None:
                method = propose(node, names, box, ctx)
        if method is None:
            tree_ = cover_tree(node, names, {n: box[n] for n in names})
            if tree_ is False:
                return None
            method = {"method": "cover", "tree": tree_}
        methods.append(method)
        if key is not None:
            seen[key] = method
    return methods


#: Term proposers beyond polynomials and covers: ``f(node, names, box, ctx) -> method dict or None``.
TERM_PROPOSERS: list = []
#: Rewriters of the reconciled verdict: ``f(verdict, session) -> Verdict`` (e.g. the rule tree of a proof).
C1_EXPLAINERS: list = []
#: Proposers of a failure the steps above miss (growth of a non-polynomial J, say):
#: ``f(session, task, verdict) -> bool`` (they call ``session.prove``; True once one decides).
FAILURE_PROPOSERS: list = []


def prepass_c1(task, box):
    """The kernel's own proposals for C1, before any search (a decided verdict skips the search)."""
    from bcast.theory.verdicts import Verdict

    placeholder = Verdict("C1", "unknown", "kernel", "no certificate from the kernel's own proposals")
    return certify_c1(placeholder, task, box, search=False)


def certify_c1(verdict, task, box, search=True):
    """Kernel proofs for C1 on the written task (see the module docstring); per template for a
    structured task (:mod:`.templates_c1`).

    ``search=False``: only the kernel's own proposals (no search witness, no sympy growth search).
    """
    from bcast.theory.conditions.structured import is_structured

    if is_structured(task):
        from bcast.theory.conditions.templates_c1 import certify_c1_templates

        return certify_c1_templates(verdict, task, box, search=search)
    return certify_c1_expanded(verdict, task, box, search=search)


def certify_c1_expanded(verdict, task, box, search=True):
    """:func:`certify_c1` on the written tree's expansion (every term written out)."""
    s = session("C1", task=task, box=box)
    if s is None:
        return reconcile(verdict, None)
    try:
        tree = s.ctx.tree
    except Exception as error:  # noqa: BLE001 - a task the kernel cannot parse decides nothing
        s.rejections.append(((), str(error)))
        return reconcile(verdict, s)
    m = len(s.ctx.names)
    names = s.ctx.names
    # 1-2. points where the written J is undefined or not twice differentiable: the search's own first
    tried = set()

    def attempt(point, used) -> bool:
        if tuple(point) in tried:
            return False
        tried.add(tuple(point))
        if s.prove("c1.undefined-point", {"point": point}, aim=("twice_differentiable", "hessian_bounded")):
            return True
        if box is None:
            return any(s.prove("c1.kink", {"point": point, "direction": axis}, aim=("twice_differentiable",))
                       for axis in _axes(m, used))
        return False

    parts = written_singular_parts(tree)
    everything = list(range(m))
    decided = search and any(attempt(point, everything) for point in _search_points(verdict))
    for node, kind in parts:
        if decided:
            break
        used = sorted({names.index(v) for v in node.variables() if v in names})
        decided = any(attempt(point, used) for point in _zero_points(task, node, kind))
    # 3. growth of a polynomial J
    if search and not decided and box is None and _polynomial_terms(tree, names):
        try:
            decided = _growth(s, task, tree)
        except Exception:  # noqa: BLE001 - the search for a direction only proposes
            decided = False
    for propose in FAILURE_PROPOSERS if search else ():
        if decided:
            break
        decided = bool(propose(s, task, verdict))
    # 4. termwise bounds
    if not decided:
        methods = _term_methods(s, tree, s.base["task"]["box"], TERM_PROPOSERS)
        if methods is not None:
            s.prove("c1.terms", {"methods": methods}, aim=("twice_differentiable", "hessian_bounded"))
    return finish_c1(verdict, s, box)


def finish_c1(verdict, s, box):
    """The verdict as the kernel concluded it in session ``s``: domain, reading, omega_0, explainers."""
    from bcast.theory.conditions.boxes import domain_text

    result = reconcile(verdict, s)
    result = result.with_changes(data={"domain": domain_text(box), "reading": READING, **result.data})
    fact = next((c.facts.get("omega_0") for c in s.conclusions if c.part == "hessian_bounded"), None)
    if fact is not None and result.verdict == "holds":
        omega = float(Fraction(fact))
        result = result.with_changes(data={**result.data, "omega_0": omega, "omega_0_norm": OMEGA_NORM})
    for explain in C1_EXPLAINERS:
        result = explain(result, s)
    return result
