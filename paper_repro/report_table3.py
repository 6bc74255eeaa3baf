"""The report's Table 3: the table, the controllers run by run, what is proven, the readings ranked.

Every sentence is derived from the numbers of ``results["table3"]``
(:func:`bcast.paper_repro.experiments.table3`) and the proof checks; the
paired statistics are :mod:`bcast.sim.paired`'s, each interval named by its
method.  :func:`discrepancies` gives the Table 3 items of the report's list.
"""
from __future__ import annotations

from bcast.paper_repro.paper_numbers import CONTROLLERS, TABLE3
from bcast.paper_repro.text import (
    NAMES, faster, faster_ci, fmt, fmt_interval, fmt_p, fmt_percent_interval, fmt_share, yes_no,
)

STAT_KEYS = ("min", "max", "mean", "std")
#: The proof case whose claims speak for the consensus task (bcast.paper_repro.experiments.PROOF_CASES).
CONSENSUS_CASE = "consensus (consensus gains, e=1)"
KIND_WORDS = {"ours": "ours", "reading": "reading", "parameter": "parameter", "interpretation": "interpretation",
              "guess": "**guess, not a reading**"}


def table3_section(results) -> list[str]:
    t3 = results["table3"]
    lines = ["## Table 3: convergence time on consensus (first k with J(x(k)) <= 5)", "",
             f"K = {t3['iters']}; a run that has not reached J <= {t3['threshold']:g} by then is counted as not "
             "converged and listed; the statistics are over the converged runs; std is the sample std (ddof = 1).",
             ""]
    lines += _ten_runs(t3) + _many_runs(t3) + _paired(t3) + _why(results) + _readings(t3)
    return lines


def _ten_runs(t3) -> list[str]:
    paper = t3["paper"]
    lines = [f"### (a) {t3['runs10']['standard']['runs']} runs, as in the paper (seed {t3['seed']})", "",
             "| controller | not converged | min (paper) | max (paper) | mean (paper) | std (paper) |",
             "| --- | --- | --- | --- | --- | --- |"]
    for c in CONTROLLERS:
        ours = t3["runs10"][c]
        cells = " | ".join(f"{fmt(ours[key])} ({fmt(paper[c][key])})" for key in STAT_KEYS)
        lines.append(f"| {NAMES[c]} | {ours['not_converged']} | {cells} |")
    return lines + [""]


