"""The leaderboard: one table per problem and size tier, gaps against the references."""

from __future__ import annotations

import math

import pandas as pd

from orderbench.library import SizeTier, Suite
from orderbench.report.analysis import analyse
from orderbench.report.leaderboard import LEADERBOARD_COLUMNS, leaderboard, render_leaderboard
from orderbench.report.load import ResultsData, frame_from_records

SUITE = Suite("t", "test suite", "standard", (SizeTier("small", 1, 30, 5.0),
                                               SizeTier("large", 31, 10**9, 60.0)))


def _job(instance, n, solver, status, cost, wall_s=1.0, limit=5.0):
    return {"instance": instance, "instance_sha256": f"sha-{instance}", "n": n,
            "problem": "no-propagation", "solver": solver, "options": "{}", "seed": 0,
            "status": status, "cost": cost, "bound": cost if status == "optimal" else None,
            "wall_s": wall_s, "time_limit_s": limit, "message": ""}


def _analysis():
    rows = [_job("a", 10, "exact", "optimal", 4.0), _job("a", 10, "heur", "feasible", 4.4),
            _job("b", 100, "exact", "timeout", None, 60.0, 60.0),
            _job("b", 100, "heur", "feasible", 9.0, 2.0, 60.0)]
    empty = pd.DataFrame(columns=["sha256", "name", "n", "path", "reference"])
    skips = pd.DataFrame(columns=["instance", "instance_sha256", "n", "problem", "solver",
                                  "reason", "run_id"])
    return analyse(ResultsData(frame_from_records(rows), empty, skips, pd.DataFrame()))


def test_one_table_per_tier_with_gaps_and_normalised_times():
    """Tier small: exact wins with gap 0, heur 10 % above; tier large: only heur solved."""
    tables = leaderboard(_analysis(), SUITE, speed_factor=2.0)
    assert [(t.problem, t.tier.name, t.sizes) for t in tables] == [
        ("no-propagation", "small", (10,)), ("no-propagation", "large", (100,))]
    small = tables[0].table.set_index("solver")
    assert list(tables[0].table.columns) == LEADERBOARD_COLUMNS
    assert small.loc["exact", "mean_gap_pct"] == 0 and small.loc["exact", "wins"] == 1
    assert math.isclose(small.loc["heur", "mean_gap_pct"], 10.0)
    assert math.isclose(small.loc["exact", "sgm_normalised_s"], 2 * small.loc["exact", "sgm_runtime_s"])
    large = tables[1].table
    assert list(large["solver"]) == ["heur", "exact"]  # solved first
    text = render_leaderboard(tables, SUITE, ["# board"])
    assert "## no-propagation, tier large (n = 100; 1 instances; 60 s per job)" in text


def test_without_calibration_the_normalised_column_is_empty():
    """No speed factor: the normalised times are NaN, not made up."""
    (small, _) = leaderboard(_analysis(), SUITE, speed_factor=None)
    assert small.table["sgm_normalised_s"].isna().all()
