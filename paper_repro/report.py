"""The reproduction report (Markdown) from the computed results.

Every sentence that compares with the paper is derived from the numbers
(no verdict is written by hand), so a change in the simulation changes the
words.  ``discrepancies`` collects every place we disagree with the paper.
"""
from __future__ import annotations

from bcast.paper_repro import report_table3
from bcast.paper_repro.config import CHOICES
from bcast.paper_repro.experiments import CRITERIA, ROLE_TASK
from bcast.paper_repro.paper_numbers import CONSENSUS, CONTROLLERS, FIG7, FIG9, TABLE1, TABLE3
from bcast.paper_repro.text import NAMES, fmt, fmt_interval, fmt_share, gains_text, yes_no  # noqa: F401
from bcast.paper_repro.text import faster as _faster
from bcast.paper_repro.text import faster_ci as _faster_ci
from bcast.paper_repro.text import span as _span
from bcast.sim.controllers import CONTROLLERS as CONTROLLER_SPECS

READINGS = (
    ("Table 1 layout", "the extracted Table 1 is garbled: its 24 numbers are read as x(0) = (90,60), (80,80), "
     "(60,90), (40,90), (20,80), (10,60) and targets p = (50,80), (40,60), (60,60), (30,40), (50,40), (70,40), "
     "stacked robot by robot (docs/readings.md: table-1-layout)"),
    ("overlap term", "eq. (6)'s overlap term is read as lambda / prod_{i<j} ||x_i - x_j|| (robot-to-robot), "
     "not the printed ||x_i - p_j||, because only a robot-to-robot distance keeps robots apart (docs/readings.md: overlap-term)"),
    ("consensus cost", "eq. (21) is printed for one robot; read as J(x) = sum_i ||x_i - p_i||^2, robot i to "
     "target i (docs/readings.md: consensus-cost)"),
    ("CDRM", "the paper does not define CDRM (its ref. 12); read as: the random (even-k) movement has constant "
     "length c_bar beta with c_bar = c0 of the gain set, the deterministic (odd-k) movement is the standard "
     "eq. (4) with c = c_bar; a(k) unchanged. This is an interpretation (docs/readings.md: cdrm)"),
    ("k/2", "k/2 in a(k), c(k) is integer division: a(k) = a0/(k//2 + 1 + av)^ap, c(k) = c0/(k//2 + 1)^cp, "
     "held on odd k (Table 1; docs/readings.md: integer-k-over-2)"),
    ("memory at odd steps", "eq. (3)'s odd branch re-stores the memory: xi_i = (beta, c beta, y) of the last "
     "even step is held through the odd step"),
    ("Delta J", "Delta J = y(k) - xi_i3 = J(x(k-1) + c beta) - J(x(k-1)): all robots perturb at once and one "
     "global difference is broadcast (docs/readings.md: delta-j)"),
    ("e", "gamma saturates each element at e; e = 0.5 for role assignment (Table 1 section), e = 1 for consensus"),
    ("norm limit", "the Notation and eqs. (7)-(8) define gamma elementwise, and that is what we run; the title and "
     "abstract speak of 'limiting the norm of the update vector', read most naturally as a Euclidean-norm limit "
     "per robot, which the reading-sensitivity section runs as a labelled alternative"),
)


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
        f"figures one run each (K = {config.iters_role}); bootstrap {config.bootstrap_resamples} resamples; "
        f"reading sensitivity {config.sensitivity_runs} runs per cell for the readings, {config.variant_runs} for "
        f"the parameter alternatives and the Euclidean limit (their Table 3 cells {config.table3_variant_runs} "
        "runs). "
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


def table2_counts(rows) -> dict:
    """How many Table 2 cells agree with the paper, per criterion, and of how many."""
    out = {criterion: sum(row["agrees"][criterion][c] for row in rows for c in CONTROLLERS) for criterion in CRITERIA}
    out["cells"] = len(rows) * len(CONTROLLERS)
    return out


