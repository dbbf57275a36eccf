"""Report figures on a small hand-made table match hand computation."""

from __future__ import annotations

import json
import math

import pandas as pd
import pytest

from orderbench.report.load import frame_from_records
from orderbench.report.profiles import performance_profile, performance_ratios, profile_at
from orderbench.report.references import bound_violations, reference_table, with_references
from orderbench.report.tables import (
    by_size_table,
    shifted_geometric_mean,
    summary_table,
    win_counts,
)

P = "no-propagation"


def job(instance, solver, status, cost, wall_s, *, n=5, bound=None, limit=10.0, seed=0,
        problem=P):
    return {"instance": instance, "instance_sha256": f"sha-{instance}", "n": n, "problem": problem,
            "solver": solver, "status": status, "cost": cost, "bound": bound, "wall_s": wall_s,
            "time_limit_s": limit, "seed": seed}


@pytest.fixture
def hand_jobs() -> pd.DataFrame:
    """Two solvers on three instances; instance c has a file reference value of 10."""
    return frame_from_records([
        job("a", "A", "optimal", 4.0, 0.5, bound=4.0),
        job("a", "B", "feasible", 5.0, 2.0),
        job("b", "A", "optimal", 2.0, 2.0, bound=2.0, n=6),
        job("b", "B", "feasible", 2.0, 2.0, n=6),
        job("c", "A", "timeout", None, 10.0, n=6),
        job("c", "B", "feasible", 11.0, 4.0, n=6),
    ])


@pytest.fixture
def hand_instances() -> pd.DataFrame:
    ref = {P: {"value": 10.0, "bound": 9.5, "source": "hand"}}
    return pd.DataFrame([{"sha256": "sha-c", "name": "c", "n": 6, "path": "c.json",
                          "reference": json.dumps(ref)}])


def test_shifted_geometric_mean_by_hand():
    """sgm of [0.5, 2, 10] with shift 1 is (1.5 * 3 * 11)^(1/3) - 1."""
    assert shifted_geometric_mean([0.5, 2.0, 10.0]) == pytest.approx(49.5 ** (1 / 3) - 1, rel=1e-12)
    assert math.isnan(shifted_geometric_mean([]))


def test_references_take_the_best_of_files_and_runs(hand_jobs, hand_instances):
    """best_known = min of costs and file values; best_bound = max of bounds."""
    refs = reference_table(hand_jobs, hand_instances).set_index("instance")
    assert refs.loc["a", "best_known"] == 4.0 and refs.loc["a", "best_bound"] == 4.0
    assert bool(refs.loc["a", "proven_optimal"])
    assert refs.loc["c", "best_known"] == 10.0 and refs.loc["c", "best_bound"] == 9.5
    assert refs.loc["c", "best_known_source"] == "instance file (hand)"
    assert not bool(refs.loc["c", "proven_optimal"])


def test_gaps_by_hand(hand_jobs, hand_instances):
    """gap = cost / best_known - 1: B has 0.25 on a, 0 on b, 0.1 on c (file value 10)."""
    jobs = with_references(hand_jobs, reference_table(hand_jobs, hand_instances))
    gaps = {(r.instance, r.solver): r.gap for r in jobs.itertuples()}
    assert gaps[("a", "B")] == pytest.approx(0.25)
    assert gaps[("b", "B")] == 0.0
    assert gaps[("c", "B")] == pytest.approx(0.1)
    assert math.isnan(gaps[("c", "A")])


def test_summary_table_by_hand(hand_jobs, hand_instances):
    """Counts, gaps, sgm (timeout charged at its limit) and wins of each solver."""
    jobs = with_references(hand_jobs, reference_table(hand_jobs, hand_instances))
    s = summary_table(jobs).set_index("solver")
    assert s.loc["A", ["jobs", "solved", "proven", "timeout"]].tolist() == [3, 2, 2, 1]
    assert s.loc["B", ["jobs", "solved", "proven", "timeout"]].tolist() == [3, 3, 0, 0]
    assert s.loc["A", "sgm_runtime_s"] == pytest.approx((1.5 * 3 * 11) ** (1 / 3) - 1)
    assert s.loc["B", "sgm_runtime_s"] == pytest.approx((3 * 3 * 5) ** (1 / 3) - 1)
    assert s.loc["A", "mean_gap_pct"] == 0.0
    assert s.loc["B", "mean_gap_pct"] == pytest.approx(100 * (0.25 + 0 + 0.1) / 3)
    assert s.loc["B", "max_gap_pct"] == pytest.approx(25.0)
    # a: A cheaper; b: tie in cost and runtime -> name order (A); c: only B has a cost.
    assert s.loc["A", "wins"] == 2 and s.loc["B", "wins"] == 1


