"""The one analysis step: analyse() on hand-made frames, and who may load a store."""

from __future__ import annotations

import ast
import dataclasses
import json
import math
from pathlib import Path

import pandas as pd
import pytest
from report_helpers import write_store

import orderbench
from orderbench.cli import main
from orderbench.report.analysis import Analysis, analyse
from orderbench.report.load import ResultsData, frame_from_records
from orderbench.report.references import KEY, reference_table
from orderbench.solution import Status

P = "no-propagation"
PACKAGE = Path(orderbench.__file__).parent


def job(instance, solver, status, cost, *, bound=None, seed=0, options="{}", limit=10.0):
    return {"instance": instance, "instance_sha256": f"sha-{instance}", "n": 5, "problem": P,
            "solver": solver, "options": options, "seed": seed, "status": status, "cost": cost,
            "bound": bound, "wall_s": 1.0, "time_limit_s": limit, "message": ""}


def results(rows, references=None, skips=None, runs=None) -> ResultsData:
    """A ResultsData as load_results gives it, from job rows and {instance: reference block}."""
    instances = pd.DataFrame(
        [{"sha256": f"sha-{name}", "name": name, "n": 5, "path": f"{name}.json",
          "reference": json.dumps(ref)} for name, ref in (references or {}).items()],
        columns=["sha256", "name", "n", "path", "reference"])
    skips = skips if skips is not None else pd.DataFrame(
        columns=["instance", "instance_sha256", "n", "problem", "solver", "reason", "run_id"])
    return ResultsData(frame_from_records(rows), instances, skips,
                       runs if runs is not None else pd.DataFrame())


@pytest.fixture
def hand_analysis() -> Analysis:
    """Instance a: exact proves 4, heur finds 5 (and, with options, 4.4).  Instance b: only a
    file value 8 (bound 7.5) and heur's 8.8.  Instance c: a lying bound 6 above heur's 5."""
    rows = [job("a", "exact", "optimal", 4.0, bound=4.0),
            job("a", "heur", "feasible", 5.0),
            job("a", "heur", "feasible", 4.4, options='{"restarts": 3}'),
            job("b", "heur", "feasible", 8.8),
            job("b", "exact", "timeout", None, bound=7.0),
            job("c", "liar", "optimal", 6.0, bound=6.0),
            job("c", "heur", "feasible", 5.0)]
    return analyse(results(rows, {"b": {P: {"value": 8.0, "bound": 7.5, "source": "hand"}}}))


def test_references_are_the_best_of_files_and_jobs(hand_analysis):
    """best_known = least cost or file value, best_bound = largest trusted bound, and sources."""
    refs = hand_analysis.references.set_index("instance")
    assert refs.loc["a", ["best_known", "best_known_source", "best_bound", "best_bound_source"]
                    ].tolist() == [4.0, "exact (seed 0)", 4.0, "exact (seed 0)"]
    assert refs.loc["b", ["best_known", "best_known_source", "best_bound", "best_bound_source"]
                    ].tolist() == [8.0, "instance file (hand)", 7.5, "instance file (hand)"]
    assert refs.loc["c", ["best_known", "best_bound"]].tolist() == [5.0, 6.0]
    assert bool(refs.loc["a", "proven_optimal"]) and not bool(refs.loc["b", "proven_optimal"])
    assert list(hand_analysis.references.columns[:3]) == KEY


def test_jobs_carry_their_case_reference_and_gap(hand_analysis):
    """Every job, in store order, with best_known, best_bound and gap = cost / best_known - 1."""
    jobs = hand_analysis.jobs
    assert len(jobs) == 7 and jobs["solver"].tolist()[:3] == ["exact", "heur", "heur"]
    assert jobs["gap"].tolist()[:4] == pytest.approx([0.0, 0.25, 0.1, 0.1])
    assert math.isnan(jobs["gap"].iloc[4])  # the timeout has no cost
    assert jobs["best_bound"].tolist()[3:5] == [7.5, 7.5]


def test_labelled_jobs_name_each_configuration(hand_analysis):
    """labelled_jobs: options become part of the solver name; jobs keeps the registered name."""
    assert hand_analysis.labelled_jobs["solver"].tolist()[:3] == ["exact", "heur",
                                                                  "heur{restarts=3}"]
    assert hand_analysis.labelled_jobs["gap"].tolist() == pytest.approx(
        hand_analysis.jobs["gap"].tolist(), nan_ok=True)


def test_bugs_are_flagged_once(hand_analysis):
    """heur's verified 5 under liar's bound 6 is the one violation; no file value conflicts."""
    flags = hand_analysis.bound_violations
    assert flags[["instance", "solver", "cost", "best_bound", "best_bound_source"]
                 ].values.tolist() == [["c", "heur", 5.0, 6.0, "liar (seed 0)"]]
    assert hand_analysis.reference_conflicts.empty
    assert hand_analysis.has_bugs


