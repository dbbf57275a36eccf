"""A deliberately broken solver: what the conformance kit catches, and how it says so.

Run ``orderbench check-solver examples/broken_solver.py:BrokenSolver`` and read the table:
every bug below is one failed check with a reason naming the instance and what went wrong.
Do not copy this file; copy ``examples/orderbench-example-solver/`` instead.

The bugs, one per check:

- the constructor changes its option and sets another attribute
  (``constructor_stores_params``);
- ``solve`` is overridden instead of ``_solve``, so the cases :class:`BaseSolver` handles
  are lost: n = 2 crashes (``small_n``) and an infeasible instance gets a "solution"
  (``infeasible_instance``);
- it writes into ``instance.meta`` (``does_not_mutate_input``);
- it shuffles with the global, unseeded :mod:`random` module (``deterministic``);
- it claims to be exact and optimal, but is nearest neighbour (``matches_brute_force``);
- its "bound" at n = 3 is 1.5 times its cost (``bound_not_above_cost``);
- its stats hold a function, which neither pickles nor is JSON (``result_pickles``);
- on larger instances it sleeps past its time limit (``honours_time_limit``).
"""

from __future__ import annotations

import random
import time

import numpy as np

from orderbench.problems import Problem
from orderbench.solution import Solution, SolverResult, Status
from orderbench.solver_api import BaseSolver, SolverTags


class BrokenSolver(BaseSolver):
    """Nearest neighbour for the no-propagation problem, with one bug per check."""

    name = "broken"
    tags = SolverTags(problems=frozenset({"no-propagation"}), exact=True, deterministic=True,
                      returns_bound=True)

    def __init__(self, passes: int = 1) -> None:
        self.passes = passes + 1  # BUG: a constructor must store its options unchanged
        self._cache: dict[int, float] = {}  # BUG: ... and set nothing else

    def solve(self, problem: Problem, *, time_limit_s: float, seed: int) -> SolverResult:
        # BUG: overriding solve() skips BaseSolver's handling of infeasible instances.
        return self._solve(problem, time_limit_s=time_limit_s, seed=seed)

    def _solve(self, problem: Problem, *, time_limit_s: float, seed: int) -> SolverResult:
        n = problem.n
        if n == 2:
            raise IndexError("list index out of range")  # BUG: an off-by-one on tiny inputs
        problem.instance.meta["touched_by"] = self.name  # BUG: mutates the input
        if n > 20:
            time.sleep(3.0 * time_limit_s + 3.0)  # BUG: ignores the time limit
        dist = np.array(problem.distance_matrix)
        order: list[int] = []
        here = 0
        left = set(range(1, n))
        while left:
            here = min(left, key=lambda j: (dist[here, j], j))
            order.append(here)
            left.remove(here)
        if n >= 5:
            random.shuffle(order)  # BUG: the global, unseeded random module
        cost = float(sum(dist[a, b] for a, b in zip([0, *order], order)))
        bound = 1.5 * cost if n == 3 else None  # BUG: a "lower bound" above the cost
        return SolverResult(Status.OPTIMAL, Solution.from_order(order),  # BUG: not proven
                            bound=bound,
                            stats={"score": lambda: cost})  # BUG: not picklable, not JSON
