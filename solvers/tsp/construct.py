"""Construction heuristics: nearest neighbour, cheapest insertion and greedy edge.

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


@nb.njit(cache=True)
def _find(parent, v):
    while parent[v] != v:
        parent[v] = parent[parent[v]]  # path halving
        v = parent[v]
    return v


@nb.njit(cache=True)
def _greedy_edge_tour(dist, neigh):
    """Greedy-edge (greedy matching) tour on the candidate edges, fragments joined by
    nearest end.

    The candidate edges (i, neigh[i, c]) are taken shortest first; one is kept when both
    ends still have degree below 2 and it closes no cycle (union-find).  That leaves paths
    (fragments, a node without kept edges being one); from the end of one fragment the
    tour walks to the nearest free end of another, until all are joined.  O(m k log(m k))
    for the edges plus O(f^2) for f fragments (a few per cent of m on Euclidean points).
    """
    m = dist.shape[0]
    k = neigh.shape[1]
    us = np.empty(m * k, dtype=np.int64)
    vs = np.empty(m * k, dtype=np.int64)
    ws = np.empty(m * k)
    e = 0
    for i in range(m):
        for c in range(k):
            j = neigh[i, c]
            if j != i:
                us[e] = i
                vs[e] = j
                ws[e] = dist[i, j]
                e += 1
    order = np.argsort(ws[:e], kind="mergesort")
    parent = np.arange(m)
    deg = np.zeros(m, dtype=np.int64)
    adj = np.full((m, 2), -1, dtype=np.int64)
    for r in range(e):
        u = us[order[r]]
        v = vs[order[r]]
        if deg[u] >= 2 or deg[v] >= 2:
            continue
        ru = _find(parent, u)
        rv = _find(parent, v)
        if ru == rv:
            continue  # would close a cycle (or is an edge already kept)
        parent[ru] = rv
        adj[u, deg[u]] = v
        deg[u] += 1
        adj[v, deg[v]] = u
        deg[v] += 1
    # Walk fragment by fragment, joining each end to the nearest free end.
    tour = np.empty(m, dtype=np.int64)
    used = np.zeros(m, dtype=np.bool_)
    ends = np.empty(m, dtype=np.int64)
    f = 0
    for v in range(m):
        if deg[v] < 2:
            ends[f] = v
            f += 1
    cur = ends[0]
    count = 0
    while True:
        # Walk the fragment that starts at cur.
        prev = -1
        v = cur
        while True:
            tour[count] = v
            count += 1
            used[v] = True
            nxt = -1
            for s in range(deg[v]):
                w = adj[v, s]
                if w != prev and not used[w]:
                    nxt = w
                    break
            if nxt < 0:
                break
            prev = v
            v = nxt
        if count == m:
            break
        best = -1
        best_d = np.inf
        for r in range(f):
            w = ends[r]
            if not used[w] and dist[v, w] < best_d:
                best_d = dist[v, w]
                best = w
        cur = best
    return tour


def greedy_edge_tour(dist: NDArray[np.float64], neigh: NDArray[np.int64]) -> NDArray[np.int64]:
    """A closed tour (array of all nodes) by greedy matching on the candidate lists
    ``neigh`` (shape (m, k)), fragments joined by nearest end; see :func:`_greedy_edge_tour`.

    Greedy starts are the usual choice for Lin-Kernighan (Johnson and McGeoch, 1997: about
    15-20 % above the optimum on random Euclidean points, against 25 % for nearest
    neighbour, and LK from it ends shorter and sooner).
    """
    d = check_distance_matrix(dist)
    nb_ = np.ascontiguousarray(neigh, dtype=np.int64)
    if nb_.ndim != 2 or nb_.shape[0] != d.shape[0]:
        raise ValueError(f"neigh must have shape ({d.shape[0]}, k), got {nb_.shape}")
    if d.shape[0] == 1:
        return np.zeros(1, dtype=np.int64)
    return _greedy_edge_tour(d, nb_)
