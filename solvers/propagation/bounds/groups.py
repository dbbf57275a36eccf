"""The group relaxation: the exact DP on an instance whose agents are merged into groups.

Derivation
    Partition the informees 1..n-1 into r groups ``G_1..G_r`` (agent 0 is a group of its
    own).  Take any solution and keep, for every group, only the *first* meeting that
    informs one of its agents.  These r meetings, in their order, satisfy:

    (a) they inform r different groups, one each;
    (b) the informer of the first meeting into G is informed before it, and nobody in G
        is, so the informer belongs to agent 0's group or to a group kept earlier.

    The polyline through the kept points alone is no longer than the whole path
    (triangle inequality: dropping points of a path never lengthens it).  So the
    cheapest sequence with (a) and (b), a path through one meeting point per group that
    "informs" groups, is a lower bound: a precedence-constrained GTSP on r clusters,
    which the DP below solves exactly over (informed groups, current meeting).

    With singleton groups (r = n - 1) it *is* the problem, and the bound is the optimum;
    with fewer groups it keeps the precedence *between* groups exactly and drops
    everything inside them.  Groups are the clusters of the agents' positions (k-means),
    because meeting points satisfy ``||u_ij|| >= ||x_i - x_j|| / 2`` (the denominator
    ``|exp(i theta_i) - exp(i theta_j)|`` is at most 2): reaching a distant group of
    agents forces the input far out, which is the cost the other relaxations miss.

Size
    The DP has ``2^r`` group sets times the meetings between groups (about n^2), and a
    step relaxes every pair of them, so r is chosen from a work budget (:func:`dp_work`):
    with the default 2e9 evaluations, singletons up to n = 14, r = 10 at n = 50, 6 at
    n = 100, 2 at n = 200 and 1 (only the first meeting: ``min_j ||u_0j||``) at n = 500.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.propagation.common import MeetingArrays

#: Distance evaluations the DP may spend (about 10 s of numba work on a loaded core).
DP_WORK_BUDGET = 4e9
#: Largest DP table (``2^r`` group sets x meetings x 8 bytes) the growing r may reach.
MAX_TABLE_BYTES = 512 * 2**20
#: Lloyd iterations of the k-means that forms the groups.
KMEANS_ITERATIONS = 30


def dp_work(r: int, cross_meetings: int) -> float:
    """Expected distance evaluations of the group DP with r groups: over the ``2^r`` group
    sets, (meetings into the set) x (meetings out of it), ``2^r m^2 (r - 1) / (4 r)``."""
    return 2.0 ** r * float(cross_meetings) ** 2 * (r - 1) / (4.0 * r)


def group_count(n: int, cross_meetings: int, budget: float = DP_WORK_BUDGET) -> int:
    """Largest r <= n - 1 whose :func:`dp_work` is within ``budget`` (at least 1, which
    costs no transition at all)."""
    r = 1
    while r < n - 1 and dp_work(r + 1, cross_meetings) <= budget:
        r += 1
    return r


def kmeans_groups(positions: NDArray[np.float64], r: int,
                  rng: np.random.Generator) -> NDArray[np.int64]:
    """Group label 1..r of every informee (agent 0 gets label 0): k-means on positions.

    Every group is non-empty (an empty cluster takes the point farthest from its centre).
    """
    n = positions.shape[0]
    labels = np.zeros(n, dtype=np.int64)
    pts = positions[1:]
    m = pts.shape[0]
    if r >= m:
        labels[1:] = np.arange(1, m + 1)
        return labels
    centres = pts[rng.choice(m, size=r, replace=False)].copy()
    assign = np.zeros(m, dtype=np.int64)
    for _ in range(KMEANS_ITERATIONS):
        d = ((pts[:, None, :] - centres[None, :, :]) ** 2).sum(axis=2)
        assign = np.argmin(d, axis=1)
        for g in range(r):
            members = assign == g
            if not members.any():
                far = int(np.argmax(d[np.arange(m), assign]))
                assign[far] = g
                members = assign == g
            centres[g] = pts[members].mean(axis=0)
    labels[1:] = assign + 1
    return labels


@numba.njit(cache=True)
def _group_dp(xy, to_group, from_group, r):  # pragma: no cover - numba
    """Cheapest path from the origin through one meeting per group, each meeting's
    informer group already informed (group 0 always is).  ``inf`` if there is none."""
    m = xy.shape[0]
    full = (1 << r) - 1
    V = np.full((1 << r, m), np.inf)
    for q in range(m):
        if from_group[q] == 0:
            V[1 << (to_group[q] - 1), q] = math.hypot(xy[q, 0], xy[q, 1])
    src = np.empty(m, dtype=np.int64)
    val = np.empty(m)
    for mask in range(1, full):
        s = 0
        for q in range(m):
            if V[mask, q] < np.inf:
                src[s] = q
                s += 1
        if s == 0:
            continue
        # Sources by increasing value: a target stops scanning at the first source whose
        # value alone reaches its best (distances are >= 0), which keeps the DP exact.
        rank = np.argsort(V[mask, src[:s]])
        for k in range(s):
            val[k] = V[mask, src[rank[k]]]
        for k in range(s):
            rank[k] = src[rank[k]]
        for t in range(m):
            g = to_group[t]
            if (mask >> (g - 1)) & 1:
                continue
            f = from_group[t]
            if f != 0 and not (mask >> (f - 1)) & 1:
                continue
            best = V[mask | (1 << (g - 1)), t]
            tx = xy[t, 0]
            ty = xy[t, 1]
            for k in range(s):
                if val[k] >= best:
                    break
                q = rank[k]
                d = val[k] + math.hypot(tx - xy[q, 0], ty - xy[q, 1])
                if d < best:
                    best = d
            V[mask | (1 << (g - 1)), t] = best
    best = np.inf
    for q in range(m):
        best = min(best, V[full, q])
    return best


@dataclass(frozen=True)
class GroupOutcome:
    """Best group bound, the r that gave it, and the largest r tried."""

    bound: float
    groups: int
    largest_tried: int


def _solve_groups(arrays: MeetingArrays, positions: NDArray[np.float64], r: int,
                  seed: int) -> float:
    """The group DP with r k-means groups (seeded by ``seed``), rounded down."""
    labels = kmeans_groups(np.asarray(positions, dtype=np.float64), r, rng_from_seed(seed))
    i, j = np.nonzero(arrays.can_meet)
    # Meetings inside a group never inform a group for the first time: left out.
    keep = (j != 0) & (labels[i] != labels[j])
    i, j = i[keep], j[keep]
    xy = np.ascontiguousarray(arrays.points[i, j], dtype=np.float64)
    value = float(_group_dp(xy, labels[j].astype(np.int64), labels[i].astype(np.int64), r))
    return value * (1.0 - 1e-9) if math.isfinite(value) else 0.0


def group_bound(arrays: MeetingArrays, positions: NDArray[np.float64], *, seed: int,
                budget: float = DP_WORK_BUDGET, groups: int | None = None,
                deadline_s: float | None = None) -> GroupOutcome:
    """The group-relaxation bound (rounded down by a relative 1e-9).

    ``groups`` fixes r (at most n - 1).  By default the first DP uses the largest r that
    ``budget`` distance evaluations allow (:func:`group_count`); then, while
    ``time.perf_counter()`` is predicted to stay before ``deadline_s`` (the last run's
    time scaled by the :func:`dp_work` ratio) and the table fits :data:`MAX_TABLE_BYTES`,
    r grows by one and the best bound is kept (each is valid, so their maximum is).
    """
    n = arrays.n
    if n < 2:
        return GroupOutcome(0.0, 0, 0)
    if groups is not None:
        if int(groups) < 1:
            raise ValueError(f"groups must be >= 1, got {groups}")
        r = min(int(groups), n - 1)
        return GroupOutcome(_solve_groups(arrays, positions, r, seed), r, r)
    cross = n * (n - 1)
    r = group_count(n, cross, budget)
    best, best_r = -1.0, r
    while True:
        start = time.perf_counter()
        value = _solve_groups(arrays, positions, r, seed)
        took = time.perf_counter() - start
        if value > best:
            best, best_r = value, r
        nxt = r + 1
        if deadline_s is None or nxt > n - 1 or 2.0 ** nxt * cross * 8 > MAX_TABLE_BYTES:
            break
        ratio = dp_work(nxt, cross) / max(dp_work(r, cross), float(cross))
        if time.perf_counter() + took * max(ratio, 2.0) > deadline_s:
            break
        r = nxt
    return GroupOutcome(max(best, 0.0), best_r, r)