def test_a_file_value_below_a_proven_bound_is_a_conflict():
    """A file's best known 0.5 under a proven optimum 1: a conflict, and a bug."""
    analysis = analyse(results([job("c", "exact", "optimal", 1.0, bound=1.0)],
                               {"c": {P: {"value": 0.5, "source": "typo"}}}))
    assert analysis.reference_conflicts[["instance", "best_known", "best_bound"]
                                        ].values.tolist() == [["c", 0.5, 1.0]]
    assert analysis.bound_violations.empty and analysis.has_bugs


def test_a_consistent_store_has_no_bugs():
    """Costs at or above every bound: no flags."""
    analysis = analyse(results([job("a", "exact", "optimal", 4.0, bound=4.0),
                                job("a", "heur", "feasible", 4.0)]))
    assert not analysis.has_bugs


def test_skips_and_runs_pass_through_unchanged():
    """The store's skips and runs reach the report through the analysis, as loaded."""
    skips = pd.DataFrame([{"instance": "a", "instance_sha256": "sha-a", "n": 5, "problem": P,
                           "solver": "exact", "reason": "n above max_n", "run_id": 1}])
    runs = pd.DataFrame([{"run_id": 1, "started_at": 0.0, "schedule_seed": 3, "metadata": {}}])
    analysis = analyse(results([job("a", "heur", "feasible", 4.0)], skips=skips, runs=runs))
    assert analysis.skips is skips and analysis.runs is runs


def test_analysis_is_frozen(hand_analysis):
    """An Analysis cannot be re-pointed after it is made."""
    with pytest.raises(dataclasses.FrozenInstanceError):
        hand_analysis.jobs = hand_analysis.jobs.head(0)


@pytest.mark.parametrize("status", list(Status))
def test_what_a_job_contributes_follows_its_status(status):
    """A cost counts iff Status.has_solution, a bound iff bound_is_trusted, infeasible proves it."""
    refs = reference_table(frame_from_records([job("a", "s", status.value, 3.0, bound=2.0)]))
    row = refs.iloc[0]
    assert bool(row["best_known"] == 3.0) == status.has_solution
    assert bool(row["best_bound"] == 2.0) == status.bound_is_trusted
    assert bool(row["proven_infeasible"]) == (status is Status.INFEASIBLE)


def test_a_file_block_without_numbers_names_its_case_and_no_source():
    """An infeasibility reference (value and bound null) lists the case without claiming a value."""
    block = {"value": None, "bound": None, "status": "infeasible", "source": "exact-dp"}
    analysis = analyse(results([job("a", "heur", "feasible", 2.0)], {"z": {P: block}}))
    z = analysis.references.set_index("instance").loc["z"]
    assert math.isnan(z["best_known"]) and pd.isna(z["best_known_source"])
    assert math.isnan(z["best_bound"]) and pd.isna(z["best_bound_source"])


def _runtime_imports(path: Path) -> set[str]:
    """Modules a file imports when it runs (imports under ``if TYPE_CHECKING:`` left out)."""
    names: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(path.read_text(), filename=str(path)))
    return names


ANALYSIS_READERS = ["report/analysis.py", "report/references.py", "report/report.py",
                    "report/export.py", "report/tables.py", "report/profiles.py",
                    "plots/benchmark_figures.py", "plots/gap_vs_n.py", "plots/runtime_vs_n.py",
                    "plots/profiles.py"]


@pytest.mark.parametrize("module", ANALYSIS_READERS)
def test_analysis_and_its_readers_never_load_a_store(module):
    """Only report/load.py reads the store; the analysis and all drawn from it take frames."""
    imports = _runtime_imports(PACKAGE / module)
    forbidden = {"orderbench.report.load", "orderbench.harness.store", "sqlite3"}
    assert not imports & forbidden, f"{module} imports {sorted(imports & forbidden)}"
    assert not any(name.startswith("orderbench.harness.reference") for name in imports)


@pytest.mark.parametrize("argv", [["report"], ["export"], ["plot"]])
def test_each_command_analyses_the_store_once(argv, tmp_path, monkeypatch, capsys):
    """report, export and plot: load, analyse once, and pass the analysis on."""
    import orderbench.report as report_package

    calls = []
    original = report_package.analyse

    def counting(data):
        calls.append(data)
        return original(data)

    monkeypatch.setattr(report_package, "analyse", counting)
    store = write_store(tmp_path / "results")
    assert main([*argv, "--results", str(store)]) == 0
    assert len(calls) == 1
