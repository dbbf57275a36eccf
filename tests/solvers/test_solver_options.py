"""One option vocabulary per solver name: the classes that carry ``milp`` and
``local-search`` for the two problems take the same shared options, with the same values,
defaults and error messages."""

from __future__ import annotations

import pytest

from orderbench.generate import generate
from orderbench.registry import find_solver_class
from orderbench.solve import solve

PROBLEMS = ("no-propagation", "propagation")
#: Options each name shares across both problems, with their common default.
SHARED = {"milp": {"backend": "auto", "threads": 1, "warm_start_time_s": None},
          "local-search": {"max_kicks": None}}


def _params(name: str, problem: str) -> dict:
    _, cls = find_solver_class(name, problem)
    return cls().get_params()


@pytest.mark.parametrize("name", sorted(SHARED))
@pytest.mark.parametrize("problem", PROBLEMS)
def test_shared_options_have_the_same_default_on_both_problems(name, problem):
    """Both classes of one name take the shared options with the same defaults."""
    params = _params(name, problem)
    assert {k: params[k] for k in SHARED[name]} == SHARED[name]


@pytest.mark.parametrize("problem", PROBLEMS)
@pytest.mark.parametrize("backend", ["auto", "cbc", "highs"])
def test_milp_takes_every_backend_value_on_both_problems(problem, backend):
    """auto, cbc and highs all solve a small instance to optimality for both problems."""
    rec = solve(generate("uniform", 5, 1), problem, "milp", time_limit_s=30, seed=0,
                options={"backend": backend, "threads": 1, "warm_start_time_s": 0.05})
    assert rec.status == "optimal", rec.message


@pytest.mark.parametrize("problem", PROBLEMS)
@pytest.mark.parametrize("option,value,message", [
    ("backend", "gurobi", "milp: backend must be one of auto, cbc, highs, got 'gurobi'"),
    ("backend", None, "milp: backend must be one of auto, cbc, highs, got None"),
    ("threads", 0, "milp: threads must be >= 1, got 0"),
    ("threads", 1.5, "milp: threads must be an integer >= 1, got 1.5"),
    ("warm_start_time_s", -1.0, "milp: warm_start_time_s must be > 0, got -1.0"),
])
def test_milp_refuses_bad_values_with_the_same_message(problem, option, value, message):
    """A bad shared option value is the same one-line error for both problems."""
    rec = solve(generate("uniform", 4, 0), problem, "milp", time_limit_s=5, seed=0,
                options={option: value})
    assert rec.status == "error"
    assert rec.message == f"ValueError: {message}"


@pytest.mark.parametrize("problem", PROBLEMS)
@pytest.mark.parametrize("value,message", [
    (-1, "local-search: max_kicks must be >= 0, got -1"),
    (2.5, "local-search: max_kicks must be an integer >= 0, got 2.5"),
    ("10", "local-search: max_kicks must be an integer >= 0, got '10'"),
])
def test_local_search_refuses_bad_max_kicks_with_the_same_message(problem, value, message):
    """max_kicks is checked the same way for both problems."""
    rec = solve(generate("uniform", 6, 0), problem, "local-search", time_limit_s=5, seed=0,
                options={"max_kicks": value})
    assert rec.status == "error" and rec.message == f"ValueError: {message}"


def test_propagation_local_search_stops_after_max_kicks():
    """max_kicks = 0 on problem B: one descent, no kick, stopped by the kick budget."""
    rec = solve(generate("uniform", 12, 3), "propagation", "local-search", time_limit_s=30,
                seed=0, options={"max_kicks": 0, "stall_rounds": 100})
    assert rec.status == "feasible"
    assert rec.stats["rounds"] == 1 and rec.stats["stopped_by"] == "kicks"
    more = solve(generate("uniform", 12, 3), "propagation", "local-search", time_limit_s=30,
                 seed=0, options={"max_kicks": 4, "stall_rounds": 100})
    assert more.stats["rounds"] == 5 and more.cost <= rec.cost


@pytest.mark.parametrize("name,option,value,message", [
    ("greedy", "reoptimise_informers", "false",
     "greedy: reoptimise_informers must be true or false"),
    ("greedy-lookahead", "breadth", 1, "greedy-lookahead: breadth must be >= 2"),
    ("gtsp", "engine", "fast", "gtsp: engine must be one of 'glns'"),
    ("gtsp", "stall_rounds", "x", "gtsp: stall_rounds must be"),
    ("gtsp", "engine_time_share", 1.5, "gtsp: engine_time_share must be > 0 and <= 1"),
    ("gtsp", "candidates_per_cluster", 0, "gtsp: candidates_per_cluster must be >= 1"),
    ("exact-dp", "prune", 1, "exact-dp: prune must be true or false"),
    ("exact-dp", "upper_bound_time_share", 2.0,
     "exact-dp: upper_bound_time_share must be >= 0 and <= 1"),
    ("milp", "formulation", "dfj", "milp: formulation must be one of mtz, flow, layered"),
    ("milp", "warm_start", "no", "milp: warm_start must be true or false"),
])
def test_propagation_options_are_validated(name, option, value, message):
    """Every problem B solver checks its own options with a message naming the option."""
    rec = solve(generate("uniform", 5, 0), "propagation", name, time_limit_s=5, seed=0,
                options={option: value})
    assert rec.status == "error" and message in rec.message


def test_no_propagation_local_search_checks_neighbours():
    """neighbours < 1 on problem A is an error naming the option."""
    rec = solve(generate("uniform", 6, 0), "no-propagation", "local-search", time_limit_s=5,
                seed=0, options={"neighbours": 0})
    assert rec.status == "error" and "local-search: neighbours must be >= 1" in rec.message


@pytest.mark.parametrize("problem", PROBLEMS)
def test_milp_warm_start_time_never_outlives_the_time_limit(problem):
    """warm_start_time_s above the limit is cut to it: problem A's warm start (a local search
    that runs until its time is up) would otherwise take 100 s.  The 30 s margin only
    separates "capped" from "not capped", so machine load cannot make it fail."""
    n = 40 if problem == "no-propagation" else 7
    rec = solve(generate("uniform", n, 1), problem, "milp", time_limit_s=2.0, seed=0,
                options={"warm_start_time_s": 100.0})
    assert rec.status in ("optimal", "feasible")
    assert rec.runtime_s < 30.0


def _builtin_classes():
    from orderbench.registry import available_solvers

    return [pytest.param(f.solver_class, id=f"{f.entry.name}[{'/'.join(sorted(f.solver_class.tags.problems))}]")
            for f in available_solvers() if f.entry.source == "built-in"]


@pytest.mark.parametrize("cls", _builtin_classes())
def test_every_builtin_option_says_what_it_does(cls):
    """`orderbench solvers NAME` shows each option's meaning from the class docstring: a
    built-in option without one (shown as "-") is undocumented."""
    from orderbench.solver_options import describe_options

    undocumented = [o.name for o in describe_options(cls) if not o.description]
    assert not undocumented, f"{cls.__name__}: no Parameters entry for {undocumented}"
