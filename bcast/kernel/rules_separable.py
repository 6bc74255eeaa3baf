"""C3 of a J that is a sum of parts in disjoint variables: each part decided as a task of its own.

Part of the trusted kernel.  ``c3.separable``: the written top-level sum J = sum_t s_t T_t is cut
into ``groups`` (lists of term indices; terms without variables may be left out: a constant
changes neither the minimisers nor the flow), whose variable sets are disjoint and together hold
every coordinate.  So J(x) = sum_g J_g(x_g) + const.  Each group carries proofs of any C3 rule,
checked on J_g as a task of its own (:class:`Part`: the group's terms, its variables in the
task's order, R^{m_g}), each with its own ``proves`` and ``statement``; the group's verdict is
the one :func:`.core.decided` gives (none for a group without proofs).  The gradient flow of J is the product of the groups' flows
(z_g' = -nabla J_g(z_g)), and J's global minimisers are the products of the groups' (each
group's minimum is attained when J's is: fix the other coordinates at a minimiser of J).  Hence:

- if every group holds, J attains its minimum, its global minimisers are the products of the
  groups' and each is asymptotically stable (a product of asymptotically stable equilibria of
  decoupled flows is one); unique when every group's is;
- if a group fails, J fails with the same part (the other groups' proofs may then decide nothing): no global minimiser of J_g means none of J; no
  asymptotically stable equilibrium of J_g's flow means none of J's (start beside x* in the
  group's coordinates only); J_g not differentiable at its only global minimiser, or a global
  minimiser of J_g that is not asymptotically stable, carries over to every global minimiser of
  J with that group's coordinates (restrict J to them).

A group may instead be a ``translate_of`` an earlier group by a ``shift`` s (:func:`translate`:
the trees alike node by node, each maximal polynomial part P_g(x) = P_h(x - s) exactly): then
J_g(x) = J_h(x - s), and the earlier group's conclusions hold for it with x* moved by s (the flow
and the minimisers are carried by the translation).

A rule written for J works on a group unchanged: it reads only the tree, the variables and their
order, which :class:`Part` provides (so a rule about one template's tree is a group rule).
"""
from __future__ import annotations

from bcast.kernel import syntax
from bcast.kernel.algebra import NotPolynomial, context, polynomial, terms
from bcast.kernel.core import Conclusion, Rejected, check_proof, decided, number, rule
from bcast.kernel.rules_c1 import decimal

__all__ = ["Part", "part_of"]

#: Groups of one certificate, and proofs of one group.
MAX_GROUPS, MAX_GROUP_PROOFS = 100_000, 16


class Part:
    """The terms of one group of J, read as a task of its own: what a C3 rule reads from a Context."""

    def __init__(self, parent, root, names):
        self.parent, self.bundle = parent, parent.bundle
        self.tree = syntax.Tree(root, "", None, ())
        self.names = list(names)
        self.order = {name: k for k, name in enumerate(self.names)}
        self.task = {**parent.task, "box": None}
        self.deadline = parent.deadline

    @property
    def domain_text(self) -> str:
        return f"R^{len(self.names)}"

    def tick(self) -> None:
        self.parent.tick()

    def in_domain(self, point) -> bool:
        return True

    def point(self, values, what: str = "point") -> dict:
        from bcast.kernel.core import number

        if not (isinstance(values, list) and len(values) == len(self.names)):
            raise Rejected(f"the {what} must have one coordinate per variable of the group")
        return dict(zip(self.names, (number(v) for v in values)))


def part_of(ctx, indices) -> Part:
    """The group of the written terms at ``indices`` (a list of ints) as a :class:`Part`."""
    written = terms(ctx.tree.root)
    if not (isinstance(indices, list) and indices and all(isinstance(k, int) and 0 <= k < len(written)
                                                          for k in indices)):
        raise Rejected("a group lists the indices of written terms")
    chosen = [written[k] for k in indices]
    nodes = [node if sign > 0 else syntax.Node("neg", (node,), None, node.pos) for sign, node in chosen]
    root = nodes[0] if len(nodes) == 1 else syntax.Node("add", tuple(nodes), None, nodes[0].pos)
    names = sorted(set().union(*(node.variables() for _, node in chosen)), key=ctx.order.__getitem__)
    return Part(ctx, root, names)


