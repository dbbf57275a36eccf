"""Completion tables of ``exact-bounded``: admissible bounds on the rest of a path.

A state of the sparse DP (:mod:`.exact_bounded`) is an informed set S (always holding agent
0) and the point ``u_p`` of the pair met last; ``h(S, p)`` must never exceed the length of
the cheapest completion (the meetings that inform everyone not in S, each informer
informed before).  Every term below keeps only some of a completion's meetings: dropping a
point of a polyline never makes it longer (triangle inequality), so the length of what
is left is at most the completion's, and so is its cheapest value over all choices.

Point codes
    ``i * n + j`` indexes the meeting point ``u_ij`` (``D`` has a row and column for every
    ordered code; ``u_ij = u_ji``).  States hold the unordered code ``min * n + max``, so
    the group tables keep one column per unordered pair (``col[code]``), half of ``n^2``.

Pair term ``P``
    The rest visits a point of every cluster ``C_k = {u_lk : l can meet k}``, ``k`` not in
    S; keeping two of them: the shortest path from ``u_p`` through ``C_k1`` and ``C_k2`` in
    either order, maximised over the pairs of uninformed agents.  Informers unrestricted,
    so valid for every S.

Triple term ``T3`` (optional, ``triples``)
    The same with three uninformed clusters: the shortest path from ``u_p`` through
    ``C_k1``, ``C_k2`` and ``C_k3`` in the best of the six orders (the first cluster's
    point, then the pair term from it), maximised over the triples of uninformed agents;
    valid for every S for the same reason.  It matters in the middle of the sweep, where
    the group term has few groups left and the pair term is the largest term at about half
    of the live states (uniform n = 30 seed 1, threshold 1.45, 16 x 2 groups: at layer 12 of
    29 the pair term is the largest at 40 % of the live states, at layer 16 at 70 %).  A
    table of ``n(n-1)/2 x C(n-1, 3)`` float32 values (6.4 MB at n = 30), looked up only when
    the cheaper terms did not prune.

Far-triple term ``FV``/``FK`` (optional, ``far_triples`` = K)
    The triple term over the triples of the K clusters farthest from ``u_p`` only (a
    maximum over fewer triples is still a lower bound): ``C(K, 3)`` triples per point,
    built in ``O(n^3 K^3)`` instead of ``O(n^6)`` (at n = 50 the full table is 90 MB and
    takes tens of seconds).  Each point's triples are sorted by decreasing value, so the
    term at a state is the first triple whose three agents are uninformed (O(1) in the
    early layers, where most agents are uninformed).  With K = n - 1 it is the triple
    term itself (a test pins this).

Group term ``W`` (keeps precedence between groups)
    The informees are split into r groups (k-means of their start positions); R(S) are the
    groups none of whose agents is in S.  The first meeting of a completion into a group
    G of R informs an agent of G, and its informer is informed before: its group is not in
    R, or was entered earlier.  Keeping these first entries leaves a path from ``u_p``
    entering the groups of R one by one, each from a group already entered or outside R;
    ``W(R, p)`` is its cheapest length, a backward DP over R (``R - G`` is smaller than R
    as a number, so increasing R is a valid order).  Only the rows that are ever read are
    computed: a state's pair ``{l, k}`` is informed, so neither agent's group is in R, and
    the entry point of G read by ``W(R, .)`` has its informee in G and its informer outside
    R, so it satisfies the same condition for ``R - G``.  About a quarter of the
    ``2^r x n(n-1)/2`` entries pass that test (for a random R each of the two groups is
    outside it with probability about one half); the rest stay ``inf`` and are never read.

Free group term ``F`` (the groups not yet complete)
    Let R'(S) be the groups with at least one agent not in S.  For each G in R' the
    completion informs some agent of G, at a meeting point ``u_lk`` with k in G.  Keeping
    one such meeting per group (the first) leaves a path from ``u_p`` through one point of
    every "group cluster" ``{u_lk : k in G}``; ``F(R', p)`` is the cheapest, a GTSP DP
    over R' with no precedence.  Where ``W`` fades (in the middle of the sweep most groups
    have an informed agent, so R is small), R' still holds most groups, which is the point
    of this term.

Storage
    ``W`` and ``F`` are float32 rounded down (each value is scaled by ``1 - 2.5e-7`` before
    the cast, more than float32's relative rounding error of ``2^-24``), so a stored value
    never exceeds the exact one and the DP over stored values stays a lower bound.  The
    tables are ``2^r x n(n-1)/2 x 4`` bytes each (r = 16 at n = 30: 114 MiB).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
import numba
import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.propagation.bounds.groups import kmeans_groups
from orderbench.solvers.propagation.common import MeetingArrays
from orderbench.solvers.propagation.exact_dp import _cluster_reach, _pair_distances

#: Scale applied before the float32 cast so that the stored value is below the exact one.
ROUND_DOWN = 1.0 - 2.5e-7
#: Groups of the timed first table (fast at every n this solver meets).
PROBE_GROUPS = 8
#: Seconds the triple table takes at n = 30 (measured 2.1 s at load 4; it grows as n^6).
TRIPLE_S_AT_30 = 2.0
#: Predicted growth of a table's build time per group (twice the sets, longer scans and
#: more cache misses; measured 1.5 to 2.5 at n = 30, r = 8..16).
GROWTH_PER_GROUP = 2.5


@numba.njit(cache=True)
def _pair_reach(D, H, can_meet):  # pragma: no cover - numba
    """``P[a, k1, k2]``: shortest path from u_a through C_k1 and C_k2 in either order."""
    n = can_meet.shape[0]
    # via[a, k1, k2] = min over b in C_k1 of D[a, b] + H[b, k2]
    P = np.full((n * n, n, n), np.inf)
    for a in range(n * n):
        for k1 in range(1, n):
            for k2 in range(1, n):
                if k1 == k2:
                    continue
                best = np.inf
                for l in range(n):
                    if can_meet[l, k1]:
                        b = l * n + k1
                        v = D[a, b] + H[b, k2]
                        if v < best:
                            best = v
                P[a, k1, k2] = best
        for k1 in range(1, n):
            for k2 in range(k1 + 1, n):
                v = min(P[a, k1, k2], P[a, k2, k1])
                P[a, k1, k2] = v
                P[a, k2, k1] = v
    return P


@numba.njit(cache=True)
def triple_index(n):  # pragma: no cover - numba
    """``tri[k1, k2, k3]``: the column of the agent triple ``k1 < k2 < k3`` (agents 1..n-1)
    in the triple table, -1 elsewhere; and the number of triples."""
    tri = np.full((n, n, n), -1, dtype=np.int64)
    c = 0
    for k1 in range(1, n):
        for k2 in range(k1 + 1, n):
            for k3 in range(k2 + 1, n):
                tri[k1, k2, k3] = c
                c += 1
    return tri, c


@numba.njit(cache=True)
def _through_three(D, P, can_meet, a, k1, k2, k3):  # pragma: no cover - numba
    """Shortest path from u_a through the clusters of agents k1, k2, k3 in the best order:
    the first cluster's point b (each of the three first), then the pair term from b."""
    n = can_meet.shape[0]
    best = np.inf
    for f in range(3):
        kf = k1 if f == 0 else (k2 if f == 1 else k3)
        o1 = k2 if f == 0 else k1
        o2 = k2 if f == 2 else k3
        for l in range(n):
            if can_meet[l, kf]:
                b = l * n + kf
                v = D[a, b] + P[b, o1, o2]
                if v < best:
                    best = v
    return best


