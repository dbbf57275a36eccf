"""The candidate meetings of a propagation instance as flat arrays, and their neighbours.

A *node* is one candidate meeting ``(informer i, informee j)`` with ``j != 0``; the pair
``{i, j}`` gives two nodes (``(i, j)`` and ``(j, i)``, one per direction) at the same point
``u_ij = u_ji``.  The bounds work on these arrays rather than on the ``(n, n)`` tables
because at n = 500 there are 250,000 nodes and only a few of them are near each other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from orderbench.solvers.propagation.common import MeetingArrays

#: Stand-in for "no such arc": larger than any path, small enough that sums stay finite.
NO_ARC = 1e300
#: k-d tree distances may differ from ``math.hypot`` in the last bits; distances used as
#: lower values are scaled by ``1 - DIST_ROUND_DOWN`` so that they never exceed it.
DIST_ROUND_DOWN = 1e-12


@dataclass(frozen=True)
class CandidateNodes:
    """Every candidate meeting as one node.

    Attributes
    ----------
    informer, informee : ndarray of int64, shape (m,)
    xy : ndarray of float64, shape (m, 2)
        The meeting point ``u_ij`` of each node.
    n : int
        Number of agents.
    """

    informer: NDArray[np.int64]
    informee: NDArray[np.int64]
    xy: NDArray[np.float64]
    n: int

    @property
    def size(self) -> int:
        return int(self.informer.shape[0])

    @classmethod
    def from_arrays(cls, arrays: MeetingArrays) -> CandidateNodes:
        i, j = np.nonzero(arrays.can_meet)
        keep = j != 0
        i = np.ascontiguousarray(i[keep], dtype=np.int64)
        j = np.ascontiguousarray(j[keep], dtype=np.int64)
        xy = np.ascontiguousarray(arrays.points[i, j], dtype=np.float64)
        return cls(i, j, xy, arrays.n)


@dataclass(frozen=True)
class InNeighbours:
    """For each node q the nearest nodes that may precede it, and a floor for the others.

    ``nodes[q, :]`` (padded with -1) are the closest nodes p that can be the meeting just
    before q in some solution as far as a pairwise test can tell (another informee, and
    another pair than q's); ``dist[q, t]`` is ``||u_p - u_q||``.  Every other such node is
    at least ``floor[q]`` away from q (``NO_ARC`` when there is no other).
    """

    nodes: NDArray[np.int64]
    dist: NDArray[np.float64]
    floor: NDArray[np.float64]


@numba.njit(cache=True)
def _filter(informer, informee, idx, dist, k, exhaustive, nodes, out_dist,
            floor):  # pragma: no cover - numba
    m, kq = idx.shape
    for q in range(m):
        c = 0
        last = dist[q, kq - 1]
        floor[q] = NO_ARC if exhaustive else last
        for t in range(kq):
            p = idx[q, t]
            if p >= m:  # cKDTree pads with m when fewer points exist
                break
            same_pair = (informer[p] == informee[q] and informee[p] == informer[q])
            if p == q or informee[p] == informee[q] or same_pair:
                continue
            if c == k:
                # The (k+1)-th admissible node: every admissible node left out is this far.
                floor[q] = min(floor[q], dist[q, t])
                break
            nodes[q, c] = p
            out_dist[q, c] = dist[q, t]
            c += 1


def in_neighbours(cand: CandidateNodes, k: int) -> InNeighbours:
    """The ``k`` nearest admissible predecessors of every node (see :class:`InNeighbours`).

    The floor is the distance of the first admissible node not kept, or of the farthest
    node queried: a node farther than everything queried is at least that far.
    """
    m = cand.size
    kq = min(m, 2 * k + 4)
    nodes = np.full((m, k), -1, dtype=np.int64)
    dist = np.zeros((m, k))
    floor = np.zeros(m)
    if m == 0:
        return InNeighbours(nodes, dist, floor)
    d, idx = cKDTree(cand.xy).query(cand.xy, k=kq)
    d = np.ascontiguousarray(np.reshape(d, (m, kq)) * (1.0 - DIST_ROUND_DOWN), dtype=np.float64)
    idx = np.ascontiguousarray(np.reshape(idx, (m, kq)), dtype=np.int64)
    _filter(cand.informer, cand.informee, idx, d, k, kq == m, nodes, dist, floor)
    return InNeighbours(nodes, dist, floor)
