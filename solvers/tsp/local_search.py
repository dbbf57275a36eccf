"""Iterated local search: 2-opt and Or-opt with neighbour lists and don't-look bits.

The tour is an array with a position index (``tour[pos[c]] == c``).  A 2-opt move reverses
the shorter of the two paths it may reverse; an Or-opt move (a segment of 1-3 nodes moved
elsewhere, possibly reversed) is carried out as two or three 2-opt moves.  Moves are only
searched between a node and its ``neighbours`` nearest nodes, and nodes whose surroundings
did not change are skipped ("don't-look bits", a FIFO queue of active nodes).  The outer
loop is an iterated local search: a segment-local double-bridge kick (swap two adjacent
short segments), local search from the kicked nodes, and acceptance unless the tour got
longer.  Open paths run on the dummy-node matrix of :mod:`orderbench.solvers.tsp.tours`.

Why numba: the inner loops are branchy scalar code (neighbour scans, early exits, array
reversals) that numpy cannot vectorise.  Measured on 1000 uniform points (open path, shared
2-core machine): the compiled kernels do about 96,000 kicks per second, the same code
interpreted (``NUMBA_DISABLE_JIT=1``) about 800, 120 times fewer.  The kernels are
compiled with ``cache=True`` and warmed up when this module is imported (about 5 s the
first time on a machine, 0.8 s from the on-disk cache), so compilation happens before any
solver's clock starts.

References
----------
O. Martin, S. W. Otto, E. W. Felten, "Large-step Markov chains for the traveling salesman
problem", Complex Systems 5, 1991.  D. S. Johnson and L. A. McGeoch, "The traveling
salesman problem: a case study in local optimization", 1997 (neighbour lists, don't-look bits).
"""

from __future__ import annotations

import time

import numba as nb
import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.tsp.construct import _nearest_neighbour
from orderbench.solvers.tsp.held_karp import held_karp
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

#: Below this many nodes the local search hands over to Held-Karp (exact and instant).
SMALL_N = 8
#: Longest segment a double-bridge kick moves.
KICK_SEGMENT_MAX = 50

_I64 = nb.int64
_F64 = nb.float64


@nb.njit(cache=True, inline="always")
def _succ(t, pos, a):
    p = pos[a] + 1
    return t[0] if p == t.shape[0] else t[p]


@nb.njit(cache=True, inline="always")
def _pred(t, pos, a):
    p = pos[a] - 1
    return t[t.shape[0] - 1] if p < 0 else t[p]


