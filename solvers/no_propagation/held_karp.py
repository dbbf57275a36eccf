"""``held-karp``: exact problem A by dynamic programming over subsets (n <= 16)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from orderbench.errors import InstanceTooLargeError
from orderbench.solver_api import SolverTags
from orderbench.solvers.no_propagation.base import NO_PROPAGATION, TspCoreSolver
from orderbench.solvers.tsp.held_karp import MAX_HELD_KARP_N, held_karp
from orderbench.solvers.tsp.tours import TspResult


class HeldKarpSolver(TspCoreSolver):
    """Held-Karp dynamic programming: the cross-check of the other solvers.

    Ignores the time limit (at n = 16 it takes well under a second) and refuses larger
    instances with :class:`~orderbench.errors.InstanceTooLargeError`.
    """

    name = "held-karp"
    tags = SolverTags(problems=NO_PROPAGATION, exact=True, deterministic=True,
                      returns_bound=True, max_n=MAX_HELD_KARP_N)

    def __init__(self) -> None:
        pass

    def solve_matrix(self, dist: NDArray[np.float64], start: int | None, *,
                     time_limit_s: float, seed: int) -> TspResult:
        if dist.shape[0] > MAX_HELD_KARP_N:
            raise InstanceTooLargeError(
                f"held-karp solves n <= {MAX_HELD_KARP_N}, got n = {dist.shape[0]}")
        return held_karp(dist, start)
