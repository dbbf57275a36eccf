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
    A layered evaluation costs O(n^3) (10 ms at n = 200, 1 s at n = 1000), too slow for a
    neighbourhood of n^2 moves.  This engine keeps the other informers fixed and evaluates
    each move that takes one meeting out and re-inserts its informee at the best position
    with the best candidate informer available there; re-insertion at the same position is
    the move that changes a **single informer**.  An informee that informs later steps
    stays before them.  Each informee's candidates are the ``reinsertion_candidates``
    informers meeting it nearest to the current best path (:class:`Candidates`, renewed
    after improvements), so a step costs O(n * candidates) instead of O(n^2).  When the
    descent converges near the best, all informers are re-chosen exactly by the layered
    shortest path and the descent repeats while that helps.

Neighbour-list engine (n >= ``neighbour_lists_min_n``, default 150; :mod:`.neighbour_ils`)
    At n = 500 a round of the re-insertion engine (a full-scan descent plus an exact
    informer pass) took 1.5 s, so a 10 s search ran six rounds.  From this n, a trial
    runs rounds of m local double bridges, each
    followed by a don't-look-bit re-insertion descent that tries a candidate meeting point
    only next to the path points nearest to it, all in one numba kernel per round (about
    1 ms per kick at n = 500); a kick is kept when it shortens the path.  Rounds of
    m removal-insertion steps (``gtsp``'s glns kernel, one record-to-record walk within 1 %
    of the trial's best; options ``walk_steps_per_informee``, ``walk_threshold``) start
    each trial and then compete with the kick rounds, which take about as long, by their
    last gain (option ``lns_chunks``; without it a trial starts with one full-scan
    descent), and every few
    improving rounds the informers are re-chosen exactly (option ``informer_pass_rounds``).

Both descents run in numba kernels with budgets sized from measured speed, so control
returns to Python often enough to honour the time limit; every O(n^3) pass is predicted by
:class:`LayeredClock` and skipped when it would not fit.  Between descents the best is
kicked: by a random double bridge (``A B C D -> A C B D``, repaired if some informee would
precede all its possible informers, re-scored exactly) and, on the re-insertion engine, on
every other round by a burst of ``lns_per_kick`` removal-insertion steps of ``gtsp``'s glns
engine (:func:`lns_burst`; the former single step left the n = 100 ring instance 5 %
longer in the same time).
A trial ends after ``stall_rounds`` rounds without improving its best.  On the re-insertion
engine another trial then starts from the start sequence, until the time limit by default
(``restarts``): one instance's trials end up to 20 % apart at n = 100, so the best of
several beats one that stops early.  The exact-scoring engine stops at its first stall.
The search also stops when a stopping rule of docs/spec.md §10.3 fires (asked once per
round) or at the time limit (anytime: every new best is reported, and the best sequence so
far is returned).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np

from orderbench.solution import SolverResult, Status
from orderbench.stopping import StopReason
from orderbench.solver_api import BaseSolver, SolverTags
from orderbench.solvers.kit import options
from orderbench.solvers.kit.anytime import AnytimeReporter
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.kit.warm_up import warm_up_by_solving
from orderbench.solvers.propagation.common import MeetingArrays, Sequence, sequence_cost
from orderbench.solvers.propagation.greedy import greedy_sequence
from orderbench.solvers.propagation.gtsp_glns import (
    MAX_REMOVE,
    MAX_REMOVE_SHARE,
    candidate_table,
    lns_iterations,
)
from orderbench.solvers.propagation.gtsp_reduction import build_reduction
from orderbench.solvers.propagation.layered import best_informers, layered_suffix, new_table, repair_order
from orderbench.solvers.propagation.neighbour_ils import (
    descend_all,
    first_dependent,
    ils_rounds,
    neighbour_table,
)

#: Relative improvement a move must bring to be accepted (guards against float ties).
IMPROVEMENT_TOL_REL = 1e-12

#: Longest stretch (seconds) one descent kernel call may run before the time limit is
#: checked, once a full call of ``evals_per_call`` no longer fits SAFE_CALL_SHARE of it.
CALL_SLICE_S = 0.2
#: Largest factor by which one measurement may raise a kernel's time estimate.
MAX_SLOWDOWN = 4.0
#: Share of the time left that a full kernel call may be predicted to take.
SAFE_CALL_SHARE = 0.25

#: Candidates the look-ahead start construction scores at each step.
LOOKAHEAD_BREADTH = 8
#: Share of the time left that the start's exact informer choices may take.
START_SHARE = 0.25
#: Share of the time left that an exactly scored kick may take on the re-insertion engine.
KICK_SHARE = 0.5
#: Relative distance above the best within which a descent's end gets exact informers.
EXACT_INFORMERS_MARGIN = 0.01
#: Acceptance threshold of a kick's removal-insertion burst, relative to the burst's best.
BURST_THRESHOLD = 0.005
#: Largest share of the time left a renewal of the candidate informers may take.
RENEW_SHARE = 0.05
#: From this n on the re-insertion engine runs its kicks and descents with neighbour lists
#: (:mod:`.neighbour_ils`).
NEIGHBOUR_LISTS_MIN_N = 150
#: Longest segment of the neighbour-list engine's local double bridge.
MAX_SEGMENT = 30
#: Kicks of the neighbour-list engine per round, per informee (a round is the unit of
#: ``stall_rounds`` and of the stopping rules' iterations).
KICKS_PER_INFORMEE = 1.0
#: Rounds of the neighbour-list engine between two renewals of the candidate informers.
RENEW_EVERY_ROUNDS = 5
#: Removal-insertion steps of one walk round of the neighbour-list engine, per informee
#: (option ``walk_steps_per_informee``), and at least LNS_CHUNK_MIN.  Since the glns kernel
#: became five times faster a step costs about as much as a kick (0.9 against 0.75 ms at
#: n = 500), so m steps make a walk round as long as a kick round (m kicks), and the
#: operator choice, which compares the rounds' gains, compares like with like.
WALK_STEPS_PER_INFORMEE = 1.0
LNS_CHUNK_MIN = 8
#: Record-to-record threshold of the neighbour-list engine's walk, relative to the trial's
#: best (option ``walk_threshold``): the glns engine's starting threshold in ``gtsp``.  With
#: round 5's 0.5 % the walk stalled at +12 % on uniform-n500-s0 1.1 s after the start,
#: where ``gtsp``'s glns engine from the same start was at +8 % after 1.05 s and ended at
#: +3 %; with 1 % (and m-step rounds in both) the mean gap at n = 500 (10 s, eight
#: instances, one seed) fell from 5.8 % to 1.5 % (2 %: 2.1 %).
WALK_THRESHOLD = 0.01
#: Steps of the neighbour-list descent before the first kicks after removal-insertion
#: chunks, per informee (a handful of passes; the kicks descend further).
DESCENT_STEPS_PER_INFORMEE = 20
#: A trial of the neighbour-list engine starts with removal-insertion chunks while a chunk
#: shortens the path by at least this share (then the operators compete round by round).
WALK_MIN_GAIN = 0.005
#: Rounds after which the neighbour-list engine tries the operator it has not run again.
PROBE_EVERY = 4
#: Descent steps one kick of the neighbour-list engine may take, per informee.
STEPS_PER_KICK_PER_INFORMEE = 10
#: Conservative seconds per n^3 of a layered pass before one has been timed (about 1e-9
#: measured at n = 1000 on a loaded 2-core machine).
LAYERED_S_PER_CUBE = 2e-9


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
    # points[j, a] is u_aj (the array is bitwise symmetric), read along row j.
    dx = points[j, a, 0] - x
    dy = points[j, a, 1] - y
    return math.sqrt(dx * dx + dy * dy)


@numba.njit(cache=True)
def _take_out(points, order, informers, k, r_ord, r_inf, pos_of):  # pragma: no cover - numba
    """Take step ``k`` out of the sequence: the shared first half of both re-insertion kernels.

    Writes the other ``m - 1`` steps to ``r_ord``/``r_inf`` and each one's position there to
    ``pos_of`` (indexed by informee).  Returns ``(first_dep, removed)``: the first later
    step that step k's informee informs (``m`` if none; the informee must be put back
    before it) and the length the path saves without step k (its two legs minus the leg
    that joins its neighbours).
    """
    m = order.shape[0]
    j = order[k]
    first_dep = first_dependent(order, informers, k)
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
            pos_of[order[s]] = q
            q += 1
    return first_dep, removed


@numba.njit(cache=True)
def _put_back(order, informers, r_ord, r_inf, t, j, a):  # pragma: no cover - numba
    """Rebuild the sequence from the reduced one with informee ``j`` (informer ``a``) at ``t``."""
    q = 0
    for s in range(order.shape[0]):
        if s == t:
            order[s] = j
            informers[s] = a
        else:
            order[s] = r_ord[q]
            informers[s] = r_inf[q]
            q += 1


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
    r_ord = np.empty(max(m - 1, 1), dtype=np.int64)
    r_inf = np.empty_like(r_ord)
    pos_of = np.full(points.shape[0], -1, dtype=np.int64)  # filled by _take_out, unused here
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
        first_dep, removed = _take_out(points, order, informers, k, r_ord, r_inf, pos_of)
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
            _put_back(order, informers, r_ord, r_inf, best_t, j, best_a)
            moves += 1
            since_move = 0
        k = (k + 1) % m
    return examined, moves, True


@numba.njit(cache=True)
def reinsert_descent_candidates(points, order, informers, cand, ncand, max_steps,
                                offset):  # pragma: no cover - numba
    """:func:`reinsert_descent` with each informee's informers limited to its candidates.

    ``cand[j, :ncand[j]]`` are the informers that informee ``j`` may be given (each able to
    meet ``j``).  A step costs O(m * candidates) instead of O(m^2): for every candidate
    ``a`` only the positions after ``a``'s own step are tried, on contiguous arrays of the
    reduced path's points and legs.  The current informer of a step need not be a
    candidate: the move is measured against the path as it is.
    """
    m = order.shape[0]
    n = points.shape[0]
    r_ord = np.empty(max(m - 1, 1), dtype=np.int64)
    r_inf = np.empty_like(r_ord)
    lx = np.zeros(m)  # left end of the gap at position t (the origin for t = 0)
    ly = np.zeros(m)
    rx = np.zeros(m)  # right end (unused for t = m - 1: appending has none)
    ry = np.zeros(m)
    leg = np.zeros(m)
    pos_of = np.full(n, -1, dtype=np.int64)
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
        first_dep, removed = _take_out(points, order, informers, k, r_ord, r_inf, pos_of)
        for t in range(m):
            if t > 0:
                lx[t] = points[r_inf[t - 1], r_ord[t - 1], 0]
                ly[t] = points[r_inf[t - 1], r_ord[t - 1], 1]
            if t < m - 1:
                rx[t] = points[r_inf[t], r_ord[t], 0]
                ry[t] = points[r_inf[t], r_ord[t], 1]
                leg[t] = math.sqrt((rx[t] - lx[t]) ** 2 + (ry[t] - ly[t]) ** 2)
        last_t = min(first_dep - 1, m - 1)  # j stays before the steps it informs
        best = -1e-12 * max(removed, 1e-300) - 1e-15
        best_t = -1
        best_a = -1
        for c in range(ncand[j]):
            a = cand[j, c]
            first = 0 if a == 0 else pos_of[a] + 1
            x = points[j, a, 0]
            y = points[j, a, 1]
            inner = min(last_t, m - 2)
            for t in range(first, inner + 1):
                delta = (math.sqrt((x - lx[t]) ** 2 + (y - ly[t]) ** 2)
                         + math.sqrt((x - rx[t]) ** 2 + (y - ry[t]) ** 2) - leg[t] - removed)
                if delta < best:
                    best = delta
                    best_t = t
                    best_a = a
            if last_t == m - 1 and first <= m - 1:
                delta = math.sqrt((x - lx[m - 1]) ** 2 + (y - ly[m - 1]) ** 2) - removed
                if delta < best:
                    best = delta
                    best_t = m - 1
                    best_a = a
        if best_t >= 0 and not (best_t == k and best_a == informers[k]):
            _put_back(order, informers, r_ord, r_inf, best_t, j, best_a)
            moves += 1
            since_move = 0
        k = (k + 1) % m
    return examined, moves, True


def lns_burst(arrays: MeetingArrays, seq: Sequence, cand: tuple[np.ndarray, np.ndarray],
              rng: np.random.Generator, iterations: int, threshold: float) -> Sequence:
    """The kick of the re-insertion engine: ``iterations`` removal-insertion steps of
    ``gtsp``'s glns engine (:func:`~.gtsp_glns.lns_iterations`, record-to-record acceptance
    within ``threshold`` of the best) from ``seq``.

    Returns the burst's best if it is shorter than ``seq``, else the state the burst ended
    in (an accepted sequence near ``seq``: the kick).  Always a valid sequence: every
    accepted state of the glns kernel keeps the precedence.
    """
    m = len(seq.order)
    max_remove = int(min(m, max(3, min(MAX_REMOVE, round(MAX_REMOVE_SHARE * m)))))
    cur_o, cur_i = seq.order.copy(), seq.informers.copy()
    best_o, best_i = cur_o.copy(), cur_i.copy()
    lns_iterations(arrays.points, cand[0], cand[1], cur_o, cur_i, best_o, best_i,
                   int(iterations), max_remove, float(threshold), int(rng.integers(2**31 - 1)))
    found = Sequence(best_o, best_i, sequence_cost(arrays, best_i, best_o))
    if found.cost < seq.cost * (1 - IMPROVEMENT_TOL_REL):
        return found
    return Sequence(cur_o, cur_i, sequence_cost(arrays, cur_i, cur_o))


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


@dataclass(frozen=True)
class SearchSettings:
    """Options of :func:`iterated_local_search` (see :class:`PropagationLocalSearch`)."""

    stall_rounds: int = 20
    window: int = 40
    evals_per_call: int = 2000
    exact_scoring_max_n: int = 30
    max_kicks: int | None = None
    reinsertion_candidates: int = 40
    lns_per_kick: int = 30
    restarts: int | None = 0
    neighbour_lists_min_n: int = NEIGHBOUR_LISTS_MIN_N
    max_segment: int = MAX_SEGMENT
    lns_rounds: bool = False
    informer_pass_rounds: int = 0
    lns_chunks: bool = False
    walk_steps_per_informee: float = WALK_STEPS_PER_INFORMEE
    walk_threshold: float = WALK_THRESHOLD


class Candidates:
    """Each informee's candidate informers for the re-insertion engine (``None``: all).

    The ``per_informee`` informers whose meeting points lie nearest to a sequence's path
    (the ``gtsp`` reduction's rule, :func:`~.gtsp_reduction.build_reduction`), renewed from
    the best sequence after an improvement when that costs little of the time left.
    """

    def __init__(self, arrays: MeetingArrays, per_informee: int) -> None:
        self.arrays = arrays
        self.per_informee = per_informee
        self.table: tuple[np.ndarray, np.ndarray] | None = None
        self.build_s = 0.0

    def renew(self, seq: Sequence, deadline: Deadline) -> None:
        if self.per_informee <= 0 or self.per_informee >= self.arrays.n - 1:
            return
        if self.table is not None and self.build_s > RENEW_SHARE * deadline.remaining_s():
            return
        t0 = time.perf_counter()
        reduction = build_reduction(self.arrays, seq, self.per_informee)
        self.table = candidate_table(reduction, self.arrays.n)
        self.build_s = time.perf_counter() - t0


class LayeredClock:
    """Predicts the seconds of one exact informer choice (a layered pass, O(n^3)).

    Starts from a conservative :data:`LAYERED_S_PER_CUBE` per ``n^3`` and learns from every
    pass it times, so that the search never starts a pass that cannot end in time (one pass
    takes about a second at n = 1000).
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self.seconds = LAYERED_S_PER_CUBE * float(n) ** 3

    def fits(self, deadline: Deadline, share: float = 1.0) -> bool:
        """Whether a pass fits in ``share`` of the time left."""
        return self.seconds <= share * deadline.remaining_s()

    def best_informers(self, arrays: MeetingArrays, order: np.ndarray) -> Sequence | None:
        t0 = time.perf_counter()
        seq = best_informers(arrays, order)
        self.seconds = time.perf_counter() - t0
        return seq


def start_sequence(arrays: MeetingArrays, deadline: Deadline, clock: LayeredClock) -> Sequence:
    """The better of the plain and the look-ahead greedy, informers re-chosen when affordable.

    Both constructions run on the spatial grid (:mod:`.greedy_grid`, under a second at
    n = 1000); the exact informer choice is applied to the better of the two when a layered
    pass fits in :data:`START_SHARE` of the time left, and to the other one as well when
    a second pass still fits.
    """
    plain = greedy_sequence(arrays, breadth=1)
    look = greedy_sequence(arrays, breadth=LOOKAHEAD_BREADTH) if arrays.n > 2 else plain
    best = None
    for seq in sorted((plain, look), key=lambda q: q.cost):
        if best is not None and not clock.fits(deadline, START_SHARE):
            break
        if clock.fits(deadline, START_SHARE):
            better = clock.best_informers(arrays, seq.order)
            if better is not None and better.cost <= seq.cost:
                seq = better
        if best is None or seq.cost < best.cost:
            best = seq
    assert best is not None
    return best


def iterated_local_search(arrays: MeetingArrays, start: Sequence, deadline: Deadline,
                          rng: np.random.Generator, settings: SearchSettings,
                          reporter: AnytimeReporter, stats: dict,
                          candidate_informers: tuple[np.ndarray, np.ndarray] | None = None,
                          clock: LayeredClock | None = None,
                          restart_from: Sequence | None = None) -> Sequence:
    """Descents and kicks from ``start``; the best sequence found.

    Kicks are double bridges (exact-scoring engine, or all informers as candidates) or
    bursts of glns removal-insertion steps (:func:`lns_burst`, re-insertion engine with
    candidate informers).  ``candidate_informers`` (a :func:`~.gtsp_glns.candidate_table`)
    saves building the first candidate table; a step's informer need not be among them.
    ``clock`` (optional) carries the layered pass's measured time over from the caller.

    A trial kicks its own best (the anchor) and ends after ``settings.stall_rounds`` rounds
    without improving it; then another trial starts from ``restart_from`` (default:
    ``start``) until ``settings.restarts`` restarts are done.  None means: until the time
    limit or a stopping rule on the re-insertion engine, and no restart on the
    exact-scoring engine.

    The start and every improvement of the best are offered to ``reporter`` (so the trace
    ends at the returned sequence's cost), and ``reporter.should_stop`` is asked once per
    round.  ``stats`` receives ``rounds``, ``evaluations``, ``improvements``, ``restarts``
    and ``stopped_by`` (``stall``, ``time``, ``kicks``, ``rule`` or ``exhausted``).
    """
    exact = arrays.n <= settings.exact_scoring_max_n
    clock = clock if clock is not None else LayeredClock(arrays.n)
    for key in ("rounds", "evaluations", "improvements"):
        stats.setdefault(key, 0)
    stats["engine"] = "exact-scoring" if exact else "reinsertion"
    stats["stopped_by"] = "stall"
    timing = {"sec_per_eval": 2e-9 * arrays.n ** 3, "sec_per_step": 3e-9 * arrays.n ** 2,
              "sec_per_lns": 1e-8 * arrays.n * MAX_REMOVE * max(settings.reinsertion_candidates, 1)}
    best = current = anchor = start
    reporter.improved(best, best.cost)
    candidates = Candidates(arrays, 0 if exact else settings.reinsertion_candidates)
    if candidate_informers is not None and candidates.per_informee > 0:
        candidates.table = candidate_informers
    else:
        candidates.renew(best, deadline)
    stats.setdefault("restarts", 0)
    restart_from = start if restart_from is None else restart_from
    # None: until the time is up, on the re-insertion engine; the exact-scoring engine,
    # optimal on nearly every benchmark instance at its first stall, stops there.
    max_restarts = (settings.restarts if settings.restarts is not None
                    else (0 if exact else math.inf))
    stall = 0
    if reporter.should_stop(0):  # e.g. the start already meets a target or a bound
        stats["stopped_by"] = "rule"
        return best
    if not exact and arrays.n >= settings.neighbour_lists_min_n and candidates.table is not None:
        stats["engine"] = "neighbour-lists"
        best = _neighbour_search(arrays, best, deadline, rng, settings, reporter, stats, timing,
                                 clock, candidates, restart_from, max_restarts)
        return _rescored(arrays, best, deadline, clock, reporter)
    while True:
        if exact:
            current = _descend_exact(arrays, current.order, deadline, rng, settings, stats, timing)
        else:
            current = _descend_reinsertion(arrays, current, deadline, rng, settings, stats,
                                           timing, clock, candidates.table, anchor.cost)
        stats["rounds"] += 1
        if current.cost < anchor.cost * (1 - IMPROVEMENT_TOL_REL):
            anchor = current
            stall = 0
            if anchor.cost < best.cost * (1 - IMPROVEMENT_TOL_REL):
                best = anchor
                reporter.improved(best, best.cost)
                stats["improvements"] += 1
                candidates.renew(best, deadline)
        else:
            stall += 1
        if exact and len(best.order) <= 2:
            # A descent with swaps has tried every order of two informees: nothing is left.
            stats["stopped_by"] = "exhausted"
            reporter.stop(StopReason.EXHAUSTED)
            break
        if deadline.expired():
            stats["stopped_by"] = "time"
            break
        if reporter.should_stop(1):
            stats["stopped_by"] = "rule"
            break
        if stall >= settings.stall_rounds:
            if stats["restarts"] >= max_restarts:
                break
            # The landscape is rugged (seeds of one instance end 20 % apart at n = 100):
            # with time left, another trial from the restart point is worth more than
            # stopping; the best of all trials is kept.
            stats["restarts"] += 1
            anchor = current = restart_from
            stall = 0
            continue
        if settings.max_kicks is not None and stats["rounds"] > settings.max_kicks:
            stats["stopped_by"] = "kicks"
            break
        if candidates.table is not None and stats["rounds"] % 2 == 1:
            # Every other kick is a burst of glns removal-insertion steps: neither kick
            # alone is best on every family (double bridges on ring instances,
            # removal-insertion on the others at n = 100-500).
            current = _burst(arrays, anchor, candidates.table, rng, deadline, settings, timing)
            continue
        kicked_order = repair_order(arrays, double_bridge(anchor.order, rng))
        if not exact and not clock.fits(deadline, KICK_SHARE):
            stats["stopped_by"] = "time"
            break  # an exactly scored kick no longer fits: the best stays the answer
        kicked = clock.best_informers(arrays, kicked_order)
        assert kicked is not None  # a repaired order always has informers
        current = kicked
    return best if exact else _rescored(arrays, best, deadline, clock, reporter)


def _rescored(arrays, best: Sequence, deadline: Deadline, clock: LayeredClock,
              reporter: AnytimeReporter) -> Sequence:
    """``best`` with its exact best informers, when that pass fits the time left."""
    if clock.fits(deadline):
        rescored = clock.best_informers(arrays, best.order)
        if rescored is not None and rescored.cost < best.cost:
            best = rescored
            reporter.improved(best, best.cost)
    return best


def _neighbour_search(arrays, start: Sequence, deadline: Deadline, rng, settings: SearchSettings,
                      reporter: AnytimeReporter, stats: dict, timing: dict, clock: LayeredClock,
                      candidates: Candidates, restart_from: Sequence,
                      max_restarts: float) -> Sequence:
    """The re-insertion engine with neighbour lists (:mod:`.neighbour_ils`), n large.

    A round is one of two operators, each adopted when it shortens the trial's path:
    ``KICKS_PER_INFORMEE * m`` local double bridges, each followed by a don't-look-bit
    descent over neighbour lists (the kicks), or, with ``settings.lns_chunks``,
    ``settings.walk_steps_per_informee * m`` removal-insertion steps of the glns kernel
    (:func:`~.gtsp_glns.lns_iterations`) that continue one record-to-record walk
    (within ``settings.walk_threshold`` of the trial's best; the walk restarts from the trial
    when the kicks moved it), the walk's best adopted if shorter.  :class:`_OperatorChoice`
    runs the walk first, while a round of it gains :data:`WALK_MIN_GAIN` or more, then the
    operator whose last round gained more, trying the other one again after
    :data:`PROBE_EVERY` rounds without it (rounds of both take roughly the same time).
    Why the walk first: the kicks gain more per round from the greedy start, but end in a
    worse basin (measured at n = 500: from the glns engine's path the same kicks gained 6
    points in 5 s, from their own descended start 5.6 points in 7 s); the walk rebuilds the
    path's global structure, which a local double bridge cannot.  Before the first kicks
    after walk rounds, one neighbour-list descent of every informee.  Without
    ``lns_chunks`` a trial starts with a full-scan descent (the greedy path's long legs
    take insertions that no neighbour list of their end points sees) and runs kicks only.
    With
    ``settings.informer_pass_rounds`` the trial's informers are re-chosen exactly (a
    layered pass) at most every that many rounds, after an improvement.  A trial ends after
    ``stall_rounds`` rounds without improving its best; the next one starts from
    ``restart_from``.  Returns the best of all trials (reported as it improves).
    """
    best = start
    m = len(start.order)
    kicks_per_round = max(1, int(round(KICKS_PER_INFORMEE * m)))
    lns_per_round = max(LNS_CHUNK_MIN, int(round(settings.walk_steps_per_informee * m)))
    timing.setdefault("sec_per_kick", 2e-7 * m * MAX_SEGMENT)
    timing.setdefault("sec_per_list_step", 3e-8 * m)  # about 15 us at n = 500
    for key in ("kick_rounds", "lns_chunk_rounds", "walk_steps", "informer_pass_gains"):
        stats.setdefault(key, 0)
    seq = start
    renewed_at = stats["rounds"]
    while True:
        if settings.lns_chunks:
            cur = seq  # the removal-insertion chunks do the full descent's work, and more
        else:  # a full-scan descent (with exact informers when near the best)
            cur = _descend_reinsertion(arrays, seq, deadline, rng, settings, stats, timing,
                                       clock, candidates.table, best.cost)
        if cur.cost < best.cost * (1 - IMPROVEMENT_TOL_REL):
            best = cur
            reporter.improved(best, best.cost)
            stats["improvements"] += 1
        cand, ncand = candidates.table
        # The neighbour lists serve the kick rounds only: built when one starts and the
        # trial has changed since (a table took 26 ms at n = 500, and rebuilding it after
        # every improvement, walk rounds included, cost 0.7 s of a 10 s search).
        near = None
        cur_o, cur_i = cur.order.copy(), cur.informers.copy()
        trial_o, trial_i = cur_o.copy(), cur_i.copy()
        trial_cost = cur.cost
        stall = 0
        passed_at = stats["rounds"]  # the round of the trial's last exact informer pass
        choice = _OperatorChoice() if settings.lns_chunks else None
        walk_o, walk_i = trial_o.copy(), trial_i.copy()  # the removal-insertion walk's state
        walk_stale = False
        max_remove = int(min(m, max(3, min(MAX_REMOVE, round(MAX_REMOVE_SHARE * m)))))
        descended = choice is None  # the kicks expect a local optimum of the descent
        while True:
            if deadline.expired():
                stats["stopped_by"] = "time"
                return best
            before = trial_cost
            lns = choice is not None and choice.next_is_lns()
            r0 = time.perf_counter()
            if lns:
                stats["lns_chunk_rounds"] += 1
                found = trial_cost
                if walk_stale:  # the kicks moved the trial: walk on from there
                    walk_o[:] = trial_o
                    walk_i[:] = trial_i
                    walk_stale = False
                best_o, best_i = trial_o.copy(), trial_i.copy()
                iterations = _call_budget(lns_per_round, timing["sec_per_lns"], deadline)
                stats["walk_steps"] += iterations
                lns_iterations(arrays.points, cand, ncand, walk_o, walk_i, best_o, best_i,
                               iterations, max_remove, float(settings.walk_threshold),
                               int(rng.integers(2**31 - 1)))
                timing["sec_per_lns"] = _learn(timing["sec_per_lns"],
                                               (time.perf_counter() - r0) / iterations)
                chunk_cost = sequence_cost(arrays, best_i, best_o)
                if chunk_cost < trial_cost * (1 - IMPROVEMENT_TOL_REL):
                    trial_o[:] = best_o
                    trial_i[:] = best_i
                    cur_o[:] = trial_o
                    cur_i[:] = trial_i
                    found = chunk_cost
                    descended = False
            else:
                stats["kick_rounds"] += 1
                if near is None:
                    near = neighbour_table(arrays, Sequence(trial_o, trial_i, trial_cost), cand,
                                           ncand)
                if not descended:
                    budget = _call_budget(DESCENT_STEPS_PER_INFORMEE * m,
                                          timing["sec_per_list_step"], deadline)
                    t0 = time.perf_counter()
                    steps, _ = descend_all(arrays.points, cand, ncand, near, trial_o, trial_i,
                                           budget)
                    if steps >= 8:
                        timing["sec_per_list_step"] = _learn(timing["sec_per_list_step"],
                                                             (time.perf_counter() - t0) / steps)
                    stats["evaluations"] += int(steps)
                    cur_o[:] = trial_o
                    cur_i[:] = trial_i
                    descended = True
                kicks = _call_budget(kicks_per_round, timing["sec_per_kick"], deadline)
                t0 = time.perf_counter()
                _, found, _, steps = ils_rounds(
                    arrays.points, cand, ncand, near, cur_o, cur_i, trial_o, trial_i, kicks,
                    int(settings.max_segment), 0.0, int(rng.integers(2**31 - 1)),
                    STEPS_PER_KICK_PER_INFORMEE * m)
                round_s = time.perf_counter() - t0
                timing["sec_per_kick"] = _learn(timing["sec_per_kick"], round_s / kicks)
                stats["evaluations"] += int(steps)
            stats["rounds"] += 1
            if found < trial_cost * (1 - IMPROVEMENT_TOL_REL):
                trial_cost = found
                stall = 0
                if found < best.cost * (1 - IMPROVEMENT_TOL_REL):
                    best = Sequence(trial_o.copy(), trial_i.copy(),
                                    sequence_cost(arrays, trial_i, trial_o))
                    reporter.improved(best, best.cost)
                    stats["improvements"] += 1
                # Informers change as the path improves: renew the candidate informers
                # (when cheap) and the neighbour lists from the trial's best.
                # A candidate renewal (0.3 s at n = 500, as long as a third of a round) at
                # most every RENEW_EVERY_ROUNDS rounds (counted, not timed: a search that
                # ends by stalling stays reproducible from its seed).
                trial = Sequence(trial_o, trial_i, trial_cost)
                if stats["rounds"] - renewed_at >= RENEW_EVERY_ROUNDS:
                    before_table = candidates.table
                    candidates.renew(trial, deadline)
                    if candidates.table is not before_table:
                        cand, ncand = candidates.table
                        renewed_at = stats["rounds"]
                if (settings.informer_pass_rounds
                        and stats["rounds"] - passed_at >= settings.informer_pass_rounds
                        and clock.fits(deadline, KICK_SHARE)):
                    # The moves change one informer at a time; the layered pass re-chooses
                    # all of them for the trial's order (counted in rounds, not timed).
                    passed_at = stats["rounds"]
                    rescored = clock.best_informers(arrays, trial_o)
                    if rescored is not None and rescored.cost < trial_cost * (1 - IMPROVEMENT_TOL_REL):
                        trial_i[:] = rescored.informers
                        cur_o[:] = trial_o
                        cur_i[:] = trial_i
                        trial_cost = rescored.cost
                        stats["informer_pass_gains"] += 1
                        walk_stale = True
                        trial = Sequence(trial_o, trial_i, trial_cost)
                        if trial_cost < best.cost * (1 - IMPROVEMENT_TOL_REL):
                            best = Sequence(trial_o.copy(), trial_i.copy(),
                                            sequence_cost(arrays, trial_i, trial_o))
                            reporter.improved(best, best.cost)
                near = None  # stale: rebuilt from the trial before the next kick round
            else:
                stall += 1
            if choice is not None:
                choice.record(lns, (before - trial_cost) / before)
                walk_stale = walk_stale or (not lns and trial_cost < before)
            if settings.lns_rounds and stats["rounds"] % 2 == 1:
                kicked = _burst(arrays, Sequence(trial_o, trial_i, trial_cost), (cand, ncand), rng, deadline,
                                settings, timing)
                cur_o, cur_i = kicked.order.copy(), kicked.informers.copy()
            if reporter.should_stop(1):
                stats["stopped_by"] = "rule"
                return best
            if settings.max_kicks is not None and stats["rounds"] > settings.max_kicks:
                stats["stopped_by"] = "kicks"
                return best
            if stall >= settings.stall_rounds:
                break
        if stats["restarts"] >= max_restarts:
            return best
        stats["restarts"] += 1
        seq = restart_from


class _OperatorChoice:
    """Which operator the next round of the neighbour-list engine runs.

    Removal-insertion rounds while each gains at least :data:`WALK_MIN_GAIN` (relative
    length); afterwards the operator whose last round gained more, the other again once it
    has not run for :data:`PROBE_EVERY` rounds (its gain may have changed).  Gains are
    relative lengths, not rates in time, so a search that ends by stalling stays
    reproducible from its seed.
    """

    def __init__(self) -> None:
        self.gain = {True: math.inf, False: math.inf}
        self.last = {True: -math.inf, False: -math.inf}
        self.rounds = 0
        self.walking = True

    def next_is_lns(self) -> bool:
        if self.walking and self.gain[True] >= WALK_MIN_GAIN:
            return True
        self.walking = False
        for lns in (False, True):
            if self.rounds - self.last[lns] > PROBE_EVERY:
                return lns
        return self.gain[True] > self.gain[False]

    def record(self, lns: bool, gain: float) -> None:
        self.gain[lns] = gain
        self.last[lns] = self.rounds
        self.rounds += 1


def _burst(arrays, best: Sequence, cand, rng, deadline: Deadline, settings: SearchSettings,
           timing: dict, steps: int | None = None, threshold: float = BURST_THRESHOLD) -> Sequence:
    """An :func:`lns_burst` of ``steps`` (default ``settings.lns_per_kick``) steps from the
    best (fewer near the deadline), acceptance within ``threshold`` of the burst's best.
    Neither depends on the clock while the burst fits easily, so a search that stops by
    stalling stays reproducible from its seed."""
    steps = settings.lns_per_kick if steps is None else steps
    iterations = _call_budget(steps, timing["sec_per_lns"], deadline)
    t0 = time.perf_counter()
    out = lns_burst(arrays, best, cand, rng, iterations, threshold)
    timing["sec_per_lns"] = _learn(timing["sec_per_lns"], (time.perf_counter() - t0) / iterations)
    return out


def _learn(previous_s: float, measured_s: float) -> float:
    """A kernel's new seconds per unit: the measurement, but at most :data:`MAX_SLOWDOWN`
    times the previous estimate (a first call that loads or compiles the kernel would
    otherwise make the next budgets, and so the search, depend on that one-off cost)."""
    return max(min(measured_s, MAX_SLOWDOWN * previous_s), 1e-9)


def _call_budget(per_call: int, unit_s: float, deadline: Deadline) -> int:
    """Evaluations (or steps) of the next kernel call.

    ``per_call`` while such a call is predicted to end well within the time left, so that
    the calls, and the random offsets drawn per call, do not depend on the clock (a search
    that stops by stalling is reproducible from its seed, even when the first call's time
    includes loading numba's cache); near the deadline a slice of the time left.
    """
    left_s = deadline.remaining_s()
    if per_call * unit_s <= SAFE_CALL_SHARE * left_s:
        return int(per_call)
    return int(min(per_call, max(1.0, min(CALL_SLICE_S, left_s) / unit_s)))


def _descend_exact(arrays, order, deadline, rng, settings, stats, timing) -> Sequence:
    """Descent with every move scored by the exact layered shortest path."""
    order = np.array(order, dtype=np.int64)
    table = new_table(arrays.n)
    cost = layered_suffix(arrays.points, arrays.can_meet, order, table, table, 0, math.inf)
    converged = False
    while not converged and not deadline.expired():
        budget = _call_budget(settings.evals_per_call, timing["sec_per_eval"], deadline)
        t0 = time.perf_counter()
        cost, evals, converged = descend(arrays.points, arrays.can_meet, order, table, cost,
                                         int(settings.window), budget, int(rng.integers(len(order))))
        if evals >= 8:
            timing["sec_per_eval"] = _learn(timing["sec_per_eval"], (time.perf_counter() - t0) / evals)
        stats["evaluations"] += int(evals)
    seq = best_informers(arrays, order)
    assert seq is not None
    return seq


def _descend_reinsertion(arrays, seq: Sequence, deadline, rng, settings, stats, timing, clock,
                         cand, best_cost: float = math.inf) -> Sequence:
    """Re-insertion descent with fixed informers, alternated with exact informer choice.

    ``cand`` is a candidate table ``(cand, ncand)`` or None (every informer is tried).  The
    exact informer choice (O(n^3)) is spent only on descents that end within
    :data:`EXACT_INFORMERS_MARGIN` of ``best_cost``: it rarely closes a larger gap.
    """
    order = seq.order.copy()
    informers = seq.informers.copy()
    cost = seq.cost
    while not deadline.expired():
        converged = False
        moves_total = 0
        while not converged and not deadline.expired():
            budget = _call_budget(settings.evals_per_call, timing["sec_per_step"], deadline)
            t0 = time.perf_counter()
            offset = int(rng.integers(len(order)))
            if cand is None:
                steps, moves, converged = reinsert_descent(
                    arrays.points, arrays.can_meet, order, informers, budget, offset)
            else:
                steps, moves, converged = reinsert_descent_candidates(
                    arrays.points, order, informers, cand[0], cand[1], budget, offset)
            if steps >= 8:
                timing["sec_per_step"] = _learn(timing["sec_per_step"], (time.perf_counter() - t0) / steps)
            stats["evaluations"] += int(steps)
            moves_total += int(moves)
        cost = sequence_cost(arrays, informers, order)
        if not clock.fits(deadline):
            break  # the exact informer choice would overrun the limit
        if cost > best_cost * (1 + EXACT_INFORMERS_MARGIN):
            break
        better = clock.best_informers(arrays, order)
        if better is not None and better.cost < cost * (1 - IMPROVEMENT_TOL_REL):
            informers, cost = better.informers.copy(), better.cost
        elif moves_total == 0 or not converged:
            break
    return Sequence(order, informers, cost)


class PropagationLocalSearch(BaseSolver):
    """Iterated local search on the informee order with exact informer scoring.

    Parameters
    ----------
    stall_rounds : int
        Stop after this many perturbation rounds without improvement of the best (100: at
        n = 100 a round takes about 20 ms, and 20 rounds left results 5-20 % apart between
        seeds on ring instances).
    window : int
        Largest distance between the positions a move touches.
    evals_per_call : int
        Move evaluations per kernel call between time checks.
    exact_scoring_max_n : int
        Up to this n every move is scored exactly; above it the re-insertion engine runs.
    max_kicks : int, optional
        Stop after this many kicks (perturbations, >= 0) even if the search still
        improves; same option, same meaning, as problem A's ``local-search``.
    reinsertion_candidates : int
        The re-insertion engine gives each informee one of this many candidate informers
        (those meeting it nearest to the current path); 0 tries every informer.
    lns_per_kick : int
        Removal-insertion steps of every other kick of the re-insertion engine (30: on
        the ring instance ring-n100-s2, 200 rounds with 30 ended 7 % shorter on average
        over five seeds than with 100, in half the time; the former single step, given
        the same time (400 rounds), ended 5 % longer).
    restarts : int, optional
        After ``stall_rounds`` rounds without improvement a new trial starts from the start
        sequence, at most this many times; 0 stops at the first stall.  None (the
        default): until the time limit or a stopping rule on the re-insertion engine
        (n > ``exact_scoring_max_n``), none on the exact-scoring engine.  Same seed, same
        answer when the search ends by stalling (a finite number of restarts, or n <=
        ``exact_scoring_max_n``).
    lns_chunks : bool
        From ``neighbour_lists_min_n`` on, rounds of removal-insertion steps (the shared
        glns kernel) compete with the rounds of kicks, and a trial starts with them (see
        :func:`_neighbour_search`).  At n = 500 with 10 s (four families' seed-0
        instances, with ``informer_pass_rounds`` 5, load 3-5) the mean gap went from
        10.5 % to 6.6 % over solver seeds 0-2 (``gtsp``: 6.2 %), and from 9.97 % to
        7.14 % over seeds 0-1 in ``results/benchmarks/gtsp_round4_10s.md`` (``gtsp``:
        5.27 %); false runs the kicks alone after a full-scan descent.
    informer_pass_rounds : int
        From ``neighbour_lists_min_n`` on, the trial's informers are re-chosen exactly (a
        layered pass, 0.27 s at n = 500) at most every this many rounds after an
        improvement; 0 never (alone it measured no gain, 10.1 % against 10.5 %).
    neighbour_lists_min_n : int
        From this n on (150) the re-insertion engine runs its kicks and descents with
        neighbour lists (:mod:`.neighbour_ils`) and walk rounds compete with them.
    max_segment : int
        Longest segment of the neighbour-list engine's local double bridge (30).
    lns_rounds : bool
        Every other round of the re-insertion engine ends with a burst of removal-insertion
        steps from the trial (default false).
    walk_steps_per_informee : float
        From ``neighbour_lists_min_n`` on, removal-insertion steps of one walk round, per
        informee (1.0: a walk round then takes about as long as a kick round; round 5's
        0.1 made it a tenth as long, so it gained less per round and lost the operator
        choice to the kicks after about 1 s of walking; see docs/propagation-solvers.md,
        round 6).
    walk_threshold : float
        From ``neighbour_lists_min_n`` on, the walk accepts a state within this share of
        the trial's best (record-to-record travel; 0.01; round 5 had 0.005, the threshold
        of the re-insertion engine's bursts).
    """

    name = "local-search"
    # 2: the neighbour-list engine (local double bridges + don't-look-bit descents) from n = 150.
    # 3: removal-insertion rounds compete with the kicks there; exact informer passes.
    # 4: those rounds run the glns kernel, now five times faster (sqrt, contiguous points).
    # 5: walk rounds of m removal-insertion steps (were 0.1 m) within 1 % of the trial's best
    # (was 0.5 %); neighbour lists built only for kick rounds.
    version = "5"
    # Seeded, not deterministic: its kicks and removal-insertion steps draw from the seed,
    # so other seeds give other results (the harness runs every seed asked for), and above
    # n = 30 it restarts until the time limit.
    tags = SolverTags(problems=frozenset({"propagation"}), exact=False, deterministic=False,
                      anytime=True)

    @classmethod
    def warm_up(cls) -> None:
        # The re-insertion engine (n > 30, with its glns kicks) and the neighbour-list engine
        # (n >= 150, which replaces those kicks) on n = 12 with the switches moved down, and
        # fewer candidate informers than agents (with 40 of 11 every informer is one): the
        # harness's warm-up solves (n <= 40) reach neither with candidates.  Then the
        # re-insertion engine with every informer a candidate (reinsertion_candidates 0, as
        # at 31 <= n <= 41 by default), whose descent the other solves never call.
        for neighbour_lists_min_n in (3, NEIGHBOUR_LISTS_MIN_N):
            warm_up_by_solving(cls(exact_scoring_max_n=2, reinsertion_candidates=3,
                                   neighbour_lists_min_n=neighbour_lists_min_n), "propagation")
        warm_up_by_solving(cls(exact_scoring_max_n=2, reinsertion_candidates=0), "propagation")

    def __init__(self, stall_rounds: int = 100, window: int = 40, evals_per_call: int = 2000,
                 exact_scoring_max_n: int = 30, max_kicks: int | None = None,
                 reinsertion_candidates: int = 40, lns_per_kick: int = 30,
                 restarts: int | None = None,
                 neighbour_lists_min_n: int = NEIGHBOUR_LISTS_MIN_N,
                 max_segment: int = MAX_SEGMENT, lns_rounds: bool = False,
                 informer_pass_rounds: int = 5, lns_chunks: bool = True,
                 walk_steps_per_informee: float = WALK_STEPS_PER_INFORMEE,
                 walk_threshold: float = WALK_THRESHOLD) -> None:
        self.walk_threshold = walk_threshold
        self.lns_chunks = lns_chunks
        self.walk_steps_per_informee = walk_steps_per_informee
        self.lns_rounds = lns_rounds
        self.informer_pass_rounds = informer_pass_rounds
        self.stall_rounds = stall_rounds
        self.window = window
        self.evals_per_call = evals_per_call
        self.exact_scoring_max_n = exact_scoring_max_n
        self.max_kicks = max_kicks
        self.reinsertion_candidates = reinsertion_candidates
        self.lns_per_kick = lns_per_kick
        self.restarts = restarts
        self.neighbour_lists_min_n = neighbour_lists_min_n
        self.max_segment = max_segment

    def settings(self) -> SearchSettings:
        """The validated options."""
        for opt in ("stall_rounds", "window", "evals_per_call", "lns_per_kick", "max_segment"):
            options.integer(self.name, opt, getattr(self, opt), minimum=1)
        return SearchSettings(
            stall_rounds=int(self.stall_rounds), window=int(self.window),
            evals_per_call=int(self.evals_per_call),
            exact_scoring_max_n=options.integer(self.name, "exact_scoring_max_n",
                                                self.exact_scoring_max_n, minimum=0),
            max_kicks=options.optional_integer(self.name, "max_kicks", self.max_kicks, minimum=0),
            reinsertion_candidates=options.integer(self.name, "reinsertion_candidates",
                                                   self.reinsertion_candidates, minimum=0),
            lns_per_kick=int(self.lns_per_kick),
            restarts=options.optional_integer(self.name, "restarts", self.restarts, minimum=0),
            neighbour_lists_min_n=options.integer(self.name, "neighbour_lists_min_n",
                                                  self.neighbour_lists_min_n, minimum=0),
            max_segment=int(self.max_segment),
            lns_rounds=options.flag(self.name, "lns_rounds", self.lns_rounds),
            informer_pass_rounds=options.integer(self.name, "informer_pass_rounds",
                                                 self.informer_pass_rounds, minimum=0),
            lns_chunks=options.flag(self.name, "lns_chunks", self.lns_chunks),
            walk_steps_per_informee=options.number(
                self.name, "walk_steps_per_informee", self.walk_steps_per_informee,
                minimum=0.0, minimum_exclusive=True),
            walk_threshold=options.number(self.name, "walk_threshold", self.walk_threshold,
                                          minimum=0.0))

    def _solve(self, problem, *, time_limit_s, seed, progress):
        settings = self.settings()
        deadline = Deadline(time_limit_s, reserve_share=0.03)
        rng = rng_from_seed(seed)
        arrays = MeetingArrays.from_problem(problem)
        reporter = AnytimeReporter(progress, Sequence.to_solution)
        clock = LayeredClock(arrays.n)
        start = start_sequence(arrays, deadline, clock)
        stats: dict = {"start_cost": start.cost}
        best = iterated_local_search(arrays, start, deadline, rng, settings, reporter, stats,
                                     clock=clock)
        stats["runtime_s"] = deadline.elapsed_s()
        return SolverResult(Status.FEASIBLE, best.to_solution(), objective=best.cost, stats=stats)
