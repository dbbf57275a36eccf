"""Alpha-nearness candidate lists (Helsgaun's LKH), from a matrix alone (numba).

A minimum 1-tree (a spanning tree on nodes 1..n-1 plus the two shortest edges of node 0)
is a lower bound on every tour, and optimal tours share most of their edges with it.
The *alpha-nearness* of an edge (i, j) is how much longer the shortest 1-tree that
contains it is: 0 for tree edges, else ``c(i, j) - beta(i, j)`` with ``beta`` the longest
tree edge on the tree path from i to j (the edge that (i, j) would replace).  Candidates
ranked by alpha, computed on transformed costs ``c(i, j) + pi_i + pi_j`` whose node
penalties ``pi`` come from a Held-Karp subgradient ascent (which makes the 1-tree close to
a tour), catch the optimal tour's edges with far fewer candidates than nearest-neighbour
lists: Helsgaun reports that 5 alpha-nearest suffice where 10 nearest neighbours miss
optimal edges, notably on clustered instances.

Everything is O(n^2) per ascent step (Prim's algorithm on the dense matrix), so it needs
no coordinates and works on any symmetric matrix.

References
----------
K. Helsgaun, "An effective implementation of the Lin-Kernighan traveling salesman
heuristic", EJOR 126, 2000.  M. Held and R. M. Karp, "The traveling-salesman problem and
minimum spanning trees: part II", Mathematical Programming 1, 1971.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numba as nb
import numpy as np
from numpy.typing import NDArray

#: Subgradient steps of the ascent (each O(n^2): about 5 ms at n = 1000).
ASCENT_STEPS = 60
#: Steps between two looks at the clock.
ASCENT_CHUNK = 10


@nb.njit(cache=True)
def _one_tree(dist, pi, parent, order, degree):
    """Minimum 1-tree on ``dist + pi_i + pi_j`` (node 0 special); returns its cost.

    ``parent[v]`` is v's tree parent (the root 1 has -1), ``order`` the nodes 1..n-1 in
    the order Prim's algorithm adds them, ``degree`` the 1-tree degrees.
    """
    n = dist.shape[0]
    key = np.full(n, np.inf)
    done = np.zeros(n, dtype=np.bool_)
    degree[:] = 0
    total = 0.0
    root = 1
    key[root] = 0.0
    parent[root] = -1
    for step in range(n - 1):
        u = -1
        best = np.inf
        for v in range(1, n):
            if not done[v] and key[v] < best:
                best = key[v]
                u = v
        done[u] = True
        order[step] = u
        if parent[u] >= 0:
            total += best
            degree[u] += 1
            degree[parent[u]] += 1
        for v in range(1, n):
            if not done[v]:
                w = dist[u, v] + pi[u] + pi[v]
                if w < key[v]:
                    key[v] = w
                    parent[v] = u
    # The special node's two cheapest edges.
    b1 = -1
    b2 = -1
    for v in range(1, n):
        w = dist[0, v] + pi[0] + pi[v]
        if b1 < 0 or w < dist[0, b1] + pi[0] + pi[b1]:
            b2 = b1
            b1 = v
        elif b2 < 0 or w < dist[0, b2] + pi[0] + pi[b2]:
            b2 = v
    total += dist[0, b1] + dist[0, b2] + 2 * pi[0] + pi[b1] + pi[b2]
    degree[0] = 2
    degree[b1] += 1
    degree[b2] += 1
    return total - 2.0 * pi.sum()


@nb.njit(cache=True)
def _ascent(dist, upper_bound, steps, pi, best_pi, state):
    """``steps`` subgradient steps on ``pi`` (Polyak steps, halving when stuck).

    ``state`` = [step factor, steps without improvement, best bound, done flag] carries
    the ascent over calls; ``best_pi`` holds the penalties of the best bound so far.
    """
    n = dist.shape[0]
    parent = np.empty(n, dtype=np.int64)
    order = np.empty(n - 1, dtype=np.int64)
    degree = np.empty(n, dtype=np.int64)
    for _ in range(steps):
        if state[3] != 0.0:
            break
        w = _one_tree(dist, pi, parent, order, degree)
        if w > state[2] + 1e-12 * abs(w):
            state[2] = w
            best_pi[:] = pi
            state[1] = 0.0
        else:
            state[1] += 1.0
            if state[1] >= 5.0:
                state[0] *= 0.5
                state[1] = 0.0
        norm = 0.0
        for v in range(n):
            norm += (degree[v] - 2) ** 2
        if norm == 0:
            state[3] = 1.0  # the 1-tree is a tour: an optimal one
            break
        step = state[0] * max(upper_bound - w, 1e-9 * abs(upper_bound)) / norm
        for v in range(n):
            pi[v] += step * (degree[v] - 2)


@nb.njit(cache=True)
def _alpha_lists(dist, pi, k):
    """The k alpha-nearest other nodes of every node (ties by transformed cost)."""
    n = dist.shape[0]
    parent = np.empty(n, dtype=np.int64)
    order = np.empty(n - 1, dtype=np.int64)
    degree = np.empty(n, dtype=np.int64)
    _one_tree(dist, pi, parent, order, degree)
    # Children lists (CSR) of the spanning tree on 1..n-1, for a walk from every node.
    nchild = np.zeros(n + 1, dtype=np.int64)
    for v in range(1, n):
        if parent[v] >= 0:
            nchild[parent[v] + 1] += 1
    for v in range(n):
        nchild[v + 1] += nchild[v]
    child = np.empty(max(n - 2, 1), dtype=np.int64)
    fill = nchild[:-1].copy()
    for v in range(1, n):
        if parent[v] >= 0:
            child[fill[parent[v]]] = v
            fill[parent[v]] += 1
    out = np.empty((n, k), dtype=np.int64)
    beta = np.empty(n)
    seen = np.zeros(n, dtype=np.bool_)
    stack = np.empty(n, dtype=np.int64)
    alpha = np.empty(n)
    cost = np.empty(n)
    # Special node 0: alpha = c(0, j) minus its second-cheapest edge (0 for the two in the 1-tree).
    c0 = np.empty(n - 1)
    for v in range(1, n):
        c0[v - 1] = dist[0, v] + pi[0] + pi[v]
    second = np.sort(c0)[1] if n > 2 else c0[0]
    for i in range(n):
        for j in range(n):
            cost[j] = dist[i, j] + pi[i] + pi[j]
        if i == 0:
            for j in range(n):
                alpha[j] = max(cost[j] - second, 0.0)
        else:
            # beta[j]: longest tree edge on the path i .. j, by a walk over the tree.
            seen[:] = False
            seen[i] = True
            beta[i] = -np.inf
            top = 0
            stack[0] = i
            while top >= 0:
                u = stack[top]
                top -= 1
                p = parent[u]
                if p >= 0 and not seen[p]:
                    seen[p] = True
                    beta[p] = max(beta[u], dist[u, p] + pi[u] + pi[p])
                    top += 1
                    stack[top] = p
                for q in range(nchild[u], nchild[u + 1]):
                    c = child[q]
                    if not seen[c]:
                        seen[c] = True
                        beta[c] = max(beta[u], dist[u, c] + pi[u] + pi[c])
                        top += 1
                        stack[top] = c
            alpha[0] = max(cost[0] - second, 0.0)
            for j in range(1, n):
                alpha[j] = max(cost[j] - beta[j], 0.0)
        alpha[i] = np.inf
        # The k best by (alpha, cost), kept sorted by insertion: O(n k), not a full sort.
        best_a = np.full(k, np.inf)
        best_c = np.full(k, np.inf)
        for j in range(n):
            if j == i:
                continue
            a = alpha[j]
            c = cost[j]
            if a > best_a[k - 1] or (a == best_a[k - 1] and c >= best_c[k - 1]):
                continue
            q = k - 1
            while q > 0 and (best_a[q - 1] > a or (best_a[q - 1] == a and best_c[q - 1] > c)):
                best_a[q] = best_a[q - 1]
                best_c[q] = best_c[q - 1]
                out[i, q] = out[i, q - 1]
                q -= 1
            best_a[q] = a
            best_c[q] = c
            out[i, q] = j
    return out


def alpha_lists(dist: NDArray[np.float64], k: int, upper_bound: float,
                steps: int = ASCENT_STEPS, time_limit_s: float = math.inf,
                clock: Callable[[], float] = time.perf_counter) -> NDArray[np.int64]:
    """The ``k`` alpha-nearest other nodes of every node, shape (n, k), best first.

    Parameters
    ----------
    dist : ndarray, shape (n, n)
        Symmetric distances, n >= 3.
    k : int
        Candidates per node (at most n - 1).
    upper_bound : float
        Length of some tour, for the ascent's step sizes.
    steps : int
        Subgradient steps (0: alpha on the plain costs).
    time_limit_s : float
        The ascent stops after the chunk of steps that reaches this time on ``clock`` (so
        a short solve is not spent on candidates); without it the result depends only
        on the arguments.
    clock : callable
        The clock of ``time_limit_s`` (wall clock by default; the caller's search clock).
    """
    deadline = clock() + time_limit_s
    d = np.ascontiguousarray(dist, dtype=np.float64)
    n = d.shape[0]
    k = max(1, min(k, n - 1))
    pi = np.zeros(n)
    best_pi = np.zeros(n)
    state = np.array([2.0, 0.0, -np.inf, 0.0])
    done = 0
    while done < steps and state[3] == 0.0 and clock() < deadline:
        chunk = min(ASCENT_CHUNK, steps - done)
        _ascent(d, float(upper_bound), chunk, pi, best_pi, state)
        done += chunk
    return _alpha_lists(d, best_pi, k)
