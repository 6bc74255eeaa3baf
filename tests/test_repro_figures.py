"""Figures 4-9 read without the report: checked through matplotlib's objects, not pixels.

Every figure has a title naming the figure and a second line naming the run,
its seed and the readings; every axes has labels with units; there is a
legend; k axes have integer ticks; every text is at least figures.MIN_FONT
points at the saved size; the controllers' labels come from their specs and
their curves differ in line style or marker; the early divergence is inside a
panel of the first steps.
"""
import re

import numpy as np
import pytest
from matplotlib.text import Text

from bcast.paper_repro import experiments, figures
from bcast.paper_repro.config import ReproConfig
from bcast.paper_repro.paper_numbers import CONTROLLERS, TABLE1
from bcast.sim.controllers import CONTROLLERS as SPECS


@pytest.fixture(scope="module")
def built():
    config = ReproConfig.make(quick=True, seed=0)
    tasks = experiments.make_tasks()
    with np.errstate(all="ignore"):
        role = experiments.role_assignment_figures(config, tasks)
        consensus = experiments.consensus_figures(config, tasks)
    made = figures.make_figures(role, consensus, TABLE1["x0"], TABLE1["targets"], config.cost_rule)
    for fig in made.values():
        fig.canvas.draw()  # tick labels exist only once drawn
    return {"figures": made, "role": role, "consensus": consensus}


def _title(fig):
    return fig._suptitle.get_text() if fig._suptitle is not None else ""


def _legends(fig):
    return [*fig.legends, *(ax.get_legend() for ax in fig.axes if ax.get_legend() is not None)]


def _legend_texts(fig):
    return [text.get_text() for legend in _legends(fig) for text in legend.get_texts()]


def test_all_six_figures_are_built(built):
    assert list(built["figures"]) == [f"fig{i}" for i in range(4, 10)]


def test_every_figure_has_a_title_and_says_which_run_seed_and_reading(built):
    for name, fig in built["figures"].items():
        title, provenance = _title(fig).split("\n", 1)
        assert title.startswith(f"Fig {name[3:]}:")
        assert "reading" in provenance.lower()
        if name == "fig5":
            assert provenance.startswith("no run")
        else:
            seed = built["role" if name in ("fig4", "fig6", "fig7") else "consensus"]["seed"]
            assert f"run 0 of seed {seed}" in provenance


def test_every_axes_has_labels_with_units(built):
    for name, fig in built["figures"].items():
        for ax in fig.axes:
            for label in (ax.get_xlabel(), ax.get_ylabel()):
                assert re.search(r"\(.+\)", label), f"{name}: axis label {label!r} has no unit"


def test_every_figure_has_a_legend(built):
    for name, fig in built["figures"].items():
        assert _legends(fig) and all(legend.get_texts() for legend in _legends(fig)), name


def test_k_axes_have_integer_ticks(built):
    seen = 0
    for fig in built["figures"].values():
        for ax in fig.axes:
            if ax.get_xlabel() != figures.K_LABEL:
                continue
            lo, hi = sorted(ax.get_xlim())
            ticks = [t for t in ax.get_xticks() if lo <= t <= hi]
            assert ticks and all(float(t).is_integer() for t in ticks), ticks
            seen += 1
    assert seen >= 4  # figs 4, 7 (two panels) and 9


def test_every_text_is_at_least_the_minimum_size(built):
    for name, fig in built["figures"].items():
        texts = [t for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()]
        assert texts
        small = [(t.get_text(), t.get_fontsize()) for t in texts if t.get_fontsize() < figures.MIN_FONT]
        assert not small, f"{name}: {small[:3]}"
        assert fig.get_dpi() == figures.DPI  # saved at the figure's own size and dpi: points stay points


def test_cost_figures_name_the_controllers_by_their_spec_labels_in_distinct_styles(built):
    for name in ("fig7", "fig9"):
        fig = built["figures"][name]
        texts = _legend_texts(fig)
        for c in CONTROLLERS:
            assert any(text.startswith(SPECS[c].label) for text in texts), (name, c)
        styles = {}
        for ax in fig.axes:
            for line in ax.get_lines():
                label = line.get_label()
                controller = next((c for c in CONTROLLERS if label == SPECS[c].label), None)
                if controller:
                    styles.setdefault(controller, (line.get_linestyle(), line.get_marker()))
        assert len(set(styles.values())) == len(styles) == len(CONTROLLERS), styles


def test_the_early_divergence_is_inside_a_panel_of_the_first_steps(built):
    for name, controller in (("fig4", "standard"), ("fig7", "standard"), ("fig7", "cdrm")):
        step = built["role"]["controllers"][controller]["divergence_step"]
        assert step is not None and step <= 10
        ax = built["figures"][name].axes[0]
        lo, hi = ax.get_xlim()
        assert lo <= step <= hi <= 2 * figures.EARLY_STEPS
        assert any(f"diverged at k = {step}" in text for text in _legend_texts(built["figures"][name]))


def test_coinciding_curves_are_noted(built):
    for name in ("fig7", "fig9"):
        legends = _legends(built["figures"][name])
        titles = " ".join(legend.get_title().get_text() for legend in legends)
        assert f"{SPECS['standard'].label} and {SPECS['cdrm'].label}" in titles


def test_coincidence_finds_where_two_curves_part():
    a = np.array([1.0, 2.0, 3.0, 4.0, np.nan])
    assert figures.coincidence(a, a) is None
    assert figures.coincidence(a, a * np.array([1, 1, 1.001, 1.5, 1])) == 3
