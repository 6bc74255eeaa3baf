"""C1 per template: Hessian bounds of each template once, times how often each robot appears in its index set.

``c1.templates`` (holds).  J = sum_t w_t T_t read per template (:mod:`.templates`); ``methods``
gives one term method of :data:`.rules_c1.TERM_METHODS` per written term (polynomial, the
profiles of :mod:`.profiles`, ...).  A method bounds |d^2 T / dv_a dv_b| <= B_ab over all of its
tree's space and proves the tree C^2 there:

- a translation-invariant template (every instance is h(y), y = x - p renamed, an affine bijection):
  the method runs **once**, on the representative h over R^{local}; instance a's Hessian is h's,
  placed at a's coordinates (i < j, so distinct local variables land on distinct coordinates), so
  B bounds every instance's Hessian on R^{nN};
- any other template: the method runs on each instance (the targets as numbers);
- a plain term: the method runs on the term over the domain, as ``c1.terms`` does.

Then |H_ab| <= sum_t |w_t| B_t,ab and ||H||_2 <= max_a sum_b |H_ab| (a symmetric matrix's
spectral norm is at most its largest absolute row sum) <= max_a sum_t |w_t| R_t(a), R_t(a) the row
sums of the instances that touch coordinate a.  For the once-per-template case these are counted,
not visited: coordinate (r, d) lies in 1 instance of a sum over robots, and in N - r pairs as the
first robot and r - 1 as the second, so its row sum is |w| ((N - r) R(x_1_d) + (r - 1) R(x_2_d))
with R the representative's row sums.  J is C^2 as a finite sum of C^2 terms.
"""
from __future__ import annotations

from flint import arb

from bcast.kernel.core import Conclusion, Rejected, number, rational_text, rule
from bcast.kernel.reals import Iv
from bcast.kernel.rules_c1 import decimal, round_up, term_bounds
from bcast.kernel.templates import local_name, written

__all__ = ["term_rows"]


def _bounds(node, method, box, ctx) -> dict:
    """``{(a, b): arb}``: the method's bounds on one tree's Hessian entries (cached per shape and method)."""
    return term_bounds(node, method, box, ctx, ctx.__dict__.setdefault("_template_bounds", {}))


def term_rows(bounds: dict) -> dict:
    """Each variable's absolute row sum of a symmetric matrix given by its upper-triangle bounds."""
    rows: dict = {}
    for (a, b), value in bounds.items():
        rows[a] = rows.get(a, arb(0)) + value
        if a != b:
            rows[b] = rows.get(b, arb(0)) + value
    return rows


@rule("c1.templates", "C1",
       "per-template Hessian bounds, counted by how often each robot appears, and their largest row sum")
def c1_templates(data, ctx):
    """C1 holds: per-template Hessian bounds and row sums (see the module docstring)."""
    w = written(ctx)
    methods = data.get("methods")
    if not (isinstance(methods, list) and len(methods) == len(w.terms)):
        raise Rejected(f"c1.templates needs one method per written term ({len(w.terms)} terms)")
    N, n = w.N, w.n
    rows = [arb(0)] * (N * n)
    whole_box = None
    domain = ctx.box
    for term, method in zip(w.terms, methods):
        ctx.tick()
        scale = arb(abs(term.weight))
        if term.index is not None and term.invariant:
            if not term.node.variables() or w.count(term) == 0:
                continue
            if whole_box is None:
                whole_box = {local_name(k, d): Iv.whole() for k in (1, 2) for d in range(1, n + 1)}
            R = term_rows(_bounds(term.node, method, whole_box, ctx))
            per_slot = [[scale * R.get(local_name(k, d), arb(0)) for d in range(1, n + 1)]
                        for k in range(1, term.slots + 1)]
            for r in range(1, N + 1):
                counts = [w.appearances(term, r, k) for k in range(1, term.slots + 1)]
                for d in range(n):
                    rows[(r - 1) * n + d] += sum((c * per_slot[k][d] for k, c in enumerate(counts) if c),
                                                 arb(0))
                if r % 256 == 0:
                    ctx.tick()
            continue
        for instance in w.instances(term):
            if not instance.node.variables():
                continue
            box = domain if term.index is None else {v: Iv.whole() for v in instance.local}
            R = term_rows(_bounds(instance.node, method, box, ctx))
            for name, coordinate in zip(instance.local, instance.coordinates):
                if name in R:
                    rows[coordinate] += scale * R[name]
    omega = max((v.upper() for v in rows), default=arb(0))
    if data.get("omega_0") is None:
        claimed = round_up(omega)
    else:
        claimed = number(data.get("omega_0"))
        if not arb(claimed) >= omega:
            raise Rejected(f"omega_0 = {rational_text(claimed)} is below the certified row-sum bound {omega.str(10)}")
    return [Conclusion("twice_differentiable", "holds", {}),
            Conclusion("hessian_bounded", "holds", {"omega_0": decimal(claimed)})]
