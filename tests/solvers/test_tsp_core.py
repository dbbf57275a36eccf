"""The TSP core's building blocks: tours, the dummy reduction, Held-Karp, constructions."""

from __future__ import annotations

import numpy as np
import pytest

from orderbench.solvers.tsp.construct import cheapest_insertion, nearest_neighbour
from orderbench.solvers.tsp.held_karp import MAX_HELD_KARP_N, held_karp
from orderbench.solvers.tsp.local_search import neighbour_lists
from orderbench.solvers.tsp.tours import (
    check_distance_matrix,
    dummy_matrix,
    dummy_penalty,
    is_permutation,
    path_length,
    path_to_tour,
    tour_length,
    tour_to_path,
)
from tests.solvers._tsp_helpers import enumerate_optimum, euclidean


def test_tour_and_path_length_on_a_square():
    """A unit square: tour 4, path 3; the return edge is counted only for tours."""
    p = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    d = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
    assert tour_length(d, [0, 1, 2, 3]) == pytest.approx(4.0)
    assert path_length(d, [0, 1, 2, 3]) == pytest.approx(3.0)
    assert tour_length(d, [0]) == 0.0 and path_length(d, [2]) == 0.0


@pytest.mark.parametrize("seed", range(5))
def test_dummy_reduction_maps_paths_to_tours_of_equal_length(seed):
    """Every open path from the start is a tour on the dummy matrix of the same length."""
    d = euclidean(7, seed)
    start = seed % 7
    dm = dummy_matrix(d, start, 0.0)
    rng = np.random.default_rng(seed)
    others = [v for v in range(7) if v != start]
    path = (start, *rng.permutation(others).tolist())
    tour = path_to_tour(path, 7)
    assert tour_length(dm, tour) == pytest.approx(path_length(d, path))
    assert tour_to_path(tour[::-1], start, 7) == path
    assert tour_to_path(np.roll(tour, 3), start, 7) == path


def test_tour_to_path_rejects_a_dummy_away_from_the_start():
    """A tour whose dummy is not next to the start is not an open path from it."""
    with pytest.raises(ValueError, match="not adjacent"):
        tour_to_path([0, 1, 4, 2, 3], 0, 4)


def test_dummy_penalty_exceeds_every_path():
    """Separating the dummy from the start costs more than any Hamiltonian path."""
    d = euclidean(9, 1)
    assert dummy_penalty(d) > (d.shape[0] - 1) * d.max()


def test_check_distance_matrix_rejects_bad_input():
    """Non-square, NaN and negative matrices are refused with a clear message."""
    with pytest.raises(ValueError, match="square"):
        check_distance_matrix(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="NaN"):
        check_distance_matrix(np.array([[0.0, np.nan], [np.nan, 0.0]]))
    with pytest.raises(ValueError, match="negative"):
        check_distance_matrix(np.array([[0.0, -1.0], [-1.0, 0.0]]))


@pytest.mark.parametrize("n", [2, 3, 5, 8])
@pytest.mark.parametrize("seed", range(4))
def test_held_karp_matches_enumeration(n, seed):
    """Held-Karp's optimum equals full enumeration, for paths and tours, also asymmetric."""
    d = euclidean(n, seed)
    asym = d + np.random.default_rng(seed).random((n, n))
    np.fill_diagonal(asym, 0.0)
    for cost in (d, asym):
        for start in (0, n - 1, None):
            res = held_karp(cost, start)
            assert res.optimal and is_permutation(res.order, n)
            assert res.order[0] == (0 if start is None else start)
            assert res.length == pytest.approx(enumerate_optimum(cost, start), rel=1e-12)


def test_held_karp_open_path_equals_closed_tour_with_free_return():
    """Problem A's identity: the open path is the closed tour on c with c_i0 = 0."""
    d = euclidean(9, 3)
    c = d.copy()
    c[:, 0] = 0.0
    assert held_karp(d, 0).length == pytest.approx(held_karp(c, None).length, rel=1e-12)


def test_held_karp_refuses_large_n():
    """Above MAX_HELD_KARP_N Held-Karp refuses instead of running for minutes."""
    with pytest.raises(ValueError, match="Held-Karp"):
        held_karp(euclidean(MAX_HELD_KARP_N + 1, 0), 0)


