"""Fact (ii): C1, C2 and C4 imply C4' (the gain conditions with ahat in place of a).

Each part of C4' is its own sub-Verdict in ``checks``, derived from 0 < ahat <= a
(eq. (13), for a, c > 0) and C4's sub-checks where that is a proof.  A part fails only
when the derivation is a proof: c's conditions are C4's own (a failing C4 sub-check is
the witness), and sum ahat <= sum a < oo needs C4's a_positive as well as its sum a < oo.
"""
from __future__ import annotations

from bcast.proofs_checks.claims.common import Claim, derived_sum_verification, sum_a_finite_for_ahat
from bcast.theory.verdicts import Verdict

NAME = "C4prime"
WHERE = "proof of Theorem 1, facts (ii) and (iv)"
STATEMENT = ("Conditions from C1, C2, and C4 imply C4': ahat(k) = ahat(k+1) > 0, c(k) = c(k+1) > 0 for all k in "
             "{0, 2, 4, ...}, lim_{k->oo} ahat(k) = 0, lim_{k->oo} c(k) = 0, and sum_k ahat(k)^2 / c(k)^2 < oo. "
             "Moreover, sum_k ahat(k) = oo w.p.1")


def _same_statement(*subs) -> dict:
    """The ``verification`` of a part of C4' that is word for word a part of C4 (c's conditions)."""
    return {"method": "identical statement: this part of C4' is C4's own condition on c(k), whose fails is C4's "
                      "proof about the schedule (no sampled witness)",
            "c4": [{"name": sub.name, "verdict": sub.verdict, "method": sub.method, "detail": sub.detail,
                    "witness": sub.witness} for sub in subs if sub is not None]}


def check(evidence) -> Verdict:
    """(ii): C4' for ahat, derived from 0 < ahat <= a (a, c > 0) and C4's sub-checks where that is a proof."""
    c4 = evidence.c4

    def sub(name):
        s = c4.sub(name)
        return (s.verdict, s.detail) if s is not None else ("unknown", "not reported by check_c4")

    subs = []

    def add(name, verdict, method, detail, witness=None):
        subs.append(Verdict(name, verdict, method, detail, witness=witness))

    a_pos, a_pos_d = sub("a_positive")
    a_pair, _ = sub("a_paired")
    c_pos, _ = sub("c_positive")
    # 0 < ahat = min(a, e c / |Delta J|) <= a needs a > 0 and c > 0 (eq. (13)); every derivation below uses it.
    bounded = a_pos == "holds" and c_pos == "holds"
    needs = f"0 < ahat <= a needs a, c > 0: C4's a_positive is {a_pos}, c_positive {c_pos}"
    method = "eq. (13) and C4's a_paired, a_positive, c_positive"
    if bounded and a_pair == "holds":
        add("ahat_paired_positive", "holds", method,
            "eq. (13) defines ahat(2k) = ahat(2k+1) from one Delta J; ahat = min(a, e c/|Delta J|) > 0 since a, c > 0 "
            "(C4) and Delta J is finite while J is (w.p.1 on a bounded trajectory)")
    else:
        add("ahat_paired_positive", "unknown", method,
            f"needs a(k) paired and a, c positive: a_paired {a_pair}, a_positive {a_pos} ({a_pos_d}), c_positive "
            f"{c_pos}; a failure of C4 here does not refute C4' (ahat(2k) = ahat(2k+1) by definition, and a(k) < 0 "
            "makes eq. (13) take e c / |Delta J| > 0)")
    c_pair, _ = sub("c_paired")
    cp = "holds" if (c_pair, c_pos) == ("holds", "holds") else ("fails" if "fails" in (c_pair, c_pos) else "unknown")
    add("c_paired_positive", cp, "C4's c_paired, c_positive", f"C4: c_paired {c_pair}, c_positive {c_pos}",
        witness=_same_statement(c4.sub("c_paired"), c4.sub("c_positive")) if cp == "fails" else None)
    a0, a0_d = sub("a_to_zero")
    add("ahat_to_zero", "holds" if a0 == "holds" and bounded else "unknown", "0 < ahat <= a and C4's a_to_zero",
        "0 < ahat <= a and a -> 0 (C4)" if a0 == "holds" and bounded
        else (f"a -> 0 is {a0} ({a0_d}); ahat <= a alone decides nothing" if bounded else needs))
    c0, c0_d = sub("c_to_zero")
    add("c_to_zero", c0, "C4's c_to_zero", c0_d,
        witness=_same_statement(c4.sub("c_to_zero")) if c0 == "fails" else None)
    r, r_d = sub("sum_a_over_c_sq_converges")
    add("sum_ahat_sq_over_c_sq_converges", "holds" if r == "holds" and bounded else "unknown",
        "ahat <= a and C4's sum_a_over_c_sq_converges",
        "ahat^2/c^2 <= a^2/c^2 and sum (a/c)^2 < oo (C4)" if r == "holds" and bounded
        else (f"C4's sum (a/c)^2 < oo is {r} ({r_d}); ahat <= a alone decides nothing" if bounded else needs))
    s, s_d = sub("sum_a_diverges")
    method = "ahat <= a and C4's sum_a_diverges"
    derived = sum_a_finite_for_ahat(c4)
    if derived:
        add("sum_ahat_diverges", "fails", method,
            f"sum ahat <= sum a < oo for every realisation (ahat <= a; C4: {s_d})",
            witness={"verification": derived_sum_verification(*derived)})
    elif s == "holds":
        add("sum_ahat_diverges", "unknown", method,
            "sum a = oo (C4); sum ahat = oo needs the lower bound ahat >= min(a, e/(delta_0 ||beta||_1 + ...)) with "
            "delta_0, omega_0' finite, i.e. a bounded trajectory (C2), which simulation cannot prove; partial sums in data")
    elif s == "fails":
        add("sum_ahat_diverges", "unknown", method, f"sum a < oo (C4: {s_d}), but {needs}")
    else:
        add("sum_ahat_diverges", "unknown", method, f"C4's sum a = oo is {s} ({s_d})")
    verdicts = [x.verdict for x in subs]
    verdict = "fails" if "fails" in verdicts else ("holds" if all(v == "holds" for v in verdicts) else "unknown")
    failed = [x.name for x in subs if x.verdict == "fails"]
    unknown = [x.name for x in subs if x.verdict == "unknown"]
    detail = "; ".join(filter(None, [f"fails: {', '.join(failed)}" if failed else "",
                                     f"unknown: {', '.join(unknown)}" if unknown else "",
                                     "all sub-checks hold" if verdict == "holds" else ""]))
    witness = None
    if failed:
        witness = {"sub_checks": [x.to_dict() for x in subs if x.verdict == "fails"]}
    return Verdict(NAME, verdict, "derived from ahat <= a and C4's sub-checks", detail, checks=subs,
                   witness=witness, statement=STATEMENT, data={"partial_sums": evidence.ahat_sums})


CLAIM = Claim(NAME, WHERE, STATEMENT, check)
