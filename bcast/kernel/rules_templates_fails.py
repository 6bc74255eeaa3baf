"""Failures located in one robot's templates: a kink (C1), polynomial growth (C1), a rotation (C3).

Part of the trusted kernel; J is read per template (:mod:`.templates`).  Each rule moves ONE robot
r (its n coordinates; the others stay at the data's point q), so along the moves only the
instances that touch robot r change: the other instances are constant there, and are only
evaluated at q (exactly, :func:`.evaluate.at_point`), to show that J is defined at q.

- ``c1.template-kink`` (fails): direction d of robot r.  J(q + t d) = sum over the instances
  touching r of w T(q + t d) + (J - those)(q); the one-sided expansions of those instances
  (:mod:`.series`) along d and -d, summed, are J's up to a constant.  A twice differentiable J
  has c0(d) = c0(-d), c1(d) = -c1(-d), c2(d) = c2(-d) (:mod:`.series`); a difference decided with
  certainty proves J is not C^2 at q (as ``c1.kink`` on the expanded tree).
- ``c1.template-growth`` (fails): every written term is a polynomial as written (each template
  checked once when invariant, else per instance), so J is C^infinity; the Hessian entry (a, b)
  of two coordinates of robot r, restricted to the line q + t v (v moving robot r only), is the
  sum over the instances touching r of their entries there, a polynomial in t; degree >= 1
  proves it unbounded on R^{nN} (as ``c1.polynomial-growth``).
- ``c3.template-rotation`` (fails): robot r, a plane of two of its coordinates (d, e) and a rational
  centre c there.  Every maximal polynomial subtree P of every instance touching robot r satisfies
  (y_e d/dx_d - y_d d/dx_e) P = 0 exactly, y = x_r - c in that plane: P is constant along the flow
  of that field, the rotations of robot r about c, so J(R x) = J(x) for every such rotation R
  (wherever J is defined), and nabla J(R x) = R nabla J(x): global minimisers map to global
  minimisers.  A global minimiser x with x_r != c in the plane thus lies on a circle of global
  minimisers, all critical, so it is not an isolated equilibrium of z' = -nabla J(z), hence not
  asymptotically stable.  The rule excludes x_r = c: on F = {x : x_r = c in the plane}, J >= L_F,
  the sum of the instances' lower bounds (order-0 jets with robot r's two coordinates at c and
  every other coordinate free, :func:`.evaluate.jets`; an instance that does not touch r over
  all of R^{nN}, once per translation-invariant template), and J(z) < L_F at the data's point z.
  So no global minimiser of J is asymptotically stable, and C3 (which asks that of x*) fails.
"""
from __future__ import annotations

from flint import arb, fmpq

from bcast.kernel.algebra import NotPolynomial, context, polynomial
from bcast.kernel.core import Conclusion, Rejected, number, rule
from bcast.kernel.evaluate import Undefined, at_point, jets
from bcast.kernel.reals import Iv, NotCertain
from bcast.kernel.rules_c3 import maximal_polynomials
from bcast.kernel.rules_c1 import decimal, kink, point_text
from bcast.kernel.series import Series, along
from bcast.kernel.templates import written

__all__ = ["touching"]


def _setup(data, ctx):
    """``(written, q, r, n)``: the point q (fmpq per coordinate) and the moved robot r (0-based)."""
    if ctx.task.get("box") is not None:
        raise Rejected("a failure per template is certified on R^{nN} only")
    w = written(ctx)
    values = data.get("point")
    if not (isinstance(values, list) and len(values) == len(w.names)):
        raise Rejected("the point must have one coordinate per variable")
    r = data.get("robot")
    if not (isinstance(r, int) and 1 <= r <= w.N):
        raise Rejected("the robot must be one of 1..N")
    return w, [number(v) for v in values], r - 1, w.n


def _vector(data, key, n) -> list:
    values = data.get(key)
    if not (isinstance(values, list) and len(values) == n):
        raise Rejected(f"the {key} must give the moved robot's n coordinates")
    out = [number(v) for v in values]
    if all(v == 0 for v in out):
        raise Rejected(f"the {key} is 0")
    return out