def _fractions_text(cell, criterion) -> str:
    f = cell[criterion]["fractions"]
    return f"{fmt(f['converge'], 2)} converge, {fmt(f['diverge'], 2)} diverge"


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
    role_many = many["role_assignment"]
    many_text = (f" Over {many['runs']} runs with the same setting (run 0 is the plotted one): "
                 f"{fmt(role_many['fractions']['converge'], 2)} reach the role assignment within r = "
                 f"{role['radius']:g} at k = {role['iters']}, {fmt(role_many['fractions']['no-convergence'], 2)} "
                 f"stay bounded without it, {fmt(role_many['fractions']['diverge'], 2)} diverge; the limit is active "
                 f"in {fmt_share(many['median_saturation_fraction'])} of the deterministic steps (median over the "
                 "bounded runs).")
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
    parts, differ, role_parts = [], [], []
    for controller in CONTROLLERS:
        entry = rc[controller]
        expected = FIG7[controller]
        cell = entry["many_runs"]
        # The verdict rests on the many runs (a single run's curve is fragile), graded as Table 2.
        ours = cell["cost_curve"]["verdict"]
        if ours != expected:
            differ.append(f"the most frequent cost-curve outcome of {NAMES[controller]} is {ours}, the paper's "
                          f"{expected}")
        parts.append(f"{NAMES[controller]}: the plotted run {_divergence_phrase(entry)}, its curve graded "
                     f"{entry['cost_curve']}; over {cell['runs']} runs {_fractions_text(cell, 'cost_curve')}")
        role_parts.append(f"{NAMES[controller]} {cell['role_assignment']['verdict']} "
                          f"({fmt(cell['role_assignment']['fractions']['converge'], 2)} converge)")
    out["fig7"] = (
        "Paper: the modified controller converges; standard and CDRM diverge 'even at the beginning'. Ours, "
        "graded by the cost curve as Table 2 (the plotted run, and the most frequent outcome over many runs, which "
        "the verdict uses): " + "; ".join(parts)
        + f"; {'agrees' if not differ else '**disagrees**: ' + '; '.join(differ)}. By the role-assignment "
        f"criterion (r = {role['radius']:g} at k = {role['iters']}) the most frequent outcomes are: "
        + ", ".join(role_parts) + "."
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
    verdict, how = _order_comparison(times, paper_times)
    word = {"agrees": "agrees", "partly disagrees": "**partly disagrees**", "disagrees": "**disagrees**"}[verdict]
    out["fig9"] = (
        f"Paper (one run each, first k with J <= 5): {paper_text}, i.e. {_order(paper_times)}. Ours (one run, seed "
        f"{consensus['seed']}): {ours_text}, i.e. {_order(times)}; the order {word}{': ' + how if how else ''} "
        "(single runs vary: see Table 3 for the spread)."
    )
    return out


def _order(times: dict) -> str:
    """The controllers from fastest to slowest: '<' between different times, '=' between equal ones."""
    known = {c: t for c, t in times.items() if t is not None}
    ranked = sorted(known, key=lambda c: known[c])
    text = NAMES[ranked[0]] if ranked else ""
    for before, c in zip(ranked, ranked[1:]):
        text += f" {'=' if known[c] == known[before] else '<'} {NAMES[c]}"
    missing = [NAMES[c] for c in times if times[c] is None]
    return text + (f" (never: {', '.join(missing)})" if missing else "")


def _relation(t_a, t_b) -> str | None:
    """'<', '=' or '>' between two times (None = never, slower than any time); None when neither has one."""
    if t_a is None and t_b is None:
        return None
    if t_a is None or t_b is None:
        return ">" if t_a is None else "<"
    return "<" if t_a < t_b else ("=" if t_a == t_b else ">")


def _order_comparison(ours: dict, paper: dict) -> tuple[str, str]:
    """(verdict, reasons) comparing our order of the controllers with the paper's, pair by pair.

    'agrees': every pair in the same relation (<, = or >); 'partly disagrees': no pair reversed,
    but some pair tied (or unresolved) in one and strict in the other; 'disagrees': some pair reversed."""
    reversed_, tied, untied, unresolved = [], [], [], []
    names = [c for c in paper if c in ours]
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            mine, theirs = _relation(ours[a], ours[b]), _relation(paper[a], paper[b])
            first, second = (a, b) if theirs in ("<", "=") else (b, a)
            paper_text = f"{NAMES[first]} {'=' if theirs == '=' else '<'} {NAMES[second]}"
            if mine == theirs:
                continue
            if mine is None:
                unresolved.append(f"in ours neither {NAMES[a]} nor {NAMES[b]} reaches J <= 5 (no order), where the "
                                  f"paper has {paper_text}")
            elif mine == "=":
                tied.append(f"ties {NAMES[a]} = {NAMES[b]} where the paper has {paper_text}")
            elif theirs == "=":
                untied.append(f"has {_pair(ours, a, b)} where the paper has {paper_text}")
            else:
                reversed_.append(f"has {_pair(ours, a, b)} where the paper has {paper_text}")
    reasons = [f"ours {text}" for text in reversed_ + tied + untied] + unresolved
    verdict = "disagrees" if reversed_ else ("partly disagrees" if reasons else "agrees")
    return verdict, "; ".join(reasons)


def _pair(times, a, b) -> str:
    first, second = (a, b) if _relation(times[a], times[b]) == "<" else (b, a)
    return f"{NAMES[first]} < {NAMES[second]}"


FIGURE_TITLES = {
    "fig4": "Fig 4: standard controller on role assignment, the first steps (J vs k, log scale)",
    "fig5": "Fig 5: initial and target positions",
    "fig6": "Fig 6: positions at k = 500, 1000, 1500, 2000 under the modified controller (role assignment)",
    "fig7": "Fig 7: cost of the three controllers on role assignment ((a) first steps, (b) whole horizon)",
    "fig8": "Fig 8: positions at k = 500, 1000, 1500, 2000 under the modified controller (consensus)",
    "fig9": "Fig 9: cost of the three controllers on consensus",
}


def figures_section(figure_files, sentences) -> list[str]:
    lines = ["## Figures", ""]
    for name, title in FIGURE_TITLES.items():
        lines += [f"### {title}", "", f"![]({figure_files[name]})", "", sentences[name], ""]
    return lines


def rule_text(config) -> str:
    """The cost-curve criterion in words, from config.CostRule."""
    rule = config.cost_rule
    return (f"**converge** = not diverged, and over the last {rule.tail:g} of the horizon the running median of "
            f"J (a window {rule.tail:g} of the horizon wide, evaluated at {rule.points} equally spaced steps) stays "
            f"within a factor {rule.factor:g} of its final value, which is at most J(x(0)); **diverge** = the "
            "engine's rule (x or J non-finite, or max |x_ij| > 1e8); otherwise **no-convergence**")


def _ml(row_cells, key) -> str:
    return " / ".join(key(row_cells[c]) for c in CONTROLLERS)


def _mark(verdict, paper):
    return verdict if verdict == paper else f"**{verdict}**"


def table2_section(results, config) -> list[str]:
    rows = results["table2"]
    role = (results.get("figure_data") or {}).get("role")
    counts = table2_counts(rows)
    lines = [
        "## Table 2: gain rows x controllers on role assignment",
        "",
        "The paper's Table 2 grades the 'Evolution of cost function' (Converge / Diverge), so each cell is graded "
        f"by the **cost curve** (the paper's criterion; config.CostRule, fixed before it was run), per run at K = "
        f"{config.iters_role}: {rule_text(config)}. Beside it, the **role-assignment** criterion (our earlier "
        f"criterion: converge = at k = {config.iters_role} every target has exactly one robot within r = "
        f"{config.radius:g}). e = {TABLE1['e']} from Table 1 for every row; CDRM c_bar = c0 of the row "
        f"(reading). A cell is the most frequent outcome over {config.table2_runs} runs, a tie going to the less "
        "favourable (diverge, then no-convergence, then converge). The paper does not say how many runs its cells "
        f"rest on. **{counts['cost_curve']} of {counts['cells']} cells agree with the paper by the cost curve; "
        f"{counts['role_assignment']} of {counts['cells']} by the role assignment.**",
        "",
        "| gains | paper M / S / C | cost curve M / S / C | converge (cost) M / S / C | diverge M / S / C "
        f"| median divergence step S / C | role assignment (r = {config.radius:g}) M / S / C "
        "| agree: cost / role |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in rows:
        cells, paper = row["cells"], row["paper"]
        agree = "/".join("yes" if all(row["agrees"][k].values()) else "**no**" for k in CRITERIA)
        lines.append(
            f"| {gains_text(row['gains'])} | {' / '.join(paper[c] for c in CONTROLLERS)} "
            f"| {' / '.join(_mark(cells[c]['cost_curve']['verdict'], paper[c]) for c in CONTROLLERS)} "
            f"| {_ml(cells, lambda x: fmt(x['cost_curve']['fractions']['converge'], 2))} "
            f"| {_ml(cells, lambda x: fmt(x['cost_curve']['fractions']['diverge'], 2))} "
            f"| {' / '.join(fmt(cells[c]['median_divergence_step'], 0) for c in ('standard', 'cdrm'))} "
            f"| {' / '.join(_mark(cells[c]['role_assignment']['verdict'], paper[c]) for c in CONTROLLERS)} "
            f"| {agree} |")
    longer = _longer_horizon_cells(results, config)
    lines += [""] + _rule_sensitivity(rows, config, role, longer) + [""] + _radius_sensitivity(rows) + [""]
    note = _role_note(rows)
    if note:
        lines += [note, ""]
    converge = _converge_note(results)
    if converge:
        lines += [converge, ""]
    return lines


def _modified_cells_at_paper_e(results) -> list:
    """(gain-set name, modified cell) of every many-run cell at Table 1's e and our readings: Fig 7's and Table 2's."""
    role = (results.get("figure_data") or {}).get("role")
    cells = [("table1", role["controllers"]["modified"]["many_runs"])] if role else []
    return cells + [(row["gain_set"], row["cells"]["modified"]) for row in results["table2"]]


def _converge_note(results) -> str | None:
    """What the modified controller's 'converge' in Table 2 rests on, from the numbers and the verdicts."""
    from bcast.sim.stats import proportion_interval

    cells = _modified_cells_at_paper_e(results)
    if not cells:
        return None
    ratios = [cell["median_final_cost_ratio"] for _, cell in cells]
    assigned = [cell["role_assignment"]["fractions"]["converge"] for _, cell in cells]
    saturation = [cell["median_saturation_fraction"] for _, cell in cells]
    runs = sum(cell["runs"] for _, cell in cells)
    collisions = sum(round(cell["fraction_diverged_robots_coincide"] * cell["runs"]) for _, cell in cells)
    lo_hi = proportion_interval(collisions, runs)
    failing, summable = [], []
    for name, _ in cells:
        c4 = ((results.get("conditions") or {}).get(name) or {}).get("conditions", {}).get("C4") or {}
        subs = [sub for sub in c4.get("checks", []) if sub["verdict"] == "fails"]
        summable += [name for sub in subs if sub["name"] == "sum_a_diverges"]
        if subs:
            why = "; ".join(f"{sub['name']}: {sub['detail']}" for sub in subs)
            failing.append(f"{name} ({why})")
    c1 = {((results.get("conditions") or {}).get(name) or {}).get("conditions", {}).get("C1", {}).get("verdict")
          for name, _ in cells}
    theory = ""
    if failing:
        c1_text = ", and C1 for every role-assignment gain set" if c1 == {"fails"} else ""
        theory = f" C4 fails for {', '.join(failing)}{c1_text}; so Theorem 1 promises nothing here."
    return (
        "**What 'converge' rests on.** Table 2 grades the cost curve, as the paper does, and the modified "
        "controller's 'converge' (Fig 7's many runs and Table 2's rows) rests on J levelling off: its bounded runs "
        f"end at a median J(x(K)) of {_span(ratios, 2)} x J(p) (J with every robot on its own target), not on "
        f"x(k) -> x*: only {_span(assigned, 2)} of the runs end in a role assignment." + theory + " Why the robots "
        "keep moving" + (f" (even where sum a < oo: {', '.join(summable)})" if summable else "")
        + f": the limit is active in {_span(saturation, write=fmt_share)} of the "
        "deterministic steps (median over the bounded runs), and a limited step moves every coordinate by exactly e "
        "(claim 'rescaling': with beta_ij = +-1 all |d_ij| are equal, so all are clipped), whatever a(k) is; a "
        "summable a(k) bounds the total length of unlimited steps only. Collisions (two robots on exactly one point, "
        "J infinite through the overlap "
        f"term, the run ends 'diverged') at the paper's e = {TABLE1['e']}: {collisions} in {runs} modified runs "
        f"(Fig 7's and Table 2's; exact 95% interval of the rate {fmt_share(lo_hi[0])}-{fmt_share(lo_hi[1])}); the "
        "reading sensitivity shows them at other e.")


def _sensitivity_cells(rows, role):
    """(gain-set label, modified cell) for Fig 7's many runs (Table 1's gains) and each Table 2 row."""
    out = []
    if role:
        out.append((f"table1 (Fig 7, seed {role['seed']})", role["controllers"]["modified"]["many_runs"]))
    out += [(row["gain_set"], row["cells"]["modified"]) for row in rows]
    return out


def _longer_horizon_cells(results, config) -> dict:
    """{gain set: modified cell} of the reading-sensitivity alternative that only lengthens K (if any)."""
    for alt in (results.get("reading_sensitivity") or {}).get("alternatives", []):
        if alt["iters"] > config.iters_role and "modified" in alt["controllers"] and alt["task"] == ROLE_TASK:
            return {row["gain_set"]: row["cells"]["modified"] for row in alt["rows"]}
    return {}


def _rule_sensitivity(rows, config, role, longer) -> list[str]:
    cells = _sensitivity_cells(rows, role)
    factors = [f"{f:g}" for f in config.cost_rule_factors]
    horizons = sorted({h for _, cell in cells for h in cell["cost_curve"]["converge_by_horizon"]}, key=int)
    others = [c for c in CONTROLLERS if c != "modified"]
    diverge = [row["cells"][c]["cost_curve"]["fractions"]["diverge"] for row in rows for c in others]
    converge_anywhere = max([value for row in rows for c in others
                             for key in ("converge_by_factor", "converge_by_horizon")
                             for value in row["cells"][c]["cost_curve"][key].values()], default=None)
    anywhere = ("none of their runs converges at any of these factors and horizons" if converge_anywhere == 0
                else f"at most a fraction {fmt(converge_anywhere, 2)} of their runs converges at these factors and "
                     "horizons")
    long_k = str(config.long_horizon)
    header_long = [f"{long_k} ({config.variant_runs} runs)"] if longer else []
    lines = [
        f"Sensitivity of the cost-curve rule: the fraction of the modified controller's runs that converge, with "
        f"the factor F varied at K = {config.iters_role} and the horizon K varied at F = {config.cost_rule.factor:g} "
        "(the same runs graded at an earlier K"
        + (f"; K = {long_k} is the reading-sensitivity section's K = {long_k} alternative, {config.variant_runs} runs "
           f"per cell, seed {config.seeds()['reading_sensitivity']}: other runs than the other columns, not paired "
           "with them" if longer else "")
        + f"). {' and '.join(NAMES[c] for c in others)} diverge in a fraction {_span(diverge, 2)} of their Table 2 "
        f"runs; {anywhere}.",
        "",
        "| gain set | " + " | ".join(f"F = {f}" for f in factors) + " | "
        + " | ".join(f"K = {h}" for h in horizons + header_long) + " |",
        "| --- | " + " | ".join("---" for _ in factors + horizons + header_long) + " |",
    ]
    for name, cell in cells:
        extra = []
        if longer:
            other = longer.get(name.split(" ")[0])
            extra = [fmt(other["cost_curve"]["converge_by_horizon"].get(long_k) if other else None, 2)]
        lines.append(f"| {name} | " + " | ".join(fmt(cell["cost_curve"]["converge_by_factor"][f], 2) for f in factors)
                     + " | " + " | ".join([fmt(cell["cost_curve"]["converge_by_horizon"].get(h), 2) for h in horizons]
                                         + extra) + " |")
    return lines


def _radius_sensitivity(rows) -> list[str]:
    radii = list(rows[0]["cells"]["modified"]["role_assignment"]["converge_by_radius"]) if rows else []
    lines = [
        "The role-assignment criterion's sensitivity to the success radius r (fraction of the modified "
        "controller's runs with every target holding exactly one robot within r at the final step), and the "
        "median final cost of the bounded runs relative to J(p) = J with every robot on its own target "
        f"({fmt(rows[0]['reference_cost'] if rows else None)}):",
        "",
        "| gains | " + " | ".join(f"r = {r}" for r in radii) + " | median J(x(K)) / J(p) |",
        "| --- | " + " | ".join("---" for _ in radii) + " | --- |",
    ]
    for row in rows:
        cell = row["cells"]["modified"]
        by_r = cell["role_assignment"]["converge_by_radius"]
        lines.append(f"| {gains_text(row['gains'])} | " + " | ".join(fmt(by_r[r], 2) for r in radii)
                     + f" | {fmt(cell['median_final_cost_ratio'], 2)} |")
    return lines


def _role_note(rows) -> str | None:
    """Why the modified cells miss the role assignment, when they do (from the numbers)."""
    missed = [row for row in rows if row["cells"]["modified"]["role_assignment"]["verdict"] == "no-convergence"]
    if not missed:
        return None
    cells = [row["cells"]["modified"] for row in missed]
    saturation = [cell["median_saturation_fraction"] for cell in cells]
    ratios = [cell["median_final_cost_ratio"] for cell in cells]
    loose = max(cells[0]["role_assignment"]["converge_by_radius"], key=float)
    loose_fractions = [cell["role_assignment"]["converge_by_radius"][loose] for cell in cells]
    return (
        f"**Role-assignment criterion.** In {len(missed)} of {len(rows)} rows the modified controller's most "
        "frequent outcome is bounded without every target holding exactly one robot. The limit is active in "
        f"{_span(saturation, write=fmt_share)} of the deterministic steps (median over each row's bounded runs), so "
        "the update is nearly always the fixed-length step e sign(d), which does not shrink as a(k) decays: the robots keep moving around the targets. J falls "
        f"from J(x(0)) to a median {_span(ratios, 2)} x J(p); with a looser radius r = {loose}, "
        f"{_span(loose_fractions, 2)} of the runs count as a role assignment.")


def _ours_seed(results, which) -> str:
    """The seed of our Fig 7 many runs ('fig7') or of Table 2 ('table2'), as recorded."""
    if which == "fig7":
        seed = ((results.get("figure_data") or {}).get("role") or {}).get("seed")
    else:
        seed = (results["table2"][0] if results["table2"] else {}).get("seed")
    return fmt(seed) if seed is not None else "n/a"


def _ours_cells(results) -> dict:
    """Our cells per gain-set name and controller: Fig 7's many runs (Table 1's gains) and Table 2's rows."""
    out = {}
    role = (results.get("figure_data") or {}).get("role")
    if role:
        out["table1"] = {c: e["many_runs"] for c, e in role["controllers"].items()}
    for row in results["table2"]:
        out[row["gain_set"]] = row["cells"]
    return out


def _cell_text(cell, paper) -> str:
    """'converge (0.97 / 0.00)': the cost-curve verdict (fractions converge / diverge)."""
    cost = cell["cost_curve"]
    return (f"{_mark(cost['verdict'], paper)} ({fmt(cost['fractions']['converge'], 2)} / "
            f"{fmt(cost['fractions']['diverge'], 2)})")


def _role_text(cell, paper) -> str:
    role = cell["role_assignment"]
    return f"{_mark(role['verdict'], paper)} ({fmt(role['fractions']['converge'], 2)})"


def _alternative_counts(alt, ours) -> dict:
    """Cells of the alternative: how many change verdict against ours, and agree with the paper, per criterion."""
    pairs = [(row, c) for row in alt["rows"] for c in alt["controllers"] if row["gain_set"] in ours]
    out = {"cells": len(pairs)}
    for criterion in CRITERIA:
        mine = [ours[row["gain_set"]][c][criterion]["verdict"] for row, c in pairs]
        theirs = [row["cells"][c][criterion]["verdict"] for row, c in pairs]
        out[criterion] = {
            "changed": sum(a != b for a, b in zip(mine, theirs)),
            "agree": sum(row["agrees"][criterion][c] for row, c in pairs),
            "agree_ours": sum(v == row["paper"][c] for v, (row, c) in zip(mine, pairs)),
        }
    return out


def reading_sensitivity_section(results, config) -> list[str]:
    sens = results["reading_sensitivity"]
    ours = _ours_cells(results)
    lines = [
        "## Reading sensitivity: Table 2 and Fig 7 under alternative readings and parameters",
        "",
        "Each alternative changes one reading or one parameter and keeps everything else; it is a labelled "
        "alternative, never a replacement: every other section runs ours. Both criteria of Table 2 are given. "
        f"Role-assignment cells use seed {sens['seed']} for every cell (common random numbers: the alternatives "
        "share their beta draws with each other) and fewer runs than Table 2; the cells an alternative does not "
        f"change, and the 'ours' cells, are Fig 7's many runs (Table 1's gains, seed {_ours_seed(results, 'fig7')}) "
        f"and Table 2's (seed {_ours_seed(results, 'table2')}), not recomputed. So an alternative's role-assignment "
        "runs are **not paired** with ours (other seeds, other beta draws, fewer runs): part of a changed verdict or "
        "fraction may be sampling noise. Table 3 under alternative readings, parameters and guesses is in its own "
        "section, (e), where every alternative runs on Table 3's seed and is paired with ours.",
        "",
        "| alternative | what changes | cells (runs each, K) | cost-curve verdict changed vs ours (unpaired) "
        "| agree with the paper: cost curve (ours) | role assignment changed vs ours (unpaired) "
        "| agree: role assignment (ours) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for alt in sens["alternatives"]:
        n = _alternative_counts(alt, ours)
        cost, role = n["cost_curve"], n["role_assignment"]
        lines.append(
            f"| **{alt['label']}** ({alt['kind']}) | {alt['note']} | {n['cells']} "
            f"({', '.join(NAMES[c] for c in alt['controllers'])}; {alt['runs']} runs, K = {alt['iters']}) "
            f"| {cost['changed']} of {n['cells']} | {cost['agree']} ({cost['agree_ours']}) "
            f"| {role['changed']} of {n['cells']} | {role['agree']} ({role['agree_ours']}) |")
    lines += [
        "",
        "Per cell: the cost-curve verdict (fractions converge / diverge), and the role-assignment verdict (fraction "
        f"converge within r = {sens['radius']:g}); a verdict other than the paper's is in bold. *Limited steps*: "
        "the share of deterministic steps in which the limit is active (median over the cell's bounded runs). "
        "*Diverged by a collision*: the fraction of runs that diverged with two robots on exactly the same point while every "
        f"coordinate was still within the divergence bound (max |x_ij| <= {fmt(_bound(sens))}); a run that "
        "diverged by exceeding the bound is not counted, since beyond it the float spacing exceeds the robots' "
        "offsets and equal coordinates can be rounding.",
        "",
        "| alternative | gain set | controller | paper | ours: cost curve | ours: role | alternative: cost curve "
        "| alternative: role | crowded target | limited steps, % (median over runs) | median divergence step "
        "| diverged by a collision |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for alt in sens["alternatives"]:
        for row in alt["rows"]:
            mine = ours.get(row["gain_set"], {})
            for c in alt["controllers"]:
                cell, paper = row["cells"][c], row["paper"][c]
                base = mine.get(c)
                lines.append(
                    f"| {alt['label']} | {row['gain_set']} | {NAMES[c]} | {paper} "
                    f"| {_cell_text(base, paper) if base else 'n/a'} | {_role_text(base, paper) if base else 'n/a'} "
                    f"| {_cell_text(cell, paper)} | {_role_text(cell, paper)} "
                    f"| {fmt(cell['role_assignment']['fraction_crowded'], 2)} "
                    f"| {fmt_share(cell['median_saturation_fraction'])} | {fmt(cell['median_divergence_step'], 0)} "
                    f"| {fmt(cell['fraction_diverged_robots_coincide'], 2)} |")
    collisions = _collision_note(sens)
    lines += ([""] + [collisions] if collisions else []) + [""] + _longer_horizon_note(sens, results, config)
    return lines


def _longer_horizon_note(sens, results, config) -> list[str]:
    """An alternative that only lengthens K: Table 3 has its own K, so say what K does there."""
    t3 = results["table3"]
    mine = t3["runs1000"]
    lines = []
    for alt in sens["alternatives"]:
        if alt["iters"] == config.iters_role:
            continue
        plotted = str(config.iters_role)
        late = ", ".join(f"{NAMES[c]} {mine[c]['reached_after'][plotted]}" for c in CONTROLLERS)
        lines += [f"{alt['label']}: Table 3 already runs to K = {t3['iters']}. Runs that reached J <= "
                  f"{t3['threshold']:g} only after k = {plotted} (they would count as not converged at the paper's "
                  f"plotted horizon), of {mine['modified']['runs']} per controller: {late}. Table 3 under other "
                  "readings, parameters and guesses: its section (e).", ""]
    return lines


def _bound(sens):
    """The divergence bound the reading-sensitivity runs used (the engine's default when not recorded)."""
    from bcast.sim.config import DEFAULTS

    bounds = {row["cells"][c]["ran"].get("bound") for alt in sens["alternatives"] for row in alt["rows"]
              for c in alt["controllers"]}
    bounds.discard(None)
    return bounds.pop() if len(bounds) == 1 else DEFAULTS["bound"]


def _collision_note(sens) -> str | None:
    """Cells with diverged runs in which no position blew up: two robots on one point (from the numbers)."""
    found = [(alt, row, c) for alt in sens["alternatives"] for row in alt["rows"] for c in alt["controllers"]
             if c in CONTROLLER_SPECS and CONTROLLER_SPECS[c].limits_step
             and row["cells"][c]["fraction_diverged_robots_coincide"] > 0]
    if not found:
        return None
    cells = "; ".join(f"{alt['label']}, {row['gain_set']}, {NAMES[c]}: "
                      f"{fmt(row['cells'][c]['fraction_diverged_robots_coincide'], 2)} of the runs"
                      for alt, row, c in found)
    saturation = [row["cells"][c]["median_saturation_fraction"] for _, row, c in found]
    return (f"**Limited controller, diverged runs.** In {len(found)} {'cell' if len(found) == 1 else 'cells'} some "
            "runs of a controller with a limited step end 'diverged' with every coordinate still within the "
            f"divergence bound (max |x_ij| <= {fmt(_bound(sens))}) and two robots on exactly the same point "
            f"({cells}): J is infinite there through the overlap term lambda / prod ||x_i - x_j||, a collision "
            "rather than a blow-up. Likely reason: the limit is active in "
            f"{_span(saturation, write=fmt_share)} of the deterministic steps (median over the "
            f"{'cell' + chr(39) + 's' if len(found) == 1 else 'cells' + chr(39)} bounded runs), so "
            "with beta_ij = +-1 every element of d has the same size and a limited pair of steps moves each "
            "coordinate by +-e; robots that start on integer positions (Table 1) then stay on a lattice of spacing e, "
            "where two of them can land on the same point.")


def conditions_section(cond) -> list[str]:
    from bcast.theory.conditions import CONDITIONS

    names = CONDITIONS.names
    lines = [
        f"## Theorem 1's conditions {names[0]}-{names[-1]} (bcast.theory.conditions.CONDITIONS via "
        "bcast.paper_repro.experiments.conditions)",
        "",
        "Role-assignment task (overlap reading) for Table 1 and the Table 2 rows, consensus task for the consensus "
        "gains; Bernoulli ±1 perturbation. 'holds' only with a proof; sampled evidence alone gives 'unknown'.",
        "",
        "| gain set | task | gains | " + " | ".join(names) + " |",
        "| --- | --- | --- | " + " | ".join("---" for _ in names) + " |",
    ]
    for name, entry in cond.items():
        verdicts = " | ".join(_verdict_cell((entry["conditions"].get(key) or {}).get("verdict")) for key in CONDITIONS)
        lines.append(f"| {name} | {entry['task']} | {gains_text(entry['gains'])} | {verdicts} |")
    lines += ["", "Why (every verdict other than 'holds', once per distinct explanation):", ""]
    for key, names, detail, method in _grouped_details(cond, lambda verdict: verdict != "holds"):
        lines.append(f"- {key} for {', '.join(names)} ({method}): {detail}")
    lines.append("")
    return lines


def explain(verdict: dict) -> str:
    """A condition's or proof claim's detail; a bare '<verdict>: <names>' summary ('fails: ...',
    'unknown: ...') is replaced by the details of the sub-checks with that verdict."""
    detail = verdict.get("detail") or ""
    if verdict.get("verdict") in ("fails", "unknown") and detail.startswith(f"{verdict['verdict']}:"):
        named = [f"{sub['name']}: {sub['detail']}" for sub in verdict.get("checks") or []
                 if sub["verdict"] == verdict["verdict"]]
        if named:
            return "; ".join(named)
    return detail


def _grouped_details(cond, wanted):
    """[(condition, [gain-set names], detail, method)] for verdicts with wanted(verdict), grouped."""
    from bcast.theory.conditions import CONDITIONS

    groups = {}
    for name, entry in cond.items():
        for key in CONDITIONS:
            verdict = entry["conditions"].get(key)
            if verdict is not None and wanted(verdict["verdict"]):
                slot = (key, verdict["verdict"], explain(verdict), verdict.get("method", ""))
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
            lines.append(f"| {name} | {_verdict_cell(claim.get('verdict'))} | {_cell(explain(claim))} "
                         f"| {fixed} |")
        lines.append("")
    return lines


#: Likely reasons for figure disagreements; each only says what the evidence in this report supports.
FIGURE_REASONS = {
    "fig6": "the onset is a visual reading of the paper's plot; in ours the limit is active at nearly every "
            "deterministic step, so the robots approach with steps of fixed length e and settle late (see "
            "Table 2's role-assignment criterion).",
    "fig7": "the same as Table 2's cells graded by the cost curve (see Table 2 and its rule's sensitivity).",
    "fig9": "one run per controller; our single-run times spread with a std of {std} steps (Table 3, "
            "modified); ordered by our Table 3 means the controllers read {means_order}, which {means_verdict} "
            "the paper's Fig 9 order{means_how}.",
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
        evidence = "; ".join(f"for {label}: {explain(claim)}" for label, claim in cases)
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
                verdict, how = _order_comparison(means, FIG9["convergence_time"])
                words = {"agrees": "matches", "partly disagrees": "does not confirm",
                         "disagrees": "does not match"}[verdict]
                reason = (reason.replace("{means_order}", _order(means)).replace("{means_verdict}", words)
                          .replace("{means_how}", f" ({how})" if how else ""))
            items.append(f"{sentence_name}: {sentence}" + (f" Likely reason: {reason}" if reason else ""))
    groups = {}
    for row in results["table2"]:
        for c in CONTROLLERS:
            if not row["agrees"]["cost_curve"][c]:
                groups.setdefault((c, row["paper"][c], row["cells"][c]["cost_curve"]["verdict"]), []).append(row)
    for (c, paper, ours), rows in groups.items():
        cells = "; ".join(
            f"{gains_text(row['gains'])}: converge {fmt(row['cells'][c]['cost_curve']['fractions']['converge'], 2)}, "
            f"diverge {fmt(row['cells'][c]['cost_curve']['fractions']['diverge'], 2)}" for row in rows)
        items.append(f"Table 2, {NAMES[c]}, {len(rows)} of {len(results['table2'])} rows, graded by the cost curve: "
                     f"paper {paper}, ours {ours} ({rows[0]['runs']} runs each; {cells}). {_table2_reason(rows, c)}")
    items += report_table3.discrepancies(results)
    return items


def _table2_reason(rows, controller) -> str:
    cell = rows[0]["cells"][controller]
    ours, paper = cell["cost_curve"]["verdict"], rows[0]["paper"][controller]
    if controller == "modified" and ours == "no-convergence":
        by_factor = [row["cells"][controller]["cost_curve"]["converge_by_factor"] for row in rows]
        loose = max(by_factor[0], key=float)
        by_horizon = [row["cells"][controller]["cost_curve"]["converge_by_horizon"] for row in rows]
        early = min(by_horizon[0], key=int)
        return (f"Likely reason: the runs stay bounded but J is still moving over the last tenth of K by more than "
                f"the rule's factor; with a factor {loose}, {_span([f[loose] for f in by_factor], 2)} of the runs "
                f"converge, at K = {early} {_span([h[early] for h in by_horizon], 2)} (the rule's sensitivity table).")
    if paper == "diverge" and ours != "diverge":
        return ("Likely reason: with these gains the unlimited step a(k) Delta J / c(k) stays below the divergence "
                "bound within K.")
    if paper == "converge" and ours == "diverge":
        return "Likely reason: unknown; the saturation bounds each step, so this points at the gains or the reading."
    return "See the fractions: the outcome depends on the random draws."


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
    lines += table2_section(results, config)
    if "reading_sensitivity" in results:
        lines += reading_sensitivity_section(results, config)
    lines += report_table3.table3_section(results)
    lines += conditions_section(results["conditions"])
    lines += proofs_section(results["proofs"])
    lines += ["## Discrepancies with the paper", ""]
    lines += [f"{i}. {text}" for i, text in enumerate(items, start=1)] or ["None found."]
    lines.append("")
    return "\n".join(lines)


def _summary(results) -> list[str]:
    counts = table2_counts(results["table2"])
    t3 = results["table3"]["runs1000"]
    means = ", ".join(f"{NAMES[c]} {fmt(t3[c]['mean'])} (paper {TABLE3[c]['mean']})" for c in CONTROLLERS)
    imp = results["table3"]["improvement_modified_vs_standard"]
    radius = results["table2"][0]["radius"] if results["table2"] else None
    return [
        f"- Table 2: {counts['cost_curve']} of {counts['cells']} cells agree with the paper by its criterion, the "
        f"cost curve ('Evolution of cost function'); {counts['role_assignment']} of {counts['cells']} by the "
        f"role-assignment criterion (every target exactly one robot within r = {fmt(radius, 0)} at K).",
        f"- Table 3 mean convergence times over {results['table3']['runs_large']} runs, in steps (first k with "
        f"J <= {results['table3']['threshold']:g}): {means}.",
        f"- Modified vs standard mean convergence time on consensus: {_faster((imp['runs1000'] or {}).get('value'))} "
        f"(paper: {_faster(imp['paper'])}); Fieller's 95% interval for paired means "
        f"{_faster_ci((imp['runs1000'] or {}).get('ci95'))}; "
        f"{report_table3.shares_text(results['table3']['paired']['modified_vs_standard'])}.",
        *report_table3.summary_lines(results),
    ]
