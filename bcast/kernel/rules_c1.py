"""The kernel's rules for C1: J is C^2 with ||nabla^2 J(x)||_2 <= omega_0 for all x of the domain D.

- ``c1.terms`` (holds): J = sum_t s_t T_t (its written top-level sum); for every term a bound
  B_t >= |d^2 T_t / dx_a dx_b| on D, by one of the term methods below; then
  |H_ab| <= sum_t B_t,ab, and ||H||_2 <= max_a sum_b |H_ab| (a symmetric matrix's spectral norm is
  at most its largest absolute row sum).  Each method also proves that its term is C^2 on D.
  Terms equal up to renaming their variables are bounded once (their bound is the same).
  Term methods:

  - ``polynomial``: a polynomial as written of degree <= 2: its Hessian is an exact constant;
  - ``cover``: a bisection tree over the term's variables (within D); on every leaf box the
    interval jet (:func:`.evaluate.jets`) encloses the Hessian and proves C^2 there;
  - the profile methods of :mod:`.profiles` (a function of one affine form or of one PSD
    quadratic form, bounded on all of R^{nN}).

- ``c1.undefined-point`` (fails): a rational point of D where the written J is provably undefined.
- ``c1.kink`` (fails): a rational point q and direction d with one-sided expansions
  (:mod:`.series`) along d and -d that no twice differentiable J can have.
- ``c1.polynomial-growth`` (fails): J a polynomial as written; the Hessian entry (a, b) restricted
  to the line q + t v is a polynomial in t of degree >= 1, so unbounded on R^{nN}.
"""
from __future__ import annotations

from flint import arb, fmpq

from bcast.kernel.algebra import NotPolynomial, context, polynomial, terms
from bcast.kernel.core import Conclusion, Rejected, number, rational_text, rule
from bcast.kernel.evaluate import Undefined, at_point, jets
from bcast.kernel.reals import Iv, NotCertain
from bcast.kernel.series import along

__all__ = ["TERM_METHODS", "term_method", "canonical", "point_text", "term_bounds", "kink", "MAX_LEAVES"]

#: Leaves of one bisection tree.
MAX_LEAVES = 20_000

TERM_METHODS: dict = {}


def term_method(name: str):
    """Register a way of bounding one term's Hessian: ``f(node, names, box, data, ctx) -> {(a, b): arb}``."""
    def register(function):
        TERM_METHODS[name] = function
        return function
    return register


def round_up(value: arb) -> fmpq:
    """The shortest decimal (as a rational) that is a double >= ``value`` (an exact arb)."""
    import math
    from fractions import Fraction

    x = float(value.upper().mid().str(30, radius=False)) if value != 0 else 0.0
    while True:
        q = Fraction(repr(x))
        if arb(fmpq(q.numerator, q.denominator)) >= value:
            return fmpq(q.numerator, q.denominator)
        x = math.nextafter(x, math.inf)


def decimal(q: fmpq) -> str:
    """A rational as the shortest decimal text when it is one (2, 0.5), else p/q."""
    from fractions import Fraction

    value = Fraction(int(q.p), int(q.q))
    text = repr(float(value))
    return text.removesuffix(".0") if Fraction(text) == value else rational_text(q)


def point_text(point: dict, names) -> str:
    """The point robot by robot, ``x_1=(50, 80), x_2=(40, 60)`` (exact decimals where they terminate)."""
    robots: dict = {}
    for name in names:
        robot = name.rsplit("_", 1)[0]
        robots.setdefault(robot, []).append(decimal(point[name]))
    if len(robots) == 1 and len(names) == 1:
        return f"{names[0]}={robots.popitem()[1][0]}"
    return ", ".join(f"{robot}=({', '.join(values)})" for robot, values in robots.items())


def canonical(node, order: dict):
    """``(key, names)``: the term's structure with its variables renamed in order of first appearance."""
    names, rename, parts = [], {}, []
    for child in node.walk():
        if child.op == "var" and child.value not in rename:
            rename[child.value] = len(names)
            names.append(child.value)
    index = {}
    for k, child in enumerate(node.walk()):
        index[id(child)] = k
        if child.op == "var":
            parts.append(f"v{rename[child.value]}")
        elif child.op == "num":
            parts.append(f"n{child.value.numerator}/{child.value.denominator}")
        else:
            parts.append(f"{child.op}:{child.value}:" + ",".join(str(index[id(a)]) for a in child.args))
    return "|".join(parts), names


def _sorted(names, order):
    return sorted(names, key=order.__getitem__)


