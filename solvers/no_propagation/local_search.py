"""``local-search``: chained Lin-Kernighan + Or-opt on alpha-nearness candidates (numba)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from orderbench.solver_api import SolverTags
from orderbench.solvers.kit import options
from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.no_propagation.base import NO_PROPAGATION, TspCoreSolver
from orderbench.solvers.tsp.local_search import iterated_local_search
from orderbench.solvers.tsp.tours import TspResult


class LocalSearchSolver(TspCoreSolver):
    """Iterated local search (see :mod:`orderbench.solvers.tsp.local_search`), anytime.

    Parameters
    ----------
    neighbours : int
        Length of the candidate lists (default 6 alpha-nearest).
    max_depth : int
        Longest Lin-Kernighan chain (default 10; 1 gives 2-opt + Or-opt).
    candidates : str
        ``"alpha"`` (default) or ``"nearest"``.
    max_kicks : int, optional
        Stop after this many kicks (>= 0); with it the result depends only on the seed,
        not on the machine's speed (the time limit still applies).  Same option, same
        meaning, as problem B's ``local-search``.
    """

    name = "local-search"
    tags = SolverTags(problems=NO_PROPAGATION, exact=False, deterministic=False, anytime=True)

    version = "2"

    def __init__(self, neighbours: int = 6, max_kicks: int | None = None, max_depth: int = 10,
                 candidates: str = "alpha") -> None:
        self.neighbours = neighbours
        self.max_kicks = max_kicks
        self.max_depth = max_depth
        self.candidates = candidates

    def solve_matrix(self, dist: NDArray[np.float64], start: int | None, *,
                     time_limit_s: float, seed: int) -> TspResult:
        neighbours = options.integer(self.name, "neighbours", self.neighbours, minimum=1)
        max_depth = options.integer(self.name, "max_depth", self.max_depth, minimum=1)
        max_kicks = options.optional_integer(self.name, "max_kicks", self.max_kicks, minimum=0)
        # Keep a little time for the caller's conversion and verification.
        budget = max(time_limit_s - min(0.02, 0.05 * time_limit_s), 1e-3)
        return iterated_local_search(dist, start, time_limit_s=budget,
                                     rng=rng_from_seed(seed), max_kicks=max_kicks,
                                     neighbours=neighbours, max_depth=max_depth,
                                     candidates=options.choice(self.name, "candidates", self.candidates,
                                                               ("alpha", "nearest")))
