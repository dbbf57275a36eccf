"""The bidirectional sweep of ``exact-bounded``: a backward DP over the last meetings, joined
with the forward one in the middle.

Why
    The forward sweep (:mod:`.exact_bounded`) prunes a state ``(S, p)`` by ``V + h``, with
    ``h`` a bound on the rest of the path.  Its strongest term, the group term, keeps the
    groups none of whose agents is informed yet; in the middle of the sweep most groups
    have an informed agent, so ``h`` fades exactly where the live states peak (uniform
    n = 30 seed 1: the sweep near the optimum stopped in layer 14 of 29 with 36.6M live
    states).  The *prefix* of a path is bounded by the mirror image of that term, which
    keeps the groups that *have* an informed agent: weak at the start, strong from the
    middle on.  So the forward DP runs where ``h`` is strong, a backward DP (exact values
    of the rest of the path, pruned by a prefix bound ``g``) where ``g`` is, and the two
    meet in a middle layer.

The backward DP
    ``B(S, p)`` is the cost of the cheapest completion of the state ``(S, p)`` (S informed,
    ``u_p`` the current point, as in the forward DP); it depends only on S and ``u_p``.
    ``B(all, p) = 0`` and ``B(S, p) = min over k not in S, l in S that can inform k of
    ||u_p - u_lk|| + B(S + k, {l, k})``.  A layer (all S of one size) is built from the
    next one: for a set S the successors are the states of the sets ``S + k`` whose pair
    holds k, and every pair ``{a, b}`` of S (agent 0 included) that can be the meeting that
    informed S's last agent is a state.

The prefix bound ``g`` (admissible; :func:`prefix_bound`)
    A prefix reaching ``(S, p)`` is a path from the origin that informs every agent of S
    (except 0), each informer informed before, and ends at ``u_p``.  Each term keeps only
    some of its points (triangle inequality):

    - one cluster: the origin, a point of ``C_k`` (the meeting that informed k) and
      ``u_p``, for the best k in S (``Hf``);
    - two clusters: the origin, points of ``C_k1`` and ``C_k2`` in either order, ``u_p``
      (``Pf``, the forward pair term's mirror image);
    - groups: split the informees into r groups; T(S) the groups with an informed agent.
      The prefix enters each of them a first time, at a meeting whose informer is agent 0
      or in a group entered before; keeping these first entries and ``u_p`` leaves a path
      from the origin through one first entry per group of T in an order that respects
      that precedence, ending at ``u_p``.  ``Wf(T, x)`` is the cheapest such path ending at
      any point x: ``Wf({}, x) = ||u_x||`` and ``Wf(T, x) = min over g in T and entries e
      into g whose informer is agent 0 or in a group of T - g of Wf(T - g, e) + ||e - x||``
      (increasing T).  Unlike the forward table, which computes the columns whose agents
      are both outside R (about a quarter), this one needs every column with an agent
      in T (look-ups, and the entries into a group outside ``T - g``): about three
      quarters, so a table costs about three times a forward one of the same r.

Joining, and why the result is exact
    With a threshold t, the forward layers keep the states with ``V + h <= t``, the
    backward layers those with ``B + g <= t`` (the layers are built from both ends; the
    side whose last layer holds fewer states goes next), until both hold a layer m.  For
    a path of cost at most t, its state at layer m is in both (every prefix passes the
    forward test, every suffix the backward one: the DP values are at most the path's,
    ``h`` and ``g`` at most the rest and the prefix).  Forward dominance (a state of the
    same set that reaches ``p'`` more cheaply via ``p``) also holds at the join: the
    backward values satisfy ``B(S, p) <= ||u_p - u_p'|| + B(S, p')`` (both minimise over the
    same successors), so the dominating state joins at most as dearly.  So the least
    ``F + B`` over the states in both layers is the optimum when it is at most t.
    Otherwise every path was pruned in one direction (its first pruned state there has a
    recorded ``V + h`` or ``B + g`` at most its cost) or joins at its cost or more: the
    least of the pruned values and the join is a lower bound above t.  A sweep stopped
    mid-way proves the larger of what each direction's last layer proves alone.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from orderbench.progress import Progress
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.propagation.bounds.groups import kmeans_groups
from orderbench.solvers.propagation.common import MeetingArrays
from orderbench.solvers.propagation.exact_bounded_tables import (ROUND_DOWN, Tables, _masks,
                                                                 _pair_reach, unordered_columns)

log = logging.getLogger(__name__)

#: Candidate sets handled per numba call of the backward extension.
SETS_PER_CHUNK = 2048


@numba.njit(cache=True)
def _prefix_reach(D, can_meet, points):  # pragma: no cover - numba
    """``Hf[x, k]``: the shortest path from the origin through a point of ``C_k`` to u_x."""
    n = can_meet.shape[0]
    Hf = np.full((n * n, n), np.inf)
    for k in range(1, n):
        for l in range(n):
            if not can_meet[l, k]:
                continue
            b = l * n + k
            o = math.hypot(points[l, k, 0], points[l, k, 1])
            for x in range(n * n):
                v = o + D[b, x]
                if v < Hf[x, k]:
                    Hf[x, k] = v
    return Hf


@numba.njit(cache=True)
def _prefix_group_table(D, can_meet, points, labels, r):  # pragma: no cover - numba
    """``Wf[T, col]`` of the module docstring (every unordered column)."""
    n = can_meet.shape[0]
    col, codes = unordered_columns(n)
    m = codes.shape[0]
    W = np.full((1 << r, m), np.inf, dtype=np.float32)
    # Stored values are rounded down and the recursion reads them, so every entry stays
    # at most the exact value (as in the forward tables).
    for a in range(m):
        W[0, a] = np.float32(math.hypot(points[codes[a] // n, codes[a] % n, 0],
                                        points[codes[a] // n, codes[a] % n, 1]) * ROUND_DOWN)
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
    for T in range(1, 1 << r):
        s = 0
        for t in range(cnt):
            g = ent_to[t]
            if not (T >> (g - 1)) & 1:
                continue
            f = ent_from[t]
            if f != 0 and not (T >> (f - 1)) & 1:
                continue
            v = np.float64(W[T & ~(1 << (g - 1)), col[ent_code[t]]])
            if v < np.inf:
                cost[s] = v
                cand[s] = ent_code[t]
                s += 1
        rank = np.argsort(cost[:s])
        sc = cost[:s][rank]
        sn = cand[:s][rank]
        for a in range(m):
            # Read are the columns inside T (look-ups) and the entries into a group
            # outside T from inside it (the recursion): skip pairs with no agent in T.
            ga, gb = labels[codes[a] // n], labels[codes[a] % n]
            out_a = ga != 0 and not (T >> (ga - 1)) & 1
            out_b = not (T >> (gb - 1)) & 1
            if out_a and out_b:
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
                W[T, a] = np.float32(best * ROUND_DOWN)
    return W


@numba.njit(cache=True)
def prefix_bound(Hf, Pf, a, mask, n, need, col, Wf, group_masks):  # pragma: no cover
    """Admissible bound ``g`` on the prefix of a state at point a (unordered code) with
    informed ``mask``: the max of the group, one- and two-cluster terms; stops as soon as
    it exceeds ``need`` (what it returns is still a lower bound)."""
    ca = col[a]
    best = 0.0
    for q in range(Wf.shape[0]):
        T = 0
        for g in range(group_masks.shape[1]):
            if mask & group_masks[q, g]:
                T |= 1 << g
        v = np.float64(Wf[q, T, ca])
        if v > best:
            best = v
            if best > need:
                return best
    ins = np.empty(n, dtype=np.int64)
    c = 0
    for k in range(1, n):
        if (mask >> (k - 1)) & 1:
            ins[c] = k
            c += 1
            if Hf[a, k] > best:
                best = Hf[a, k]
    if best > need:
        return best
    for x in range(c):
        k1 = ins[x]
        for y in range(x + 1, c):
            v = Pf[a, k1, ins[y]]
            if v > best:
                best = v
                if best > need:
                    return best
    return best


@numba.njit(cache=True)
def _last_layer(can_meet, Hf, Pf, col, Wf, gm, ub):  # pragma: no cover - numba
    """The full set's states: every pair that can be the last meeting, ``B = 0``."""
    n = can_meet.shape[0]
    full = (np.int64(1) << (n - 1)) - 1
    pts = np.empty(n * (n - 1) // 2, dtype=np.int32)
    vals = np.empty(n * (n - 1) // 2)
    fs = np.empty(n * (n - 1) // 2)
    c = 0
    fmin = np.inf
    pruned_fmin = np.inf
    for a in range(n):
        for b in range(a + 1, n):
            # b informed last by a, or a (not agent 0) by b.
            if not (can_meet[a, b] or (a > 0 and can_meet[b, a])):
                continue
            code = a * n + b
            g = prefix_bound(Hf, Pf, code, full, n, ub, col, Wf, gm)
            if g > ub:
                pruned_fmin = min(pruned_fmin, g)
                continue
            pts[c] = code
            vals[c] = 0.0
            fs[c] = g
            fmin = min(fmin, g)
            c += 1
    masks = np.full(1 if c > 0 else 0, full, dtype=np.int64)
    offsets = np.array([0, c], dtype=np.int64) if c > 0 else np.zeros(1, dtype=np.int64)
    return masks, offsets, pts[:c].copy(), vals[:c].copy(), fmin, pruned_fmin


@numba.njit(cache=True)
def _candidate_sources(masks, n):  # pragma: no cover - numba
    """Every live set minus one of its agents (not 0), sorted and unique, non-empty."""
    out = np.empty(masks.shape[0] * (n - 1), dtype=np.int64)
    c = 0
    for t in range(masks.shape[0]):
        S = masks[t]
        for k in range(1, n):
            bit = np.int64(1) << (k - 1)
            if S & bit and S != bit:
                out[c] = S & ~bit
                c += 1
    out = np.sort(out[:c])
    if c == 0:
        return out
    keep = np.ones(c, dtype=np.bool_)
    for t in range(1, c):
        if out[t] == out[t - 1]:
            keep[t] = False
    return out[keep]


@numba.njit(cache=True)
def _retract(can_meet, D, Hf, Pf, col, Wf, gm, ub, masks, offsets, pts, vals,
             targets):  # pragma: no cover - numba
    """Backward states of the sets ``targets`` (one layer down) from the live states of
    the layer above (``masks``...).  Returns (masks, offsets, point codes, values B, B + g,
    minimum of B + g, states pruned, minimum of B + g over the pruned states); the states
    of each set sorted by value."""
    n = can_meet.shape[0]
    per_set = n * (n - 1) // 2
    out_masks = np.empty(targets.shape[0], dtype=np.int64)
    out_off = np.zeros(targets.shape[0] + 1, dtype=np.int64)
    out_pts = np.empty(targets.shape[0] * per_set, dtype=np.int32)
    out_vals = np.empty(targets.shape[0] * per_set)
    out_f = np.empty(targets.shape[0] * per_set)
    members = np.empty(n, dtype=np.int64)
    succ_v = np.empty(n * n)
    succ_p = np.empty(n * n, dtype=np.int64)
    tmp_v = np.empty(per_set)
    tmp_p = np.empty(per_set, dtype=np.int32)
    tmp_f = np.empty(per_set)
    ns = 0
    nstates = 0
    fmin = np.inf
    pruned = 0
    pruned_fmin = np.inf
    for t in range(targets.shape[0]):
        S = targets[t]
        members[0] = 0
        c = 1
        for a in range(1, n):
            if (S >> (a - 1)) & 1:
                members[c] = a
                c += 1
        # Successors: states of S + k whose pair holds k, its other agent able to inform k.
        s = 0
        for k in range(1, n):
            bit = np.int64(1) << (k - 1)
            if S & bit:
                continue
            Sk = S | bit
            idx = np.searchsorted(masks, Sk)
            if idx >= masks.shape[0] or masks[idx] != Sk:
                continue
            for q in range(offsets[idx], offsets[idx + 1]):
                code = pts[q]
                x, y = code // n, code % n
                if x == k:
                    other = y
                elif y == k:
                    other = x
                else:
                    continue
                if not can_meet[other, k]:
                    continue
                succ_v[s] = vals[q]
                succ_p[s] = code
                s += 1
        if s == 0:
            continue
        rank = np.argsort(succ_v[:s])
        sv = succ_v[:s][rank]
        sp = succ_p[:s][rank]
        m = 0
        for xi in range(c):
            x = members[xi]
            for yi in range(xi + 1, c):
                y = members[yi]
                # {x, y} (x < y) informed S's last agent: y by x, or x (not 0) by y; with one
                # informee only, the pair is {0, k}.
                if c == 2:
                    if not can_meet[0, y]:
                        continue
                elif not (can_meet[x, y] or (x > 0 and can_meet[y, x])):
                    continue
                code = x * n + y
                # g first: B is at least the cheapest successor's value, so a state whose
                # g already exceeds what that leaves is pruned without the scan (its
                # recorded value, above the threshold, is still at most its B + g).
                g = prefix_bound(Hf, Pf, code, S, n, ub - sv[0], col, Wf, gm)
                if sv[0] + g > ub:
                    pruned += 1
                    pruned_fmin = min(pruned_fmin, sv[0] + g)
                    continue
                best = np.inf
                for z in range(s):
                    v = sv[z]
                    if v >= best:
                        break
                    d = v + D[code, sp[z]]
                    if d < best:
                        best = d
                if best + g > ub:
                    pruned += 1
                    pruned_fmin = min(pruned_fmin, best + g)
                    continue
                fmin = min(fmin, best + g)
                tmp_v[m] = best
                tmp_p[m] = code
                tmp_f[m] = best + g
                m += 1
        if m == 0:
            continue
        order = np.argsort(tmp_v[:m])
        out_masks[ns] = S
        for x in range(m):
            o = order[x]
            out_pts[nstates + x] = tmp_p[o]
            out_vals[nstates + x] = tmp_v[o]
            out_f[nstates + x] = tmp_f[o]
        nstates += m
        ns += 1
        out_off[ns] = nstates
    return (out_masks[:ns].copy(), out_off[:ns + 1].copy(), out_pts[:nstates].copy(),
            out_vals[:nstates].copy(), out_f[:nstates].copy(), fmin, pruned, pruned_fmin)


@numba.njit(cache=True)
def _join(fmasks, foffs, fpts, fvals, bmasks, boffs, bpts, bvals, n):  # pragma: no cover
    """The least ``F + B`` over the states in both layers, and where: (value, forward index,
    backward index), (inf, -1, -1) when no state is in both."""
    best = np.inf
    bf = -1
    bb = -1
    slot = np.full(n * n, -1, dtype=np.int64)
    i = 0
    j = 0
    while i < fmasks.shape[0] and j < bmasks.shape[0]:
        if fmasks[i] < bmasks[j]:
            i += 1
        elif fmasks[i] > bmasks[j]:
            j += 1
        else:
            for y in range(boffs[j], boffs[j + 1]):
                slot[bpts[y]] = y
            for x in range(foffs[i], foffs[i + 1]):
                y = slot[fpts[x]]
                if y >= 0:
                    v = fvals[x] + bvals[y]
                    if v < best:
                        best, bf, bb = v, x, y
            for y in range(boffs[j], boffs[j + 1]):
                slot[bpts[y]] = -1
            i += 1
            j += 1
    return best, bf, bb


@dataclass(frozen=True)
class PrefixTables:
    """The prefix bound's tables: ``Hf`` (one cluster), ``Pf`` (two clusters), the prefix
    group tables ``Wf[q]`` (one per k-means split q) with the agents of each group."""

    Hf: NDArray[np.float64]
    Pf: NDArray[np.float64]
    Wf: NDArray[np.float32]
    group_masks: NDArray[np.int64]

    @property
    def groups(self) -> int:
        return int(self.group_masks.shape[1])

    @property
    def splits(self) -> int:
        return int(self.group_masks.shape[0])

    @property
    def nbytes(self) -> int:
        return int(self.Hf.nbytes + self.Pf.nbytes + self.Wf.nbytes)

    @classmethod
    def of(cls, arrays: MeetingArrays, tables: Tables, positions: NDArray[np.float64] | None = None,
           *, groups: int = 0, splits: int = 1, seed: int = 0,
           labels: list[NDArray[np.int64]] | None = None) -> PrefixTables:
        """The tables over ``tables.D``; ``labels`` (group labels 1..r of the informees, one
        array per split) or ``positions`` with ``groups`` = r >= 2 (k-means starts ``seed,
        seed + 1, ...``) give the group term."""
        n = arrays.n
        Hf = _prefix_reach(tables.D, arrays.can_meet, arrays.points)
        Pf = _pair_reach(tables.D, Hf, arrays.can_meet) if n > 2 else np.zeros((n * n, n, n))
        if labels is None and positions is not None and min(int(groups), n - 1) >= 2:
            r = min(int(groups), n - 1)
            labels = [kmeans_groups(np.asarray(positions, dtype=np.float64), r,
                                    rng_from_seed(seed + q)).astype(np.int64)
                      for q in range(max(1, int(splits)))]
        if not labels:
            return cls(Hf, Pf, np.zeros((1, 1, n * (n - 1) // 2), dtype=np.float32),
                       np.zeros((1, 0), dtype=np.int64))
        r = int(max(int(lab.max()) for lab in labels))
        Wf = np.stack([_prefix_group_table(tables.D, arrays.can_meet, arrays.points,
                                           np.asarray(lab, dtype=np.int64), r)
                       for lab in labels])
        gm = np.stack([_masks(np.asarray(lab, dtype=np.int64), r, n) for lab in labels])
        return cls(Hf, Pf, Wf, gm)


    @classmethod
    def within(cls, arrays: MeetingArrays, tables: Tables, positions: NDArray[np.float64], *,
               seed: int, time_s: float, max_groups: int, splits: int,
               max_bytes: float) -> PrefixTables:
        """The tables with the most groups predicted to be built in ``time_s``: first
        :data:`.exact_bounded_tables.PROBE_GROUPS` groups, then more while the last build's
        time times :data:`.exact_bounded_tables.GROWTH_PER_GROUP` per added group fits in
        what is left and in ``max_bytes`` (as the forward tables are sized)."""
        from orderbench.solvers.propagation.exact_bounded_tables import (GROWTH_PER_GROUP,
                                                                         PROBE_GROUPS)

        n = arrays.n
        m = n * (n - 1) // 2
        cap = min(int(max_groups), n - 1)
        began = time.perf_counter()
        if cap < 2:
            return cls.of(arrays, tables)
        r = min(PROBE_GROUPS, cap)
        out = cls.of(arrays, tables, positions, groups=r, splits=splits, seed=seed)
        built_s = max(time.perf_counter() - began, 1e-4)
        while r < cap:
            left_s = float(time_s) - (time.perf_counter() - began)
            step = next((k for k in (2, 1) if r + k <= cap
                         and built_s * GROWTH_PER_GROUP ** k <= left_s
                         and splits * 2.0 ** (r + k) * m * 4 <= max_bytes), 0)
            if step == 0:
                break
            r += step
            start = time.perf_counter()
            out = cls.of(arrays, tables, positions, groups=r, splits=splits, seed=seed)
            built_s = max(time.perf_counter() - start, 1e-4)
            if step == 1:
                break
        return out


def labels_of(tables: Tables) -> list[NDArray[np.int64]]:
    """The group labels of each split of the forward tables (from their group masks)."""
    n = tables.H.shape[1]
    out = []
    for q in range(tables.group_masks.shape[0]):
        lab = np.zeros(n, dtype=np.int64)
        for g, mask in enumerate(tables.group_masks[q]):
            for k in range(1, n):
                if (int(mask) >> (k - 1)) & 1:
                    lab[k] = g + 1
        out.append(lab)
    return out if tables.groups >= 2 else []


@dataclass
class BidirectionalResult:
    """What one bidirectional sweep found; the same statuses as the forward sweep's
    (:class:`.exact_bounded.SweepResult`) and the layer where the two halves met."""

    status: str
    bound: float
    best: float = math.inf
    meetings: list[tuple[int, int]] | None = None
    states_live: int = 0
    states_pruned: int = 0
    states_dominated: int = 0
    layers_done: int = 0
    peak_layer_states: int = 0
    held_bytes: int = 0
    join_layer: int = 0
    forward_states: list[int] | None = None
    backward_states: list[int] | None = None


def _backward_path(layers: dict, D: NDArray[np.float64], can_meet: NDArray[np.bool_], n: int,
                   S: int, b: int, v: float, c: int) -> list[tuple[int, int]]:
    """The meetings after the backward state ``(S, b)`` of layer c with value v: each step
    takes the successor that attains the minimum the DP took."""
    meetings: list[tuple[int, int]] = []
    while c < n - 1:
        nxt = layers[c + 1]
        found = None
        for k in range(1, n):
            if (S >> (k - 1)) & 1:
                continue
            Sk = S | (1 << (k - 1))
            idx = int(np.searchsorted(nxt.masks, Sk))
            if idx >= nxt.masks.shape[0] or int(nxt.masks[idx]) != Sk:
                continue
            for q in range(int(nxt.offsets[idx]), int(nxt.offsets[idx + 1])):
                code = int(nxt.pts[q])
                x, y = divmod(code, n)
                other = y if x == k else x if y == k else -1
                if other < 0 or not can_meet[other, k]:
                    continue
                cand = float(nxt.vals[q]) + float(D[b, code])
                if found is None or cand < found[0]:
                    found = (cand, other, k, Sk, code, float(nxt.vals[q]))
        assert found is not None, "backward path lost"
        _, l, k, S, b, v = found
        meetings.append((l, k))
        c += 1
    return meetings


def bidirectional_dp(arrays: MeetingArrays, threshold: float, *, deadline: Deadline,
                     max_bytes: float, tables: Tables, prefix: PrefixTables,
                     progress: Progress | None = None, upper_bound: float = math.inf,
                     lower_bound: float = 0.0) -> BidirectionalResult:
    """One exact sweep with threshold t from both ends (module docstring), n >= 3: the
    optimum if it is at most t ("optimal"), else a proven bound above t ("exhausted"), or
    what the finished layers prove ("time", "memory")."""
    from orderbench.solvers.propagation.exact_bounded import (PRUNE_TOL_REL, TARGETS_PER_CHUNK,
                                                              Layer, _backtrack, _candidate_targets,
                                                              _concat, _extend, _first_layer)

    n = arrays.n
    ub = threshold * (1 + PRUNE_TOL_REL)
    t = tables
    D = t.D
    fmasks, foffs, fpts, fvals, f_fmin, f_pruned = _first_layer(
        arrays.points, arrays.can_meet, t.H, t.P, t.col, t.W, t.group_masks, t.F, t.free_masks,
        ub)
    forward = [Layer(fmasks, foffs, fpts, fvals)]
    f_pruned = float(f_pruned)
    f_bound = min(float(f_fmin), f_pruned)
    bm, bo, bp, bv, b_fmin, b_pruned = _last_layer(arrays.can_meet, prefix.Hf, prefix.Pf, t.col,
                                                   prefix.Wf, prefix.group_masks, ub)
    backward = {n - 1: Layer(bm, bo, bp, bv)}
    b_pruned = float(b_pruned)
    b_bound = min(float(b_fmin), b_pruned)
    out = BidirectionalResult("time", bound=lower_bound, forward_states=[forward[0].states],
                              backward_states=[backward[n - 1].states])
    held = forward[0].nbytes + backward[n - 1].nbytes + t.nbytes + prefix.nbytes

    def proven() -> float:
        return max(lower_bound, min(upper_bound, max(f_bound, b_bound)))

    out.bound = proven()
    if progress is not None:
        progress.bound(out.bound)
    cf, cb = 1, n - 1  # the forward side holds layers 1..cf, the backward side cb..n-1
    while cf < cb:
        last_f, last_b = forward[-1], backward[cb]
        if last_f.states == 0 or last_b.states == 0:
            break
        began = time.perf_counter()
        go_forward = last_f.states <= last_b.states
        if go_forward:
            targets = _candidate_targets(last_f.masks, n)
            step = TARGETS_PER_CHUNK
        else:
            targets = _candidate_sources(last_b.masks, n)
            step = SETS_PER_CHUNK
        parts = []
        layer_fmin = math.inf
        chunk_bytes = 0
        for start in range(0, targets.shape[0], step):
            if deadline.expired():
                out.status, out.held_bytes = "time", held + chunk_bytes
                return out
            chunk = targets[start:start + step]
            if go_forward:
                res = _extend(arrays.can_meet, D, t.H, t.P, t.col, t.W, t.group_masks, t.F,
                              t.free_masks, ub, last_f.masks, last_f.offsets, last_f.pts,
                              last_f.vals, chunk)
                layer_fmin = min(layer_fmin, float(res[5]))
                out.states_pruned += int(res[6])
                out.states_dominated += int(res[7])
                f_pruned = min(f_pruned, float(res[8]))
            else:
                res = _retract(arrays.can_meet, D, prefix.Hf, prefix.Pf, t.col, prefix.Wf,
                               prefix.group_masks, ub, last_b.masks, last_b.offsets, last_b.pts,
                               last_b.vals, chunk)
                layer_fmin = min(layer_fmin, float(res[5]))
                out.states_pruned += int(res[6])
                b_pruned = min(b_pruned, float(res[7]))
            parts.append(res[:4])
            chunk_bytes += sum(int(a.nbytes) for a in res[:4])
            if held + chunk_bytes > max_bytes:
                out.status, out.held_bytes = "memory", held + chunk_bytes
                return out
        layer = _concat(parts)
        held += layer.nbytes
        out.states_live += layer.states
        out.peak_layer_states = max(out.peak_layer_states, layer.states)
        out.layers_done += 1
        if go_forward:
            forward.append(layer)
            cf += 1
            f_bound = min(layer_fmin, f_pruned)
            out.forward_states.append(layer.states)
        else:
            cb -= 1
            backward[cb] = layer
            b_bound = min(layer_fmin, b_pruned)
            out.backward_states.append(layer.states)
        log.debug("%s layer %d: %d live states in %.2f s (threshold %.6g)",
                  "forward" if go_forward else "backward", cf if go_forward else cb,
                  layer.states, time.perf_counter() - began, threshold)
        out.bound = max(out.bound, proven())
        if progress is not None:
            progress.bound(out.bound)
    out.held_bytes = held
    out.join_layer = cf
    pruned_fmin = min(f_pruned, b_pruned)
    if cf == cb and forward[-1].states > 0 and backward[cb].states > 0:
        fl, bl = forward[-1], backward[cb]
        best, x, y = _join(fl.masks, fl.offsets, fl.pts, fl.vals, bl.masks, bl.offsets, bl.pts,
                           bl.vals, n)
        if best <= ub:
            S = int(fl.masks[np.searchsorted(fl.offsets, x, side="right") - 1])
            b = int(fl.pts[x])
            head = _backtrack(forward, D, arrays.can_meet, n, start=(S, b, float(fl.vals[x])))
            tail = _backward_path(backward, D, arrays.can_meet, n, S, b, float(bl.vals[y]), cb)
            out.status, out.best, out.meetings = "optimal", float(best), head + tail
            out.bound = max(lower_bound, min(float(best), upper_bound))
            return out
        pruned_fmin = min(pruned_fmin, float(best))
    # Every path was pruned on one side or joins above the threshold.
    out.status, out.bound = "exhausted", max(lower_bound, min(upper_bound, pruned_fmin))
    return out
