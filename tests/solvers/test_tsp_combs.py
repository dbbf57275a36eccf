"""Comb separation (valid, violated, priced consistently) and the branch-and-cut's anytime
trace (monotone, final point = verified cost, bounds below the optimum)."""

from __future__ import annotations

import itertools

import networkx as nx
import numpy as np
import pytest

from orderbench.generate import FAMILIES, generate
from orderbench.problems import NoPropagationProblem
from orderbench.progress import TraceKind
from orderbench.solve import solve
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.tsp.branch_and_cut import violated_cut
from orderbench.solvers.tsp.combs import blocks_and_cut_nodes, comb_violation, separate_combs
from orderbench.solvers.tsp.cuts import Comb, CutPool
from orderbench.solvers.tsp.held_karp import held_karp
from orderbench.solvers.tsp.local_search import neighbour_lists
from orderbench.solvers.tsp.root_lp import _IncrementalLp, solve_root_lp
from orderbench.solvers.tsp.shrinking import separate_subtours_exact
from orderbench.solvers.tsp.tours import dummy_matrix
from tests.solvers._tsp_helpers import euclidean


def _prism() -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """The classic fractional point: two triangles of edges at 1/2 joined by 3 edges at 1."""
    ei = np.array([0, 1, 0, 3, 4, 3, 0, 1, 2])
    ej = np.array([1, 2, 2, 4, 5, 5, 3, 4, 5])
    x = np.array([0.5] * 6 + [1.0] * 3)
    return 6, ei, ej, x


def test_prism_point_gives_a_violated_comb_that_every_tour_satisfies():
    """The prism: a comb (here a blossom) violated by 1/2 is found; all 60 tours hold it."""
    m, ei, ej, x = _prism()
    combs = separate_combs(m, ei, ej, x)
    assert combs
    assert max(comb_violation(c, ei, ej, x) for c in combs) == pytest.approx(0.5)
    pool = CutPool(m, combs=combs)
    for perm in itertools.permutations(range(1, m)):
        assert violated_cut(pool, np.array((0, *perm))) is None


def test_comb_with_big_teeth_from_cut_nodes():
    """A handle (a 4-cycle of 1/2 edges plus a chord structure) whose cut nodes lead to
    paths outside: the teeth grown from them are tight sets larger than an edge."""
    # Handle triangle 0-1-2 at 1/2; each corner v leaves by an edge at 1 into a tooth
    # path; the far ends are joined by a second triangle 6-7-8 at 1/2 (a prism with long
    # teeth 0-3-6, 1-4-7, 2-5-8).
    ei = np.array([0, 1, 0, 6, 7, 6, 0, 3, 1, 4, 2, 5])
    ej = np.array([1, 2, 2, 7, 8, 8, 3, 6, 4, 7, 5, 8])
    x = np.array([0.5] * 6 + [1.0] * 6)
    combs = separate_combs(9, ei, ej, x)
    assert combs and max(comb_violation(c, ei, ej, x) for c in combs) == pytest.approx(0.5)


