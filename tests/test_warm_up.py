"""The warm-up hook: BaseSolver.warm_up runs once per class and process, before the clock."""

from __future__ import annotations

import time

from orderbench.generate import generate
from orderbench.solution import Solution, SolverResult, Status
from orderbench.solve import solve
from orderbench.solver_api import BaseSolver, SolverTags, warm_up_once
from orderbench.testing.jit import new_compilations

BOTH = frozenset({"no-propagation", "propagation"})


def _hooked_class(events: list, *, fails: bool = False) -> type:
    class Hooked(BaseSolver):
        name = "hooked"
        tags = SolverTags(problems=BOTH, exact=False)

        @classmethod
        def warm_up(cls):
            if fails:
                raise RuntimeError("no compiler")
            events.append(("warm_up", time.perf_counter()))

        def _solve(self, problem, *, time_limit_s, seed):
            events.append(("solve", time.perf_counter()))
            return SolverResult(Status.FEASIBLE, Solution.from_order(range(1, problem.n)))

    return Hooked


def test_warm_up_once_calls_the_hook_once_per_class():
    events: list = []
    cls = _hooked_class(events)
    for _ in range(3):
        warm_up_once(cls)
    assert [e for e, _ in events] == ["warm_up"]
    warm_up_once(_hooked_class(events))  # another class is warmed up on its own
    assert [e for e, _ in events] == ["warm_up", "warm_up"]


def test_a_class_without_a_hook_needs_nothing():
    class Plain:  # a plug-in that does not derive from BaseSolver
        pass

    warm_up_once(Plain)  # no AttributeError


def test_solve_warms_up_before_it_starts_the_clock():
    events: list = []
    cls = _hooked_class(events)
    before = time.perf_counter()
    rec = solve(generate("uniform", 6, seed=0), "propagation", cls(), time_limit_s=5.0)
    after = time.perf_counter()
    assert rec.status is Status.FEASIBLE
    assert [e for e, _ in events] == ["warm_up", "solve"]
    hook_done = events[0][1]
    # The recorded runtime is measured after the hook returned.
    assert before <= hook_done <= after and rec.runtime_s <= after - hook_done
    solve(generate("uniform", 6, seed=1), "propagation", cls(), time_limit_s=5.0)
    assert [e for e, _ in events] == ["warm_up", "solve", "solve"]


def test_a_failing_hook_makes_the_solve_an_error_with_the_reason():
    rec = solve(generate("uniform", 6, seed=0), "propagation", _hooked_class([], fails=True)(),
                time_limit_s=5.0)
    assert rec.status is Status.ERROR
    assert rec.message == "warm-up failed: RuntimeError: no compiler"


def test_new_compilations_lists_what_grew():
    assert new_compilations({"a": 1, "b": 2}, {"a": 1, "b": 3, "c": 1}) == {"b": 1, "c": 1}
    assert new_compilations({"a": 1}, {"a": 1}) == {}


def test_compiled_signatures_counts_each_new_signature():
    """A new kernel shows up with one signature per argument type it was compiled for, and
    calling it again with a type it has already seen compiles nothing."""
    import numba

    from orderbench.testing.jit import compiled_signatures

    @numba.njit(cache=False)
    def kernel_for_this_test(x):
        return x + 1

    def grown_here(before):
        grown = new_compilations(before, compiled_signatures())
        return {k: v for k, v in grown.items() if k.endswith("kernel_for_this_test")}

    before = compiled_signatures()
    assert kernel_for_this_test(5) == 6
    assert list(grown_here(before).values()) == [1]
    assert kernel_for_this_test(0.5) == 1.5  # a float signature besides the int one
    assert list(grown_here(before).values()) == [2]
    again = compiled_signatures()
    assert kernel_for_this_test(7) == 8
    assert grown_here(again) == {}
