"""The paper's instability claim for the standard controller (eq. (4)), beside the modified one (eq. (7)).

The claim is existential ("there is a possibility ... diverges"), so one verified
divergent realisation of positive probability proves it: ``holds`` when a standard
run left the bound, the perturbation is Bernoulli (the run up to step k is fixed by
finitely many signs, a pattern of probability 2^(-nN m) > 0), and the run re-computed
in interval arithmetic from x(0) and the recorded signs leaves the bound too
(:func:`verify_standard_divergence`).  A float-only divergence, or one under a
continuous perturbation (a single realisation has probability 0), stays ``unknown``.

The contrast -- the modified controller bounded on the same draws -- is a universal
statement over realisations (C2) and is only sampled.  It is the sub-verdict
``modified_bounded`` in ``checks``, reported beside the claim: it never upgrades the
verdict (so a ``holds`` may sit over an ``unknown`` contrast), but if the modified
controller diverges on a Bernoulli realisation re-verified in interval arithmetic (the
same re-run, with gamma), the paper's contrast (Figs. 4, 7) fails and so does the claim,
with that witness.  A float-only divergence of the modified controller leaves the
contrast ``unknown``.
"""
from __future__ import annotations

from fractions import Fraction

import numpy as np

from bcast.errors import InputError
from bcast.jsonio import to_jsonable
from bcast.proofs_checks.claims.common import Claim
from bcast.sim.config import DEFAULT_BOUND
from bcast.theory.verdicts import Verdict

NAME = "instability"
WHERE = "Introduction; Section 2 (standard broadcast control, Fig. 4); the contrast in Figs. 4 and 7"
STATEMENT = ("with the standard controller (eq. (4)), 'there is a possibility that the deterministic input becomes "
             "too large to execute and numerically diverges as k -> oo'")

#: Pairs of steps reported before a divergence.
HISTORY_PAIRS = 6

INSTABILITY_CLAIM = (
    "the paper (Introduction; Section 2, Fig. 4): with the standard controller (eq. (4)) 'there is a possibility "
    "that the deterministic input becomes too large to execute and numerically diverges'. Checked as the "
    "existential statement P(max_ij |x_ij(k)| > bound for some k) > 0 for this task, x(0), gains and perturbation "
    "(bound = the divergence rule of sim)"
)

#: Working precision (bits) of the interval re-computation of a divergent run.
INTERVAL_PRECISION = 113


def _divergence_report(tr):
    runs = []
    for r in range(tr.runs):
        k_div = int(tr.divergence_step[r])
        entry = {"run": r, "diverged": k_div >= 0, "divergence_step": k_div if k_div >= 0 else None}
        alive = np.flatnonzero(tr.alive[r])
        if alive.size:
            j = int(alive[-1]) if k_div >= 0 else int(np.nanargmax(np.abs(tr.delta_J[r])))
            entry.update({
                "pair_k": int(2 * j), "abs_Delta_J": float(abs(tr.delta_J[r, j])),
                "max_abs_d": float(np.nanmax(np.abs(tr.d[r, j]))), "a": float(tr.a[j]), "c": float(tr.c[j]),
                "max_abs_x_next": float(np.nanmax(np.abs(tr.x_even[r, j + 1]))) if np.isfinite(
                    tr.x_even[r, j + 1]).any() else None,
            })
        finite = tr.cost[r][np.isfinite(tr.cost[r])]
        entry["last_finite_J"] = float(finite[-1]) if finite.size else None
        if k_div >= 0:
            history = []
            for j in alive[:HISTORY_PAIRS]:
                history.append({"k": int(2 * j), "abs_Delta_J": float(abs(tr.delta_J[r, j])),
                                "max_abs_d": float(np.nanmax(np.abs(tr.d[r, j]))),
                                "max_abs_x(2k)": float(np.nanmax(np.abs(tr.x_even[r, j])))})
            entry["history"] = history
        runs.append(entry)
    return runs


def _witness_run(tr, first):
    """(run, k, the even draws beta(0..2(m-1)) that fix the run up to step k, witness dict) of a divergent run."""
    k_div, r = int(first["divergence_step"]), int(first["run"])
    m = (k_div + 1) // 2  # even draws beta(0), ..., beta(2(m-1)) fix the run up to step k_div
    betas = tr.beta[r, :m]
    witness = {"run": r, "k": k_div, "x(0)": to_jsonable(tr.x_even[r, 0]), "beta(2j), j < m": to_jsonable(betas)}
    return r, k_div, m, betas, witness


def _recheck(tr, task, gains, perturbation, r, k_div, betas, e=None):
    """The interval re-run of a divergent Bernoulli run (None when the draws are not +-1 signs)."""
    if getattr(perturbation, "name", None) != "bernoulli" or not np.isfinite(betas).all():
        return None
    return verify_divergence(task, gains, tr.x_even[r, 0], betas, k_div, tr.config.get("bound", DEFAULT_BOUND), e=e)


