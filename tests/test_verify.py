"""The independent verifier: accepts valid sequences, names the first broken rule and step."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from orderbench.instance import Instance
from orderbench.problems import make_problem
from orderbench.solution import Solution
from orderbench.verify import RULES, InvalidSolutionError, verified_cost, verify, verify_problem

A, B = "no-propagation", "propagation"


@pytest.fixture(scope="module")
def inst() -> Instance:
    """Five agents; 1 and 3 share an orientation (at different places): they cannot meet."""
    pos = [[0.0, 0.0], [1.0, 0.2], [0.3, 0.9], [0.8, 0.7], [0.1, 0.5]]
    return Instance(pos, [0.0, 1.0, 2.0, 1.0 + 2 * math.pi, -1.0], name="five")


def path_length(instance: Instance, meetings) -> float:
    """Polyline length the slow way, from the meeting matrix."""
    pts = [np.zeros(2)] + [instance.meeting_points[i, j] for i, j in meetings]
    return sum(math.dist(p, q) for p, q in itertools.pairwise(pts))


@pytest.mark.parametrize("problem, meetings", [
    (A, [(0, 1), (0, 2), (0, 3), (0, 4)]),
    (A, [(0, 4), (0, 3), (0, 2), (0, 1)]),
    (B, [(0, 2), (2, 1), (2, 3), (1, 4)]),
    (B, [(0, 4), (4, 1), (4, 3), (3, 2)]),
    (B, [(0, 1), (0, 2), (0, 3), (0, 4)]),
])
def test_valid_sequences_are_accepted_with_their_length(inst, problem, meetings):
    """A valid sequence gets no violation and the polyline length as cost."""
    verdict = verify(inst, problem, meetings)
    assert verdict.ok, verdict.violation
    assert verdict.cost == pytest.approx(path_length(inst, meetings), rel=1e-14)


@pytest.mark.parametrize("problem, meetings, rule, step", [
    (B, "0->1", "malformed", None),
    (B, None, "malformed", None),
    (B, [(0, 1), (0,)], "malformed", 2),
    (B, [(0, 1.0)], "malformed", 1),
    (B, [(True, 1)], "malformed", 1),
    (B, [[0, "2"]], "malformed", 1),
    (B, [(0, 1), (0, 2), (0, 3), (0, 4), (1, 2)], "wrong-length", None),
    (B, [(0, 5), (0, 1), (0, 2), (0, 3)], "index-out-of-range", 1),
    (B, [(0, 1), (-1, 2), (0, 3), (0, 4)], "index-out-of-range", 2),
    (B, [(0, 1), (2, 2), (0, 3), (0, 4)], "self-meeting", 2),
    (A, [(0, 2), (2, 1), (0, 3), (0, 4)], "informer-not-agent-0", 2),
    (B, [(0, 1), (1, 3), (0, 2), (0, 4)], "cannot-meet", 2),
    (B, [(0, 1), (3, 2), (0, 3), (0, 4)], "informer-not-informed", 2),
    (B, [(0, 1), (0, 2), (0, 1), (0, 4)], "duplicate-informee", 3),
    (B, [(0, 1), (1, 0), (0, 3), (0, 4)], "duplicate-informee", 2),
    (A, [(0, 1), (0, 2), (0, 3), (0, 1)], "duplicate-informee", 4),
    (B, [(0, 1), (0, 2)], "agent-missing", None),
    (B, [], "agent-missing", None),
])
def test_each_broken_rule_is_named_with_its_step(inst, problem, meetings, rule, step):
    """Every kind of invalid sequence is rejected with the right rule and step."""
    verdict = verify(inst, problem, meetings)
    assert verdict.cost is None
    assert verdict.violation is not None
    assert (verdict.violation.rule, verdict.violation.step) == (rule, step)
    assert verdict.violation.rule in RULES


def test_rule_order_pair_facts_before_order_facts(inst):
    """Index range before self-meeting; cannot-meet before informer order."""
    assert verify(inst, B, [(7, 7)]).violation.rule == "index-out-of-range"
    # Agent 3 is not informed yet *and* cannot meet 1: the pair fact is reported.
    assert verify(inst, B, [(3, 1), (0, 2), (0, 3), (0, 4)]).violation.rule == "cannot-meet"


def test_messages_are_specific(inst):
    """The messages name the agents involved."""
    v = verify(inst, B, [(0, 1), (0, 2)]).violation
    assert "agents [3, 4] are never informed" in v.message
    v = verify(inst, B, [(0, 1), (1, 0), (0, 3), (0, 4)]).violation
    assert "agent 0 is informed from the start" in v.message
    assert str(v).startswith("duplicate-informee: step 2: ")
    v = verify(inst, B, [(0, 1), (3, 2), (0, 3), (0, 4)]).violation
    assert "informer 3 is not yet informed" in v.message


def test_no_propagation_pair_that_cannot_meet():
    """Without propagation a parallel agent 0-j pair is rejected as cannot-meet."""
    inst = Instance([[0, 0], [1, 0], [0, 1]], [0.5, 0.5, 2.0])
    v = verify(inst, A, [(0, 2), (0, 1)]).violation
    assert (v.rule, v.step) == ("cannot-meet", 2)


def test_accepts_solution_objects_and_numpy_arrays(inst):
    """Solution objects, integer arrays and rows of numpy integers are all accepted."""
    order = [(0, 2), (2, 1), (2, 3), (1, 4)]
    want = verify(inst, B, order).cost
    assert verify(inst, B, Solution.from_pairs(order)).cost == want
    assert verify(inst, B, np.array(order, dtype=np.int64)).cost == want
    assert verify(inst, B, [np.array(p, dtype=np.int32) for p in order]).cost == want
    assert verify(inst, B, np.array(order, dtype=float)).violation.rule == "malformed"
    assert verify(inst, B, np.zeros((2, 3), dtype=int)).violation.rule == "malformed"


def test_single_agent_empty_sequence_costs_zero():
    """n = 1: the empty sequence is the solution, with cost 0; any meeting is too many."""
    one = Instance([[0.3, 0.3]], [1.0])
    for kind in (A, B):
        assert verify(one, kind, []).cost == 0.0
        assert verify(one, kind, np.empty((0, 2), dtype=int)).cost == 0.0
        assert verify(one, kind, [(0, 0)]).violation.rule == "wrong-length"


def test_cost_uses_recomputed_meeting_points_not_the_matrix_of_a_solver(inst):
    """The cost is the same whichever direction a pair is written in (u_ij == u_ji)."""
    assert verify(inst, B, [(0, 2), (2, 1), (2, 3), (1, 4)]).cost == pytest.approx(
        path_length(inst, [(0, 2), (1, 2), (3, 2), (4, 1)]), rel=1e-15)


def test_verified_cost_raises_with_exit_status_1(inst):
    """verified_cost gives the cost or raises InvalidSolutionError (exit status 1)."""
    assert verified_cost(inst, A, [(0, 1), (0, 2), (0, 3), (0, 4)]) > 0
    with pytest.raises(InvalidSolutionError, match="self-meeting: step 1") as err:
        verified_cost(inst, A, [(0, 0), (0, 2), (0, 3), (0, 4)])
    assert err.value.exit_status == 1
    assert verify_problem(make_problem(inst, A), [(0, 1), (0, 2), (0, 3), (0, 4)]).ok
