"""What the rescaling claim implies for Table 3's consensus task: the limited step cannot land lower.

The claim ``rescaling`` (:mod:`bcast.proofs_checks.claims.rescaling`, proved for
beta_ij = +-1) says the modified controller's pair of steps is the standard
one shortened: x(2k+2) = x(2k) - t d with t = 1 (standard, eq. (4)) or
t = ahat / a in (0, 1] (modified, eqs. (7), (13)), the same d of eq. (8).
For the consensus cost of eq. (21), J(x) = sum_i ||x_i - p_i||^2 (reading), with
m = nN, z = x(2k) - p, q = beta . z and w = 2 q + c m:

    Delta J = 2 c q + c^2 m,   d = a w beta   (beta^{-1} = beta for +-1),
    J(x(2k) - t d) = ||z||^2 - 2 t a w q + t^2 a^2 w^2 m,
    dJ/dt = 2 a w (t a w m - q),

so J along the step is a convex quadratic in t.  The two controllers differ
only where the limit is active, a |w| > e.  There dJ/dt <= 0 on all of [0, 1]:
it is affine in t, so t = 0 (-2 a w q) and t = 1 (a w (w (2 a m - 1) + c m),
using q = (w - c m)/2) suffice:

- w < 0: then q < 0, so -2 a w q < 0; and with 2 a m <= 1 the bracket
  w (2 a m - 1) + c m = |w| (1 - 2 a m) + c m is positive, times a w < 0;
- w > e / a: t = 1 needs w (1 - 2 a m) >= c m, which follows from
  **e (1 - 2 a m) >= a c m** and 2 a m < 1; it gives w >= c m, i.e. q >= 0 (t = 0).

Then J(x(2k) - d) <= J(x(2k) - t d) for every t in [0, 1]: from the same
state and the same draw, the standard pair lands at a J no larger than the
modified pair.  The condition involves a, c, e and m only and the left side
minus the right is decreasing in a and c, so for non-increasing gains (a paired
power law with positive scale and exponent, shift >= 0) it holds at every k once
it holds at k = 0 (:func:`check`, decided in exact rationals or outward-rounded
intervals).  2 a m < 1 says the standard step does not pass the minimum of J
along its own direction (it would at 2 a m > 1 as c -> 0: the "overshoot limit").

What this does not prove: that the modified controller's convergence time is
longer.  After one step the two trajectories are at different states, so the
statement compares one step from a common state, not the runs; the runs are
compared by the data (Table 3's paired statistics).
"""
from __future__ import annotations

from bcast.theory.verdicts import Verdict

NAME = "standard_step_no_worse"
STATEMENT = ("consensus (eq. (21)), beta_ij = +-1: at every step where the limit is active, the standard pair of steps "
             "from x(2k), beta(2k) reaches J(x(2k+2)) no larger than the modified pair from the same x(2k), beta(2k) "
             "(both along d of eq. (8), the modified one shortened by ahat / a: claim 'rescaling')")
CONDITION = "2 a m < 1 and e (1 - 2 a m) >= a c m, m = nN, at k = 0"


def _non_increasing(schedule) -> str | None:
    """Why ``schedule`` is non-increasing in k (None when that is not known here)."""
    if getattr(schedule, "kind", None) != "paired-power-law":
        return None
    exact = schedule.exact
    if exact["scale"] > 0 and exact["exponent"] >= 0 and exact["shift"] >= 0:
        return "scale / (k//2 + 1 + shift)^exponent, scale > 0, exponent >= 0, shift >= 0"
    return None


def check(task, gains, e, perturbation) -> Verdict:
    """The statement above for ``task`` (consensus), its gains, e and the perturbation law, as a Verdict.

    ``holds`` with the proof in the module docstring when the condition is decided at k = 0 and
    the gains are non-increasing; ``fails`` is never claimed for the statement (a failing
    condition only means the proof does not apply): that case is ``unknown``.
    """
    from bcast.proofs_checks.certify import ExactModel, Undecided, gt, le, precision

    family = getattr(getattr(task, "family", None), "name", None)
    if family != "consensus" or getattr(perturbation, "name", None) != "bernoulli":
        return Verdict(NAME, "unknown", "not applicable",
                       f"the argument is for the consensus cost with beta_ij = +-1 (got {family}, "
                       f"{getattr(perturbation, 'name', perturbation)})", statement=STATEMENT)
    reasons = [_non_increasing(gains.a), _non_increasing(gains.c)]
    m = task.N * task.n
    model = ExactModel(task, gains, e)
    try:
        with precision():
            a, c = model.gain(gains.a, 1), model.gain(gains.c, 1)  # a(1) = a(0), c(1) = c(0): paired
            two_a_m = a * (2 * m)
            below = gt(1, two_a_m)
            margin = model.e * (1 - two_a_m) - a * c * m
            enough = le(0, margin)
            values = {"a(0)": a.to_json(), "c(0)": c.to_json(), "2 a(0) m": two_a_m.to_json(),
                      "e (1 - 2 a m) - a c m": margin.to_json(), "m": m, "e": model.e.to_json()}
    except Undecided as exc:
        return Verdict(NAME, "unknown", "interval arithmetic", f"the condition could not be decided: {exc}",
                       statement=STATEMENT)
    data = {"condition": CONDITION, "values": values}
    if not (below and enough) or None in reasons:
        why = ("the gains are not known to be non-increasing" if None in reasons
               else f"the condition {CONDITION} does not hold, so the argument does not apply")
        return Verdict(NAME, "unknown", "closed form (eq. (21)); condition decided exactly", why,
                       statement=STATEMENT, data=data)
    approx = float(two_a_m.bounds()[1])
    return Verdict(
        NAME, "holds", "closed form (eq. (21), claim 'rescaling'); the condition decided in exact rationals or "
        "outward-rounded intervals at k = 0, every k by monotonicity",
        "with z = x(2k) - p, q = beta . z and w = 2 q + c m, Delta J = c w and d = a w beta, so J(x(2k) - t d) = "
        "||z||^2 - 2 t a w q + t^2 a^2 w^2 m, a convex quadratic in t, decreasing on [0, 1] wherever the limit is "
        f"active (a |w| > e) once {CONDITION}: here 2 a(0) m = {approx:.3g} (m = {m}) and e (1 - 2 a m) - a c m > 0; "
        "a and c are "
        f"non-increasing (paired power laws: {reasons[0]}), and the condition only gets easier as a, c decrease. "
        "So from a common x(2k), beta(2k) the modified pair (t = ahat/a) never lands at a lower J than the standard "
        "pair (t = 1). "
        "This compares one step from a common state, not whole runs", statement=STATEMENT, data=data)


__all__ = ["CONDITION", "NAME", "STATEMENT", "check"]
