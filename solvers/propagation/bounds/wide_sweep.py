"""The threshold sweep past n = 60: two-word set masks, distances on the fly, no pair table.

Why a second sweep
    :func:`~orderbench.solvers.propagation.exact_bounded.sparse_dp` keeps a dense
    ``n^2 x n^2`` distance table (800 MB at n = 100), an ``n^2 x n x n`` pair table
    (8 n^4 bytes, built in ``O(n^5)``: about 6 s at n = 60, over a minute at n = 100) and
    63-bit set masks, so the threshold sweep of :mod:`.threshold` stopped at n = 60.  Yet
    where it runs it is the strongest bound by far (uniform n = 60 seed 0 in 60 s: 0.645
    from the neighbour tree's 0.329).  This module is the same sweep, for bounds only,
    made to fit n <= :data:`MAX_N`:

    - a set is two int64 words (agents 1..63 in ``lo``, 64..126 in ``hi``), layers sorted
      by ``(hi, lo)`` and searched by a lexicographic binary search;
    - distances ``||u_p - u_q||`` are computed from the ``n^2`` points when needed (the
      points fit in cache; the table did not);
    - the completion bound is the largest of three terms, each admissible for the
      reasons given in :mod:`..exact_bounded_tables` (each keeps only some meetings of any
      completion; dropping points of a polyline never lengthens it): the one-cluster term
      ``max over uninformed k of min over l ||u_p - u_lk||`` (``exact-dp``'s; an
      ``n^2 x n`` table, each point's clusters sorted by decreasing distance so that the
      first uninformed one gives it); the **far-pair term**, the pair term (the shortest
      path from ``u_p`` through two uninformed clusters, in either order) over the pairs
      of the :data:`FAR_CLUSTERS` clusters farthest from ``u_p`` only (a maximum over
      fewer pairs is still a lower bound; built in ``O(n^3 K^2)`` instead of
      ``O(n^5)``, the pairs sorted by value so that the first one with both agents
      uninformed gives it); and the group terms ``W_q(R_q(S), p)`` (one per k-means
      split; built here with distances on the fly);
    - only the previous layer is kept (no backtrack: a bound needs no path), so memory is
      two layers plus the tables.

Validity (as for the sweep of ``exact-bounded``)
    With threshold T only states with ``V + h <= T`` are kept.  Every prefix of a path of
    cost at most T passes (``h`` is admissible, V is at most the prefix's length), so:
    if the last layer holds a state, its least value is the optimum (every path of cost
    <= T was found; dominance keeps one of each optimal prefix's class, below); if none
    survives, every path has a first pruned state, generated from live states with
    value at most its prefix's length, so the path costs at least that state's
    ``V + h``: the least ``V + h`` over the pruned states is a lower bound (above T); a
    sweep stopped by time or memory proves the least of the last finished layer's
    ``V + h`` and of the pruned states' so far (every path crosses that layer live or was
    pruned before).  Dominance (``V(S, p) + ||u_p - u_p'|| <= V(S, p')`` drops ``(S, p')``)
    keeps these facts: any continuation of p' can follow p at no more cost (triangle
    inequality), so a path through a dropped state has a path at most as long through
    the dominating one.
"""

from __future__ import annotations

import logging
import math
import time

import numba
import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.propagation.bounds.groups import kmeans_groups
from orderbench.solvers.propagation.common import MeetingArrays
from orderbench.solvers.propagation.exact_bounded import SweepResult
from orderbench.solvers.propagation.exact_bounded_tables import ROUND_DOWN, unordered_columns
from orderbench.solvers.propagation.exact_dp import PRUNE_TOL_REL

log = logging.getLogger(__name__)

#: Largest n: two 63-bit words per set.
MAX_N = 127
#: Candidate target sets handled per numba call (keeps deadline checks frequent).
TARGETS_PER_CHUNK = 2048
#: Aimed-at seconds per chunk, and the fewest targets in one (uniform n = 100 at 0.78 of
#: the best known: layer 5 from 865k states took 29 s in chunks of 2048, past a deadline
#: of 18 s).
CHUNK_S = 0.5
MIN_TARGETS_PER_CHUNK = 8
#: Seconds of a layer's extension per source state and agent (that layer: 29 s for
#: 865k states at n = 100, rounded up), to size a layer's first chunk.
EXTEND_S_PER_STATE_AGENT = 4e-7
#: Seconds one 6-group table takes at n = 100 (measured 6 to 20 s at load 7 on the
#: 2-core development machine; the build grows about as n^4 and 2.5-fold per group).
GROUP_TABLE_S_AT_100 = 10.0
#: Clusters per point of the restricted pair term (the K farthest; K(K-1)/2 pairs).
FAR_CLUSTERS = 8


