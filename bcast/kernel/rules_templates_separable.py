"""C3 of a J that is, robot by robot, one function of n variables: J(x) = sum_i F(x_i - s_i) + const.

Part of the trusted kernel; J is read per template (:mod:`.templates`), never expanded.

``c3.templates-separable``: every written term of J is a template over the robots whose body names
only its own robot (``sum(i, BODY)``), every one translation-invariant with the targets
(:func:`.templates.translation_invariant`: each instance is the representative at y = x_i - p_i), or
every one naming no target (y = x_i), or a term without variables.  Then

    J(x) = sum_{i=1..N} F(x_i - s_i) + const,   F = sum_t w_t h_t,

with h_t the representatives (local variables x_1_1 .. x_1_n) and s_i = p_i (or 0).  F is read as a
task of its own (:class:`.rules_separable.Part`, R^n), and the certificate's ``proofs`` are proofs of
any C3 rule about F, each checked on F with its own ``proves`` and ``statement``.  The robots'
coordinates are disjoint and each robot's part is F moved by s_i, so this is ``c3.separable`` with N
groups, each a translate of the first (that rule's argument): the gradient flow of J is the product
of N copies of F's flow, each moved by s_i, and J's global minimisers are the points whose every
robot is at s_i + u with u a global minimiser of F.  Hence, with F's verdict decided by its proofs:

- F holds: J attains its minimum; every global minimiser of J is asymptotically stable (a product of
  asymptotically stable equilibria of decoupled flows); unique exactly when F's is;
- F fails: J fails with the same part: no global minimiser of F means none of J; no asymptotically
  stable equilibrium of F's flow means none of J's (start beside x* in robot 1's coordinates); F not
  differentiable at, or not stable at, a global minimiser carries over to every global minimiser of J
  (restrict J to robot 1's coordinates, the others at a minimiser).

The cost is one template's proofs, whatever N: the instances are never visited.
"""
from __future__ import annotations

from fractions import Fraction

from bcast.kernel import syntax
from bcast.kernel.core import Conclusion, Rejected, check_proof, decided, rule
from bcast.kernel.rules_separable import Part
from bcast.kernel.templates import local_name, written

__all__ = ["separable_part", "MAX_PART_PROOFS"]

#: Proofs about F one certificate may carry.
MAX_PART_PROOFS = 16


def separable_part(ctx):
    """``(part, shifted)``: F as a :class:`Part` over x_1_1 .. x_1_n, and whether s_i = p_i; Rejected when J
    is not of that form (see the module docstring)."""
    w = written(ctx)
    pieces, shifts = [], set()
    for term in w.terms:
        if term.index is None:
            if term.node.variables():
                raise Rejected("a plain term with variables: J is not one function per robot")
            continue
        if term.index.kind != "robots" or not term.invariant:
            raise Rejected("every template must be over the robots and translation-invariant (or name no target)")
        shifts.add(term.shifted)
        weight = Fraction(int(term.weight.p), int(term.weight.q))
        node = term.node if weight == 1 else syntax.Node(
            "mul", (syntax.Node("num", (), weight, 0), term.node), None, 0)
        pieces.append(node)
    if not pieces:
        raise Rejected("J has no template over the robots")
    if len(shifts) != 1:
        raise Rejected("some templates are moved by the targets and others are not: the robots' parts differ")
    root = pieces[0] if len(pieces) == 1 else syntax.Node("add", tuple(pieces), None, 0)
    return Part(ctx, root, [local_name(1, d) for d in range(1, w.n + 1)]), shifts.pop()


def _lifted(conclusion, shifted: bool) -> Conclusion:
    """A failing conclusion about F, said of J (every robot's part is F moved)."""
    where = conclusion.facts.get("where", "").strip()
    inner = where[1:-1] if where.startswith("(") and where.endswith(")") else where
    text = f"(in F, each robot's part, at y = x_i - {'p_i' if shifted else '0'}{': ' + inner if inner else ''})"
    return Conclusion(conclusion.part, conclusion.verdict, {"where": text})


@rule("c3.templates-separable", "C3", "J = sum_i F(x_i - p_i): C3 of F, one robot's part, decided on its own")
def c3_templates_separable(data, ctx):
    """C3 of J from C3 of F (module docstring)."""
    part, shifted = separable_part(ctx)
    proofs = data.get("proofs")
    if not (isinstance(proofs, list) and 1 <= len(proofs) <= MAX_PART_PROOFS):
        raise Rejected("c3.templates-separable needs the proofs about F (a nonempty list)")
    conclusions = []
    for proof in proofs:
        conclusions += check_proof(proof, part, "C3")
    verdict = decided("C3", conclusions)
    if verdict is None:
        raise Rejected("the proofs about F do not decide its C3")
    if verdict == "fails":
        return [_lifted(c, shifted) for c in conclusions if c.verdict == "fails"][:1]
    best = next(c for c in conclusions if (c.part, c.verdict) == ("minimiser_global", "holds") and c.facts.get("x_star"))
    unique = any((c.part, c.facts.get("unique")) == ("minimiser_global", "yes") for c in conclusions)
    moved = "p_i + u" if shifted else "u"
    found = best.facts["x_star"].strip()
    found = found[1:-1] if found.startswith("(") and found.endswith(")") else found
    x_star = f"(every robot i at {moved}, u the x* of F, each robot's part: {found})"
    out = [Conclusion("asymptotically_stable", "holds", {"x_star": x_star, "where": x_star}),
           Conclusion("minimiser_global", "holds", {"x_star": x_star, "where": "", "unique": "yes" if unique else "no"})]
    if not unique:
        out.append(Conclusion("each_minimiser_stable", "holds", {"where": "(each robot's part's are)"}))
    return out