def check(evidence) -> Verdict:
    """The instability claim on ``evidence.standard``, with ``evidence.modified`` as the contrast (module docstring)."""
    standard, modified, e = evidence.standard, evidence.modified, evidence.e
    task, gains, perturbation = evidence.task, evidence.gains, evidence.perturbation
    std, mod = _divergence_report(standard), _divergence_report(modified)
    iters = int(standard.cost.shape[1] - 1)
    data = {"claim": INSTABILITY_CLAIM, "standard": std, "modified": mod, "iters": iters}
    n_std = sum(r["diverged"] for r in std)
    n_mod = sum(r["diverged"] for r in mod)
    R = len(std)
    name = getattr(perturbation, "name", None)
    mod_note = ""
    if n_mod:
        first_mod = next(r for r in mod if r["diverged"])
        r_m, k_m, _, betas_m, w_mod = _witness_run(modified, first_mod)
        mod_check = _recheck(modified, task, gains, perturbation, r_m, k_m, betas_m, e=e)
        w_mod = {"modified_first_divergence": first_mod, **w_mod, "interval_check": mod_check}
        if mod_check is not None and mod_check["verified"]:
            contrast_check = Verdict(
                "modified_bounded", "fails", "simulation, the divergent run re-verified in interval arithmetic",
                f"diverged in {n_mod} of {R} runs; run {r_m} re-computed in {INTERVAL_PRECISION}-bit interval "
                f"arithmetic leaves the bound at k = {k_m} (a Bernoulli pattern of positive probability)",
                witness={**w_mod, "verification": mod_check},
                statement="the modified controller stays bounded on the same draws (for every realisation: C2)")
            return Verdict(NAME, "fails", "simulation, the modified controller's divergence re-verified in interval "
                           "arithmetic",
                           f"the modified controller diverged in {n_mod} of {R} runs, re-verified in interval "
                           "arithmetic for one of positive probability, so the paper's contrast (standard diverges, "
                           "modified does not) fails", witness={**w_mod, "verification": mod_check},
                           checks=(contrast_check,), statement=STATEMENT, data=data)
        reason = ("the perturbation is continuous, so a single realisation has probability 0"
                  if name not in (None, "bernoulli") else
                  (f"the interval re-check did not confirm it: {mod_check['reason']}" if mod_check is not None else
                   "not re-checked in interval arithmetic"))
        data["modified_divergence_candidate"] = w_mod
        mod_note = (f"; the modified controller diverged in {n_mod} of {R} float runs, not a proof that the "
                    f"contrast fails ({reason})")
        contrast_check = Verdict(
            "modified_bounded", "unknown", "simulation (same seed for both controllers)",
            f"diverged in {n_mod} of {R} runs in floating point; not re-verified: {reason}",
            statement="the modified controller stays bounded on the same draws (for every realisation: C2)")
    else:
        contrast_check = Verdict(
            "modified_bounded", "unknown", "simulation (same seed for both controllers)",
            f"bounded in {R} runs of {iters} steps (a sample; cannot prove boundedness for all k)",
            statement="the modified controller stays bounded on the same draws (for every realisation: C2)",
        )
    fields = dict(checks=(contrast_check,), statement=STATEMENT, data=data)
    if not n_std:
        return Verdict(NAME, "unknown", "simulation (same seed for both controllers)",
                       f"neither controller diverged in {R} runs of {iters} steps; a sample cannot refute "
                       "an existential claim, nor prove it" if not n_mod else
                       f"the standard controller did not diverge in {R} runs of {iters} steps{mod_note}", **fields)
    first = next(r for r in std if r["diverged"])
    steps = "; ".join(
        f"step k={h['k']}: max|x(k)| = {h['max_abs_x(2k)']:.3g}, |Delta J| = {h['abs_Delta_J']:.3g}, "
        f"max|d| = {h['max_abs_d']:.3g}" for h in first.get("history", []))  # h["k"] = 2j, the even step
    why = (f"d = a (Delta J/c) beta^-1 is unlimited in eq. (4): {steps}; the last with a = "
           f"{first.get('a', float('nan')):.3g}, c = {first.get('c', float('nan')):.3g}")
    contrast = (f"the modified controller on the same draws stayed bounded in {R} runs of {iters} steps, its "
                f"deterministic step limited to ||gamma(d)||_inf <= e = {e:g} (a sample, not a proof: C2)"
                if not n_mod else mod_note.lstrip("; "))
    r, k_div, m, betas, w = _witness_run(standard, first)
    witness = {"standard_first_divergence": first, **w}
    interval = _recheck(standard, task, gains, perturbation, r, k_div, betas)
    if interval is not None:
        witness["interval_check"] = interval
    base = f"standard controller diverged in {n_std} of {R} runs (first at k = {k_div}; {why}); {contrast}"
    if interval is not None and interval["verified"]:
        m_signs = m * standard.beta.shape[2] * standard.beta.shape[3]
        return Verdict(
            NAME, "holds", "witness of an existential claim, re-verified in interval arithmetic",
            f"Claim: {INSTABILITY_CLAIM}. Proof: run {r} is fixed up to step {k_div} by x(0), the gains and the "
            f"{m_signs} Bernoulli signs of beta(0..{2 * (m - 1)}), a pattern of probability 2^-{m_signs} > 0; "
            f"recomputed in {INTERVAL_PRECISION}-bit interval arithmetic from those numbers, max|x({k_div})| >= "
            f"{interval['lower_bound_max_abs_x(k)']:.6g} > bound {interval['bound']:g}, so P(divergence by step "
            f"{k_div}) >= 2^-{m_signs} > 0. This proves the possibility the paper claims, not that every run "
            f"diverges (observed: {base}).", witness=witness, **fields)
    reason = ("the perturbation is continuous, so a single realisation has probability 0 (a proof would need an "
              "open set of draws)" if name not in (None, "bernoulli") else
              (f"the interval re-check did not confirm it: {interval['reason']}" if interval is not None else
               "not re-checked in interval arithmetic"))
    data["divergence_candidate"] = witness
    return Verdict(NAME, "unknown", "simulation (same seed for both controllers)",
                   f"Claim: {INSTABILITY_CLAIM}. Observed: {base}. Not a proof: {reason}", **fields)


