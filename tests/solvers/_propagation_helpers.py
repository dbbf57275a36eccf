"""Shared helpers of the propagation solver tests."""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np

from orderbench.instance import Instance
from orderbench.solve import solve
from orderbench.verify import verify

ALL_SOLVERS = ("milp", "exact-dp", "gtsp", "greedy", "greedy-lookahead", "local-search")
HEURISTICS = ("gtsp", "greedy", "greedy-lookahead", "local-search")
EXACT = ("milp", "exact-dp")
#: Short limits keep the suite fast; exact solvers get enough to prove the small cases.
TIME_LIMIT_S = {"milp": 60.0, "exact-dp": 60.0, "gtsp": 0.5, "greedy": 5.0,
                "greedy-lookahead": 5.0, "local-search": 2.0}


def solve_b(instance: Instance, solver, time_limit_s: float | None = None, seed: int = 0, **options):
    """Solve problem B and check the record is verified (cost = verifier's cost)."""
    limit = time_limit_s if time_limit_s is not None else TIME_LIMIT_S.get(solver, 10.0)
    record = solve(instance, "propagation", solver, time_limit_s=limit, seed=seed, options=options)
    assert record.status not in ("invalid", "error"), record
    if record.meetings is not None:
        verdict = verify(instance, "propagation", record.meetings)
        assert verdict.ok, verdict.violation
        assert verdict.cost == record.cost
    return record


def valid_sequences(arrays) -> Iterator[tuple[tuple[int, int], ...]]:
    """Every valid meeting sequence of a small instance (n <= 5) given its
    ``MeetingArrays``: every informee order with every informer already informed."""
    n = arrays.n
    for order in itertools.permutations(range(1, n)):
        choices = [[i for i in (0, *order[:k]) if arrays.can_meet[i, j]] for k, j in enumerate(order)]
        for informers in itertools.product(*choices):
            yield tuple(zip(informers, order))


def partly_parallel_instance() -> Instance:
    """Agents 0 and 1 share an orientation (no meeting point) and so do 2 and 3."""
    return Instance.from_arrays(
        [[0.0, 0.0], [1.0, 0.2], [0.3, 0.9], [0.8, 0.7], [0.5, 0.4]],
        np.array([0.3, 0.3, 1.7, 1.7, -2.0]), name="partly-parallel")


def only_via_relay_instance() -> Instance:
    """Agent 0 meets only agent 1; everyone else must be informed through agent 1 or later."""
    return Instance.from_arrays(
        [[0.0, 0.0], [0.5, 0.5], [1.0, 0.0], [0.0, 1.0], [0.7, 0.9]],
        np.array([0.4, 2.0, 0.4, 0.4, 0.4]), name="only-via-relay")


def all_parallel_instance() -> Instance:
    """Every agent has the same orientation: the can-meet graph has no edge."""
    return Instance.from_arrays([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], [0.5, 0.5, 0.5],
                                name="all-parallel")
