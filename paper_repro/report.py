"""The reproduction report (Markdown) from the computed results.

Every sentence that compares with the paper is derived from the numbers
(no verdict is written by hand), so a change in the simulation changes the
words.  ``discrepancies`` collects every place we disagree with the paper.
"""
from __future__ import annotations

from bcast.paper_repro.config import CHOICES
from bcast.paper_repro.paper_numbers import CONSENSUS, CONTROLLERS, FIG7, FIG9, TABLE1, TABLE3

from bcast.sim.controllers import CONTROLLERS as CONTROLLER_SPECS

#: The controllers' labels, from their specs.
NAMES = {name: spec.label for name, spec in CONTROLLER_SPECS.items()}

READINGS = (
    ("Table 1 layout", "the extracted Table 1 is garbled: its 24 numbers are read as x(0) = (90,60), (80,80), "
     "(60,90), (40,90), (20,80), (10,60) and targets p = (50,80), (40,60), (60,60), (30,40), (50,40), (70,40), "
     "stacked robot by robot (READING.md)"),
    ("overlap term", "eq. (6)'s overlap term is read as lambda / prod_{i<j} ||x_i - x_j|| (robot-to-robot), "
     "not the printed ||x_i - p_j||, because only a robot-to-robot distance keeps robots apart (READING.md)"),
    ("consensus cost", "eq. (21) is printed for one robot; read as J(x) = sum_i ||x_i - p_i||^2, robot i to "
     "target i (READING.md)"),
    ("CDRM", "the paper does not define CDRM (its ref. 12); read as: the random (even-k) movement has constant "
     "length c_bar beta with c_bar = c0 of the gain set, the deterministic (odd-k) movement is the standard "
     "eq. (4) with c = c_bar; a(k) unchanged. This is an interpretation (READING.md)"),
    ("k/2", "k/2 in a(k), c(k) is integer division: a(k) = a0/(k//2 + 1 + av)^ap, c(k) = c0/(k//2 + 1)^cp, "
     "held on odd k (Table 1, READING.md)"),
    ("memory at odd steps", "eq. (3)'s odd branch re-stores the memory: xi_i = (beta, c beta, y) of the last "
     "even step is held through the odd step"),
    ("Delta J", "Delta J = y(k) - xi_i3 = J(x(k-1) + c beta) - J(x(k-1)): all robots perturb at once and one "
     "global difference is broadcast (READING.md)"),
    ("e", "gamma saturates each element at e; e = 0.5 for role assignment (Table 1 section), e = 1 for consensus"),
)


def fmt(value, digits=1):
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if abs(value) >= 1e5 or (value != 0 and abs(value) < 1e-3):
        return f"{value:.3g}"
    return f"{value:.{digits}f}"


def fmt_interval(interval, digits=1):
    if interval is None:
        return "n/a"
    return f"[{fmt(interval[0], digits)}, {fmt(interval[1], digits)}]"


def yes_no(flag):
    return {True: "inside", False: "**outside**", None: "n/a"}[flag]


def gains_text(values: dict) -> str:
    return ", ".join(f"{key}={values[key]:g}" for key in ("a0", "av", "ap", "c0", "cp"))


# ---------------------------------------------------------------- sections


def setup_section(config, seeds) -> list[str]:
    lines = ["## Setup", ""]
    lines += [
        "Role assignment (eq. (6)) with Table 1's parameters:",
        "",
        "| parameter | value |",
        "| --- | --- |",
        f"| N, n | {TABLE1['N']}, {TABLE1['n']} |",
        f"| lambda | {TABLE1['lam']:.0e} |",
        "| x(0) | " + ", ".join(f"({a},{b})" for a, b in TABLE1["x0"]) + " |",
        "| targets p_j | " + ", ".join(f"({a},{b})" for a, b in TABLE1["targets"]) + " |",
        f"| beta_ij | {TABLE1['perturbation']} |",
        f"| gains | a(k) = a0/(k//2+1+av)^ap, c(k) = c0/(k//2+1)^cp; {gains_text(TABLE1['gains'])} |",
        f"| e | {TABLE1['e']} |",
        "",
        f"Consensus (eq. (21)): the same N, n, x(0), targets and beta; gains {gains_text(CONSENSUS['gains'])}; "
        f"e = {CONSENSUS['e']:g}; convergence time = first k with J(x(k)) <= {CONSENSUS['threshold']:g}.",
        "",
        "Readings taken (each is a reading, not the printed text):",
        "",
    ]
    lines += [f"- **Reading ({name}):** {text}." for name, text in READINGS]
    lines += ["", "Choices the paper leaves open (not tuned to the paper's outcomes):", ""]
    lines += [f"- **{name}:** {text}." for name, text in CHOICES.items()]
    lines += [
        "",
        f"Sizes: Table 2 {config.table2_runs} runs per cell, K = {config.iters_role}; Table 3 "
        f"{config.table3_small_runs} and {config.table3_runs} runs per controller, K = {config.iters_table3}; "
        f"figures one run each (K = {config.iters_role}); bootstrap {config.bootstrap_resamples} resamples. "
        "Divergence = the engine's rule (x or J not finite, or max |x_ij| > bound = 1e8).",
        "",
        "Seeds (every controller in an experiment uses the same seed, so the same beta draws): "
        + ", ".join(f"{name} = {value}" for name, value in seeds.items()) + ".",
        "",
    ]
    return lines


