"""``local-search``: iterated 2-opt + Or-opt with neighbour lists (numba)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from orderbench.solver_api import SolverTags
from orderbench.solvers.no_propagation.base import NO_PROPAGATION, TspCoreSolver, rng_from_seed
from orderbench.solvers.tsp.local_search import iterated_local_search
from orderbench.solvers.tsp.tours import TspResult


class LocalSearchSolver(TspCoreSolver):
    """Iterated local search (see :mod:`orderbench.solvers.tsp.local_search`), anytime.

    Parameters
    ----------
    neighbours : int
        Length of the neighbour lists (default 10).
    max_kicks : int, optional
        Stop after this many kicks; with it the result depends only on the seed, not on
        the machine's speed (the time limit still applies).
    """

    name = "local-search"
    tags = SolverTags(problems=NO_PROPAGATION, exact=False, deterministic=False, anytime=True)

    def __init__(self, neighbours: int = 10, max_kicks: int | None = None) -> None:
        self.neighbours = neighbours
        self.max_kicks = max_kicks

    def solve_matrix(self, dist: NDArray[np.float64], start: int | None, *,
                     time_limit_s: float, seed: int) -> TspResult:
        if self.neighbours < 1:
            raise ValueError(f"neighbours must be >= 1, got {self.neighbours}")
        # Keep a little time for the caller's conversion and verification.
        budget = max(time_limit_s - min(0.02, 0.05 * time_limit_s), 1e-3)
        return iterated_local_search(dist, start, time_limit_s=budget,
                                     rng=rng_from_seed(seed), max_kicks=self.max_kicks,
                                     neighbours=self.neighbours)
