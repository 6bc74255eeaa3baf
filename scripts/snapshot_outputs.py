"""Record or compare the JSON outputs of fixed-seed commands (a refactoring guard).

    python scripts/snapshot_outputs.py record DIR     # write DIR/<name>.json
    python scripts/snapshot_outputs.py compare DIR    # diff the current outputs against DIR
    python scripts/snapshot_outputs.py compare DIR --verdict-layout   # old snapshots mapped first

``--verdict-layout`` maps snapshots recorded before the unified Verdict (issue 8)
into its layout before comparing: every condition and claim entry becomes
``{name, verdict, method, detail, statement, checks, witness, corrected, data}``
(keys that used to be merged into a condition's entry move under ``data``;
``corrected`` dicts become Verdicts; C4prime's sub-checks and instability's
contrast become sub-verdicts; ``gains.paper_default`` became ``gains.default``).
Only what did not exist before is taken from the new output (the new
``statement`` texts and the method strings of the new sub-verdicts); every
value that existed must be equal.

The backend a simulation ran on (``config.backend``, ``config.backend_note``) is not
compared: ``auto`` picks it by cost, from the machine and numba's cache
(:data:`RAN_ON`), and the two backends give the same outputs, which is what is
compared.

Each case is a ``bcast`` command line run in-process through ``bcast.cli.main``;
``repro`` cases store the written ``tables.json``.  ``compare`` prints every
differing JSON path and exits 1 when any case differs.  ``tests/golden/`` holds
the current snapshots (``tests/test_golden_outputs.py`` compares the cheap cases
on every run; this script compares all of them); when a change alters an output
on purpose, re-record and say why in the commit.  ``tests/golden/pre-issue-8/``
holds the snapshots recorded before the namespace-and-registries change: at the
commit that finished that change (324f91e), ``compare tests/golden/pre-issue-8
--verdict-layout`` showed only the intended differences; later issues changed the
outputs on purpose (the Bernoulli stream contract, certified verdicts, Table 2's
grading), so they no longer compare at HEAD.
"""
from __future__ import annotations

import contextlib
import io
import json
import os
import sys
import tempfile

#: name -> (argv, cheap).  Cheap cases run in the test suite; all run here.
CASES = {
    "check_consensus": (["check", "--task", "consensus", "--json"], True),
    "check_role_assignment": (["check", "--task", "role-assignment", "--json"], False),
    "check_expression": (["check", "--task-expr", "(x_1_1-3)**2 + (x_1_2+1)**2", "--json"], True),
    "check_expression_gains": (["check", "--task-expr", "x_1_1**2 + x_2_1**2", "--a-expr", "1/(k//2+2)",
                                "--c-expr", "1/(k//2+1)**0.2", "--json"], True),
    "check_c2_standard": (["check", "--task", "role-assignment", "--c2-controller", "standard", "--runs", "2",
                           "--iters", "50", "--json"], False),
    "simulate_consensus_modified": (["simulate", "--task", "consensus", "--controller", "modified", "--runs", "10",
                                     "--iters", "4000", "--threshold", "5", "--seed", "0", "--json"], True),
    "simulate_role_standard": (["simulate", "--task", "role-assignment", "--controller", "standard", "--runs", "4",
                                "--iters", "200", "--json"], True),
    "simulate_consensus_cdrm": (["simulate", "--task", "consensus", "--controller", "cdrm", "--runs", "3",
                                 "--iters", "2000", "--threshold", "5", "--json"], True),
    "simulate_euclidean_noise": (["simulate", "--task", "consensus", "--controller", "modified", "--limit",
                                  "euclidean", "--feedback", "noise", "--sigma", "0.01", "--runs", "3", "--iters",
                                  "1000", "--threshold", "5", "--json"], True),
    "simulate_quantize_segmented": (["simulate", "--task", "consensus", "--controller", "modified", "--feedback",
                                     "quantize", "--q", "0.1", "--perturbation", "segmented-uniform", "--runs", "3",
                                     "--iters", "1000", "--threshold", "5", "--json"], True),
    "simulate_expression": (["simulate", "--task-expr", "(x_1_1-1)**2 + (x_1_2-2)**2", "--controller", "modified",
                             "--runs", "2", "--iters", "500", "--threshold", "0.01", "--json"], True),
    "proofs_consensus": (["proofs", "--task", "consensus", "--runs", "2", "--iters", "400", "--json"], False),
    "proofs_role_assignment": (["proofs", "--task", "role-assignment", "--runs", "2", "--iters", "400", "--json"],
                               False),
    "repro_quick": (["repro", "--quick", "--out", "{tmp}"], False),
}