@numba.njit(cache=True)
def _triple_reach(D, P, can_meet):  # pragma: no cover - numba
    """``T3[col(a), tri(k1, k2, k3)]``: shortest path from u_a (unordered code) through the
    clusters of three agents in the best order: the first cluster's point b, then the pair
    term from b (either order of the other two); float32 rounded down."""
    n = can_meet.shape[0]
    col, codes = unordered_columns(n)
    tri, cnt = triple_index(n)
    m = codes.shape[0]
    T3 = np.empty((m, cnt), dtype=np.float32)
    for ca in range(m):
        a = codes[ca]
        for k1 in range(1, n):
            for k2 in range(k1 + 1, n):
                for k3 in range(k2 + 1, n):
                    best = _through_three(D, P, can_meet, a, k1, k2, k3)
                    T3[ca, tri[k1, k2, k3]] = np.float32(best * ROUND_DOWN)
    return T3


@numba.njit(cache=True)
def far_triple_table(D, H, P, can_meet, K):  # pragma: no cover - numba
    """The triple term restricted to the ``K`` clusters farthest from each point (by
    ``H``): ``(FV, FK)``, per unordered column the values (float32 rounded down) and the
    agent triples, sorted by decreasing value, so that the term at a state is the first
    row whose three agents are all uninformed."""
    n = can_meet.shape[0]
    col, codes = unordered_columns(n)
    m = codes.shape[0]
    K = min(K, n - 1)
    cnt = K * (K - 1) * (K - 2) // 6
    FV = np.zeros((m, cnt), dtype=np.float32)
    FK = np.zeros((m, cnt, 3), dtype=np.int16)
    tv = np.empty(cnt)
    tk = np.empty((cnt, 3), dtype=np.int64)
    trio = np.empty(3, dtype=np.int64)
    for ca in range(m):
        a = codes[ca]
        far = np.argsort(-H[a, 1:])[:K] + 1
        c = 0
        for x in range(K):
            for y in range(x + 1, K):
                for z in range(y + 1, K):
                    trio[0], trio[1], trio[2] = far[x], far[y], far[z]
                    best = _through_three(D, P, can_meet, a, trio[0], trio[1], trio[2])
                    tv[c] = best
                    tk[c, 0], tk[c, 1], tk[c, 2] = trio[0], trio[1], trio[2]
                    c += 1
        order = np.argsort(-tv[:c])
        for w in range(c):
            FV[ca, w] = np.float32(tv[order[w]] * ROUND_DOWN)
            for e in range(3):
                FK[ca, w, e] = tk[order[w], e]
    return FV, FK


