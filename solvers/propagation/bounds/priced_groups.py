"""The group DP with every meeting kept and Lagrangian prices on "each agent informed once".

Derivation
    Partition the informees 1..n-1 into r groups ``G_1..G_r`` (agent 0 is group 0).  Map
    the exact DP's state (informed set S, step k = |S| - 1, last meeting t) to
    (M, k, t), M the groups that hold an informed agent.  Every step of a solution
    ``(i, j)`` at step k + 1 then satisfies, in terms of (M, k) only:

    (a) the informer's group is group 0 or in M (the informer is informed);
    (b) if j's group is not in M, this is the group's *first entry*: M grows by it, and
        the informer is outside j's group (nobody in it was informed);
    (c) otherwise it is an *inner* meeting, and ``k + 1 <= cap(M)``, the number of agents
        in the groups of M (the informed agents all lie in M's groups);
    (d) it is another pair than the meeting before (a pair is met once) and informs
        another agent than the meeting before.

    Walks of exactly n - 1 steps obeying (a)-(d) and ending with every group entered
    contain every solution, but also walks that inform an agent twice and another never.
    Price that with one multiplier per agent:

        ``L(lambda) = min over such walks of  length - sum_k lambda_{j_k}  +  sum_j lambda_j``.

    For a solution every agent is informed exactly once, so the two sums cancel and
    ``L(lambda) <= cost`` for *every* lambda (of any sign); the walk has a fixed number
    of steps, so negative prices cannot make it unbounded.  The ascent maximises L by
    subgradient steps ``g_j = 1 - (times j is informed by the minimising walk)``.

    Unlike :mod:`.groups`, which keeps only the r first entries, every leg of the path
    is kept (no triangle-inequality dropping); the groups keep precedence between groups
    exactly and the prices push the walk towards informing each agent once.  With one
    group it is a q-path relaxation with exact arcs; with singleton groups (and any
    lambda) it is the exact DP (cap(M) = |M| leaves no inner meeting).

The DP
    Layer by step k; a layer holds ``2^r x m`` values (m candidate meetings).  From each
    (M, k) the sources are scanned by increasing value and a target stops at the first
    source whose value alone reaches its best (distances are >= 0), which keeps the
    minimum exact.  The minimising walk is rebuilt from int32 back pointers (one per
    state and step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.propagation.bounds.groups import kmeans_groups
from orderbench.solvers.propagation.bounds.subgradient import StepRule, ascend
from orderbench.solvers.propagation.common import MeetingArrays

#: Subgradient step scale at the start, its halving after this many rounds without a new
#: best, and the scale below which the ascent stops.
THETA_START = 1.0
THETA_PATIENCE = 5
THETA_MIN = 1e-3
STEP_RULE = StepRule(THETA_START, THETA_PATIENCE, THETA_MIN, min_gap_share=1e-3)
#: Largest back-pointer table (steps x 2^r x m x 4 bytes) the relaxation may allocate.
MAX_POINTER_BYTES = 512 * 2**20


@dataclass(frozen=True)
class GroupedMeetings:
    """The candidate meetings with their groups: ``informer``/``informee`` agents,
    ``from_group``/``to_group`` (0 for agent 0, else 1..r), the point ``xy`` and the
    unordered ``pair`` id; ``sizes[g - 1]`` agents in group g."""

    informer: NDArray[np.int64]
    informee: NDArray[np.int64]
    from_group: NDArray[np.int64]
    to_group: NDArray[np.int64]
    pair: NDArray[np.int64]
    xy: NDArray[np.float64]
    sizes: NDArray[np.int64]
    n: int

    @property
    def r(self) -> int:
        return int(self.sizes.shape[0])

    @classmethod
    def of(cls, arrays: MeetingArrays, labels: NDArray[np.int64]) -> GroupedMeetings:
        """``labels[a]`` is agent a's group (0 only for agent 0, groups 1..r non-empty)."""
        n = arrays.n
        i, j = np.nonzero(arrays.can_meet)
        keep = j != 0
        i = np.ascontiguousarray(i[keep], dtype=np.int64)
        j = np.ascontiguousarray(j[keep], dtype=np.int64)
        labels = np.asarray(labels, dtype=np.int64)
        r = int(labels[1:].max()) if n > 1 else 0
        sizes = np.bincount(labels[1:], minlength=r + 1)[1:].astype(np.int64)
        if np.any(sizes == 0) or labels[0] != 0 or np.any(labels[1:] < 1):
            raise ValueError("groups must be 1..r, each non-empty, agent 0 in group 0")
        return cls(i, j, labels[i], labels[j], np.minimum(i, j) * n + np.maximum(i, j),
                   np.ascontiguousarray(arrays.points[i, j], dtype=np.float64), sizes, n)