def run_case(argv) -> dict:
    from bcast.cli import main

    with tempfile.TemporaryDirectory() as tmp:
        argv = [a.replace("{tmp}", os.path.join(tmp, "out")) for a in argv]
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
        if code != 0:
            raise SystemExit(f"{' '.join(argv)} exited {code}: {err.getvalue()}")
        if argv[0] == "repro":
            with open(os.path.join(tmp, "out", "tables.json"), encoding="utf-8") as handle:
                return json.load(handle)
        return json.loads(out.getvalue())


#: JSON paths that say how a simulation ran, not what it gave: never compared.
RAN_ON = frozenset({"$.config.backend", "$.config.backend_note"})


def differences(old, new, path="$"):
    """Every JSON path where ``old`` and ``new`` differ, as text lines (:data:`RAN_ON` aside)."""
    if isinstance(old, dict) and isinstance(new, dict):
        lines = []
        for key in sorted(set(old) | set(new), key=str):
            if f"{path}.{key}" in RAN_ON:
                continue
            if key not in new:
                lines.append(f"{path}.{key}: removed")
            elif key not in old:
                lines.append(f"{path}.{key}: added")
            else:
                lines += differences(old[key], new[key], f"{path}.{key}")
        return lines
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        lines = []
        for index, (a, b) in enumerate(zip(old, new)):
            lines += differences(a, b, f"{path}[{index}]")
        return lines
    if old != new:
        return [f"{path}: {json.dumps(old)[:120]} -> {json.dumps(new)[:120]}"]
    return []


VERDICT_KEYS = ("name", "verdict", "method", "detail", "statement", "checks", "witness", "corrected", "data")


def _old_verdict(name, old, new):
    """An old condition/claim entry in the unified Verdict layout (see the module docstring)."""
    new = new or {}
    out = {"name": name, "verdict": old["verdict"], "method": old.get("method", new.get("method")),
           "detail": old["detail"], "statement": new.get("statement"), "checks": [],
           "witness": old.get("witness"), "corrected": None,
           "data": dict(old.get("data") or {}) if "data" in old else {}}
    for key, value in old.items():  # condition entries merged their data into the top level
        if key not in (*VERDICT_KEYS, "corrected"):
            out["data"][key] = value
    new_checks = {c["name"]: c for c in new.get("checks", [])}
    subs = old.get("checks") or out["data"].pop("sub_checks", None) or []
    if name == "instability" and "modified_bounded" in out["data"]:
        subs = [{"name": "modified_bounded", **out["data"].pop("modified_bounded")}]
    out["checks"] = [_old_verdict(s["name"], s, new_checks.get(s["name"])) for s in subs]
    if name == "C4prime" and out["witness"] and "sub_checks" in out["witness"]:
        out["witness"] = {"sub_checks": [_old_verdict(s["name"], s, new_checks.get(s["name"]))
                                         for s in out["witness"]["sub_checks"]]}
    if old.get("corrected"):
        corrected = dict(old["corrected"])
        base = {key: corrected.pop(key) for key in ("statement", "verdict", "method", "detail", "witness")}
        out["corrected"] = {"name": f"{name}_corrected", **base, "checks": [], "corrected": None, "data": corrected}
    if "data" not in new and new:
        out.pop("data")  # tables.json's claim entries leave the bulky data out
    return out


def migrate_verdict_layout(name: str, old, new):
    """``old`` (recorded before issue 8) in the current layout, for :func:`differences`."""
    old = json.loads(json.dumps(old))
    if name.startswith("check_"):
        old["conditions"] = {c: _old_verdict(c, v, new["conditions"].get(c)) for c, v in old["conditions"].items()}
        old["gains"]["default"] = new["gains"].get("default") if old["gains"].get("paper_default") else None
    if name.startswith("proofs_"):
        old["claims"] = {c: _old_verdict(c, v, new["claims"].get(c)) for c, v in old["claims"].items()}
    if name.startswith("repro_"):
        for label, claims in old["proofs"].items():
            old["proofs"][label] = {c: _old_verdict(c, v, new["proofs"][label].get(c)) for c, v in claims.items()}
    return old


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) < 2 or argv[0] not in ("record", "compare"):
        print(__doc__)
        return 2
    mode, directory, *names = argv
    layout = "--verdict-layout" in names
    names = [n for n in names if n != "--verdict-layout"] or list(CASES)
    os.makedirs(directory, exist_ok=True)
    failed = 0
    for name in names:
        value = run_case(CASES[name][0])
        path = os.path.join(directory, f"{name}.json")
        if mode == "record":
            with open(path, "w", encoding="utf-8") as handle:
                json.dump(value, handle, indent=1, sort_keys=True)
                handle.write("\n")
            print(f"recorded {name}")
            continue
        with open(path, encoding="utf-8") as handle:
            old = json.load(handle)
        new = json.loads(json.dumps(value))
        if layout:
            old = migrate_verdict_layout(name, old, new)
        diff = differences(old, new)
        print(f"{name}: {'same' if not diff else f'{len(diff)} differences'}")
        for line in diff[:40]:
            print("   ", line)
        failed += bool(diff)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