@numba.njit(cache=True, inline="always")
def _dist(xy, a, b):  # pragma: no cover - numba
    return math.hypot(xy[a, 0] - xy[b, 0], xy[a, 1] - xy[b, 1])


@numba.njit(cache=True, inline="always")
def _has(lo, hi, k, w):  # pragma: no cover - numba
    """Whether agent k is in the set: agents 1..w in ``lo``, the others in ``hi``."""
    if k <= w:
        return (lo >> (k - 1)) & 1
    return (hi >> (k - 1 - w)) & 1


@numba.njit(cache=True, inline="always")
def _with(lo, hi, k, w):  # pragma: no cover - numba
    """The set plus agent k, as (lo, hi)."""
    if k <= w:
        return lo | (np.int64(1) << (k - 1)), hi
    return lo, hi | (np.int64(1) << (k - 1 - w))


@numba.njit(cache=True, inline="always")
def _without(lo, hi, k, w):  # pragma: no cover - numba
    if k <= w:
        return lo & ~(np.int64(1) << (k - 1)), hi
    return lo, hi & ~(np.int64(1) << (k - 1 - w))


@numba.njit(cache=True)
def _find(m_lo, m_hi, lo, hi):  # pragma: no cover - numba
    """Index of the set (lo, hi) in the layer sorted by (hi, lo), or -1."""
    a = 0
    b = m_lo.shape[0]
    while a < b:
        mid = (a + b) // 2
        if m_hi[mid] < hi or (m_hi[mid] == hi and m_lo[mid] < lo):
            a = mid + 1
        else:
            b = mid
    if a < m_lo.shape[0] and m_lo[a] == lo and m_hi[a] == hi:
        return a
    return -1


@numba.njit(cache=True)
def cluster_reach(xy, can_meet):  # pragma: no cover - numba
    """``H[a, k] = min over l of ||u_a - u_lk||`` for every point code a."""
    n = can_meet.shape[0]
    H = np.full((n * n, n), np.inf)
    for i in range(n):
        for j in range(i, n):
            a = i * n + j
            for k in range(1, n):
                best = np.inf
                for l in range(n):
                    if can_meet[l, k]:
                        d = _dist(xy, a, l * n + k)
                        if d < best:
                            best = d
                H[a, k] = best
            # u_ij = u_ji: the mirrored row is the same.
            H[j * n + i, :] = H[a, :]
    return H


@numba.njit(cache=True)
def far_pairs(xy, H, Hord, can_meet, K):  # pragma: no cover - numba
    """The pair term of :mod:`..exact_bounded_tables` restricted to the ``K`` clusters
    farthest from each point: for every point a and every pair {k1, k2} of them, the
    shortest path from u_a through C_k1 and C_k2 in either order (``min over b in C_k1 of
    ||u_a - u_b|| + H[b, k2]``, and the same with k1, k2 swapped).  Returned as
    ``(value, k1, k2)`` rows per point, sorted by decreasing value, so that the term at a
    state is the first row whose two agents are both uninformed."""
    n = can_meet.shape[0]
    K = min(K, n - 1)
    npairs = K * (K - 1) // 2
    vals = np.zeros((n * n, max(npairs, 1)))
    ks = np.zeros((n * n, max(npairs, 1), 2), dtype=np.int32)
    via = np.empty((K, K))
    tv = np.empty(max(npairs, 1))
    tk = np.empty((max(npairs, 1), 2), dtype=np.int32)
    for i in range(n):
        for j in range(i, n):
            a = i * n + j
            for x in range(K):
                k1 = Hord[a, x]
                for y in range(K):
                    if x == y:
                        continue
                    k2 = Hord[a, y]
                    best = np.inf
                    for l in range(n):
                        if can_meet[l, k1]:
                            bb = l * n + k1
                            v = _dist(xy, a, bb) + H[bb, k2]
                            if v < best:
                                best = v
                    via[x, y] = best
            c = 0
            for x in range(K):
                for y in range(x + 1, K):
                    tv[c] = min(via[x, y], via[y, x])
                    tk[c, 0] = Hord[a, x]
                    tk[c, 1] = Hord[a, y]
                    c += 1
            order = np.argsort(-tv[:c])
            for z in range(c):
                vals[a, z] = tv[order[z]]
                ks[a, z, 0] = tk[order[z], 0]
                ks[a, z, 1] = tk[order[z], 1]
            vals[j * n + i] = vals[a]
            ks[j * n + i] = ks[a]
    return vals, ks


