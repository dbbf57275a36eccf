"""Problem B relaxed to a generalized TSP path: one cluster per informee.

Every candidate meeting ``(i, j)`` (``can_meet[i, j]``, ``j >= 1``) is a GTSP node at the
point ``u_ij`` and belongs to the cluster ``C_j`` of its informee.  A GTSP path starts at the
origin ``u = 0`` and visits exactly one node of every cluster; its length is the polyline
through the visited points.  Every valid meeting sequence of docs/spec.md §3 is such a path, so the
GTSP relaxes problem B by dropping one rule only: **the informer of a visited node need not
have been informed earlier**.  Hence the optimum of the GTSP over *all* candidate meetings
is a lower bound on opt(B); over a reduced candidate set (see :func:`build_reduction`) it
is not, and no engine here proves optimality, so the solver reports no bound.

The engines work on :class:`GtspReduction`: node 0 is the origin, nodes ``1..`` are the
candidate meetings; :meth:`GtspReduction.arc_lengths` gives the asymmetric arc lengths of
an open path (arcs back to the origin cost nothing).  Engines that need integers scale them
with :func:`orderbench.solvers.kit.integer_costs.scale_to_integers`, whose stated bound holds
for every path (half a unit per arc: at most ``(n - 1) / (2 * scale)`` in length units).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from orderbench.solvers.propagation.common import MeetingArrays, Sequence


@dataclass(frozen=True)
class GtspReduction:
    """Candidate meetings of a propagation instance as GTSP clusters.

    Attributes
    ----------
    informers, informees : ndarray of int64, shape (m,)
        The meeting ``(informers[q], informees[q])`` is GTSP node ``q + 1``.
    points : ndarray, shape (m + 1, 2)
        Node coordinates; row 0 is the origin.
    """

    informers: NDArray[np.int64]
    informees: NDArray[np.int64]
    points: NDArray[np.float64]

    @property
    def num_nodes(self) -> int:
        """Nodes including the origin."""
        return int(self.points.shape[0])

    def clusters(self) -> list[NDArray[np.int64]]:
        """Node numbers of each informee's cluster, in informee order (``C_1 .. C_{n-1}``)."""
        out = []
        for j in np.unique(self.informees).tolist():
            out.append(np.flatnonzero(self.informees == j).astype(np.int64) + 1)
        return out

    def arc_lengths(self) -> NDArray[np.float64]:
        """Euclidean arc lengths of the open path: ``D[a, b] = |p_a - p_b|``, ``D[a, 0] = 0``."""
        p = self.points
        dist = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
        dist[:, 0] = 0.0
        return dist

    def nodes_of(self, informers: NDArray[np.int64], informees: NDArray[np.int64]) -> list[int]:
        """GTSP nodes of the meetings ``(informers[k], informees[k])``.

        Raises
        ------
        KeyError
            If a meeting is not a candidate of the reduction.
        """
        n = int(max(self.informers.max(), self.informees.max())) + 1
        table = np.full((n, n), -1, dtype=np.int64)
        table[self.informers, self.informees] = np.arange(1, self.num_nodes)
        out = []
        for i, j in zip(np.asarray(informers).tolist(), np.asarray(informees).tolist()):
            node = int(table[i, j]) if i < n and j < n else -1
            if node < 0:
                raise KeyError((i, j))
            out.append(node)
        return out

    def path_of(self, seq: Sequence) -> list[int]:
        """Nodes (without the origin) of a meeting sequence whose meetings are all candidates."""
        return self.nodes_of(seq.informers, seq.order)

    def informee_order(self, path: list[int]) -> NDArray[np.int64]:
        """The informee order of a GTSP path (node numbers, origin left out).

        A path that visits a cluster twice (an engine's infeasible answer) keeps the first
        visit; clusters it misses are appended, so the result is always a permutation.
        """
        seen: set[int] = set()
        order: list[int] = []
        for node in path:
            if node == 0:
                continue
            j = int(self.informees[node - 1])
            if j not in seen:
                seen.add(j)
                order.append(j)
        order.extend(j for j in np.unique(self.informees).tolist() if j not in seen)
        return np.array(order, dtype=np.int64)

    def path_length(self, path: list[int]) -> float:
        """Length of the open path ``origin -> path[0] -> ...``."""
        pts = self.points[[0, *path]]
        legs = np.diff(pts, axis=0)
        return math.fsum(np.hypot(legs[:, 0], legs[:, 1]).tolist())


@numba.njit(cache=True)
def _nearest_per_cluster(cluster, near, per_cluster):  # pragma: no cover - numba
    """Mask of the ``per_cluster`` nearest members of every cluster (contiguous blocks of
    ``cluster``; ties go to the earlier member, i.e. the lower informer)."""
    m = cluster.shape[0]
    keep = np.zeros(m, dtype=np.bool_)
    lo = 0
    while lo < m:
        hi = lo
        while hi < m and cluster[hi] == cluster[lo]:
            hi += 1
        ranked = np.argsort(near[lo:hi], kind="mergesort")  # stable
        for r in range(min(per_cluster, hi - lo)):
            keep[lo + ranked[r]] = True
        lo = hi
    return keep


def build_reduction(arrays: MeetingArrays, incumbent: Sequence,
                    per_cluster: int | None) -> GtspReduction:
    """The GTSP clusters of ``arrays``, optionally reduced around an incumbent sequence.

    With ``per_cluster=None`` every candidate meeting is a node (the exact relaxation).
    Otherwise each cluster keeps the ``per_cluster`` informers whose meeting points lie
    nearest to the incumbent's meeting points (ties to the lower informer), plus the
    incumbent's own informer, so that the incumbent stays a path of the reduced GTSP.  The
    nearest incumbent point of every candidate comes from one k-d tree query (O(n^2 log n);
    the former pairwise scan took 11 s at n = 500).
    """
    n = arrays.n
    # Candidate meetings cluster by cluster, informers ascending within a cluster.
    jj, ii = np.nonzero(arrays.can_meet[:, 1:].T)
    jj = jj.astype(np.int64) + 1
    ii = ii.astype(np.int64)
    if per_cluster is not None:
        anchors = arrays.points[incumbent.informers, incumbent.order]
        # Distance of every candidate to the nearest meeting point of the incumbent.
        near, _ = cKDTree(anchors).query(arrays.points[ii, jj])
        chosen = np.full(n, -1, dtype=np.int64)
        chosen[incumbent.order] = incumbent.informers
        keep = _nearest_per_cluster(jj, near, int(per_cluster)) | (ii == chosen[jj])
        ii, jj = ii[keep], jj[keep]
    points = np.vstack([np.zeros((1, 2)), arrays.points[ii, jj]])
    return GtspReduction(ii, jj, np.ascontiguousarray(points))
