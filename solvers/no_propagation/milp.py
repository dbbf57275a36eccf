"""``milp``: exact problem A by cutting planes and MILP branching (PuLP; CBC or HiGHS)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from orderbench.solver_api import SolverTags
from orderbench.solvers.kit import options
from orderbench.solvers.kit.mip import resolve_backend
from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.no_propagation.base import NO_PROPAGATION, TspCoreSolver
from orderbench.solvers.tsp.milp import solve_tsp_milp
from orderbench.solvers.tsp.tours import TspResult


class MilpSolver(TspCoreSolver):
    """Proves optimality by LP cutting planes, reduced-cost fixing and MILP branching.

    See :mod:`orderbench.solvers.tsp.milp` for the algorithm.  On timeout the best tour found is
    returned as ``feasible`` with the proven lower bound.  The options ``backend``,
    ``threads`` and ``warm_start_time_s`` mean the same as for problem B's ``milp``.

    Parameters
    ----------
    backend : {"auto", "cbc", "highs"}
        MILP solver behind PuLP (:mod:`orderbench.solvers.kit.mip`).  ``"auto"`` (default)
        is CBC when installed (bundled with PuLP; on the uniform family it measured faster
        than HiGHS on the small sparse MILPs this algorithm leaves over), else HiGHS.
    threads : int
        MILP backend threads (default 1).
    warm_start_time_s : float, optional
        Time for the first incumbent, the warm start (default 0.2 s + 4 ms per agent, at
        most 15 % of the limit).
    """

    name = "milp"
    tags = SolverTags(problems=NO_PROPAGATION, exact=True, deterministic=False, anytime=True,
                      returns_bound=True, optional_dependencies=("highspy",))

    def __init__(self, backend: str = "auto", threads: int = 1,
                 warm_start_time_s: float | None = None) -> None:
        self.backend = backend
        self.threads = threads
        self.warm_start_time_s = warm_start_time_s

    def solve_matrix(self, dist: NDArray[np.float64], start: int | None, *,
                     time_limit_s: float, seed: int) -> TspResult:
        backend = resolve_backend(self.backend, solver=self.name)
        threads = options.integer(self.name, "threads", self.threads, minimum=1)
        warm_s = options.optional_number(self.name, "warm_start_time_s", self.warm_start_time_s,
                                         minimum=0.0, minimum_exclusive=True)
        return solve_tsp_milp(dist, start, time_limit_s=time_limit_s, rng=rng_from_seed(seed),
                              backend=backend, warm_start_time_s=warm_s, threads=threads)