@pytest.mark.parametrize("build", [nearest_neighbour, cheapest_insertion])
@pytest.mark.parametrize("n", [1, 2, 3, 10, 60])
def test_constructions_give_permutations_from_the_start(build, n):
    """Constructions return every node once, from the start (or node 0 for tours)."""
    d = euclidean(n, n)
    for start in ({0, n - 1} | {None}):
        res = build(d, start)
        assert is_permutation(res.order, n)
        assert res.order[0] == (0 if start is None else start)
        expect = tour_length(d, res.order) if start is None else path_length(d, res.order)
        assert res.length == pytest.approx(expect)


def test_nearest_neighbour_follows_the_nearest_point():
    """On a line from one end, nearest neighbour walks the line in order."""
    x = np.array([0.0, 3.0, 1.0, 2.0, 4.0])
    d = np.abs(x[:, None] - x[None, :])
    assert nearest_neighbour(d, 0).order == (0, 2, 3, 1, 4)


def test_cheapest_insertion_is_never_worse_than_twice_optimal_on_small_tours():
    """Cheapest insertion's classic guarantee (<= 2 OPT on metric tours) holds."""
    for seed in range(10):
        d = euclidean(8, seed)
        assert cheapest_insertion(d, None).length <= 2 * held_karp(d, None).length + 1e-12


def test_neighbour_lists_are_sorted_nearest_first_without_self():
    """Neighbour lists exclude the node itself and are ordered by distance."""
    d = euclidean(30, 2)
    nb = neighbour_lists(d, 5)
    assert nb.shape == (30, 5)
    for v in range(30):
        assert v not in nb[v]
        assert np.all(np.diff(d[v, nb[v]]) >= 0)
        assert d[v, nb[v][-1]] <= np.sort(d[v])[6] + 1e-15


def _reference_greedy_edges(d: np.ndarray) -> set[frozenset[int]]:
    """Textbook greedy matching on the complete graph, written independently: edges
    shortest first, kept while both ends have degree < 2 and no cycle closes; the one
    Hamiltonian path left is closed into a tour."""
    n = d.shape[0]
    comp = list(range(n))
    deg = [0] * n
    kept: set[frozenset[int]] = set()
    for _, a, b in sorted((d[a, b], a, b) for a in range(n) for b in range(a + 1, n)):
        if deg[a] < 2 and deg[b] < 2 and comp[a] != comp[b]:
            kept.add(frozenset((a, b)))
            deg[a] += 1
            deg[b] += 1
            old = comp[b]
            comp = [comp[a] if c == old else c for c in comp]
    ends = [v for v in range(n) if deg[v] < 2]
    kept.add(frozenset(ends))
    return kept


@pytest.mark.parametrize("n", [3, 9, 25])
def test_greedy_edge_tour_on_complete_lists_is_the_textbook_greedy(n):
    """With every other node as a candidate, the tour's edges are greedy matching's."""
    from orderbench.solvers.tsp.construct import greedy_edge_tour

    for seed in range(3):
        d = euclidean(n, 100 + seed)
        tour = greedy_edge_tour(d, neighbour_lists(d, n - 1)).tolist()
        assert is_permutation(tuple(tour), n)
        edges = {frozenset((a, b)) for a, b in zip(tour, tour[1:] + tour[:1])}
        assert edges == _reference_greedy_edges(d)


@pytest.mark.parametrize("k", [1, 2, 5])
def test_greedy_edge_tour_joins_fragments_of_sparse_lists_and_ties(k):
    """Short candidate lists leave fragments, duplicate points give ties: still every node
    once; on 300 uniform points greedy is shorter than nearest neighbour."""
    from orderbench.solvers.tsp.construct import greedy_edge_tour

    d = euclidean(300, 8)
    tour = greedy_edge_tour(d, neighbour_lists(d, k))
    assert is_permutation(tuple(tour.tolist()), 300)
    if k == 5:
        assert tour_length(d, tour) < nearest_neighbour(d, None).length
    pts = np.repeat(np.random.default_rng(3).random((20, 2)), 3, axis=0)  # triples
    dd = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
    assert is_permutation(tuple(greedy_edge_tour(dd, neighbour_lists(dd, k)).tolist()), 60)
    with pytest.raises(ValueError, match="neigh"):
        greedy_edge_tour(d, neighbour_lists(d, k)[:10])
