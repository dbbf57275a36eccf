"""Constructive heuristics: nearest meeting point that informs someone new.

``greedy``
    From the current input (the origin at first) go to the nearest candidate meeting
    ``u_lk`` with ``l`` informed and ``k`` not; repeat until everyone is informed.
``greedy-lookahead``
    The same, but each of the ``breadth`` nearest candidates is scored by its leg plus the
    shortest leg that would follow it (a depth-2 look-ahead), and the informers of the final
    order are re-chosen exactly by the layered shortest path (:mod:`.layered`), which never
    makes the sequence longer.

Both are deterministic (the seed is recorded but unused) and not anytime: they report their
one sequence as the only incumbent (docs/spec.md §10).  :func:`greedy_kernel` is the
plain O(n^3) scan, kept as the reference; :func:`greedy_sequence` runs the same construction
on a spatial grid (:mod:`.greedy_grid`, the same sequences, about O(n^2): 0.3 s instead of
5 s at n = 1000, and 0.7 s instead of 90 s with the look-ahead).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from orderbench.solution import SolverResult, Status
from orderbench.solver_api import BaseSolver, SolverTags
from orderbench.solvers.kit import options
from orderbench.solvers.propagation.common import MeetingArrays, Sequence, sequence_cost
from orderbench.solvers.propagation.greedy_grid import greedy_grid, offer_candidate
from orderbench.solvers.propagation.layered import best_informers


@numba.njit(cache=True)
def _nearest_next(points, can_meet, informed, cx, cy, skip):  # pragma: no cover - numba
    """Length of the shortest leg from (cx, cy) to a meeting of an informed agent with an
    uninformed one other than ``skip``; 0 when nobody else is left."""
    n = informed.shape[0]
    best = np.inf
    left = False
    for k in range(1, n):
        if informed[k] or k == skip:
            continue
        left = True
        for l in range(n):
            # points[k, l] is u_lk (the array is bitwise symmetric), read along a row.
            if (informed[l] or l == skip) and can_meet[k, l]:
                d = math.hypot(points[k, l, 0] - cx, points[k, l, 1] - cy)
                best = min(best, d)
    if not left:
        return 0.0
    return best


@numba.njit(cache=True)
def greedy_kernel(points, can_meet, breadth):  # pragma: no cover - numba
    """Greedy meeting sequence; ``breadth`` > 1 switches the depth-2 look-ahead on.

    Returns (informers, order); an informer of -1 means no candidate was reachable.
    """
    n = can_meet.shape[0]
    informed = np.zeros(n, dtype=np.bool_)
    informed[0] = True
    informers = np.full(n - 1, -1, dtype=np.int64)
    order = np.full(n - 1, -1, dtype=np.int64)
    cx = 0.0
    cy = 0.0
    cand_d = np.empty(breadth)
    cand_l = np.empty(breadth, dtype=np.int64)
    cand_k = np.empty(breadth, dtype=np.int64)
    for step in range(n - 1):
        # Keep the `breadth` nearest candidates by insertion into a small sorted buffer.
        count = 0
        for k in range(1, n):
            if informed[k]:
                continue
            for l in range(n):
                # points[k, l] is u_lk (the array is bitwise symmetric), read along a row.
                if not (informed[l] and can_meet[k, l]):
                    continue
                d = math.hypot(points[k, l, 0] - cx, points[k, l, 1] - cy)
                count = offer_candidate(cand_d, cand_l, cand_k, count, breadth, d, l, k)
        if count == 0:
            return informers, order
        pick = 0
        if breadth > 1:
            best = np.inf
            for c in range(count):
                l = cand_l[c]
                k = cand_k[c]
                nxt = _nearest_next(points, can_meet, informed, points[l, k, 0], points[l, k, 1], k)
                score = cand_d[c] + nxt
                if score < best:
                    best = score
                    pick = c
        l = cand_l[pick]
        k = cand_k[pick]
        informers[step] = l
        order[step] = k
        informed[k] = True
        cx = points[l, k, 0]
        cy = points[l, k, 1]
    return informers, order


def greedy_sequence(arrays: MeetingArrays, breadth: int = 1, reoptimise_informers: bool = False) -> Sequence:
    """Run the greedy construction (on a feasible instance) and return its sequence."""
    informers, order = greedy_grid(arrays, int(breadth))
    if (informers < 0).any():
        raise RuntimeError("greedy found no candidate meeting: the can-meet graph is disconnected")
    seq = Sequence(order, informers, sequence_cost(arrays, informers, order))
    if reoptimise_informers:
        better = best_informers(arrays, order)
        if better is not None and better.cost <= seq.cost:
            seq = better
    return seq


class PropagationGreedy(BaseSolver):
    """Nearest meeting point that informs someone new (docs/spec.md §3).

    Parameters
    ----------
    reoptimise_informers : bool
        Re-choose the informers of the greedy order exactly at the end (default False: the
        plain greedy baseline).
    """

    name = "greedy"
    tags = SolverTags(problems=frozenset({"propagation"}), exact=False, deterministic=True)

    def __init__(self, reoptimise_informers: bool = False) -> None:
        self.reoptimise_informers = reoptimise_informers

    def _solve(self, problem, *, time_limit_s, seed, progress):
        reoptimise = options.flag(self.name, "reoptimise_informers", self.reoptimise_informers)
        arrays = MeetingArrays.from_problem(problem)
        seq = greedy_sequence(arrays, 1, reoptimise)
        progress.incumbent(seq.to_solution(), seq.cost)  # a construction: one incumbent
        return SolverResult(Status.FEASIBLE, seq.to_solution(), objective=seq.cost)


class PropagationGreedyLookahead(BaseSolver):
    """Greedy with a depth-2 look-ahead over the ``breadth`` nearest candidates.

    Parameters
    ----------
    breadth : int
        Candidates scored per step (>= 2).
    reoptimise_informers : bool
        Re-choose the informers of the final order exactly (default True).
    """

    name = "greedy-lookahead"
    tags = SolverTags(problems=frozenset({"propagation"}), exact=False, deterministic=True)

    def __init__(self, breadth: int = 8, reoptimise_informers: bool = True) -> None:
        self.breadth = breadth
        self.reoptimise_informers = reoptimise_informers

    def _solve(self, problem, *, time_limit_s, seed, progress):
        breadth = options.integer(self.name, "breadth", self.breadth, minimum=2)
        reoptimise = options.flag(self.name, "reoptimise_informers", self.reoptimise_informers)
        arrays = MeetingArrays.from_problem(problem)
        seq = greedy_sequence(arrays, breadth, reoptimise)
        progress.incumbent(seq.to_solution(), seq.cost)  # a construction: one incumbent
        return SolverResult(Status.FEASIBLE, seq.to_solution(), objective=seq.cost)
