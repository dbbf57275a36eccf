"""Figures: growth-exponent fit, performance profile drawing, the solution figure command."""

from __future__ import annotations

import json

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from orderbench.brute_force import brute_force
from orderbench.cli import main
from orderbench.generate import generate
from orderbench.instance_io import write_instance
from orderbench.plots.runtime_vs_n import fit_growth_exponent
from orderbench.plots.solution import solution_figure


def test_growth_exponent_of_a_power_law_is_recovered():
    """t = 0.01 n^3 gives exponent 3 and coefficient 0.01."""
    n = np.array([4, 6, 8, 12, 16])
    fit = fit_growth_exponent(n, 0.01 * n ** 3.0)
    assert fit.exponent == pytest.approx(3.0) and fit.coefficient == pytest.approx(0.01)
    assert fit_growth_exponent(np.array([5, 5]), np.array([1.0, 2.0])) is None


def test_solution_figure_has_both_panels_and_every_meeting():
    """Left panel: origin + n-1 meeting points; right: one path per agent and n-1 stars."""
    inst = generate("paper", 4)
    opt = brute_force(inst, "propagation")
    fig = solution_figure(inst, "propagation", opt.solution.to_list())
    left, right = fig.axes
    labels = [t.get_text() for t in left.texts]
    assert labels == [f"{k}: {i}→{j}" for k, (i, j) in enumerate(opt.solution.meetings, 1)]
    stars = [line for line in right.lines if line.get_marker() == "*"]
    assert len(stars) == inst.n - 1
    assert f"{opt.cost:.6g}" in fig._suptitle.get_text()


@pytest.fixture
def paper_files(tmp_path):
    inst = generate("paper", 4)
    write_instance(inst, tmp_path / "paper.json")
    opt = brute_force(inst, "no-propagation")
    (tmp_path / "result.json").write_text(json.dumps(
        {"instance": inst.name, "problem": "no-propagation", "meetings": opt.solution.to_list()}))
    return tmp_path


def test_plot_solution_command_writes_the_image(paper_files, capsys):
    """`orderbench plot-solution INSTANCE RESULT.json` writes RESULT.png by default."""
    status = main(["plot-solution", str(paper_files / "paper.json"), str(paper_files / "result.json")])
    assert status == 0
    out = paper_files / "result.png"
    assert out.is_file() and out.stat().st_size > 10000
    assert capsys.readouterr().out.strip() == str(out)


def test_plot_solution_refuses_an_invalid_solution(paper_files, capsys):
    """An invalid solution is one error line naming the broken rule, exit status 1."""
    (paper_files / "bad.json").write_text(json.dumps(
        {"problem": "no-propagation", "meetings": [[0, 1], [0, 1], [0, 2]]}))
    status = main(["plot-solution", str(paper_files / "paper.json"), str(paper_files / "bad.json")])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 1 and len(err) == 1 and "duplicate-informee" in err[0]


def test_plot_solution_needs_a_problem_for_a_bare_list(paper_files, capsys):
    """A bare list of meetings has no problem: the error names the field."""
    (paper_files / "bare.json").write_text("[[0, 1], [0, 2], [0, 3]]")
    status = main(["plot-solution", str(paper_files / "paper.json"), str(paper_files / "bare.json")])
    assert status == 2 and "'problem'" in capsys.readouterr().err
    status = main(["plot-solution", str(paper_files / "paper.json"), str(paper_files / "bare.json"),
                   "--problem", "propagation", "--out", str(paper_files / "b.png")])
    assert status == 0 and (paper_files / "b.png").is_file()


def test_solution_figure_titles_fit_inside_the_figure():
    """Both panel titles lie within the figure (the right one used to be cut off)."""
    inst = generate("uniform", 5, seed=0)
    opt = brute_force(inst, "propagation")
    fig = solution_figure(inst, "propagation", opt.solution.to_list())
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    width = fig.bbox.width
    for ax in fig.axes:
        box = ax.title.get_window_extent(renderer)
        assert box.x0 >= 0 and box.x1 <= width, ax.title.get_text()
    assert fig.axes[0].get_legend() is not None  # the markers of the input panel are named


