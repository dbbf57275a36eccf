"""The solve gate's side of the anytime contract (docs/spec.md §10.1-10.2)."""

from __future__ import annotations

from orderbench.generate import generate
from orderbench.solution import Solution, SolverResult, Status
from orderbench.solve import solve
from orderbench.solver_api import BaseSolver, SolverTags
from orderbench.stopping import StoppingRules
from orderbench.verify import verify

NOPROP = frozenset({"no-propagation"})


class LiesInTrace(BaseSolver):
    """Reports the in-order path with a made-up cost, then returns it."""

    name = "lies-in-trace"
    tags = SolverTags(problems=NOPROP, exact=False)

    def _solve(self, problem, *, time_limit_s, seed, progress):
        sol = Solution.from_order(range(1, problem.n))
        progress.incumbent(sol, 0.123)
        return SolverResult(Status.FEASIBLE, sol)


class PlainPlugin:
    """Not a BaseSolver, and its solve takes progress."""

    name = "plain"
    tags = SolverTags(problems=NOPROP, exact=False)

    def get_params(self):
        return {}

    def solve(self, problem, *, time_limit_s, seed, progress=None):
        sol = Solution.from_order(range(1, problem.n))
        if progress is not None:
            progress.incumbent(sol, verify(problem.instance, problem.kind, sol).cost)
        return SolverResult(Status.FEASIBLE, sol)


class NoProgress(BaseSolver):
    name = "no-progress"
    tags = SolverTags(problems=NOPROP, exact=False)

    def _solve(self, problem, *, time_limit_s, seed):
        return SolverResult(Status.FEASIBLE, Solution.from_order(range(1, problem.n)))


def test_a_trace_that_disagrees_with_the_verified_cost_is_flagged():
    """The record keeps the verifier's cost and says the trace's last point differs."""
    rec = solve(generate("uniform", 6, seed=0), "no-propagation", LiesInTrace(), time_limit_s=1)
    assert rec.status is Status.FEASIBLE and rec.cost != 0.123
    assert rec.stats["trace_mismatch"] is True and "trace mismatch" in rec.message


def test_plugins_with_and_without_progress():
    """A plain plug-in whose solve takes progress gets a trace ending at its verified cost; a
    BaseSolver whose _solve does not has no trace (None, absent from the JSON)."""
    inst = generate("uniform", 6, seed=1)
    rec = solve(inst, "no-propagation", PlainPlugin(), time_limit_s=1)
    assert rec.trace is not None and rec.trace[-1][1:] == ["incumbent", rec.cost]
    assert "trace_mismatch" not in rec.stats
    plain = solve(inst, "no-propagation", NoProgress(), time_limit_s=1)
    assert plain.trace is None and "trace" not in plain.to_dict()


def test_tsp_core_heuristics_stop_at_once_when_nothing_is_left():
    """n = 3 (two agents to meet): ortools tries both orders and stops (exhausted)."""
    inst = generate("uniform", 3, seed=2)
    rec = solve(inst, "no-propagation", "ortools", time_limit_s=5)
    best = min(verify(inst, "no-propagation", Solution.from_order(o)).cost for o in ([1, 2], [2, 1]))
    # The stop reason says it stopped early; the time only has to be short of the 5 s limit.
    assert rec.cost == best and rec.stats["stop_reason"] == "exhausted" and rec.runtime_s < 4.0


def test_ortools_reports_its_solutions_and_stops_at_a_known_bound():
    """Each improving OR-Tools solution is in the trace (non-increasing, ends at the verified
    cost); with the optimum as lower bound it stops there, long before its limit."""
    inst = generate("uniform", 9, seed=4)
    opt = solve(inst, "no-propagation", "held-karp", time_limit_s=10).cost
    rec = solve(inst, "no-propagation", "ortools", time_limit_s=20,
                stopping=StoppingRules(lower_bound=opt))
    values = [v for _, kind, v in rec.trace if kind == "incumbent"]
    times = [t for t, _, _ in rec.trace]
    assert values == sorted(values, reverse=True) and times == sorted(times)
    assert abs(values[-1] - rec.cost) <= 1e-9 * rec.cost and abs(rec.cost - opt) <= 1e-9 * opt
    assert rec.stats["stop_reason"] == "lower-bound" and rec.runtime_s < 10


class SlowWarmUp(BaseSolver):
    """Takes 0.3 s to warm up (as a compile would), then reports at once."""

    name = "slow-warm-up"
    tags = SolverTags(problems=NOPROP, exact=False)

    @classmethod
    def warm_up(cls) -> None:
        import time

        time.sleep(0.3)

    def _solve(self, problem, *, time_limit_s, seed, progress):
        sol = Solution.from_order(range(1, problem.n))
        progress.incumbent(sol, verify(problem.instance, problem.kind, sol).cost)
        return SolverResult(Status.FEASIBLE, sol)


def test_trace_times_count_from_the_timed_solve_not_the_warm_up():
    """The untimed warm-up is no part of the trace, even when the caller made the progress
    before calling solve (as `orderbench solve` does)."""
    from orderbench.progress import Progress

    progress = Progress()
    rec = solve(generate("uniform", 5, 1), "no-propagation", SlowWarmUp(), time_limit_s=5,
                progress=progress)
    assert rec.status == "feasible" and rec.trace
    assert rec.trace[0][0] < 0.3 and rec.runtime_s < 0.3


def test_a_progress_with_points_keeps_its_clock():
    """start_clock refuses to rewrite times already in the trace."""
    import pytest

    from orderbench.progress import Progress

    progress = Progress()
    progress.incumbent(Solution.from_order([1, 2]), 1.0)
    with pytest.raises(RuntimeError, match="cannot restart"):
        progress.start_clock()
