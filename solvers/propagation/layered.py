"""Exact best informers for a fixed informee order: a shortest path through layers.

For an informee order ``j_1 .. j_{n-1}`` (docs/spec.md §3.4) step k can use any informer already
informed, ``i in {0, j_1, .., j_{k-1}}`` with ``can_meet[i, j_k]``; layer k holds those
points ``u_{i j_k}``.  The cheapest polyline from the origin through one point per layer is
a shortest path in a layered DAG:

    F[1, 0] = ||u_{0 j_1}||
    F[k, a] = min_b  F[k-1, b] + ||u_{a j_k} - u_{b j_{k-1}}||

with ``a`` ranging over the informers of layer k and ``b`` over those of layer k-1.  The
optimum for the order is ``min_a F[n-1, a]``; it costs O(n^3) distance evaluations.

The table is kept row by row (row k-1 in code is step k), its columns indexed by the
informer's position in the informed list ``0, j_1, .., j_{k-1}``; so a caller that changes the
order from position p onwards re-evaluates only rows p.. (:func:`layered_suffix`), and may
stop early as soon as a row's minimum exceeds a cutoff (costs only grow along the path).

The kernels read ``u_{b j}`` as ``points[j, b]``: the meeting-point array is bitwise
symmetric (:func:`orderbench.geometry.all_meeting_points` mirrors each pair), so this is the
same number, read along a contiguous row instead of down a column (n * 16 bytes apart),
which makes the O(n^3) loops cache-friendly: about 20 times faster at n = 500.  The
previous layer's points are gathered into contiguous arrays once per layer, so that the
inner minimum runs over three contiguous arrays and vectorises.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.propagation.common import MeetingArrays, Sequence


#: Floating-point licences of the O(n^3) loops: no NaNs and no signed zeros arise, which
#: lets LLVM vectorise the minimum over the previous layer.  Infinities do arise (unusable
#: informers), so "ninf" is not granted; sqrt and additions stay exactly rounded.
LAYER_FASTMATH = {"nnan", "nsz"}


@numba.njit(cache=True, fastmath=LAYER_FASTMATH)
def layered_suffix(points, can_meet, order, base, out, start, cutoff):  # pragma: no cover - numba
    """Fill rows ``start..`` of ``out`` for ``order``; row ``start-1`` is read from ``base``.

    Column ``c`` of row ``k`` is the informer at position ``c`` of the informed list
    ``0, order[0], .., order[k-1]`` (column 0 is agent 0), so rows before a changed
    position stay valid.  Returns the optimal cost of the order, or ``inf`` if some row's
    minimum exceeds ``cutoff`` (then later rows are not written) or a layer has no usable
    informer.
    """
    m = order.shape[0]
    inf = np.inf
    prev_x = np.empty(max(m, 1))
    prev_y = np.empty(max(m, 1))
    for k in range(start, m):
        jk = order[k]
        rowmin = inf
        if k == 0:
            v = inf
            if can_meet[0, jk]:
                v = math.sqrt(points[0, jk, 0] * points[0, jk, 0] + points[0, jk, 1] * points[0, jk, 1])
            out[0, 0] = v
            rowmin = v
        else:
            jp = order[k - 1]
            prev = base if k == start else out
            # The previous layer's points in column order, contiguous for the inner loop.
            for bi in range(k):
                b = 0 if bi == 0 else order[bi - 1]
                prev_x[bi] = points[jp, b, 0]
                prev_y[bi] = points[jp, b, 1]
            for ai in range(k + 1):
                a = 0 if ai == 0 else order[ai - 1]
                if not can_meet[jk, a]:
                    out[k, ai] = inf
                    continue
                x = points[jk, a, 0]
                y = points[jk, a, 1]
                best = inf
                for bi in range(k):
                    dx = x - prev_x[bi]
                    dy = y - prev_y[bi]
                    best = min(best, prev[k - 1, bi] + math.sqrt(dx * dx + dy * dy))
                out[k, ai] = best
                rowmin = min(rowmin, best)
        if rowmin > cutoff:
            return inf
    best = inf
    for ai in range(m):
        best = min(best, out[m - 1, ai])
    return best


@numba.njit(cache=True, fastmath=LAYER_FASTMATH)
def backtrack(points, can_meet, order, table):  # pragma: no cover - numba
    """The informer of every step on a shortest path of a complete ``table``."""
    m = order.shape[0]
    informers = np.zeros(m, dtype=np.int64)
    inf = np.inf
    best = inf
    col = 0
    for ai in range(m):
        if table[m - 1, ai] < best:
            best = table[m - 1, ai]
            col = ai
    for k in range(m - 1, 0, -1):
        informers[k] = 0 if col == 0 else order[col - 1]
        a = informers[k]
        jk = order[k]
        jp = order[k - 1]
        x = points[jk, a, 0]
        y = points[jk, a, 1]
        best = inf
        col = 0
        # The same expression as in layered_suffix, so the minimum is found exactly.
        for bi in range(k):
            b = 0 if bi == 0 else order[bi - 1]
            dx = x - points[jp, b, 0]
            dy = y - points[jp, b, 1]
            d = table[k - 1, bi] + math.sqrt(dx * dx + dy * dy)
            if d < best:
                best = d
                col = bi
    informers[0] = 0 if col == 0 else order[col - 1]
    return informers


def new_table(n: int) -> NDArray[np.float64]:
    """An empty layer table for n agents (rows = steps, columns = informers)."""
    return np.full((max(n - 1, 1), n), np.inf)


def best_informers(arrays: MeetingArrays, order: NDArray[np.int64]) -> Sequence | None:
    """The cheapest informers for ``order`` and their cost; None if the order is infeasible.

    An order is infeasible when some informee comes before every agent it can meet.
    """
    order = np.ascontiguousarray(order, dtype=np.int64)
    table = new_table(arrays.n)
    cost = layered_suffix(arrays.points, arrays.can_meet, order, table, table, 0, np.inf)
    if not math.isfinite(cost):
        return None
    informers = backtrack(arrays.points, arrays.can_meet, order, table)
    return Sequence(order.copy(), informers, float(cost))


def repair_order(arrays: MeetingArrays, order: NDArray[np.int64]) -> NDArray[np.int64]:
    """A feasible order close to ``order``: informees that nobody informed can meet yet are
    postponed until one of their possible informers is informed.

    Requires a connected can-meet graph (then the loop always makes progress).
    """
    pending = [int(j) for j in order]
    informed = {0}
    out: list[int] = []
    while pending:
        for idx, j in enumerate(pending):
            if any(arrays.can_meet[i, j] for i in informed):
                out.append(j)
                informed.add(j)
                del pending[idx]
                break
        else:
            raise ValueError("no pending informee can be reached: the can-meet graph is disconnected")
    return np.array(out, dtype=np.int64)
