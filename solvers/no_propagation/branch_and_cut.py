"""``branch-and-cut``: exact problem A by a root LP with pricing and SCIP's tree with separation."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from orderbench.solver_api import SolverTags
from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.no_propagation.base import NO_PROPAGATION, TspCoreSolver
from orderbench.solvers.tsp.branch_and_cut import solve_tsp_branch_and_cut
from orderbench.solvers.tsp.tours import TspResult


class BranchAndCutSolver(TspCoreSolver):
    """Proves optimality by branch-and-cut (subtour and blossom cuts at every tree node).

    See :mod:`orderbench.solvers.tsp.branch_and_cut` for the algorithm.  On timeout the best
    tour found is returned as ``feasible`` with a valid lower bound; ``stats`` carries the
    root bound and gap, the tree's node count and the cuts by family.

    Parameters
    ----------
    heuristic_time_s : float, optional
        Time for the first incumbent (default 0.2 s + 10 ms per agent, at most 15 % of
        the limit).
    """

    name = "branch-and-cut"
    tags = SolverTags(problems=NO_PROPAGATION, exact=True, deterministic=False, anytime=True,
                      returns_bound=True)

    def __init__(self, heuristic_time_s: float | None = None) -> None:
        self.heuristic_time_s = heuristic_time_s

    def solve_matrix(self, dist: NDArray[np.float64], start: int | None, *,
                     time_limit_s: float, seed: int) -> TspResult:
        if self.heuristic_time_s is not None and not self.heuristic_time_s >= 0:
            raise ValueError(f"heuristic_time_s must be >= 0, got {self.heuristic_time_s}")
        return solve_tsp_branch_and_cut(dist, start, time_limit_s=time_limit_s,
                                        rng=rng_from_seed(seed),
                                        heuristic_time_s=self.heuristic_time_s)
