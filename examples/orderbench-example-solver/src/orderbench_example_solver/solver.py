"""Randomised nearest neighbour with restarts, for both ordering problems.

Restart 0 is the plain nearest-neighbour rule: from the current input ``u``, go to the
closest meeting point that informs somebody new.  Every later restart picks uniformly
among the ``candidates`` closest such points instead, with a ``numpy.random.Generator``
made from the seed, and the cheapest sequence found is returned.  The search stops after
``restarts`` restarts or when the time limit is near, whichever comes first, so it is an
anytime heuristic; with the restarts finished in time, the same seed gives the same answer.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from orderbench.problems import Problem, ProblemKind
from orderbench.solution import Solution, SolverResult, Status
from orderbench.solver_api import BaseSolver, SolverTags

#: Fraction of the time limit after which no new restart begins (one restart must still
#: fit into what is left).
_TIME_SHARE = 0.8


class RandomRestartNearestNeighbour(BaseSolver):
    """Nearest neighbour, then randomised restarts among the nearest candidates.

    Parameters
    ----------
    restarts : int
        Number of constructions (the first is the deterministic nearest neighbour).
    candidates : int
        How many of the nearest meeting points a randomised step chooses among.
    """

    name = "example-nn"
    tags = SolverTags(problems=frozenset({"no-propagation", "propagation"}), exact=False,
                      deterministic=True, anytime=True)
    version = "1"

    def __init__(self, restarts: int = 16, candidates: int = 2) -> None:
        # Only store the options: validation happens in solve(), so get_params, clone
        # and pickling work for any value a user passes.
        self.restarts = restarts
        self.candidates = candidates

    def _solve(self, problem: Problem, *, time_limit_s: float, seed: int) -> SolverResult:
        if int(self.restarts) < 1 or int(self.candidates) < 1:
            raise ValueError(f"restarts and candidates must be >= 1, got {self.restarts}, "
                             f"{self.candidates}")
        deadline = time.perf_counter() + _TIME_SHARE * time_limit_s
        rng = np.random.default_rng(seed)
        points, allowed = _candidate_points(problem)
        best: list[tuple[int, int]] | None = None
        best_cost = math.inf
        done = 0
        for restart in range(int(self.restarts)):
            if restart > 0 and time.perf_counter() > deadline:
                break
            width = 1 if restart == 0 else int(self.candidates)
            meetings, cost = _construct(points, allowed, problem.kind, width, rng)
            done += 1
            if cost < best_cost:
                best, best_cost = meetings, cost
        assert best is not None
        return SolverResult(Status.FEASIBLE, Solution(tuple(best)), objective=best_cost,
                            stats={"restarts": done})


def _candidate_points(problem: Problem) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Meeting points ``u_ij`` (n, n, 2) and which (informer, informee) pairs may be used."""
    inst = problem.instance
    allowed = np.array(inst.can_meet)
    if problem.kind is ProblemKind.NO_PROPAGATION:
        allowed[1:, :] = False  # only agent 0 informs
    allowed[:, 0] = False  # agent 0 is informed from the start
    return inst.meeting_points, allowed


def _construct(points: NDArray[np.float64], allowed: NDArray[np.bool_], kind: ProblemKind,
               width: int, rng: np.random.Generator) -> tuple[list[tuple[int, int]], float]:
    """One greedy construction; ``width`` = 1 is deterministic nearest neighbour."""
    n = allowed.shape[0]
    informed = np.zeros(n, dtype=bool)
    informed[0] = True
    here = np.zeros(2)
    meetings: list[tuple[int, int]] = []
    cost = 0.0
    for _ in range(n - 1):
        usable = allowed & informed[:, None] & ~informed[None, :]
        informers, informees = np.nonzero(usable)
        # Feasibility (checked by BaseSolver.solve) guarantees a usable pair at every step.
        targets = points[informers, informees]
        dist = np.hypot(targets[:, 0] - here[0], targets[:, 1] - here[1])
        k = min(width, dist.size)
        nearest = np.argpartition(dist, k - 1)[:k] if k < dist.size else np.arange(dist.size)
        # Sort the shortlist so the choice does not depend on argpartition's internal order.
        nearest = nearest[np.lexsort((informees[nearest], informers[nearest], dist[nearest]))]
        pick = nearest[0] if k == 1 else nearest[rng.integers(k)]
        i, j = int(informers[pick]), int(informees[pick])
        meetings.append((i, j))
        cost += float(dist[pick])
        here = targets[pick]
        informed[j] = True
    return meetings, cost