def test_wins_tie_goes_to_the_faster_solver():
    """Equal costs: the lower runtime wins."""
    jobs = frame_from_records([job("x", "slow", "optimal", 3.0, 5.0),
                               job("x", "fast", "feasible", 3.0 * (1 + 1e-9), 0.1)])
    assert win_counts(jobs).to_dict() == {(P, "fast"): 1}


def test_by_size_table_splits_per_n(hand_jobs, hand_instances):
    """One row per (problem, solver, n) with that size's jobs only."""
    jobs = with_references(hand_jobs, reference_table(hand_jobs, hand_instances))
    t = by_size_table(jobs)
    b6 = t[(t.solver == "B") & (t.n == 6)].iloc[0]
    assert (b6.jobs, b6.solved) == (2, 2)
    assert b6.mean_gap_pct == pytest.approx(5.0)


def test_runtime_performance_profile_points_by_hand(hand_jobs):
    """Ratios A = [1, 1, inf], B = [4, 1, 1] -> rho_A(1) = 2/3, rho_B(1) = 2/3, rho_B(4) = 1."""
    r = performance_ratios(hand_jobs, "runtime")
    assert r["A"].tolist() == [1.0, 1.0, math.inf]
    assert r["B"].tolist() == [4.0, 1.0, 1.0]
    prof = performance_profile(hand_jobs, "runtime")
    a = prof[prof.solver == "A"][["tau", "fraction"]].values.tolist()
    b = prof[prof.solver == "B"][["tau", "fraction"]].values.tolist()
    assert a == [[1.0, pytest.approx(2 / 3)]]
    assert b == [[1.0, pytest.approx(2 / 3)], [4.0, 1.0]]
    assert profile_at(prof, "A", 100.0) == pytest.approx(2 / 3)
    assert profile_at(prof, "B", 3.9) == pytest.approx(2 / 3)


def test_cost_performance_profile_points_by_hand(hand_jobs):
    """Cost ratios: A = [1, 1, inf], B = [1.25, 1, 1]."""
    prof = performance_profile(hand_jobs, "cost")
    b = prof[prof.solver == "B"][["tau", "fraction"]].values.tolist()
    assert b[0] == [1.0, pytest.approx(2 / 3)]
    assert b[1][0] == pytest.approx(1.25) and b[1][1] == 1.0
    assert profile_at(prof, "A", 10.0) == pytest.approx(2 / 3)


def test_a_case_nobody_solves_counts_against_everyone():
    """No finite value on a case: every solver's ratio there is inf."""
    jobs = frame_from_records([job("x", "A", "timeout", None, 10.0),
                               job("x", "B", "error", None, 0.1),
                               job("y", "A", "optimal", 1.0, 1.0),
                               job("y", "B", "optimal", 1.0, 1.0)])
    prof = performance_profile(jobs, "runtime")
    assert profile_at(prof, "A", 1e9) == profile_at(prof, "B", 1e9) == 0.5


def test_verified_cost_below_a_proven_bound_is_flagged():
    """A cost under another solver's (false) optimality bound is a bug and is listed."""
    jobs = frame_from_records([job("x", "liar", "optimal", 5.0, 1.0, bound=5.0),
                               job("x", "honest", "feasible", 4.0, 1.0)])
    flags = bound_violations(jobs, reference_table(jobs))
    assert flags[["solver", "cost", "best_bound", "best_bound_source"]].values.tolist() == [
        ["honest", 4.0, 5.0, "liar (seed 0)"]]


