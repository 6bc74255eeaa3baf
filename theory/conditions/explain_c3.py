"""What an undecided C3 says: which part the kernel proved, which step blocks the other, what would settle it.

Presentation of the kernel's conclusions and rejections (nothing is decided here), for
:data:`.certify_c3.C3_EXPLAINERS`:

- the local part proven (``c3.krawczyk``) but no global sub-check: the box, and the rejections;
- blocked at a kink (the search's least-J point sits where J is not differentiable, as in the
  role-assignment task of eq. (6)): if that point is global C3 fails, and what would prove it;
- blocked at the local step: no Krawczyk box (no converged minimiser, or a near-singular Hessian,
  where the minimisers may form a continuum).
"""
from __future__ import annotations

from bcast.theory.verdicts import Verdict

__all__ = ["explain"]


def explain(result: Verdict, session) -> Verdict:
    """An undecided C3 that the kernel proved locally: say which part holds and what would settle the other."""
    if session is None or result.verdict != "unknown":
        return result
    parts = {(c.part, c.verdict): c for c in session.conclusions}
    stable = parts.get(("asymptotically_stable", "holds"))
    if stable is None:
        return _explain_kink(result) if _has_kink(result) else _explain_local(result, session)
    reasons = [reason for aim, reason in session.rejections if "minimiser_global" in aim]
    why = ("; the global sub-checks were rejected: " + "; ".join(dict.fromkeys(reasons))[:300]) if reasons else \
        "; no global sub-check applied (J has no positive definite quadratic part with bounded-below other terms, " \
        "and J at the point is not ~0)"
    detail = (f"local part proven (kernel, c3.krawczyk): x* {stable.facts['x_star']} is the only critical point "
              "there, a strict local minimiser and an asymptotically stable equilibrium of z' = -nabla J(z); "
              "global part not proven: that x* is J's global minimiser" + why + ". What would settle it: a lower "
              "bound of J outside a bounded region and an interval branch and bound of J over that region (or a "
              "convex or sum-of-squares structure of J)")
    return result.with_changes(detail=detail + "; the search: " + result.detail[:300])


def _has_kink(result: Verdict) -> bool:
    return any(c.name == "minimiser_differentiable" and (c.data or {}).get("kink") for c in result.checks)


def _explain_local(result: Verdict, session) -> Verdict:
    """C3 blocked before any box: say so, with the kernel's reasons, and what would settle it."""
    if any(c.verdict != "unknown" for c in session.conclusions) or result.data.get("x_star_exact"):
        return result
    reasons = [reason for aim, reason in session.rejections if "asymptotically_stable" in aim]
    best = (result.data or {}).get("best_points") or []
    where = ""
    if best:
        J, point = best[0]
        where = f" (the least J found is {J:.6g}, at |x|_oo ~ {max(abs(v) for v in point):.3g})"
    eigen = ((result.data or {}).get("minimisers") or [{}])[0].get("hessian_eigenvalues")
    if eigen and min(eigen) <= 1e-6 * max(1.0, max(abs(e) for e in eigen)):
        where += (" and its numerical Hessian is near-singular there (eigenvalues from "
                  f"{min(eigen):.3g}): the minimisers may form a continuum, and then C3 fails; a certificate of "
                  "that needs an invariance of J (c3.invariant-direction covers translations only)")
    detail = ("blocked at the local step: no Krawczyk box around a minimiser was certified" + where
              + ("; the kernel rejected: " + "; ".join(dict.fromkeys(reasons))[:300] if reasons else
                 "; Newton's method from the search's best points did not settle on a critical point")
              + ". What would settle it: a converged minimiser with a positive definite Hessian (a Krawczyk box), "
              "then a global sub-check")
    return result.with_changes(detail=detail + "; the search: " + result.detail[:600])


def _explain_kink(result: Verdict) -> Verdict:
    """C3 blocked at a kink (role assignment, eq. (6)): which step blocks it and what would settle it."""
    check = next((c for c in result.checks if c.name == "minimiser_differentiable" and (c.data or {}).get("kink")),
                 None)
    if check is None:
        return result
    kink = check.data["kink"]
    level = (result.data or {}).get("minimisers", [{}])[0].get("J")
    detail = ("blocked at the global step: the least-J point the search found"
              + (f" (J = {level:.6g})" if isinstance(level, float) else "")
              + f" sits on the kink set {kink.get('singular_set', '?')}, where J is not differentiable (exact "
              "one-sided derivatives), so no Krawczyk box applies there, and if that point is J's global minimiser "
              "C3 fails (x* is then not an equilibrium of z' = -nabla J(z)). No rule locates J's global minimiser: "
              "J has no positive definite quadratic part, is not convex, and is not ~0 at the point, so "
              "c3.global-nonnegative, c3.global-sublevel and c3.global-convex do not apply. What would settle it: "
              "a certified lower bound of J over R^{nN} (interval branch and bound over the region where J <= "
              "J(point), bounded by coercivity, with one-sided derivatives at the kinks) proving the kink point "
              "global (then C3 fails), or a differentiable point of lower J with a Krawczyk box and a global "
              "sub-check (then C3 holds)")
    return result.with_changes(detail=detail + "; the search: " + result.detail[:300])
