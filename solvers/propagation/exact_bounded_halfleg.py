"""The informer-aware half-leg completion term of ``exact-bounded``.

A completion of a state (informed set S, current point ``x_0 = u_p``) is a path
``x_0, x_1, ..., x_m`` (m = |U|, U the uninformed agents): step t meets the informee
``j_t`` in U at ``x_t = u_{i_t j_t}``, its informer ``i_t`` informed before.  Writing
``d_t = ||x_{t-1} - x_t||`` and ``c_t = (d_t + d_{t+1}) / 2`` for t < m, ``c_m = d_m / 2``:

    L = d_1 + ... + d_m = d_1 / 2 + c_1 + ... + c_m          (each leg is half of two c's)

What the neighbours of ``x_t`` can be
    ``x_{t+1}`` informs ``j_{t+1}``, which is in U and not ``j_t``; ``x_{t-1}`` (t > 1)
    informs ``j_{t-1}``, also in U and not ``j_t``; for t = 1 the neighbour is ``u_p``.
    Neither is ``x_t``'s own pair: ``j_{t+1}`` is uninformed at step t, so it is not
    ``i_t``; ``x_{t-1}`` would have to be the meeting of ``j_t`` informing ``i_t``, but
    ``j_t`` is not informed before step t.  And the two are different pairs (one pair met
    twice would inform an agent already informed).  So the two neighbours of
    ``x_t`` are two different members of the candidate set

        C(i, j) = {u_ab : {a, b} != {i, j}, b in U - {j}, a can inform b} + {u_p}

    with ``i = i_t, j = j_t`` (the informer of the neighbour is not restricted: every
    agent other than its informee qualifies, so the term is valid for every S).  This is
    what round 3's half-leg term got wrong: it let the point of the same pair (``u_ij``
    lies in the clusters of both i and j, at distance 0) or a meeting whose informee is
    already informed count as a neighbour, which made the term worth 0.10 of the optimum.

The term
    With ``a_j = min over informers i of (d1 + d2) / 2`` (d1 <= d2 the two smallest
    distances from ``u_ij`` to ``C(i, j)``) and ``b_j`` any lower bound on half the
    distance from a point ``u_ij`` to its nearest other point: ``c_t >= a_{j_t}`` for
    t < m and ``c_m >= b_{j_m}``, so

        L >= e / 2 + sum_{j in U} a_j - max_{j in U} (a_j - b_j),

    e the distance from ``u_p`` to the nearest cluster of U (``H``; ``d_1 >= e``).  Every
    quantity is a minimum over a superset of what a completion realises, so the term is
    admissible.  ``b_j`` is static (the nearest point of any pair), so only ``a_j``
    depends on the state.

Measured (why it is off by default)
    Valid, and useless next to the group term: along the optimal paths of uniform n = 20,
    clustered and near-parallel n = 18 (seed 0, 12 groups x 2 splits) it is 0.09 to 0.83
    (mostly 0.3 to 0.5) of the cost to go and never above the group and pair terms, which
    are 0.63 to 1.0 of it; one exact sweep at the optimum of uniform n = 20 keeps 41,731
    live states without it and 41,695 with it.  The candidate points are too dense: every
    one of the ``n(n-1)/2`` meeting points is a candidate neighbour, the path uses
    ``n - 1`` of them, so nearest-neighbour distances are about ``sqrt(n / 2)`` times
    shorter than the path's legs.

Cost
    Each point keeps its ``K`` nearest other points (unordered codes) with distances and
    a bit mask of the agents each can inform; a scan of that list stops at the first
    distance not below the current second smallest.  A list that ends before two
    candidates are found is completed with its last distance (every point beyond it is
    at least as far), so truncation keeps the term admissible.  The informers of each j
    are tried by increasing ``(e1 + e2) / 2`` of their list's first two entries (a lower
    bound on their value whatever U), stopping when that reaches the best value found.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.propagation.exact_bounded_tables import unordered_columns


#: Nearest other points kept per point (0 turns the term off).
NEIGHBOURS = 24


@numba.njit(cache=True)
def _build(D, can_meet, K):  # pragma: no cover - numba
    n = can_meet.shape[0]
    col, codes = unordered_columns(n)
    m = codes.shape[0]
    K = min(K, m - 1)
    informs = np.zeros(m, dtype=np.int64)
    for c in range(m):
        x, y = codes[c] // n, codes[c] % n
        if x > 0 and can_meet[y, x]:
            informs[c] |= np.int64(1) << (x - 1)
        if can_meet[x, y]:
            informs[c] |= np.int64(1) << (y - 1)
    nb_dist = np.empty((m, K))
    nb_inf = np.empty((m, K), dtype=np.int64)
    dist = np.empty(m)
    for c in range(m):
        for e in range(m):
            dist[e] = D[codes[c], codes[e]]
        dist[c] = np.inf
        order = np.argsort(dist)
        for x in range(K):
            nb_dist[c, x] = dist[order[x]]
            nb_inf[c, x] = informs[order[x]]
    # Informer points of each j, by their U-independent lower value.
    inf_col = np.full((n, n), -1, dtype=np.int64)
    inf_lb = np.full((n, n), np.inf)
    inf_cnt = np.zeros(n, dtype=np.int64)
    b_half = np.full(n, np.inf)
    lbs = np.empty(n)
    cs = np.empty(n, dtype=np.int64)
    for j in range(1, n):
        s = 0
        for i in range(n):
            if i == j or not can_meet[i, j]:
                continue
            c = col[min(i, j) * n + max(i, j)]
            cs[s] = c
            lbs[s] = 0.5 * (nb_dist[c, 0] + nb_dist[c, min(1, K - 1)])
            b_half[j] = min(b_half[j], 0.5 * nb_dist[c, 0])
            s += 1
        order = np.argsort(lbs[:s])
        for x in range(s):
            inf_col[j, x] = cs[order[x]]
            inf_lb[j, x] = lbs[order[x]]
        inf_cnt[j] = s
    return nb_dist, nb_inf, inf_col, inf_lb, inf_cnt, b_half


@numba.njit(cache=True)
def half_leg(H, a, mask, n, hl):  # pragma: no cover - numba
    """The term of the module docstring at point a (unordered code) with informed
    ``mask`` (bit k-1 = agent k informed), ``hl`` = :attr:`HalfLeg.arrays`; 0 when the
    lists are empty (the term is off)."""
    D, codes, nb_dist, nb_inf, inf_col, inf_lb, inf_cnt, b_half = hl
    K = nb_dist.shape[1]
    if K < 2:
        return 0.0
    full = (np.int64(1) << (n - 1)) - 1
    U = full & ~mask
    e = np.inf
    for k in range(1, n):
        if (U >> (k - 1)) & 1 and H[a, k] < e:
            e = H[a, k]
    total = 0.5 * e
    corr = 0.0
    for j in range(1, n):
        bit = np.int64(1) << (j - 1)
        if not U & bit:
            continue
        Uj = U & ~bit
        best = np.inf
        for x in range(inf_cnt[j]):
            if inf_lb[j, x] >= best:
                break
            c = inf_col[j, x]
            d1 = D[a, codes[c]]  # the current point is a candidate neighbour
            d2 = np.inf
            done = False
            for y in range(K):
                d = nb_dist[c, y]
                if d >= d2:
                    done = True
                    break
                if nb_inf[c, y] & Uj:
                    if d < d1:
                        d2 = d1
                        d1 = d
                    else:
                        d2 = d
            if not done:
                # The list ended: every point beyond it is at least its last distance.
                last = nb_dist[c, K - 1]
                if last < d1:
                    d2 = d1
                    d1 = last
                if last < d2:
                    d2 = last
            v = 0.5 * (d1 + d2)
            if v < best:
                best = v
        total += best
        if best - b_half[j] > corr:
            corr = best - b_half[j]
    return total - corr


@dataclass(frozen=True)
class HalfLeg:
    """Neighbour lists for :func:`half_leg` (``NEIGHBOURS`` nearest points per point)."""

    D: NDArray[np.float64]
    codes: NDArray[np.int64]
    nb_dist: NDArray[np.float64]
    nb_inf: NDArray[np.int64]
    inf_col: NDArray[np.int64]
    inf_lb: NDArray[np.float64]
    inf_cnt: NDArray[np.int64]
    b_half: NDArray[np.float64]

    @classmethod
    def of(cls, D: NDArray[np.float64], can_meet: NDArray[np.bool_],
           neighbours: int = NEIGHBOURS) -> HalfLeg:
        n = can_meet.shape[0]
        if neighbours < 2 or n < 3:
            return cls.off(n)
        return cls(D, unordered_columns(n)[1], *_build(D, can_meet, int(neighbours)))

    @classmethod
    def off(cls, n: int) -> HalfLeg:
        """Empty lists: :func:`half_leg` returns 0."""
        return cls(np.zeros((1, 1)), unordered_columns(n)[1], np.zeros((1, 0)), np.zeros((1, 0), np.int64),
                   np.zeros((n, 1), np.int64), np.zeros((n, 1)), np.zeros(n, np.int64),
                   np.zeros(n))

    @property
    def neighbours(self) -> int:
        return int(self.nb_dist.shape[1])

    @property
    def nbytes(self) -> int:
        return int(sum(a.nbytes for a in self.arrays[1:]))

    @property
    def arrays(self) -> tuple:
        """The tuple :func:`half_leg` takes."""
        return (self.D, self.codes, self.nb_dist, self.nb_inf, self.inf_col, self.inf_lb,
                self.inf_cnt, self.b_half)
