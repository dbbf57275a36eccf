"""The farthest-cluster bound: the baseline every other relaxation must beat.

The input path starts at the origin and passes through some point ``u_ij`` of every
cluster ``C_j``; a path is at least as long as the straight line from its start to any
point on it, so ``cost >= max_j min_i ||u_ij||``.  It is the root value of the
admissible heuristic of :mod:`orderbench.solvers.propagation.exact_dp`.
"""

from __future__ import annotations

import numpy as np

from orderbench.solvers.propagation.common import MeetingArrays


def farthest_cluster_bound(arrays: MeetingArrays) -> float:
    """``max_j min_i ||u_ij||`` over the informees j = 1..n-1 (0 for n = 1)."""
    norms = np.hypot(arrays.points[..., 0], arrays.points[..., 1])
    norms = np.where(arrays.can_meet, norms, np.inf)
    reach = norms[:, 1:].min(axis=0)
    return float(reach.max()) if reach.size else 0.0
