"""Selecting part of a store, the per-instance spread, profiles over common cases, and the
comparison with a baseline store (``report --baseline``)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from report_helpers import entry, outcome, write_store
from scipy import stats

from orderbench.cli import main
from orderbench.errors import ParameterError
from orderbench.harness.store import ResultStore
from orderbench.report import analyse, build_report, load_results, render
from orderbench.report.comparison import compare, wilcoxon_p_value
from orderbench.report.formatting import format_duration
from orderbench.report.profiles import common_cases, performance_profile, profile_at
from orderbench.report.selection import Selection, select


def two_run_store(results: Path, heur_costs: dict[str, float] | None = None) -> Path:
    """Run 1: heur and exact on inst-a / inst-b; run 2: heur alone on other-c (a second
    set in the same store, as the README's first session used to make)."""
    costs = {"inst-a": 5.0, "inst-b": 8.8, "other-c": 3.0, **(heur_costs or {})}
    a, b, c = entry("inst-a", 5, 0), entry("inst-b", 6, 1), entry("other-c", 5, 2)
    with ResultStore(results) as store:
        run = store.start_run("run 1", 1, {"settings": {}})
        store.add_instances([a, b])
        for o in (outcome(a, "exact", "optimal", 4.0, 0.5, bound=4.0),
                  outcome(b, "exact", "optimal", 8.0, 0.6, bound=8.0),
                  outcome(a, "heur", "feasible", costs["inst-a"], 0.01),
                  outcome(b, "heur", "feasible", costs["inst-b"], 0.02)):
            store.add_outcome(run, o)
        store.finish_run(run, {})
        run2 = store.start_run("run 2", 2, {"settings": {}})
        store.add_instances([c])
        store.add_outcome(run2, outcome(c, "heur", "feasible", costs["other-c"], 0.01))
        store.finish_run(run2, {})
    return results


def test_selection_by_run_instances_problem_and_solver(tmp_path):
    """Each filter keeps only its jobs; the runs kept are those of the jobs kept."""
    results = load_results(two_run_store(tmp_path / "r"))
    assert sorted(select(results, Selection(runs=(2,))).jobs["instance"]) == ["other-c"]
    by_glob = select(results, Selection(instances=("inst-*",)))
    assert sorted(set(by_glob.jobs["instance"])) == ["inst-a", "inst-b"]
    assert list(by_glob.runs["run_id"]) == [1]
    # The path as given to run ("inst-a.json" in the helper) matches too.
    assert set(select(results, Selection(instances=("*-a.json",))).jobs["instance"]) == {"inst-a"}
    assert set(select(results, Selection(solvers=("ex*",))).jobs["solver"]) == {"exact"}
    assert len(select(results, Selection(problems=("no-propagation",))).jobs) == 5


def test_empty_selection_is_an_error_naming_what_the_store_holds(tmp_path):
    results = load_results(two_run_store(tmp_path / "r"))
    with pytest.raises(ParameterError,
                       match="no stored job matches solver nosuch.*solvers exact, heur"):
        select(results, Selection(solvers=("nosuch",)))


def test_references_and_wins_are_computed_over_the_selection(tmp_path):
    """Without exact in the selection, heur's own cost is the best known: gap 0, wins 2."""
    results = select(load_results(two_run_store(tmp_path / "r")),
                     Selection(runs=(1,), solvers=("heur",)))
    report = build_report(analyse(results))
    row = report.summary.set_index("solver").loc["heur"]
    assert (row["jobs"], row["wins"], row["mean_gap_pct"]) == (2, 2, 0.0)


def test_profiles_compare_only_the_cases_every_solver_ran(tmp_path):
    """other-c was run by heur alone: it is left out, so exact reaches 1 (not 2/3)."""
    jobs = analyse(load_results(two_run_store(tmp_path / "r"))).labelled_jobs
    assert common_cases(jobs, "cost") == 2
    profile = performance_profile(jobs, "cost")
    assert profile_at(profile, "exact", 1.0) == 1.0
    assert profile_at(profile, "heur", 1.3) == 1.0


def test_per_instance_table_shows_the_spread_across_seeds(tmp_path):
    """Three seeds of heur on one instance: min, median and max of the verified cost."""
    a = entry("inst-a", 5, 0)
    with ResultStore(tmp_path / "r") as store:
        run = store.start_run("seeds", 1, {"settings": {}})
        store.add_instances([a])
        for seed, cost in enumerate((5.0, 4.5, 6.0)):
            o = outcome(a, "heur", "feasible", cost, 0.01 * (seed + 1))
            o = dataclasses.replace(o, job=dataclasses.replace(o.job, seed=seed))
            store.add_outcome(run, o)
        store.finish_run(run, {})
    table = build_report(analyse(load_results(tmp_path / "r"))).per_instance
    row = table.iloc[0]
    assert (row["jobs"], row["cost_min"], row["cost_median"], row["cost_max"]) == (3, 4.5, 5.0, 6.0)
    assert row["median_runtime_s"] == pytest.approx(0.02)


def test_durations_are_written_with_their_unit():
    assert [format_duration(v) for v in (8.4e-05, 0.0123, 2.514, 125.0, math.nan)] == [
        "84 µs", "12.3 ms", "2.51 s", "125 s", "-"]


def test_wilcoxon_p_value_is_scipys_two_sided_test_without_ties():
    ours = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0])
    base = ours + np.array([0.5, 0.7, -0.1, 1.1, 0.9, 1.3, 0.0])
    expected = stats.wilcoxon((ours - base)[:-1], alternative="two-sided").pvalue
    assert wilcoxon_p_value(ours, base) == pytest.approx(expected)
    assert math.isnan(wilcoxon_p_value(ours, ours))


