"""``bcast verify FILE``: re-check every certificate of a ``bcast check --json`` report, kernel only.

Prints one line per decided verdict (``ok`` or ``REJECTED`` with the reason) and a summary.
Exit codes: 0 when every certificate checks; 3 when one is rejected (it is named, with why);
2 for a file that cannot be read or is not such a report.  The work is :func:`bcast.api.verify`.
"""
from __future__ import annotations

NAME = "verify"
HELP = "re-check every certificate in a 'bcast check --json' report with the trusted kernel alone"


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "verify",
        help=HELP,
        description="Re-check every 'holds' and 'fails' of a report written by 'bcast check --json': each "
        "rests on a certificate that the trusted kernel (bcast.kernel: exact rationals, outward-rounded "
        "intervals, named rules; no sympy) checks again from the report's own copy of J and the gains.",
        epilog="exit codes: 0 every certificate checks; 2 the file cannot be read or is not a report; "
        "3 a certificate is rejected (named, with the reason)",
    )
    parser.add_argument("file", metavar="FILE", help="the JSON report ('-' for standard input)")
    parser.add_argument("--quiet", action="store_true", help="print only rejections and the summary")
    parser.set_defaults(func=run)


def _about(source) -> list:
    """What the certificates are about: the written J (and gains), so a reader sees what was proven."""
    import json
    import os

    try:
        text = source if not os.path.exists(str(source)) else open(source, encoding="utf-8").read()
        report = json.loads(text)
    except (OSError, ValueError, TypeError):
        return []
    written = (report.get("task") or {}).get("written") if isinstance(report.get("task"), dict) else None
    lines = []
    if isinstance(written, dict):
        lines.append(f"J = {written.get('J')}  (N={written.get('N')}, n={written.get('n')}"
                     + (", with targets" if written.get("targets") else "") + ")")
    gains = (report.get("gains") or {}).get("written") if isinstance(report.get("gains"), dict) else None
    if isinstance(gains, dict):
        lines.append(f"a(k) = {gains.get('a')},  c(k) = {gains.get('c')}")
    return lines


def run(args) -> int:
    import sys

    from bcast.api import verify
    from bcast.errors import EXIT_OK, EXIT_REQUIRED_FAILS

    source = sys.stdin.read() if args.file == "-" else args.file
    findings = verify(source)
    for line in _about(source):
        print(line)
    rejected = [f for f in findings if not f.ok]
    for finding in findings:
        if finding.ok and not args.quiet:
            print(f"ok        {finding.where}")
        elif not finding.ok:
            print(f"REJECTED  {finding.where}: {finding.reason}")
    verdicts = [f for f in findings if not f.printed]
    fields = len(rejected) - sum(1 for f in verdicts if not f.ok)
    if len(rejected) > fields:
        summary = f"{len(rejected) - fields} of {len(verdicts)} certified verdicts rejected"
    else:
        summary = f"all {len(verdicts)} certified verdicts check" if verdicts else "no decided verdicts to check"
    if fields:
        summary += f"; {fields} printed field{'s' if fields > 1 else ''} not what {'their' if fields > 1 else 'its'} certificate fixes"
    print(summary)
    return EXIT_REQUIRED_FAILS if rejected else EXIT_OK