@numba.njit(cache=True)
def group_completion(xy, can_meet, labels, r):  # pragma: no cover - numba
    """``W[R, col]``: :mod:`..exact_bounded_tables`'s group term (the cheapest path from a
    point entering the groups of R one by one, each first entry's informer in a group
    outside R or entered before), the same backward DP with distances on the fly; only
    the columns whose two agents are outside R are filled (the others are never read);
    float32 rounded down."""
    n = can_meet.shape[0]
    col, codes = unordered_columns(n)
    m = codes.shape[0]
    W = np.full((1 << r, m), np.inf, dtype=np.float32)
    W[0, :] = 0.0
    needed = np.zeros(m, dtype=np.int64)
    for a in range(m):
        i, j = codes[a] // n, codes[a] % n
        if labels[i] > 0:
            needed[a] |= np.int64(1) << (labels[i] - 1)
        if labels[j] > 0:
            needed[a] |= np.int64(1) << (labels[j] - 1)
    cnt = 0
    for i in range(n):
        for j in range(1, n):
            if can_meet[i, j] and labels[i] != labels[j]:
                cnt += 1
    ent_code = np.empty(cnt, dtype=np.int64)
    ent_to = np.empty(cnt, dtype=np.int64)
    ent_from = np.empty(cnt, dtype=np.int64)
    c = 0
    for i in range(n):
        for j in range(1, n):
            if can_meet[i, j] and labels[i] != labels[j]:
                ent_code[c] = min(i, j) * n + max(i, j)
                ent_to[c] = labels[j]
                ent_from[c] = labels[i]
                c += 1
    cost = np.empty(cnt)
    cand = np.empty(cnt, dtype=np.int64)
    for R in range(1, 1 << r):
        s = 0
        for t in range(cnt):
            g = ent_to[t]
            if not (R >> (g - 1)) & 1:
                continue
            f = ent_from[t]
            if f != 0 and (R >> (f - 1)) & 1:
                continue
            v = W[R & ~(1 << (g - 1)), col[ent_code[t]]]
            if v < np.inf:
                cost[s] = v
                cand[s] = ent_code[t]
                s += 1
        rank = np.argsort(cost[:s])
        sc = cost[:s][rank]
        sn = cand[:s][rank]
        for a in range(m):
            if needed[a] & R:
                continue
            ca = codes[a]
            best = np.inf
            for x in range(s):
                # Entries by increasing cost to go: stop at the first whose cost alone
                # reaches the best (distances are >= 0), which keeps the minimum exact.
                if sc[x] >= best:
                    break
                v = _dist(xy, ca, sn[x]) + sc[x]
                if v < best:
                    best = v
            if best < np.inf:
                W[R, a] = np.float32(best * ROUND_DOWN)
    return W


@numba.njit(cache=True)
def _h(H, Hord, PV, PK, a, lo, hi, n, need, col, W, gm_lo, gm_hi,
       w):  # pragma: no cover - numba
    """Admissible completion bound at point a (unordered code) with informed set (lo, hi):
    the largest group term and the one-cluster term (``Hord[a]`` lists the clusters by
    decreasing ``H[a, k]``, so the first uninformed one is the maximum); returns early
    once above ``need`` (the value returned is still a lower bound)."""
    ca = col[a]
    best = 0.0
    for q in range(W.shape[0]):
        R = 0
        for g in range(gm_lo.shape[1]):
            if not (lo & gm_lo[q, g]) and not (hi & gm_hi[q, g]):
                R |= 1 << g
        v = np.float64(W[q, R, ca])
        if v > best:
            best = v
            if best > need:
                return best
    for x in range(PV.shape[1]):
        if PK[a, x, 0] == 0:
            break  # no pairs (n < 3)
        if not _has(lo, hi, PK[a, x, 0], w) and not _has(lo, hi, PK[a, x, 1], w):
            if PV[a, x] > best:
                best = PV[a, x]
                if best > need:
                    return best
            break
    for x in range(Hord.shape[1]):
        k = Hord[a, x]
        if not _has(lo, hi, k, w):
            return max(best, H[a, k])
    return best