@term_method("polynomial")
def _polynomial(node, names, box, data, ctx):
    ring = context(names)
    try:
        p = polynomial(node, ring)
    except NotPolynomial as reason:
        raise Rejected(f"polynomial: {reason}") from None
    if p.total_degree() > 2:
        raise Rejected("polynomial: a term of degree > 2 has no constant Hessian (give a cover on a box)")
    bounds = {}
    for a in range(len(names)):
        da = p.derivative(a)
        for b in range(a, len(names)):
            entry = da.derivative(b)
            value = sum(entry.to_dict().values(), fmpq(0))
            if value != 0:
                bounds[(names[a], names[b])] = arb(abs(value))
    return bounds


def _leaves(tree, box: dict, names, ctx, limit=MAX_LEAVES):
    """The leaf boxes of a bisection tree over ``box`` (a split: [index, mid, left, right])."""
    out, stack = [], [(tree, box)]
    while stack:
        ctx.tick()
        node, current = stack.pop()
        if node is None:
            out.append(current)
            if len(out) > limit:
                raise Rejected(f"a cover with more than {limit} boxes")
            continue
        if not (isinstance(node, list) and len(node) == 4 and isinstance(node[0], int) and 0 <= node[0] < len(names)):
            raise Rejected("a bisection node must be [index, mid, left, right]")
        name, mid = names[node[0]], number(node[1])
        interval = current[name]
        point = Iv.point(mid)
        if not (interval.lo < point.lo and point.hi < interval.hi):
            raise Rejected("a split point outside its interval")
        stack.append((node[3], {**current, name: Iv(point.lo, interval.hi)}))
        stack.append((node[2], {**current, name: Iv(interval.lo, point.hi)}))
    return out


@term_method("cover")
def _cover(node, names, box, data, ctx):
    bounds: dict = {}
    for leaf in _leaves(data.get("tree"), {n: box[n] for n in names}, names, ctx):
        jet = jets(node, leaf, 2)
        for (a, b), value in jet.hess.items():
            m = value.magnitude()
            if isinstance(m, float):
                raise Rejected("cover: a Hessian entry is unbounded on a leaf box")
            key = (a, b) if ctx.order[a] <= ctx.order[b] else (b, a)
            if key not in bounds or m > bounds[key]:
                bounds[key] = m
    return bounds


def term_bounds(node, method, box, ctx, cache: dict) -> dict:
    """``{(a, b): arb}``: the method's bounds on one term's Hessian entries, computed once per shape and method
    where the term's variables are unbounded (``cache``), then renamed to the term's own variables."""
    name = method.get("method") if isinstance(method, dict) else None
    if name not in TERM_METHODS:
        raise Rejected(f"unknown term method {name!r}")
    key, names = canonical(node, ctx.order)
    cache_key = (key, repr(method)) if all(not box[n].bounded for n in names) else None
    if cache_key in cache:
        found = cache[cache_key]
    else:
        position = {n: k for k, n in enumerate(names)}
        found = {(position[a], position[b]): v for (a, b), v in TERM_METHODS[name](node, names, box, method,
                                                                                     ctx).items()}
        if cache_key is not None:
            cache[cache_key] = found
    return {(names[i], names[j]): value for (i, j), value in found.items()}


@rule("c1.terms", "C1",
       "termwise Hessian bounds, exact or outward-rounded, and their largest row sum")
def c1_terms(data, ctx):
    """C1 holds: termwise Hessian bounds (see the module docstring)."""
    box = ctx.box
    written = terms(ctx.tree.root)
    methods = data.get("methods")
    if isinstance(methods, str):
        methods = [{"method": methods}] * len(written)
    if not (isinstance(methods, list) and len(methods) == len(written)):
        raise Rejected(f"c1.terms needs one method per term ({len(written)} terms)")
    cache: dict = {}
    entries: dict = {}
    for (sign, node), method in zip(written, methods):
        ctx.tick()
        if not node.variables():
            continue
        for (a, b), value in term_bounds(node, method, box, ctx, cache).items():
            if ctx.order[a] > ctx.order[b]:
                a, b = b, a
            entries[(a, b)] = entries[(a, b)] + value if (a, b) in entries else value
    rows = {n: arb(0) for n in ctx.names}
    for (a, b), value in entries.items():
        rows[a] += value
        if a != b:
            rows[b] += value
    omega = max((v.upper() for v in rows.values()), default=arb(0))
    if data.get("omega_0") is None:
        claimed = round_up(omega)
    else:
        claimed = number(data.get("omega_0"))
        if not arb(claimed) >= omega:
            raise Rejected(f"omega_0 = {rational_text(claimed)} is below the certified row-sum bound {omega.str(10)}")
    facts = {"omega_0": decimal(claimed)}
    return [Conclusion("twice_differentiable", "holds", {}), Conclusion("hessian_bounded", "holds", facts)]


