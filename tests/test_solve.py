"""orderbench.solve: a sloppy plug-in's result becomes a clean record, never a crash."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from orderbench.generate import generate
from orderbench.solution import Solution, SolverResult, Status
from orderbench.solve import solve
from orderbench.solver_api import BaseSolver, SolverTags


class _Returns(BaseSolver):
    """Returns whatever result it was built with (a test double for a sloppy plug-in)."""

    name = "returns"
    tags = SolverTags(problems=("no-propagation", "propagation"), exact=False)

    def __init__(self, make: str = ""):
        self.make = make  # a key of _MAKERS, so the options stay JSON

    def _solve(self, problem, *, time_limit_s, seed):
        return _MAKERS[self.make](problem)


_MAKERS = {}


def _returns(make):
    """A solver whose result is ``make(problem)``."""
    key = f"m{len(_MAKERS)}"
    _MAKERS[key] = make
    return _Returns(key)


def _order(problem):
    return Solution.from_order(range(1, problem.n))


@pytest.fixture
def inst():
    return generate("uniform", 5, seed=0)


def test_a_list_instead_of_a_solution_is_invalid_not_a_crash(inst):
    """SolverResult(FEASIBLE, [[0, 1], ...]) used to raise AttributeError out of solve()."""
    rec = solve(inst, "no-propagation", _returns(
        lambda p: SolverResult(Status.FEASIBLE, _order(p).to_list())))
    assert rec.status == "invalid" and "not an orderbench.solution.Solution" in rec.message
    json.loads(rec.to_json())


@pytest.mark.parametrize("bound, status", [(math.nan, "feasible"), (-math.inf, "feasible"),
                                           (math.inf, "invalid")])
def test_non_finite_bounds_never_reach_the_record(inst, bound, status):
    """NaN / -inf bounds are dropped, +inf beside a solution is an impossible claim; valid JSON."""
    rec = solve(inst, "no-propagation", _returns(
        lambda p: SolverResult(Status.FEASIBLE, _order(p), bound=bound)))
    assert rec.status == status and rec.bound is None
    json.loads(rec.to_json())  # solve --json printed a traceback for these


def test_stats_with_inf_and_numpy_values_print_as_json(inst):
    """inf, NaN and numpy values in stats come out as valid JSON (inf as the string 'inf')."""
    rec = solve(inst, "no-propagation", _returns(lambda p: SolverResult(
        Status.FEASIBLE, _order(p), stats={"ub": math.inf, "x": np.float64(2.5),
                                           "a": np.arange(2), "nested": {"n": math.nan}})))
    doc = json.loads(rec.to_json())
    assert doc["stats"] == {"ub": "inf", "x": 2.5, "a": [0, 1], "nested": {"n": "nan"}}
    assert rec.status == "feasible"


def test_a_result_that_cannot_be_recorded_is_invalid(inst):
    """Stats that are not a mapping make the record invalid with the reason, not a crash."""
    rec = solve(inst, "no-propagation", _returns(
        lambda p: SolverResult(Status.FEASIBLE, _order(p), stats=42)))
    assert rec.status == "invalid" and "cannot be recorded" in rec.message


def test_the_record_carries_the_name_it_is_given(inst):
    """solve(name=...) is the name recorded; by default a solver object's own name."""
    solver = _returns(lambda p: SolverResult(Status.FEASIBLE, _order(p)))
    assert solve(inst, "no-propagation", solver, time_limit_s=1).solver == "returns"
    rec = solve(inst, "no-propagation", solver, time_limit_s=1, name="alias")
    assert rec.solver == "alias" and rec.status is Status.FEASIBLE


def test_failures_carry_the_name_and_an_enum_status(inst):
    """A solver that raises gives an error record under the given name, status a Status."""
    def boom(problem):
        raise RuntimeError("boom")

    rec = solve(inst, "propagation", _returns(boom), time_limit_s=1, name="alias")
    assert rec.status is Status.ERROR and rec.solver == "alias"
    assert rec.message == "RuntimeError: boom" and rec.cost is None


def test_a_registered_name_is_recorded_as_registered(inst):
    """solve() by name records the registered name; the JSON holds the status as its value."""
    rec = solve(inst, "propagation", "greedy", time_limit_s=5)
    assert rec.solver == "greedy" and rec.status.has_solution
    assert json.loads(rec.to_json())["status"] == rec.status.value
