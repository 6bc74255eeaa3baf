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
controller diverges, the paper's contrast (Figs. 4, 7) fails and so does the claim,
with that witness.
"""
from __future__ import annotations

import numpy as np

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
    contrast_check = Verdict(
        "modified_bounded", "fails" if n_mod else "unknown", "simulation (same seed for both controllers)",
        (f"diverged in {n_mod} of {R} runs" if n_mod else
         f"bounded in {R} runs of {iters} steps (a sample; cannot prove boundedness for all k)"),
        statement="the modified controller stays bounded on the same draws (for every realisation: C2)",
    )
    fields = dict(checks=(contrast_check,), statement=STATEMENT, data=data)
    if n_mod:
        w = next(r for r in mod if r["diverged"])
        return Verdict(NAME, "fails", "simulation (same seed for both controllers)",
                       f"the modified controller diverged in {n_mod} of {R} runs, so the paper's contrast "
                       "(standard diverges, modified does not) fails", witness=w, **fields)
    if not n_std:
        return Verdict(NAME, "unknown", "simulation (same seed for both controllers)",
                       f"neither controller diverged in {R} runs of {iters} steps; a sample cannot refute "
                       "an existential claim, nor prove it", **fields)
    first = next(r for r in std if r["diverged"])
    steps = "; ".join(
        f"step k={h['k']}: max|x(k)| = {h['max_abs_x(2k)']:.3g}, |Delta J| = {h['abs_Delta_J']:.3g}, "
        f"max|d| = {h['max_abs_d']:.3g}" for h in first.get("history", []))  # h["k"] = 2j, the even step
    why = (f"d = a (Delta J/c) beta^-1 is unlimited in eq. (4): {steps}; the last with a = "
           f"{first.get('a', float('nan')):.3g}, c = {first.get('c', float('nan')):.3g}")
    contrast = (f"the modified controller on the same draws stayed bounded in {R} runs of {iters} steps, its "
                f"deterministic step limited to ||gamma(d)||_inf <= e = {e:g} (a sample, not a proof: C2)")
    k_div = int(first["divergence_step"])
    r = int(first["run"])
    m = (k_div + 1) // 2  # even draws beta(0), ..., beta(2(m-1)) fix the run up to step k_div
    betas = standard.beta[r, :m]
    witness = {"standard_first_divergence": first, "run": r, "k": k_div,
               "x(0)": to_jsonable(standard.x_even[r, 0]), "beta(2j), j < m": to_jsonable(betas)}
    name = getattr(perturbation, "name", None)
    interval = None
    if name == "bernoulli" and np.isfinite(betas).all():
        interval = verify_standard_divergence(task, gains, standard.x_even[r, 0], betas, k_div,
                                              standard.config.get("bound", DEFAULT_BOUND))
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
    return Verdict(NAME, "unknown", "simulation (same seed for both controllers)",
                   f"Claim: {INSTABILITY_CLAIM}. Observed: {base}. Not a proof: {reason}", witness=witness, **fields)


# ---------------------------------------------------------------- rigorous re-check of a witness


def _iv_hull(*values):
    from mpmath import iv

    parts = [iv.mpf(v) if not isinstance(v, type(iv.mpf(0))) else v for v in values]
    return iv.mpf([min(p.a for p in parts), max(p.b for p in parts)])


def _iv_gain(schedule, k):
    """An interval containing schedule(k) for the exact printed numbers and their floats (paired power law or
    constant), else None."""
    from fractions import Fraction

    from mpmath import iv

    def number(key):
        exact = getattr(schedule, "exact", {}).get(key)
        as_float = iv.mpf(float(getattr(schedule, key)))
        if isinstance(exact, Fraction):
            return _iv_hull(as_float, iv.mpf(exact.numerator) / iv.mpf(exact.denominator))
        return as_float

    kind = getattr(schedule, "kind", None)
    if kind == "paired-power-law":
        base = iv.mpf(int(k) // 2 + 1) + number("shift")
        return number("scale") / iv.exp(number("exponent") * iv.log(base))
    if kind == "constant" and hasattr(schedule, "value"):
        return iv.mpf(float(schedule.value))
    return None


def verify_standard_divergence(task, gains, x0, betas, divergence_step, bound):
    """Re-run the standard controller (eqs. (3)-(4)) in interval arithmetic from x0 with the recorded beta(2j).

    ``betas`` (m, N, n) are beta(0), beta(2), ...; returns ``{"verified": bool, "reason": str, ...}``:
    verified when the enclosure of max_ij |x_ij(k)| at ``divergence_step`` lies entirely above ``bound``, so
    the exact-arithmetic run (not just its floating-point image) leaves the bound there.
    """
    from mpmath import iv

    from bcast.theory.intervals import IntervalProgram, Unresolved

    K = int(divergence_step)
    betas = np.asarray(betas, dtype=float)
    if not np.all(np.abs(betas) == 1.0):
        return {"verified": False, "reason": "interval re-check implemented for beta_ij = +-1 only"}
    program = IntervalProgram([task.expr], task.symbols)
    old = iv.prec
    iv.prec = INTERVAL_PRECISION
    try:
        def cost(x):
            return program.evaluate(x)[0]

        x = [iv.mpf(float(v)) for v in np.asarray(x0, dtype=float).ravel()]
        y_stored, beta, c_beta = None, None, None
        for k in range(K):
            a_k, c_k = _iv_gain(gains.a, k), _iv_gain(gains.c, k)
            if a_k is None or c_k is None:
                return {"verified": False, "reason": "interval gains implemented for paired power laws only"}
            if k % 2 == 0:
                beta = betas[k // 2].ravel()
                c_beta = [c_k * float(b) for b in beta]
                y_stored = cost(x)
                x = [xi + u for xi, u in zip(x, c_beta)]
            else:
                delta_J = cost(x) - y_stored
                x = [xi - cb - a_k * (delta_J / c_k) / float(b) for xi, cb, b in zip(x, c_beta, beta)]
        lower = max(min(abs(v.a), abs(v.b)) if not (v.a <= 0 <= v.b) else iv.mpf(0) for v in x)
        lower = float(lower.a) if hasattr(lower, "a") else float(lower)
        width = max(float(v.delta) for v in x)
        verified = lower > bound
        return {"verified": bool(verified), "k": K, "lower_bound_max_abs_x(k)": lower,
                "largest_enclosure_width": width, "bound": float(bound), "precision_bits": INTERVAL_PRECISION,
                "reason": ("interval enclosure of max|x(k)| lies above the bound" if verified else
                           "the enclosure of max|x(k)| does not exceed the bound (the float run may have "
                           "diverged through overflow of J only)")}
    except (Unresolved, ValueError, ZeroDivisionError, ArithmeticError, TypeError) as exc:
        return {"verified": False, "reason": f"interval evaluation unresolved: {exc}"}
    finally:
        iv.prec = old


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
