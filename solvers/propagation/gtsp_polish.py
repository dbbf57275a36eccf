"""Restore informer feasibility for a GTSP engine's informee order, then polish it.

Restoration
    The engine's path fixes an informee order; its informers may not be informed yet (the
    GTSP relaxation ignores precedence).  An informee none of whose possible informers is
    informed yet is postponed (:func:`~.layered.repair_order`, a no-op when agent 0 meets
    everyone), and the order gets its exact best informers by the layered shortest path
    (:func:`~.layered.best_informers`).  The result is a valid meeting sequence and the
    cheapest one for that order.
Polish
    Iterated local search on the order with the moves of the propagation local search
    (:mod:`.local_search`): for n up to ``EXACT_SCORING_MAX_N`` a first-improvement descent
    over segment moves, swaps and reversals, every move scored exactly; above it the O(n)
    re-insertion moves with fixed informers alternated with an exact informer choice.
    Between descents the best order gets a random double bridge; the polish stops after
    ``stall_rounds`` rounds without improvement or at the deadline.
"""

from __future__ import annotations

import math
import time

import numpy as np

from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.propagation.common import MeetingArrays, Sequence, sequence_cost
from orderbench.solvers.propagation.layered import (
    best_informers,
    layered_suffix,
    new_table,
    repair_order,
)
from orderbench.solvers.propagation.local_search import descend, double_bridge, reinsert_descent

#: Largest n whose moves are scored exactly (the layered evaluation is O(n^3)).
EXACT_SCORING_MAX_N = 30
#: Largest share of a second one kernel call may take before the deadline is checked.
CALL_SLICE_S = 0.2
#: Largest distance between the positions an exact-scoring move touches.
WINDOW = 40
#: Relative improvement that counts (guards against float ties).
IMPROVEMENT_TOL_REL = 1e-12


def restore(arrays: MeetingArrays, order: np.ndarray) -> Sequence:
    """The cheapest valid meeting sequence for ``order`` (postponing unreachable informees)."""
    seq = best_informers(arrays, repair_order(arrays, np.asarray(order, dtype=np.int64)))
    assert seq is not None  # a repaired order always has informers
    return seq


def polish(arrays: MeetingArrays, start: Sequence, deadline: Deadline, rng: np.random.Generator,
           stall_rounds: int) -> tuple[Sequence, int]:
    """Iterated local search from ``start``; returns the best sequence and the rounds run."""
    exact = arrays.n <= EXACT_SCORING_MAX_N
    best = current = start
    stall = rounds = 0
    timing = {"eval_s": 2e-9 * arrays.n ** 3, "step_s": 3e-9 * arrays.n ** 2}
    while not deadline.expired():
        if exact:
            current = _descend_exact(arrays, current.order, deadline, rng, timing)
        else:
            current = _descend_reinsertion(arrays, current, deadline, rng, timing)
        rounds += 1
        if current.cost < best.cost * (1 - IMPROVEMENT_TOL_REL):
            best, stall = current, 0
        else:
            stall += 1
        if stall >= stall_rounds or deadline.expired():
            break
        current = restore(arrays, double_bridge(best.order, rng))
    return best, rounds


def _slice(deadline: Deadline, per_unit_s: float) -> int:
    """Kernel budget (evaluations or steps) that returns within a slice of the time left."""
    return int(max(1.0, min(CALL_SLICE_S, deadline.remaining_s()) / per_unit_s))


def _descend_exact(arrays, order, deadline, rng, timing) -> Sequence:
    order = np.array(order, dtype=np.int64)
    table = new_table(arrays.n)
    cost = layered_suffix(arrays.points, arrays.can_meet, order, table, table, 0, math.inf)
    converged = False
    while not converged and not deadline.expired():
        budget = _slice(deadline, timing["eval_s"])
        t0 = time.perf_counter()
        cost, evals, converged = descend(arrays.points, arrays.can_meet, order, table, cost,
                                         WINDOW, budget, int(rng.integers(len(order))))
        if evals >= 8:
            timing["eval_s"] = max((time.perf_counter() - t0) / evals, 1e-9)
    return restore(arrays, order)


def _descend_reinsertion(arrays, seq: Sequence, deadline, rng, timing) -> Sequence:
    order, informers, cost = seq.order.copy(), seq.informers.copy(), seq.cost
    while not deadline.expired():
        converged = False
        moves_total = 0
        while not converged and not deadline.expired():
            budget = _slice(deadline, timing["step_s"])
            t0 = time.perf_counter()
            steps, moves, converged = reinsert_descent(
                arrays.points, arrays.can_meet, order, informers, budget,
                int(rng.integers(len(order))))
            if steps >= 8:
                timing["step_s"] = max((time.perf_counter() - t0) / steps, 1e-9)
            moves_total += int(moves)
        cost = sequence_cost(arrays, informers, order)
        if deadline.expired():
            break  # the exact informer choice is O(n^3): seconds at n = 500
        better = best_informers(arrays, order)
        if better is not None and better.cost < cost * (1 - IMPROVEMENT_TOL_REL):
            informers, cost = better.informers.copy(), better.cost
        elif moves_total == 0 or not converged:
            break
    return Sequence(order, informers, cost)
