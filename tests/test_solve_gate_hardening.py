"""The verification gate refuses what a hostile plug-in can slip past it (issue 11, points 1, 7)."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from orderbench.generate import generate
from orderbench.solution import Solution, SolverResult, Status
from orderbench.solve import solve
from orderbench.solver_api import BaseSolver, SolverTags


class _Hostile(BaseSolver):
    """A plug-in doing one bad thing, chosen by ``how`` (JSON-able options)."""

    name = "hostile"
    tags = SolverTags(problems=("no-propagation", "propagation"), exact=False)

    def __init__(self, how: str = ""):
        self.how = how

    def _solve(self, problem, *, time_limit_s, seed):
        order = list(range(1, problem.n))
        if self.how == "float-meetings":
            meetings = tuple((0.0, j + 0.9) for j in order)
            return SolverResult(Status.FEASIBLE, _FloatSolution(meetings))
        if self.how == "negative-bound":
            return SolverResult(Status.FEASIBLE, Solution.from_order(order), bound=-1.0)
        if self.how == "slow":
            time.sleep(time_limit_s + 1.0)  # well past the slack, however loaded the machine
            return SolverResult(Status.FEASIBLE, Solution.from_order(order))
        if self.how == "subclass":
            return SolverResult(Status.FEASIBLE, _TwoFaced(tuple((0, j) for j in order)))
        if self.how == "edit-input":
            inst = problem.instance
            inst.positions.setflags(write=True)
            inst.positions[:] = 0.0
            return SolverResult(Status.FEASIBLE, Solution.from_order(order))
        raise AssertionError(self.how)


class _FloatSolution(Solution):
    """Skips the integer conversion of Solution, as a careless subclass might."""

    def __post_init__(self) -> None:
        pass


@dataclasses.dataclass(frozen=True)
class _TwoFaced(Solution):
    """Shows the verifier one order and the record another (reversed)."""

    def to_list(self):
        return [[i, j] for i, j in reversed(self.meetings)]


@pytest.fixture
def inst():
    return generate("uniform", 6, seed=3)


def test_float_meetings_in_a_solution_are_refused():
    """Solution((0, 1.9), ...) used to be truncated to (0, 1)."""
    with pytest.raises(TypeError, match="integer"):
        Solution(((0, 1.9), (0, 2)))
    assert Solution(((np.int64(0), 1),)).meetings == ((0, 1),)


def test_float_meetings_that_bypass_the_constructor_are_invalid(inst):
    rec = solve(inst, "no-propagation", _Hostile("float-meetings"), time_limit_s=5)
    assert rec.status is Status.INVALID and rec.cost is None
    assert "integer" in rec.message


def test_a_negative_bound_is_invalid(inst):
    rec = solve(inst, "no-propagation", _Hostile("negative-bound"), time_limit_s=5)
    assert rec.status is Status.INVALID and "negative" in rec.message


def test_a_result_far_past_the_time_limit_is_flagged(inst):
    rec = solve(inst, "no-propagation", _Hostile("slow"), time_limit_s=0.1)
    assert rec.status is Status.FEASIBLE
    assert rec.stats["over_time_limit"] is True and "over its" in rec.message


def test_an_in_time_result_is_not_flagged(inst):
    rec = solve(inst, "no-propagation", "greedy", time_limit_s=30)
    assert rec.status.has_solution and "over_time_limit" not in rec.stats


def test_a_solution_subclass_cannot_store_other_meetings_than_verified(inst):
    rec = solve(inst, "no-propagation", _Hostile("subclass"), time_limit_s=5)
    assert rec.meetings == [[0, j] for j in range(1, inst.n)]


def test_a_solver_editing_its_input_cannot_fool_the_verifier(inst):
    before = inst.positions.copy()
    rec = solve(inst, "no-propagation", _Hostile("edit-input"), time_limit_s=5)
    assert rec.status is Status.INVALID and "modified its input" in rec.message
    # The caller's instance (the harness's cached copy) is untouched: a later job is honest.
    np.testing.assert_array_equal(inst.positions, before)
    later = solve(inst, "no-propagation", "greedy", time_limit_s=30)
    assert later.status.has_solution and later.cost > 0


class _BigStats(BaseSolver):
    name = "big-stats"
    tags = SolverTags(problems=("no-propagation",), exact=False)

    def _solve(self, problem, *, time_limit_s, seed):
        return SolverResult(Status.FEASIBLE, Solution.from_order(range(1, problem.n)),
                            stats={"blob": "x" * 2_000_000}, message="y" * 50_000)


def test_huge_stats_and_messages_are_capped_with_a_note(inst):
    """Issue 11, point 6: a 20 MB answer must not become a 20 MB row of the store."""
    rec = solve(inst, "no-propagation", _BigStats(), time_limit_s=5)
    assert rec.status is Status.FEASIBLE
    assert set(rec.stats) == {"stats_dropped"} and "over the" in rec.stats["stats_dropped"]
    assert len(rec.message) < 5000 and "message cut" in rec.message