@rule("c1.undefined-point", "C1",
       "J as written is undefined at an exact point")
def c1_undefined_point(data, ctx):
    """C1 fails: J as written is undefined at a point of the domain."""
    point = ctx.point(data.get("point"))
    if not ctx.in_domain(point):
        raise Rejected("the point is outside the domain")
    try:
        at_point(ctx.tree.root, point)
    except Undefined as undefined:
        where = point_text(point, ctx.names)
        facts = {"where": f"(undefined at {where}: {undefined.reason})"}
        return [Conclusion("twice_differentiable", "fails", facts), Conclusion("hessian_bounded", "fails", facts)]
    raise Rejected("J is defined at the point (or its value there is not decided)")


def kink(plus, minus) -> str | None:
    """What no C^2 function has in J's one-sided expansions along d and -d (J(q +- t d) = sum_k c_k t^k), or
    None: c_0 differ (not continuous), c_1 do not cancel, or c_2 differ; each difference certainly nonzero."""
    differences = [plus.c[0] - minus.c[0]]
    if min(plus.order, minus.order) >= 1:
        differences.append(plus.c[1] + minus.c[1])
    if min(plus.order, minus.order) >= 2:
        differences.append(plus.c[2] - minus.c[2])
    for k, gap in enumerate(differences):
        if gap > 0 or gap < 0:
            return ("J is not continuous", "the one-sided derivatives do not cancel",
                    "the one-sided second derivatives differ")[k]
    return None


@rule("c1.kink", "C1",
       "one-sided expansions along d and -d that no C^2 function has")
def c1_kink(data, ctx):
    """C1 fails: one-sided expansions along d and -d that contradict twice differentiability at q."""
    point = ctx.point(data.get("point"))
    direction = ctx.point(data.get("direction"), "direction")
    if not ctx.in_domain(point):
        raise Rejected("the point is outside the domain")
    if ctx.task.get("box") is not None:
        raise Rejected("a kink is certified on R^{nN} only")
    plus = along(ctx.tree.root, point, direction)
    minus = along(ctx.tree.root, point, {k: -v for k, v in direction.items()})
    what = kink(plus, minus)
    if what is not None:
        return [Conclusion("twice_differentiable", "fails", {"where": f"(at {point_text(point, ctx.names)}: {what})"})]
    raise Rejected("the one-sided expansions are consistent with twice differentiability")


@rule("c1.polynomial-growth", "C1",
       "a Hessian entry is a nonconstant polynomial along a line")
def c1_polynomial_growth(data, ctx):
    """C1 fails: a Hessian entry of the polynomial J is a nonconstant polynomial along a line."""
    if ctx.task.get("box") is not None:
        raise Rejected("growth is certified on R^{nN} only")
    order = ctx.order
    a, b = data.get("entry", [None, None])
    if a not in order or b not in order:
        raise Rejected("the entry must name two coordinates")
    point = ctx.point(data.get("point"))
    direction = ctx.point(data.get("direction"), "direction")
    involved = []
    for sign, node in terms(ctx.tree.root):
        ctx.tick()
        names = node.variables()
        try:  # every term must be a polynomial as written (then J is C^infinity)
            polynomial(node, context(_sorted(names, order) or ("z",)))
        except NotPolynomial as reason:
            raise Rejected(f"polynomial-growth needs a polynomial J: {reason}") from None
        if a in names and b in names:
            involved.append((sign, node))
    names = _sorted(set().union(*(n.variables() for _, n in involved)) if involved else {a, b}, order)
    ring = context(names)
    total = ring.constant(fmpq(0))
    for sign, node in involved:
        total = total + sign * polynomial(node, ring)
    entry = total.derivative(names.index(a)).derivative(names.index(b))
    line = context(("t",))
    (t,) = line.gens()
    restricted = entry.compose(*[line.constant(point[n]) + direction[n] * t for n in names], ctx=line)
    if restricted.total_degree() < 1:
        raise Rejected("the Hessian entry is constant along the line")
    facts = {"where": f"(d^2 J / d{a} d{b} along the line is a polynomial of degree {restricted.total_degree()} "
                      "in t)"}
    return [Conclusion("twice_differentiable", "holds", {}), Conclusion("hessian_bounded", "fails", facts)]