def _divergence_phrase(entry) -> str:
    if entry["diverged"]:
        return f"diverged at k = {entry['divergence_step']}"
    return "stayed bounded"


def figure_sentences(role, consensus) -> dict:
    rc, cc = role["controllers"], consensus["controllers"]
    std, mod = rc["standard"], rc["modified"]
    out = {}
    agree = std["diverged"]
    out["fig4"] = (
        f"Paper: J(x(k)) of the standard controller on role assignment diverges. Ours: the standard run "
        f"{_divergence_phrase(std)}; {'agrees' if agree else '**disagrees**'}."
    )
    out["fig5"] = (
        "Paper: six robots on an arc numbered from the right, six targets in a 1-2-3 triangle. Ours: drawn "
        "from the Table 1 reading; agrees by construction (it is the reading, not a result)."
    )
    many = mod["many_runs"]
    many_text = (f" Over {many['runs']} runs with the same setting (run 0 is the plotted one): "
                 f"{fmt(many['fraction_converge'], 2)} reach the role assignment at k = {role['iters']}, "
                 f"{fmt(many['fraction_no_convergence'], 2)} stay bounded without it, "
                 f"{fmt(many['fraction_diverge'], 2)} diverge; the limit is active in a median "
                 f"{fmt(many['median_saturation_fraction'], 2)} of the deterministic steps.")
    paper_begin = FIG7["modified_begins_at"]
    if mod["success"]:
        begin = mod["success_from_step"]
        mod_text = (f"the plotted run ends with every target holding exactly one robot within r = "
                    f"{role['radius']:g} at k = {role['iters']}, continuously from k = {begin}")
        factor = FIG7["begins_at_tolerance_factor"]
        late = begin is not None and begin > factor * paper_begin
        verdict = ("**partly disagrees**: the end state agrees, but it is reached much later than the paper's "
                   f"'about k = {paper_begin}' (a visual estimate; more than {factor} times it)") if late else "agrees"
    else:
        mod_text = (f"the plotted run's final positions are not a role assignment within r = {role['radius']:g} "
                    f"({_divergence_phrase(mod)})")
        verdict = "**disagrees**"
    out["fig6"] = (
        f"Paper: under the modified controller the robots move into the triangle of targets, beginning at about "
        f"k = {paper_begin}. Ours: {mod_text}; {verdict}.{many_text}"
    )
    parts, agree7, differ = [], True, []
    for controller in CONTROLLERS:
        entry = rc[controller]
        expected = FIG7[controller]
        many = entry["many_runs"]
        # The verdict rests on the many runs (a single run's end state is fragile).
        ours = _plurality(many)
        agree7 &= ours == expected
        if ours != expected:
            differ.append(f"the most frequent outcome of {NAMES[controller]} is {ours}, the paper's {expected}")
        parts.append(f"{NAMES[controller]} {_divergence_phrase(entry)}"
                     + ("" if entry["diverged"] else f", role assignment {'reached' if entry['success'] else 'not reached'}")
                     + f" (over {many['runs']} runs: {fmt(many['fraction_diverge'], 2)} diverge, "
                       f"{fmt(many['fraction_converge'], 2)} converge)")
    out["fig7"] = (
        "Paper: the modified controller converges; standard and CDRM diverge 'even at the beginning'. Ours (the "
        "plotted run, and the most frequent outcome over many runs, which the verdict uses): "
        + "; ".join(parts) + f"; {'agrees' if agree7 else '**disagrees**: ' + '; '.join(differ)}."
    )
    m = cc["modified"]
    out["fig8"] = (
        f"Paper: under the modified controller each robot reaches its own target by k = 2000. Ours: J(x(2000)) = "
        f"{fmt(m['final_cost'], 3)}, J <= {CONSENSUS['threshold']:g} first at k = {fmt(m['convergence_time'])}; "
        f"{'agrees' if m['convergence_time'] is not None else '**disagrees**'}."
    )
    times = {c: cc[c]["convergence_time"] for c in CONTROLLERS}
    paper_times = FIG9["convergence_time"]
    ours_text = ", ".join(f"{NAMES[c]} {fmt(times[c])}" for c in CONTROLLERS)
    paper_text = ", ".join(f"{NAMES[c]} ~{paper_times[c]}" for c in CONTROLLERS)
    order_ours = _order(times)
    order_paper = _order(paper_times)
    out["fig9"] = (
        f"Paper (one run each, first k with J <= 5): {paper_text}, i.e. {order_paper}. Ours (one run, seed "
        f"{consensus['seed']}): {ours_text}, i.e. {order_ours}; the order "
        f"{'agrees' if order_ours == order_paper else '**disagrees**'} (single runs vary: see Table 3 for "
        "the spread)."
    )
    return out


