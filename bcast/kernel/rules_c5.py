"""The kernel's rule for C5: the law of beta_ij(k), from its name and exact parameters.

``c5.law`` decides all five parts for the laws bcast draws (:data:`LAWS`), each fact from the
law's definition, in exact rationals or balls:

- ``iid``: an axiom of the trusted base, not a computation: bcast's simulators draw every
  beta_ij(k) by one fixed transform of its own fresh 64-bit words (the stream contract of
  DESIGN.md), so the draws are i.i.d. for every law of the table;
- ``bernoulli``: +-1 with probability 1/2 each: symmetric, |beta| = 1, E|1/beta| = E beta^-2 = 1;
- ``segmented-uniform`` (a, b), 0 < a < b: density 1/(2(b - a)) on [-b, -a] u [a, b]: symmetric,
  |beta| <= b, E|1/beta| = log(b/a)/(b - a), E beta^-2 = 1/(a b);
- ``uniform`` on (-1, 1): density 1/2 near 0, so E|1/beta| = int_0^1 dx/x = oo (and E beta^-2 = oo);
- ``normal``: unbounded support (not bounded), density >= e^-1/2 / sqrt(2 pi) on [-1, 1], so
  E|1/beta| = oo and E beta^-2 = oo.
"""
from __future__ import annotations

from flint import arb, fmpq

from bcast.kernel.core import Conclusion, Rejected, number, rational_text, rule

__all__ = ["LAWS"]


def _bernoulli(law):
    return {"iid": ("holds", ""), "symmetric": ("holds", "P(1) = P(-1) = 1/2"), "bounded": ("holds", "|beta| = 1"),
            "E_abs_inv_finite": ("holds", "E|1/beta| = 1"), "E_inv_sq_finite": ("holds", "E beta^-2 = 1")}


def _segmented(law):
    a, b = number(law.get("a")), number(law.get("b"))
    if not 0 < a < b:
        raise Rejected("segmented-uniform needs 0 < a < b")
    mean_abs_inv = (arb(b) / arb(a)).log() / arb(b - a)
    return {"iid": ("holds", ""), "symmetric": ("holds", "the density is even"),
            "bounded": ("holds", f"|beta| <= {rational_text(b)}"),
            "E_abs_inv_finite": ("holds", f"E|1/beta| = log(b/a)/(b - a) = {mean_abs_inv.str(6)}"),
            "E_inv_sq_finite": ("holds", f"E beta^-2 = 1/(a b) = {rational_text(fmpq(1) / (a * b))}")}


def _uniform(law):
    return {"iid": ("holds", ""), "symmetric": ("holds", "the density is even"), "bounded": ("holds", "|beta| < 1"),
            "E_abs_inv_finite": ("fails", "the density is 1/2 near 0: E|1/beta| = int_0^1 dx/x = oo"),
            "E_inv_sq_finite": ("fails", "the density is 1/2 near 0: E beta^-2 = int_0^1 dx/x^2 = oo")}


def _normal(law):
    return {"iid": ("holds", ""), "symmetric": ("holds", "the density is even"),
            "bounded": ("fails", "the support is all of R"),
            "E_abs_inv_finite": ("fails", "the density is >= 0.24 on [-1, 1]: E|1/beta| = oo"),
            "E_inv_sq_finite": ("fails", "the density is >= 0.24 on [-1, 1]: E beta^-2 = oo")}


#: law name -> its parts, derived from the definition (see the module docstring).
LAWS = {"bernoulli": _bernoulli, "segmented-uniform": _segmented, "uniform": _uniform, "normal": _normal}


@rule("c5.law", "C5",
       "the law's definition, exact moments")
def c5_law(data, ctx):
    law = ctx.bundle.get("perturbation")
    if not isinstance(law, dict) or law.get("law") not in LAWS:
        raise Rejected("the perturbation law is not one the kernel knows")
    parts = LAWS[law["law"]](law)
    return [Conclusion(part, verdict, {"where": f"({why})" if why else ""}) for part, (verdict, why) in parts.items()]