def touching(w, point, robot):
    """``(term, instance, moved)`` for the instances that touch ``robot`` (0-based; ``moved`` the local
    positions of its coordinates); every other instance is evaluated at the point (Undefined: Rejected)."""
    n = w.n
    for term in w.terms:
        for instance in w.instances(term):
            moved = [k for k, c in enumerate(instance.coordinates) if c // n == robot]
            if moved:
                yield term, instance, moved
                continue
            if instance.node.variables() or term.index is not None:
                try:
                    at_point(instance.node, w.local_point(instance, point))
                except Undefined as undefined:
                    raise Rejected(f"J is undefined at the point ({undefined.reason}): c1.undefined-point "
                                   "applies") from None


def _where(w, point, robot, what: str) -> str:
    names = w.names
    if len(names) <= 24:
        return f"(at {point_text(dict(zip(names, point)), names)}: {what})"
    own = ", ".join(decimal(v) for v in point[robot * w.n:(robot + 1) * w.n])
    return f"(at x_{robot + 1}=({own}), the other robots at the certificate's point: {what})"


@rule("c1.template-kink", "C1",
       "one robot's templates: one-sided expansions along d and -d that no C^2 function has")
def c1_template_kink(data, ctx):
    """C1 fails: the expansions of the instances touching robot r contradict twice differentiability."""
    w, point, robot, n = _setup(data, ctx)
    d = _vector(data, "direction", n)
    sides = []
    for sign in (1, -1):
        total = None
        for term, instance, moved in touching(w, point, robot):
            direction = {name: fmpq(0) for name in instance.local}
            for k in moved:
                direction[instance.local[k]] = sign * d[instance.coordinates[k] % n]
            series = along(instance.node, w.local_point(instance, point), direction)
            series = Series([arb(term.weight) * c for c in series.c])
            total = series if total is None else total + series
        if total is None:
            raise Rejected("no term depends on the robot")
        sides.append(total)
    what = kink(*sides)
    if what is not None:
        return [Conclusion("twice_differentiable", "fails", {"where": _where(w, point, robot, what)})]
    raise Rejected("the one-sided expansions are consistent with twice differentiability")


def _polynomials(w):
    """Every term as an exact polynomial in its local variables (once per invariant template), else Rejected."""
    found = {}
    for term in w.terms:
        for instance in w.instances(term):
            key = id(instance.node)
            if key not in found:
                try:
                    found[key] = polynomial(instance.node, context(list(instance.local) or ["z"]))
                except NotPolynomial as reason:
                    raise Rejected(f"growth per template needs a polynomial J: {reason}") from None
            if term.invariant:
                break
    return found


@rule("c1.template-growth", "C1",
       "one robot's Hessian entry, summed over its templates, is a nonconstant polynomial along a line")
def c1_template_growth(data, ctx):
    """C1 fails: a Hessian entry of the polynomial J grows along a line that moves one robot."""
    w, point, robot, n = _setup(data, ctx)
    v = _vector(data, "direction", n)
    entry = data.get("entry")
    if not (isinstance(entry, list) and len(entry) == 2 and all(isinstance(e, int) and 1 <= e <= n for e in entry)):
        raise Rejected("the entry must name two coordinates (1..n) of the robot")
    a, b = entry[0] - 1, entry[1] - 1
    polynomials = _polynomials(w)
    line = context(("t",))
    (t,) = line.gens()
    total = line.constant(fmpq(0))
    for term, instance, moved in touching(w, point, robot):
        p = polynomials.get(id(instance.node))
        if p is None:
            p = polynomial(instance.node, context(list(instance.local) or ["z"]))
        where = {instance.coordinates[k] % n: k for k in moved}
        if a not in where or b not in where:
            continue
        second = p.derivative(where[a]).derivative(where[b])
        y = w.local_point(instance, point)
        args = []
        for k, name in enumerate(instance.local):
            c = instance.coordinates[k]
            args.append(line.constant(y[name]) + (v[c % n] * t if c // n == robot else 0))
        total = total + term.weight * second.compose(*args, ctx=line)
    if total.total_degree() < 1:
        raise Rejected("the Hessian entry is constant along the line")
    what = (f"d^2 J / dx_{robot + 1}_{a + 1} dx_{robot + 1}_{b + 1} along the line moving robot {robot + 1} is a "
            f"polynomial of degree {total.total_degree()} in t")
    facts = {"where": f"({what})"}
    return [Conclusion("twice_differentiable", "holds", {}), Conclusion("hessian_bounded", "fails", facts)]


def _lower(node, box) -> arb:
    try:
        low = jets(node, box, 0).value.lo
    except NotCertain as doubt:
        raise Rejected(f"a term is not bounded below where the robot sits at the centre: {doubt}") from None
    if isinstance(low, float):
        raise Rejected("a term is not bounded below where the robot sits at the centre")
    return arb(low)


@rule("c3.template-rotation", "C3",
       "J unchanged when one robot turns about a centre, and lower where that robot is not at the centre")
def c3_template_rotation(data, ctx):
    """Every global minimiser lies on a circle of global minimisers: none is asymptotically stable."""
    w, z, robot, n = _setup({**data, "point": data.get("z")}, ctx)
    plane = data.get("plane")
    if not (isinstance(plane, list) and len(plane) == 2 and all(isinstance(k, int) and 1 <= k <= n for k in plane)
            and plane[0] != plane[1]):
        raise Rejected("the plane must name two different coordinates (1..n) of the robot")
    raw = data.get("centre")
    if not (isinstance(raw, list) and len(raw) == 2):
        raise Rejected("the centre must give two rationals")
    centre = [number(v) for v in raw]
    d, e = plane[0] - 1, plane[1] - 1
    low = arb(0)
    once: dict = {}
    for term in w.terms:
        for instance in w.instances(term):
            ctx.tick()
            where = {c % n: k for k, c in enumerate(instance.coordinates) if c // n == robot
                     and instance.local[k] in instance.node.variables()}
            scale = arb(term.weight)
            if d not in where and e not in where:  # the rotation does not move what the instance reads
                if not instance.node.variables():
                    low += scale * arb(Iv.point(at_point(instance.node, {})).lo)
                    continue
                if term.weight < 0:
                    raise Rejected("a term with a negative weight has no lower bound here")
                key = id(instance.node) if term.invariant else None
                if key not in once:
                    found = _lower(instance.node, {name: Iv.whole() for name in instance.local})
                    if key is None:
                        low += scale * found
                        continue
                    once[key] = found
                low += scale * once[key]
                continue
            if term.weight < 0:
                raise Rejected("a term with a negative weight has no lower bound here")
            names = list(instance.local)
            shift = dict(zip(names, instance.shift))
            a, b = (names[where[k]] if k in where else None for k in (d, e))
            if a is None or b is None:
                raise Rejected("an instance reads only one of the plane's coordinates")
            ca, cb = centre[0] - shift[a], centre[1] - shift[b]
            ring = context(names)
            gens = dict(zip(names, ring.gens()))
            field_a, field_b = gens[b] - cb, -(gens[a] - ca)  # the rotation's field in (x_a, x_b)
            for P in maximal_polynomials(instance.node):
                try:
                    poly = polynomial(P, ring)
                except NotPolynomial as reason:
                    raise Rejected(f"rotation: {reason}") from None
                k_a, k_b = names.index(a), names.index(b)
                if field_a * poly.derivative(k_a) + field_b * poly.derivative(k_b) != 0:
                    raise Rejected(f"a polynomial part of an instance at robots {instance.robots} changes when robot "
                                   f"{robot + 1} turns about the centre")
            box = {name: Iv.whole() for name in names}
            box[a], box[b] = Iv.point(ca), Iv.point(cb)
            low += scale * _lower(instance.node, box)
    value = w.value(z)
    if not Iv.point(value).hi < low.lower():
        raise Rejected("J(z) is not below J's lower bound where the robot sits at the centre")
    shown = f"({decimal(centre[0])}, {decimal(centre[1])})"
    why = (f"among J's global minimisers (J is unchanged when robot {robot + 1} turns about {shown} in the plane of "
           f"its coordinates {plane[0]} and {plane[1]}, and J is lower at the certificate's point z than anywhere with "
           f"x_{robot + 1} at {shown}, so every global minimiser lies on a circle of global minimisers)")
    return [Conclusion("asymptotically_stable", "fails", {"where": why})]
