"""``bcast verify``: re-check every decided verdict of a report, with the kernel alone.

A report is what ``bcast check --json`` writes (``{"task", "gains", "conditions": {name: verdict}}``).
Every verdict that says ``holds`` or ``fails`` -- a condition or any of its sub-checks -- must
rest on its condition's certificate (``verdict["certificate"]``, a bundle of :mod:`.core`):

- the bundle checks (:func:`.core.check_bundle`), and names the same condition and verdict;
- every decided sub-check is among the bundle's conclusions;
- what the verdict prints is what the certificate fixes (:mod:`.printed`): every decided
  sub-check's method and detail, the condition's method, detail and witness, omega_0, x* and J(x*);
  every other word or number is labelled as the search's (an undecided sub-check's method starts
  with ``search:``; the condition's other data is under ``data["search"]``), and a finding names
  the field that differs (``C1/data/omega_0``, ``C3/detail``, ``C4/a_positive/detail`` ...);
- every bundle of the report is about the same written task (and gains), the report's own.

An undecided condition may carry a ``partial`` bundle for its decided sub-checks.
"""
from __future__ import annotations

from typing import NamedTuple

from bcast.kernel.core import Rejected, check_bundle, number
from bcast.kernel.printed import PRINTED, SEARCH_LABEL, expected

__all__ = ["Finding", "verify", "MalformedReport"]


class Finding(NamedTuple):
    """One verdict of the report (``where``: ``"C1"``, ``"C4/a_positive"``), ``ok``, and why not; or, with
    ``printed`` true, one printed field that differs from what its certificate fixes (``"C1/detail"``)."""

    where: str
    ok: bool
    reason: str
    printed: bool = False


class MalformedReport(ValueError):
    """The object is not a report bcast wrote."""


def _decided(verdict) -> bool:
    return isinstance(verdict, dict) and verdict.get("verdict") in ("holds", "fails")


def _subchecks(verdict, prefix):
    for sub in verdict.get("checks") or []:
        if not isinstance(sub, dict):
            raise MalformedReport(f"{prefix}: a sub-check is not an object")
        yield f"{prefix}/{sub.get('name')}", sub
        yield from _subchecks(sub, f"{prefix}/{sub.get('name')}")


def _same_task(name, task, expected) -> bool:
    """The same written J, sizes and targets; the same box for C1 (the only condition with a domain)."""
    if not isinstance(task, dict):
        return False
    keys = set(task) | set(expected)
    if name != "C1":
        keys.discard("box")
    return all(task.get(key) == expected.get(key) for key in keys)


def _check_condition(name, verdict, expected_task, expected_gains) -> list:
    bundle = verdict.get("certificate")
    decided_subs = [(where, sub) for where, sub in _subchecks(verdict, name) if _decided(sub)]
    if bundle is None:
        if _decided(verdict) or decided_subs:
            where = name if _decided(verdict) else decided_subs[0][0]
            return [Finding(where, False, "decided without a certificate")]
        return []
    try:
        if not isinstance(bundle, dict):
            raise Rejected("the certificate is not an object")
        wanted = verdict.get("verdict") if _decided(verdict) else "partial"
        if bundle.get("condition") != name or bundle.get("verdict") != wanted:
            raise Rejected(f"the certificate is for {bundle.get('condition')} {bundle.get('verdict')}, "
                           f"not {name} {wanted}")
        if expected_task is not None and "task" in bundle and not _same_task(name, bundle["task"], expected_task):
            raise Rejected("the certificate is about another task than the report's")
        if expected_gains is not None and "gains" in bundle and bundle["gains"] != expected_gains:
            raise Rejected("the certificate is about other gains than the report's")
        if wanted == "partial":
            conclusions = check_bundle({**bundle, "verdict": "holds"}, partial=True)
        else:
            conclusions = check_bundle(bundle)
    except Rejected as rejected:
        return [Finding(name, False, str(rejected))]
    pairs = {(c.part, c.verdict) for c in conclusions}
    findings = [] if wanted == "partial" else [Finding(name, True, "")]
    for where, sub in decided_subs:
        ok = (sub.get("name"), sub.get("verdict")) in pairs
        findings.append(Finding(where, ok, "" if ok else f"{sub.get('verdict')} is not among the certified "
                                                         "conclusions"))
    findings += _facts(name, verdict, conclusions)
    if name in PRINTED:
        findings += _printed(name, verdict, wanted, bundle, conclusions)
    return findings


def _suffix_ok(rest: str, name: str) -> bool:
    """What may follow the kernel's wording in a detail: C1's rule tree ('; why: ...', checked by bcast.api.verify)
    and what the search had said, labelled."""
    if name == "C1" and rest.startswith("; why: "):
        cut = rest.find(" (the search had said ")
        rest = "" if cut < 0 else rest[cut:]
    return rest == "" or (rest.startswith(" (the search had said ") and rest.endswith(")"))