def translate(part, earlier, shift) -> bool:
    """Whether part's J is earlier's J moved by ``shift``: J_g(x) = J_h(x - shift), the variables matched
    in order.  The trees are walked side by side: equal nodes, except that at each maximal polynomial
    subtree P_g of the part the earlier tree has a polynomial P_h with P_g(x) = P_h(x - shift) exactly."""
    if len(part.names) != len(earlier.names):
        return False
    from bcast.kernel.rules_c3 import _is_polynomial

    ring = context(part.names)
    gens = ring.gens()
    moved = [g - d for g, d in zip(gens, shift)]
    rename = dict(zip(earlier.names, range(len(part.names))))
    memo, seen = {}, {}
    stack = [(part.tree.root, earlier.tree.root)]
    while stack:
        a, b = stack.pop()
        key = (id(a), id(b))
        if key in seen:
            continue
        seen[key] = True
        if _is_polynomial(a, memo) and a.variables():
            if not (_is_polynomial(b, memo) and b.variables() <= set(rename)):
                return False
            try:
                pa = polynomial(a, ring)
                pb = polynomial(b, context(earlier.names))
            except NotPolynomial:
                return False
            if pb.compose(*moved, ctx=ring) != pa:
                return False
            continue
        if a.op != b.op or len(a.args) != len(b.args) or (a.op != "var" and a.value != b.value):
            return False
        if a.op == "var":
            return False  # a variable outside every polynomial subtree cannot happen
        stack.extend(zip(a.args, b.args))
    return True


def _moved(conclusion, shift_text) -> Conclusion:
    facts = dict(conclusion.facts)
    for key in ("x_star", "where"):
        if facts.get(key):
            facts[key] = f"(the translate by ({shift_text}) of {facts[key]})"
    return Conclusion(conclusion.part, conclusion.verdict, facts)


def _lift(conclusion, names) -> Conclusion:
    where = conclusion.facts.get("where", "")
    inner = where.strip()[1:-1] if where.strip().startswith("(") else where.strip()
    text = f"(in the part of J in {', '.join(names[:4])}{', ...' if len(names) > 4 else ''}" + \
        (f": {inner})" if inner else ")")
    return Conclusion(conclusion.part, conclusion.verdict, {"where": text})


@rule("c3.separable", "C3", "J a sum of parts in disjoint variables, C3 decided for each part")
def c3_separable(data, ctx):
    groups = data.get("groups")
    if not (isinstance(groups, list) and 2 <= len(groups) <= MAX_GROUPS):
        raise Rejected("c3.separable needs a list of at least two groups")
    written = terms(ctx.tree.root)
    used, covered, decided_groups = set(), set(), []
    for group in groups:
        ctx.tick()
        if not isinstance(group, dict):
            raise Rejected("a group is an object {terms, proofs}")
        part = part_of(ctx, group.get("terms"))
        if used & set(group["terms"]):
            raise Rejected("a term is in two groups")
        used |= set(group["terms"])
        if not part.names or covered & set(part.names):
            raise Rejected("the groups' variables must be nonempty and disjoint")
        covered |= set(part.names)
        if "translate_of" in group:
            h = group["translate_of"]
            shift = group.get("shift")
            if not (isinstance(h, int) and 0 <= h < len(decided_groups) and isinstance(shift, list)
                    and len(shift) == len(part.names)):
                raise Rejected("a translate names an earlier group and a shift per variable")
            shift = [number(v) for v in shift]
            verdict, conclusions, earlier = decided_groups[h]
            if not translate(part, earlier, shift):
                raise Rejected("the group is not the earlier one moved by the shift")
            text = ", ".join(decimal(v) for v in shift)
            decided_groups.append((verdict, [_moved(c, text) for c in conclusions], part))
            continue
        proofs = group.get("proofs")
        if not (isinstance(proofs, list) and len(proofs) <= MAX_GROUP_PROOFS):
            raise Rejected("a group's proofs must be a list")
        conclusions = []
        for proof in proofs:
            conclusions += check_proof(proof, part, "C3")
        decided_groups.append((decided("C3", conclusions), conclusions, part))
    if any(written[k][1].variables() for k in set(range(len(written))) - used):
        raise Rejected("a written term with variables is in no group")
    if covered != set(ctx.names):
        raise Rejected("some coordinate is in no group (J does not depend on it)")
    for verdict, conclusions, part in decided_groups:
        if verdict == "fails":
            failing = [c for c in conclusions if c.verdict == "fails"][:1]
            return [_lift(c, part.names) for c in failing]
    if any(verdict is None for verdict, _, _ in decided_groups):
        raise Rejected("a group's proofs do not decide its C3 (and no group fails)")
    points = []
    unique = True
    for _, conclusions, part in decided_groups:
        x_star = next(c.facts["x_star"] for c in conclusions if (c.part, c.verdict) == ("minimiser_global", "holds")
                      and c.facts.get("x_star"))
        unique = unique and any((c.part, c.facts.get("unique")) == ("minimiser_global", "yes") for c in conclusions)
        points.append(f"{', '.join(part.names[:3])}{', ...' if len(part.names) > 3 else ''}: {x_star}")
    shown = "; ".join(points[:6]) + (f"; ... ({len(points)} parts)" if len(points) > 6 else "")
    x_star = f"(the point made of each part's x*: {shown})"
    facts = {"x_star": x_star, "where": x_star}
    out = [Conclusion("asymptotically_stable", "holds", facts),
           Conclusion("minimiser_global", "holds", {"x_star": x_star, "where": "", "unique": "yes" if unique else "no"})]
    if not unique:
        out.append(Conclusion("each_minimiser_stable", "holds", {"where": "(each part's are)"}))
    return out