@numba.njit(cache=True)
def _first_layer(xy, can_meet, H, Hord, PV, PK, col, W, gm_lo, gm_hi, ub,
                 w):  # pragma: no cover - numba
    n = can_meet.shape[0]
    lo = np.empty(n, dtype=np.int64)
    hi = np.empty(n, dtype=np.int64)
    pts = np.empty(n, dtype=np.int32)
    vals = np.empty(n)
    c = 0
    fmin = np.inf
    pruned_fmin = np.inf
    for k in range(1, n):
        if not can_meet[0, k]:
            continue
        v = math.hypot(xy[k, 0], xy[k, 1])
        slo, shi = _with(np.int64(0), np.int64(0), k, w)
        h = _h(H, Hord, PV, PK, k, slo, shi, n, ub - v, col, W, gm_lo, gm_hi, w)
        if v + h <= ub:
            lo[c] = slo
            hi[c] = shi
            pts[c] = k
            vals[c] = v
            fmin = min(fmin, v + h)
            c += 1
        else:
            pruned_fmin = min(pruned_fmin, v + h)
    # Sort by (hi, lo) (one agent each: agents 1..w have hi = 0 and come first).
    order = np.argsort(lo[:c], kind="mergesort")
    order = order[np.argsort(hi[:c][order], kind="mergesort")]
    offsets = np.arange(c + 1).astype(np.int64)
    return (lo[:c][order].copy(), hi[:c][order].copy(), offsets, pts[:c][order].copy(),
            vals[:c][order].copy(), fmin, pruned_fmin)


@numba.njit(cache=True)
def _targets(m_lo, m_hi, n, w):  # pragma: no cover - numba
    """Every live set plus one agent not in it, sorted by (hi, lo), unique."""
    cnt = m_lo.shape[0] * (n - 1)
    lo = np.empty(cnt, dtype=np.int64)
    hi = np.empty(cnt, dtype=np.int64)
    c = 0
    for t in range(m_lo.shape[0]):
        for k in range(1, n):
            if not _has(m_lo[t], m_hi[t], k, w):
                lo[c], hi[c] = _with(m_lo[t], m_hi[t], k, w)
                c += 1
    order = np.argsort(lo[:c], kind="mergesort")
    order = order[np.argsort(hi[:c][order], kind="mergesort")]
    out_lo = np.empty(c, dtype=np.int64)
    out_hi = np.empty(c, dtype=np.int64)
    u = 0
    for x in range(c):
        a = order[x]
        if u > 0 and out_lo[u - 1] == lo[a] and out_hi[u - 1] == hi[a]:
            continue
        out_lo[u] = lo[a]
        out_hi[u] = hi[a]
        u += 1
    return out_lo[:u].copy(), out_hi[:u].copy()