def _printed(name, verdict, wanted, bundle, conclusions) -> list:
    """Every printed field the certificate fixes against what it fixes (:mod:`.printed`), each finding named."""
    from bcast.kernel.core import Context

    ctx = Context(bundle)
    domain = ctx.domain_text if name in ("C1", "C3") else ""
    subs = [sub for sub in verdict.get("checks") or [] if isinstance(sub, dict)]
    printed = expected(name, wanted, bundle["proofs"], conclusions, domain, parts=[sub.get("name") for sub in subs])
    out = []

    def check(where, ok, reason):  # only what differs is reported: an untouched report lists its verdicts alone
        if not ok:
            out.append(Finding(f"{name}/{where}", False, reason, printed=True))

    for sub in subs:
        part = sub.get("name")
        if part in printed.checks:
            want_verdict, method, detail = printed.checks[part]
            check(f"{part}/method", sub.get("method") == method, f"the printed method is not the certificate's {method!r}")
            text = sub.get("detail") or ""
            check(f"{part}/detail", text.startswith(detail) and _suffix_ok(text[len(detail):], ""),
                  f"the printed detail is not the kernel's wording {detail!r}")
        elif not (str(sub.get("method", "")).startswith(SEARCH_LABEL) or str(sub.get("detail", "")).startswith(
                "not certified (")):
            check(f"{part}/method", False, "an undecided sub-check's words are not labelled as the search's")
    if wanted == "partial":
        return out
    check("method", verdict.get("method") == printed.method, f"the printed method is not the certificate's "
                                                               f"{printed.method!r}")
    text = verdict.get("detail") or ""
    check("detail", text.startswith(printed.detail) and _suffix_ok(text[len(printed.detail):], name),
          f"the printed detail is not the kernel's wording {printed.detail!r}")
    if wanted == "fails":
        check("witness", verdict.get("witness") == printed.witness, "the printed witness is not the certificate's")
    data = verdict.get("data") or {}
    allowed = set(_CERTIFIED.get(name, ())) | {"search"}
    for key in data:
        check(f"data/{key}", key in allowed, "a number outside the certificate that is not labelled as the search's")
    if name == "C3" and wanted == "holds":
        from bcast.kernel.evaluate import at_point
        from bcast.kernel.printed import x_star_box_of, x_star_of
        from bcast.kernel.reals import precision

        box = x_star_box_of(bundle["proofs"])
        with precision():
            star = None if box is not None else x_star_of(bundle["proofs"], ctx.names,
                                                          lambda point: at_point(ctx.tree.root, point))
        shown = {k: data.get(k) for k in ("x_star", "x_star_exact", "J_at_x_star", "x_star_within") if k in data}
        if box is not None:
            check("data/x_star", shown.get("x_star") == box[0] and set(shown) <= {"x_star", "x_star_within"},
                  "the printed x* is not the certified box's centre")
            check("data/x_star_within", shown.get("x_star_within") == box[1],
                  "the printed radius is not the certified box's")
        elif star is None:
            check("data/x_star", not shown, "an x* the certificate does not fix")
        else:
            floats, texts, level = star
            for key, value in (("x_star", floats), ("x_star_exact", texts), ("J_at_x_star", level)):
                if value is not None or key in shown:
                    check(f"data/{key}", shown.get(key) == value, f"the printed {key} is not the certificate's")
    return out


#: The data keys a decided condition prints beside ``search``: certified numbers and its fixed labels.
_CERTIFIED = {"C1": ("omega_0", "omega_0_norm", "why", "domain", "reading"),
              "C3": ("x_star", "x_star_exact", "J_at_x_star", "x_star_within")}


def _facts(name, verdict, conclusions) -> list:
    """The reported omega_0 against the certified one: the same number (the certificate's decimal as a float)."""
    out = []
    for c in conclusions:
        if (c.part, c.verdict) == ("hessian_bounded", "holds") and "omega_0" in c.facts:
            reported = (verdict.get("data") or {}).get("omega_0")
            try:
                exact = number(c.facts["omega_0"])
                ok = reported is not None and float(reported) == float(exact.p) / float(exact.q)
            except (TypeError, ValueError, Rejected):
                ok = False
            if not ok:
                out.append(Finding(f"{name}/data/omega_0", False, f"the reported omega_0 {reported!r} is not the "
                                                                   f"certified {c.facts['omega_0']}", printed=True))
    return out


def _claims(report) -> list:
    """A ``bcast proofs --json`` report: every failing claim (and failing sub-check) rests on its certificate."""
    findings = []
    for name, verdict in report["claims"].items():
        if not isinstance(verdict, dict):
            raise MalformedReport(f"claim {name} is not an object")
        failing = verdict.get("verdict") == "fails" or any(sub.get("verdict") == "fails"
                                                            for _, sub in _subchecks(verdict, name))
        if not failing:
            continue
        pruned = {**verdict, "checks": [sub for sub in verdict.get("checks") or [] if sub.get("verdict") == "fails"]}
        if pruned.get("verdict") != "fails":
            pruned["verdict"] = "unknown"
        findings += _check_condition(name, pruned, None, None)
    return findings


def verify(report) -> list:
    """Every decided verdict of ``report`` checked by the kernel: a list of :class:`Finding`.

    ``report`` is what ``bcast check --json`` writes, or what ``bcast proofs --json`` writes (whose
    failing claims rest on certificates).  Raises :class:`MalformedReport` for anything else.
    """
    if isinstance(report, dict) and isinstance(report.get("claims"), dict):
        return _claims(report)
    if not isinstance(report, dict) or not isinstance(report.get("conditions"), dict):
        raise MalformedReport("not a bcast check or bcast proofs report (no 'conditions' or 'claims' object)")
    task = report.get("task") if isinstance(report.get("task"), dict) else {}
    expected_task = task.get("written")
    expected_gains = (report.get("gains") or {}).get("written") if isinstance(report.get("gains"), dict) else None
    findings = []
    for name, verdict in report["conditions"].items():
        if not isinstance(verdict, dict):
            raise MalformedReport(f"condition {name} is not an object")
        findings += _check_condition(name, verdict, expected_task, expected_gains)
    return findings