@numba.njit(cache=True)
def _caps(sizes):  # pragma: no cover - numba
    r = sizes.shape[0]
    cap = np.zeros(1 << r, dtype=np.int64)
    for mask in range(1, 1 << r):
        low = mask & -mask
        g = 0
        while (1 << g) != low:
            g += 1
        cap[mask] = cap[mask ^ low] + sizes[g]
    return cap


LEAF_SIZE = 8


@dataclass(frozen=True)
class PointTree:
    """A static k-d tree over the meeting points, in implicit heap layout: tree node v
    (root 1, children 2v and 2v+1) covers ``order[lo[v]:hi[v]]`` inside the box
    ``box[v] = (xmin, ymin, xmax, ymax)``; nodes ``>= first_leaf`` are leaves."""

    order: NDArray[np.int64]
    lo: NDArray[np.int64]
    hi: NDArray[np.int64]
    box: NDArray[np.float64]
    first_leaf: int

    @classmethod
    def of(cls, xy: NDArray[np.float64]) -> PointTree:
        m = xy.shape[0]
        depth = 0
        while (1 << depth) * LEAF_SIZE < m:
            depth += 1
        size = 1 << (depth + 1)
        lo = np.zeros(size, dtype=np.int64)
        hi = np.zeros(size, dtype=np.int64)
        box = np.zeros((size, 4))
        order = np.arange(m, dtype=np.int64)
        lo[1], hi[1] = 0, m
        for v in range(1, size):
            a, b = lo[v], hi[v]
            seg = order[a:b]
            if b > a:
                pts = xy[seg]
                box[v] = (pts[:, 0].min(), pts[:, 1].min(), pts[:, 0].max(), pts[:, 1].max())
            else:
                box[v] = (np.inf, np.inf, -np.inf, -np.inf)
            if v < (1 << depth) and b > a:
                axis = 0 if box[v, 2] - box[v, 0] >= box[v, 3] - box[v, 1] else 1
                seg = seg[np.argsort(xy[seg, axis], kind="stable")]
                order[a:b] = seg
                mid = (a + b) // 2
                lo[2 * v], hi[2 * v] = a, mid
                lo[2 * v + 1], hi[2 * v + 1] = mid, b
            elif v < (1 << depth):
                lo[2 * v] = hi[2 * v] = lo[2 * v + 1] = hi[2 * v + 1] = a
        return cls(order, lo, hi, box, 1 << depth)


@numba.njit(cache=True)
def _box_dist(box, v, x, y):  # pragma: no cover - numba
    dx = max(box[v, 0] - x, 0.0, x - box[v, 2])
    dy = max(box[v, 1] - y, 0.0, y - box[v, 3])
    return math.hypot(dx, dy)


@numba.njit(cache=True)
def priced_walk(xy, informee, from_group, to_group, pair, sizes, node_cost, steps,
                order, lo, hi, box, first_leaf):  # pragma: no cover - numba
    """Cheapest walk of ``steps`` steps obeying (a)-(d) of the module docstring with
    ``node_cost`` added per meeting; returns its value and how often each meeting is used.

    Each ``min over sources q of V(q) + ||u_q - u_t||`` is a branch-and-bound search of a
    k-d tree whose nodes carry the smallest V below them: a subtree is skipped only when
    that value plus the distance from u_t to its box reaches the best found, so the
    minimum is exact (distances from a point to a box never exceed those to its points).
    """
    m = xy.shape[0]
    r = sizes.shape[0]
    nmask = 1 << r
    full = nmask - 1
    cap = _caps(sizes)
    inf = np.inf
    ntree = lo.shape[0]
    V = np.full((nmask, m), inf)
    W = np.full((nmask, m), inf)
    back = np.full((max(steps - 1, 1), nmask, m), -1, dtype=np.int32)
    for t in range(m):
        if from_group[t] == 0:
            V[1 << (to_group[t] - 1), t] = math.hypot(xy[t, 0], xy[t, 1]) + node_cost[t]
    tmin = np.empty(ntree)
    stack = np.empty(4 * 64, dtype=np.int64)
    for k in range(1, steps):
        W[:, :] = inf
        for mask in range(1, nmask):
            # Layer k: at least |M| and at most cap(M) agents informed.
            if cap[mask] < k:
                continue
            vm = V[mask]
            for v in range(ntree - 1, 0, -1):
                if v >= first_leaf:
                    b = inf
                    for a in range(lo[v], hi[v]):
                        if vm[order[a]] < b:
                            b = vm[order[a]]
                    tmin[v] = b
                else:
                    tmin[v] = min(tmin[2 * v], tmin[2 * v + 1])
            if tmin[1] == inf:
                continue
            inner_ok = k + 1 <= cap[mask]
            for t in range(m):
                g = to_group[t] - 1
                f = from_group[t]
                if f != 0 and not (mask >> (f - 1)) & 1:
                    continue
                if (mask >> g) & 1:
                    if not inner_ok:
                        continue
                    target = mask
                else:
                    target = mask | (1 << g)
                best = W[target, t]
                arg = -1
                tx = xy[t, 0]
                ty = xy[t, 1]
                jt = informee[t]
                pt = pair[t]
                sp = 0
                stack[sp] = 1
                sp += 1
                while sp > 0:
                    sp -= 1
                    v = stack[sp]
                    if tmin[v] >= best or tmin[v] + _box_dist(box, v, tx, ty) >= best:
                        continue
                    if v >= first_leaf:
                        for a in range(lo[v], hi[v]):
                            q = order[a]
                            val = vm[q]
                            if val >= best or informee[q] == jt or pair[q] == pt:
                                continue
                            d = val + math.hypot(tx - xy[q, 0], ty - xy[q, 1])
                            if d < best:
                                best = d
                                arg = q
                    else:
                        c1 = 2 * v
                        c2 = 2 * v + 1
                        # Nearer child on top of the stack: it is searched first.
                        if _box_dist(box, c1, tx, ty) < _box_dist(box, c2, tx, ty):
                            c1, c2 = c2, c1
                        stack[sp] = c1
                        stack[sp + 1] = c2
                        sp += 2
                if arg >= 0:
                    W[target, t] = best
                    # Encode the source: its node and whether the mask was the same.
                    back[k - 1, target, t] = arg * 2 + (1 if target == mask else 0)
        for mask in range(1, nmask):
            for t in range(m):
                if W[mask, t] < inf:
                    W[mask, t] += node_cost[t]
        V, W = W, V
    best = inf
    arg = -1
    for t in range(m):
        if V[full, t] < best:
            best = V[full, t]
            arg = t
    uses = np.zeros(m)
    if arg < 0:
        return best, uses
    mask = full
    t = arg
    for k in range(steps - 1, 0, -1):
        uses[t] += 1.0
        code = back[k - 1, mask, t]
        q = code // 2
        if code % 2 == 0:
            mask = mask ^ (1 << (to_group[t] - 1))
        t = q
    uses[t] += 1.0
    return best, uses


