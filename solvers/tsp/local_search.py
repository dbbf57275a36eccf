"""Iterated local search: chained Lin-Kernighan + Or-opt on alpha-nearness candidates.

The tour is an array with a position index (:mod:`~orderbench.solvers.tsp.lk_tour`).
The local search (:mod:`~orderbench.solvers.tsp.lk_moves`) takes active nodes from a
queue (don't-look bits) and tries, from each, a Lin-Kernighan chain of 2-opt flips
(breadth 5 and 3 at the first two levels, depth :data:`~orderbench.solvers.tsp.lk_moves.LK_MAX_DEPTH`;
depth 1 is 2-opt, depth 2 the sequential 3-opt moves) and then an Or-opt move (a
segment of 1-3 nodes reinserted in either orientation).  Moves look only at each node's
candidate list: its ``neighbours`` alpha-nearest nodes (Helsgaun's measure, after a
Held-Karp subgradient ascent, :mod:`~orderbench.solvers.tsp.lk_alpha`) or its nearest ones.
The outer loop is an iterated local search (chained LK): a double-bridge segment-swap
kick (:mod:`~orderbench.solvers.tsp.lk_kicks`), local search from the kicked nodes, and
acceptance unless the tour got longer; it runs in trials that restart from the best
tour and are merged into it (below).  Open paths run on the dummy-node matrix of
:mod:`orderbench.solvers.tsp.tours`.

**Trials.**  Chained LK from one tour settles, on some instances, in a deep local optimum
that no single kick leaves: on pr1002 one seed reached 0.298 % above the optimum after
1.7 s and was still there after 10 s (95,000 kicks later).  So the search runs in
trials.  A trial ends after :data:`RESTART_AFTER` kicks without a shorter tour.  Its
tour is then merged with the best one by partition crossover
(:mod:`~orderbench.solvers.tsp.lk_merge`: in every region where the two differ and both
cross the region's boundary in the same way, the shorter of the two versions); the
child is polished by the local search from the nodes whose edges changed and kept if it
is shorter than the best.  The next trial starts from the best tour with
:data:`RESTART_KICKS` kicks that are kept whatever their length (each followed by the
local search: a walk among local optima that re-optimises the regions it touches), and
then goes on as chained LK.  The best tour over all trials is returned.  Restarts and
merges happen inside the compiled chunk at fixed kick counts, so with ``max_kicks``
the result still depends on the seed only.  Measured on pr1002 (10 CPU s per run,
6 seeds, load 4-7, mean gap to the optimum): without trials 0.225 %; with
(after, kicks) = (2000, 100) 0.162 %, (1000, 100) 0.107 %, (2000, 30) 0.232 %,
(2000, 300) 0.089 % (the default), (4000, 100) 0.166 %, (1000, 300) 0.178 %,
(2000, 1000) 0.149 %, (1000, 1000) 0.128 %.  Between the trial settings the
differences are within the seed-to-seed noise (single runs end at 0, 0.16, 0.25 or
0.3 %); all of them beat a single chain.  Merges improve the best tour rarely (0 or 1
per 10 s run on pr1002): most of the gain is the restarts.

**Start.**  The first tour is greedy edge on the candidate lists for a closed tour
(:func:`~orderbench.solvers.tsp.construct.greedy_edge_tour`: 17 % above pr1002's
optimum against 28 % for nearest neighbour) and nearest neighbour for an open path (see
:data:`CONSTRUCTIONS` for why); then one descent from every node.  Measured with 1 CPU s,
6 seeds: pr1002 0.43 % (greedy) and 0.46 % (nearest neighbour), rat783 0.10 % and
0.08 %, uniform n = 1000 0.027 % and 0.033 %: within the noise.  Where the first
seconds go at n = 1000 (the stats of every run: ``candidates_s``, ``construction_s``,
``descent_s``, ``kicks_s``): the alpha ascent about 0.14 CPU s (60 steps, capped at
:data:`ASCENT_SHARE` of the limit on the search's clock), greedy 1-10 ms, the first
descent 0.04 s, and the rest kicks (7,000-9,000 per CPU second).  So at 2 s the search
is kick-bound: what a shorter limit loses is kicks.

After a failed LK chain the search tries the pure 3-opt *or3* move
(:func:`~orderbench.solvers.tsp.lk_moves.or3_move`: t4 on the side of t3 that a flip
cannot take, so any two adjacent paths can be swapped) and then Or-opt.  Anytime
reporting (docs/spec.md §10) goes through an optional
:class:`~orderbench.solvers.kit.anytime.AnytimeReporter`, per chunk of kicks
(:class:`_IncumbentFeed`).

What was measured, side by side (TSPLIB pr1002, closed tours, with a deadline on this
process's CPU time so that the shared machine's load of 4-6 on 2 cores does not decide;
mean gap to the optimum over seeds):

- or3 on/off, 2 CPU s, 4 seeds: 0.375 % / 0.495 %.
- Kicks: half random-walk and half segment kicks (``walk_share = 0.5``, the default)
  against segment kicks only: 0.203 % / 0.319 % with 10 CPU s (7 seeds), 0.286 % /
  0.384 % with 2 CPU s (6 seeds); all walk kicks: 0.65 % (10 CPU s); on rat783 and
  uniform n = 1000 no difference at 2 CPU s (0.04 % both).  Walk kicks are cheaper (about
  twice the kicks per second), and they reconnect parts of the tour that are near in the
  plane but far apart along the tour, which segment kicks never do; without them many
  seeds end in the same deep local optimum (0.318 % above pr1002's optimum).  (An
  earlier version, without or3, measured walk kicks worse at 2 s of wall-clock time.)
- Not kept: depth 5-7 instead of 10 (more kicks, the same gaps within the noise);
  breadths (5, 5, 3) and (8, 5, 3) (fewer kicks, no better); 5, 8 or 10 candidates
  instead of 6 (within the noise); more ascent steps (60 steps already miss only 12 of
  pr1002's 2004 optimal edge ends with 6 candidates, 600 steps the same); accepting tours
  up to 0.01 or 0.03 average edges longer than the best (0.33 % and 0.26 %, 10 CPU s,
  3 seeds; an earlier session measured 0.29-0.57 % with 0.1-0.3); a restart walk (20
  kicks accepted whatever their length) after 10,000 kicks without improvement (no
  better on the two seeds measured);
  evaluating the first two LK levels without flipping the array (same speed: the cost of
  a failed LK search, about 10 us at n = 1000, is its search tree, not the flips).

Why numba: the inner loops are branchy scalar code (candidate scans, early exits, array
reversals) that numpy cannot vectorise.  The kernels are compiled with ``cache=True`` and
warmed up when this module is imported (several seconds the first time on a machine,
about a second from the on-disk cache), so compilation happens before any solver's
clock starts.

References
----------
S. Lin and B. W. Kernighan, "An effective heuristic algorithm for the traveling-salesman
problem", Operations Research 21, 1973.  O. Martin, S. W. Otto, E. W. Felten, "Large-step
Markov chains for the traveling salesman problem", Complex Systems 5, 1991.  D. S. Johnson
and L. A. McGeoch, "The traveling salesman problem: a case study in local optimization",
1997.  K. Helsgaun, "An effective implementation of the Lin-Kernighan traveling salesman
heuristic", EJOR 126, 2000.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numba as nb
import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.kit.anytime import AnytimeReporter
from orderbench.solvers.kit.deadline import MONOTONIC_CLOCK, Deadline
from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.tsp.construct import _nearest_neighbour, greedy_edge_tour
from orderbench.solvers.tsp.held_karp import held_karp
from orderbench.solvers.tsp.lk_alpha import alpha_lists
from orderbench.solvers.tsp.lk_kicks import KICK_RANDOMS, kick_positions, swap_after_cuts
from orderbench.solvers.tsp.lk_merge import partition_crossover
from orderbench.solvers.tsp.lk_moves import LK_BREADTH, LK_MAX_DEPTH, local_search
from orderbench.solvers.tsp.lk_tour import push
from orderbench.stopping import StopReason
from orderbench.solvers.tsp.tours import (
    TspResult,
    check_distance_matrix,
    check_start,
    dummy_matrix,
    dummy_penalty,
    order_length,
    path_to_tour,
    rotate_tour,
    tour_to_path,
)

#: Starting tours (``construction``) when no initial order is given.  ``"auto"``: greedy
#: for a closed tour, nearest neighbour for an open path.  On an open path a greedy start
#: can leave an outlying node inside the path with two long edges where the best path
#: ends at it with one (``uniform-n1000-s1``: node 62, edges of 367 and 382 where the
#: average is 1): moving the end of the path there takes an edge to the dummy node, whose
#: cost (the penalty of :func:`~orderbench.solvers.tsp.tours.dummy_penalty`) no positive-
#: gain LK step or candidate-list Or-opt move takes, and the path stayed 25 % above the
#: best known after 2 s.  Nearest neighbour visits such outliers last.
CONSTRUCTIONS = ("auto", "greedy", "nearest-neighbour")
#: Below this many nodes the local search hands over to Held-Karp (exact and instant).
SMALL_N = 8
#: Longest segment a double-bridge kick moves.
KICK_SEGMENT_MAX = 50
#: Nodes searched between two looks at the clock during the first descent.
DESCENT_SLICE = 200
#: Most of the time limit the alpha ascent may take.
ASCENT_SHARE = 0.1
#: Default acceptance slack, in average edge lengths above the best tour.
ACCEPT_SLACK = 0.0
#: Default fraction of random-walk kicks (the others are segment kicks).
WALK_SHARE = 0.5
#: Kicks without a shorter tour after which a trial ends (see the module docstring).
RESTART_AFTER = 2000
#: Kicks kept whatever their length at the start of a trial (from the best tour).
RESTART_KICKS = 300
#: Most of the run that reporting incumbents may take.  A report builds a Solution of n
#: meetings (about 1-2 ms at n = 1000, far more than a 10 ms chunk's bookkeeping), so
#: after a report taking r seconds the next waits until r / REPORT_SHARE seconds have
#: passed; improvements in between are reported together with the next one.
REPORT_SHARE = 0.01

@nb.njit(cache=True)
def _cycle_length(dist, t):
    m = t.shape[0]
    total = dist[t[m - 1], t[0]]
    for i in range(m - 1):
        total += dist[t[i], t[i + 1]]
    return total


@nb.njit(cache=True)
def _polish(dist, neigh, t, pos, tour, queue, inq, state, eps, max_depth, breadths, use_or3):
    """Load ``tour`` into (t, pos), search from the nodes whose tour edges changed, and
    return its length."""
    m = t.shape[0]
    old_next = np.empty(m, dtype=np.int64)
    old_prev = np.empty(m, dtype=np.int64)
    for i in range(m):
        old_next[t[i]] = t[(i + 1) % m]
        old_prev[t[i]] = t[i - 1]
    t[:] = tour
    for i in range(m):
        pos[t[i]] = i
    for i in range(m):
        v = t[i]
        a = t[(i + 1) % m]
        b = t[i - 1]
        if not ((a == old_next[v] and b == old_prev[v]) or (a == old_prev[v] and b == old_next[v])):
            push(queue, inq, state, v)
    local_search(dist, neigh, t, pos, queue, inq, state, eps, max_depth, breadths, -1, use_or3)
    return _cycle_length(dist, t)


@nb.njit(cache=True)
def _end_trial(dist, neigh, t, pos, saved_t, saved_pos, best_t, best, queue, inq, state,
               eps, max_depth, breadths, use_or3, trial):
    """Merge the trial's tour (``t``) into the best by partition crossover, keep the
    child if it is shorter than the best, and restart from the best (module docstring)."""
    if trial[2] > 0:
        mine = t.copy()
        for first in range(2):
            if first == 0:
                child, gain, switched = partition_crossover(dist, best_t, mine, eps)
            else:
                child, gain, switched = partition_crossover(dist, mine, best_t, eps)
            if switched == 0:
                continue
            length = _polish(dist, neigh, t, pos, child, queue, inq, state, eps, max_depth,
                             breadths, use_or3)
            if length < best[0] - eps:
                best[0] = length
                best_t[:] = t
                trial[3] += 1
    trial[2] += 1
    t[:] = best_t
    for i in range(t.shape[0]):
        pos[t[i]] = i
    saved_t[:] = t
    saved_pos[:] = pos
    return best[0]


@nb.njit(cache=True)
def _ils_chunk(dist, neigh, t, pos, saved_t, saved_pos, best_t, best, queue, inq, state,
               kicks, cur_len, eps, seg_max, max_depth, breadths, walk_share, slack, use_or3,
               trial, restart_after, restart_kicks):
    """Apply ``len(kicks)`` kick + local search steps; returns (length, accepted kicks).

    A kicked and re-optimised tour is kept when it is not longer than the current one, or
    not longer than the best so far (``best[0]``, tour ``best_t``) plus ``slack``.

    Row r of ``kicks`` holds the random numbers of kick r; its first entry also decides
    between a random-walk kick (below ``walk_share``) and a segment kick.

    Trials (module docstring): ``trial`` = [kicks since the current tour last got shorter,
    perturbation kicks left, trials ended, improving merges] carries over chunks.  After
    ``restart_after`` kicks without improvement (0: never) the trial ends
    (:func:`_end_trial`) and the next one starts from the best tour with
    ``restart_kicks`` kicks that are kept whatever their length.
    """
    m = t.shape[0]
    accepted = 0
    buf = np.empty(m, dtype=np.int64)
    for r in range(kicks.shape[0]):
        walk = kicks[r, KICK_RANDOMS] < walk_share
        i1, i2, i3 = kick_positions(t, pos, neigh, kicks[r], walk, seg_max)
        if i1 < 0:
            # No kick (its cuts coincided): counts as a kick that changed nothing.
            if trial[1] > 0:
                trial[1] -= 1
                continue
            trial[0] += 1
            if restart_after > 0 and trial[0] >= restart_after:
                cur_len = _end_trial(dist, neigh, t, pos, saved_t, saved_pos, best_t, best,
                                     queue, inq, state, eps, max_depth, breadths, use_or3,
                                     trial)
                trial[0] = 0
                trial[1] = restart_kicks
            continue
        a, b, c, d, e, f = swap_after_cuts(t, pos, buf, i1, i2, i3)
        kick = (dist[a, d] + dist[e, b] + dist[c, f]
                - dist[a, b] - dist[c, d] - dist[e, f])
        for v in (a, b, c, d, e, f):
            push(queue, inq, state, v)
        delta = kick + local_search(dist, neigh, t, pos, queue, inq, state, eps, max_depth,
                                    breadths, -1, use_or3)
        new_len = cur_len + delta
        perturbing = trial[1] > 0
        if perturbing or delta <= 0.0 or new_len <= best[0] + slack:
            cur_len = new_len
            accepted += 1
            saved_t[:] = t
            saved_pos[:] = pos
            if new_len < best[0] - eps:
                best[0] = new_len
                best_t[:] = t
        else:
            t[:] = saved_t
            pos[:] = saved_pos
        if perturbing:
            trial[1] -= 1
            continue
        if delta < -eps:
            trial[0] = 0
        else:
            trial[0] += 1
        if restart_after > 0 and trial[0] >= restart_after:
            cur_len = _end_trial(dist, neigh, t, pos, saved_t, saved_pos, best_t, best,
                                 queue, inq, state, eps, max_depth, breadths, use_or3, trial)
            trial[0] = 0
            trial[1] = restart_kicks
    return cur_len, accepted


def neighbour_lists(dist: NDArray[np.float64], k: int) -> NDArray[np.int64]:
    """The ``k`` nearest other nodes of every node, nearest first, shape (n, k)."""
    n = dist.shape[0]
    k = max(1, min(k, n - 1))
    d = np.array(dist, dtype=np.float64)
    np.fill_diagonal(d, np.inf)
    if k < n - 1:
        part = np.argpartition(d, k - 1, axis=1)[:, :k]
    else:
        part = np.tile(np.arange(n), (n, 1))[~np.eye(n, dtype=bool)].reshape(n, n - 1)
    rows = np.arange(n)[:, None]
    order = np.argsort(d[rows, part], axis=1, kind="stable")
    return np.ascontiguousarray(part[rows, order], dtype=np.int64)


def _by_distance(dist: NDArray[np.float64], lists: NDArray[np.int64]) -> NDArray[np.int64]:
    """Each row of ``lists`` re-sorted nearest first (the moves stop scanning at the first
    candidate too far to give a gain, which needs this order)."""
    rows = np.arange(lists.shape[0])[:, None]
    order = np.argsort(dist[rows, lists], axis=1, kind="stable")
    return np.ascontiguousarray(lists[rows, order], dtype=np.int64)


def candidate_lists(dist: NDArray[np.float64], start: int | None, k: int, kind: str,
                    upper_bound: float, time_limit_s: float = math.inf,
                    clock: Callable[[], float] = MONOTONIC_CLOCK) -> NDArray[np.int64]:
    """Candidate lists for the work matrix (with the dummy node ``n`` when ``start`` is set).

    ``kind`` is ``"alpha"`` (the ``k`` alpha-nearest, :mod:`~orderbench.solvers.tsp.lk_alpha`)
    or ``"nearest"``; each list is sorted nearest first.  For an open path the lists are
    computed on the n real nodes and the dummy is added in front of ``start``'s list (its
    only useful edge costs 0), and the dummy's list is ``start`` and ``start``'s candidates.
    ``time_limit_s`` caps the alpha ascent on ``clock`` (see
    :func:`~orderbench.solvers.tsp.lk_alpha.alpha_lists`).
    """
    n = dist.shape[0]
    if kind == "alpha" and n >= 3:
        base = _by_distance(dist, alpha_lists(dist, k + 1, upper_bound,
                                              time_limit_s=time_limit_s, clock=clock))
    elif kind in ("alpha", "nearest"):
        base = neighbour_lists(dist, k + 1)
    else:
        raise ValueError(f"candidates must be 'alpha' or 'nearest', got {kind!r}")
    if start is None:
        return np.ascontiguousarray(base[:, :k] if base.shape[1] > k else base)
    width = base.shape[1]
    out = np.empty((n + 1, width), dtype=np.int64)
    out[:n] = base
    out[start, 0] = n
    out[start, 1:] = base[start, :width - 1]
    out[n, 0] = start
    out[n, 1:] = base[start, :width - 1]
    return out


class _TourState:
    """Arrays of one ILS run (tour, positions, the accepted copy and the work queue)."""

    def __init__(self, tour: NDArray[np.int64]) -> None:
        m = tour.shape[0]
        self.t = np.ascontiguousarray(tour, dtype=np.int64)
        self.pos = np.empty(m, dtype=np.int64)
        self.pos[self.t] = np.arange(m)
        self.saved_t = self.t.copy()
        self.saved_pos = self.pos.copy()
        self.queue = np.empty(m, dtype=np.int64)
        self.inq = np.zeros(m, dtype=np.bool_)
        self.state = np.zeros(2, dtype=np.int64)

    def queue_all(self) -> None:
        for c in self.t:
            push(self.queue, self.inq, self.state, c)


class _IncumbentFeed:
    """Reports the best tour of an ILS run to an :class:`AnytimeReporter`, rate-limited.

    Converting a tour (an order, its float64 length on ``dist``, then the caller's
    Solution) is done only when the best improved, and at most once per
    ``cost / REPORT_SHARE`` seconds, so reporting takes at most about
    :data:`REPORT_SHARE` of the run.  A held improvement is reported at once when a
    stopping rule could fire on it: when the rules count time or kicks since the last
    improvement (the search must not look stuck when it is not), or when its length
    reaches a target or bound.  :meth:`offer` with ``force`` reports unconditionally
    (the first and the final tour), so the trace's last point is the returned tour.
    """

    def __init__(self, reporter: AnytimeReporter, dist: NDArray[np.float64], start: int | None,
                 n: int) -> None:
        self.reporter = reporter
        self.dist = dist
        self.start = start
        self.n = n
        self.offered = math.inf  # the work-matrix length of the last tour reported
        self.hold_until = -math.inf
        rules = reporter.progress.stopping if reporter.progress is not None else None
        self.rules = rules
        self.eager = rules is not None and (rules.no_improvement_iterations is not None
                                            or rules.no_improvement_s is not None)

    def order(self, tour: NDArray[np.int64]) -> tuple[int, ...]:
        if self.start is None:
            return rotate_tour(tour, 0)
        return tour_to_path(tour, self.start, self.n)

    def _would_stop(self, length: float) -> bool:
        return self.rules is not None and self.rules.reason_to_stop(
            best_cost=length, iterations_since_improvement=0,
            seconds_since_improvement=0.0) is not None

    def offer(self, tour: NDArray[np.int64], work_length: float, force: bool = False) -> None:
        """Report ``tour`` if it is shorter than the last one reported (and not held)."""
        if self.reporter.progress is None or not work_length < self.offered:
            return
        now = time.perf_counter()
        held = not (force or self.eager or now >= self.hold_until)
        if held and (self.rules is None or self.rules.is_time_limit_only):
            return
        order = self.order(tour)
        # The float64 length of the order (the work matrix's length of an open path
        # carries a penalty edge and rounding drift).
        length = order_length(self.dist, order, self.start)
        if held and not self._would_stop(length):
            return  # held: no target or bound rule would fire on it
        self.reporter.improved(order, length)
        self.offered = work_length
        self.hold_until = now + (time.perf_counter() - now) / REPORT_SHARE


def iterated_local_search(
    dist: NDArray[np.float64],
    start: int | None = 0,
    *,
    time_limit_s: float,
    rng: np.random.Generator,
    max_kicks: int | None = None,
    neighbours: int = 6,
    initial: tuple[int, ...] | None = None,
    max_depth: int = LK_MAX_DEPTH,
    breadth: tuple[int, ...] = LK_BREADTH,
    walk_share: float = WALK_SHARE,
    candidates: str = "alpha",
    accept_slack: float = ACCEPT_SLACK,
    or3: bool = True,
    restart_after: int | None = RESTART_AFTER,
    restart_kicks: int = RESTART_KICKS,
    construction: str = "auto",
    ascent_share: float = ASCENT_SHARE,
    reporter: AnytimeReporter | None = None,
    clock: Callable[[], float] = MONOTONIC_CLOCK,
) -> TspResult:
    """Shortest open path from ``start`` (closed tour for ``start=None``) by ILS.

    Parameters
    ----------
    dist : ndarray, shape (n, n)
        Symmetric distances.
    start : int or None
        Fixed first node of an open path; None for a closed tour.
    time_limit_s : float
        Wall-clock budget; the search stops within about 20 ms after it.
    rng : numpy.random.Generator
        Source of the kicks.
    max_kicks : int, optional
        Stop after this many kicks: the result then depends on the seed only, as long as
        the time limit is not reached (nor the alpha ascent's cap of
        :data:`ASCENT_SHARE` of it).
    neighbours : int
        Length of the candidate lists.
    initial : tuple of int, optional
        Starting order (a path from ``start`` or a tour); ``construction`` otherwise.
    construction : str
        The starting tour when ``initial`` is not given: ``"greedy"`` (greedy edge on the
        candidate lists, :func:`~orderbench.solvers.tsp.construct.greedy_edge_tour`),
        ``"nearest-neighbour"``, or ``"auto"`` (greedy for a closed tour, nearest
        neighbour for an open path; see :data:`CONSTRUCTIONS`).
    max_depth : int
        Longest Lin-Kernighan chain (1 gives 2-opt + Or-opt only).
    breadth : tuple of int
        Candidates tried at the first levels of a chain (one beyond).
    candidates : str
        ``"alpha"`` (alpha-nearness after a subgradient ascent, O(n^2) per step) or
        ``"nearest"`` candidate lists of length ``neighbours``.
    accept_slack : float
        A kicked tour is also kept when it is at most this many average edge lengths
        longer than the best tour so far (0: only tours that are not longer); the best
        tour is returned.
    walk_share : float
        Fraction of random-walk kicks (the others are segment kicks); see
        :mod:`orderbench.solvers.tsp.lk_kicks`.
    or3 : bool
        Also try the pure 3-opt segment-insertion move
        (:func:`~orderbench.solvers.tsp.lk_moves.or3_move`) when no LK chain improves.
    restart_after : int or None
        Kicks without a shorter tour after which a trial ends (merge, restart from the
        best tour; see the module docstring); None: one trial, plain chained LK.
    restart_kicks : int
        Kicks kept whatever their length at the start of each later trial.
    reporter : AnytimeReporter, optional
        Anytime reporting (docs/spec.md §10): each improved best tour, as an order like
        :attr:`TspResult.order` with its float64 length on ``dist``, after the first
        descent and after each chunk of kicks (rate-limited, see :class:`_IncumbentFeed`),
        and the returned tour last; ``should_stop(kicks)`` is asked after each chunk and
        ends the search when True.  Below :data:`SMALL_N` nodes the exact answer is
        reported and the search stops as ``exhausted``.
    clock : callable
        The clock of the time limit (default: wall clock).  Benchmarks on a shared
        machine pass ``time.process_time`` to give the search a budget of CPU seconds;
        the alpha ascent's cap is on the same clock.
    ascent_share : float
        Most of the time limit the alpha ascent may take (default :data:`ASCENT_SHARE`).

    Returns
    -------
    TspResult
        Never proven optimal (except for n < :data:`SMALL_N`, solved by Held-Karp).
    """
    deadline = Deadline(time_limit_s, clock=clock)
    if max_depth < 1:
        raise ValueError(f"max_depth must be >= 1, got {max_depth}")
    if not accept_slack >= 0.0:
        raise ValueError(f"accept_slack must be >= 0, got {accept_slack}")
    if not 0.0 <= walk_share <= 1.0:
        raise ValueError(f"walk_share must be in [0, 1], got {walk_share}")
    if restart_after is not None and restart_after < 1:
        raise ValueError(f"restart_after must be >= 1 or None, got {restart_after}")
    if restart_kicks < 0:
        raise ValueError(f"restart_kicks must be >= 0, got {restart_kicks}")
    if neighbours < 1:
        raise ValueError(f"neighbours must be >= 1, got {neighbours}")
    if any(int(b) < 1 for b in breadth):
        raise ValueError(f"breadth entries must be >= 1, got {tuple(breadth)}")
    if candidates not in ("alpha", "nearest"):
        raise ValueError(f"candidates must be 'alpha' or 'nearest', got {candidates!r}")
    if construction not in CONSTRUCTIONS:
        raise ValueError(f"construction must be one of {CONSTRUCTIONS}, got {construction!r}")
    d = check_distance_matrix(dist)
    n = d.shape[0]
    check_start(n, start)
    if n < SMALL_N:
        exact = held_karp(d, start)
        if reporter is not None:
            # Held-Karp's order is optimal: no kick can improve on it.
            reporter.improved(exact.order, exact.length)
            reporter.stop(StopReason.EXHAUSTED)
        return TspResult(exact.order, exact.length, exact.lower_bound, True, {"kicks": 0})
    if start is None:
        work = d
        first = 0
    else:
        work = dummy_matrix(d, start, dummy_penalty(d))
        first = start
    m = work.shape[0]
    if initial is not None:
        init = np.asarray(initial, dtype=np.int64)
        tour = init if start is None else path_to_tour(init, n)
    else:
        path = _nearest_neighbour(d, first)
        tour = path if start is None else path_to_tour(path, n)
    # The ascent's upper bound: the initial order's length (nearest neighbour by default).
    ub = order_length(d, path if initial is None else init, start)
    phase_s = {"start": time.perf_counter()}
    neigh = candidate_lists(d, start, neighbours, candidates, ub,
                            time_limit_s=ascent_share * time_limit_s, clock=clock)
    phase_s["candidates"] = time.perf_counter()
    if initial is None and (construction == "greedy"
                            or (construction == "auto" and start is None)):
        tour = greedy_edge_tour(work, neigh)
    phase_s["construction"] = time.perf_counter()
    st = _TourState(tour)
    cur = order_length(work, st.t, None)
    eps = 1e-12 * max(cur / m, 1e-300) + 4e-16 * float(work.max())
    st.queue_all()
    widths = np.array(breadth, dtype=np.int64)
    # The first descent (from nearest neighbour) is the longest: run it in slices of
    # DESCENT_SLICE searched nodes so that a large instance still stops at the limit.
    while st.state[1] > 0 and not deadline.expired():
        cur += local_search(work, neigh, st.t, st.pos, st.queue, st.inq, st.state, eps,
                            max_depth, widths, DESCENT_SLICE, or3)
    phase_s["descent"] = time.perf_counter()
    st.saved_t[:] = st.t
    st.saved_pos[:] = st.pos
    best_t = st.t.copy()
    best = np.array([cur])
    # The slack is measured on the real edges (an open path's tour has one penalty edge).
    real_len = cur - (0.0 if start is None else float(work[n, :n].max()))
    descent_length = real_len
    slack = accept_slack * max(real_len, 0.0) / m
    feed = _IncumbentFeed(reporter or AnytimeReporter(None, tuple), d, start, n)
    feed.offer(best_t, best[0], force=True)
    stopped = reporter is not None and reporter.should_stop(0)
    kicks_done = accepted = 0
    trial = np.zeros(4, dtype=np.int64)
    chunk = 16
    while not stopped and (max_kicks is None or kicks_done < max_kicks):
        if deadline.expired():
            break
        size = chunk if max_kicks is None else min(chunk, max_kicks - kicks_done)
        kicks = rng.random((size, KICK_RANDOMS + 1))
        t0 = time.perf_counter()
        cur, acc = _ils_chunk(work, neigh, st.t, st.pos, st.saved_t, st.saved_pos, best_t,
                              best, st.queue, st.inq, st.state, kicks, cur, eps,
                              KICK_SEGMENT_MAX, max_depth, widths, walk_share, slack, or3,
                              trial, 0 if restart_after is None else int(restart_after),
                              int(restart_kicks))
        elapsed = time.perf_counter() - t0
        kicks_done += size
        accepted += acc
        if reporter is not None:
            feed.offer(best_t, best[0])
            stopped = reporter.should_stop(size)
        # Aim at chunks of about 10 ms so the deadline is overshot by little.  Growing at
        # most twofold per chunk: kicks vary in cost (an LK chain may be long or absent),
        # and one cheap chunk must not size the next to seconds of work.
        rate = size / max(elapsed, 1e-6)
        chunk = int(min(max(rate * 0.01, 1), 2 * size, 100_000))
    feed.offer(best_t, best[0], force=True)
    order = feed.order(best_t)
    length = order_length(d, order, start)
    # Where the time went (wall seconds): candidate lists (with the alpha ascent), the
    # starting tour, the first descent, and the kicks.
    marks = list(phase_s.values()) + [time.perf_counter()]
    phases = {f"{name}_s": round(b - a, 4)
              for name, a, b in zip(("candidates", "construction", "descent", "kicks"),
                                    marks[:-1], marks[1:])}
    return TspResult(order, length, None, False,
                     {"kicks": kicks_done, "accepted": accepted, "trials": int(trial[2]) + 1,
                      "merges": int(trial[3]), **phases,
                      "descent_length": float(descent_length)})


def _warm_up() -> None:
    """Compile (or load from numba's cache) every kernel now, not inside a timed solve."""
    pts = np.linspace(0.0, 1.0, 2 * (SMALL_N + 2)).reshape(-1, 2)
    d = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
    for start in (0, None):
        iterated_local_search(d, start, time_limit_s=10.0, rng=rng_from_seed(0), max_kicks=4)


_warm_up()
