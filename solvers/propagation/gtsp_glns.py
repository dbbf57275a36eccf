"""GTSP engine with informer precedence: a GLNS-style removal and insertion search.

After GLNS (Smith and Imeson 2017) and its precedence-constrained variant PCGLNS: the
search state is a GTSP path, one node ``(informer, informee)`` per cluster, that respects
the precedence of problem B (every informer is visited before it informs), so nothing is
relaxed.  One iteration

1. removes ``q`` nodes, ``q`` uniform in ``1 .. max_remove``, either at random positions
   or as one consecutive segment (chosen with equal odds);
2. re-inserts the removed informees in random order, each at the position and with the
   node of its cluster that lengthen the path least, among the positions that keep the
   precedence: the node's informer lies before it (or is agent 0), and the informee stays
   before every remaining node it informs.  An informee with no such position waits for
   the others; if none of the waiting ones fits, the iteration is dropped;
3. accepts the new path if it is shorter than the current one or within ``threshold`` of
   the best (record-to-record travel; the caller lowers the threshold to 0 over the run).

Insertion examines only the nodes of the reduction's clusters, so a reduced candidate set
makes an insertion O(n * candidates).  The kernel runs a given number of iterations and
returns, so the caller checks the clock between calls; numba's random stream is seeded
from the caller's generator on every call, so a seed reproduces the same iterations.

:func:`random_insertion` builds a whole path with the same insertion from nothing (GLNS's
random-insertion start): the polish of ``gtsp`` starts its later trials from such paths.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numba
import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.propagation.gtsp_reduction import GtspReduction

#: ``on_progress(informers, order, best_length, iterations) -> stop?`` (see solve_gtsp_glns).
ProgressHook = Callable[[NDArray[np.int64], NDArray[np.int64], float, int], bool]

#: Threshold of record-to-record acceptance at the start (relative to the best length).
START_THRESHOLD = 0.01
#: Largest removal as a share of the clusters (at least 3 nodes, at most MAX_REMOVE).
MAX_REMOVE_SHARE = 0.2
#: Largest removal in nodes: an insertion costs O(n^2) at full candidates, so this caps an
#: iteration's cost on large instances.
MAX_REMOVE = 30
#: Odds of the three removals: one consecutive segment, the meetings nearest to a random
#: one in input space (Shaw's related removal), and the rest at random positions.
SEGMENT_SHARE = 1.0 / 3.0
SPATIAL_SHARE = 1.0 / 3.0
#: Iterations of the first kernel call (later calls are sized from measured speed).
FIRST_CALL_ITERATIONS = 1
#: Longest stretch (seconds) one kernel call may run before the clock is checked.
CALL_SLICE_S = 0.2
#: The search ends early once it has run this share of its limit and its best improved by
#: less than STALL_REL in the second half of the time so far (GLNS ends a trial after a
#: number of iterations without improvement; on ring-n100-s0 the engine reached 1.91 and
#: 2.14 (seeds 0, 1) within 3 s of 28 and 1.89 and 2.11 at the end, while the local search
#: finds 1.48: the rest of its time is worth more to the polish).
STALL_MIN_SHARE = 0.2
STALL_REL = 0.005


@numba.njit(cache=True)
def _seed(value):  # pragma: no cover - numba
    np.random.seed(value)


@numba.njit(cache=True)
def _path_length(points, order, informers, length):  # pragma: no cover - numba
    total = 0.0
    px = 0.0
    py = 0.0
    for s in range(length):
        x = points[informers[s], order[s], 0]
        y = points[informers[s], order[s], 1]
        total += math.hypot(x - px, y - py)
        px = x
        py = y
    return total


@numba.njit(cache=True, inline="always")
def _dist(ax, ay, bx, by):  # pragma: no cover - numba
    dx = ax - bx
    dy = ay - by
    return math.sqrt(dx * dx + dy * dy)


@numba.njit(cache=True)
def _insert_best(points, cand, ncand, p_inf, pos_of, xs, ys, legs, length, j):  # pragma: no cover
    """Cheapest precedence-keeping insertion of informee ``j`` into the partial path.

    ``xs[s], ys[s]`` are the partial path's points (index 0 the origin, index s + 1 step
    s) and ``legs[s]`` the leg from point s to point s + 1 (see :func:`_path_points`):
    contiguous copies, so that the scan over positions, repeated for every candidate
    informer, reads two arrays instead of gathering each point through the path from the
    n x n point table; distances are plain square roots (``hypot``'s guard against
    overflow is not needed at these magnitudes and took most of the scan's time).
    Returns (position, informer), or (-1, -1) if no position keeps the precedence.
    """
    last = length  # j must stay before every remaining node it informs
    for s in range(length):
        if p_inf[s] == j:
            last = s
            break
    best = np.inf
    best_t = -1
    best_a = -1
    for c in range(ncand[j]):
        a = cand[j, c]
        first = 0 if a == 0 else pos_of[a] + 1
        if a != 0 and pos_of[a] < 0:
            continue  # informer not on the path yet
        x = points[a, j, 0]
        y = points[a, j, 1]
        inner = min(last, length - 1)  # positions with a right neighbour
        for t in range(first, inner + 1):
            delta = _dist(x, y, xs[t], ys[t])
            delta += _dist(xs[t + 1], ys[t + 1], x, y) - legs[t]
            if delta < best:
                best = delta
                best_t = t
                best_a = a
        if last == length and first <= length:  # appending: no right neighbour
            delta = _dist(x, y, xs[length], ys[length])
            if delta < best:
                best = delta
                best_t = length
                best_a = a
    return best_t, best_a


@numba.njit(cache=True)
def _path_points(points, p_order, p_inf, length, xs, ys, legs):  # pragma: no cover - numba
    """Fill ``xs, ys`` (origin, then the steps' points) and ``legs`` of a partial path."""
    xs[0] = 0.0
    ys[0] = 0.0
    for s in range(length):
        xs[s + 1] = points[p_inf[s], p_order[s], 0]
        ys[s + 1] = points[p_inf[s], p_order[s], 1]
    for s in range(length):
        legs[s] = _dist(xs[s + 1], ys[s + 1], xs[s], ys[s])


@numba.njit(cache=True)
def _insert_point(xs, ys, legs, length, t, x, y):  # pragma: no cover - numba
    """Insert the point (x, y) as step t of a partial path of ``length`` steps."""
    for s in range(length + 1, t + 1, -1):
        xs[s] = xs[s - 1]
        ys[s] = ys[s - 1]
    for s in range(length, t + 1, -1):
        legs[s] = legs[s - 1]
    xs[t + 1] = x
    ys[t + 1] = y
    legs[t] = _dist(xs[t + 1], ys[t + 1], xs[t], ys[t])
    if t + 1 <= length:
        legs[t + 1] = _dist(xs[t + 2], ys[t + 2], xs[t + 1], ys[t + 1])


@numba.njit(cache=True)
def _insert_all(points, cand, ncand, p_order, p_inf, pos_of, xs, ys, legs, length, waiting,
                nw):  # pragma: no cover - numba
    """Insert the ``nw`` informees ``waiting`` (in that order, postponing those that do not
    fit yet) into the partial path of ``length`` steps, each at its cheapest
    precedence-keeping place; False if some never fit (the path is then incomplete)."""
    pos_of[:] = -1
    for s in range(length):
        pos_of[p_order[s]] = s
    _path_points(points, p_order, p_inf, length, xs, ys, legs)
    while nw > 0:
        progressed = False
        w = 0
        while w < nw:
            j = waiting[w]
            t, a = _insert_best(points, cand, ncand, p_inf, pos_of, xs, ys, legs, length, j)
            if t < 0:
                w += 1
                continue
            _insert_point(xs, ys, legs, length, t, points[a, j, 0], points[a, j, 1])
            for s in range(length, t, -1):
                p_order[s] = p_order[s - 1]
                p_inf[s] = p_inf[s - 1]
                pos_of[p_order[s]] = s
            p_order[t] = j
            p_inf[t] = a
            pos_of[j] = t
            length += 1
            waiting[w] = waiting[nw - 1]
            nw -= 1
            progressed = True
        if not progressed:
            return False
    return True


@numba.njit(cache=True)
def random_insertion(points, cand, ncand, informees, seed):  # pragma: no cover - numba
    """A path built by cheapest insertion of ``informees`` in a random order (GLNS's
    random-insertion start): each at the cheapest place and informer that keep the
    precedence.  Returns (order, informers), empty if some informee never fits."""
    _seed(seed)
    m = informees.shape[0]
    n = points.shape[0]
    waiting = informees.copy()
    for s in range(m - 1, 0, -1):
        r = np.random.randint(s + 1)
        waiting[s], waiting[r] = waiting[r], waiting[s]
    p_order = np.empty(m, dtype=np.int64)
    p_inf = np.empty(m, dtype=np.int64)
    pos_of = np.full(n, -1, dtype=np.int64)
    xs = np.empty(m + 1)
    ys = np.empty(m + 1)
    legs = np.empty(m + 1)
    if not _insert_all(points, cand, ncand, p_order, p_inf, pos_of, xs, ys, legs, 0, waiting, m):
        return p_order[:0], p_inf[:0]
    return p_order, p_inf


@numba.njit(cache=True)
def lns_iterations(points, cand, ncand, cur_order, cur_inf, best_order, best_inf, iterations,
                   max_remove, threshold, seed):  # pragma: no cover - numba
    """Run ``iterations`` removal-insertion steps; the four path arrays change in place.

    Returns (current length, best length, accepted iterations).
    """
    _seed(seed)
    m = cur_order.shape[0]
    n = points.shape[0]
    cur_cost = _path_length(points, cur_order, cur_inf, m)
    best_cost = _path_length(points, best_order, best_inf, m)
    p_order = np.empty(m, dtype=np.int64)
    p_inf = np.empty(m, dtype=np.int64)
    pos_of = np.full(n, -1, dtype=np.int64)
    removed = np.zeros(m, dtype=np.bool_)
    waiting = np.empty(m, dtype=np.int64)
    near = np.empty(m)
    xs = np.empty(m + 1)
    ys = np.empty(m + 1)
    legs = np.empty(m + 1)
    accepted = 0
    for _ in range(iterations):
        q = 1 + np.random.randint(max_remove)
        removed[:] = False
        kind = np.random.random()
        if kind < SEGMENT_SHARE:
            start = np.random.randint(m - q + 1)
            for s in range(start, start + q):
                removed[s] = True
        elif kind < SEGMENT_SHARE + SPATIAL_SHARE:
            # The q meetings nearest (in input space) to a random one, wherever they lie
            # on the path: a path that passes one region twice gets it rebuilt at once.
            c = np.random.randint(m)
            cx = points[cur_inf[c], cur_order[c], 0]
            cy = points[cur_inf[c], cur_order[c], 1]
            for s in range(m):
                near[s] = math.hypot(points[cur_inf[s], cur_order[s], 0] - cx,
                                     points[cur_inf[s], cur_order[s], 1] - cy)
            ranked = np.argsort(near)
            for s in range(q):
                removed[ranked[s]] = True
        else:
            perm = np.random.permutation(m)
            for s in range(q):
                removed[perm[s]] = True
        length = 0
        nw = 0
        for s in range(m):
            if removed[s]:
                waiting[nw] = cur_order[s]
                nw += 1
            else:
                p_order[length] = cur_order[s]
                p_inf[length] = cur_inf[s]
                length += 1
        # Random insertion order.
        for s in range(nw - 1, 0, -1):
            r = np.random.randint(s + 1)
            waiting[s], waiting[r] = waiting[r], waiting[s]
        if not _insert_all(points, cand, ncand, p_order, p_inf, pos_of, xs, ys, legs, length,
                           waiting, nw):
            continue
        new_cost = _path_length(points, p_order, p_inf, m)
        if new_cost < cur_cost or new_cost < best_cost * (1.0 + threshold):
            accepted += 1
            cur_cost = new_cost
            for s in range(m):
                cur_order[s] = p_order[s]
                cur_inf[s] = p_inf[s]
            if new_cost < best_cost:
                best_cost = new_cost
                for s in range(m):
                    best_order[s] = p_order[s]
                    best_inf[s] = p_inf[s]
    return cur_cost, best_cost, accepted


def candidate_table(reduction: GtspReduction,
                    n: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """``cand[j, :ncand[j]]``: the informers of cluster j's nodes."""
    ncand = np.bincount(reduction.informees, minlength=n).astype(np.int64)
    cand = np.zeros((n, max(1, int(ncand.max()))), dtype=np.int64)
    fill = np.zeros(n, dtype=np.int64)
    for i, j in zip(reduction.informers.tolist(), reduction.informees.tolist()):
        cand[j, fill[j]] = i
        fill[j] += 1
    return cand, ncand


def point_table(reduction: GtspReduction, n: int) -> NDArray[np.float64]:
    """``points[i, j]`` of every node of the reduction (zero elsewhere)."""
    points = np.zeros((n, n, 2))
    points[reduction.informers, reduction.informees] = reduction.points[1:]
    return points


def stalled(history: list[tuple[float, float]], elapsed_s: float, limit_s: float) -> bool:
    """Whether a search with this ``(elapsed seconds, best length)`` history has stalled:
    it has run :data:`STALL_MIN_SHARE` of its limit, and its best improved by less than
    :data:`STALL_REL` since half of the time so far."""
    if elapsed_s < STALL_MIN_SHARE * limit_s or not history:
        return False
    earlier = [length for at, length in history if at <= elapsed_s / 2]
    if not earlier:
        return False
    return history[-1][1] > earlier[-1] * (1 - STALL_REL)


def solve_gtsp_glns(reduction: GtspReduction, *, time_limit_s: float, seed: int,
                    initial_path: list[int] | None = None,
                    on_progress: ProgressHook | None = None,
                    stop_when_stalled: bool = False) -> list[int] | None:
    """A precedence-feasible GTSP path (node numbers, origin left out) from ``initial_path``.

    ``initial_path`` must respect the precedence (the search only keeps it); without one
    there is nothing to start from and None is returned.  ``on_progress`` (optional) is
    called after every kernel call with the best path so far as meeting arrays
    ``(informers, order)``, its length and the iterations of that call; the search ends
    when it returns True.  ``stop_when_stalled`` ends it early when it stalls (see
    :data:`STALL_MIN_SHARE`); :func:`stalled` states the rule.
    """
    if initial_path is None:
        return None
    started = time.perf_counter()
    rng = rng_from_seed(seed)
    n = int(reduction.informees.max()) + 1
    points = point_table(reduction, n)
    cand, ncand = candidate_table(reduction, n)
    nodes = np.asarray(initial_path, dtype=np.int64) - 1
    cur_order = reduction.informees[nodes].astype(np.int64)
    cur_inf = reduction.informers[nodes].astype(np.int64)
    best_order, best_inf = cur_order.copy(), cur_inf.copy()
    m = len(cur_order)
    max_remove = int(min(m, max(3, min(MAX_REMOVE, round(MAX_REMOVE_SHARE * m)))))
    iterations = FIRST_CALL_ITERATIONS
    history: list[tuple[float, float]] = []  # (elapsed seconds, best length) per call
    while True:
        elapsed = time.perf_counter() - started
        left = time_limit_s - elapsed
        if left <= 0:
            break
        if stop_when_stalled and stalled(history, elapsed, time_limit_s):
            break
        threshold = START_THRESHOLD * max(0.0, left / time_limit_s)
        t0 = time.perf_counter()
        _, best_length, _ = lns_iterations(points, cand, ncand, cur_order, cur_inf, best_order,
                                           best_inf, iterations, max_remove, threshold,
                                           int(rng.integers(2**31 - 1)))
        history.append((time.perf_counter() - started, best_length))
        if on_progress is not None and on_progress(best_inf, best_order, best_length, iterations):
            break
        per_iteration = max((time.perf_counter() - t0) / iterations, 1e-7)
        iterations = int(max(1, min(CALL_SLICE_S, time_limit_s - (time.perf_counter() - started))
                             / per_iteration))
    return reduction.nodes_of(best_inf, best_order)

