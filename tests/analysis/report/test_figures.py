""":mod:`tsa_topp.analysis.report.figures`: readable at 100 % zoom, every headline planner shown, each
figure with its section. Drawn from the session's quick experiment (conftest.py)."""
from __future__ import annotations

import pytest

from tsa_topp.analysis.report.experiment import REFERENCE_PLANNER
from tsa_topp.analysis.report.figures import FIGURES, fig_distributions, fig_headline
from tsa_topp.analysis.report.sections import Section

pytestmark = pytest.mark.xdist_group("report")   # one worker builds the session's quick report once

MIN_PT = 9.0   # the least font size readable at 100 % zoom of an 800 x 500 px figure, written out here


def _texts(fig):
    """Every legend entry and tick label of ``fig`` (twin axes included), as (where, artist)."""
    out = []
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    for lg in legends:
        out += [("legend", t) for t in lg.get_texts()]
    for ax in fig.axes:
        out += [("tick", t) for t in ax.get_xticklabels() + ax.get_yticklabels() if t.get_text()]
        out += [("note", t) for t in ax.texts]
    return out


@pytest.mark.parametrize("spec", FIGURES, ids=lambda s: s.stem)
def test_every_legend_and_tick_label_is_readable(quick_experiment, spec):
    fig = spec.draw(quick_experiment)
    fig.canvas.draw()   # tick labels exist once drawn
    small = [(where, t.get_text(), t.get_fontsize()) for where, t in _texts(fig) if t.get_fontsize() < MIN_PT]
    assert small == []
    assert any(where == "legend" for where, _ in _texts(fig)) or spec.stem == "fig10_pair" and not quick_experiment.pair_tracks


def test_fig1_and_fig2_show_every_planner_of_the_headline(quick_experiment, results):
    i = results["reference"]["longest_index"]
    planned = [n for n in results["table_longest"] if "error" not in results["plans"][n][i]]
    assert "online" in planned
    labels = {t.get_text() for lg in [ax.get_legend() for ax in fig_headline(quick_experiment).axes] if lg
              for t in lg.get_texts()}
    for name in planned:
        assert (f"{name} (bang-bang)" if name == REFERENCE_PLANNER else name) in labels, name
    fig = fig_distributions(quick_experiment)
    compared = set(results["default_comparison"]["longest"])
    ticks = {t.get_text() for ax in fig.axes for t in ax.get_xticklabels()}
    for name in compared:
        assert ("bang-bang" if name == REFERENCE_PLANNER else name) in ticks, name
    assert "online" in compared


def test_each_figure_names_a_section():
    assert {f.section for f in FIGURES} <= set(Section)
    assert len({f.stem for f in FIGURES}) == len(FIGURES) == 10
