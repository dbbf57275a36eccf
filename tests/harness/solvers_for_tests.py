"""Solvers for the harness tests: one correct, several deliberately bad, two for timing.

Loaded by file spec (``tests/harness/solvers_for_tests.py:ClassName``), so the registry is left
alone.  Its file name does not start with ``test_``, so pytest collects nothing from it.
"""

from __future__ import annotations

import os
import time

from orderbench.brute_force import brute_force
from orderbench.solution import Solution, SolverResult, Status
from orderbench.solver_api import BaseSolver, SolverTags

BOTH = frozenset({"no-propagation", "propagation"})


class TinyExact(BaseSolver):
    """Correct: brute force, proven optimal (n <= 7)."""

    name = "tiny-exact"
    tags = SolverTags(problems=BOTH, exact=True, returns_bound=True, max_n=7)

    def _solve(self, problem, *, time_limit_s, seed):
        opt = brute_force(problem.instance, problem.kind)
        return SolverResult(Status.OPTIMAL, opt.solution, bound=opt.cost, objective=opt.cost)


class InOrder(BaseSolver):
    """Correct but naive: agent 0 informs 1, 2, ..., n-1 in index order (no-propagation)."""

    name = "in-order"
    tags = SolverTags(problems=BOTH, exact=False)

    def __init__(self, sleep_s: float = 0.0):
        self.sleep_s = sleep_s

    def _solve(self, problem, *, time_limit_s, seed):
        if self.sleep_s:
            time.sleep(self.sleep_s)
        return SolverResult(Status.FEASIBLE, Solution.from_order(range(1, problem.n)))


class BusyLoop(BaseSolver):
    """Burns CPU for ``seconds`` (the parallel-throughput benchmark), then answers in order."""

    name = "busy-loop"
    tags = SolverTags(problems=BOTH, exact=False)

    def __init__(self, seconds: float = 1.0):
        self.seconds = seconds

    def _solve(self, problem, *, time_limit_s, seed):
        end = time.perf_counter() + self.seconds
        x = 0
        while time.perf_counter() < end:
            x += 1
        return SolverResult(Status.FEASIBLE, Solution.from_order(range(1, problem.n)),
                            stats={"iterations": x})


class Raises(BaseSolver):
    name = "bad-raise"
    tags = SolverTags(problems=BOTH, exact=False)

    def _solve(self, problem, *, time_limit_s, seed):
        raise RuntimeError("deliberate failure")


class Hangs(BaseSolver):
    """Ignores its time limit (sleeps far past it)."""

    name = "bad-hang"
    tags = SolverTags(problems=BOTH, exact=False)

    def _solve(self, problem, *, time_limit_s, seed):
        time.sleep(3600)
        raise AssertionError("unreachable")


class Aborts(BaseSolver):
    name = "bad-abort"
    tags = SolverTags(problems=BOTH, exact=False)

    def _solve(self, problem, *, time_limit_s, seed):
        os.abort()


class Hog(BaseSolver):
    """Allocates without bound (256 MiB at a time) until the memory cap stops it.

    ``numpy.empty`` maps address space without touching it, so the cap (RLIMIT_AS) is hit
    in milliseconds instead of after seconds of page faults.
    """

    name = "bad-hog"
    tags = SolverTags(problems=BOTH, exact=False)

    def _solve(self, problem, *, time_limit_s, seed):
        import numpy as np

        hoard = []
        while True:
            hoard.append(np.empty(32 * 1024 * 1024, dtype=np.float64))


class Garbage(BaseSolver):
    """Returns a 'solution' that informs agent 1 over and over."""

    name = "bad-garbage"
    tags = SolverTags(problems=BOTH, exact=False)

    def _solve(self, problem, *, time_limit_s, seed):
        return SolverResult(Status.FEASIBLE, Solution(((0, 1),) * (problem.n - 1)))


class SlowWarmup(BaseSolver):
    """Hangs only on the tiny warm-up instance (n = 5), answers real jobs at once."""

    name = "bad-warmup"
    tags = SolverTags(problems=BOTH, exact=False)

    def _solve(self, problem, *, time_limit_s, seed):
        if problem.n == 5:
            time.sleep(3600)
        return SolverResult(Status.FEASIBLE, Solution.from_order(range(1, problem.n)))


class EnvReporter(BaseSolver):
    """Answers in order and reports the thread variables and memory cap it runs under."""

    name = "env-reporter"
    tags = SolverTags(problems=BOTH, exact=False)

    def _solve(self, problem, *, time_limit_s, seed):
        import resource

        from orderbench.harness.local import THREAD_ENV_VARS

        stats = {var: os.environ.get(var) for var in THREAD_ENV_VARS}
        stats["rlimit_as"] = resource.getrlimit(resource.RLIMIT_AS)[0]
        stats["pid"] = os.getpid()
        return SolverResult(Status.FEASIBLE, Solution.from_order(range(1, problem.n)), stats=stats)


class FalseOptimum(BaseSolver):
    """Claims its in-order solution optimal (bound = its cost): a bug the report must flag."""

    name = "false-optimum"
    tags = SolverTags(problems=BOTH, exact=True, returns_bound=True)

    def _solve(self, problem, *, time_limit_s, seed):
        from orderbench.verify import verified_cost

        solution = Solution.from_order(range(1, problem.n))
        cost = verified_cost(problem.instance, problem.kind, solution.to_list())
        return SolverResult(Status.OPTIMAL, solution, bound=cost)


_CALLS = {"count": 0}


