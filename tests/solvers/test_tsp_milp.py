"""The cutting-plane MILP: exact on small instances, separation, backends, timeouts."""

from __future__ import annotations

import time

import numpy as np
import pytest

from orderbench.solvers.tsp.held_karp import held_karp
from orderbench.solvers.kit.mip import MipBackend, backend_available
from orderbench.solvers.tsp.milp import solve_tsp_milp
from orderbench.solvers.tsp.separation import _phase_cuts, separate_fractional
from orderbench.solvers.tsp.tours import is_permutation, tour_length
from tests.solvers._tsp_helpers import euclidean

BACKENDS = ["cbc"] + (["highs"] if backend_available(MipBackend.HIGHS) else [])


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("n", [4, 5, 7, 10, 13])
@pytest.mark.parametrize("start", [0, 3, None])
def test_milp_matches_held_karp(backend, n, start):
    """Proven optimal and equal to Held-Karp on random instances, paths and tours."""
    for seed in range(3):
        d = euclidean(n, 100 * n + seed)
        res = solve_tsp_milp(d, start, time_limit_s=30, rng=np.random.default_rng(seed),
                             backend=backend, warm_start_time_s=0.01)
        ref = held_karp(d, start)
        assert res.optimal and is_permutation(res.order, n)
        assert res.order[0] == (0 if start is None else start)
        assert res.length == pytest.approx(ref.length, rel=1e-9)
        assert res.lower_bound <= res.length and res.lower_bound >= ref.length * (1 - 1e-6)


def test_milp_proves_a_60_node_path_with_a_weak_incumbent():
    """With almost no heuristic time the cuts and branching still prove the optimum."""
    d = euclidean(60, 11)
    weak = solve_tsp_milp(d, 0, time_limit_s=60, rng=np.random.default_rng(0),
                          warm_start_time_s=0.001)
    good = solve_tsp_milp(d, 0, time_limit_s=60, rng=np.random.default_rng(1))
    assert weak.optimal and good.optimal
    assert weak.length == pytest.approx(good.length, rel=1e-9)
    assert weak.stats["cuts"] > 0


def test_milp_timeout_returns_the_incumbent_with_a_valid_bound():
    """Too little time for a proof: a feasible tour, not optimal, bound below its length."""
    d = euclidean(400, 2)
    t0 = time.perf_counter()
    res = solve_tsp_milp(d, 0, time_limit_s=0.3, rng=np.random.default_rng(0))
    elapsed = time.perf_counter() - t0
    assert is_permutation(res.order, 400) and res.order[0] == 0
    assert elapsed <= 0.3 + 0.5
    assert not res.optimal  # 400 nodes cannot be proven in 0.3 s
    assert res.lower_bound is None or res.lower_bound <= res.length


def test_milp_handles_coinciding_points():
    """All distances zero: the trivial tour is optimal with bound 0."""
    res = solve_tsp_milp(np.zeros((6, 6)), 0, time_limit_s=5, rng=np.random.default_rng(0))
    assert res.optimal and res.length == 0.0 and res.lower_bound == 0.0


def test_milp_rejects_an_unknown_backend():
    """A misspelt backend is a ValueError naming the choices."""
    with pytest.raises(ValueError, match="cbc"):
        solve_tsp_milp(euclidean(5, 0), 0, time_limit_s=1, rng=np.random.default_rng(0),
                       backend="gurobi")


def test_phase_cuts_find_the_weak_link_between_two_triangles():
    """Two triangles joined by edges of weight 0.5 give the cut {3, 4, 5} with value 1."""
    w = np.zeros((6, 6))
    for a, b in [(0, 1), (1, 2), (0, 2), (3, 4), (4, 5), (3, 5)]:
        w[a, b] = w[b, a] = 1.0
    for a, b in [(0, 3), (2, 5)]:
        w[a, b] = w[b, a] = 0.5
    cuts = _phase_cuts(w, 2.0 - 1e-6)
    sides = {frozenset(np.nonzero(c)[0].tolist()) for c in cuts}
    assert any(s in ({0, 1, 2}, {3, 4, 5}) for s in sides)


def test_separate_fractional_reports_components_and_only_violated_cuts():
    """Disconnected support: one cut per component away from 0; a 2-regular cycle: none."""
    ei = np.array([0, 1, 0, 3, 4, 3])
    ej = np.array([1, 2, 2, 4, 5, 5])
    cuts = separate_fractional(6, ei, ej, np.ones(6))
    assert [np.nonzero(c)[0].tolist() for c in cuts] == [[3, 4, 5]]
    ring_i = np.arange(6)
    ring_j = (ring_i + 1) % 6
    assert separate_fractional(6, ring_i, ring_j, np.ones(6)) == []


