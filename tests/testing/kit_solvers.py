"""Small solvers that keep or break one part of the contract, for the kit's own tests."""

from __future__ import annotations

import time

from orderbench.brute_force import brute_force
from orderbench.problems import Problem
from orderbench.solution import Solution, SolverResult, Status
from orderbench.solver_api import BaseSolver, SolverTags


class Exhaustive(BaseSolver):
    """Exact by enumeration (wraps orderbench.brute_force), with its optimum as bound."""

    name = "test-exhaustive"
    tags = SolverTags(problems=frozenset({"no-propagation", "propagation"}), exact=True,
                      returns_bound=True, max_n=6)

    def __init__(self, note: str = "") -> None:
        self.note = note

    def _solve(self, problem: Problem, *, time_limit_s: float, seed: int) -> SolverResult:
        opt = brute_force(problem.instance, problem.kind)
        assert opt.solution is not None and opt.cost is not None
        return SolverResult(Status.OPTIMAL, opt.solution, bound=opt.cost, objective=opt.cost)


class WrongExact(Exhaustive):
    """Claims optimality, but from n = 5 on swaps the last two meetings of agent 0."""

    name = "test-wrong-exact"
    tags = SolverTags(problems=frozenset({"no-propagation"}), exact=True, max_n=6)

    def _solve(self, problem: Problem, *, time_limit_s: float, seed: int) -> SolverResult:
        result = super()._solve(problem, time_limit_s=time_limit_s, seed=seed)
        order = result.solution.informees
        if len(order) >= 4:
            order[-1], order[-2] = order[-2], order[-1]
        return SolverResult(Status.OPTIMAL, Solution.from_order(order))


class BoastfulHeuristic(WrongExact):
    """The same wrong answers, tagged as a heuristic (that still claims optimality)."""

    name = "test-boastful"
    tags = SolverTags(problems=frozenset({"no-propagation"}), exact=False, max_n=6)


class ReturnsDict(BaseSolver):
    """``solve`` returns a plain dict instead of a SolverResult."""

    name = "test-returns-dict"
    tags = SolverTags(problems=frozenset({"no-propagation"}), exact=False)

    def _solve(self, problem: Problem, *, time_limit_s: float, seed: int) -> SolverResult:
        return {"status": "feasible", "meetings": [[0, j] for j in range(1, problem.n)]}  # type: ignore[return-value]


class NeedsMissingPackage(Exhaustive):
    """Declares an optional dependency that is not installed."""

    name = "test-needs-missing"
    tags = SolverTags(problems=frozenset({"no-propagation"}), exact=True, max_n=6,
                      optional_dependencies=("orderbench_no_such_package",))


class Sleeper(BaseSolver):
    """Ignores its time limit: sleeps ``sleep_s`` on instances with more than 5 agents."""

    name = "test-sleeper"
    tags = SolverTags(problems=frozenset({"no-propagation"}), exact=False, anytime=True)

    def __init__(self, sleep_s: float = 3.0) -> None:
        self.sleep_s = sleep_s

    def _solve(self, problem: Problem, *, time_limit_s: float, seed: int) -> SolverResult:
        if problem.n > 5:
            time.sleep(self.sleep_s)
        return SolverResult(Status.FEASIBLE, Solution.from_order(range(1, problem.n)))


class NanBound(Exhaustive):
    """Optimal answers with a NaN "bound"."""

    name = "test-nan-bound"

    def _solve(self, problem: Problem, *, time_limit_s: float, seed: int) -> SolverResult:
        result = super()._solve(problem, time_limit_s=time_limit_s, seed=seed)
        return SolverResult(Status.FEASIBLE, result.solution, bound=float("nan"))


class PlainProtocolSolver:
    """Follows the Solver protocol without BaseSolver: agents in index order (problem A)."""

    name = "test-plain"
    tags = SolverTags(problems=frozenset({"no-propagation"}), exact=False)

    def __init__(self, reverse: bool = False) -> None:
        self.reverse = reverse

    def get_params(self) -> dict[str, object]:
        return {"reverse": self.reverse}

    def solve(self, problem: Problem, *, time_limit_s: float, seed: int) -> SolverResult:
        if not problem.is_feasible():
            return SolverResult(Status.INFEASIBLE, message=problem.infeasibility_reason() or "")
        order = range(problem.n - 1, 0, -1) if self.reverse else range(1, problem.n)
        return SolverResult(Status.FEASIBLE, Solution.from_order(order))


class ExitsCleanly(BaseSolver):
    """Calls sys.exit(0) from solve(): in-process, the checker printed nothing and exited 0."""

    name = "exits-cleanly"
    tags = SolverTags(problems=("no-propagation",), exact=False)

    def _solve(self, problem, *, time_limit_s, seed):
        import sys

        sys.exit(0)


class HardExit(BaseSolver):
    """Calls os._exit(1) from solve()."""

    name = "hard-exit"
    tags = SolverTags(problems=("no-propagation",), exact=False)

    def _solve(self, problem, *, time_limit_s, seed):
        import os

        os._exit(1)


class Segfaults(BaseSolver):
    """Crashes the interpreter."""

    name = "segfaults"
    tags = SolverTags(problems=("no-propagation",), exact=False)

    def _solve(self, problem, *, time_limit_s, seed):
        import ctypes

        ctypes.string_at(0)


class HangsForever(BaseSolver):
    """Ignores its time limit."""

    name = "hangs-forever"
    tags = SolverTags(problems=("no-propagation",), exact=False)

    def _solve(self, problem, *, time_limit_s, seed):
        import time

        time.sleep(3600)


class EatsMemory(BaseSolver):
    """Allocates until the cap stops it."""

    name = "eats-memory"
    tags = SolverTags(problems=("no-propagation",), exact=False)

    def _solve(self, problem, *, time_limit_s, seed):
        import numpy as np

        hoard = []
        while True:
            hoard.append(np.empty(32 * 2**20))  # address space: the cap is hit at once
