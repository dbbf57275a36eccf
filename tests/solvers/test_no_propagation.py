"""Problem A solvers through ``orderbench.solve``: verified, exact where claimed, seeded."""

from __future__ import annotations

import importlib.util
import time

import numpy as np
import pytest

from orderbench.brute_force import brute_force
from orderbench.generate import generate
from orderbench.instance import Instance
from orderbench.registry import find_solver_class
from orderbench.solve import solve
from tests.conftest import FAMILY_NAMES, small_instance

KIND = "no-propagation"
EXACT = ["milp", "held-karp"]
#: ``lkh`` is an optional extra (elkai); its own tests say when it is skipped.
HAS_LKH = importlib.util.find_spec("elkai") is not None
HEURISTIC = ["local-search", "ortools", "greedy", "cheapest-insertion"] + (["lkh"] if HAS_LKH
                                                                         else [])
ALL = EXACT + HEURISTIC
#: Fast settings for unit tests (the kick budget makes local search independent of speed;
#: the trial budget does the same for LKH).
FAST = {"local-search": ({"max_kicks": 200}, 5.0), "ortools": ({}, 0.2),
        "lkh": ({"max_trials": 50}, 10.0)}


def run(inst, name, seed=0, time_limit_s=None, **options):
    opts, limit = FAST.get(name, ({}, 30.0))
    return solve(inst, KIND, name, time_limit_s=time_limit_s or limit, seed=seed,
                 options={**opts, **options})


@pytest.mark.parametrize("name", ALL)
def test_registered_for_no_propagation(name):
    """Each name resolves to this package's class for problem A."""
    _, cls = find_solver_class(name, KIND)
    assert cls.__module__.startswith("orderbench.solvers.no_propagation.")
    assert cls.name == name


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_exact_solvers_agree_with_held_karp(family):
    """milp equals held-karp on random instances n = 4..10 of every family."""
    for n in (4, 6, 8, 10):
        for seed in range(3):
            inst = small_instance(family, n, seed)
            ref = run(inst, "held-karp")
            got = run(inst, "milp", seed=seed)
            assert ref.status == got.status == "optimal", got.message
            assert got.cost == pytest.approx(ref.cost, rel=1e-7)
            assert got.bound <= got.cost * (1 + 1e-9)
            assert got.bound >= ref.cost * (1 - 1e-6)


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_local_search_agrees_with_held_karp_on_small_instances(family):
    """local-search (and lkh when installed) reach Held-Karp's optimum at n = 8..10."""
    for n in (8, 9, 10):
        for seed in range(2):
            inst = small_instance(family, n, seed)
            ref = run(inst, "held-karp")
            for name in ["local-search"] + (["lkh"] if HAS_LKH else []):
                got = run(inst, name, seed=seed)
                assert got.status in ("optimal", "feasible"), got.message
                assert got.cost == pytest.approx(ref.cost, rel=1e-9), (name, n, seed)


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_exact_solvers_agree_with_brute_force(family):
    """held-karp and milp equal orderbench.brute_force for n <= 7."""
    for n in (3, 5, 7):
        for seed in range(2):
            inst = small_instance(family, n, seed)
            truth = brute_force(inst, KIND)
            for name in EXACT:
                rec = run(inst, name)
                assert rec.status == "optimal"
                assert rec.cost == pytest.approx(truth.cost, rel=1e-9)


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_every_solver_passes_the_verifier_and_is_never_below_the_optimum(name, family):
    """Results verify (status optimal/feasible) and cost >= the proven optimum."""
    inst = small_instance(family, 9, 7)
    ref = run(inst, "held-karp")
    rec = run(inst, name)
    assert rec.status in ("optimal", "feasible"), rec.message
    assert len(rec.meetings) == inst.n - 1 and all(i == 0 for i, _ in rec.meetings)
    assert rec.cost >= ref.cost * (1 - 1e-9)
    if rec.status == "optimal":
        assert rec.cost == pytest.approx(ref.cost, rel=1e-7)


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("n", [1, 2, 3])
def test_tiny_instances_are_solved_optimally_or_feasibly(name, n):
    """n = 1, 2, 3: every solver answers; the exact ones prove the optimum."""
    inst = generate("uniform", n, 5)
    rec = run(inst, name)
    truth = brute_force(inst, KIND)
    assert rec.status in ("optimal", "feasible")
    assert rec.cost == pytest.approx(truth.cost, rel=1e-9, abs=1e-12)
    if name in EXACT:
        assert rec.status == "optimal"


@pytest.mark.parametrize("name", ALL)
def test_agent_with_agent_0s_orientation_is_infeasible(name):
    """An agent sharing agent 0's orientation at another position: status infeasible."""
    inst = Instance.from_arrays([[0, 0], [1, 0], [0, 1], [1, 1]], [0.3, 1.0, 0.3, 2.0],
                                name="unreachable")
    rec = run(inst, name)
    assert rec.status == "infeasible"
    assert "2" in rec.message


@pytest.mark.parametrize("name", ["milp", "held-karp", "greedy", "cheapest-insertion",
                                  "local-search"] + (["lkh"] if HAS_LKH else []))
def test_same_seed_same_result(name):
    """Two runs with one seed give the same meetings (local search with a kick budget)."""
    inst = generate("clustered", 40 if name != "held-karp" else 12, 3)
    a, b = run(inst, name, seed=11), run(inst, name, seed=11)
    assert a.meetings == b.meetings and a.cost == b.cost


@pytest.mark.parametrize("name, limit", [("local-search", 0.5), ("ortools", 0.5),
                                         ("milp", 0.5)])
def test_time_limit_is_honoured(name, limit):
    """Anytime solvers return within 10 % (or 0.5 s) of a short limit with a solution."""
    inst = generate("uniform", 250, 1)
    options = {"max_kicks": None} if name == "local-search" else {}
    t0 = time.perf_counter()
    rec = run(inst, name, time_limit_s=limit, **options)
    elapsed = time.perf_counter() - t0
    assert rec.status in ("optimal", "feasible")
    assert elapsed <= max(1.1 * limit, limit + 0.5) + 0.5  # + verification and set-up


def test_local_search_beats_the_constructions_on_100_agents():
    """ILS is at least as good as nearest neighbour and cheapest insertion."""
    inst = generate("uniform", 100, 2)
    ils = run(inst, "local-search").cost
    assert ils <= run(inst, "greedy").cost and ils <= run(inst, "cheapest-insertion").cost


def test_milp_backends_agree():
    """CBC and HiGHS prove the same optimum."""
    pytest.importorskip("highspy")
    inst = generate("ring", 30, 4)
    a = run(inst, "milp", backend="cbc")
    b = run(inst, "milp", backend="highs")
    assert a.status == b.status == "optimal"
    assert a.cost == pytest.approx(b.cost, rel=1e-9)


def test_held_karp_refuses_large_instances():
    """Above its n limit held-karp reports an error record naming the limit."""
    rec = run(generate("uniform", 17, 0), "held-karp")
    assert rec.status == "error" and "n <= 16" in rec.message


def test_near_parallel_costs_stay_exact():
    """Huge meeting points: milp's cost equals held-karp's to float64 precision."""
    inst = generate("near-parallel", 10, 8, band_rad=1e-4)
    assert np.max(np.abs(inst.meeting_points)) > 1e3
    ref, got = run(inst, "held-karp"), run(inst, "milp")
    assert got.cost == pytest.approx(ref.cost, rel=1e-9)
