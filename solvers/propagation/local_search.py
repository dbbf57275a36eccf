"""Iterated local search on the informee order, each order scored exactly.

A candidate solution is an informee order ``j_1 .. j_{n-1}``; its cost is the optimum over
all informer choices, computed by the layered shortest path of :mod:`.layered`.  Because
every order is scored with its best informers, a move that changes a single informer of a
scored sequence can never lower its cost: the informer moves are contained in the scoring
(every evaluation re-chooses all informers optimally, the strongest such move there is).

Neighbourhood (first improvement, scanned in a rotated order):

- **segment move** (relocate for length 1, Or-opt for lengths 2 and 3, also reversed);
- **swap** of two informees;
- **segment reversal** (2-opt on the order).

A move changes the order from some position p onwards, so only layers p.. are recomputed,
and the evaluation stops as soon as a layer's minimum exceeds the incumbent (path costs only
grow).  The descent runs in a numba kernel with an evaluation budget, so control returns to
Python often enough to honour the time limit.  Between descents the best order is perturbed
by a random double bridge (``A B C D -> A C B D``); the search stops after ``stall_rounds``
rounds without improvement or at the time limit, whichever comes first (anytime: the best
sequence so far is returned).  On large instances (n > ``window``) moves are limited to
positions at most ``window`` apart.
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np

from orderbench.solution import SolverResult, Status
from orderbench.solver_api import BaseSolver, SolverTags
from solvers.propagation.common import Deadline, MeetingArrays
from solvers.propagation.greedy import greedy_sequence
from solvers.propagation.layered import best_informers, layered_suffix, new_table, repair_order

#: Relative improvement a move must bring to be accepted (guards against float ties).
IMPROVEMENT_TOL_REL = 1e-12

#: Longest stretch (seconds) one descent kernel call may run before the time limit is checked.
CALL_SLICE_S = 0.2


@numba.njit(cache=True)
def _try(points, can_meet, order, scratch, table, work, p, cost):  # pragma: no cover - numba
    """Score ``scratch`` (equal to ``order`` before position p); adopt it if it is better."""
    cutoff = cost - IMPROVEMENT_TOL_REL * max(cost, 1.0)
    new = layered_suffix(points, can_meet, scratch, table, work, p, cutoff)
    if new < cutoff:
        m = order.shape[0]
        for k in range(p, m):
            order[k] = scratch[k]
            for a in range(table.shape[1]):
                table[k, a] = work[k, a]
        return new
    return cost


@numba.njit(cache=True)
def descend(points, can_meet, order, table, cost, window, max_evals, offset):  # pragma: no cover
    """First-improvement descent from ``order`` (modified in place with ``table``).

    Returns (cost, evaluations, converged); ``converged`` is False when the evaluation
    budget ran out before a full pass without improvement.
    """
    m = order.shape[0]
    scratch = order.copy()
    work = np.empty_like(table)
    evals = 0
    improved = True
    while improved:
        improved = False
        for r in range(m):
            i = (r + offset) % m
            # Segment moves: order[i:i+L] re-inserted to start at t (in the reduced order).
            for L in range(1, 4):
                if i + L > m:
                    break
                for t in range(max(0, i - window), min(m - L, i + window) + 1):
                    if t == i:
                        continue
                    for rev in range(2 if L > 1 else 1):
                        # Build the reduced order with the segment inserted at t.
                        pos = 0
                        src = 0
                        while pos < m:
                            if pos == t:
                                for q in range(L):
                                    scratch[pos] = order[i + (L - 1 - q if rev else q)]
                                    pos += 1
                                continue
                            if src == i:
                                src += L
                            scratch[pos] = order[src]
                            pos += 1
                            src += 1
                        p = min(i, t)
                        new = _try(points, can_meet, order, scratch, table, work, p, cost)
                        evals += 1
                        if new < cost:
                            cost = new
                            improved = True
                        else:
                            for k in range(p, m):
                                scratch[k] = order[k]
                        if evals >= max_evals:
                            return cost, evals, False
            # Swaps and reversals of order[i..j].
            for j in range(i + 1, min(m, i + window + 1)):
                for kind in range(2):
                    if kind == 1 and j - i < 2:
                        continue
                    if kind == 0:
                        scratch[i] = order[j]
                        scratch[j] = order[i]
                    else:
                        for q in range(j - i + 1):
                            scratch[i + q] = order[j - q]
                    new = _try(points, can_meet, order, scratch, table, work, i, cost)
                    evals += 1
                    if new < cost:
                        cost = new
                        improved = True
                    else:
                        for k in range(i, j + 1):
                            scratch[k] = order[k]
                    if evals >= max_evals:
                        return cost, evals, False
    return cost, evals, True


def double_bridge(order: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``A B C D -> A C B D`` with random cut points (a random swap for very short orders)."""
    m = len(order)
    out = order.copy()
    if m < 4:
        if m >= 2:
            a, b = rng.choice(m, size=2, replace=False)
            out[[a, b]] = out[[b, a]]
        return out
    cuts = np.sort(rng.choice(np.arange(1, m), size=3, replace=False))
    a, b, c = cuts.tolist()
    return np.concatenate([order[:a], order[b:c], order[a:b], order[c:]])


