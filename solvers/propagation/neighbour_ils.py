"""Fast iterated re-insertion for large propagation instances: neighbour lists, don't-look
bits and local double bridges, all inside one numba kernel.

The re-insertion engine of :mod:`.local_search` scans every position for every candidate
informer of the informee it moves: O(m * candidates) per step (about 110 us at n = 500),
and it re-chooses all informers exactly (an O(n^3) layered pass, 0.27 s at n = 500) after
every descent.  A round of one kick and its descent took about 1.5 s there, so a 10 s
search ran six rounds.  This module does what LKH does for the TSP instead:

Move (one step ``k``, informee ``j``)
    Take the meeting out and put ``j`` back with a candidate informer ``a`` (the
    ``gtsp`` reduction's rule, :class:`~.local_search.Candidates`) into a gap of the path
    next to one of the ``K`` path points nearest to ``u_aj`` (``near[j, c]``: informees
    whose current meeting points lie nearest to the candidate point, a k-d tree query),
    or before the first or after the last step.  A good insertion puts ``u_aj`` between
    points near it, so this neighbourhood keeps the moves that matter at O(candidates * K)
    per step.  Precedence is kept exactly: ``a`` must be informed at or before the gap's
    left end, and ``j`` must stay before the first step it informs.  Re-insertion into
    the gap ``j`` left is a change of its informer alone.
Descent
    First improvement over a FIFO queue of informees (don't-look bits): an informee is
    queued again only when a move changes one of its path neighbours, so a descent after a
    local kick costs time proportional to what the kick disturbed, not to n.
Kick
    A local double bridge ``A B C D -> A C B D`` with ``|B|, |C| <= max_segment``.  Steps
    of ``C`` whose informer is in ``B`` get the candidate informer, informed before them,
    whose meeting point lies nearest to the previous point of the path (the kick is
    dropped if a step has none).  Acceptance: the descended path replaces the current one
    if it is shorter than ``(1 + threshold)`` times the best (record-to-record travel, the
    caller lowers ``threshold`` to 0 over the run), the best is kept aside.

The neighbour lists index informees, not positions, so they stay meaningful while the path
changes; an informee's point moves only when its informer changes, and the caller renews
the lists from the best path now and then.  Every move, kick and acceptance keeps a valid
meeting sequence, so the path length is the problem's cost.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from orderbench.solvers.propagation.common import MeetingArrays, Sequence

#: Path points whose neighbouring gaps a candidate meeting point may be inserted into.
NEAR_POINTS = 8
#: Relative improvement a move must bring (guards against float ties and cycling).
MOVE_TOL_REL = 1e-12


def neighbour_table(arrays: MeetingArrays, seq: Sequence, cand: NDArray[np.int64],
                    ncand: NDArray[np.int64], near_points: int = NEAR_POINTS) -> NDArray[np.int64]:
    """``near[j, c, :]``: the informees whose meeting points on ``seq``'s path lie nearest to
    candidate ``c`` of informee ``j`` (``u_{cand[j, c], j}``); -1 pads unused entries.

    One k-d tree query for all candidates (about 20 000 points at n = 500).
    """
    n = arrays.n
    k = int(min(near_points, len(seq.order)))
    near = np.full((n, cand.shape[1], max(k, 1)), -1, dtype=np.int64)
    if k == 0:
        return near
    jj, cc = np.nonzero(np.arange(cand.shape[1])[None, :] < ncand[:, None])
    if len(jj) == 0:
        return near
    path = arrays.points[seq.informers, seq.order]
    _, idx = cKDTree(path).query(arrays.points[cand[jj, cc], jj], k=k)
    idx = np.asarray(idx, dtype=np.int64).reshape(len(jj), k)
    near[jj, cc, :k] = seq.order[idx]
    return near


@numba.njit(cache=True)
def _seed(value):  # pragma: no cover - numba
    np.random.seed(value)


@numba.njit(cache=True)
def path_length(points, order, inf):  # pragma: no cover - numba
    total = 0.0
    px = 0.0
    py = 0.0
    for s in range(order.shape[0]):
        x = points[inf[s], order[s], 0]
        y = points[inf[s], order[s], 1]
        total += math.sqrt((x - px) ** 2 + (y - py) ** 2)
        px = x
        py = y
    return total


@numba.njit(cache=True)
def sync_points(points, order, inf, xs, ys, lo, hi):  # pragma: no cover - numba
    """``xs[s + 1], ys[s + 1]`` = the meeting point of step s for s in lo..hi-1 (index 0 is
    the origin): the path's points in contiguous arrays, which makes a gap's evaluation
    two contiguous reads instead of two gathers through ``inf`` and ``order``."""
    for s in range(lo, hi):
        xs[s + 1] = points[inf[s], order[s], 0]
        ys[s + 1] = points[inf[s], order[s], 1]


@numba.njit(cache=True)
def path_arrays(points, order, inf):  # pragma: no cover - numba
    """The search's views of a path: each informee's position (-1: agent 0), and the
    coordinates of the origin and of every step's meeting point in path order."""
    m = order.shape[0]
    pos_of = np.full(points.shape[0], -1, dtype=np.int64)
    for s in range(m):
        pos_of[order[s]] = s
    xs = np.zeros(m + 1)
    ys = np.zeros(m + 1)
    sync_points(points, order, inf, xs, ys, 0, m)
    return pos_of, xs, ys