def test_comparison_with_a_baseline_counts_better_worse_and_tie(tmp_path):
    """heur improves on inst-a, worsens on inst-b, ties on other-c; exact ties everywhere."""
    ours = analyse(load_results(two_run_store(tmp_path / "new", {"inst-a": 4.5, "inst-b": 9.0})))
    base = analyse(load_results(two_run_store(tmp_path / "old")))
    comparison = compare(ours, base, "old")
    verdicts = comparison.cases.set_index(["solver", "instance"])["verdict"]
    assert verdicts[("heur", "inst-a")] == "better"
    assert verdicts[("heur", "inst-b")] == "worse"
    assert verdicts[("heur", "other-c")] == "tie"
    summary = comparison.summary.set_index("solver")
    assert tuple(summary.loc["heur", ["cases", "better", "worse", "tie"]]) == (3, 1, 1, 1)
    assert summary.loc["heur", "p_value"] == pytest.approx(
        stats.wilcoxon([4.5 - 5.0, 9.0 - 8.8]).pvalue)
    assert math.isnan(summary.loc["exact", "p_value"])
    text = render(build_report(ours, comparison=comparison), "md")
    assert "## Against the baseline old" in text and "Wilcoxon p" in text


def test_cli_report_selection_baseline_and_stdout_only_data(tmp_path, capsys):
    """`report --solver heur --baseline OLD --format latex`: LaTeX alone on stdout."""
    new = two_run_store(tmp_path / "new", {"inst-a": 4.5})
    old = two_run_store(tmp_path / "old")
    assert main(["report", "--results", str(new), "--solver", "heur", "--baseline", str(old),
                 "--format", "latex"]) == 0
    captured = capsys.readouterr()
    assert captured.out.startswith("% orderbench report")
    assert "report written to" not in captured.out and "report written to" in captured.err
    assert "exact" not in captured.out.split("Selection")[1]
    assert "Selection: solver heur" in captured.out
    assert main(["report", "--results", str(new), "--solver", "nosuch"]) == 2
    assert "no stored job matches solver nosuch" in capsys.readouterr().err


def test_cli_export_and_plot_take_the_selection(tmp_path, capsys):
    store = two_run_store(tmp_path / "r")
    assert main(["export", "--results", str(store), "--run", "2", "--format", "csv",
                 "-o", str(tmp_path / "out")]) == 0
    assert list(pd.read_csv(tmp_path / "out" / "jobs.csv")["instance"]) == ["other-c"]
    assert main(["plot", "--results", str(store), "--instances", "inst-*", "--problem", "A",
                 "--output", str(tmp_path / "figs")]) == 0
    assert (tmp_path / "figs" / "profile_cost_no-propagation.png").is_file()


def test_csv_report_includes_the_per_instance_table(tmp_path, capsys):
    store = write_store(tmp_path / "r")
    assert main(["report", "--results", str(store), "--format", "csv"]) == 0
    table = pd.read_csv(store / "report_per_instance.csv")
    assert list(table["instance"]) == ["inst-a", "inst-a", "inst-b"]