@numba.njit(cache=True)
def _extend(xy, can_meet, H, Hord, PV, PK, col, W, gm_lo, gm_hi, ub, m_lo, m_hi, offsets,
            pts, vals, t_lo, t_hi, w):  # pragma: no cover - numba
    """Live states of the target sets (one layer up), pulled from the live states of
    ``T - k`` for each last informee k (the pull sweep of ``exact-bounded``: the states of
    a set by increasing value, the scan stopping at the first whose value alone reaches
    the best so far), with dominance.  Returns (lo, hi, offsets, point codes, values,
    least V + h of the live states, states pruned, least V + h of the pruned states)."""
    n = can_meet.shape[0]
    nt_sets = t_lo.shape[0]
    per_set = n * (n - 1) // 2
    out_lo = np.empty(nt_sets, dtype=np.int64)
    out_hi = np.empty(nt_sets, dtype=np.int64)
    out_off = np.zeros(nt_sets + 1, dtype=np.int64)
    cap = nt_sets * 8 + per_set
    out_pts = np.empty(cap, dtype=np.int32)
    out_vals = np.empty(cap)
    best = np.full(n * n, np.inf)
    touched = np.empty(n * n, dtype=np.int64)
    members = np.empty(n, dtype=np.int64)
    tmp_v = np.empty(per_set)
    tmp_p = np.empty(per_set, dtype=np.int32)
    ns = 0
    nstates = 0
    fmin = np.inf
    pruned = 0
    pruned_fmin = np.inf
    for t in range(nt_sets):
        Tlo = t_lo[t]
        Thi = t_hi[t]
        c = 0
        for a in range(1, n):
            if _has(Tlo, Thi, a, w):
                members[c] = a
                c += 1
        nt = 0
        for kk in range(c):
            k = members[kk]
            plo, phi = _without(Tlo, Thi, k, w)
            idx = _find(m_lo, m_hi, plo, phi)
            if idx < 0:
                continue
            lo = offsets[idx]
            hi = offsets[idx + 1]
            for ll in range(c + 1):
                l = 0 if ll == c else members[ll]
                if l == k or not can_meet[l, k]:
                    continue
                b = l * n + k if l < k else k * n + l
                cur = best[b]
                if cur == np.inf:
                    touched[nt] = b
                    nt += 1
                for q in range(lo, hi):
                    v = vals[q]
                    if v >= cur:
                        break
                    d = v + _dist(xy, pts[q], b)
                    if d < cur:
                        cur = d
                best[b] = cur
        m = 0
        for x in range(nt):
            b = touched[x]
            v = best[b]
            best[b] = np.inf
            if v == np.inf:
                continue
            h = (_h(H, Hord, PV, PK, b, Tlo, Thi, n, ub - v, col, W, gm_lo, gm_hi, w)
                 if c < n - 1 else 0.0)
            if v + h > ub:
                pruned += 1
                pruned_fmin = min(pruned_fmin, v + h)
                continue
            fmin = min(fmin, v + h)
            tmp_v[m] = v
            tmp_p[m] = b
            m += 1
        if m == 0:
            continue
        order = np.argsort(tmp_v[:m])
        if nstates + m > out_pts.shape[0]:
            grown = max(2 * out_pts.shape[0], nstates + m)
            np_ = np.empty(grown, dtype=np.int32)
            np_[:nstates] = out_pts[:nstates]
            nv = np.empty(grown)
            nv[:nstates] = out_vals[:nstates]
            out_pts = np_
            out_vals = nv
        out_lo[ns] = Tlo
        out_hi[ns] = Thi
        kept = 0
        for x in range(m):
            o = order[x]
            px = tmp_p[o]
            vx = tmp_v[o]
            dominated = False
            for y in range(nstates, nstates + kept):
                if out_vals[y] + _dist(xy, out_pts[y], px) <= vx:
                    dominated = True
                    break
            if dominated:
                continue
            out_pts[nstates + kept] = px
            out_vals[nstates + kept] = vx
            kept += 1
        nstates += kept
        ns += 1
        out_off[ns] = nstates
    return (out_lo[:ns].copy(), out_hi[:ns].copy(), out_off[:ns + 1].copy(),
            out_pts[:nstates].copy(), out_vals[:nstates].copy(), fmin, pruned, pruned_fmin)


