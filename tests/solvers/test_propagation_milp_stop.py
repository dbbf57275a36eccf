"""Propagation milp: CBC stopping at its time limit without an integer solution is a stopped
search (the warm start is returned), not "a modelling bug" (issue 11, point 11)."""

from __future__ import annotations

import pulp
import pytest

from orderbench.generate import generate
from orderbench.solution import Status
from orderbench.solve import solve


def _cbc_stops_without_a_solution(self, solver=None, **kwargs):
    """What CBC does under load: its log says it stopped on time; PuLP says "Infeasible"."""
    with open(solver.optionsDict["logPath"], "w") as fh:
        fh.write("Result - Stopped on time limit\n\nObjective value: 1e50\n")
    for v in self.variables():
        v.varValue = None
    self.status = pulp.LpStatusInfeasible
    return self.status


def _cbc_proves_infeasible(self, solver=None, **kwargs):
    with open(solver.optionsDict["logPath"], "w") as fh:
        fh.write("Result - Linear relaxation infeasible\n")
    for v in self.variables():
        v.varValue = None
    self.status = pulp.LpStatusInfeasible
    return self.status


@pytest.fixture
def inst():
    return generate("uniform", 7, seed=2)


def test_a_cbc_stop_at_the_time_limit_returns_the_warm_start(inst, monkeypatch):
    monkeypatch.setattr(pulp.LpProblem, "solve", _cbc_stops_without_a_solution)
    rec = solve(inst, "propagation", "milp", time_limit_s=4, options={"backend": "cbc"})
    assert rec.status is Status.FEASIBLE, rec.message
    assert rec.cost is not None and rec.stats["stopped_on_time_limit"] is True
    assert "warm-start solution is returned" in rec.message


def test_a_real_infeasible_model_is_still_reported(inst, monkeypatch):
    monkeypatch.setattr(pulp.LpProblem, "solve", _cbc_proves_infeasible)
    rec = solve(inst, "propagation", "milp", time_limit_s=4, options={"backend": "cbc"})
    assert rec.status is Status.ERROR and "modelling bug" in rec.message


def test_a_model_too_large_to_reduce_in_time_stops_with_the_warm_start():
    """At n = 45 the arc set alone has ~4 million pairs (it took 112 s at n = 60 of a 10 s
    limit): the reduction now watches the deadline and the warm start is returned."""
    inst = generate("uniform", 45, seed=1)
    rec = solve(inst, "propagation", "milp", time_limit_s=0.5,
                options={"formulation": "layered", "backend": "cbc"})
    assert rec.status.has_solution, rec.message
    assert "while reducing the model" in rec.message or "while bounding" in rec.message
    assert rec.bound is not None and 0 < rec.bound <= rec.cost
