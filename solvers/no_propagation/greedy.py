"""``greedy`` (nearest neighbour) and ``cheapest-insertion``: construction heuristics."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from orderbench.solver_api import SolverTags
from orderbench.solvers.no_propagation.base import NO_PROPAGATION, TspCoreSolver
from orderbench.solvers.tsp.construct import cheapest_insertion, nearest_neighbour
from orderbench.solvers.tsp.tours import TspResult


class NearestNeighbourSolver(TspCoreSolver):
    """Agent 0 always goes on to the nearest meeting point not yet visited (milliseconds)."""

    name = "greedy"
    tags = SolverTags(problems=NO_PROPAGATION, exact=False, deterministic=True)

    def __init__(self) -> None:
        pass

    def solve_matrix(self, dist: NDArray[np.float64], start: int | None, *,
                     time_limit_s: float, seed: int) -> TspResult:
        return nearest_neighbour(dist, start)


class CheapestInsertionSolver(TspCoreSolver):
    """Grow the path by the meeting point whose insertion lengthens it least."""

    name = "cheapest-insertion"
    tags = SolverTags(problems=NO_PROPAGATION, exact=False, deterministic=True)

    def __init__(self) -> None:
        pass

    def solve_matrix(self, dist: NDArray[np.float64], start: int | None, *,
                     time_limit_s: float, seed: int) -> TspResult:
        return cheapest_insertion(dist, start)
