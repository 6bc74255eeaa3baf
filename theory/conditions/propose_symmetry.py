"""Proposals for ``c3.flow-invariance``: linear flows (rotations, hyperbolic flows) that keep the written J.

A searcher (:data:`.certify_c3.C3_PROPOSERS`).  Candidate fields: the rotation and the hyperbolic
flow of each coordinate plane within a robot (and across robots when J has at most 4
coordinates), and the rotation of one plane of every robot at once.  Their centres are solved
exactly from the invariance identity itself: for each maximal polynomial part P, V . grad P = 0 is
linear in the centre, one equation per monomial (python-flint's exact linear algebra); the
kernel's own test (:func:`bcast.kernel.rules_symmetry.invariant_under`) then keeps the fields under
which J is invariant.  z is a point of low J from the search, written as short rationals.
:func:`propose_curve` proposes ``c3.minimiser-curve`` (coordinate lines through a low point, and the
curves on which a squared term linear in one coordinate vanishes).
"""
from __future__ import annotations

from fractions import Fraction

from flint import fmpq, fmpq_mat

from bcast.kernel.algebra import NotPolynomial, context, polynomial
from bcast.kernel.evaluate import exact_exponent
from bcast.kernel.reals import precision
from bcast.kernel.rules_c3 import maximal_polynomials
from bcast.kernel.rules_symmetry import Field, invariant_under

__all__ = ["propose_flow", "propose_curve", "fields_of", "MAX_PAIRS"]

#: Coordinate pairs tried.
MAX_PAIRS = 400


def _robots(names) -> list:
    robots: dict = {}
    for name in names:
        robots.setdefault(name.rsplit("_", 1)[0], []).append(name)
    return list(robots.values())


def _pairs(names) -> list:
    if len(names) <= 4:
        return [(a, b) for i, a in enumerate(names) for b in names[i + 1:]]
    return [(a, b) for coordinates in _robots(names) for i, a in enumerate(coordinates) for b in coordinates[i + 1:]]


def _centre(root, order, planes, kind):
    """The common centre (c_d, c_e) making the field invariant (exact), or None.

    ``planes``: [(a, b)], each rotated (``kind`` "rotation") or kept hyperbolically ("hyperbolic")."""
    rows, rhs = [], []
    touched = {n for plane in planes for n in plane}
    for node in maximal_polynomials(root):
        names = sorted(node.variables() | touched, key=order.__getitem__)
        if not touched & node.variables():
            continue
        ring = context(names)
        try:
            p = polynomial(node, ring)
        except NotPolynomial:
            return None
        gens = dict(zip(names, ring.gens()))
        index = {n: k for k, n in enumerate(names)}
        free, with_d, with_e = ring.constant(0), ring.constant(0), ring.constant(0)
        for a, b in planes:
            pa, pb = p.derivative(index[a]), p.derivative(index[b])
            if kind == "rotation":  # V = (x_a - c_d) d/dx_b - (x_b - c_e) d/dx_a
                free, with_d, with_e = free + gens[a] * pb - gens[b] * pa, with_d - pb, with_e + pa
            else:  # V = (x_a - c_d) d/dx_a - (x_b - c_e) d/dx_b
                free, with_d, with_e = free + gens[a] * pa - gens[b] * pb, with_d - pa, with_e + pb
        monomials = set(free.to_dict()) | set(with_d.to_dict()) | set(with_e.to_dict())
        for m in monomials:
            rows.append([with_d.to_dict().get(m, fmpq(0)), with_e.to_dict().get(m, fmpq(0))])
            rhs.append(-free.to_dict().get(m, fmpq(0)))
    if not rows:
        return None
    A, r = fmpq_mat(rows), fmpq_mat([[v] for v in rhs])
    square = A.transpose() * A
    if square.rank() == 2:
        solution = square.solve(A.transpose() * r)
        return solution[0, 0], solution[1, 0]
    if square.rank() == 1:  # one free direction: try the centre with its free coordinate 0
        for j in (0, 1):
            column = fmpq_mat([[row[j]] for row in rows])
            inner = (column.transpose() * column)[0, 0]
            if inner != 0:
                value = (column.transpose() * r)[0, 0] / inner
                return (value, fmpq(0)) if j == 0 else (fmpq(0), value)
    return fmpq(0), fmpq(0)


def _field(planes, centre, kind) -> Field:
    entries, given = [], {}
    for a, b in planes:
        if kind == "rotation":
            entries += [(b, a, fmpq(1)), (a, b, fmpq(-1))]
        else:
            entries += [(a, a, fmpq(1)), (b, b, fmpq(-1))]
        given.update({a: centre[0], b: centre[1]})
    return Field(entries, given)


