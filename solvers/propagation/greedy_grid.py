"""The greedy constructions of :mod:`.greedy` with a spatial grid instead of a full scan.

The plain kernel (:func:`.greedy.greedy_kernel`) scans, at every step, every pair of an
informed agent ``l`` and an uninformed ``k``: O(n^2) per step, O(n^3) in all (5 s at
n = 1000, 90 s with the look-ahead).  Here the candidate meetings live in a uniform grid of
buckets (singly linked lists): the meetings ``u_lk`` of an agent ``l`` with the agents not yet
informed are inserted when ``l`` is informed, and a meeting whose informee has been informed
meanwhile is unlinked the first time a query meets it.  Each meeting is thus inserted and
removed at most once, O(n^2) in all, and a query scans only the buckets around the current
point.

Why the ring search is exact
    Bucket indices are ``floor((x - x0) / h)`` clamped to ``0 .. G-1`` (meeting points of
    nearly parallel agents lie far out; the grid covers the 2-98 % quantile box of the
    candidates and the outer buckets take the rest).  Clamping is monotone, so two points
    whose bucket indices differ by ``d >= 1`` along an axis differ by more than
    ``(d - 1) * h`` in that coordinate.  A query visits rings of buckets at Chebyshev index
    distance ``r = 0, 1, 2, ..`` around its own bucket; every point of ring ``r`` is farther
    than ``(r - 1) * h``, so once ``(r - 1) * h`` reaches the ``breadth``-th nearest distance
    found so far, no unvisited bucket can hold a nearer candidate.  The result is the same
    set of candidates as the full scan (up to ties between equal distances), so the greedy
    sequences are the same.
Look-ahead
    The depth-2 score of a candidate ``(l, k)`` needs the nearest meeting from ``u_lk`` of an
    agent informed after that step with an uninformed one other than ``k``: the grid answers
    it for the informed agents (skipping ``k``'s meetings) and a direct O(n) scan adds ``k``'s
    own meetings (``k`` is not in the grid yet).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from orderbench.solvers.propagation.common import MeetingArrays

#: Lower and upper quantile of the candidates' coordinates that the grid box spans.
BOX_QUANTILE = 0.02
#: Target number of candidate meetings per bucket when all are present.
MEETINGS_PER_BUCKET = 16
#: Most buckets along an axis.
MAX_BUCKETS_PER_AXIS = 256


@numba.njit(cache=True)
def _bucket(x, x0, h, g):  # pragma: no cover - numba
    c = math.floor((x - x0) / h)
    if c < 0:
        return 0
    if c > g - 1:
        return g - 1
    return int(c)


@numba.njit(cache=True)
def _insert_agent(points, can_meet, informed, l, head, nxt, x0, y0, h, g):  # pragma: no cover
    """Put the meetings of the (just informed) agent ``l`` with every uninformed agent in."""
    n = can_meet.shape[0]
    for k in range(1, n):
        if informed[k] or not can_meet[l, k]:
            continue
        item = l * n + k
        c = _bucket(points[l, k, 1], y0, h, g) * g + _bucket(points[l, k, 0], x0, h, g)
        nxt[item] = head[c]
        head[c] = item


@numba.njit(cache=True)
def offer_candidate(cand_d, cand_l, cand_k, count, breadth, d, l, k):  # pragma: no cover - numba
    """Insert meeting (l, k) at distance ``d`` into the buffer of the ``breadth`` nearest
    candidates, sorted by distance (a full buffer drops its farthest); the new count."""
    if count < breadth:
        pos = count
        count += 1
    elif d < cand_d[breadth - 1]:
        pos = breadth - 1
    else:
        return count
    while pos > 0 and cand_d[pos - 1] > d:
        cand_d[pos] = cand_d[pos - 1]
        cand_l[pos] = cand_l[pos - 1]
        cand_k[pos] = cand_k[pos - 1]
        pos -= 1
    cand_d[pos] = d
    cand_l[pos] = l
    cand_k[pos] = k
    return count


@numba.njit(cache=True)
def _scan_bucket(points, informed, head, nxt, c, qx, qy, skip, cand_d, cand_l, cand_k,
                 count, breadth):  # pragma: no cover - numba
    """Offer every live meeting of bucket ``c`` to the sorted buffer; unlink dead ones."""
    n = informed.shape[0]
    prev = -1
    item = head[c]
    while item >= 0:
        following = nxt[item]
        l = item // n
        k = item - l * n
        if informed[k]:  # dead: its informee was informed since it was inserted
            if prev < 0:
                head[c] = following
            else:
                nxt[prev] = following
            item = following
            continue
        prev = item
        item = following
        if k == skip:
            continue
        d = math.hypot(points[l, k, 0] - qx, points[l, k, 1] - qy)
        count = offer_candidate(cand_d, cand_l, cand_k, count, breadth, d, l, k)
    return count


@numba.njit(cache=True)
def _nearest(points, informed, head, nxt, qx, qy, skip, cand_d, cand_l, cand_k, breadth,
             x0, y0, h, g):  # pragma: no cover - numba
    """The ``breadth`` nearest live meetings to (qx, qy) (informee other than ``skip``),
    sorted by distance into the buffers; returns how many were found."""
    bx = _bucket(qx, x0, h, g)
    by = _bucket(qy, y0, h, g)
    reach = max(max(bx, g - 1 - bx), max(by, g - 1 - by))
    count = 0
    for r in range(reach + 1):
        if count == breadth and (r - 1) * h >= cand_d[breadth - 1]:
            break
        for iy in range(by - r, by + r + 1):
            if iy < 0 or iy >= g:
                continue
            edge_row = iy == by - r or iy == by + r
            step = 1 if edge_row else 2 * r
            ix = bx - r
            while ix <= bx + r:
                if 0 <= ix < g:
                    count = _scan_bucket(points, informed, head, nxt, iy * g + ix, qx, qy, skip,
                                         cand_d, cand_l, cand_k, count, breadth)
                if step == 0:
                    break
                ix += step
    return count


@numba.njit(cache=True)
def _others_left(informed, skip):  # pragma: no cover - numba
    for q in range(1, informed.shape[0]):
        if q != skip and not informed[q]:
            return True
    return False


@numba.njit(cache=True)
def greedy_grid_kernel(points, can_meet, breadth, x0, y0, h, g):  # pragma: no cover - numba
    """:func:`.greedy.greedy_kernel` on the grid; same arguments and result, plus the grid."""
    n = can_meet.shape[0]
    informed = np.zeros(n, dtype=np.bool_)
    informed[0] = True
    informers = np.full(n - 1, -1, dtype=np.int64)
    order = np.full(n - 1, -1, dtype=np.int64)
    head = np.full(g * g, -1, dtype=np.int64)
    nxt = np.full(n * n, -1, dtype=np.int64)
    _insert_agent(points, can_meet, informed, 0, head, nxt, x0, y0, h, g)
    cand_d = np.empty(breadth)
    cand_l = np.empty(breadth, dtype=np.int64)
    cand_k = np.empty(breadth, dtype=np.int64)
    one_d = np.empty(1)
    one_l = np.empty(1, dtype=np.int64)
    one_k = np.empty(1, dtype=np.int64)
    cx = 0.0
    cy = 0.0
    for step in range(n - 1):
        count = _nearest(points, informed, head, nxt, cx, cy, -1, cand_d, cand_l, cand_k,
                         breadth, x0, y0, h, g)
        if count == 0:
            return informers, order
        pick = 0
        if breadth > 1:
            best = np.inf
            for c in range(count):
                l = cand_l[c]
                k = cand_k[c]
                px = points[l, k, 0]
                py = points[l, k, 1]
                # skip=k leaves k's meetings in the grid (marking k informed would unlink them).
                nxt_d = np.inf
                if _nearest(points, informed, head, nxt, px, py, k, one_d, one_l, one_k, 1,
                            x0, y0, h, g) > 0:
                    nxt_d = one_d[0]
                elif not _others_left(informed, k):
                    nxt_d = 0.0
                for q in range(1, n):  # k's own meetings are not in the grid yet
                    if q != k and not informed[q] and can_meet[k, q]:
                        nxt_d = min(nxt_d, math.hypot(points[k, q, 0] - px, points[k, q, 1] - py))
                score = cand_d[c] + nxt_d
                if score < best:
                    best = score
                    pick = c
        l = cand_l[pick]
        k = cand_k[pick]
        informers[step] = l
        order[step] = k
        informed[k] = True
        _insert_agent(points, can_meet, informed, k, head, nxt, x0, y0, h, g)
        cx = points[l, k, 0]
        cy = points[l, k, 1]
    return informers, order


def grid_geometry(arrays: MeetingArrays) -> tuple[float, float, float, int]:
    """``(x0, y0, h, g)``: the grid's corner, bucket side and buckets per axis.

    The box spans the :data:`BOX_QUANTILE` quantiles of the candidate meetings' coordinates
    (square buckets of side ``h``), with about :data:`MEETINGS_PER_BUCKET` meetings a bucket.
    """
    mask = np.triu(arrays.can_meet, 1)
    pts = arrays.points[mask]
    if len(pts) == 0:
        return 0.0, 0.0, 1.0, 1
    lo = np.quantile(pts, BOX_QUANTILE, axis=0)
    hi = np.quantile(pts, 1 - BOX_QUANTILE, axis=0)
    side = float(max(hi[0] - lo[0], hi[1] - lo[1]))
    g = int(min(MAX_BUCKETS_PER_AXIS, max(1, math.isqrt(max(1, len(pts) // MEETINGS_PER_BUCKET)))))
    h = side / g if side > 0 else 1.0
    return float(lo[0]), float(lo[1]), h, g


def greedy_grid(arrays: MeetingArrays, breadth: int) -> tuple[np.ndarray, np.ndarray]:
    """(informers, order) of the greedy construction with ``breadth`` (see the module)."""
    x0, y0, h, g = grid_geometry(arrays)
    return greedy_grid_kernel(arrays.points, arrays.can_meet, int(breadth), x0, y0, h, g)
