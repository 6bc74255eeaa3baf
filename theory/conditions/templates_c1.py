"""C1 of a structured task, per template: one term method per written term, proposed here, checked by the kernel.

A searcher (nothing here decides): for each term of the kernel's per-template reading
(:mod:`bcast.kernel.templates`) it proposes a method of :data:`bcast.kernel.rules_c1.TERM_METHODS`
-- ``polynomial`` for a polynomial of degree <= 2, else the affine or quadratic profile that
:func:`.propose_c1.propose_profile` finds on the template's representative (on its first instance
when the template is not translation-invariant: the kernel then checks the same method on every
instance) -- and asks the kernel's ``c1.templates`` rule, which bounds each template once and counts
how often each robot appears.  The sympy J and the expanded tree are never built.  A structured task
that this leaves undecided takes the expanded path when that is small
(:func:`.structured.expansion_affordable`).
"""
from __future__ import annotations

from bcast.kernel import algebra
from bcast.kernel.reals import Iv, precision
from bcast.kernel.rules_c1 import canonical
from bcast.theory.conditions.structured import expansion_affordable, is_structured, placeholder, reading, session_for
from bcast.theory.verdicts import Verdict

__all__ = ["prepass_c1_templates", "certify_c1_templates", "check_c1_templates", "template_rule_tree"]


def _method(node, ctx):
    """A term method for one tree (polynomial, or a profile the kernel's method accepts), or None."""
    from bcast.theory.conditions.propose_c1 import propose_profile

    names = canonical(node, ctx.order)[1]
    try:
        if algebra.polynomial(node, algebra.context(names)).total_degree() <= 2:
            return {"method": "polynomial"}
    except algebra.NotPolynomial:
        pass
    with precision():
        return propose_profile(node, names, {v: Iv.whole() for v in names}, ctx)


def _methods(w, ctx) -> list | None:
    out = []
    for term in w.terms:
        node = term.node if term.invariant else next(iter(w.instances(term))).node
        if not node.variables():
            out.append({"method": "polynomial"})
            continue
        method = _method(node, ctx)
        if method is None:
            return None
        out.append(method)
    return out


def _templates(verdict, task, box):
    """The per-template certificate for C1 (a session whose verdict may stay undecided)."""
    s = session_for("C1", task, box)
    if s is None:
        return None
    w = reading(s)
    if w is None:
        return s
    from bcast.theory.conditions.templates_fails import propose_template_growth, propose_template_kink

    methods = _methods(w, s.ctx)
    if methods is not None and s.prove("c1.templates", {"methods": methods},
                                       aim=("twice_differentiable", "hessian_bounded")):
        return s
    if propose_template_kink(s, w) or propose_template_growth(s, w):
        return s
    if methods is None:
        s.rejections.append((("hessian_bounded",), "no term method (polynomial, affine or quadratic profile) fits "
                             "every template"))
    return s


def certify_c1_templates(verdict, task, box, search=True):
    """C1 of a structured task per template; when that is undecided and the expansion small, the expanded
    path: its search (``search``) and its certificate."""
    from bcast.theory.conditions.certify_c1 import certify_c1_expanded, finish_c1

    s = _templates(verdict, task, box)
    if (s is None or s.verdict is None) and expansion_affordable(task):
        if search:
            from bcast.theory.conditions.c1 import check_c1_expanded

            verdict = check_c1_expanded(task, box)
        return certify_c1_expanded(verdict, task, box, search=search)
    if s is None:
        from bcast.theory.conditions.certify import reconcile

        return reconcile(verdict, None)
    return finish_c1(verdict, s, box)


def prepass_c1_templates(task, box):
    """The kernel's own per-template proposal for C1, before any search."""
    return certify_c1_templates(placeholder("C1"), task, box, search=False)


def check_c1_templates(task, box) -> Verdict | None:
    """The search's C1 verdict for a structured task (None for any other task).

    The per-template proposals are the search, so it is "unknown", saying so; the expanded search runs
    only after them, in the certifier, when they leave C1 undecided and the expansion is small.
    """
    if not is_structured(task):
        return None
    detail = ("J keeps its sums (templates over robots and pairs); the per-template proposals are the search "
              "(no term method fits every template, or the kernel rejected it: see the kernel's reasons)"
              + ("" if expansion_affordable(task) else "; the expanded J is not searched at this size"))
    return Verdict("C1", "unknown", "per-template search", detail)


def _display(term):
    """The term as written: a template's body with its robots' coordinates and targets named by the indices."""
    from bcast.kernel import syntax
    from bcast.kernel.templates import substitute

    if term.index is None:
        return term.node
    return substitute(term.body, lambda leaf: syntax.Node(
        "var", (), f"{'x' if leaf.op == 'xref' else 'p'}_{leaf.value[0]}_{leaf.value[1]}", 0))


def template_rule_tree(session) -> list:
    """Lines of the rule tree of the session's ``c1.templates`` proof ([] when there is none)."""
    from bcast.kernel.templates import written
    from bcast.theory.conditions.why import _method_text, node_text

    proof = next((p for p in session.proofs if p["rule"] == "c1.templates"), None)
    if proof is None:
        return []
    w = written(session.ctx)
    omega = next((c.facts.get("omega_0") for c in session.conclusions if c.part == "hessian_bounded"), "?")
    lines = [f"omega_0 = {omega} >= max_a sum_b |H_ab| >= ||nabla^2 J||_2, each template's bounds counted by how "
             "often a robot appears in its index set (kernel: c1.templates)"]
    for term, method in zip(w.terms, proof["data"]["methods"]):
        if term.index is None:
            where = "plain term"
        elif term.index.kind == "robots":
            where = f"sum over the {w.count(term)} robots {term.index.indices[0]}"
        else:
            where = (f"sum over the {w.count(term)} pairs {'<'.join(term.index.indices)}: each robot in "
                     f"{w.N - 1} of them")
        once = "once" if term.invariant else "on every instance"
        lines.append(f"  {node_text(_display(term))} ({where}): {_method_text(method)}, bounded {once}")
    return lines


def explain_templates(result: Verdict, session) -> Verdict:
    """A C1 that ``c1.templates`` decided: its rule tree in ``data["why"]`` and after the detail."""
    if session is None or result.verdict != "holds":
        return result
    lines = template_rule_tree(session)
    if not lines:
        return result
    why = "; ".join(line.strip() for line in lines[1:])
    return result.with_changes(data={**result.data, "why": lines}, detail=f"{result.detail}; why: {why}"[:2000])