def fields_of(ctx) -> list:
    """The invariant fields found (each a kernel Field)."""
    root, order = ctx.tree.root, ctx.order
    found = []
    candidates = [[pair] for pair in _pairs(ctx.names)[:MAX_PAIRS]]
    robots = _robots(ctx.names)
    if len(robots) > 1:
        n = min(len(c) for c in robots)
        candidates += [[(c[d], c[e]) for c in robots] for d in range(n) for e in range(d + 1, n)]
    for planes in candidates:
        for kind in ("rotation", "hyperbolic"):
            centre = _centre(root, order, planes, kind)
            if centre is None:
                continue
            field = _field(planes, centre, kind)
            if invariant_under(root, field, order):
                found.append(field)
                break
    return found


def _written(field: Field) -> dict:
    text = lambda q: str(Fraction(int(q.p), int(q.q)))  # noqa: E731
    return {"entries": [[a, b, text(w)] for a, b, w in field.entries],
            "centre": [[b, text(c)] for b, c in field.centre.items()]}


def propose_flow(s, task, verdict) -> None:
    """``c3.flow-invariance`` when J is constant along some linear flow (see the module docstring)."""
    from bcast.theory.conditions.propose_c3 import _candidates

    ctx = s.ctx
    if s.verdict is not None or len(ctx.names) < 2 or s.base["task"].get("box") is not None:
        return
    with precision():
        fields = fields_of(ctx)
    if not fields:
        return
    for point in _candidates(task, verdict):
        z = [str(Fraction(float(v)).limit_denominator(1000)) for v in point]
        if s.prove("c3.flow-invariance", {"fields": [_written(f) for f in fields], "z": z},
                   aim=("each_minimiser_stable",)):
            return


def _q(value) -> fmpq:
    value = Fraction(value)
    return fmpq(value.numerator, value.denominator)


def _curves(ctx, z):
    """Candidate polynomial curves through z: the coordinate lines, and for a squared term (a x_i + R)^2 with a
    constant a, x_i = -R / a along one other coordinate of R (the rest kept at z)."""
    from bcast.kernel.algebra import terms

    names = list(ctx.names)
    point = dict(zip(names, z))
    for k, name in enumerate(names):
        yield [[str(point[n])] if n != name else [str(point[n]), "1"] for n in names]
    for _, node in terms(ctx.tree.root):
        if node.op != "pow" or exact_exponent(node.args[1]) != 2:
            continue
        local = sorted(node.args[0].variables(), key=ctx.order.__getitem__)
        try:
            P = polynomial(node.args[0], context(local))
        except NotPolynomial:
            continue
        for i, name in enumerate(local):
            if P.degrees()[i] != 1 or len(local) < 2:
                continue
            slope = P.derivative(i)
            if slope.total_degree() != 0:
                continue
            a = slope.to_dict()[tuple([0] * len(local))]
            rest = P - a * P.context().gens()[i]
            for j, other in enumerate(local):
                if j == i or rest.degrees()[j] == 0:
                    continue
                line = context(("t",))
                (t,) = line.gens()
                values = [line.constant(_q(point[n])) if n != other else t for n in local]
                along = (-rest / a).compose(*values, ctx=line)
                coefficients = {m[0]: c for m, c in along.to_dict().items()}
                top = max(coefficients, default=0)
                curve = []
                for n in names:
                    if n == other:
                        curve.append(["0", "1"])
                    elif n == name:
                        curve.append([str(coefficients.get(d, 0)) for d in range(top + 1)])
                    else:
                        curve.append([str(point[n])])
                yield curve


def propose_curve(s, task, verdict) -> None:
    """``c3.minimiser-curve``: a polynomial curve through a low point on which J stays at its lower bound."""
    from bcast.theory.conditions.propose_c3 import _candidates, _plain_lows

    ctx = s.ctx
    if s.verdict is not None or len(ctx.names) < 2 or s.base["task"].get("box") is not None:
        return
    if any(low is None for low in _plain_lows(ctx, _terms(ctx))):
        return
    for point in _candidates(task, verdict)[:2]:
        z = [Fraction(float(v)).limit_denominator(1000) for v in point]
        for curve in _curves(ctx, z):
            if s.prove("c3.minimiser-curve", {"curve": curve}, aim=("each_minimiser_stable",)):
                return


def _terms(ctx):
    from bcast.kernel.algebra import terms

    return terms(ctx.tree.root)
