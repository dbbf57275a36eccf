"""Held-Karp dynamic programming: the exact cross-check for small instances.

O(2^n n^2) time and O(2^n n) memory; meant for n <= :data:`MAX_HELD_KARP_N`.  Works on any
(also asymmetric) cost matrix, so it checks the open path both as a path on the distance
matrix and as a closed tour on problem A's cost matrix.

References
----------
M. Held and R. M. Karp, "A dynamic programming approach to sequencing problems",
J. SIAM 10(1), 1962.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.tsp.tours import TspResult, check_distance_matrix, check_start, order_length

#: 2^15 * 16 float64 states = 4 MiB; n = 20 would need 160 MiB and minutes.
MAX_HELD_KARP_N = 16


@nb.njit("int64[:](float64[:, ::1], int64, boolean)", cache=True, nogil=True)
def _held_karp(cost, start, closed):
    n = cost.shape[0]
    others = np.empty(n - 1, dtype=np.int64)
    t = 0
    for v in range(n):
        if v != start:
            others[t] = v
            t += 1
    m = n - 1
    full = (1 << m) - 1
    dp = np.full((1 << m, m), np.inf)
    parent = np.full((1 << m, m), -1, dtype=np.int64)
    for j in range(m):
        dp[1 << j, j] = cost[start, others[j]]
    for mask in range(1, full + 1):
        for j in range(m):
            if not (mask >> j) & 1:
                continue
            cur = dp[mask, j]
            if cur == np.inf:
                continue
            for k in range(m):
                if (mask >> k) & 1:
                    continue
                nm = mask | (1 << k)
                c = cur + cost[others[j], others[k]]
                if c < dp[nm, k]:
                    dp[nm, k] = c
                    parent[nm, k] = j
    best = np.inf
    last = 0
    for j in range(m):
        c = dp[full, j] + (cost[others[j], start] if closed else 0.0)
        if c < best:
            best = c
            last = j
    order = np.empty(n, dtype=np.int64)
    order[0] = start
    mask = full
    j = last
    for pos in range(n - 1, 0, -1):
        order[pos] = others[j]
        pj = parent[mask, j]
        mask ^= 1 << j
        j = pj
    return order


def held_karp(cost: NDArray[np.float64], start: int | None = 0) -> TspResult:
    """The optimal open path from ``start`` (or closed tour for ``start=None``).

    Raises
    ------
    ValueError
        If n exceeds :data:`MAX_HELD_KARP_N`.
    """
    d = check_distance_matrix(cost)
    n = d.shape[0]
    check_start(n, start)
    if n > MAX_HELD_KARP_N:
        raise ValueError(f"Held-Karp is for n <= {MAX_HELD_KARP_N}, got n = {n}")
    if n <= 1:
        return TspResult(tuple(range(n)), 0.0, 0.0, True)
    order = _held_karp(d, 0 if start is None else int(start), start is None)
    length = order_length(d, order, start)
    return TspResult(tuple(int(v) for v in order), length, length, True)
