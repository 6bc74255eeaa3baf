"""The "why" of a certified C1: the rule tree of a ``c1.terms`` proof, term shape by term shape.

Presentation only (nothing is decided here): each distinct written term shape (terms equal up to
renaming their variables count once, with their multiplicity) is shown with the kernel's method
and the bound the kernel computed for it, under the rule that combines them:
omega_0 >= max_a sum_b |H_ab| >= ||nabla^2 J||_2, |H_ab| <= sum_t B_t,ab.
"""
from __future__ import annotations

from fractions import Fraction

from bcast.kernel import algebra
from bcast.kernel.reals import precision
from bcast.kernel.rules_c1 import TERM_METHODS, canonical
from bcast.theory.verdicts import Verdict

__all__ = ["node_text", "c1_rule_tree", "explain_c1"]

_PRECEDENCE = {"add": 1, "neg": 2, "mul": 3, "div": 3, "floordiv": 3, "pow": 5}


def node_text(node, limit: int = 120) -> str:
    """The written tree as text (Python precedence, as few parentheses as it needs), cut at ``limit``."""
    text = _text(node)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _wrap(child, level):
    text = _text(child)
    return f"({text})" if _PRECEDENCE.get(child.op, 9) < level or (child.op == "num" and child.value < 0) else text


def _text(node) -> str:
    op = node.op
    if op == "num":
        value = Fraction(node.value)
        return str(value.numerator) if value.denominator == 1 else f"{value.numerator}/{value.denominator}"
    if op in ("var", "const"):
        return str(node.value)
    if op == "add":
        out = _text(node.args[0])
        for child in node.args[1:]:
            out += " - " + _wrap(child.args[0], 2) if child.op == "neg" else " + " + _text(child)
        return out
    if op == "neg":
        return "-" + _wrap(node.args[0], 3)
    if op in ("mul", "div", "floordiv"):
        symbol = {"mul": "*", "div": "/", "floordiv": "//"}[op]
        parts = [_wrap(node.args[0], 3)] + [_wrap(c, 4) for c in node.args[1:]]
        return symbol.join(parts)
    if op == "pow":
        return f"{_wrap(node.args[0], 6)}**{_wrap(node.args[1], 5)}"
    return f"{node.value}({', '.join(_text(a) for a in node.args)})"


def _method_text(method: dict) -> str:
    name = method.get("method")
    if name == "affine":
        return "affine profile g(a.x + b): |H_ab| <= sup_R |g''| |a_a a_b|"
    if name == "quadratic":
        return ("quadratic profile g(Q), Q = q0 + sum w_j (L_j.x + b_j)^2: |H_ab| <= sup(4 sqrt(S_aa S_bb) "
                "|(s - q0) g''| + 2 |S_ab| |g'|), |H_aa| <= 2 S_aa sup max(|g'|, |g' + 2 (s - q0) g''|)")
    if name == "polynomial":
        return "polynomial of degree <= 2: constant Hessian"
    if name == "cover":
        return "interval jets on a bisection cover"
    return str(name)


def c1_rule_tree(session) -> list:
    """Lines of the rule tree of the session's ``c1.terms`` proof ([] when there is none)."""
    proof = next((p for p in session.proofs if p["rule"] == "c1.terms"), None)
    if proof is None:
        return []
    ctx = session.ctx
    methods = proof["data"].get("methods")
    written = algebra.terms(ctx.tree.root)
    if isinstance(methods, str):
        methods = [{"method": methods}] * len(written)
    omega = next((c.facts.get("omega_0") for c in session.conclusions if c.part == "hessian_bounded"), "?")
    lines = [f"omega_0 = {omega} >= max_a sum_b |H_ab| >= ||nabla^2 J||_2, with |H_ab| <= sum over the written "
             "terms of their bounds (kernel: c1.terms)"]
    shapes: dict = {}
    for (sign, node), method in zip(written, methods):
        if not node.variables():
            continue
        key = (canonical(node, ctx.order)[0], repr(method))
        if key in shapes:
            shapes[key][2] += 1
            continue
        shapes[key] = [node, method, 1]
    for node, method, count in shapes.values():
        bound = ""
        try:
            with precision():
                found = TERM_METHODS[method["method"]](node, canonical(node, ctx.order)[1], ctx.box, method, ctx)
            if found:
                top = max(found.values(), key=lambda v: float(v.upper().mid()))
                bound = f", max |H_ab| <= {float(top.upper().mid()):.6g}"
        except Exception:  # noqa: BLE001 - a display only; the kernel has already checked the proof
            bound = ""
        times = f"{count} terms like " if count > 1 else ""
        lines.append(f"  {times}{node_text(node)}: {_method_text(method)}{bound}")
    return lines


def explain_c1(result: Verdict, session) -> Verdict:
    """A C1 that the kernel's c1.terms decided: the rule tree in ``data["why"]`` and after the detail."""
    if session is None or result.verdict != "holds":
        return result
    lines = c1_rule_tree(session)
    if not lines:
        return result
    data = {**result.data, "why": lines}
    data.setdefault("omega_0_norm", "spectral norm <= max absolute row sum of termwise Hessian bounds (kernel)")
    if data.get("omega_0_norm") is None:
        data["omega_0_norm"] = "spectral norm <= max absolute row sum of termwise Hessian bounds (kernel)"
    if all(m.get("method") == "polynomial" for m in _methods(session)):
        return result.with_changes(data=data)  # a quadratic J: the detail already says why
    why = "; ".join(line.strip() for line in lines[1:])
    return result.with_changes(data=data, detail=f"{result.detail}; why: {why}"[:2000])


def _methods(session) -> list:
    proof = next((p for p in session.proofs if p["rule"] == "c1.terms"), None)
    methods = [] if proof is None else proof["data"].get("methods")
    return [{"method": methods}] if isinstance(methods, str) else [m for m in methods if isinstance(m, dict)]
