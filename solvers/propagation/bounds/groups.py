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
    step relaxes every pair of them, so r is chosen from a work budget: all of them up to
    n = 12, about 11 at n = 50, 7 at n = 100, 3 at n = 200.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.propagation.common import MeetingArrays

#: Distance evaluations the DP may spend (about 10 s of numba work on a loaded core).
DP_WORK_BUDGET = 4e9
#: Lloyd iterations of the k-means that forms the groups.
KMEANS_ITERATIONS = 30


def group_count(n: int, cross_meetings: int, budget: float = DP_WORK_BUDGET) -> int:
    """Largest r <= n - 1 with ``2^r * cross_meetings^2 / 4`` within ``budget``."""
    r = 1
    while r < n - 1 and 2.0 ** (r + 1) * cross_meetings ** 2 / 4.0 <= budget:
        r += 1
    return r


def kmeans_groups(positions: NDArray[np.float64], r: int, rng: np.random.Generator) -> NDArray[np.int64]:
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
    for mask in range(1, full):
        s = 0
        for q in range(m):
            if V[mask, q] < np.inf:
                src[s] = q
                s += 1
        if s == 0:
            continue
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
                q = src[k]
                d = V[mask, q] + math.hypot(tx - xy[q, 0], ty - xy[q, 1])
                if d < best:
                    best = d
            V[mask | (1 << (g - 1)), t] = best
    best = np.inf
    for q in range(m):
        best = min(best, V[full, q])
    return best


def group_bound(arrays: MeetingArrays, positions: NDArray[np.float64], *, seed: int,
                budget: float = DP_WORK_BUDGET, groups: int | None = None) -> tuple[float, int]:
    """The group-relaxation bound (rounded down by a relative 1e-9) and the r used.

    ``groups`` fixes r (at most n - 1); by default r is the largest that ``budget``
    distance evaluations allow (:func:`group_count`).
    """
    n = arrays.n
    if n < 2:
        return 0.0, 0
    if groups is not None:
        if int(groups) < 1:
            raise ValueError(f"groups must be >= 1, got {groups}")
        r = min(int(groups), n - 1)
    else:
        r = group_count(n, n * (n - 1), budget)
    labels = kmeans_groups(np.asarray(positions, dtype=np.float64), r, np.random.default_rng(seed))
    i, j = np.nonzero(arrays.can_meet)
    keep = (j != 0) & (labels[i] != labels[j])
    i, j = i[keep], j[keep]
    # Meetings inside a group never inform a group for the first time: left out.
    xy = np.ascontiguousarray(arrays.points[i, j], dtype=np.float64)
    value = float(_group_dp(xy, labels[j].astype(np.int64), labels[i].astype(np.int64), r))
    if not math.isfinite(value):
        return 0.0, r
    return value * (1.0 - 1e-9), r
