"""Propagation heuristics and behaviour shared by all six solvers."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from orderbench.brute_force import brute_force
from orderbench.cli import main
from orderbench.generate import generate
from orderbench.instance_io import write_instance
from orderbench.problems import make_problem
from orderbench.registry import find_solver_class
from orderbench.solve import solve
from orderbench.solvers.propagation.common import MeetingArrays
from orderbench.solvers.propagation.layered import best_informers, repair_order
from orderbench.solvers.propagation.local_search import double_bridge
from tests.conftest import FAMILY_NAMES, small_instance
from tests.solvers._propagation_helpers import (
    ALL_SOLVERS,
    HEURISTICS,
    all_parallel_instance,
    only_via_relay_instance,
    partly_parallel_instance,
    solve_b,
)


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_every_solver_output_passes_the_verifier(family):
    """All six solvers return a verified solution on every family (n = 7, paper n = 4)."""
    inst = small_instance(family, 7, seed=3)
    costs = {}
    for name in ALL_SOLVERS:
        rec = solve_b(inst, name)
        assert rec.status in ("optimal", "feasible"), (name, rec.message)
        costs[name] = rec.cost
    best = min(costs.values())
    assert costs["exact-dp"] == pytest.approx(best, rel=1e-9)


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_heuristics_never_below_optimum_and_local_search_finds_it(family):
    """Heuristic costs are >= the brute-force optimum; local-search reaches it at n = 6."""
    inst = small_instance(family, 6, seed=8)
    truth = brute_force(inst, "propagation")
    for name in HEURISTICS:
        rec = solve_b(inst, name)
        assert rec.status == "feasible"
        assert rec.cost >= truth.cost * (1 - 1e-12)
    assert solve_b(inst, "local-search").cost == pytest.approx(truth.cost, rel=1e-9)


def test_registry_resolves_every_name_to_the_propagation_class():
    """Each of the six names finds the class in orderbench.solvers.propagation for problem B."""
    for name in ALL_SOLVERS:
        _, cls = find_solver_class(name, "propagation")
        assert cls.__module__.startswith("orderbench.solvers.propagation."), (name, cls)
        assert "propagation" in cls.tags.problems and cls.name == name


@pytest.mark.parametrize("name", ALL_SOLVERS)
def test_disconnected_can_meet_graph_is_infeasible(name):
    """With all orientations equal nobody meets: every solver answers infeasible."""
    rec = solve_b(all_parallel_instance(), name)
    assert rec.status == "infeasible"
    assert "disconnected" in rec.message


@pytest.mark.parametrize("name", ALL_SOLVERS)
def test_pairs_without_meeting_point_are_handled(name):
    """Equal-orientation pairs never appear as meetings, and relays are used when needed."""
    for inst in (partly_parallel_instance(), only_via_relay_instance()):
        rec = solve_b(inst, name)
        assert rec.status in ("optimal", "feasible")
        for i, j in rec.meetings:
            assert inst.can_meet[i, j]
        truth = brute_force(inst, "propagation")
        assert rec.cost >= truth.cost * (1 - 1e-12)
        if name in ("milp", "exact-dp", "local-search"):
            assert rec.cost == pytest.approx(truth.cost, rel=1e-7)


def test_repair_order_postpones_unreachable_informees():
    """An order that puts agent 2 first, though only agent 1 can inform it, is repaired."""
    arrays = MeetingArrays.from_problem(make_problem(only_via_relay_instance(), "propagation"))
    assert best_informers(arrays, np.array([2, 1, 3, 4])) is None
    fixed = repair_order(arrays, np.array([2, 1, 3, 4]))
    assert fixed.tolist() == [1, 2, 3, 4]
    assert best_informers(arrays, fixed) is not None


def test_double_bridge_is_a_permutation():
    """The perturbation keeps every informee exactly once."""
    rng = np.random.default_rng(0)
    order = np.arange(1, 20)
    for _ in range(20):
        out = double_bridge(order, rng)
        assert sorted(out.tolist()) == order.tolist()


def test_local_search_is_seeded_and_deterministic():
    """Same seed, same solution; the search converges before a generous limit."""
    inst = generate("clustered", 11, 4)
    a = solve_b(inst, "local-search", time_limit_s=30, seed=3)
    b = solve_b(inst, "local-search", time_limit_s=30, seed=3)
    assert a.meetings == b.meetings
    assert a.stats["stopped_by"] == "stall"


@pytest.mark.parametrize("name", ["local-search", "gtsp"])
def test_anytime_solvers_honour_the_time_limit(name):
    """On n = 60 the anytime heuristics stop near their 1 s limit with a verified solution."""
    inst = generate("uniform", 60, 1)
    start = time.perf_counter()
    rec = solve_b(inst, name, time_limit_s=1.0)
    elapsed = time.perf_counter() - start
    assert rec.status == "feasible"
    assert elapsed < 8.0  # loose: model building and a shared machine add overhead


def test_greedy_handles_large_instances():
    """Both greedy variants give verified solutions at n = 120 (7,140 candidate pairs)."""
    inst = generate("ring", 120, 0)
    plain = solve_b(inst, "greedy")
    look = solve_b(inst, "greedy-lookahead")
    assert plain.status == look.status == "feasible"


def test_greedy_lookahead_rejects_breadth_one():
    """greedy-lookahead needs breadth >= 2 (breadth 1 is plain greedy)."""
    rec = solve(generate("uniform", 5, 0), "propagation", "greedy-lookahead", time_limit_s=5,
                options={"breadth": 1})
    assert rec.status == "error" and "breadth must be >= 2" in rec.message


@pytest.mark.parametrize("name", ALL_SOLVERS)
def test_cli_solve_reaches_each_solver(name, tmp_path, capsys):
    """``orderbench solve FILE --problem propagation --solver NAME --json`` prints docs/spec.md §5."""
    path = tmp_path / "inst.json"
    write_instance(generate("ring", 6, 2), path)
    limit = "20" if name in ("milp", "exact-dp") else "1"
    code = main(["solve", str(path), "--problem", "propagation", "--solver", name,
                 "--time-limit", limit, "--json"])
    out = capsys.readouterr().out
    record = json.loads(out)
    assert code == 0
    assert record["solver"] == name and record["problem"] == "propagation"
    assert record["status"] in ("optimal", "feasible")
    assert len(record["meetings"]) == 5


def test_reinsertion_engine_keeps_informers_valid():
    """The large-n engine (forced on small instances) returns verified, improved sequences."""
    from orderbench.solvers.propagation.local_search import PropagationLocalSearch

    forced = PropagationLocalSearch(exact_scoring_max_n=1)
    for inst in (partly_parallel_instance(), only_via_relay_instance(), generate("clustered", 40, 2)):
        rec = solve_b(inst, forced, time_limit_s=2.0)
        assert rec.status == "feasible"
        assert rec.stats["engine"] == "reinsertion"
        assert rec.cost <= rec.stats["start_cost"] * (1 + 1e-12)