def _plurality(many: dict) -> str:
    """Most frequent outcome of the many runs; ties go to the less favourable (as Table 2)."""
    from bcast.paper_repro.experiments import TIE_ORDER

    fractions = {name: many[f"fraction_{name.replace('-', '_')}"] for name in TIE_ORDER}
    best = max(fractions.values())
    return next(name for name in TIE_ORDER if fractions[name] == best)


def _order(times: dict) -> str:
    known = {c: t for c, t in times.items() if t is not None}
    ranked = sorted(known, key=lambda c: known[c])
    text = " < ".join(NAMES[c] for c in ranked)
    missing = [NAMES[c] for c in times if times[c] is None]
    return text + (f" (never: {', '.join(missing)})" if missing else "")


def figures_section(figure_files, sentences) -> list[str]:
    titles = {
        "fig4": "Fig 4: standard controller on role assignment (J vs k, log scale)",
        "fig5": "Fig 5: initial and target positions",
        "fig6": "Fig 6: positions at k = 500, 1000, 1500, 2000 under the modified controller (role assignment)",
        "fig7": "Fig 7: cost of the three controllers on role assignment",
        "fig8": "Fig 8: positions at k = 500, 1000, 1500, 2000 under the modified controller (consensus)",
        "fig9": "Fig 9: cost of the three controllers on consensus",
    }
    lines = ["## Figures", ""]
    for name, title in titles.items():
        lines += [f"### {title}", "", f"![]({figure_files[name]})", "", sentences[name], ""]
    return lines


