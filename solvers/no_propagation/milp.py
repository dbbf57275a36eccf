"""``milp``: exact problem A by cutting planes and MILP branching (PuLP; CBC or HiGHS)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from orderbench.solver_api import SolverTags
from orderbench.solvers.no_propagation.base import NO_PROPAGATION, TspCoreSolver, rng_from_seed
from orderbench.solvers.tsp.milp import BACKENDS, highs_available, solve_tsp_milp
from orderbench.solvers.tsp.tours import TspResult


class MilpSolver(TspCoreSolver):
    """Proves optimality by LP cutting planes, reduced-cost fixing and MILP branching.

    See :mod:`orderbench.solvers.tsp.milp` for the algorithm.  On timeout the best tour found is
    returned as ``feasible`` with the proven lower bound.

    Parameters
    ----------
    backend : {"cbc", "highs", "auto"}
        MILP solver behind PuLP.  ``"cbc"`` (bundled with PuLP) is the default: on the
        uniform family it measured faster than HiGHS on the small sparse MILPs this
        algorithm leaves over; ``"auto"`` takes HiGHS when ``highspy`` is installed.
    heuristic_time_s : float, optional
        Time for the first incumbent (default 0.2 s + 4 ms per agent, at most 15 % of
        the limit).
    """

    name = "milp"
    tags = SolverTags(problems=NO_PROPAGATION, exact=True, deterministic=False, anytime=True,
                      returns_bound=True, optional_dependencies=("highspy",))

    def __init__(self, backend: str = "cbc", heuristic_time_s: float | None = None) -> None:
        self.backend = backend
        self.heuristic_time_s = heuristic_time_s

    def _backend(self) -> str:
        if self.backend == "auto":
            return "highs" if highs_available() else "cbc"
        if self.backend not in BACKENDS:
            raise ValueError(f"backend must be auto, cbc or highs, got {self.backend!r}")
        return self.backend

    def solve_matrix(self, dist: NDArray[np.float64], start: int | None, *,
                     time_limit_s: float, seed: int) -> TspResult:
        return solve_tsp_milp(dist, start, time_limit_s=time_limit_s, rng=rng_from_seed(seed),
                              backend=self._backend(), heuristic_time_s=self.heuristic_time_s)