def test_cut_pool_dual_term_matches_each_cuts_coefficients():
    """The dense dual term equals sum_k lam_k a_k(ij) computed cut by cut, for every pair."""
    from orderbench.solvers.tsp.cuts import Blossom, CutPool

    rng = np.random.default_rng(0)
    m = 9
    pool = CutPool(m, subtours=[rng.random(m) < 0.4 for _ in range(3)],
                   blossoms=[Blossom(np.isin(np.arange(m), [0, 1, 2]),
                                     np.array([[0, 5], [1, 6], [2, 7]]))])
    lam = -rng.random(len(pool))
    iu, ju = np.triu_indices(m, k=1)
    a_ub, b_ub = pool.rows(iu, ju)
    expected = a_ub.T @ lam
    assert np.allclose(pool.dual_term(lam)[iu, ju], expected)
    assert b_ub.tolist() == [-2.0, -2.0, -2.0, 4.0]


def test_separated_cuts_are_valid_for_the_optimal_tour():
    """Every subtour and blossom cut the MILP generates holds at a known optimal tour."""
    import orderbench.solvers.tsp.milp as milp_module
    from orderbench.solvers.tsp.cuts import CutPool

    d = euclidean(70, 21)
    pools: list[CutPool] = []
    original = milp_module.CutPool

    class Recording(original):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            pools.append(self)

    milp_module.CutPool = Recording
    try:
        res = solve_tsp_milp(d, None, time_limit_s=60, rng=np.random.default_rng(0))
    finally:
        milp_module.CutPool = original
    assert res.optimal
    tour = np.array(res.order)
    ti, tj = tour, np.roll(tour, -1)
    a_ub, b_ub = pools[0].rows(ti, tj)
    assert a_ub is not None and np.all(a_ub @ np.ones(len(tour)) <= b_ub + 1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_milp_is_never_beaten_by_a_long_local_search(seed):
    """Proven optima and raw Lagrangian bounds never exceed the best tour ILS finds."""
    from orderbench.generate import generate
    from orderbench.problems import make_problem
    from orderbench.solvers.tsp.local_search import iterated_local_search

    d = np.array(make_problem(generate("uniform", 80, seed), "no-propagation").distance_matrix)
    res = solve_tsp_milp(d, 0, time_limit_s=60, rng=np.random.default_rng(seed),
                         warm_start_time_s=0.01)
    ils = iterated_local_search(d, 0, time_limit_s=30, rng=np.random.default_rng(9),
                                max_kicks=20000)
    assert res.optimal
    assert res.length <= ils.length * (1 + 1e-9)
    assert res.stats["lagrangian_bound"] <= ils.length * (1 + 1e-9)


def test_a_backend_that_dies_leaves_the_incumbent_and_the_lp_bound(monkeypatch):
    """CBC exiting without a solution file (PulpSolverError) is not an error: the warm-start
    tour and the cutting-plane bound are returned, unproven (seen at n = 1000)."""
    import pulp

    from orderbench.solvers.tsp import milp as tsp_milp

    calls = []

    def dies(*args, **kwargs):
        calls.append(1)
        raise pulp.PulpSolverError("Pulp: Error while trying to execute cbc")

    monkeypatch.setattr(tsp_milp, "run_model", dies)
    # 60 points, seed 0: the cutting-plane LP does not prove this one, so the MILP runs.
    pts = np.random.default_rng(0).random((60, 2))
    d = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
    res = tsp_milp.solve_tsp_milp(d, None, time_limit_s=5, rng=np.random.default_rng(0))
    assert calls and not res.optimal
    assert is_permutation(res.order, 60)
    assert res.length == pytest.approx(tour_length(d, res.order))
    assert res.lower_bound is not None and res.lower_bound <= res.length + 1e-9


@pytest.mark.parametrize("left_s", [0.0, 0.05])
def test_the_inner_milp_counts_its_build_and_never_starts_a_backend_past_the_deadline(
        monkeypatch, left_s):
    """With the deadline gone (0 s), or with less left than the backend's overhead for the
    model's size, the MILP returns no tour and no bound without calling the backend: the
    build and the backend's I/O count against the limit (a 10 s solve at n = 500 took 46 s)."""
    import orderbench.solvers.tsp.milp as milp_module
    from orderbench.solvers.kit.deadline import Deadline
    from orderbench.solvers.tsp.cuts import CutPool

    def no_backend(*args, **kwargs):
        raise AssertionError("the backend must not be started")

    monkeypatch.setattr(milp_module, "run_model", no_backend)
    d = euclidean(40, seed=3)
    ei, ej = np.triu_indices(40, k=1)
    out = milp_module._solve_milp(d, ei, ej, np.zeros((40, 40), dtype=bool), CutPool(40),
                                  np.arange(40), MipBackend.CBC, Deadline(left_s), threads=1)
    assert out.tour is None and out.bound is None and not out.solved
