"""Figure details a reader relies on: titles and axis labels of the paper's figures, one
colour per agent, unambiguous disc labels, merged labels of coincident points, and growth
exponents fitted only on jobs that finished before their time limit."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from orderbench.generate import generate
from orderbench.plots.collision import plot_collision
from orderbench.plots.instance import agent_colours, plot_input_space, plot_workspace
from orderbench.plots.labels import merged_labels
from orderbench.plots.runtime_vs_n import plot_runtime_vs_n
from orderbench.solution import Solution
from orderbench.systems.collision import plan_collision_free_input


def test_paper_figures_have_titles_and_axis_labels(tmp_path, monkeypatch):
    from orderbench.plots import paper_figures

    saved: list[Figure] = []
    monkeypatch.setattr(Figure, "savefig", lambda self, *a, **k: saved.append(self))
    paper_figures.write_paper_figures(tmp_path)
    assert len(saved) == 7
    titles = [(f._suptitle.get_text() if f._suptitle else "") + " " +
              " ".join(ax.get_title() for ax in f.axes) for f in saved]
    for k, title in enumerate(titles, start=1):
        assert f"Fig. {k}" in title, (k, title)
    for fig in saved[:2]:  # Figs. 1-2 draw workspace paths: their axes say so
        assert all(ax.get_xlabel() and ax.get_ylabel() for ax in fig.axes)
    fig7 = " ".join(ax.get_title() for ax in saved[6].axes)
    assert "agents 0 and" in fig7 and "drawn as" not in fig7
    labels = {t.get_text() for t in saved[6].axes[0].texts}
    assert "0" in labels and "1" not in labels  # the agents keep their numbers


def test_every_agent_but_0_has_its_own_colour():
    colours = agent_colours(9)
    assert colours[0] == "tab:red" and len(set(colours)) == 9
    inst = generate("uniform", 6, seed=0)
    ax = plot_workspace(inst, Figure().subplots())
    assert len({t.get_color() for t in ax.texts}) == 6


def test_collision_disc_labels_name_both_agents():
    inst = generate("uniform", 4, seed=1)
    result = plan_collision_free_input(inst, 0.01, [0.0, 0.0], [0.1, 0.1])
    fig = Figure()
    _, space = plot_collision(result, (fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)))
    texts = {t.get_text() for t in space.texts}
    assert "(1,3)" in texts and "13" not in texts


def test_labels_of_nearly_coincident_points_are_merged():
    points = np.array([[0.0, 0.0], [10.0, 0.0], [10.0001, 0.0], [5.0, 5.0]])
    placed = merged_labels(points, ["1", "2", "3", "4"])
    assert [p.text for p in placed] == ["1", "2; 3", "4"]
    assert (placed[1].x, placed[1].y) == (10.0, 0.0)
    inst = generate("near-parallel", 8, seed=3)
    ax = plot_input_space(inst, Figure().subplots(),
                          solution=Solution.from_order(list(range(1, 8))))
    step_labels = [t.get_text() for t in ax.texts if "->" in t.get_text()]
    # Every step is named exactly once, in however many labels the clusters need.
    assert sorted(s for text in step_labels for s in text.split("; ")) == sorted(
        f"{k}: 0->{k}" for k in range(1, 8))


def test_growth_exponent_is_fitted_only_on_jobs_that_finished_before_the_limit():
    rows = []
    for n in (10, 20, 40):
        rows.append({"solver": "exact", "n": n, "status": "optimal", "wall_s": 1e-4 * n ** 2,
                     "time_limit_s": 10.0})
        # An anytime solver that always runs to its limit: nothing to fit.
        rows.append({"solver": "anytime", "n": n, "status": "feasible", "wall_s": 9.98,
                     "time_limit_s": 10.0})
    # One exact job at n = 80 stopped by the limit must not bend the exponent.
    rows.append({"solver": "exact", "n": 80, "status": "feasible", "wall_s": 10.0,
                 "time_limit_s": 10.0})
    ax = plot_runtime_vs_n(pd.DataFrame(rows), Figure().subplots())
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "anytime (stopped by the time limit: no fit)" in legend
    assert "exact (t ∝ n^2.00)" in legend
