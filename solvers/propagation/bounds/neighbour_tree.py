"""The neighbour-tree relaxation: a spanning tree of agents priced by its meetings' neighbours.

Derivation
    Write a solution's input path as ``q_0 = 0, q_1, .., q_m`` (``m = n - 1``, ``q_k`` the
    point of the k-th meeting) and give half of every leg to each of its two ends::

        cost = 1/2 ||q_1|| + sum_{k=1..m} 1/2 (||q_k - q_{k-1}|| + ||q_{k+1} - q_k||)

    (without the second term for ``k = m``).  Facts about solutions used below:

    (a) the pairs met form a spanning tree of the agents (every informee has one informer,
        informed before it, so there is no cycle);
    (b) a pair is met at most once (after ``(i, j)`` both are informed), so the path
        neighbours of ``q_k`` are points of *other* pairs, or the origin, which only the
        first meeting (one of agent 0) touches;
    (c) every point is a path neighbour of at most two points, and only of points of met
        pairs.

    For multipliers ``mu_q >= 0`` (one per pair point) add ``sum_q mu_q (deg(q) - 2 x_q)``
    to the cost, where ``deg(q)`` counts the met points that have q as a path neighbour and
    ``x_q = 1`` if q's pair is met: by (c) the term is ``<= 0``.  Regrouped by met point e,
    the sum becomes ``sum_e [half legs of e + mu of e's two neighbours - 2 mu_e]``.  With
    ``a1(e) <= a2(e)`` the two smallest values of ``1/2 ||u_e - q|| + mu_q`` over distinct
    admissible q (b), each bracket is at least ``w(e) = a1 + min(a2, c) - 2 mu_e`` minus,
    for the last point only (one neighbour), at most ``c``.  By (a)::

        cost >= 1/2 min_j ||u_0j|| + MST_over_agents(w) - c     for every mu >= 0, c >= 0.

    With ``mu = 0`` this is the plain nearest-neighbour tree; raising ``mu_q`` on points
    that many tree meetings lean on but that are not met themselves (the subgradient of
    (c)) makes the neighbours come from met pairs, as in a path.  The cap c is the best of
    a few quantiles at ``mu = 0`` and then kept.

Sparse neighbours
    Only the K nearest other points of each point are priced exactly; any other point q
    is at least ``floor(e)`` away and ``mu_q >= 0``, so ``1/2 floor(e)`` (usable twice)
    is a valid lower value for it.

What it leaves out is the order: precedence beyond "the first meeting is agent 0's" and
the fact that one path, not a tree, joins the points.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from orderbench.solvers.propagation.bounds.candidates import DIST_ROUND_DOWN, NO_ARC
from orderbench.solvers.propagation.common import MeetingArrays

#: Quantiles of the second-neighbour value tried as the cap c.
CAP_QUANTILES = (0.0, 0.25, 0.5, 0.75, 0.9, 1.0)
#: Subgradient step scale at the start, patience before halving it, and the floor.
THETA_START = 1.0
THETA_PATIENCE = 20
THETA_MIN = 1e-4


@dataclass(frozen=True)
class PairPoints:
    """The meeting point of every pair ``{a < b}`` that can meet, with its neighbours.

    ``near[e]`` are the K nearest other pair points (-1 padded), ``near_half[e]`` half
    their distances; every other point is at least ``2 * floor_half[e]`` away.
    ``origin_half[e]`` is ``1/2 ||u_e||`` when ``a == 0`` (the origin is then a possible
    neighbour) and ``NO_ARC`` otherwise.
    """

    a: NDArray[np.int64]
    b: NDArray[np.int64]
    near: NDArray[np.int64]
    near_half: NDArray[np.float64]
    floor_half: NDArray[np.float64]
    origin_half: NDArray[np.float64]
    n: int

    @property
    def size(self) -> int:
        return int(self.a.shape[0])

    @classmethod
    def from_arrays(cls, arrays: MeetingArrays, k: int) -> PairPoints:
        a, b = np.nonzero(np.triu(arrays.can_meet, k=1))
        a = np.ascontiguousarray(a, dtype=np.int64)
        b = np.ascontiguousarray(b, dtype=np.int64)
        xy = arrays.points[a, b]
        p = len(a)
        near = np.full((p, k), -1, dtype=np.int64)
        near_half = np.zeros((p, k))
        floor_half = np.full(p, NO_ARC)
        if p > 1:
            kq = min(p, k + 2)
            dist, idx = cKDTree(xy).query(xy, k=kq)
            dist = np.ascontiguousarray(np.reshape(dist, (p, kq)) * (1.0 - DIST_ROUND_DOWN),
                                        dtype=np.float64)
            idx = np.ascontiguousarray(np.reshape(idx, (p, kq)), dtype=np.int64)
            _nearest_others(idx, dist, kq == p, near, near_half, floor_half)
        origin_half = np.where(a == 0, 0.5 * np.hypot(xy[:, 0], xy[:, 1]) * (1.0 - DIST_ROUND_DOWN),
                               NO_ARC)
        return cls(a, b, near, near_half, floor_half, origin_half, arrays.n)


@numba.njit(cache=True)
def _nearest_others(idx, dist, exhaustive, near, near_half, floor_half):  # pragma: no cover
    p, kq = idx.shape
    k = near.shape[1]
    for e in range(p):
        c = 0
        floor_half[e] = NO_ARC if exhaustive else 0.5 * dist[e, kq - 1]
        for t in range(kq):
            q = idx[e, t]
            if q == e or q >= p:
                continue
            if c == k:
                floor_half[e] = min(floor_half[e], 0.5 * dist[e, t])
                break
            near[e, c] = q
            near_half[e, c] = 0.5 * dist[e, t]
            c += 1


@numba.njit(cache=True)
def _two_cheapest(near, near_half, floor_half, origin_half, mu, a1, a2, q1, q2):  # pragma: no cover
    """a1 <= a2: the two smallest neighbour values of every point; q1, q2 the points
    (-1 for the origin or an unlisted point)."""
    p, k = near.shape
    for e in range(p):
        b1 = origin_half[e]
        i1 = -1
        b2 = floor_half[e]
        i2 = -1
        if b2 < b1:
            b1, b2, i1, i2 = b2, b1, i2, i1
        f = floor_half[e]
        if f < b2:  # an unlisted point may be used twice (two different unlisted points)
            b2 = f
            i2 = -1
        for t in range(k):
            q = near[e, t]
            if q < 0:
                break
            v = near_half[e, t] + mu[q]
            if v < b1:
                b2, i2 = b1, i1
                b1, i1 = v, q
            elif v < b2:
                b2, i2 = v, q
        a1[e] = b1
        a2[e] = b2
        q1[e] = i1
        q2[e] = i2


def _mst(n: int, a: NDArray[np.int64], b: NDArray[np.int64],
         w: NDArray[np.float64]) -> tuple[float, NDArray[np.int64]]:
    """Dense Prim: weight of a minimum spanning tree of the agents and the edges used
    (indices into ``a``/``b``); ``inf`` weight when the agents are not connected."""
    weight = np.full((n, n), np.inf)
    edge = np.full((n, n), -1, dtype=np.int64)
    weight[a, b] = w
    weight[b, a] = w
    ids = np.arange(len(a))
    edge[a, b] = ids
    edge[b, a] = ids
    in_tree = np.zeros(n, dtype=bool)
    in_tree[0] = True
    best = weight[0].copy()
    via = edge[0].copy()
    total = 0.0
    used = np.empty(n - 1, dtype=np.int64)
    for t in range(n - 1):
        cand = np.where(in_tree, np.inf, best)
        v = int(np.argmin(cand))
        if not math.isfinite(cand[v]):
            return math.inf, used[:t]
        total += float(cand[v])
        used[t] = via[v]
        in_tree[v] = True
        better = weight[v] < best
        best = np.where(better, weight[v], best)
        via = np.where(better, edge[v], via)
    return total, used


@dataclass(frozen=True)
class NeighbourTreeOutcome:
    """Best bound, the bound at ``mu = 0``, and how the ascent went."""

    bound: float
    plain_bound: float
    iterations: int
    runtime_s: float


def neighbour_tree_bound(arrays: MeetingArrays, *, upper_bound: float, k: int = 10,
                         max_iterations: int = 500,
                         deadline_s: float = math.inf) -> NeighbourTreeOutcome:
    """Maximise the neighbour-tree bound of the module docstring over ``mu >= 0``.

    Every iterate is a valid bound; each is rounded down by a relative 1e-9 of the
    magnitudes summed, so float rounding cannot lift it above a true cost.
    """
    start_time = time.perf_counter()
    n = arrays.n
    pts = PairPoints.from_arrays(arrays, max(1, int(k)))
    first = np.hypot(arrays.points[0, 1:, 0], arrays.points[0, 1:, 1])[arrays.can_meet[0, 1:]]
    half_start = 0.5 * float(first.min()) if first.size else 0.0
    m = pts.size
    mu = np.zeros(m)
    a1, a2 = np.empty(m), np.empty(m)
    q1, q2 = np.empty(m, dtype=np.int64), np.empty(m, dtype=np.int64)

    def evaluate(cap: float) -> tuple[float, NDArray[np.int64], NDArray[np.float64]]:
        w = a1 + np.minimum(a2, cap) - 2.0 * mu
        tree, used = _mst(n, pts.a, pts.b, w)
        value = half_start + tree - cap
        slack = 1e-9 * (float(np.abs(w[used]).sum()) + 2.0 * float(mu.sum()) + half_start + cap
                        + upper_bound) + 1e-12
        return value - slack, used, w

    _two_cheapest(pts.near, pts.near_half, pts.floor_half, pts.origin_half, mu, a1, a2, q1, q2)
    finite = a2[a2 < NO_ARC]
    caps = {0.0} | {float(np.quantile(finite, q)) for q in CAP_QUANTILES if finite.size}
    cap, plain = 0.0, -math.inf
    for c in sorted(caps):
        value = evaluate(c)[0]
        if value > plain:
            cap, plain = c, value
    plain = max(plain, 0.0)
    best = plain
    theta, stall, it = THETA_START, 0, 0
    for it in range(1, int(max_iterations) + 1):
        if time.perf_counter() >= deadline_s:
            break
        _two_cheapest(pts.near, pts.near_half, pts.floor_half, pts.origin_half, mu, a1, a2, q1, q2)
        value, used, _ = evaluate(cap)
        if not math.isfinite(value):
            break
        if value > best:
            best, stall = value, 0
        else:
            stall += 1
            if stall >= THETA_PATIENCE:
                theta, stall = 0.5 * theta, 0
        if theta < THETA_MIN:
            break
        # Subgradient of sum_q mu_q (deg(q) - 2 x_q) at the tree's choice.
        g = np.zeros(m)
        g[used] -= 2.0
        picks1 = q1[used]
        np.add.at(g, picks1[picks1 >= 0], 1.0)
        second = used[a2[used] < cap]
        picks2 = q2[second]
        np.add.at(g, picks2[picks2 >= 0], 1.0)
        g[(mu <= 0.0) & (g < 0.0)] = 0.0
        norm2 = float(g @ g)
        if norm2 == 0.0:
            break
        mu = np.maximum(0.0, mu + theta * max(upper_bound - value, 1e-9 * upper_bound) / norm2 * g)
    return NeighbourTreeOutcome(best, plain, it, time.perf_counter() - start_time)
