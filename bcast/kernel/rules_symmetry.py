"""C3 fails on a continuum: J invariant under the flow of a linear vector field, no global minimiser at rest.

Part of the trusted kernel.  ``c3.flow-invariance`` (``each_minimiser_stable`` fails).  Data:
``fields``, each ``{"entries": [[a, b, w], ...], "centre": [[b, c_b], ...]}``: the vector field
V(x) = A (x - c) with V_a = sum of w (x_b - c_b) over its entries (rationals w, c_b; every column b
given a centre).  A rotation of the plane (x_a, x_b) about (c_a, c_b) is [[b, a, 1], [a, b, -1]];
the hyperbolic flow that keeps (x_a - c_a)(x_b - c_b) is [[a, a, 1], [b, b, -1]].

- **Invariance.**  Every maximal polynomial subtree P of the written tree
  (:func:`.rules_c3.maximal_polynomials`; every variable lies in one) has V . grad P = 0
  identically (an exact polynomial identity).  Along the flow phi_t of V, d/dt P(phi_t x) =
  (V . grad P)(phi_t x) = 0, so P, and hence J, is constant on every orbit.
- **Orbits.**  A point x with V(x) != 0 lies on a nonconstant curve t -> phi_t x of points where J
  takes the same value: if x is a global minimiser, so is every point of that curve, so x is not an
  isolated equilibrium, and not asymptotically stable.
- **Rest points.**  V(x) = 0 exactly when (x - c)_S = 0, S the field's columns, when the columns of
  A are linearly independent (exact rank); the common rest set F of all the fields pins those
  coordinates (F is empty when two fields pin one coordinate to different values).  J > J(z) on F
  for a rational point z (order-0 jets over F: the pinned coordinates exact, the others over R,
  cut by an optional bisection ``tree`` of the free ones) leaves no global minimiser on F.

So J has no global minimiser, or one that some field moves, which is not asymptotically stable.
Either way C3 fails.
"""
from __future__ import annotations

from flint import fmpq, fmpq_mat

from bcast.kernel.algebra import NotPolynomial, context, polynomial
from bcast.kernel.core import Conclusion, Rejected, number, rule
from bcast.kernel.evaluate import at_point, jets
from bcast.kernel.reals import Iv, NotCertain
from bcast.kernel.rules_c1 import _leaves, decimal
from bcast.kernel.rules_c3 import maximal_polynomials

__all__ = ["Field", "invariant_under", "rotation", "MAX_FIELDS"]

#: Fields of one certificate, and entries of one field.
MAX_FIELDS, MAX_ENTRIES = 64, 4096


class Field:
    """V(x) = A (x - c): ``entries`` [(a, b, w)], ``centre`` {b: c_b} (exact)."""

    def __init__(self, entries, centre):
        self.entries, self.centre = entries, centre

    @property
    def columns(self) -> list:
        return list(dict.fromkeys(b for _, b, _ in self.entries))

    def text(self) -> str:
        return ", ".join(f"{decimal(w)} ({b} - {decimal(self.centre[b])}) d/d{a}" for a, b, w in self.entries[:4]) + \
            (", ..." if len(self.entries) > 4 else "")


def rotation(a, b, ca, cb) -> Field:
    """The rotation of the plane (x_a, x_b) about (c_a, c_b)."""
    return Field([(b, a, fmpq(1)), (a, b, fmpq(-1))], {a: ca, b: cb})


def _field(ctx, data) -> Field:
    if not isinstance(data, dict):
        raise Rejected("a field is {entries, centre}")
    entries, centre = data.get("entries"), data.get("centre")
    if not (isinstance(entries, list) and 1 <= len(entries) <= MAX_ENTRIES and isinstance(centre, list)):
        raise Rejected("a field needs entries [a, b, w] and a centre [b, c_b] per column")
    out = []
    for entry in entries:
        if not (isinstance(entry, list) and len(entry) == 3 and entry[0] in ctx.order and entry[1] in ctx.order):
            raise Rejected("an entry is [a, b, w] with a, b coordinates of the task")
        w = number(entry[2])
        if w == 0:
            raise Rejected("an entry's weight is 0")
        out.append((entry[0], entry[1], w))
    given = {}
    for pair in centre:
        if not (isinstance(pair, list) and len(pair) == 2 and pair[0] in ctx.order):
            raise Rejected("a centre is [b, c_b]")
        given[pair[0]] = number(pair[1])
    field = Field(out, given)
    if set(field.columns) != set(given):
        raise Rejected("every column of the field needs its centre, and only those")
    rows = list(dict.fromkeys(a for a, _, _ in out))
    matrix = fmpq_mat(len(rows), len(field.columns))
    for a, b, w in out:
        i, j = rows.index(a), field.columns.index(b)
        matrix[i, j] = matrix[i, j] + w
    if matrix.rank() != len(field.columns):
        raise Rejected("the field's columns are not independent (its rest set is not given by its centre)")
    return field


def invariant_under(root, field: Field, order) -> bool:
    """Whether every maximal polynomial subtree P has V . grad P = 0 exactly."""
    touched = {a for a, _, _ in field.entries}
    for node in maximal_polynomials(root):
        names = sorted(node.variables(), key=order.__getitem__)
        if not touched & set(names):
            continue
        ring = context(sorted(set(names) | set(field.columns), key=order.__getitem__))
        try:
            p = polynomial(node, ring)
        except NotPolynomial:
            return False
        gens = dict(zip(ring.names(), ring.gens()))
        index = {n: k for k, n in enumerate(ring.names())}
        total = ring.constant(0)
        for a, b, w in field.entries:
            if a in names:
                total = total + w * (gens[b] - field.centre[b]) * p.derivative(index[a])
        if total != 0:
            return False
    return True


