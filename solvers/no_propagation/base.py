"""The shared adapter from problem A to the TSP core."""

from __future__ import annotations

from abc import abstractmethod

import numpy as np
from numpy.typing import NDArray

from orderbench.problems import NoPropagationProblem, ProblemKind
from orderbench.solution import Solution, SolverResult, Status
from orderbench.solver_api import BaseSolver
from orderbench.solvers.tsp.tours import TspResult

NO_PROPAGATION = frozenset({str(ProblemKind.NO_PROPAGATION)})


class TspCoreSolver(BaseSolver):
    """A problem A solver that delegates to a TSP-core function.

    Subclasses implement :meth:`solve_matrix`; :meth:`_solve` runs it on the problem's
    distance matrix as an open path from agent 0.
    """

    @abstractmethod
    def solve_matrix(self, dist: NDArray[np.float64], start: int | None, *,
                     time_limit_s: float, seed: int) -> TspResult:
        """Solve the open path from ``start`` (closed tour for ``start=None``) on ``dist``."""

    def _solve(self, problem: NoPropagationProblem, *, time_limit_s: float,
               seed: int) -> SolverResult:
        res = self.solve_matrix(np.asarray(problem.distance_matrix), 0,
                                time_limit_s=time_limit_s, seed=seed)
        return result_from_path(res)


def result_from_path(res: TspResult) -> SolverResult:
    """The SolverResult of an open path from agent 0 (``res.order[0] == 0``)."""
    if res.order[0] != 0:
        raise ValueError(f"the path must start at agent 0, got {res.order[:3]}...")
    status = Status.OPTIMAL if res.optimal else Status.FEASIBLE
    return SolverResult(status, Solution.from_order(res.order[1:]), bound=res.lower_bound,
                        objective=res.length, stats=dict(res.stats))