class PropagationLocalSearch(BaseSolver):
    """Iterated local search on the informee order with exact informer scoring.

    Parameters
    ----------
    stall_rounds : int
        Stop after this many perturbation rounds without improvement of the best.
    window : int
        Largest distance between the positions a move touches.
    evals_per_call : int
        Move evaluations per kernel call between time checks.
    """

    name = "local-search"
    tags = SolverTags(problems=frozenset({"propagation"}), exact=False, deterministic=True,
                      anytime=True)

    def __init__(self, stall_rounds: int = 100, window: int = 40, evals_per_call: int = 2000) -> None:
        self.stall_rounds = stall_rounds
        self.window = window
        self.evals_per_call = evals_per_call

    def _solve(self, problem, *, time_limit_s, seed):
        for opt in ("stall_rounds", "window", "evals_per_call"):
            if int(getattr(self, opt)) < 1:
                raise ValueError(f"local-search: {opt} must be >= 1, got {getattr(self, opt)}")
        deadline = Deadline(time_limit_s)
        rng = np.random.default_rng(seed)
        arrays = MeetingArrays.from_problem(problem)
        start = greedy_sequence(arrays, breadth=8, reoptimise_informers=True)
        best_order, best_cost = start.order.copy(), start.cost
        stats = {"start_cost": start.cost, "rounds": 0, "evaluations": 0, "improvements": 0,
                 "stopped_by": "stall"}
        order, cost = best_order.copy(), best_cost
        stall = 0
        # A first guess of one evaluation's time (a full layered pass is ~n^3 / 3 distances).
        sec_per_eval = 2e-9 * arrays.n ** 3
        while True:
            table = new_table(arrays.n)
            cost = layered_suffix(arrays.points, arrays.can_meet, order, table, table, 0, math.inf)
            converged = False
            while not converged:
                if deadline.expired():
                    break
                # Size each kernel call so that it returns within a slice of the time left.
                budget = int(min(int(self.evals_per_call),
                                 max(1.0, min(CALL_SLICE_S, deadline.remaining()) / sec_per_eval)))
                offset = int(rng.integers(len(order)))
                t0 = time.perf_counter()
                cost, evals, converged = descend(
                    arrays.points, arrays.can_meet, order, table, cost, int(self.window),
                    budget, offset)
                if evals >= 8:
                    sec_per_eval = max((time.perf_counter() - t0) / evals, 1e-9)
                stats["evaluations"] += int(evals)
            stats["rounds"] += 1
            if cost < best_cost * (1 - IMPROVEMENT_TOL_REL):
                best_order, best_cost = order.copy(), cost
                stats["improvements"] += 1
                stall = 0
            else:
                stall += 1
            if deadline.expired():
                stats["stopped_by"] = "time"
                break
            if stall >= int(self.stall_rounds):
                break
            order = repair_order(arrays, double_bridge(best_order, rng))
        final = best_informers(arrays, best_order)
        assert final is not None  # the best order was scored finite
        stats["runtime_s"] = deadline.elapsed()
        return SolverResult(Status.FEASIBLE, final.to_solution(), objective=final.cost, stats=stats)