@numba.njit(cache=True)
def first_dependent(order, informers, k):  # pragma: no cover - numba
    """The first step after k whose informer is step k's informee (``m`` if none): the
    informee must stay before it, so a move of step k may not take it past that step."""
    m = order.shape[0]
    j = order[k]
    for s in range(k + 1, m):
        if informers[s] == j:
            return s
    return m


@numba.njit(cache=True)
def _gap_delta(xs, ys, x, y, left, right, m):  # pragma: no cover - numba
    """Added length of a point (x, y) between steps ``left`` and ``right`` (``m``: the end)."""
    lx = xs[left + 1]
    ly = ys[left + 1]
    d = math.sqrt((x - lx) ** 2 + (y - ly) ** 2)
    if right < m:
        rx = xs[right + 1]
        ry = ys[right + 1]
        d += math.sqrt((x - rx) ** 2 + (y - ry) ** 2) - math.sqrt((rx - lx) ** 2 + (ry - ly) ** 2)
    return d


@numba.njit(cache=True)
def best_move(points, cand, ncand, near, order, inf, pos_of, xs, ys, k):  # pragma: no cover - numba
    """The best improving re-insertion of step ``k``: (delta, left, right, informer).

    ``left``/``right`` are the (original) positions of the gap's ends (-1: the origin,
    ``m``: the end of the path); ``left == -2`` when no move improves.
    """
    m = order.shape[0]
    j = order[k]
    first_dep = first_dependent(order, inf, k)
    kx = xs[k + 1]
    ky = ys[k + 1]
    lx = xs[k]
    ly = ys[k]
    removed = math.sqrt((kx - lx) ** 2 + (ky - ly) ** 2)
    if k + 1 < m:
        rx = xs[k + 2]
        ry = ys[k + 2]
        removed += (math.sqrt((kx - rx) ** 2 + (ky - ry) ** 2)
                    - math.sqrt((rx - lx) ** 2 + (ry - ly) ** 2))
    best = -MOVE_TOL_REL * max(removed, 1e-300)
    best_l = -2
    best_r = -2
    best_a = -1
    first_step = 1 if k == 0 else 0
    last_step = m - 2 if k == m - 1 else m - 1
    kk = near.shape[2]
    for c in range(ncand[j]):
        a = cand[j, c]
        pa = -1 if a == 0 else pos_of[a]
        x = points[j, a, 0]  # u_aj, read along row j (the array is symmetric)
        y = points[j, a, 1]
        for g in range(2 + 2 * kk):
            if g == 0:
                left = -1
                right = first_step
            elif g == 1:
                left = last_step
                right = m
            else:
                j2 = near[j, c, (g - 2) // 2]
                if j2 < 0 or j2 == j:
                    continue
                s = pos_of[j2]
                if g % 2 == 0:  # the gap before s
                    right = s
                    left = s - 2 if s - 1 == k else s - 1
                else:  # the gap after s
                    left = s
                    right = s + 2 if s + 1 == k else s + 1
                    if right > m - 1:
                        right = m
            if left < pa or right > first_dep:
                continue  # a not informed yet, or j after a step it informs
            if left == k - 1 and (right == k + 1 or right == m and k == m - 1) and a == inf[k]:
                continue  # the meeting as it is
            delta = _gap_delta(xs, ys, x, y, left, right, m) - removed
            if delta < best:
                best = delta
                best_l = left
                best_r = right
                best_a = a
    return best, best_l, best_r, best_a


@numba.njit(cache=True)
def apply_move(points, order, inf, pos_of, xs, ys, k, left, right, a):  # pragma: no cover - numba
    """Move step k's informee into the gap (left, right) with informer a; its new position."""
    j = order[k]
    if left < k < right:  # the same gap: a new informer only
        t = k
    elif right < k:
        t = right
        for s in range(k, right, -1):
            order[s] = order[s - 1]
            inf[s] = inf[s - 1]
            pos_of[order[s]] = s
            xs[s + 1] = xs[s]
            ys[s + 1] = ys[s]
    else:
        t = left
        for s in range(k, left):
            order[s] = order[s + 1]
            inf[s] = inf[s + 1]
            pos_of[order[s]] = s
            xs[s + 1] = xs[s + 2]
            ys[s + 1] = ys[s + 2]
    order[t] = j
    inf[t] = a
    pos_of[j] = t
    xs[t + 1] = points[a, j, 0]
    ys[t + 1] = points[a, j, 1]
    return t


@numba.njit(cache=True)
def _push(queue, queued, head, size, j):  # pragma: no cover - numba
    """Append informee j to the circular queue unless it is queued; the new size."""
    if j <= 0 or queued[j]:
        return size
    queue[(head + size) % queue.shape[0]] = j
    queued[j] = True
    return size + 1


@numba.njit(cache=True)
def descend(points, cand, ncand, near, order, inf, pos_of, xs, ys, queue, queued, head, size,
            max_steps):  # pragma: no cover - numba
    """First-improvement re-insertion over the queued informees (don't-look bits).

    Returns (length change, steps, head, size); size > 0 when ``max_steps`` ran out.
    """
    m = order.shape[0]
    change = 0.0
    steps = 0
    while size > 0 and steps < max_steps:
        j = queue[head]
        head = (head + 1) % queue.shape[0]
        size -= 1
        queued[j] = False
        steps += 1
        k = pos_of[j]
        delta, left, right, a = best_move(points, cand, ncand, near, order, inf, pos_of, xs, ys, k)
        if left == -2:
            continue
        # Path neighbours before and after the move get another look.
        if k > 0:
            size = _push(queue, queued, head, size, order[k - 1])
        if k + 1 < m:
            size = _push(queue, queued, head, size, order[k + 1])
        if left >= 0:
            size = _push(queue, queued, head, size, order[left])
        if right < m:
            size = _push(queue, queued, head, size, order[right])
        apply_move(points, order, inf, pos_of, xs, ys, k, left, right, a)
        size = _push(queue, queued, head, size, j)
        change += delta
    return change, steps, head, size


@numba.njit(cache=True)
def _local_double_bridge(cand, ncand, points, order, inf, pos_of, xs, ys, max_segment, scratch_o,
                         scratch_i):  # pragma: no cover - numba
    """``A B C D -> A C B D`` with short B and C, informers of C repaired; (start, end) of
    the changed range, or (-1, -1) when some step of C has no informer before it."""
    m = order.shape[0]
    if m < 3:
        return -1, -1
    l1 = 1 + np.random.randint(min(max_segment, m // 2))
    l2 = 1 + np.random.randint(min(max_segment, m // 2))
    if l1 + l2 > m:
        return -1, -1
    p = np.random.randint(m - l1 - l2 + 1)
    end = p + l1 + l2
    for s in range(p, end):
        scratch_o[s] = order[s]
        scratch_i[s] = inf[s]
    q = p
    for s in range(p + l1, end):  # C first
        order[q] = scratch_o[s]
        inf[q] = scratch_i[s]
        q += 1
    for s in range(p, p + l1):  # then B
        order[q] = scratch_o[s]
        inf[q] = scratch_i[s]
        q += 1
    for s in range(p, end):
        pos_of[order[s]] = s
    for s in range(p, p + l2):  # steps of C whose informer (in B) now comes later
        i = inf[s]
        if i == 0 or pos_of[i] < s:
            continue
        j = order[s]
        prev = s - 1
        px = 0.0 if prev < 0 else points[inf[prev], order[prev], 0]
        py = 0.0 if prev < 0 else points[inf[prev], order[prev], 1]
        best = np.inf
        best_a = -1
        for c in range(ncand[j]):
            a = cand[j, c]
            if a != 0 and pos_of[a] >= s:
                continue
            d = (points[j, a, 0] - px) ** 2 + (points[j, a, 1] - py) ** 2
            if d < best:
                best = d
                best_a = a
        if best_a < 0:
            # Undo: nobody among j's candidates is informed before it.
            for t in range(p, end):
                order[t] = scratch_o[t]
                inf[t] = scratch_i[t]
                pos_of[order[t]] = t
            return -1, -1
        inf[s] = best_a
    sync_points(points, order, inf, xs, ys, p, end)
    return p, end


@numba.njit(cache=True)
def ils_rounds(points, cand, ncand, near, cur_order, cur_inf, best_order, best_inf, rounds,
               max_segment, threshold, seed, max_steps_per_round):  # pragma: no cover - numba
    """``rounds`` kicks of the current path, each followed by a descent; arrays in place.

    On entry ``cur_*`` should be a local optimum (:func:`descend_all` gives one).  Returns
    (current length, best length, accepted rounds, descent steps).
    """
    _seed(seed)
    m = cur_order.shape[0]
    n = points.shape[0]
    order = cur_order.copy()
    inf = cur_inf.copy()
    pos_of, xs, ys = path_arrays(points, order, inf)
    cur_pos = pos_of.copy()
    cur_xs = xs.copy()
    cur_ys = ys.copy()
    scratch_o = np.empty(m, dtype=np.int64)
    scratch_i = np.empty(m, dtype=np.int64)
    queue = np.empty(m + 1, dtype=np.int64)
    queued = np.zeros(n, dtype=np.bool_)
    cur_cost = path_length(points, cur_order, cur_inf)
    best_cost = path_length(points, best_order, best_inf)
    accepted = 0
    steps = 0
    for _ in range(rounds):
        lo, hi = _local_double_bridge(cand, ncand, points, order, inf, pos_of, xs, ys,
                                      max_segment, scratch_o, scratch_i)
        if lo >= 0:
            head = 0
            size = 0
            for s in range(max(lo - 1, 0), min(hi + 1, m)):
                size = _push(queue, queued, head, size, order[s])
            _, used, head, size = descend(points, cand, ncand, near, order, inf, pos_of, xs, ys,
                                          queue, queued, head, size, max_steps_per_round)
            steps += used
            while size > 0:  # the step budget ran out: clear the queue
                queued[queue[head]] = False
                head = (head + 1) % queue.shape[0]
                size -= 1
            new_cost = path_length(points, order, inf)
            if new_cost < cur_cost * (1.0 - MOVE_TOL_REL) or new_cost < best_cost * (1.0 + threshold):
                accepted += 1
                cur_cost = new_cost
                cur_order[:] = order
                cur_inf[:] = inf
                cur_pos[:] = pos_of
                cur_xs[:] = xs
                cur_ys[:] = ys
                if new_cost < best_cost * (1.0 - MOVE_TOL_REL):
                    best_cost = new_cost
                    best_order[:] = order
                    best_inf[:] = inf
                continue
        # Rejected (or no kick): back to the current path.
        order[:] = cur_order
        inf[:] = cur_inf
        pos_of[:] = cur_pos
        xs[:] = cur_xs
        ys[:] = cur_ys
    return cur_cost, best_cost, accepted, steps


@numba.njit(cache=True)
def descend_all(points, cand, ncand, near, order, inf, max_steps):  # pragma: no cover - numba
    """Descents with every informee queued, repeated while a pass moves something (the
    don't-look bits miss moves into gaps far from the last changes); arrays in place.
    Returns (steps, converged)."""
    m = order.shape[0]
    n = points.shape[0]
    pos_of, xs, ys = path_arrays(points, order, inf)
    queue = np.empty(m + 1, dtype=np.int64)
    queued = np.zeros(n, dtype=np.bool_)
    steps = 0
    while True:
        size = 0
        for s in range(m):
            size = _push(queue, queued, 0, size, order[s])
        change, used, _, size = descend(points, cand, ncand, near, order, inf, pos_of, xs, ys,
                                        queue, queued, 0, size, max_steps - steps)
        steps += used
        if size > 0:
            for j in range(n):
                queued[j] = False
            return steps, False
        if used <= m:  # a full pass without a move
            return steps, True