class WideTables:
    """The sweep's tables: the points ``xy[code]``, the one-cluster table ``H``, the
    column of each unordered code, the group tables ``W[q]`` and each group's agents as
    two words (``gm_lo[q, g]``, ``gm_hi[q, g]``)."""

    def __init__(self, arrays: MeetingArrays, positions: NDArray[np.float64] | None, *,
                 groups: int = 0, splits: int = 1, seed: int = 0, lo_bits: int = 63,
                 base: WideTables | None = None, far_clusters: int = FAR_CLUSTERS) -> None:
        n = arrays.n
        if not 1 <= lo_bits <= 63 or n - 1 - lo_bits > 63:
            raise ValueError(f"wide sweep: n = {n} does not fit two words of {lo_bits} and "
                             "63 agents")
        self.n = n
        #: Agents 1..lo_bits are kept in the first word (63; tests use fewer so that small
        #: instances exercise the second word).
        self.lo_bits = int(lo_bits)
        if base is not None and base.n == n:
            self.xy, self.H, self.Hord = base.xy, base.H, base.Hord
            self.PV, self.PK = base.PV, base.PK
        else:
            self.xy = np.ascontiguousarray(arrays.points.reshape(n * n, 2))
            self.H = cluster_reach(self.xy, arrays.can_meet)
            # Clusters 1..n-1 of every point by decreasing distance: the one-cluster term
            # is the first uninformed one (O(1) for the small sets of the early layers).
            self.Hord = np.ascontiguousarray(
                (np.argsort(-self.H[:, 1:], axis=1, kind="stable") + 1).astype(np.int32))
            self.PV, self.PK = far_pairs(self.xy, self.H, self.Hord, arrays.can_meet,
                                         int(far_clusters))
        self.col = unordered_columns(n)[0]
        r = min(int(groups), n - 1)
        m = n * (n - 1) // 2
        if positions is None or r < 2:
            self.W = np.zeros((1, 1, m), dtype=np.float32)
            self.gm_lo = np.zeros((1, 0), dtype=np.int64)
            self.gm_hi = np.zeros((1, 0), dtype=np.int64)
            return
        tables, lo, hi = [], [], []
        for q in range(max(1, int(splits))):
            labels = kmeans_groups(np.asarray(positions, dtype=np.float64), r,
                                   rng_from_seed(seed + q)).astype(np.int64)
            tables.append(group_completion(self.xy, arrays.can_meet, labels, r))
            glo, ghi = np.zeros(r, np.int64), np.zeros(r, np.int64)
            for k in range(1, n):
                g = int(labels[k]) - 1
                if k <= lo_bits:
                    glo[g] |= np.int64(1) << (k - 1)
                else:
                    ghi[g] |= np.int64(1) << (k - 1 - lo_bits)
            lo.append(glo)
            hi.append(ghi)
        self.W = np.stack(tables)
        self.gm_lo = np.stack(lo)
        self.gm_hi = np.stack(hi)

    @property
    def groups(self) -> int:
        return int(self.gm_lo.shape[1])

    @property
    def splits(self) -> int:
        return int(self.gm_lo.shape[0])

    @property
    def nbytes(self) -> int:
        return int(self.xy.nbytes + self.H.nbytes + self.Hord.nbytes + self.PV.nbytes
                   + self.PK.nbytes + self.W.nbytes)

    @classmethod
    def within(cls, arrays: MeetingArrays, positions: NDArray[np.float64], *, seed: int,
               time_s: float, max_groups: int, splits: int, max_bytes: float,
               first_groups: int = 6, growth_per_group: float = 2.5,
               far_clusters: int = FAR_CLUSTERS) -> WideTables:
        """The tables with the most groups predicted to be built in ``time_s``: the first
        group table has the most groups up to ``first_groups`` whose predicted time
        (:data:`GROUP_TABLE_S_AT_100` scaled by ``(n/100)^4`` and ``growth_per_group`` per
        group) fits, then one group more while the last build's time times
        ``growth_per_group`` fits in what is left (and the tables in ``max_bytes``)."""
        began = time.perf_counter()
        n = arrays.n
        m = n * (n - 1) // 2
        tab = cls(arrays, None, far_clusters=far_clusters)

        def left_s() -> float:
            return time_s - (time.perf_counter() - began)

        r = min(first_groups, max_groups, n - 1)
        unit_s = splits * GROUP_TABLE_S_AT_100 * (n / 100.0) ** 4
        while r >= 2 and unit_s * growth_per_group ** (r - 6) > left_s():
            r -= 1
        if r < 2:
            return tab
        start = time.perf_counter()
        tab = cls(arrays, positions, groups=r, splits=splits, seed=seed, base=tab)
        built_s = time.perf_counter() - start
        while r < min(max_groups, n - 1):
            if (built_s * growth_per_group > left_s()
                    or splits * 2.0 ** (r + 1) * m * 4 > max_bytes):
                break
            r += 1
            start = time.perf_counter()
            tab = cls(arrays, positions, groups=r, splits=splits, seed=seed, base=tab)
            built_s = time.perf_counter() - start
        return tab


def _first_chunk(targets: int, sources: int, n: int) -> int:
    """Targets in a layer's first chunk, from the predicted time of the layer
    (:data:`EXTEND_S_PER_STATE_AGENT` per source state and agent)."""
    layer_s = EXTEND_S_PER_STATE_AGENT * float(sources) * n
    if layer_s <= CHUNK_S:
        return TARGETS_PER_CHUNK
    share = int(targets * CHUNK_S / layer_s)
    return max(MIN_TARGETS_PER_CHUNK, min(TARGETS_PER_CHUNK, share))


