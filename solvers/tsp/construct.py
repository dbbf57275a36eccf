"""Construction heuristics: nearest neighbour and cheapest insertion.

Both build an open path from a fixed start (``start=int``) or a closed tour (``start=None``,
built from node 0).  They are O(n^2) (cheapest insertion O(n^2) on typical instances, O(n^3)
in the worst case) and compiled with numba: at n = 1000 they take milliseconds.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.tsp.tours import TspResult, check_distance_matrix, check_start, order_length


@nb.njit("int64[:](float64[:, ::1], int64)", cache=True, nogil=True)
def _nearest_neighbour(dist, start):
    n = dist.shape[0]
    order = np.empty(n, dtype=np.int64)
    visited = np.zeros(n, dtype=np.bool_)
    cur = start
    order[0] = cur
    visited[cur] = True
    for k in range(1, n):
        best = -1
        best_d = np.inf
        for j in range(n):
            if not visited[j] and dist[cur, j] < best_d:
                best_d = dist[cur, j]
                best = j
        if best < 0:  # only infinite distances left cannot happen on a checked matrix
            for j in range(n):
                if not visited[j]:
                    best = j
                    break
        order[k] = best
        visited[best] = True
        cur = best
    return order


@nb.njit("int64[:](float64[:, ::1], int64, boolean)", cache=True, nogil=True)
def _cheapest_insertion(dist, start, closed):
    # The partial route is a linked list ``succ``; succ[a] == -1 marks the open end, where
    # inserting k after a costs dist[a, k] (the path may end anywhere).  best_cost[k] and
    # best_after[k] cache each outside node's cheapest insertion edge; only nodes whose
    # cached edge was split are rescanned.
    n = dist.shape[0]
    succ = np.full(n, -1, dtype=np.int64)
    inside = np.zeros(n, dtype=np.bool_)
    inside[start] = True
    members = np.empty(n, dtype=np.int64)
    members[0] = start
    count = 1
    if closed:
        succ[start] = start
    best_cost = np.empty(n)
    best_after = np.full(n, start, dtype=np.int64)
    for k in range(n):
        best_cost[k] = dist[start, k] * (2.0 if closed else 1.0)
    for _ in range(n - 1):
        j = -1
        jc = np.inf
        for k in range(n):
            if not inside[k] and best_cost[k] < jc:
                jc = best_cost[k]
                j = k
        if j < 0:
            for k in range(n):
                if not inside[k]:
                    j = k
                    break
        a = best_after[j]
        b = succ[a]
        succ[j] = b
        succ[a] = j
        inside[j] = True
        members[count] = j
        count += 1
        for k in range(n):
            if inside[k]:
                continue
            if best_after[k] == a:  # its cached edge (a, b) no longer exists: rescan
                bc = np.inf
                ba = start
                for t in range(count):
                    u = members[t]
                    v = succ[u]
                    c = dist[u, k] if v < 0 else dist[u, k] + dist[k, v] - dist[u, v]
                    if c < bc:
                        bc = c
                        ba = u
                best_cost[k] = bc
                best_after[k] = ba
            else:
                c1 = dist[a, k] + dist[k, j] - dist[a, j]
                c2 = dist[j, k] if b < 0 else dist[j, k] + dist[k, b] - dist[j, b]
                if c1 < best_cost[k]:
                    best_cost[k] = c1
                    best_after[k] = a
                if c2 < best_cost[k]:
                    best_cost[k] = c2
                    best_after[k] = j
    order = np.empty(n, dtype=np.int64)
    cur = start
    for t in range(n):
        order[t] = cur
        cur = succ[cur]
    return order


def nearest_neighbour(dist: NDArray[np.float64], start: int | None = 0) -> TspResult:
    """Nearest-neighbour order from ``start`` (an open path) or a closed tour (``None``).

    Ties go to the lower node index, so the result is deterministic.
    """
    d = check_distance_matrix(dist)
    check_start(d.shape[0], start)
    order = _nearest_neighbour(d, 0 if start is None else int(start))
    return TspResult(tuple(int(v) for v in order), order_length(d, order, start))


def cheapest_insertion(dist: NDArray[np.float64], start: int | None = 0) -> TspResult:
    """Cheapest-insertion order: repeatedly insert the outside node that lengthens the
    route least, at its best place; an open path may also be extended at its end.
    """
    d = check_distance_matrix(dist)
    check_start(d.shape[0], start)
    order = _cheapest_insertion(d, 0 if start is None else int(start), start is None)
    return TspResult(tuple(int(v) for v in order), order_length(d, order, start))