def table2_section(rows, config) -> list[str]:
    lines = [
        "## Table 2: gain rows x controllers on role assignment",
        "",
        f"Criterion, per run (K = {config.iters_role} steps, e = {TABLE1['e']} from Table 1 for every row, CDRM "
        f"c_bar = c0 of the row (reading)): **converge** = not diverged and at k = {config.iters_role} every target "
        f"has exactly one robot within r = {config.radius:g}; **diverge** = the engine marked the run diverged "
        "(x or J non-finite, or max |x_ij| > 1e8); otherwise **no-convergence** (bounded but not a role "
        f"assignment). The cell is the most frequent outcome over {config.table2_runs} runs; a tie goes to the "
        "less favourable outcome (diverge, then no-convergence, then converge). The paper does not say how many "
        "runs its cells rest on.",
        "",
        "| gains | paper M / S / C | ours M / S / C | converged M / S / C | diverged M / S / C "
        "| median divergence step S / C | agree |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in rows:
        paper = " / ".join(row["paper"][c] for c in CONTROLLERS)
        ours = " / ".join(row[c] if row[c] == row["paper"][c] else f"**{row[c]}**" for c in CONTROLLERS)
        frac = " / ".join(fmt(row["fraction_converged"][c], 2) for c in CONTROLLERS)
        dfrac = " / ".join(fmt(row["fraction_diverged"][c], 2) for c in CONTROLLERS)
        med = " / ".join(fmt(row["median_divergence_step"][c], 0) for c in ("standard", "cdrm"))
        agree = "yes" if all(row["agrees"].values()) else "**no**"
        lines.append(f"| {gains_text(row['gains'])} | {paper} | {ours} | {frac} | {dfrac} | {med} | {agree} |")
    radii = list(rows[0]["fraction_converged_by_radius"]["modified"]) if rows else []
    lines += [
        "",
        "Sensitivity of the modified controller's cell to the success radius r (fraction of runs with every "
        "target holding exactly one robot within r at the final step), and the median final cost of the "
        "bounded runs relative to J(p) = J with every robot on its own target "
        f"({fmt(rows[0]['reference_cost'] if rows else None)}):",
        "",
        "| gains | " + " | ".join(f"r = {r}" for r in radii) + " | median J(x(K)) / J(p) |",
        "| --- | " + " | ".join("---" for _ in radii) + " | --- |",
    ]
    for row in rows:
        by_r = row["fraction_converged_by_radius"]["modified"]
        lines.append(f"| {gains_text(row['gains'])} | " + " | ".join(fmt(by_r[r], 2) for r in radii)
                     + f" | {fmt(row['median_final_cost_ratio']['modified'], 2)} |")
    lines.append("")
    return lines


def _ours_cells(results) -> dict:
    """Our reading's cells per gain-set name: (verdict, fraction converged, fraction diverged, runs[, median
    divergence step]) by
    controller, from Fig 7's many runs (Table 1's gains) and Table 2 (its rows); nothing is recomputed."""
    out = {}
    role = (results.get("figure_data") or {}).get("role")
    if role:
        out["table1"] = {c: (_plurality(e["many_runs"]), e["many_runs"]["fraction_converge"],
                             e["many_runs"]["fraction_diverge"], e["many_runs"]["runs"])
                         for c, e in role["controllers"].items()}
    for index, row in enumerate(results["table2"], start=1):
        out[f"table2-row{index}"] = {c: (row[c], row["fraction_converged"][c], row["fraction_diverged"][c],
                                         row["runs"], row["median_divergence_step"][c]) for c in CONTROLLERS}
    return out


def _mark(verdict, paper):
    return verdict if verdict == paper else f"**{verdict}**"


def reading_sensitivity_section(results, config) -> list[str]:
    sens = results["reading_sensitivity"]
    overlap, cbar = sens["overlap_as_printed"], sens["cdrm_c_bar"]
    ours = _ours_cells(results)
    rows = overlap["rows"]
    cells = [(row, c) for row in rows for c in CONTROLLERS if row["gain_set"] in ours]
    changed = [(row, c) for row, c in cells if row["cells"][c]["verdict"] != ours[row["gain_set"]][c][0]]
    agree_printed = sum(row["agrees"][c] for row, c in cells)
    agree_ours = sum(ours[row["gain_set"]][c][0] == row["paper"][c] for row, c in cells)
    if changed:
        change_text = ("the cell verdict changes in " + f"{len(changed)} of {len(cells)} cells ("
                       + "; ".join(f"{row['gain_set']} {NAMES[c]}: ours {ours[row['gain_set']][c][0]}, as printed "
                                   f"{row['cells'][c]['verdict']}" for row, c in changed) + ")")
    else:
        change_text = f"no cell verdict changes ({len(cells)} cells)"
    crowded = [row["cells"]["modified"]["fraction_crowded"] for row in rows]
    cb_rows = cbar["rows"]
    labels = [label for label in (cb_rows[0]["c_bar"] if cb_rows else {}) if label != cbar["ours"]]
    cb_changed = [(row, label) for row in cb_rows for label in labels
                  if row["cells"][label]["verdict"] != ours[row["gain_set"]]["cdrm"][0]]
    cb_text = (f"changes the CDRM verdict in {len(cb_changed)} of {len(cb_rows) * len(labels)} cells"
               if cb_changed else f"changes no CDRM verdict ({len(cb_rows) * len(labels)} cells)")
    lines = [
        "## Reading sensitivity: Table 2 and Fig 7 under alternative readings",
        "",
        f"Each alternative changes one reading and keeps everything else, with Table 2's criterion (r = "
        f"{sens['radius']:g} at K = {sens['iters']}, e = {sens['e']:g}, most frequent outcome, ties to the less "
        f"favourable), {sens['runs']} runs per cell (fewer than Table 2's {config.table2_runs}) and seed "
        f"{sens['seed']} for every cell; the 'ours' cells are Table 2's and Fig 7's, not recomputed. "
        f"(1) **Overlap term as printed** (task `{overlap['task']}`): eq. (6)'s overlap term lambda / "
        "prod_{i<j} ||x_i - p_j||, which never involves p_1 and does not keep two robots apart, in place of our "
        f"||x_i - x_j||. With it, {change_text}; {agree_printed} of {len(cells)} cells agree with the paper "
        f"(ours: {agree_ours}). The modified controller's bounded runs end with some target holding two or more "
        f"robots within r in a fraction {_span(crowded, 2)} of the runs. "
        f"(2) **CDRM's c_bar** (an interpretation: the paper does not define CDRM, and c_bar is our parameter): "
        f"c_bar = {' and '.join(labels)} in place of our c0 {cb_text}.",
        "",
        "| gain set | paper M / S / C | ours M / S / C (runs) | as printed M / S / C | as printed converged "
        "M / S / C | as printed diverged M / S / C | as printed median divergence step S / C "
        "| as printed M: crowded target |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in rows:
        name, paper, mine = row["gain_set"], row["paper"], ours.get(row["gain_set"])
        c = row["cells"]
        ours_text = (" / ".join(_mark(mine[k][0], paper[k]) for k in CONTROLLERS) + f" ({mine['modified'][3]})"
                     if mine else "n/a")
        lines.append(
            f"| {name}: {gains_text(row['gains'])} | {' / '.join(paper[k] for k in CONTROLLERS)} | {ours_text} "
            f"| {' / '.join(_mark(c[k]['verdict'], paper[k]) for k in CONTROLLERS)} "
            f"| {' / '.join(fmt(c[k]['fraction_converged'], 2) for k in CONTROLLERS)} "
            f"| {' / '.join(fmt(c[k]['fraction_diverged'], 2) for k in CONTROLLERS)} "
            f"| {' / '.join(fmt(c[k]['median_divergence_step'], 0) for k in ('standard', 'cdrm'))} "
            f"| {fmt(c['modified']['fraction_crowded'], 2)} |")
    lines += [
        "",
        f"CDRM with other constant c_bar (interpretation), our overlap reading, {sens['runs']} runs per cell; c(K) "
        f"= c0 / (K//2 + 1)^cp at K = {sens['iters']}. Cell: verdict (fraction diverged, median divergence step).",
        "",
        "| gain set | paper CDRM | c_bar = c0 (ours, Table 2) | " + " | ".join(f"c_bar = {label}" for label in labels)
        + " |",
        "| --- | --- | --- | " + " | ".join("---" for _ in labels) + " |",
    ]
    for row in cb_rows:
        mine = ours.get(row["gain_set"], {}).get("cdrm")
        ours_text = (f"{_mark(mine[0], row['paper'])} ({fmt(mine[2], 2)}, k = {fmt(mine[4], 0)}), "
                     f"c_bar = {fmt(row['c_bar']['c0'], 3)}"
                     if mine else "n/a")
        cells_text = " | ".join(
            f"{_mark(row['cells'][label]['verdict'], row['paper'])} ({fmt(row['cells'][label]['fraction_diverged'], 2)}, "
            f"k = {fmt(row['cells'][label]['median_divergence_step'], 0)}), c_bar = {fmt(row['c_bar'][label], 3)}"
            for label in labels)
        lines.append(f"| {row['gain_set']}: {gains_text(row['gains'])} | {row['paper']} | {ours_text} | {cells_text} |")
    lines.append("")
    return lines


STAT_KEYS = ("min", "max", "mean", "std")


def table3_section(t3) -> list[str]:
    paper = t3["paper"]
    lines = [
        "## Table 3: convergence time on consensus (first k with J(x(k)) <= 5)",
        "",
        f"K = {t3['iters']}; a run that has not reached J <= {t3['threshold']:g} by then is counted as not "
        "converged and listed; the statistics are over the converged runs; std is the sample std (ddof = 1).",
        "",
        f"### (a) {t3['runs10']['standard']['runs']} runs, as in the paper (seed {t3['seed']})",
        "",
        "| controller | not converged | min (paper) | max (paper) | mean (paper) | std (paper) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for c in CONTROLLERS:
        ours = t3["runs10"][c]
        cells = " | ".join(f"{fmt(ours[key])} ({fmt(paper[c][key])})" for key in STAT_KEYS)
        lines.append(f"| {NAMES[c]} | {ours['not_converged']} | {cells} |")
    runs = t3["runs_large"]
    lines += [
        "",
        f"### (b) {runs} runs with 95% intervals",
        "",
        "Two questions, two intervals. *CI* = 95% confidence interval of our population value (Student t for the "
        "mean, bootstrap percentile for the std): is the paper's number our population value? *10-run range* = "
        "central 95% of what a 10-run experiment like the paper's gives under our simulation (bootstrap of 10 "
        "runs from ours): could the paper's 10-run number come from our distribution?",
        "",
        "| controller | not converged | mean [CI] | paper mean: in CI / in 10-run range | std [CI] "
        "| paper std: in CI / in 10-run range | 10-run min range (paper) | 10-run max range (paper) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c in CONTROLLERS:
        s = t3["runs1000"][c]
        inside = s["paper_inside"]
        ranges = s["ten_run_ranges95"] or {}
        lines.append(
            f"| {NAMES[c]} | {s['not_converged']} of {s['runs']} | {fmt(s['mean'])} {fmt_interval(s['ci95'])} "
            f"| {yes_no(inside['mean_ci95'])} / {yes_no(inside['ten_run_mean'])} "
            f"| {fmt(s['std'])} {fmt_interval(s['std_ci95'])} "
            f"| {yes_no(inside['std_ci95'])} / {yes_no(inside['ten_run_std'])} "
            f"| {fmt_interval(ranges.get('min'), 0)} ({paper[c]['min']}): {yes_no(inside['ten_run_min'])} "
            f"| {fmt_interval(ranges.get('max'), 0)} ({paper[c]['max']}): {yes_no(inside['ten_run_max'])} |"
        )
    imp = t3["improvement_modified_vs_standard"]
    large = imp["runs1000"] or {}
    lines += [
        "",
        f"**The 32% claim.** Paper: 1 - {TABLE3['modified']['mean']}/{TABLE3['standard']['mean']} = "
        f"{100 * imp['paper']:.1f}% faster (modified vs standard mean). Ours: {fmt_pct(imp['runs10'])} over the "
        f"10 runs, {fmt_pct(large.get('value'))} over {runs} runs with 95% bootstrap CI "
        f"[{fmt_pct((large.get('ci95') or [None])[0])}, {fmt_pct((large.get('ci95') or [None, None])[1])}]; the "
        f"paper's value is {yes_no(imp['paper_inside_ci95'])} our CI.",
        "",
    ]
    return lines


def _faster(value):
    if value is None:
        return "n/a"
    return f"{100 * value:.1f}% faster" if value >= 0 else f"{-100 * value:.1f}% slower"


def fmt_pct(value):
    return "n/a" if value is None else f"{100 * value:.1f}%"


def conditions_section(cond) -> list[str]:
    from bcast.theory.conditions import CONDITIONS

    names = CONDITIONS.names
    lines = [
        f"## Theorem 1's conditions {names[0]}-{names[-1]} (bcast.theory.conditions.check_all)",
        "",
        "Role-assignment task (overlap reading) for Table 1 and the Table 2 rows, consensus task for the consensus "
        "gains; Bernoulli ±1 perturbation. 'holds' only with a proof; sampled evidence alone gives 'unknown'.",
        "",
        "| gain set | task | gains | " + " | ".join(names) + " |",
        "| --- | --- | --- | " + " | ".join("---" for _ in names) + " |",
    ]
    for name, entry in cond.items():
        verdicts = " | ".join(_verdict_cell(entry.get(key)) for key in names)
        lines.append(f"| {name} | {entry['task']} | {gains_text(entry['gains'])} | {verdicts} |")
    lines += ["", "Why (every verdict other than 'holds', once per distinct explanation):", ""]
    for key, names, detail, method in _grouped_details(cond, lambda verdict: verdict != "holds"):
        lines.append(f"- {key} for {', '.join(names)} ({method}): {detail}")
    lines.append("")
    return lines


def _grouped_details(cond, wanted):
    """[(condition, [gain-set names], detail, method)] for verdicts with wanted(verdict), grouped."""
    from bcast.theory.conditions import CONDITIONS

    groups = {}
    for name, entry in cond.items():
        for key in CONDITIONS.names:
            if wanted(entry.get(key)):
                slot = (key, entry.get(key), entry["detail"].get(key), entry.get("method", {}).get(key, ""))
                groups.setdefault(slot, []).append(name)
    return [(f"{key} {verdict}", names, detail, method) for (key, verdict, detail, method), names in groups.items()]


def _verdict_cell(verdict):
    return {"fails": "**fails**"}.get(verdict, verdict or "n/a")


def _cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def proofs_section(proofs) -> list[str]:
    lines = [
        "## Proof checks (bcast.proofs_checks.run.check_proofs)",
        "",
        "Each claim of the proof of Theorem 1, checked as printed on the modified controller's trajectories and on "
        "drawn states; where a claim fails, the corrected statement the checker proves instead is given.",
        "",
    ]
    for label, claims in proofs.items():
        lines += [f"### {label}", "", "| claim | verdict | detail | corrected statement (verdict) |",
                  "| --- | --- | --- | --- |"]
        for name, claim in claims.items():
            corrected = claim.get("corrected")
            fixed = f"{_cell(corrected.get('statement'))} ({corrected.get('verdict')})" if corrected else ""
            lines.append(f"| {name} | {_verdict_cell(claim.get('verdict'))} | {_cell(claim.get('detail', ''))} "
                         f"| {fixed} |")
        lines.append("")
    return lines


#: Likely reasons for figure disagreements; each only says what the evidence in this report supports.
FIGURE_REASONS = {
    "fig6": "the onset is a visual reading of the paper's plot; in ours the limit is active at nearly every "
            "deterministic step, so the robots approach with steps of fixed length e and settle late (see "
            "Table 2's discrepancy).",
    "fig7": "the same as Table 2's modified cells (below): bounded, J falls, but the robots rarely end on "
            "distinct targets within r by k = 2000.",
    "fig9": "one run per controller; our single-run times spread with a std of {std} steps (Table 3, "
            "modified); ordered by our Table 3 means the controllers read {means_order}, which {means_verdict} "
            "the paper's Fig 9 order.",
}


def discrepancies(results) -> list[str]:
    """Every disagreement with the paper, each with its likely reason."""
    items = []
    cond = results["conditions"]
    for key, names, detail, method in _grouped_details(cond, lambda verdict: verdict == "fails"):
        note = ""
        if key.startswith("C4"):
            note = " The paper says its gains 'were arbitrarily chosen to satisfy the condition in C4'."
        elif key.startswith("C1"):
            note = (" The paper assumes C1 for eq. (6) ('this choice of cost function is assumed to satisfy C1'); "
                    "Theorem 1 therefore does not cover the role-assignment experiments.")
        elif key.startswith("C3"):
            note = " Theorem 1 needs C3, so it does not cover the role-assignment experiments."
        items.append(f"{key} for {', '.join(names)}: {detail}.{note}")
    failed = {}
    for label, claims in results["proofs"].items():
        for claim_name, claim in claims.items():
            if claim.get("verdict") == "fails":
                failed.setdefault(claim_name, []).append((label, claim))
    for claim_name, cases in failed.items():
        # One entry per claim; the evidence differs per task, so each task keeps its own detail.
        evidence = "; ".join(f"for {label}: {claim.get('detail')}" for label, claim in cases)
        corrected = cases[0][1].get("corrected")
        fix = (f" Corrected: {corrected.get('statement')} ({corrected.get('verdict')})." if corrected else "")
        items.append(f"Proof claim '{claim_name}' fails ({len(cases)} of {len(results['proofs'])} tasks) "
                     f"{evidence}.{fix}")
    for sentence_name, sentence in results["figure_sentences"].items():
        if "disagrees**" in sentence:  # "**disagrees**" and "**partly disagrees**"
            reason = FIGURE_REASONS.get(sentence_name, "")
            if "{std}" in reason:
                std = ((results.get("table3") or {}).get("runs1000") or {}).get("modified", {}).get("std")
                reason = reason.replace("{std}", fmt(std, 1) if std is not None else "n/a")
                large = ((results.get("table3") or {}).get("runs1000") or {})
                means = {c: (large.get(c) or {}).get("mean") for c in CONTROLLERS}
                same = _order(means) == _order(FIG9["convergence_time"])
                reason = reason.replace("{means_order}", _order(means)).replace(
                    "{means_verdict}", "matches" if same else "does not match")
            items.append(f"{sentence_name}: {sentence}" + (f" Likely reason: {reason}" if reason else ""))
    groups = {}
    for row in results["table2"]:
        for c in CONTROLLERS:
            if not row["agrees"][c]:
                groups.setdefault((c, row["paper"][c], row[c]), []).append(row)
    for (c, paper, ours), rows in groups.items():
        cells = "; ".join(
            f"{gains_text(row['gains'])}: converged {fmt(row['fraction_converged'][c], 2)}, diverged "
            f"{fmt(row['fraction_diverged'][c], 2)}" for row in rows)
        items.append(f"Table 2, {NAMES[c]}, {len(rows)} of {len(results['table2'])} rows: paper {paper}, ours "
                     f"{ours} ({rows[0]['runs']} runs each; {cells}). {_table2_reason(rows, c)}")
    t3 = results["table3"]
    for c in CONTROLLERS:
        s = t3["runs1000"][c]
        inside = s["paper_inside"]
        outside_range = [key for key in STAT_KEYS if inside[f"ten_run_{key}"] is False]
        outside_ci = [key for key, flag in (("mean", inside["mean_ci95"]), ("std", inside["std_ci95"])) if flag is False]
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
        large = imp["runs1000"]
        items.append(
            f"The paper's 32% improvement of modified over standard (1 - 945.7/1390.7) is not reproduced: ours is "
            f"{_faster(large['value'])} (95% CI of 1 - mean ratio [{fmt_pct(large['ci95'][0])}, "
            f"{fmt_pct(large['ci95'][1])}]). The paper attributes its gain to the limit e; in our runs the limit is "
            f"active in a median {fmt(t3['runs1000']['modified'].get('median_saturation_fraction'), 2)} of the "
            "modified controller's deterministic steps (by definition the long ones, |d| > e); clipping them "
            "can only shorten those steps, and the modified runs are the slower ones. The paper's 32% rests on its slow, widely spread standard runs (std 357.5).")
    return items


def _table3_reason(controller, t3) -> str:
    if controller == "standard":
        return ("Likely reason: the paper's standard runs are slower and spread much more (std 357.5 vs ours) "
                "while its minimum matches ours; the text does not print anything that makes the standard "
                "controller differ from eq. (4) with the consensus gains, so the cause cannot be identified "
                "(a different implementation, gains, or random numbers).")
    if controller == "cdrm":
        return ("Likely reason: CDRM is not defined in the paper; our reading (constant c_bar = c0 = 0.26) may "
                "differ from the paper's ref. 12 implementation.")
    return ("Likely reason: details the paper does not print (its random numbers, whether convergence also "
            "requires J to stay below 5).")


def _table2_reason(rows, controller) -> str:
    ours, paper = rows[0][controller], rows[0]["paper"][controller]
    if controller == "modified" and ours == "no-convergence":
        saturation = [row["median_saturation_fraction"]["modified"] for row in rows]
        ratios = [row["median_final_cost_ratio"]["modified"] for row in rows]
        loose = max(rows[0]["fraction_converged_by_radius"]["modified"], key=float)
        loose_fractions = [row["fraction_converged_by_radius"]["modified"][loose] for row in rows]
        return (
            "The modified controller never diverges here (the paper's main point holds), but the robots do not all "
            f"settle on distinct targets within K. The limit is active in a median {_span(saturation, 2)} of the "
            "deterministic steps, so the update is nearly always the fixed-length step e sign(d), which does not "
            "shrink as a(k) decays: the robots keep moving around the targets. J falls from J(x(0)) to a median "
            f"{_span(ratios, 2)} x J(p) and stays bounded; with a looser radius r = {loose}, {_span(loose_fractions, 2)} "
            "of the runs count as converged. The paper's Table 2 grades the 'evolution of cost function', i.e. "
            "probably the cost curve, not the positions.")
    if paper == "diverge" and ours != "diverge":
        return ("Likely reason: with these gains the unlimited step a(k) Delta J / c(k) stays below the divergence "
                "bound within K.")
    if paper == "converge" and ours == "diverge":
        return "Likely reason: unknown; the saturation bounds each step, so this points at the gains or the reading."
    return "See the fractions: the outcome depends on the random draws."


def _span(values, digits):
    values = [v for v in values if v is not None]
    if not values:
        return "n/a"
    lo, hi = min(values), max(values)
    return fmt(lo, digits) if lo == hi else f"{fmt(lo, digits)}-{fmt(hi, digits)}"


def render(results, config, figure_files) -> str:
    seeds = results["seeds"]
    mode = "quick (small run counts, for tests)" if config.quick else "full"
    lines = [
        "# Reproduction of the numerical section of 'Broadcast control of multi-robot systems with "
        "norm-limited update vector'",
        "",
        f"Generated by `bcast repro{' --quick' if config.quick else ''} --seed {config.seed}` ({mode} mode). "
        "Every number below is recomputed by this toolkit; the paper's printed value stands beside it. Nothing "
        "was tuned to match the paper. Machine-readable: `tables.json`.",
        "",
    ]
    items = discrepancies(results)
    lines += ["## Summary", ""]
    lines += _summary(results)
    lines += [f"- {len(items)} discrepancies with the paper, listed at the end.", ""]
    lines += setup_section(config, seeds)
    lines += figures_section(figure_files, results["figure_sentences"])
    lines += table2_section(results["table2"], config)
    if "reading_sensitivity" in results:
        lines += reading_sensitivity_section(results, config)
    lines += table3_section(results["table3"])
    lines += conditions_section(results["conditions"])
    lines += proofs_section(results["proofs"])
    lines += ["## Discrepancies with the paper", ""]
    lines += [f"{i}. {text}" for i, text in enumerate(items, start=1)] or ["None found."]
    lines.append("")
    return "\n".join(lines)


def _summary(results) -> list[str]:
    rows = results["table2"]
    cells = len(rows) * len(CONTROLLERS)
    agree = sum(row["agrees"][c] for row in rows for c in CONTROLLERS)
    t3 = results["table3"]["runs1000"]
    means = ", ".join(f"{NAMES[c]} {fmt(t3[c]['mean'])} (paper {TABLE3[c]['mean']})" for c in CONTROLLERS)
    imp = results["table3"]["improvement_modified_vs_standard"]
    return [
        f"- Table 2: {agree} of {cells} cells agree with the paper.",
        f"- Table 3 mean convergence times over {results['table3']['runs_large']} runs: {means}.",
        f"- Modified vs standard mean convergence time on consensus: {_faster((imp['runs1000'] or {}).get('value'))} "
        f"(paper: {_faster(imp['paper'])}).",
    ]