def _next_chunk(chunk: int, took_s: float) -> int:
    """Targets in the next chunk: halved after a chunk over :data:`CHUNK_S`, doubled (up to
    :data:`TARGETS_PER_CHUNK`) after one under a fifth of it, so the deadline, checked
    between chunks, holds to about a second even where a layer has 10^6 source states."""
    if took_s > CHUNK_S:
        return max(MIN_TARGETS_PER_CHUNK, chunk // 2)
    if took_s < 0.2 * CHUNK_S:
        return min(TARGETS_PER_CHUNK, chunk * 2)
    return chunk


def wide_sweep(arrays: MeetingArrays, threshold: float, *, deadline: Deadline,
               max_bytes: float, tables: WideTables) -> SweepResult:
    """One exact sweep with threshold T (module docstring): status "optimal" (``best`` is
    the optimum; no path is rebuilt), "exhausted" (``bound`` is the least ``V + h`` of the
    pruned states, above T) or "time" / "memory" (``bound`` is what the finished layers
    prove)."""
    n = arrays.n
    ub = threshold * (1 + PRUNE_TOL_REL)
    t = tables
    m_lo, m_hi, offs, pts, vals, fmin, pruned_fmin = _first_layer(
        t.xy, arrays.can_meet, t.H, t.Hord, t.PV, t.PK, t.col, t.W, t.gm_lo, t.gm_hi, ub,
        t.lo_bits)
    pruned_fmin = float(pruned_fmin)
    out = SweepResult("time", bound=min(float(fmin), pruned_fmin), states_live=int(pts.shape[0]),
                      layers_done=1, peak_layer_states=int(pts.shape[0]))
    for c in range(2, n):
        if pts.shape[0] == 0:
            break
        t_lo, t_hi = _targets(m_lo, m_hi, n, t.lo_bits)
        parts = []
        layer_fmin = math.inf
        held = t.nbytes + int(pts.nbytes + vals.nbytes + m_lo.nbytes * 3 + t_lo.nbytes * 2)
        start, chunk = 0, _first_chunk(t_lo.shape[0], pts.shape[0], n)
        while start < t_lo.shape[0]:
            if deadline.expired():
                out.status, out.held_bytes = "time", held
                return out
            began = time.perf_counter()
            res = _extend(t.xy, arrays.can_meet, t.H, t.Hord, t.PV, t.PK, t.col, t.W, t.gm_lo,
                          t.gm_hi, ub, m_lo, m_hi, offs, pts, vals, t_lo[start:start + chunk],
                          t_hi[start:start + chunk], t.lo_bits)
            start += chunk
            chunk = _next_chunk(chunk, time.perf_counter() - began)
            parts.append(res[:5])
            layer_fmin = min(layer_fmin, float(res[5]))
            out.states_pruned += int(res[6])
            pruned_fmin = min(pruned_fmin, float(res[7]))
            held += sum(int(a.nbytes) for a in res[:5])
            if held > max_bytes:
                out.status, out.held_bytes = "memory", held
                return out
        m_lo = np.concatenate([p[0] for p in parts])
        m_hi = np.concatenate([p[1] for p in parts])
        pts = np.concatenate([p[3] for p in parts])
        vals = np.concatenate([p[4] for p in parts])
        offsets = [np.zeros(1, np.int64)]
        base = 0
        for p in parts:
            offsets.append(p[2][1:] + base)
            base += int(p[2][-1])
        offs = np.concatenate(offsets)
        out.states_live += int(pts.shape[0])
        out.peak_layer_states = max(out.peak_layer_states, int(pts.shape[0]))
        out.layers_done = c
        out.bound = max(out.bound, min(layer_fmin, pruned_fmin))
        log.debug("wide layer %d: %d live states (threshold %.6g)", c, pts.shape[0], threshold)
    found = out.layers_done == n - 1 and pts.shape[0] > 0
    if found:
        out.best = float(vals.min())
        out.status, out.bound = "optimal", out.best
    else:
        out.status, out.bound = "exhausted", pruned_fmin
    return out