@dataclass(frozen=True)
class PricedGroupsOutcome:
    """Best bound of the ascent, its iterations, the groups and the last lambda."""

    bound: float
    iterations: int
    groups: int
    prices: NDArray[np.float64]


def pointer_bytes(n: int, r: int, m: int) -> int:
    """Size of the back-pointer table of :func:`priced_walk`."""
    return max(n - 2, 1) * (2 ** r) * m * 4


def priced_groups_ascent(gm: GroupedMeetings, *, upper_bound: float, max_iterations: int,
                         deadline_s: float, prices: NDArray[np.float64] | None = None
                         ) -> PricedGroupsOutcome:
    """Maximise L(lambda) by Polyak subgradient steps towards ``upper_bound`` until
    ``max_iterations``, the step scale falls below :data:`THETA_MIN`, the walk informs
    every agent once (then L is a solution's cost: nothing left to gain), or another
    iteration as long as the last would end after ``deadline_s`` (``perf_counter``).

    Each L(lambda) is rounded down by a relative 1e-9 of the magnitudes summed.
    """
    n = gm.n
    steps = n - 1
    lam = np.zeros(n) if prices is None else np.array(prices, dtype=np.float64)
    lam[0] = 0.0
    tree = PointTree.of(gm.xy)

    def walk(node_cost: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]] | None:
        value, uses = priced_walk(gm.xy, gm.informee, gm.from_group, gm.to_group, gm.pair,
                                  gm.sizes, node_cost, steps, tree.order, tree.lo, tree.hi,
                                  tree.box, tree.first_leaf)
        return (float(value), uses) if math.isfinite(value) else None

    out = ascend(walk, gm.informee, n, upper_bound=upper_bound, max_iterations=max_iterations,
                 deadline_s=deadline_s, rule=STEP_RULE, prices=lam)
    return PricedGroupsOutcome(out.bound, out.iterations, gm.r, out.prices)


def priced_groups_bound(arrays: MeetingArrays, positions: NDArray[np.float64], *, groups: int,
                        upper_bound: float, max_iterations: int = 100,
                        deadline_s: float = math.inf, seed: int = 0) -> PricedGroupsOutcome:
    """The priced group bound with ``groups`` k-means groups (at most n - 1)."""
    n = arrays.n
    if n < 2:
        return PricedGroupsOutcome(0.0, 0, 0, np.zeros(n))
    r = max(1, min(int(groups), n - 1))
    labels = kmeans_groups(np.asarray(positions, dtype=np.float64), r, rng_from_seed(seed))
    gm = GroupedMeetings.of(arrays, labels)
    if pointer_bytes(n, r, gm.informer.shape[0]) > MAX_POINTER_BYTES:
        raise ValueError(f"priced groups: {r} groups need more than "
                         f"{MAX_POINTER_BYTES >> 20} MiB of back pointers at n = {n}")
    return priced_groups_ascent(gm, upper_bound=upper_bound, max_iterations=max_iterations,
                                deadline_s=deadline_s)
