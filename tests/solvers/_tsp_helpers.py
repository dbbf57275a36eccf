"""Random matrices and an independent enumeration for the TSP-core tests."""

from __future__ import annotations

import itertools
import math

import numpy as np


def euclidean(n: int, seed: int, scale: float = 1.0) -> np.ndarray:
    """Distances between n uniform points (times ``scale``)."""
    rng = np.random.default_rng(seed)
    p = rng.random((n, 2)) * scale
    return np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])


def enumerate_optimum(cost: np.ndarray, start: int | None) -> float:
    """Optimal path from ``start`` (tour for None) by trying every order (n <= 8)."""
    n = cost.shape[0]
    first = 0 if start is None else start
    rest = [v for v in range(n) if v != first]
    best = math.inf
    for perm in itertools.permutations(rest):
        order = (first, *perm)
        legs = [cost[a, b] for a, b in itertools.pairwise(order)]
        if start is None:
            legs.append(cost[order[-1], first])
        best = min(best, math.fsum(legs))
    return best
