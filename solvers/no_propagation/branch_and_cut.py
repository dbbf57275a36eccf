"""``branch-and-cut``: exact problem A by a root LP with pricing and SCIP's tree with separation."""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from orderbench.problems import NoPropagationProblem
from orderbench.progress import Progress
from orderbench.solution import Solution, SolverResult
from orderbench.solver_api import SolverTags
from orderbench.solvers.kit.anytime import AnytimeReporter
from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.no_propagation.base import NO_PROPAGATION, TspCoreSolver, result_from_path
from orderbench.solvers.tsp.branch_and_cut import solve_tsp_branch_and_cut
from orderbench.solvers.tsp.tours import TspResult


def _solution_of_path(order: tuple[int, ...]) -> Solution:
    """The Solution of an open path from agent 0 (its first node)."""
    return Solution.from_order(order[1:])


class BranchAndCutSolver(TspCoreSolver):
    """Proves optimality by branch-and-cut (subtour and blossom cuts at every tree node).

    See :mod:`orderbench.solvers.tsp.branch_and_cut` for the algorithm.  On timeout the best
    tour found is returned as ``feasible`` with a valid lower bound; ``stats`` carries the
    root bound and gap, the tree's node count and the cuts by family.

    Parameters
    ----------
    heuristic_time_s : float, optional
        Time for the first incumbent (default 0.2 s + 10 ms per agent, or 5 % of the
        limit up to 30 s * (n / 1000) ** 2 when that is more, at most 15 % of the limit).
    use_combs : bool
        Separate comb inequalities at the root and in the tree (default True).

    Anytime (docs/spec.md §10): the warm-start path and every better tour of the tree are
    reported as incumbents, the root's bound and each improved global dual bound of the
    tree as bounds; the returned path is reported last.
    """

    name = "branch-and-cut"
    # 2: reduced-cost fixing in the tree, compiled tooth growing, LKH's larger warm-start share.
    # 3: combs from the inner-ones shrinking level and path-closed handles; warm start of
    # at least 5 % of the limit.
    version = "3"
    tags = SolverTags(problems=NO_PROPAGATION, exact=True, deterministic=False, anytime=True,
                      returns_bound=True)

    def __init__(self, heuristic_time_s: float | None = None, use_combs: bool = True) -> None:
        self.heuristic_time_s = heuristic_time_s
        self.use_combs = use_combs

    def _solve(self, problem: NoPropagationProblem, *, time_limit_s: float, seed: int,
               progress: Progress) -> SolverResult:
        t_start = time.perf_counter()
        reporter = AnytimeReporter(progress, _solution_of_path)
        dist = np.asarray(problem.distance_matrix)
        # The distance matrix counts against the limit (0.1-0.3 s at n = 1000 on the
        # loaded machine, where a 5-s solve came back 6 % late).
        remaining_s = max(0.0, time_limit_s - (time.perf_counter() - t_start))
        res = self.solve_matrix(dist, 0, time_limit_s=remaining_s, seed=seed,
                                reporter=reporter)
        return result_from_path(res)

    def solve_matrix(self, dist: NDArray[np.float64], start: int | None, *,
                     time_limit_s: float, seed: int,
                     reporter: AnytimeReporter | None = None) -> TspResult:
        if self.heuristic_time_s is not None and not self.heuristic_time_s >= 0:
            raise ValueError(f"heuristic_time_s must be >= 0, got {self.heuristic_time_s}")
        if not isinstance(self.use_combs, bool):
            raise ValueError(f"use_combs must be true or false, got {self.use_combs!r}")
        return solve_tsp_branch_and_cut(
            dist, start, time_limit_s=time_limit_s, rng=rng_from_seed(seed),
            heuristic_time_s=self.heuristic_time_s, use_combs=self.use_combs,
            on_order=None if reporter is None else reporter.improved,
            on_bound=None if reporter is None else reporter.bound)