def _many_runs(t3) -> list[str]:
    paper, runs = t3["paper"], t3["runs_large"]
    lines = [
        f"### (b) {runs} runs with 95% intervals",
        "",
        "Two questions, two intervals. *CI* = 95% confidence interval of our population value (Student t for the "
        "mean, bootstrap percentile for the std): is the paper's number our population value? *10-run range* = "
        "central 95% of what a 10-run experiment like the paper's gives under our simulation (bootstrap of 10 "
        "runs from ours): could the paper's 10-run number come from our distribution?",
        "",
        "*Anytime* = the anytime-valid 95% interval of the mean convergence time with a run that never reached "
        "J <= 5 counted as K (bcast.sim.confseq: a confidence sequence, valid however the run count was chosen, "
        "also when runs are added until it looks decided); beside it, the fixed-n t interval is valid only for a run "
        "count fixed in advance. Over the 10 runs of (a) and over all runs.",
        "",
        "| controller | not converged | mean [CI] | mean, never = K [anytime, 10 runs] [anytime, all runs] "
        "| paper mean: in CI / in 10-run range | std [CI] "
        "| paper std: in CI / in 10-run range | 10-run min range (paper) | 10-run max range (paper) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    anytime = t3["anytime"]
    for c in CONTROLLERS:
        s = t3["runs1000"][c]
        ten, many = anytime["runs10"][c], anytime["runs_large"][c]
        inside = s["paper_inside"]
        ranges = s["ten_run_ranges95"] or {}
        lines.append(
            f"| {NAMES[c]} | {s['not_converged']} of {s['runs']} | {fmt(s['mean'])} {fmt_interval(s['ci95'])} "
            f"| {fmt(many['capped_mean'])} {fmt_interval(ten['interval'])} {fmt_interval(many['interval'])} "
            f"| {yes_no(inside['mean_ci95'])} / {yes_no(inside['ten_run_mean'])} "
            f"| {fmt(s['std'])} {fmt_interval(s['std_ci95'])} "
            f"| {yes_no(inside['std_ci95'])} / {yes_no(inside['ten_run_std'])} "
            f"| {fmt_interval(ranges.get('min'), 0)} ({paper[c]['min']}): {yes_no(inside['ten_run_min'])} "
            f"| {fmt_interval(ranges.get('max'), 0)} ({paper[c]['max']}): {yes_no(inside['ten_run_max'])} |")
    return lines + [""]


def shares_text(pair) -> str:
    """'Modified reached J <= 5 later than Standard in 1000 of 1000 pairs (earlier in 0, at the same step in 0)'."""
    first, second = pair["labels"]["first"], pair["labels"]["second"]
    shares = pair["shares"]
    return (f"{NAMES.get(second, second)} reached J <= 5 later than {NAMES.get(first, first)} in "
            f"{shares['first_earlier']['count']} of {pair['runs']} pairs (earlier in "
            f"{shares['second_earlier']['count']}, at the same step in {shares['ties']['count']})")


def _paired_row(label, pair, boot=None, independent=None) -> str:
    shares, diff, imp = pair["shares"], pair["difference"] or {}, pair["improvement"] or {}
    return (f"| {label} | {pair['runs']} ({pair['both_converged']} both converged) "
            f"| {shares['second_earlier']['count']} / {shares['first_earlier']['count']} / {shares['ties']['count']} "
            f"| {fmt_p(pair['sign_test'])} | {fmt(pair['correlation'], 2)} "
            f"| {fmt(diff.get('mean'))} {fmt_interval(diff.get('ci95'))} | {fmt_p(diff.get('t_test'))} "
            f"| {faster(imp.get('value'))} {fmt_percent_interval(imp.get('ci95'))} "
            f"| {fmt_percent_interval((boot or {}).get('ci95'))} "
            f"| {fmt_percent_interval((independent or {}).get('ci95'))} |")


def _paired(t3) -> list[str]:
    pairs, imp = t3["paired"], t3["improvement_modified_vs_standard"]
    vs_std, vs_cdrm, ten = (pairs["modified_vs_standard"], pairs["modified_vs_cdrm"],
                            pairs["runs10_modified_vs_standard"])
    lines = [
        "### (c) The controllers run by run",
        "",
        f"Every controller runs on seed {t3['seed']}, so run r of each draws the same beta(k) (common random "
        "numbers): the runs are pairs, and their times are correlated. The statistics below use the pairing "
        "(bcast.sim.paired): *earlier* counts per pair which controller reached J <= 5 first, with the exact "
        "two-sided sign test; the *mean difference* (modified - other, steps) has the Student t 95% interval of the "
        "paired differences and the paired t test; the *improvement* 1 - mean(modified)/mean(other) (the paper's "
        "'32% faster' is this with other = standard) has Fieller's 95% interval for the ratio of paired means, and "
        "beside it the percentile bootstrap that resamples pairs. The last column resamples the two controllers' "
        "runs independently: it ignores the pairing and is wider.",
        "",
        "| comparison | pairs | modified earlier / other earlier / ties | sign test p | correlation "
        "| mean difference, steps [t 95%] | paired t test p | improvement [Fieller 95%] | [paired bootstrap 95%] "
        "| [independent bootstrap 95%] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        _paired_row(f"Modified vs Standard, {vs_std['runs']} runs", vs_std, vs_std.get("paired_bootstrap"),
                    imp.get("independent_bootstrap")),
        _paired_row(f"Modified vs CDRM, {vs_cdrm['runs']} runs", vs_cdrm, vs_cdrm.get("paired_bootstrap")),
        _paired_row(f"Modified vs Standard, the {ten['runs']} runs of (a)", ten),
        "",
    ]
    large = imp["runs1000"] or {}
    lines += [
        f"**The 32% claim.** Paper: 1 - {TABLE3['modified']['mean']}/{TABLE3['standard']['mean']} = "
        f"{100 * imp['paper']:.1f}%, i.e. modified {faster(imp['paper'])} than standard (mean convergence time). "
        f"Ours: modified {faster(imp['runs10'])} over the 10 runs, {faster(large.get('value'))} over "
        f"{t3['runs_large']} runs (Fieller's 95% interval for paired means: {faster_ci(large.get('ci95'))}); the "
        f"paper's value is {yes_no(imp['paper_inside_ci95'])} it. Run by run: {shares_text(vs_std)}; exact sign "
        f"test p = {fmt_p(vs_std['sign_test'])}.",
        "",
    ]
    return lines