def test_gap_vs_n_ticks_are_the_sizes_run():
    """The n axis of gap vs n is ticked at the integer sizes, not at 4.2, 4.4, ..."""
    import pandas as pd
    from matplotlib.figure import Figure

    from orderbench.plots.gap_vs_n import plot_gap_vs_n

    jobs = pd.DataFrame({"solver": ["a", "a", "b", "b"], "n": [4, 5, 4, 5],
                         "gap": [0.0, 0.1, 0.05, 0.0]})
    ax = Figure().subplots()
    plot_gap_vs_n(jobs, ax)
    assert list(ax.get_xticks()) == [4, 5]


def test_profile_names_a_solver_that_solved_nothing():
    """A solver that failed on every case is drawn at 0 and named, not silently left out."""
    import warnings

    import pandas as pd
    from matplotlib.figure import Figure

    from orderbench.plots.profiles import plot_performance_profile
    from orderbench.report.load import frame_from_records
    from orderbench.report.profiles import performance_profile

    jobs = frame_from_records([
        {"instance": "a", "problem": "propagation", "solver": "good", "status": "optimal",
         "cost": 1.0, "wall_s": 0.5, "time_limit_s": 1.0},
        {"instance": "a", "problem": "propagation", "solver": "bad", "status": "error",
         "cost": None, "wall_s": 0.1, "time_limit_s": 1.0},
    ])
    profile = performance_profile(jobs, "runtime")
    assert set(profile["solver"]) == {"good"}  # the table has no row for "bad" ...
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # ... and an all-failed run draws without warnings
        ax = plot_performance_profile(profile, Figure().subplots(), solvers=["bad", "good"])
        plot_performance_profile(pd.DataFrame(columns=profile.columns), Figure().subplots(),
                                 solvers=["bad"])
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["bad (solved none)", "good"]
    bad = next(line for line in ax.lines if line.get_label() == "bad (solved none)")
    assert set(bad.get_ydata()) == {0.0}
    assert ax.get_ylim()[0] < 0.0  # the line at 0 is not hidden under the axis


def test_plot_command_profiles_list_every_solver(tmp_path, monkeypatch, capsys):
    """orderbench plot passes the run's solvers, so a failing one appears in the profile."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from report_helpers import write_store

    from orderbench.plots import benchmark_figures

    seen = []
    original = benchmark_figures.plot_performance_profile

    def spy(profile, ax, **kw):
        seen.append(sorted(kw.get("solvers") or []))
        return original(profile, ax, **kw)

    monkeypatch.setattr(benchmark_figures, "plot_performance_profile", spy)
    assert main(["plot", "--results", str(write_store(tmp_path / "r"))]) == 0
    assert seen and all(s == ["exact", "heur"] for s in seen)


def test_runtime_vs_n_axis_says_fast_jobs_sit_at_the_floor():
    """Sub-millisecond runtimes are drawn at the 1 ms floor, and the y label says so."""
    import pandas as pd
    from matplotlib.figure import Figure

    from orderbench.plots.runtime_vs_n import FIT_FLOOR_S, plot_runtime_vs_n

    jobs = pd.DataFrame({"solver": ["g", "g"], "n": [4, 8], "status": ["feasible"] * 2,
                         "wall_s": [5e-5, 8e-5]})
    ax = plot_runtime_vs_n(jobs, Figure().subplots())
    assert set(ax.lines[0].get_ydata()) == {FIT_FLOOR_S}
    assert "floor 1 ms" in ax.get_ylabel()


def test_empty_profile_says_there_is_nothing_to_rank():
    """No case with a value (all infeasible or all failed): a note, no '(solved none)' lines."""
    import pandas as pd
    from matplotlib.figure import Figure

    from orderbench.plots.profiles import plot_performance_profile

    empty = pd.DataFrame(columns=["problem", "solver", "tau", "fraction"])
    ax = plot_performance_profile(empty, Figure().subplots(), measure="cost", solvers=["a", "b"])
    assert not ax.lines and ax.get_legend() is None
    assert [t.get_text() for t in ax.texts] == ["nothing to rank: no solver has a cost on any case"]