@rule("c3.flow-invariance", "C3", "J constant along the flow of linear vector fields, none at rest at a global "
                                  "minimiser")
def c3_flow_invariance(data, ctx):
    if ctx.task.get("box") is not None:
        raise Rejected("C3 is decided on R^{nN}")
    fields = data.get("fields")
    if not (isinstance(fields, list) and 1 <= len(fields) <= MAX_FIELDS):
        raise Rejected("fields must be a nonempty list")
    pinned, empty, read = {}, False, []
    for given in fields:
        ctx.tick()
        field = _field(ctx, given)
        if not invariant_under(ctx.tree.root, field, ctx.order):
            raise Rejected("a polynomial part of J changes along the field")
        read.append(field)
        for name, centre in field.centre.items():
            empty = empty or pinned.get(name, centre) != centre
            pinned[name] = centre
    z = ctx.point(data.get("z"), "z")
    level = Iv.point(at_point(ctx.tree.root, z)).hi
    if not empty:
        free = [n for n in ctx.names if n not in pinned]
        box = {**{n: Iv.whole() for n in free}, **{n: Iv.point(v) for n, v in pinned.items()}}
        for leaf in _leaves(data.get("tree"), box, free, ctx) if free else [box]:
            try:
                low = jets(ctx.tree.root, leaf, 0).value.lo
            except NotCertain as doubt:
                raise Rejected(f"J is not enclosed on the rest set: {doubt}") from None
            if not low > level:
                raise Rejected("J > J(z) on the fields' common rest set is not shown")
    where = (f"(J is constant along the flow of V = {read[0].text()}{'; and others' if len(read) > 1 else ''}, "
             "and J > J(z) where every field is at rest: a global minimiser, if any, lies on a curve of global "
             "minimisers, so it is not an isolated equilibrium)")
    return [Conclusion("each_minimiser_stable", "fails", {"where": where})]


def _poly_text(p) -> str:
    parts = [f"{decimal(c)}{'' if k == 0 else ' t' if k == 1 else f' t^{k}'}" for k, c in enumerate(p.coeffs()) if c != 0]
    return " + ".join(parts).replace("1 t", "t") if parts else "0"


def _curve(ctx, data):
    """The polynomial curve t -> x(t) of the certificate: one list of rational coefficients per coordinate."""
    from flint import fmpq_poly

    curve = data.get("curve")
    if not (isinstance(curve, list) and len(curve) == len(ctx.names)):
        raise Rejected("the curve needs one polynomial (a list of coefficients) per coordinate")
    out = {}
    for name, coefficients in zip(ctx.names, curve):
        if not (isinstance(coefficients, list) and 1 <= len(coefficients) <= 9):
            raise Rejected("a coordinate of the curve is a polynomial of degree <= 8")
        out[name] = fmpq_poly([number(c) for c in coefficients])
    if all(p.degree() < 1 for p in out.values()):
        raise Rejected("the curve is a point")
    return out


@rule("c3.minimiser-curve", "C3", "a polynomial curve on which J stays at its lower bound: a continuum of minimisers")
def c3_minimiser_curve(data, ctx):
    """J >= L everywhere (its terms' lower bounds, :func:`.rules_global.term_lower_bound`), and every maximal
    polynomial part of J is constant along the nonconstant polynomial curve t -> x(t) (an exact identity in t), so
    J(x(t)) = J(x(0)) <= L: every point of the curve is a global minimiser, and x(0) is not isolated among them
    (x(t) -> x(0), x(t) != x(0) for small t != 0): it is not asymptotically stable."""
    from bcast.kernel.algebra import terms
    from bcast.kernel.rules_global import _covers, _sum_lower

    if ctx.task.get("box") is not None:
        raise Rejected("C3 is decided on R^{nN}")
    curve = _curve(ctx, data)
    line = context(("t",))
    (t,) = line.gens()
    for node in maximal_polynomials(ctx.tree.root):
        ctx.tick()
        names = sorted(node.variables(), key=ctx.order.__getitem__)
        ring = context(names)
        try:
            p = polynomial(node, ring)
        except NotPolynomial:
            raise Rejected("a polynomial part is too large") from None
        along = p.compose(*[sum((line.constant(c) * t ** k for k, c in enumerate(curve[n].coeffs())),
                               line.constant(0)) for n in names], ctx=line)
        if along.total_degree() > 0:
            raise Rejected("a polynomial part of J changes along the curve")
    start = {n: curve[n](fmpq(0)) for n in ctx.names}
    written = terms(ctx.tree.root)
    low = _sum_lower(ctx, written, _covers(data, len(written)))
    if not Iv.point(at_point(ctx.tree.root, start)).hi <= low:
        raise Rejected("J on the curve is not shown to reach J's lower bound")
    shown = ", ".join(f"{n} = {_poly_text(curve[n])}" for n in ctx.names[:4])
    where = (f"(J is at its lower bound all along the curve {shown}{', ...' if len(ctx.names) > 4 else ''} (in t): "
             "a continuum of global minimisers, none isolated)")
    return [Conclusion("each_minimiser_stable", "fails", {"where": where})]