def test_costs_at_the_bound_are_not_flagged(hand_jobs, hand_instances):
    """Costs equal to (or within tolerance of) the bound are fine."""
    assert bound_violations(hand_jobs, reference_table(hand_jobs, hand_instances)).empty


def test_solver_variants_and_time_limits_are_not_pooled():
    """Options and (when several) time limits become part of the solver's label."""
    from orderbench.report.analysis import label_configurations

    jobs = frame_from_records([job("x", "ls", "feasible", 1.0, 1.0),
                               job("x", "ls", "feasible", 1.0, 1.0, limit=60.0),
                               {**job("x", "ls", "feasible", 1.0, 1.0), "options": '{"restarts": 5}'}])
    assert label_configurations(jobs)["solver"].tolist() == ["ls@10s", "ls@60s", "ls{restarts=5}@10s"]
    same_limit = jobs.iloc[[0, 2]]
    assert label_configurations(same_limit)["solver"].tolist() == ["ls", "ls{restarts=5}"]


def test_no_bound_anywhere_gives_no_numpy_warning():
    """Jobs without any bound (heuristics only): no flags and no RuntimeWarning in the output."""
    import warnings

    jobs = frame_from_records([
        {"instance": "a", "problem": "no-propagation", "solver": "h", "status": "feasible",
         "cost": 2.0, "wall_s": 0.1, "time_limit_s": 1.0},
        {"instance": "b", "problem": "no-propagation", "solver": "h", "status": "feasible",
         "cost": 3.0, "wall_s": 0.1, "time_limit_s": 1.0},
    ])
    refs = reference_table(jobs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(bound_violations(jobs, refs)) == 0


def test_file_reference_below_a_proven_bound_is_flagged():
    """A file's best known value under a solver's proven optimum is a BUG, not a silent 115 % gap."""
    from orderbench.report.analysis import analyse
    from orderbench.report.load import ResultsData
    from orderbench.report.references import reference_conflicts
    from orderbench.report.report import build_report, render

    jobs = frame_from_records([job("c", "exact", "optimal", 1.0, 0.1, bound=1.0)])
    ref = {P: {"value": 0.5, "bound": 0.5, "source": "typo"}}
    instances = pd.DataFrame([{"sha256": "sha-c", "name": "c", "n": 5, "path": "c.json",
                               "reference": json.dumps(ref)}])
    refs = reference_table(jobs, instances)
    conflicts = reference_conflicts(refs)
    assert conflicts[["instance", "best_known", "best_bound"]].values.tolist() == [["c", 0.5, 1.0]]
    assert bound_violations(jobs, refs).empty  # the verified cost itself is fine
    empty = pd.DataFrame(columns=["instance", "instance_sha256", "n", "problem", "solver",
                                  "reason", "run_id"])
    report = build_report(analyse(ResultsData(jobs, instances, empty, pd.DataFrame())))
    assert report.has_bugs
    assert "BUG: reference value below a proven bound" in render(report, "md")


def test_consistent_file_references_are_not_flagged(hand_jobs, hand_instances):
    """A file value at or above every proven bound (the hand-made store) raises no flag."""
    from orderbench.report.references import reference_conflicts

    assert reference_conflicts(reference_table(hand_jobs, hand_instances)).empty


def test_cost_profile_leaves_out_cases_proven_infeasible():
    """Proven-infeasible cases have no cost ratio: they do not count against correct solvers."""
    rows = [job("x", s, "infeasible", None, 0.1) for s in ("A", "B")]
    rows += [job("y", "A", "feasible", 1.0, 0.1), job("y", "B", "feasible", 2.0, 0.1)]
    jobs = frame_from_records(rows)
    cost = performance_profile(jobs, "cost")
    assert profile_at(cost, "A", 1.0) == 1.0  # best on the one case with a cost
    assert profile_at(cost, "B", 2.0) == 1.0
    runtime = performance_profile(jobs, "runtime")  # proving infeasibility takes time: kept
    assert len(performance_ratios(jobs, "runtime")) == 2
    assert profile_at(runtime, "A", 1.0) == 1.0
    assert performance_profile(jobs[jobs["instance"] == "x"], "cost").empty
