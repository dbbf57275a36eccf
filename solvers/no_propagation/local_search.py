"""``local-search``: chained Lin-Kernighan + Or-opt on alpha-nearness candidates (numba)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from orderbench.problems import NoPropagationProblem
from orderbench.progress import Progress
from orderbench.solution import Solution, SolverResult
from orderbench.solver_api import SolverTags
from orderbench.solvers.kit import options
from orderbench.solvers.kit.anytime import AnytimeReporter
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.no_propagation.base import NO_PROPAGATION, TspCoreSolver, result_from_path
from orderbench.solvers.tsp.local_search import CONSTRUCTIONS, iterated_local_search
from orderbench.solvers.tsp.tours import TspResult


class LocalSearchSolver(TspCoreSolver):
    """Iterated local search (see :mod:`orderbench.solvers.tsp.local_search`), anytime.

    Anytime (docs/spec.md §10): the best path after the first descent and each improved
    one after a chunk of kicks (about 10 ms) is reported as an incumbent, rate-limited so
    that reporting takes at most about 1 % of the run; the stopping rules are checked
    after every chunk (iterations = kicks).  Below 8 agents the path is Held-Karp's
    optimum and the search stops at once (``stop_reason = "exhausted"``).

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
    construction : str
        The starting tour: ``"auto"`` (default: nearest neighbour for the open path,
        greedy edge for closed tours), ``"greedy"`` or ``"nearest-neighbour"``.
    """

    name = "local-search"
    tags = SolverTags(problems=NO_PROPAGATION, exact=False, deterministic=False, anytime=True)

    version = "5"

    def __init__(self, neighbours: int = 6, max_kicks: int | None = None, max_depth: int = 10,
                 candidates: str = "alpha", construction: str = "auto") -> None:
        self.neighbours = neighbours
        self.max_kicks = max_kicks
        self.max_depth = max_depth
        self.candidates = candidates
        self.construction = construction

    def _solve(self, problem: NoPropagationProblem, *, time_limit_s: float, seed: int,
               progress: Progress | None = None) -> SolverResult:
        reporter = AnytimeReporter(progress, _solution_of_path)
        # The clock starts now: building the distance matrix (about 0.1 CPU s at n = 1000,
        # a quarter of a second on a loaded machine) comes out of the limit.
        deadline = Deadline(time_limit_s)
        dist = np.asarray(problem.distance_matrix)
        res = self.solve_matrix(dist, 0, time_limit_s=max(deadline.remaining_s(), 1e-3),
                                seed=seed, reporter=reporter)
        return result_from_path(res)

    def solve_matrix(self, dist: NDArray[np.float64], start: int | None, *,
                     time_limit_s: float, seed: int,
                     reporter: AnytimeReporter | None = None) -> TspResult:
        neighbours = options.integer(self.name, "neighbours", self.neighbours, minimum=1)
        max_depth = options.integer(self.name, "max_depth", self.max_depth, minimum=1)
        max_kicks = options.optional_integer(self.name, "max_kicks", self.max_kicks, minimum=0)
        # Keep a little time for the caller's conversion and verification.
        budget = max(time_limit_s - min(0.02, 0.05 * time_limit_s), 1e-3)
        return iterated_local_search(dist, start, time_limit_s=budget,
                                     rng=rng_from_seed(seed), max_kicks=max_kicks,
                                     neighbours=neighbours, max_depth=max_depth,
                                     reporter=reporter,
                                     candidates=options.choice(self.name, "candidates", self.candidates,
                                                               ("alpha", "nearest")),
                                     construction=options.choice(self.name, "construction",
                                                                 self.construction, CONSTRUCTIONS))


def _solution_of_path(order: tuple[int, ...]) -> Solution:
    """The Solution of an open path from agent 0 (``order[0] == 0``)."""
    return Solution(tuple((0, j) for j in order[1:]))
