"""Iterated local search on the informee order, each order scored exactly.

A candidate solution is an informee order ``j_1 .. j_{n-1}``; its cost is the optimum over
all informer choices, computed by the layered shortest path of :mod:`.layered`.  Because
every order is scored with its best informers, a move that changes a single informer of a
scored sequence can never lower its cost: the informer moves are contained in the scoring.

Exact-scoring engine (n <= ``exact_scoring_max_n``, default 30)
    Neighbourhood, first improvement, scanned from a random rotation:

    - **segment move** (relocate for length 1, Or-opt for lengths 2 and 3, also reversed);
    - **swap** of two informees;
    - **segment reversal** (2-opt on the order).

    A move changes the order from some position p onwards, so only layers p.. are
    recomputed, and the evaluation stops as soon as a layer's minimum exceeds the incumbent
    (path costs only grow).  Moves are limited to positions at most ``window`` apart.

Re-insertion engine (larger n)
    A layered evaluation costs O(n^3) (30 ms at n = 200), too slow for a neighbourhood of
    n^2 moves.  This engine keeps the other informers fixed and evaluates in O(n) each move
    that takes one meeting out and re-inserts its informee at the best position with the
    best informer available there; re-insertion at the same position is the move that
    changes a **single informer**.  An informee that informs later steps stays before them.
    When it converges, all informers are re-chosen exactly by the layered shortest path and
    the descent repeats while that helps.

Both descents run in numba kernels with budgets sized from measured speed, so control
returns to Python often enough to honour the time limit.  Between descents the best order
is perturbed by a random double bridge (``A B C D -> A C B D``, repaired if some informee
would precede all its possible informers); the search stops after ``stall_rounds`` rounds
without improvement or at the time limit, whichever comes first (anytime: the best
sequence so far is returned).
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np

from orderbench.solution import SolverResult, Status
from orderbench.solver_api import BaseSolver, SolverTags
from orderbench.solvers.kit import options
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.propagation.common import MeetingArrays, Sequence, sequence_cost
from orderbench.solvers.propagation.greedy import greedy_sequence
from orderbench.solvers.propagation.layered import best_informers, layered_suffix, new_table, repair_order

#: Relative improvement a move must bring to be accepted (guards against float ties).
IMPROVEMENT_TOL_REL = 1e-12

#: Longest stretch (seconds) one descent kernel call may run before the time limit is checked.
CALL_SLICE_S = 0.2

#: Candidates the look-ahead start construction scores at each step.
LOOKAHEAD_BREADTH = 8
#: Share of the time limit the start construction may take (the rest is for the search).
START_SHARE = 0.25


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


@numba.njit(cache=True)
def _pt_dist(points, a, j, x, y):  # pragma: no cover - numba
    return math.hypot(points[a, j, 0] - x, points[a, j, 1] - y)


@numba.njit(cache=True)
def reinsert_descent(points, can_meet, order, informers, max_steps, offset):  # pragma: no cover
    """Best-improvement re-insertion of single meetings with the informers of the others fixed.

    For each step k (scanned from ``offset``) the meeting is taken out and its informee put
    back at the best position, with the best informer available there (re-insertion at the
    same position is a change of that step's informer alone).  Informees that inform later
    steps stay before them.  O(n^2) per step; ``order`` and ``informers`` change in place.

    Returns (steps examined, moves applied, converged).
    """
    m = order.shape[0]
    r_ord = np.empty(m - 1 if m > 1 else 1, dtype=np.int64)
    r_inf = np.empty_like(r_ord)
    examined = 0
    moves = 0
    since_move = 0
    k = offset % m
    while since_move < m:
        if examined >= max_steps:
            return examined, moves, False
        examined += 1
        since_move += 1
        j = order[k]
        first_dep = m
        for s in range(k + 1, m):
            if informers[s] == j:
                first_dep = s
                break
        px = 0.0
        py = 0.0
        if k > 0:
            px = points[informers[k - 1], order[k - 1], 0]
            py = points[informers[k - 1], order[k - 1], 1]
        cx = points[informers[k], j, 0]
        cy = points[informers[k], j, 1]
        removed = math.hypot(cx - px, cy - py)
        if k + 1 < m:
            nx = points[informers[k + 1], order[k + 1], 0]
            ny = points[informers[k + 1], order[k + 1], 1]
            removed += math.hypot(nx - cx, ny - cy) - math.hypot(nx - px, ny - py)
        q = 0
        for s in range(m):
            if s != k:
                r_ord[q] = order[s]
                r_inf[q] = informers[s]
                q += 1
        best = -1e-12 * max(removed, 1e-300) - 1e-15
        best_t = -1
        best_a = -1
        last_t = min(first_dep - 1, m - 1)
        lx = 0.0
        ly = 0.0
        for t in range(last_t + 1):
            if t > 0:
                lx = points[r_inf[t - 1], r_ord[t - 1], 0]
                ly = points[r_inf[t - 1], r_ord[t - 1], 1]
            has_right = t < m - 1
            rx = 0.0
            ry = 0.0
            base = 0.0
            if has_right:
                rx = points[r_inf[t], r_ord[t], 0]
                ry = points[r_inf[t], r_ord[t], 1]
                base = math.hypot(rx - lx, ry - ly)
            for ai in range(t + 1):
                a = 0 if ai == 0 else r_ord[ai - 1]
                if not can_meet[a, j]:
                    continue
                add = _pt_dist(points, a, j, lx, ly)
                if has_right:
                    add += _pt_dist(points, a, j, rx, ry) - base
                delta = add - removed
                if delta < best:
                    best = delta
                    best_t = t
                    best_a = a
        if best_t >= 0 and not (best_t == k and best_a == informers[k]):
            q = 0
            for s in range(m):
                if s == best_t:
                    order[s] = j
                    informers[s] = best_a
                else:
                    order[s] = r_ord[q]
                    informers[s] = r_inf[q]
                    q += 1
            moves += 1
            since_move = 0
        k = (k + 1) % m
    return examined, moves, True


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
    exact_scoring_max_n : int
        Up to this n every move is scored exactly; above it the re-insertion engine runs.
    max_kicks : int, optional
        Stop after this many kicks (double-bridge perturbations, >= 0) even if the search
        still improves; same option, same meaning, as problem A's ``local-search``.
    """

    name = "local-search"
    tags = SolverTags(problems=frozenset({"propagation"}), exact=False, deterministic=True,
                      anytime=True)

    def __init__(self, stall_rounds: int = 20, window: int = 40, evals_per_call: int = 2000,
                 exact_scoring_max_n: int = 30, max_kicks: int | None = None) -> None:
        self.stall_rounds = stall_rounds
        self.window = window
        self.evals_per_call = evals_per_call
        self.exact_scoring_max_n = exact_scoring_max_n
        self.max_kicks = max_kicks

    def _solve(self, problem, *, time_limit_s, seed):
        for opt in ("stall_rounds", "window", "evals_per_call"):
            options.integer(self.name, opt, getattr(self, opt), minimum=1)
        exact_max_n = options.integer(self.name, "exact_scoring_max_n", self.exact_scoring_max_n,
                                      minimum=0)
        max_kicks = options.optional_integer(self.name, "max_kicks", self.max_kicks, minimum=0)
        deadline = Deadline(time_limit_s, reserve_share=0.03)
        rng = rng_from_seed(seed)
        arrays = MeetingArrays.from_problem(problem)
        start = self._start(arrays, deadline)
        exact = arrays.n <= exact_max_n
        stats = {"start_cost": start.cost, "engine": "exact-scoring" if exact else "reinsertion",
                 "rounds": 0, "evaluations": 0, "improvements": 0, "stopped_by": "stall"}
        best = start
        current = start
        stall = 0
        timing = {"sec_per_eval": 2e-9 * arrays.n ** 3, "sec_per_step": 3e-9 * arrays.n ** 2}
        while True:
            if exact:
                current = self._descend_exact(arrays, current.order, deadline, rng, stats, timing)
            else:
                current = self._descend_reinsertion(arrays, current, deadline, rng, stats, timing)
            stats["rounds"] += 1
            if current.cost < best.cost * (1 - IMPROVEMENT_TOL_REL):
                best = current
                stats["improvements"] += 1
                stall = 0
            else:
                stall += 1
            if deadline.expired():
                stats["stopped_by"] = "time"
                break
            if stall >= int(self.stall_rounds):
                break
            if max_kicks is not None and stats["rounds"] > max_kicks:
                stats["stopped_by"] = "kicks"
                break
            kicked = best_informers(arrays, repair_order(arrays, double_bridge(best.order, rng)))
            assert kicked is not None  # a repaired order always has informers
            current = kicked
        final = best
        if not deadline.expired():  # an O(n^3) pass: only inside the limit
            rescored = best_informers(arrays, best.order)
            assert rescored is not None  # the best order was scored finite
            if rescored.cost <= best.cost:  # the re-insertion engine's sequence can only be matched
                final = rescored
        stats["runtime_s"] = deadline.elapsed_s()
        return SolverResult(Status.FEASIBLE, final.to_solution(), objective=final.cost, stats=stats)

    @staticmethod
    def _start(arrays: MeetingArrays, deadline: Deadline) -> Sequence:
        """The starting sequence: greedy with look-ahead when the limit affords it.

        The look-ahead construction costs about ``LOOKAHEAD_BREADTH`` plain greedy ones plus
        a layered pass (each O(n^3): seconds at n = 1000), so it is taken only when that
        leaves most of the time limit to the search; otherwise the plain greedy order with
        its exact informers (or, if even that does not fit, the plain greedy sequence).
        """
        t0 = time.perf_counter()
        plain = greedy_sequence(arrays, breadth=1)
        greedy_s = time.perf_counter() - t0
        if greedy_s * (LOOKAHEAD_BREADTH + 2) <= START_SHARE * deadline.remaining_s():
            return greedy_sequence(arrays, breadth=LOOKAHEAD_BREADTH, reoptimise_informers=True)
        if 2 * greedy_s <= START_SHARE * deadline.remaining_s():
            better = best_informers(arrays, plain.order)
            if better is not None and better.cost <= plain.cost:
                return better
        return plain

    def _descend_exact(self, arrays, order, deadline, rng, stats, timing) -> Sequence:
        """Descent with every move scored by the exact layered shortest path."""
        order = np.array(order, dtype=np.int64)
        table = new_table(arrays.n)
        cost = layered_suffix(arrays.points, arrays.can_meet, order, table, table, 0, math.inf)
        converged = False
        while not converged and not deadline.expired():
            # Size each kernel call so that it returns within a slice of the time left.
            budget = int(min(int(self.evals_per_call),
                             max(1.0, min(CALL_SLICE_S, deadline.remaining_s()) / timing["sec_per_eval"])))
            t0 = time.perf_counter()
            cost, evals, converged = descend(arrays.points, arrays.can_meet, order, table, cost,
                                             int(self.window), budget, int(rng.integers(len(order))))
            if evals >= 8:
                timing["sec_per_eval"] = max((time.perf_counter() - t0) / evals, 1e-9)
            stats["evaluations"] += int(evals)
        seq = best_informers(arrays, order)
        assert seq is not None
        return seq

    def _descend_reinsertion(self, arrays, seq: Sequence, deadline, rng, stats, timing) -> Sequence:
        """Re-insertion descent with fixed informers, alternated with exact informer choice."""
        order = seq.order.copy()
        informers = seq.informers.copy()
        cost = seq.cost
        while not deadline.expired():
            converged = False
            moves_total = 0
            while not converged and not deadline.expired():
                budget = int(max(1.0, min(CALL_SLICE_S, deadline.remaining_s()) / timing["sec_per_step"]))
                t0 = time.perf_counter()
                steps, moves, converged = reinsert_descent(
                    arrays.points, arrays.can_meet, order, informers, budget,
                    int(rng.integers(len(order))))
                if steps >= 8:
                    timing["sec_per_step"] = max((time.perf_counter() - t0) / steps, 1e-9)
                stats["evaluations"] += int(steps)
                moves_total += int(moves)
            cost = sequence_cost(arrays, informers, order)
            better = best_informers(arrays, order)
            if better is not None and better.cost < cost * (1 - IMPROVEMENT_TOL_REL):
                informers, cost = better.informers.copy(), better.cost
            elif moves_total == 0 or not converged:
                break
        return Sequence(order, informers, cost)