def _claim(results, name):
    return ((results.get("proofs") or {}).get(CONSENSUS_CASE) or {}).get(name)


def _why(results) -> list[str]:
    """What is proven about the modified controller on consensus, and what only the data show."""
    t3 = results["table3"]
    rescaling, step = _claim(results, "rescaling"), t3.get("shorter_step")
    vs_std = t3["paired"]["modified_vs_standard"]
    saturation = t3["runs1000"]["modified"].get("median_saturation_fraction")
    lines = ["### (d) Why the limit cannot make the modified controller faster here: what is proven", ""]
    if rescaling is not None:
        lines.append(f"- **Claim 'rescaling' (`bcast proofs`): {rescaling['verdict']}** "
                     f"({rescaling.get('method', '')}). *Statement:* {rescaling.get('statement') or ''}. "
                     f"*Why:* {rescaling['detail']}. The same claim fails, with a witness re-verified at exact "
                     "inputs, for perturbation laws whose elements differ in size (`bcast proofs --perturbation "
                     "segmented-uniform`): the clipped step then turns.")
    if step is not None:
        lines.append(f"- **What follows for consensus: {step['verdict']}** ({step['method']}). "
                     f"*Statement:* {step['statement']}. *Why:* {step['detail']}.")
    proven = (rescaling or {}).get("verdict") == "holds" and (step or {}).get("verdict") == "holds"
    lines.append(
        "- **Not proven: the runs.** After one step the two controllers are at different states, so the statement "
        "above compares one step from a common state, not whole runs. What the runs show: the limit is active in "
        f"{fmt_share(saturation)} of the modified controller's deterministic steps (median over runs), and "
        f"{shares_text(vs_std)}."
        + (" So, proven: where the limit acts, one limited step from a common state never lands lower than the "
           "standard one, which here never passes the minimum of J along its direction; observed, not proven: "
           "the limited runs reach J <= 5 later." if proven else ""))
    return lines + [""]


def _kind(entry) -> str:
    return KIND_WORDS.get(entry["kind"], entry["kind"])