@numba.njit(cache=True)
def unordered_columns(n):  # pragma: no cover - numba
    """``(col, codes)``: the column of each unordered code ``i * n + j`` (i < j; -1 for the
    others) and the code of each column."""
    col = np.full(n * n, -1, dtype=np.int64)
    codes = np.empty(n * (n - 1) // 2, dtype=np.int64)
    c = 0
    for i in range(n):
        for j in range(i + 1, n):
            col[i * n + j] = c
            codes[c] = i * n + j
            c += 1
    return col, codes


@numba.njit(cache=True)
def _sweep_sets(D, W, codes, col, ent_code, ent_to, ent_from, needed, r):  # pragma: no cover
    """The backward DP shared by both group tables: for every set R (increasing),
    ``W[R, a] = min over entries t into a group g of R whose ``ent_from`` group is outside
    R (0 = no restriction) of D[a, t] + W[R - g, t]``, for the columns a with
    ``needed[a] & R == 0``."""
    m = codes.shape[0]
    cnt = ent_code.shape[0]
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
        # Entries by increasing cost to go: a point stops at the first whose cost alone
        # reaches its best (distances are >= 0), which keeps the minimum exact.
        rank = np.argsort(cost[:s])
        sc = cost[:s][rank]
        sn = cand[:s][rank]
        for a in range(m):
            if needed[a] & R:
                continue
            ca = codes[a]
            best = np.inf
            for x in range(s):
                if sc[x] >= best:
                    break
                v = D[ca, sn[x]] + sc[x]
                if v < best:
                    best = v
            if best < np.inf:
                W[R, a] = np.float32(best * ROUND_DOWN)
    return W


@numba.njit(cache=True)
def _group_completion(D, can_meet, labels, r):  # pragma: no cover - numba
    """``W[R, col]`` of the module docstring (precedence between groups)."""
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
    # First entries: informee j in one group, informer i in another (agent 0's group 0
    # is always informed).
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
    return _sweep_sets(D, W, codes, col, ent_code, ent_to, ent_from, needed, r)


@numba.njit(cache=True)
def _free_group_completion(D, can_meet, labels, r):  # pragma: no cover - numba
    """``F[R', col]`` of the module docstring (one meeting into each group, no precedence)."""
    n = can_meet.shape[0]
    col, codes = unordered_columns(n)
    m = codes.shape[0]
    W = np.full((1 << r, m), np.inf, dtype=np.float32)
    W[0, :] = 0.0
    needed = np.zeros(m, dtype=np.int64)
    # One entry per (point, group of an agent the point can inform).
    ent_code = np.empty(2 * m, dtype=np.int64)
    ent_to = np.empty(2 * m, dtype=np.int64)
    c = 0
    for a in range(m):
        i, j = codes[a] // n, codes[a] % n
        gj = labels[j]
        if can_meet[i, j]:
            ent_code[c] = codes[a]
            ent_to[c] = gj
            c += 1
            if i > 0 and labels[i] != gj:
                ent_code[c] = codes[a]
                ent_to[c] = labels[i]
                c += 1
    ent_from = np.zeros(c, dtype=np.int64)
    return _sweep_sets(D, W, codes, col, ent_code[:c].copy(), ent_to[:c].copy(), ent_from,
                       needed, r)


@numba.njit(cache=True)
def completion(H, P, a, mask, n, need, col, W, group_masks, F, free_masks, T3,
               tri, FV, FK):  # pragma: no cover
    """Admissible ``h`` at point a (unordered code) with informed ``mask`` (bit k-1 = agent
    k): the max of the terms (the triple term when ``T3`` has more than one row, the
    far-triple term when ``FV`` has columns); stops as soon as it exceeds ``need`` (the
    caller only needs to know that the state is pruned), and what it returns is still a
    lower bound."""
    ca = col[a]
    best = 0.0
    for q in range(W.shape[0]):
        # Groups nobody of which is informed yet: their first entries are still ahead.
        R = 0
        for g in range(group_masks.shape[1]):
            if not mask & group_masks[q, g]:
                R |= 1 << g
        v = np.float64(W[q, R, ca])
        if v > best:
            best = v
            if best > need:
                return best
    for q in range(F.shape[0]):
        # Groups with an agent not informed yet: each is entered again.
        R = 0
        for g in range(free_masks.shape[1]):
            if mask & free_masks[q, g] != free_masks[q, g]:
                R |= 1 << g
        v = np.float64(F[q, R, ca])
        if v > best:
            best = v
            if best > need:
                return best
    out = np.empty(n, dtype=np.int64)
    c = 0
    for k in range(1, n):
        if not (mask >> (k - 1)) & 1:
            out[c] = k
            c += 1
    if c == 1:
        return max(best, H[a, out[0]])
    for x in range(FV.shape[1]):
        # The far triples by decreasing value: the first uninformed one is their maximum
        # (checked before the pairs: it is O(1) where most agents are uninformed).
        if (not (mask >> (FK[ca, x, 0] - 1)) & 1 and not (mask >> (FK[ca, x, 1] - 1)) & 1
                and not (mask >> (FK[ca, x, 2] - 1)) & 1):
            v = np.float64(FV[ca, x])
            if v > best:
                best = v
                if best > need:
                    return best
            break
    for x in range(c):
        k1 = out[x]
        for y in range(x + 1, c):
            v = P[a, k1, out[y]]
            if v > best:
                best = v
                if best > need:
                    return best
    if T3.shape[0] > 1:
        # Three uninformed clusters (after the cheaper terms failed to prune).
        for x in range(c):
            for y in range(x + 1, c):
                for z in range(y + 1, c):
                    v = np.float64(T3[ca, tri[out[x], out[y], out[z]]])
                    if v > best:
                        best = v
                        if best > need:
                            return best
    return best


def _masks(labels: NDArray[np.int64], r: int, n: int) -> NDArray[np.int64]:
    masks = np.zeros(r, dtype=np.int64)
    for k in range(1, n):
        masks[labels[k] - 1] |= np.int64(1) << (k - 1)
    return masks


def _no_groups(n: int) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
    return np.zeros((1, 1, n * (n - 1) // 2), dtype=np.float32), np.zeros((1, 0), dtype=np.int64)


def _grouped(kernel, D: NDArray[np.float64], arrays: MeetingArrays,
             positions: NDArray[np.float64], r: int, splits: int,
             seed: int) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
    """``splits`` tables of ``kernel``, each over its own k-means split into r groups (the
    k-means starts of seeds ``seed, seed + 1, ...``), stacked; and their group masks."""
    n = arrays.n
    tables, masks = [], []
    for q in range(max(1, int(splits))):
        labels = kmeans_groups(np.asarray(positions, dtype=np.float64), r,
                               rng_from_seed(seed + q)).astype(np.int64)
        tables.append(kernel(D, arrays.can_meet, labels, r))
        masks.append(_masks(labels, r, n))
    return np.stack(tables), np.stack(masks)


@dataclass(frozen=True)
class Tables:
    """Distances between points (``D``), to clusters (``H``), through two clusters (``P``),
    the group completion tables ``W[q]`` (one per k-means split q) with the agents of each
    group (``group_masks[q]``), the free group completion tables ``F[q]`` with theirs
    (``free_masks[q]``), and ``col``, the column of an unordered point code in ``W`` and
    ``F``.  ``h`` is the largest of all terms (each is admissible)."""

    D: NDArray[np.float64]
    H: NDArray[np.float64]
    P: NDArray[np.float64]
    col: NDArray[np.int64]
    W: NDArray[np.float32]
    group_masks: NDArray[np.int64]
    F: NDArray[np.float32]
    free_masks: NDArray[np.int64]
    #: The triple term (``_triple_reach``) and its triple index; one row (off) by default.
    T3: NDArray[np.float32] = field(default_factory=lambda: np.zeros((1, 1), np.float32))
    tri: NDArray[np.int64] = field(default_factory=lambda: np.zeros((1, 1, 1), np.int64))
    #: The far-triple term (``far_triples``): values and agent triples per column; no
    #: columns (off) by default.
    FV: NDArray[np.float32] = field(default_factory=lambda: np.zeros((1, 0), np.float32))
    FK: NDArray[np.int16] = field(default_factory=lambda: np.zeros((1, 0, 3), np.int16))

    @classmethod
    def of(cls, arrays: MeetingArrays, positions: NDArray[np.float64] | None = None, *,
           seed: int = 0, groups: int = 0, splits: int = 1, free_groups: int = 0,
           triples: bool = False, far_triples: int = 0,
           base: Tables | None = None) -> Tables:
        """The tables; with ``positions`` and ``groups`` = r >= 2 the informees are split
        ``splits`` times into r k-means groups (at most n - 1) for the group term, and
        into ``free_groups`` for the free group term.  ``base`` reuses the
        group-independent tables (and tables of equal group counts) of an earlier call.
        ``triples`` adds the triple term (``m x C(n-1, 3)`` float32: 6.4 MB at n = 30),
        ``far_triples`` = K >= 3 the far-triple term (``m x C(K, 3)`` rows of 10 bytes)."""
        n = arrays.n
        if base is None:
            D = _pair_distances(arrays.points)
            H = _cluster_reach(D, arrays.can_meet)
            P = _pair_reach(D, H, arrays.can_meet) if n > 2 else np.zeros((n * n, n, n))
        else:
            D, H, P = base.D, base.H, base.P
        extra = {}
        if triples and n > 3:
            if base is not None and base.T3.shape[0] > 1:
                extra = {"T3": base.T3, "tri": base.tri}
            else:
                extra = {"T3": _triple_reach(D, P, arrays.can_meet), "tri": triple_index(n)[0]}
        K = min(int(far_triples), n - 1)
        if K >= 3:
            if base is not None and base.far_triples == K:
                extra.update(FV=base.FV, FK=base.FK)
            else:
                FV, FK = far_triple_table(D, H, P, arrays.can_meet, K)
                extra.update(FV=FV, FK=FK)
        col = unordered_columns(n)[0]
        W, gm = _no_groups(n)
        F, fm = _no_groups(n)
        if positions is None:
            return cls(D, H, P, col, W, gm, F, fm, **extra)
        r = min(int(groups), n - 1)
        if r >= 2:
            if base is not None and base.groups == r and base.splits == splits:
                W, gm = base.W, base.group_masks
            else:
                W, gm = _grouped(_group_completion, D, arrays, positions, r, splits, seed)
        rf = min(int(free_groups), n - 1)
        if rf >= 2:
            if base is not None and base.free_groups == rf:
                F, fm = base.F, base.free_masks
            else:
                F, fm = _grouped(_free_group_completion, D, arrays, positions, rf, 1, seed)
        return cls(D, H, P, col, W, gm, F, fm, **extra)

    @classmethod
    def within(cls, arrays: MeetingArrays, positions: NDArray[np.float64], *, seed: int,
               time_s: float, max_groups: int, max_free_groups: int, splits: int,
               max_bytes: float, triples: bool = False, far_triples: int = 0) -> Tables:
        """The tables with the most groups predicted to be built in ``time_s`` in all: each
        kind is built with :data:`PROBE_GROUPS` groups, then with more while the last
        build's time times :data:`GROWTH_PER_GROUP` per added group fits in what is left.
        The group term goes first and gets the time (it is much the stronger one); the
        free group term gets what is left, and each kind fits in half of ``max_bytes``
        (all of it when the other is left out)."""
        n = arrays.n
        # The triple table costs about n^6 / 4 steps (2 s at n = 30, load 4): only when it
        # is predicted to take at most half of the time given.
        triples = bool(triples) and TRIPLE_S_AT_30 * (n / 30.0) ** 6 <= 0.5 * float(time_s)
        tab = cls.of(arrays, triples=triples, far_triples=0 if triples else far_triples)
        m = n * (n - 1) // 2
        began = time.perf_counter()
        both = min(int(max_groups), int(max_free_groups)) >= 2
        kind_bytes = max_bytes / 2 if both else max_bytes
        for which, cap, copies in (("groups", max_groups, splits),
                                   ("free_groups", max_free_groups, 1)):
            cap = min(int(cap), n - 1)
            r = min(PROBE_GROUPS, cap)
            if r < 2:
                continue
            tab, built_s = tab._timed_build(arrays, positions, seed, which, r, splits)
            # Grow two groups at a time (about 6 times the time) while that fits, then one:
            # each build is timed, and the ones thrown away cost at most a fifth more.
            while r < cap:
                left_s = float(time_s) - (time.perf_counter() - began)
                step = next((k for k in (2, 1) if r + k <= cap
                             and built_s * GROWTH_PER_GROUP ** k <= left_s
                             and copies * 2.0 ** (r + k) * m * 4 <= kind_bytes), 0)
                if step == 0:
                    break
                r += step
                tab, built_s = tab._timed_build(arrays, positions, seed, which, r, splits)
                if step == 1:
                    break
        return tab

    def _timed_build(self, arrays: MeetingArrays, positions: NDArray[np.float64], seed: int,
                     which: str, r: int, splits: int) -> tuple[Tables, float]:
        """These tables with ``which`` rebuilt for r groups, and the seconds that took."""
        start = time.perf_counter()
        tab = Tables.of(arrays, positions, seed=seed, base=self, **_counts(self, which, r, splits))
        return tab, max(time.perf_counter() - start, 1e-4)

    @property
    def triples(self) -> bool:
        """Whether the triple term is on."""
        return bool(self.T3.shape[0] > 1)

    @property
    def far_triples(self) -> int:
        """K of the far-triple term (0: off)."""
        cnt = int(self.FV.shape[1])
        if cnt == 0:
            return 0
        K = 3
        while K * (K - 1) * (K - 2) // 6 < cnt:
            K += 1
        return K

    @property
    def groups(self) -> int:
        return int(self.group_masks.shape[1])

    @property
    def splits(self) -> int:
        return int(self.group_masks.shape[0])

    @property
    def free_groups(self) -> int:
        return int(self.free_masks.shape[1])

    @property
    def nbytes(self) -> int:
        return int(self.D.nbytes + self.H.nbytes + self.P.nbytes + self.W.nbytes
                   + self.F.nbytes + self.T3.nbytes + self.FV.nbytes + self.FK.nbytes)


def _counts(tab: Tables, which: str, r: int, splits: int) -> dict[str, int | bool]:
    """Group counts for :meth:`Tables.of` that keep the other kind of table of ``tab``."""
    if which == "groups":
        return {"groups": r, "splits": splits, "free_groups": tab.free_groups,
                "triples": tab.triples, "far_triples": tab.far_triples}
    return {"groups": tab.groups, "splits": tab.splits, "free_groups": r,
            "triples": tab.triples, "far_triples": tab.far_triples}
