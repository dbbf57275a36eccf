"""Exhaustive enumeration of every solution: the ground truth for small instances.

Deliberately naive (no bounds, no dynamic programming) so that it shares no cleverness
with the solvers it checks.  Problem A enumerates the ``(n-1)!`` orders; problem B the
``((n-1)!)^2`` (order, informer) sequences of docs/spec.md §3.  Use for n <= 7.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from orderbench.instance import Instance
from orderbench.problems import ProblemKind, make_problem
from orderbench.solution import Solution

#: Above this n the enumeration takes minutes (problem B at n = 8 has 25 million sequences).
MAX_BRUTE_FORCE_N = 7


@dataclass(frozen=True)
class BruteForceOptimum:
    """The optimal cost and one optimal solution, or ``feasible=False``."""

    feasible: bool
    cost: float | None
    solution: Solution | None
    sequences_enumerated: int


def brute_force(instance: Instance, problem: str | ProblemKind) -> BruteForceOptimum:
    """Optimum of a problem by enumerating every valid solution.

    Raises
    ------
    ValueError
        If ``instance.n`` exceeds :data:`MAX_BRUTE_FORCE_N`.
    """
    kind = ProblemKind(problem)
    n = instance.n
    if n > MAX_BRUTE_FORCE_N:
        raise ValueError(f"brute force is for n <= {MAX_BRUTE_FORCE_N}, got n = {n}")
    if not make_problem(instance, kind).is_feasible():
        return BruteForceOptimum(False, None, None, 0)
    if n == 1:
        return BruteForceOptimum(True, 0.0, Solution(()), 1)
    pts = instance.meeting_points
    meet = instance.can_meet
    best_cost = math.inf
    best: tuple[tuple[int, int], ...] | None = None
    count = 0
    for order in itertools.permutations(range(1, n)):
        if kind is ProblemKind.NO_PROPAGATION:
            choices: list[list[int]] = [[0]] * (n - 1)
        else:
            choices = [[0, *order[:k]] for k in range(n - 1)]
        for informers in itertools.product(*choices):
            if not all(meet[i, j] for i, j in zip(informers, order)):
                continue
            count += 1
            prev = np.zeros(2)
            legs = []
            for i, j in zip(informers, order):
                u = pts[i, j]
                legs.append(math.hypot(u[0] - prev[0], u[1] - prev[1]))
                prev = u
            cost = math.fsum(legs)
            if cost < best_cost:
                best_cost, best = cost, tuple(zip(informers, order))
    assert best is not None
    return BruteForceOptimum(True, best_cost, Solution(best), count)