def _readings(t3) -> list[str]:
    readings = t3.get("readings")
    if not readings:
        return []
    alts = readings["alternatives"]
    lines = [
        "### (e) Readings, parameters and guesses for Table 3, ranked by how close each comes to the print",
        "",
        "Each alternative replaces one column and keeps the rest ours; it runs on Table 3's seed, so its run r "
        "pairs with our run r. *Reading*: another reading of the printed text; *parameter*: a printed number "
        "changed; *interpretation*: CDRM's c_bar, which the paper leaves open; **guess**: contradicts the printed "
        "equations, run only to ask whether a slip in the paper's code would give its numbers (never a reading). "
        "Engine-backed alternatives run as many runs as Table 3; the guesses (a numpy loop: they are not "
        "registered controllers, so there is no compiled kernel for them) run fewer, paired with Table 3's first "
        "ones.",
        "",
        "| alternative | kind | column | runs | not converged | mean [CI] | std | min | max "
        "| printed stats in 10-run ranges (of 4) | vs ours, run by run: mean difference [t 95%] "
        "| modified vs standard with it: improvement [Fieller 95%] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for e in alts:
        col, mine = e["column"], e["paired_with_ours"]
        inside = sum(bool(e["column"]["paper_inside"][f"ten_run_{k}"]) for k in STAT_KEYS)
        vs = e["modified_vs_standard"]
        vs_text = (f"{faster(vs['improvement']['value'])} {fmt_percent_interval(vs['improvement']['ci95'])}"
                   if vs and vs["improvement"] else "unchanged (ours)")
        diff = mine["difference"] or {}
        lines.append(
            f"| {e['label']} | {_kind(e)} | {NAMES[e['controller']]} | {e['runs']} | {col['not_converged']} "
            f"| {fmt(col['mean'])} {fmt_interval(col['ci95'])} | {fmt(col['std'])} | {fmt(col['min'])} "
            f"| {fmt(col['max'])} | {inside} | {fmt(diff.get('mean'))} {fmt_interval(diff.get('ci95'))} "
            f"| {vs_text} |")
    guesses = [e for e in alts if e["kind"] == "guess"]
    for e in guesses:
        lines += ["", f"*{e['label']}*: {e['note']}."]
    lines += [
        "",
        f"**Ranking.** Rule (fixed before any alternative was run): {readings['rule']}. The full table is ours with "
        "the alternative's column in place. z = (printed mean - mean) / (std / sqrt(10)) per column: how many "
        "standard errors of a 10-run mean the printed mean lies away. The improvement over paired 10-run samples "
        "is given beside it (not part of the rank): 1 - mean(modified)/mean(standard) with both columns as in that "
        "table, and against the printed modified mean 945.7.",
        "",
        "| rank | entry | kind | printed stats in 10-run ranges (of 12) | z: Modified / Standard / CDRM | rss z "
        "| 10-run improvement, paired: median [95% range] | against the printed 945.7: median [95% range] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    by_name = {e["name"]: e for e in [readings["ours"], *alts]}
    for row in readings["ranking"]:
        e = by_name[row["name"]]
        z = e["closeness"]["z"]
        ten = e["improvement_ten_run"] or {}
        lines.append(
            f"| {row['rank']} | {e['label']} | {_kind(e)} | {row['inside_count']} "
            f"| {' / '.join(fmt(z[c], 2) for c in CONTROLLERS)} | {fmt(row['rss_z'], 2)} "
            f"| {_ten_text(ten.get('paired'))} | {_ten_text(ten.get('against_printed_modified'))} |")
    return lines + [""]


def _ten_text(entry) -> str:
    if not entry:
        return "n/a"
    mark = "" if entry["paper_inside"] else " (32% **outside**)"
    return f"{100 * entry['median']:.0f}% {fmt_percent_interval(entry['range95'], 0)}{mark}"


# ---------------------------------------------------------------- discrepancies


def _closest(t3, controller):
    """The alternative for ``controller``'s column whose z is smallest, with its entry (None without one)."""
    alts = [e for e in (t3.get("readings") or {}).get("alternatives", []) if e["controller"] == controller
            and e["closeness"]["z"][controller] is not None]
    return min(alts, key=lambda e: abs(e["closeness"]["z"][controller]), default=None)


def _table3_reason(controller, t3) -> str:
    closest = _closest(t3, controller)
    found = ""
    if closest is not None:
        col = closest["column"]
        inside = sum(bool(col["paper_inside"][f"ten_run_{k}"]) for k in STAT_KEYS)
        found = (f" Of the alternatives run (section (e)), the closest to this column is {closest['label']} "
                 f"({_kind(closest)}): mean {fmt(col['mean'])}, std {fmt(col['std'])}, {inside} of the 4 printed "
                 f"statistics inside its 10-run ranges, z = {fmt(closest['closeness']['z'][controller], 2)}.")
    if controller == "standard":
        return ("Likely reason: the paper's standard runs are slower and spread much more (std 357.5 vs ours) "
                "while its minimum matches ours; the text prints nothing that makes the standard controller differ "
                "from eq. (4) with the consensus gains." + found)
    if controller == "cdrm":
        return ("Likely reason: CDRM is not defined in the paper; our reading (constant c_bar = c0 = 0.26) may "
                "differ from the paper's ref. 12 implementation." + found)
    return ("Likely reason: details the paper does not print (its random numbers, whether convergence also "
            "requires J to stay below 5)." + found)


def _at_least_one(fraction: float, runs: int) -> float:
    """The chance that ``runs`` independent runs include at least one of a kind with this ``fraction``."""
    return 1.0 - (1.0 - fraction) ** runs


def _ranking_item(t3) -> str | None:
    readings = t3.get("readings")
    if not readings:
        return None
    by_name = {e["name"]: e for e in [readings["ours"], *readings["alternatives"]]}
    parts = []
    for row in readings["ranking"]:
        e = by_name[row["name"]]
        what = "the whole table as run" if e["controller"] is None else f"{NAMES[e['controller']]} column"
        col = e.get("column")
        numbers = (f"; {fmt(col['mean'])} +- {fmt(col['std'])} over {col['converged']} converged of {col['runs']} "
                   f"runs, against the printed {TABLE3[e['controller']]['mean']} +- {TABLE3[e['controller']]['std']}"
                   if col else "")
        parts.append(f"{row['rank']}. {e['label']} ({_kind(e)}; {what}): {row['inside_count']} of 12 printed "
                     f"statistics inside, rss z {fmt(row['rss_z'], 2)}{numbers}")
    top = by_name[readings["ranking"][0]["name"]]
    ten = (top.get("improvement_ten_run") or {}).get("paired")
    note = ""
    if top["kind"] == "guess":
        col = top["column"]
        late = sum(col["reached_after"].values()) + col["not_converged"]
        note = (f" The closest entry is a guess, not a reading: it contradicts eq. (4). With it in place the "
                f"32% is {'inside' if ten and ten['paper_inside'] else 'outside'} the range of paired 10-run "
                f"improvements ({_ten_text(ten)}): a slip of this kind in the paper's standard controller is "
                "consistent with its Standard column and its 32%, and nothing in the text says there was one. "
                f"Against it: {col['not_converged']} of its {col['runs']} runs never reach J <= 5 within K = "
                f"{t3['iters']} and {late - col['not_converged']} more only after k = "
                f"{', '.join(col['reached_after'])} (the paper's plotted horizon), so a 10-run experiment would "
                f"show such a run with probability {_at_least_one(late / col['runs'], TABLE3['runs']):.0%} "
                f"({_at_least_one(col['not_converged'] / col['runs'], TABLE3['runs']):.0%} counting only those "
                "beyond K); the paper's ten runs all end by 1902.")
        modified_guess = next((e for e in readings["alternatives"] if e["kind"] == "guess"
                               and e["controller"] == "modified"), None)
        if modified_guess is not None:
            col = modified_guess["column"]
            note += (f" The same slip in the modified controller would not give the printed Modified column "
                     f"({fmt(col['mean'])} +- {fmt(col['std'])}, rank "
                     f"{next(r['rank'] for r in readings['ranking'] if r['name'] == modified_guess['name'])}).")
    return ("Table 3's readings ranked by how close each comes to the printed table (rule: "
            f"{readings['rule']}): " + "; ".join(parts) + "." + note)


def anytime_sentence(t3) -> str:
    """How many paired runs decide modified vs standard by bcast compare's rule, against the paper's 10 runs."""
    decide, ten = t3["anytime"]["modified_vs_standard"], t3["anytime"]["runs10"]
    lo, hi = decide["interval"]
    level = f"{100 * (1 - decide['alpha']):g}%"
    if decide["verdict"] == "undecided":
        found = (f"undecided after all {decide['runs']} paired runs (anytime-valid {level} interval of mean(modified "
                 f"- standard) [{fmt(lo)}, {fmt(hi)}] steps)")
    else:
        words = "later" if decide["verdict"] == "first-larger" else "earlier"
        found = (f"decided after {decide['runs']} paired runs: modified converges {words} than standard (anytime-valid "
                 f"{level} interval of mean(modified - standard) [{fmt(lo)}, {fmt(hi)}] steps; batches of "
                 f"{decide['batch']}, `bcast compare --seed {t3['seed']}` gives the same)")
    spans = ", ".join(f"{NAMES[c]} {fmt_interval(ten[c]['interval'])}" for c in ("modified", "standard"))
    return (f"- Modified vs standard on consensus, anytime-valid: {found}; the paper compared {TABLE3['runs']} runs, "
            f"where the anytime-valid intervals of the two means, {spans}, decide nothing.")


def summary_lines(results) -> list[str]:
    """The report's summary lines on Table 3's readings: the closest entry, and what is proven."""
    t3 = results["table3"]
    readings = t3.get("readings")
    lines = [anytime_sentence(t3)]
    if readings:
        by_name = {e["name"]: e for e in [readings["ours"], *readings["alternatives"]]}
        top = readings["ranking"][0]
        ours = next(r for r in readings["ranking"] if r["name"] == "ours")
        e = by_name[top["name"]]
        lines.append(f"- Closest to the printed Table 3 of the readings run: {e['label']} ({_kind(e)}): "
                     f"{top['inside_count']} of 12 printed statistics inside the 10-run ranges, against "
                     f"{ours['inside_count']} for ours (Table 3 (e)).")
    rescaling, step = _claim(results, "rescaling"), t3.get("shorter_step")
    if rescaling is not None and step is not None:
        lines.append(f"- Why the limit cannot speed up consensus: claim 'rescaling' {rescaling['verdict']} (with "
                     "beta_ij = +-1 the limited step is the standard one shortened), and for these gains one limited "
                     f"step never lands lower than the standard one from the same state: {step['verdict']} "
                     "(Table 3 (d)).")
    return lines


def discrepancies(results) -> list[str]:
    """The Table 3 items of the report's discrepancy list, each with its likely reason."""
    t3, items = results["table3"], []
    for c in CONTROLLERS:
        s = t3["runs1000"][c]
        inside = s["paper_inside"]
        outside_range = [key for key in STAT_KEYS if inside[f"ten_run_{key}"] is False]
        outside_ci = [key for key, flag in (("mean", inside["mean_ci95"]), ("std", inside["std_ci95"]))
                      if flag is False]
        if outside_range:
            values = ", ".join(f"{key} {t3['paper'][c][key]}" for key in outside_range)
            items.append(
                f"Table 3, {NAMES[c]}: the paper's {values} lie outside the central 95% of what a 10-run "
                f"experiment gives under our simulation (ours over {s['runs']} runs: mean {fmt(s['mean'])}, std "
                f"{fmt(s['std'])}, min {fmt(s['min'])}, max {fmt(s['max'])}). {_table3_reason(c, t3)}")
        elif outside_ci:
            items.append(
                f"Table 3, {NAMES[c]}: the paper's {' and '.join(outside_ci)} lie outside our 95% CI of the "
                f"population value, but all four of its 10-run statistics lie inside the ranges a 10-run "
                "experiment gives under our simulation, so this difference is within the paper's sampling noise.")
        if s["not_converged"]:
            items.append(f"Table 3, {NAMES[c]}: {s['not_converged']} of {s['runs']} runs never reached J <= 5 "
                         f"within K = {t3['iters']}; the paper reports none.")
    imp = t3["improvement_modified_vs_standard"]
    if imp["paper_inside_ci95"] is False:
        large, vs_std = imp["runs1000"], t3["paired"]["modified_vs_standard"]
        proven = (_claim(results, "rescaling") or {}).get("verdict") == "holds" and \
            (t3.get("shorter_step") or {}).get("verdict") == "holds"
        items.append(
            f"The paper's 32% improvement of modified over standard (1 - 945.7/1390.7) is not reproduced: ours is "
            f"{faster(large['value'])} (Fieller's 95% interval for paired means: {faster_ci(large['ci95'])}); "
            f"{shares_text(vs_std)} (exact sign test p = {fmt_p(vs_std['sign_test'])}). The paper attributes its "
            "gain to the limit e. "
            + ("What is proven (Table 3 (d)): with beta_ij = +-1 the limit only rescales the standard step, same "
               "direction (claim 'rescaling'), and on consensus with these gains the standard step never passes "
               "the minimum of J along it, so from a common state the limited step never lands lower. "
               if proven else "")
            + f"In our runs the limit is active in "
            f"{fmt_share(t3['runs1000']['modified'].get('median_saturation_fraction'))} of the modified controller's "
            "deterministic steps (median over runs), and there it shortens the step. The paper's 32% rests on its "
            "slow, widely spread standard runs (std 357.5); see the ranking of the readings.")
    ranking = _ranking_item(t3)
    if ranking:
        items.append(ranking)
    return items


__all__ = ["discrepancies", "shares_text", "summary_lines", "table3_section"]