def test_blocks_and_cut_nodes_agree_with_networkx():
    """Blocks and articulation points of random sparse graphs, against networkx."""
    rng = np.random.default_rng(3)
    for _ in range(30):
        m = int(rng.integers(5, 40))
        g = nx.gnm_random_graph(m, int(rng.integers(m // 2, 2 * m)), seed=int(rng.integers(1e6)))
        ei = np.array([a for a, _ in g.edges], dtype=np.int64)
        ej = np.array([b for _, b in g.edges], dtype=np.int64)
        blocks, cut = blocks_and_cut_nodes(m, ei, ej)
        assert sorted(map(tuple, (b.tolist() for b in blocks))) == sorted(
            tuple(sorted(c)) for c in nx.biconnected_components(g))
        assert set(np.nonzero(cut)[0].tolist()) == set(nx.articulation_points(g))


def _lp_points(d: np.ndarray, rounds: int = 40):
    """Root LP points after subtour separation (where combs are looked for)."""
    m = d.shape[0]
    lp = _IncrementalLp(d, np.zeros((m, m), dtype=bool))
    nb = neighbour_lists(d, 6)
    lp.add_edges(np.repeat(np.arange(m), 6), nb.ravel())
    for _ in range(rounds):
        x, _duals = lp.solve(10.0)
        cuts = separate_subtours_exact(m, lp.ei, lp.ej, x)
        if cuts:
            lp.add_subtours(cuts)
            continue
        combs = separate_combs(m, lp.ei, lp.ej, x)
        yield lp.ei.copy(), lp.ej.copy(), x, combs
        if not combs:
            return
        lp.add_combs(combs)


@pytest.mark.parametrize("family", sorted(f for f in FAMILIES if f != "paper"))
def test_combs_of_every_family_are_well_formed_violated_and_hold_for_tours(family):
    """On root LP points of every family (n = 16 with Held-Karp's optimal tour, n = 60 with
    a heuristic tour and random tours): each comb is violated by its point, has an odd
    number >= 3 of disjoint teeth that meet the handle and leave it, and every known tour
    satisfies it."""
    from orderbench.solvers.tsp.local_search import iterated_local_search

    rng = np.random.default_rng(1)
    found = 0
    for n, seed in ((16, 0), (16, 1), (16, 2), (60, 0), (60, 1)):
        d = np.array(NoPropagationProblem(generate(family, n, seed)).distance_matrix)
        tours = [np.array(held_karp(d, None).order)] if n <= 16 else [np.array(
            iterated_local_search(d, None, time_limit_s=0.05, rng=rng).order)]
        tours += [rng.permutation(n) for _ in range(20)]
        for ei, ej, x, combs in _lp_points(d):
            for comb in combs:
                assert comb_violation(comb, ei, ej, x) > 1e-3
                assert comb.teeth.shape[0] >= 3 and comb.teeth.shape[0] % 2 == 1
                assert not (comb.teeth.sum(axis=0) > 1).any()  # disjoint teeth
                assert (comb.teeth & comb.handle).any(axis=1).all()
                assert (comb.teeth & ~comb.handle).any(axis=1).all()
            found += len(combs)
            for tour in tours:
                assert violated_cut(CutPool(n, combs=combs), tour) is None
    assert found > 0


def test_combs_on_random_euclidean_lp_points_hold_for_held_karp_optima():
    """Many random instances (n = 12): some combs are found, none cuts off the optimum."""
    found = 0
    for seed in range(25):
        d = euclidean(12, 100 + seed)
        opt = np.array(held_karp(d, None).order)
        for _ei, _ej, _x, combs in _lp_points(d):
            found += len(combs)
            assert violated_cut(CutPool(12, combs=combs), opt) is None
    assert found > 0


def test_dual_term_of_combs_matches_their_coefficients():
    """Pricing: sum_k lam_k a_k(i, j) from dual_term equals the combs' row coefficients."""
    m, ei, ej, x = _prism()
    rng = np.random.default_rng(0)
    combs = separate_combs(m, ei, ej, x)
    combs.append(Comb(np.isin(np.arange(m), [0, 1, 2]),
                      np.array([np.isin(np.arange(m), t) for t in ([0, 3], [1, 4], [2, 5])])))
    pool = CutPool(m, subtours=[np.isin(np.arange(m), [0, 1])], combs=combs)
    lam = rng.normal(size=len(pool))
    term = pool.dual_term(lam)
    iu, ju = np.triu_indices(m, k=1)
    rows, _b = pool.rows(iu, ju)
    expected = lam @ rows.toarray()
    assert np.allclose(term[iu, ju], expected)


def test_root_bound_with_combs_is_valid_and_not_weaker():
    """Root LP with and without combs on open-path instances: both below the optimum, and
    combs never weaken the bound (by more than noise)."""
    for seed in range(6):
        d = euclidean(12, 200 + seed)
        opt = held_karp(d, 0).length
        c = dummy_matrix(d, 0, 0.0)
        m = c.shape[0]
        forced = np.zeros((m, m), dtype=bool)
        forced[m - 1, 0] = forced[0, m - 1] = True
        nb = neighbour_lists(c, 6)
        edges = (np.repeat(np.arange(m), 6), nb.ravel())
        plain = solve_root_lp(c, forced, edges, Deadline(10.0), use_combs=False)
        combs = solve_root_lp(c, forced, edges, Deadline(10.0), use_combs=True)
        assert plain.bound <= opt * (1 + 1e-9) and combs.bound <= opt * (1 + 1e-9)
        assert combs.bound >= plain.bound - 1e-6 * opt


@pytest.mark.parametrize(("family", "n", "seed", "heuristic_time_s"),
                         [("uniform", 60, 0, None), ("clustered", 40, 1, None),
                          ("near-parallel", 40, 2, None), ("ring", 40, 2, None),
                          ("uniform", 9, 3, None), ("uniform", 80, 5, 0.0),
                          ("near-parallel", 80, 1, 0.0), ("ring", 80, 1, 0.0)])
def test_trace_is_monotone_and_ends_at_the_verified_cost(family, n, seed, heuristic_time_s):
    """Through the solve gate: incumbents non-increasing, bounds non-decreasing and below
    the verified optimum, the last incumbent equal to the record's cost (no mismatch).
    With no heuristic time the tree improves the warm start: its tours are reported."""
    inst = generate(family, n, seed)
    rec = solve(inst, "no-propagation", "branch-and-cut", time_limit_s=60, seed=seed,
                options={"heuristic_time_s": heuristic_time_s})
    assert rec.status.value == "optimal"
    assert rec.trace
    inc = [v for _t, k, v in rec.trace if k == TraceKind.INCUMBENT.value]
    bnd = [v for _t, k, v in rec.trace if k == TraceKind.BOUND.value]
    times = [t for t, _k, _v in rec.trace]
    assert times == sorted(times)
    assert inc == sorted(inc, reverse=True) and bnd == sorted(bnd)
    assert inc[-1] == pytest.approx(rec.cost, rel=1e-9)
    assert bnd and max(bnd) <= rec.cost * (1 + 1e-9)
    assert not (rec.stats or {}).get("trace_mismatch")
    if heuristic_time_s == 0.0:
        assert len(inc) >= 2
    if n <= 12:
        d = np.array(NoPropagationProblem(inst).distance_matrix)
        assert max(bnd) <= held_karp(d, 0).length * (1 + 1e-9)


def test_time_limit_with_combs_on_a_large_instance():
    """1.5 s on 700 nodes (problem A through the gate): feasible or better, a trace, and a
    bound below the cost; no timing assert (shared machine)."""
    inst = generate("uniform", 700, 4)
    rec = solve(inst, "no-propagation", "branch-and-cut", time_limit_s=1.5, seed=0)
    assert rec.status.value in ("feasible", "optimal")
    assert rec.bound is None or rec.bound <= rec.cost * (1 + 1e-9)
    inc = [v for _t, k, v in rec.trace if k == "incumbent"]
    assert inc[-1] == pytest.approx(rec.cost, rel=1e-9)


def test_no_bound_is_reported_when_the_root_pool_holds_an_invalid_cut():
    """The test hook's invalid cut: the incumbent is reported, no bound ever is."""
    from orderbench.solvers.tsp.branch_and_cut import solve_tsp_branch_and_cut

    d = euclidean(40, 3)
    orders, bounds = [], []
    res = solve_tsp_branch_and_cut(d, 0, time_limit_s=30, rng=np.random.default_rng(0),
                                   heuristic_time_s=0.2, inject_invalid_cut=True,
                                   on_order=lambda o, v: orders.append((o, v)),
                                   on_bound=bounds.append)
    assert "validation_error" in res.stats and res.lower_bound is None
    assert bounds == [] and orders and orders[-1][0] == res.order
    assert orders[-1][1] == pytest.approx(res.length, rel=1e-12)


def test_callbacks_see_improvements_only_and_the_final_path_last():
    """Direct core call with callbacks: lengths decrease, bounds increase and stay below
    the proven optimum, the last order is the returned one."""
    from orderbench.solvers.tsp.branch_and_cut import solve_tsp_branch_and_cut

    d = euclidean(70, 11)
    orders, bounds = [], []
    res = solve_tsp_branch_and_cut(d, 0, time_limit_s=60, rng=np.random.default_rng(0),
                                   heuristic_time_s=0.0,
                                   on_order=lambda o, v: orders.append((o, v)),
                                   on_bound=bounds.append)
    assert res.optimal
    lengths = [v for _o, v in orders]
    assert lengths == sorted(lengths, reverse=True) and len(set(lengths)) == len(lengths)
    assert bounds == sorted(bounds) and bounds[-1] <= res.length
    assert bounds[-1] >= res.length * (1 - 1e-6)
    assert orders[-1][0] == res.order


def _grow_tooth_with_a_heap(g, v, blocked, max_nodes):
    """The tooth growing as first written (a heap of join values, ties to the smaller
    node): the reference of the compiled frontier scan."""
    import heapq

    indptr, indices, data, degree = (g.adj.indptr, g.adj.indices, g.adj.data, g.degree)
    members, inside, cut = [v], {v}, float(degree[v])
    join: dict[int, float] = {}
    for p in range(indptr[v], indptr[v + 1]):
        w = int(indices[p])
        if not blocked[w]:
            join[w] = join.get(w, 0.0) + float(data[p])
    heap = [(-val, w) for w, val in join.items()]
    heapq.heapify(heap)
    best_cut, best_len = np.inf, 0
    while heap and len(members) < max_nodes:
        neg, w = heapq.heappop(heap)
        if w in inside or -neg != join.get(w):
            continue
        inside.add(w)
        members.append(w)
        cut += float(degree[w]) - 2.0 * join.pop(w)
        if cut < best_cut - 1e-9:
            best_cut, best_len = cut, len(members)
        if cut <= 2.0 + 1e-9:
            break
        for p in range(indptr[w], indptr[w + 1]):
            u = int(indices[p])
            if u not in inside and not blocked[u]:
                join[u] = join.get(u, 0.0) + float(data[p])
                heapq.heappush(heap, (-join[u], u))
    return ([], np.inf) if best_len < 2 else (members[:best_len], best_cut)


@pytest.mark.parametrize("family", ["uniform", "clustered"])
def test_compiled_tooth_growing_matches_a_heap_reference(family):
    """The numba tooth growing picks the same nodes in the same order as a heap would, on
    the fractional root points of the subtour relaxation, for random blocked sets."""
    from orderbench.solvers.tsp import combs

    rng = np.random.default_rng(1)
    for seed in range(2):
        d = np.array(NoPropagationProblem(generate(family, 60, seed)).distance_matrix)
        c = dummy_matrix(d, 0, 0.0)
        m = c.shape[0]
        forced = np.zeros((m, m), dtype=bool)
        forced[m - 1, 0] = forced[0, m - 1] = True
        nb = neighbour_lists(c, 6)
        root = solve_root_lp(c, forced, (np.repeat(np.arange(m), 6), nb.ravel()),
                             Deadline(20.0), use_combs=False)
        g = combs._support(m, root.ei, root.ej, root.x)
        for _ in range(200):
            v = int(rng.integers(m))
            blocked = rng.random(m) < rng.uniform(0.0, 0.6)
            blocked[v] = True
            for cap in (5, combs.MAX_TOOTH_NODES):
                default_cap = combs.MAX_TOOTH_NODES
                combs.MAX_TOOTH_NODES = cap
                try:
                    got = combs._grow_tooth(g, v, blocked)
                finally:
                    combs.MAX_TOOTH_NODES = default_cap
                assert got == _grow_tooth_with_a_heap(g, v, blocked, cap)


def _two_handle_node_tooth_point() -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """A point (the far-node structure of uniform n = 500, seed 2, in 9 nodes) whose comb
    H = {0, 1, 2, 3}, teeth {0, 5}, {1, 6}, {2, 3, 4} has a tooth with two handle nodes
    (2 and 3, joined at 1, both on half-edges to 4)."""
    edges = [(0, 5, 1.0), (1, 6, 1.0), (0, 1, 0.5), (0, 2, 0.5), (2, 3, 1.0), (1, 3, 0.5),
             (2, 4, 0.5), (3, 4, 0.5), (4, 7, 0.5), (4, 8, 0.5), (7, 8, 0.5), (5, 7, 1.0),
             (6, 8, 1.0)]
    ei, ej, x = (np.array(c) for c in zip(*edges))
    return 9, ei.astype(np.int64), ej.astype(np.int64), x.astype(np.float64)


def test_inner_ones_level_finds_a_comb_whose_tooth_holds_two_handle_nodes(monkeypatch):
    """Shrinking the 1-edges inside the fractional region (both ends on fractional edges)
    turns the comb with tooth {2, 3, 4} into a blossom of the shrunk graph: it is found,
    violated by 1/2, and all 20,160 tours satisfy every comb returned; without that level
    no comb with a two-handle-node tooth is found."""
    import orderbench.solvers.tsp.combs as combs_module

    m, ei, ej, x = _two_handle_node_tooth_point()
    assert not separate_subtours_exact(m, ei, ej, x)
    g = combs_module._support(m, ei, ej, x)
    label, k = combs_module._groups_of_inner_ones(g)
    assert k == m - 1 and label[2] == label[3]  # only the edge 2-3 is shrunk

    def two_node_teeth(combs):
        return [c for c in combs if ((c.teeth & c.handle).sum(axis=1) >= 2).any()]

    found = separate_combs(m, ei, ej, x)
    wanted = two_node_teeth(found)
    assert wanted and max(comb_violation(c, ei, ej, x) for c in wanted) == pytest.approx(0.5)
    pool = CutPool(m, combs=found)
    for perm in itertools.permutations(range(1, m)):
        if perm[0] < perm[-1]:  # each cycle once
            assert violated_cut(pool, np.array((0, *perm))) is None
    monkeypatch.setattr(combs_module, "COARSE_LEVELS", (combs_module._groups_of_ones,
                                                         combs_module._groups_of_tight_triangles))
    assert not two_node_teeth(separate_combs(m, ei, ej, x))


def test_one_path_closure_adds_the_paths_of_ones_between_two_handle_nodes():
    """A handle of 1/2-edges whose 1-edges 2-6 and 5-6 meet at the outside node 6 (two
    single-edge teeth that are not disjoint) is offered with 6 added; a handle no path of
    1-edges returns to is left alone."""
    from orderbench.solvers.tsp import combs as combs_module

    # The second structure of seed 2: a 4-cycle of halves 0-1-2-3 and a triangle 3-4-5
    # at the cut node 3; 1-edges 0-7, 1-8, 2-6, 5-6, 4-9; the triangle 7-8-9 closes it.
    edges = [(0, 1, .5), (1, 2, .5), (2, 3, .5), (3, 0, .5), (3, 4, .5), (3, 5, .5),
             (4, 5, .5), (0, 7, 1.), (1, 8, 1.), (2, 6, 1.), (5, 6, 1.), (4, 9, 1.),
             (7, 8, .5), (8, 9, .5), (7, 9, .5)]
    ei, ej, x = (np.array(c) for c in zip(*edges))
    g = combs_module._support(10, ei.astype(np.int64), ej.astype(np.int64), x.astype(float))
    close = combs_module._one_path_closure(g)
    handle = np.zeros(10, dtype=bool)
    handle[:6] = True
    closed = close(handle)
    assert closed is not None and np.flatnonzero(closed).tolist() == [0, 1, 2, 3, 4, 5, 6]
    triangle = np.zeros(10, dtype=bool)
    triangle[[3, 4, 5]] = True
    assert close(triangle) is None
    comb = Comb(closed, np.array([[i in (0, 7) for i in range(10)], [i in (1, 8) for i in range(10)],
                                  [i in (4, 9) for i in range(10)]]))
    assert comb_violation(comb, ei, ej, x) == pytest.approx(0.5)