@nb.njit(cache=True)
def _reverse_path(t, pos, x, y):
    """Reverse the forward path x..y, or its complement when that is shorter (same tour)."""
    m = t.shape[0]
    i = pos[x]
    j = pos[y]
    length = (j - i) % m + 1
    if 2 * length > m:
        i = (pos[y] + 1) % m
        j = (pos[x] - 1) % m
        length = m - length
    for s in range(length // 2):
        ii = (i + s) % m
        jj = (j - s) % m
        ci = t[ii]
        cj = t[jj]
        t[ii] = cj
        pos[cj] = ii
        t[jj] = ci
        pos[ci] = jj


@nb.njit(cache=True)
def _move2(t, pos, a, b, c, d):
    """Replace tour edges (a, b), (c, d) by (a, c), (b, d); a->b ... c->d in one direction."""
    if _succ(t, pos, a) == b:
        _reverse_path(t, pos, b, c)
    else:
        _reverse_path(t, pos, c, b)


@nb.njit(cache=True, inline="always")
def _push(queue, inq, state, c):
    # state[0] = head, state[1] = count; the ring buffer holds each node at most once.
    if not inq[c]:
        m = queue.shape[0]
        queue[(state[0] + state[1]) % m] = c
        state[1] += 1
        inq[c] = True


@nb.njit(cache=True)
def _try_2opt(dist, neigh, t, pos, a, eps):
    for direction in range(2):
        b = _succ(t, pos, a) if direction == 0 else _pred(t, pos, a)
        d_ab = dist[a, b]
        for k in range(neigh.shape[1]):
            c = neigh[a, k]
            g1 = d_ab - dist[a, c]
            if g1 <= eps:
                break
            d = _succ(t, pos, c) if direction == 0 else _pred(t, pos, c)
            if c == b or d == a:
                continue
            delta = dist[a, c] + dist[b, d] - d_ab - dist[c, d]
            if delta < -eps:
                _move2(t, pos, a, b, c, d)
                return delta, b, c, d
    return 0.0, -1, -1, -1


@nb.njit(cache=True)
def _try_oropt(dist, neigh, t, pos, a, eps, touched):
    m = t.shape[0]
    for seglen in range(1, 4):
        if m < seglen + 4:
            break
        for placement in range(2):
            if placement == 1 and seglen == 1:
                continue
            s1 = a
            if placement == 1:
                for _ in range(seglen - 1):
                    s1 = _pred(t, pos, s1)
            s2 = s1
            for _ in range(seglen - 1):
                s2 = _succ(t, pos, s2)
            p = _pred(t, pos, s1)
            nx = _succ(t, pos, s2)
            g_rem = dist[p, s1] + dist[s2, nx] - dist[p, nx]
            if g_rem <= eps:
                continue
            base = pos[s1]
            for end in range(2):
                x = s1 if end == 0 else s2
                for k in range(neigh.shape[1]):
                    c = neigh[x, k]
                    if dist[x, c] >= g_rem - eps:
                        break
                    if (pos[c] - base) % m < seglen:
                        continue
                    for side in range(2):
                        if side == 0:
                            u = c
                            v = _succ(t, pos, c)
                        else:
                            u = _pred(t, pos, c)
                            v = c
                        if (pos[v] - base) % m < seglen or (pos[u] - base) % m < seglen:
                            continue
                        if v == p:
                            continue
                        fwd = dist[u, s1] + dist[s2, v]
                        rev = dist[u, s2] + dist[s1, v]
                        add = min(fwd, rev) - dist[u, v]
                        delta = add - g_rem
                        if delta < -eps:
                            _move2(t, pos, p, s1, u, v)
                            if u != nx:
                                _move2(t, pos, p, u, nx, s2)
                            if fwd <= rev and seglen > 1:
                                _move2(t, pos, u, s2, s1, v)
                            touched[0] = p
                            touched[1] = nx
                            touched[2] = s1
                            touched[3] = s2
                            touched[4] = u
                            touched[5] = v
                            return delta
    return 0.0


@nb.njit(cache=True)
def _local_search(dist, neigh, t, pos, queue, inq, state, eps):
    """Run 2-opt + Or-opt from the queued nodes until none improves; returns the change."""
    m = t.shape[0]
    total = 0.0
    touched = np.empty(6, dtype=np.int64)
    while state[1] > 0:
        a = queue[state[0]]
        state[0] = (state[0] + 1) % m
        state[1] -= 1
        inq[a] = False
        delta, b, c, d = _try_2opt(dist, neigh, t, pos, a, eps)
        if delta < 0.0:
            total += delta
            _push(queue, inq, state, a)
            _push(queue, inq, state, b)
            _push(queue, inq, state, c)
            _push(queue, inq, state, d)
            continue
        delta = _try_oropt(dist, neigh, t, pos, a, eps, touched)
        if delta < 0.0:
            total += delta
            _push(queue, inq, state, a)
            for q in range(6):
                _push(queue, inq, state, touched[q])
    return total


@nb.njit(cache=True)
def _ils_chunk(dist, neigh, t, pos, saved_t, saved_pos, queue, inq, state, kicks,
               cur_len, eps, seg_max):
    """Apply ``len(kicks)`` kick + local search steps; returns (length, accepted kicks)."""
    m = t.shape[0]
    accepted = 0
    buf = np.empty(m, dtype=np.int64)
    for r in range(kicks.shape[0]):
        lmax = min(seg_max, (m - 2) // 2)
        p1 = int(kicks[r, 0] * m) % m
        l1 = 1 + int(kicks[r, 1] * lmax) % lmax
        l2 = 1 + int(kicks[r, 2] * lmax) % lmax
        # Edges (A, B0), (B1, C0), (C1, D) become (A, C0), (C1, B0), (B1, D).
        ia = p1
        ib0 = (p1 + 1) % m
        ib1 = (p1 + l1) % m
        ic0 = (p1 + l1 + 1) % m
        ic1 = (p1 + l1 + l2) % m
        idd = (p1 + l1 + l2 + 1) % m
        A = t[ia]
        B0 = t[ib0]
        B1 = t[ib1]
        C0 = t[ic0]
        C1 = t[ic1]
        D = t[idd]
        kick = (dist[A, C0] + dist[C1, B0] + dist[B1, D]
                - dist[A, B0] - dist[B1, C0] - dist[C1, D])
        for s in range(l1 + l2):
            buf[s] = t[(p1 + 1 + s) % m]
        w = 0
        for s in range(l1, l1 + l2):
            q = (p1 + 1 + w) % m
            t[q] = buf[s]
            pos[buf[s]] = q
            w += 1
        for s in range(l1):
            q = (p1 + 1 + w) % m
            t[q] = buf[s]
            pos[buf[s]] = q
            w += 1
        for c in (A, B0, B1, C0, C1, D):
            _push(queue, inq, state, c)
        delta = kick + _local_search(dist, neigh, t, pos, queue, inq, state, eps)
        if delta <= 0.0:
            cur_len += delta
            accepted += 1
            saved_t[:] = t
            saved_pos[:] = pos
        else:
            t[:] = saved_t
            pos[:] = saved_pos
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
            _push(self.queue, self.inq, self.state, c)


def iterated_local_search(
    dist: NDArray[np.float64],
    start: int | None = 0,
    *,
    time_limit_s: float,
    rng: np.random.Generator,
    max_kicks: int | None = None,
    neighbours: int = 10,
    initial: tuple[int, ...] | None = None,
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
        Stop after this many kicks (makes the result independent of machine speed).
    neighbours : int
        Length of the neighbour lists.
    initial : tuple of int, optional
        Starting order (a path from ``start`` or a tour); nearest neighbour otherwise.

    Returns
    -------
    TspResult
        Never proven optimal (except for n < :data:`SMALL_N`, solved by Held-Karp).
    """
    deadline = Deadline(time_limit_s)
    d = check_distance_matrix(dist)
    n = d.shape[0]
    check_start(n, start)
    if n < SMALL_N:
        exact = held_karp(d, start)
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
    neigh = neighbour_lists(work, neighbours)
    st = _TourState(tour)
    cur = order_length(work, st.t, None)
    eps = 1e-12 * max(cur / m, 1e-300) + 4e-16 * float(work.max())
    st.queue_all()
    cur += _local_search(work, neigh, st.t, st.pos, st.queue, st.inq, st.state, eps)
    st.saved_t[:] = st.t
    st.saved_pos[:] = st.pos
    kicks_done = accepted = 0
    chunk = 16
    while max_kicks is None or kicks_done < max_kicks:
        if deadline.expired():
            break
        size = chunk if max_kicks is None else min(chunk, max_kicks - kicks_done)
        kicks = rng.random((size, 3))
        t0 = time.perf_counter()
        cur, acc = _ils_chunk(work, neigh, st.t, st.pos, st.saved_t, st.saved_pos, st.queue,
                              st.inq, st.state, kicks, cur, eps, KICK_SEGMENT_MAX)
        elapsed = time.perf_counter() - t0
        kicks_done += size
        accepted += acc
        # Aim at chunks of about 10 ms so the deadline is overshot by little.
        rate = size / max(elapsed, 1e-6)
        chunk = int(min(max(rate * 0.01, 1), 100_000))
    order = rotate_tour(st.t, 0) if start is None else tour_to_path(st.t, start, n)
    length = order_length(d, order, start)
    return TspResult(order, length, None, False, {"kicks": kicks_done, "accepted": accepted})


def _warm_up() -> None:
    """Compile (or load from numba's cache) every kernel now, not inside a timed solve."""
    pts = np.linspace(0.0, 1.0, 2 * (SMALL_N + 2)).reshape(-1, 2)
    d = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
    iterated_local_search(d, 0, time_limit_s=10.0, rng=rng_from_seed(0), max_kicks=4)


_warm_up()