# ---------------------------------------------------------------- rigorous re-check of a witness


def verify_divergence(task, gains, x0, betas, divergence_step, bound, e=None):
    """Re-run the standard (eq. (4), ``e`` None) or modified (eq. (7)) controller in interval arithmetic.

    From ``x0`` with the recorded beta(2j) (``betas`` (m, N, n): beta(0), beta(2), ...), the gains
    from their exact forms (:meth:`bcast.proofs_checks.certify.ExactModel.gain`) and e as its
    decimal; returns ``{"verified": bool, "reason": str, ...}``: verified when the enclosure of
    max_ij |x_ij(k)| at ``divergence_step`` lies entirely above ``bound``, so the exact-arithmetic
    run (not just its floating-point image) leaves the bound there.
    """
    from bcast.proofs_checks.certify import ExactModel, Real, Undecided, clip, precision
    from bcast.theory.intervals import Unresolved

    K = int(divergence_step)
    betas = np.asarray(betas, dtype=float)
    if not np.all(np.abs(betas) == 1.0):
        return {"verified": False, "reason": "interval re-check implemented for beta_ij = +-1 only"}
    model = ExactModel(task, gains, 1.0 if e is None else e)
    try:
        program = model.cost_program
        with precision(INTERVAL_PRECISION):
            def cost(x):
                return program.evaluate(x)[0]

            x = [Real.of(float(v)).interval for v in np.asarray(x0, dtype=float).ravel()]
            y_stored, beta, c_beta = None, None, None
            for k in range(K):
                a_k, c_k = model.gain(gains.a, k).interval, model.gain(gains.c, k).interval
                if k % 2 == 0:
                    beta = betas[k // 2].ravel()
                    c_beta = [c_k * float(b) for b in beta]
                    y_stored = cost(x)
                    x = [xi + u for xi, u in zip(x, c_beta)]
                else:
                    delta_J = cost(x) - y_stored
                    d = [a_k * (delta_J / c_k) / float(b) for b in beta]
                    if e is not None:
                        d = [clip(Real(interval=v), model.e).interval for v in d]  # gamma(d), eq. (7)
                    x = [xi - cb - dv for xi, cb, dv in zip(x, c_beta, d)]
            magnitudes = []
            for v in x:  # the least |x_ij(K)| over each enclosure, exact
                lo, hi = Real(interval=v).bounds()
                magnitudes.append(lo if lo > 0 else (-hi if hi < 0 else Fraction(0)))
            exact_lower = max(magnitudes)
            width = max(float(v.delta) for v in x)
        verified = exact_lower > Fraction(float(bound))
        lower = float(exact_lower)
        controller = "standard (eq. (4))" if e is None else "modified (eq. (7))"
        return {"verified": bool(verified), "method": f"outward-rounded interval arithmetic (mpmath.iv, "
                f"{INTERVAL_PRECISION} bits): the run re-computed from x(0), the recorded signs and the exact gains",
                "semantics": "the float run only found the signs; x(0), the signs beta(0..k-1), the gains' exact "
                             "forms and e are the given inputs, and the exact run from them is enclosed",
                "relation": "max_ij |x_ij(k)| > bound for every point of the enclosure",
                "k": K, "controller": controller, "lower_bound_max_abs_x(k)": lower,
                "largest_enclosure_width": width, "bound": float(bound), "precision_bits": INTERVAL_PRECISION,
                "gains": "exact forms of the schedules (schedule.expr at each k)",
                "reason": ("interval enclosure of max|x(k)| lies above the bound" if verified else
                           "the enclosure of max|x(k)| does not exceed the bound (the float run may have "
                           "diverged through overflow of J only)")}
    except (Unresolved, Undecided, ValueError, ZeroDivisionError, ArithmeticError, TypeError, InputError) as exc:
        return {"verified": False, "reason": f"interval evaluation unresolved: {exc}"}


def verify_standard_divergence(task, gains, x0, betas, divergence_step, bound):
    """:func:`verify_divergence` for the standard controller (eq. (4))."""
    return verify_divergence(task, gains, x0, betas, divergence_step, bound)


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
