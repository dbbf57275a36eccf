"""Problem objects of docs/spec.md §2 (no-propagation) and docs/spec.md §3 (propagation)."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest

from orderbench.generate import generate
from orderbench.instance import Instance
from orderbench.problems import (
    NoPropagationProblem,
    ProblemKind,
    PropagationProblem,
    make_problem,
)


def test_make_problem_by_name_and_unknown_name():
    """Both names give their problem class; another name is a ValueError listing the choices."""
    inst = generate("uniform", 5, 0)
    assert isinstance(make_problem(inst, "no-propagation"), NoPropagationProblem)
    assert isinstance(make_problem(inst, ProblemKind.PROPAGATION), PropagationProblem)
    with pytest.raises(ValueError, match="no-propagation, propagation"):
        make_problem(inst, "gathering")


def test_no_propagation_points_and_cost_matrix():
    """Node 0 is u = 0, node j is u_0j; c_ij = |u_i - u_j| with c_i0 = 0."""
    inst = generate("ring", 6, 4)
    prob = NoPropagationProblem(inst)
    np.testing.assert_array_equal(prob.points[0], [0.0, 0.0])
    np.testing.assert_array_equal(prob.points[1:], inst.meeting_points[0, 1:])
    d = prob.distance_matrix
    np.testing.assert_allclose(d, d.T)
    assert d[2, 4] == pytest.approx(np.linalg.norm(prob.points[2] - prob.points[4]))
    c = prob.cost_matrix
    assert np.all(c[:, 0] == 0.0)
    np.testing.assert_array_equal(c[:, 1:], d[:, 1:])


def test_propagation_candidates_and_clusters():
    """Candidates are all (informer, informee != 0) pairs that can meet; C_j by informee."""
    inst = Instance([[0, 0], [1, 0], [2, 0], [0, 3]], [0.0, 0.0, 1.0, 2.0])
    prob = PropagationProblem(inst)
    cands = {tuple(m) for m in prob.candidate_meetings.tolist()}
    assert (0, 1) not in cands and (1, 0) not in cands  # parallel pair
    assert all(j != 0 for _, j in cands)
    assert cands == {(i, j) for i in range(4) for j in range(1, 4) if i != j and inst.can_meet[i, j]}
    assert prob.cluster(1) == [2, 3]
    assert prob.cluster(3) == [0, 1, 2]
    assert nx.is_connected(prob.can_meet_graph())


def test_a_infeasible_when_an_agent_shares_agent_0s_orientation_elsewhere():
    """Problem A needs agent 0 to meet everyone: a parallel agent at another place blocks it,
    while B is still feasible through a third agent."""
    inst = Instance([[0, 0], [1, 0], [0, 1]], [0.7, 0.7 - 2 * math.pi, 2.0])
    a, b = make_problem(inst, "no-propagation"), make_problem(inst, "propagation")
    assert not a.is_feasible()
    assert a.unreachable_agents() == [1]
    assert "agents [1]" in a.infeasibility_reason()
    assert b.is_feasible() and b.infeasibility_reason() is None


def test_colocated_parallel_agent_keeps_a_feasible():
    """An agent parallel to agent 0 but at the same place meets it at u = 0."""
    inst = Instance([[0, 0], [0, 0], [0, 1]], [0.7, 0.7, 2.0])
    prob = make_problem(inst, "no-propagation")
    assert prob.is_feasible()
    np.testing.assert_array_equal(prob.points[1], [0.0, 0.0])


def test_b_infeasible_when_can_meet_graph_is_disconnected():
    """All agents parallel (modulo 2 pi), agent 0 meets only its co-located twin: B is
    infeasible and names the unreachable agents."""
    inst = Instance([[0, 0], [0, 0], [1, 0], [2, 0]], [0.1, 0.1, 0.1 + 2 * math.pi, 0.1])
    b = make_problem(inst, "propagation")
    assert not b.is_feasible()
    assert b.unreachable_agents() == [2, 3]
    assert "disconnected" in b.infeasibility_reason()
    assert not make_problem(inst, "no-propagation").is_feasible()


def test_single_agent_problems_are_feasible():
    """n = 1: nothing to pass on; both problems are trivially feasible."""
    inst = Instance([[0.0, 0.0]], [0.0])
    for kind in ("no-propagation", "propagation"):
        prob = make_problem(inst, kind)
        assert prob.is_feasible() and prob.n == 1
    assert make_problem(inst, "propagation").candidate_meetings.shape == (0, 2)
