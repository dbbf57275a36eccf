"""The branch-and-cut: exact against Held-Karp and milp, TSPLIB optima, bounds, time limit,
and the validation that catches an invalid cut."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from orderbench.generate import FAMILIES, generate
from orderbench.problems import NoPropagationProblem
from orderbench.solvers.tsp.branch_and_cut import (
    invalid_blossom_for_testing,
    solve_tsp_branch_and_cut,
    violated_cut,
)
from orderbench.solvers.tsp.cuts import CutPool
from orderbench.solvers.tsp.held_karp import held_karp
from orderbench.solvers.tsp.milp import solve_tsp_milp
from orderbench.solvers.tsp.separation import separate_fractional
from orderbench.solvers.tsp.tours import is_permutation, order_length
from orderbench.solvers.tsp.tsplib import read_optima, read_tsplib
from tests.solvers._tsp_helpers import euclidean

TSPLIB_DIR = Path(__file__).resolve().parents[2] / "instances" / "tsplib"


def _solve(d, start, seed=0, limit=30.0, **kw):
    return solve_tsp_branch_and_cut(d, start, time_limit_s=limit, rng=np.random.default_rng(seed),
                                    heuristic_time_s=kw.pop("heuristic_time_s", 0.02), **kw)


def _check_proven(res, d, start, optimum):
    n = d.shape[0]
    assert res.optimal and is_permutation(res.order, n)
    assert res.order[0] == (0 if start is None else start)
    assert order_length(d, res.order, start) == pytest.approx(res.length, rel=1e-12)
    assert res.length == pytest.approx(optimum, rel=1e-9)
    assert res.lower_bound <= res.length
    assert res.lower_bound <= optimum * (1 + 1e-9)
    assert res.lower_bound >= optimum * (1 - 1e-6)
    assert "validation_error" not in res.stats
    for key in ("root_lp_bound", "root_bound"):  # the root node's bounds hold too
        if res.stats.get(key) is not None:
            assert res.stats[key] <= optimum * (1 + 1e-9) + 1e-9


#: (family, n): the paper's family has exactly 4 agents (its seeds vary the jitter).
FAMILY_SIZES = [(f, n) for f in sorted(FAMILIES) if f != "paper" for n in (4, 7, 12)]
FAMILY_SIZES.append(("paper", 4))


@pytest.mark.parametrize(("family", "n"), FAMILY_SIZES)
def test_matches_held_karp_on_every_family(family, n):
    """Problem A (open path from agent 0) of every family: proven and equal to Held-Karp."""
    for seed in range(2 if family != "paper" else 6):
        d = np.array(NoPropagationProblem(generate(family, n, seed)).distance_matrix)
        _check_proven(_solve(d, 0, seed), d, 0, held_karp(d, 0).length)


@pytest.mark.parametrize("start", [3, None])
@pytest.mark.parametrize("n", [5, 9, 12])
def test_matches_held_karp_on_paths_from_other_starts_and_tours(n, start):
    """Other starts and closed tours: proven and equal to Held-Karp."""
    for seed in range(3):
        d = euclidean(n, 7 * n + seed)
        _check_proven(_solve(d, start, seed), d, start, held_karp(d, start).length)


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_matches_milp_on_every_family(family):
    """n = 30 (the paper's 4) of every family: the same proven optimum as milp."""
    n = 4 if family == "paper" else 30
    for seed in range(2):
        d = np.array(NoPropagationProblem(generate(family, n, seed)).distance_matrix)
        ref = solve_tsp_milp(d, 0, time_limit_s=60, rng=np.random.default_rng(seed))
        assert ref.optimal
        _check_proven(_solve(d, 0, seed, limit=60), d, 0, ref.length)


@pytest.mark.parametrize("name", ["eil51", "berlin52", "st70", "eil76", "kroA100", "ch130"])
def test_proves_the_small_tsplib_optima(name):
    """The six small TSPLIB instances: the published optimum, proven, with the stats."""
    optimum = read_optima(TSPLIB_DIR / "optima.csv")[name].length
    d = read_tsplib(TSPLIB_DIR / f"{name}.tsp").distance_matrix()
    res = _solve(d, None, limit=60, heuristic_time_s=0.5)
    _check_proven(res, d, None, optimum)
    assert res.stats["root_lp_bound"] <= res.stats["root_bound"] <= optimum
    assert res.stats["root_subtour_cuts"] > 0 and res.stats["nodes"] >= 0
    assert 0 <= res.stats["root_fractional_nodes"] <= res.stats["root_fractional_edges"]


def test_weak_incumbent_is_improved_by_the_tree():
    """Almost no heuristic time on 80 nodes: the tree still finds and proves the optimum."""
    d = euclidean(80, 5)
    ref = solve_tsp_milp(d, 0, time_limit_s=60, rng=np.random.default_rng(0))
    res = _solve(d, 0, limit=60, heuristic_time_s=0.0)
    _check_proven(res, d, 0, ref.length)


def test_time_limit_returns_a_tour_with_a_valid_bound():
    """0.5 s on 400 nodes: a feasible path, no false optimum, bound below the length, on time."""
    d = euclidean(400, 2)
    t0 = time.perf_counter()
    res = solve_tsp_branch_and_cut(d, 0, time_limit_s=0.5, rng=np.random.default_rng(0))
    elapsed = time.perf_counter() - t0
    assert is_permutation(res.order, 400) and res.order[0] == 0
    assert elapsed <= 0.5 + 1.5  # loose: the machine is shared
    assert res.lower_bound is None or res.lower_bound <= res.length


def test_invalid_cut_is_caught_by_validation():
    """An injected invalid cut cuts off the incumbent: reported, never a false optimum."""
    d = euclidean(40, 3)
    res = _solve(d, 0, inject_invalid_cut=True, heuristic_time_s=0.2)
    assert not res.optimal and res.lower_bound is None
    assert "validation_error" in res.stats and "blossom" in res.stats["validation_error"]
    assert is_permutation(res.order, 40)


def test_violated_cut_accepts_valid_cuts_and_names_an_invalid_one():
    """Subtour cuts hold for a tour; the two-teeth 'blossom' of the test hook does not."""
    tour = np.arange(10, dtype=np.int64)
    pool = CutPool(10)
    pool.subtours.append(np.isin(np.arange(10), [2, 3, 4]))
    assert violated_cut(pool, tour) is None
    pool.blossoms.append(invalid_blossom_for_testing(tour))
    assert "blossom cut 0" in violated_cut(pool, tour)
    bad = CutPool(10)
    bad.subtours.append(np.zeros(10, dtype=bool))  # the empty set is crossed 0 times
    assert "crossed 0 times" in violated_cut(bad, tour)


def test_trivial_and_zero_instances():
    """Three nodes and all-zero distances: proven at once with bound equal to the length."""
    res = _solve(euclidean(3, 0), None)
    assert res.optimal and res.lower_bound == res.length
    res = _solve(np.zeros((6, 6)), 0)
    assert res.optimal and res.length == 0.0 and res.lower_bound == 0.0


def _subtour_lp_points(n, seed):
    """LP points of the degree-constrained relaxation on random instances, with the edges."""
    from orderbench.solvers.tsp.local_search import neighbour_lists
    from orderbench.solvers.tsp.root_lp import _IncrementalLp

    d = euclidean(n, seed)
    lp = _IncrementalLp(d, np.zeros((n, n), dtype=bool))
    nb = neighbour_lists(d, 6)
    lp.add_edges(np.repeat(np.arange(n), 6), nb.ravel())
    points = []
    for _ in range(6):  # a few rounds of cuts: fractional points with many edges at 1
        x, _duals = lp.solve(10.0)
        points.append((lp.ei.copy(), lp.ej.copy(), x))
        cuts = separate_fractional(n, lp.ei, lp.ej, x)
        if not cuts:
            break
        lp.add_subtours(cuts[:3])
    return points


@pytest.mark.parametrize("seed", range(4))
def test_shrunk_separation_agrees_with_plain_stoer_wagner(seed):
    """Shrinking edges at 1 finds a violated subtour exactly when plain Stoer-Wagner does,
    and every set it returns is violated."""
    from orderbench.solvers.tsp.shrinking import separate_subtours_exact

    n = 60
    for ei, ej, x in _subtour_lp_points(n, seed):
        shrunk = separate_subtours_exact(n, ei, ej, x)
        plain = separate_fractional(n, ei, ej, x, exact=True)
        assert bool(shrunk) == bool(plain)
        for s in shrunk:
            assert not s[0] and x[s[ei] != s[ej]].sum() < 2.0 - 1e-6


def test_shrunk_separation_reports_a_path_group_with_a_chord():
    """A path of edges at 1 whose ends are joined by a fractional chord is itself a
    violated set (its contraction would hide it)."""
    from orderbench.solvers.tsp.shrinking import separate_subtours_exact

    # Nodes 0-1-2 path at 1, chord (0, 2) at 0.5; node 0 and 2 also reach 3..5.
    ei = np.array([0, 1, 0, 0, 2, 3, 4, 3, 4, 5])
    ej = np.array([1, 2, 2, 3, 5, 4, 5, 5, 3, 4])
    x = np.array([1.0, 1.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5])
    found = separate_subtours_exact(6, ei, ej, x)
    assert found and all(x[s[ei] != s[ej]].sum() < 2 for s in found)


def test_restricted_first_passes_still_prove_the_optimum(monkeypatch):
    """With a first pass of 1 edge per node (objective limit below the optimum), the
    passes widen the edge set and end at milp's proven optimum, the bound never above it.
    Without combs: with them the root alone closes these small instances."""
    import orderbench.solvers.tsp.branch_and_cut as bc

    monkeypatch.setattr(bc, "TREE_EDGES_PER_NODE", 1)
    # A deterministic, non-optimal incumbent: the local search without any kick.
    plain = bc.iterated_local_search
    monkeypatch.setattr(bc, "iterated_local_search",
                        lambda *a, **kw: plain(*a, **{**kw, "max_kicks": 0}))
    for n, seed in ((30, 0), (30, 3), (50, 5), (50, 6)):
        d = euclidean(n, seed)
        ref = solve_tsp_milp(d, 0, time_limit_s=60, rng=np.random.default_rng(0))
        res = _solve(d, 0, seed, limit=60, use_combs=False)
        assert res.stats["tree_passes"] >= 2
        _check_proven(res, d, 0, ref.length)


def test_tree_with_reduced_cost_fixing_matches_held_karp_on_every_family():
    """The tree runs with SCIP's reduced-cost fixing (weak dual reductions allowed) and
    without its aggregation and linear-handler separation: with no combs and almost no
    warm-start time, many of these instances need the tree, and every one is proven at
    Held-Karp's optimum with its bound below it."""
    from orderbench.solvers.tsp import scip_tree

    assert scip_tree.ALLOW_WEAK_DUAL_REDUCTIONS
    nodes = 0
    for family in sorted(FAMILIES):
        n = 4 if family == "paper" else 13
        for seed in range(2):
            d = np.array(NoPropagationProblem(generate(family, n, seed)).distance_matrix)
            res = _solve(d, 0, seed, heuristic_time_s=0.0, use_combs=False)
            _check_proven(res, d, 0, held_karp(d, 0).length)
            nodes += int(res.stats["nodes"])
    assert nodes > 0  # the tree was used


def test_default_warm_start_budget():
    """0.2 s + 10 ms per node, or 5 % of a long limit at large n, at most 15 %."""
    from orderbench.solvers.tsp.branch_and_cut import default_heuristic_time_s

    assert default_heuristic_time_s(500, 60.0) == pytest.approx(5.2)
    assert default_heuristic_time_s(1000, 600.0) == pytest.approx(30.0)
    assert default_heuristic_time_s(1000, 5.0) == pytest.approx(0.75)
    assert default_heuristic_time_s(30, 600.0) == pytest.approx(0.5)  # small: no waiting
    assert default_heuristic_time_s(200, 600.0) == pytest.approx(2.2)