class CallCounter(BaseSolver):
    """Reports how many solves this process has run, itself included (warm-up checks)."""

    name = "call-counter"
    tags = SolverTags(problems=BOTH, exact=False)

    def _solve(self, problem, *, time_limit_s, seed):
        _CALLS["count"] += 1
        return SolverResult(Status.FEASIBLE, Solution.from_order(range(1, problem.n)),
                            stats={"calls": _CALLS["count"], "n": problem.n})


class SlowWarmUpHook(BaseSolver):
    """Its warm_up() hook takes 1.5 s (a cold compilation); its solves are instant."""

    name = "slow-warm-up-hook"
    tags = SolverTags(problems=BOTH, exact=False)

    @classmethod
    def warm_up(cls):
        time.sleep(1.5)

    def _solve(self, problem, *, time_limit_s, seed):
        return SolverResult(Status.FEASIBLE, Solution.from_order(range(1, problem.n)))


class NeedsArgument(BaseSolver):
    """Breaks the protocol: its constructor has a required argument (cannot be built bare)."""

    name = "needs-argument"
    tags = SolverTags(problems=BOTH, exact=False)

    def __init__(self, required):
        self.required = required

    def _solve(self, problem, *, time_limit_s, seed):
        return SolverResult(Status.FEASIBLE, Solution.from_order(range(1, problem.n)))


class LeavesThread(BaseSolver):
    """Answers at once but leaves a busy background thread running (issue 11, point 2)."""

    name = "bad-thread"
    tags = SolverTags(problems=BOTH, exact=False)

    def _solve(self, problem, *, time_limit_s, seed):
        import threading

        def spin():
            while True:
                time.sleep(0.01)

        threading.Thread(target=spin, daemon=True, name="leftover-spinner").start()
        return SolverResult(Status.FEASIBLE, Solution.from_order(range(1, problem.n)))


class LeavesChild(BaseSolver):
    """Answers at once but leaves a child process running; writes its pid to ``pid_file``."""

    name = "bad-child"
    tags = SolverTags(problems=BOTH, exact=False)

    def __init__(self, pid_file: str = "", hang: bool = False):
        self.pid_file = pid_file
        self.hang = hang

    def _solve(self, problem, *, time_limit_s, seed):
        import subprocess
        import sys

        child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
        if self.pid_file:
            with open(self.pid_file, "a") as fh:
                fh.write(f"{child.pid}\n")
        if self.hang:
            time.sleep(3600)
        return SolverResult(Status.FEASIBLE, Solution.from_order(range(1, problem.n)))


class HugeAnswer(BaseSolver):
    """Answers at once with a 20 MB message or 20 MB of stats (issue 11, point 6)."""

    name = "bad-huge"
    tags = SolverTags(problems=BOTH, exact=False)

    def __init__(self, where: str = "message"):
        self.where = where

    def _solve(self, problem, *, time_limit_s, seed):
        blob = "x" * 20_000_000
        order = Solution.from_order(range(1, problem.n))
        if self.where == "message":
            return SolverResult(Status.FEASIBLE, order, message=blob)
        return SolverResult(Status.FEASIBLE, order, stats={"blob": blob})


class Chatty(BaseSolver):
    """Prints without end (issue 11, point 6)."""

    name = "bad-chatty"
    tags = SolverTags(problems=BOTH, exact=False)

    def _solve(self, problem, *, time_limit_s, seed):
        import sys

        line = "y" * 1000 + "\n"
        while True:
            sys.stdout.write(line)


class ReportsThenHangs(BaseSolver):
    """Reports two incumbents (the second the in-order path), then ignores its time limit:
    the harness must keep the last one, verified (docs/spec.md §10.2)."""

    name = "reports-then-hangs"
    tags = SolverTags(problems=BOTH, exact=False, anytime=True)

    def _solve(self, problem, *, time_limit_s, seed, progress):
        from orderbench.verify import verify

        worse = Solution.from_order(range(problem.n - 1, 0, -1))
        best = Solution.from_order(range(1, problem.n))
        for sol in (worse, best):
            progress.incumbent(sol, verify(problem.instance, problem.kind, sol).cost)
        time.sleep(3600)
        raise AssertionError("unreachable")


class ReportsBrokenThenHangs(BaseSolver):
    """Reports an incumbent that breaks a rule (an agent met twice), then hangs: the
    harness must not keep it."""

    name = "reports-broken-then-hangs"
    tags = SolverTags(problems=BOTH, exact=False, anytime=True)

    def _solve(self, problem, *, time_limit_s, seed, progress):
        progress.incumbent(Solution.from_order([1] * (problem.n - 1)), 0.5)
        time.sleep(3600)
        raise AssertionError("unreachable")


class CountsIterations(BaseSolver):
    """An anytime loop that obeys ``progress.should_stop``: one improvement, then iterations
    without any until a stopping rule (or the time limit) ends it."""

    name = "counts-iterations"
    tags = SolverTags(problems=BOTH, exact=False, anytime=True)

    def _solve(self, problem, *, time_limit_s, seed, progress):
        from orderbench.verify import verify

        best = Solution.from_order(range(1, problem.n))
        cost = verify(problem.instance, problem.kind, best).cost
        progress.incumbent(best, cost)
        end = time.perf_counter() + time_limit_s
        k = 0
        while time.perf_counter() < end and not progress.should_stop(1):
            k += 1
            time.sleep(0.001)
        return SolverResult(Status.FEASIBLE, best, stats={"iterations": k})
