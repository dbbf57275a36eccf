"""Iterated local search: optimal on small instances, seeded, anytime within its limit."""

from __future__ import annotations

import time

import numpy as np
import pytest

from orderbench.solvers.tsp.held_karp import held_karp
from orderbench.solvers.tsp.local_search import iterated_local_search
from orderbench.solvers.tsp.tours import dummy_matrix, dummy_penalty, is_permutation, path_length
from tests.solvers._tsp_helpers import euclidean


@pytest.mark.parametrize("n", [8, 11, 14])
@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("start", [0, None])
def test_ils_finds_the_optimum_of_small_instances(n, seed, start):
    """With a few hundred kicks ILS reaches Held-Karp's optimum at n <= 14."""
    d = euclidean(n, 10 * n + seed)
    res = iterated_local_search(d, start, time_limit_s=30, rng=np.random.default_rng(seed),
                                max_kicks=500)
    assert is_permutation(res.order, n) and not res.optimal
    assert res.length == pytest.approx(held_karp(d, start).length, rel=1e-9)


def test_ils_improves_on_its_start_and_keeps_the_start_node():
    """On 300 points the result is a path from the start, shorter than nearest neighbour."""
    from orderbench.solvers.tsp.construct import nearest_neighbour

    d = euclidean(300, 5)
    res = iterated_local_search(d, 17, time_limit_s=30, rng=np.random.default_rng(0),
                                max_kicks=2000)
    assert res.order[0] == 17 and is_permutation(res.order, 300)
    assert res.length < 0.9 * nearest_neighbour(d, 17).length
    assert res.length == pytest.approx(path_length(d, res.order))


def test_ils_same_seed_same_result_and_seeds_matter():
    """With a kick budget the result depends on the seed only."""
    d = euclidean(400, 9)
    runs = [iterated_local_search(d, 0, time_limit_s=60, rng=np.random.default_rng(s),
                                  max_kicks=30).order for s in (4, 4, 5)]
    assert runs[0] == runs[1]
    assert runs[0] != runs[2]


def test_ils_honours_its_time_limit():
    """Without a kick budget the search stops close to the limit, not before."""
    d = euclidean(400, 1)
    t0 = time.perf_counter()
    iterated_local_search(d, 0, time_limit_s=0.6, rng=np.random.default_rng(0))
    elapsed = time.perf_counter() - t0
    assert 0.5 <= elapsed <= 0.6 * 1.1 + 0.5


def test_ils_open_path_never_separates_the_dummy_on_huge_coordinates():
    """Coordinates of 1e7 (near-parallel scale) still give a valid, 2-opt-stable path."""
    d = euclidean(60, 3, scale=1e7)
    res = iterated_local_search(d, 0, time_limit_s=30, rng=np.random.default_rng(1),
                                max_kicks=300)
    assert res.order[0] == 0 and is_permutation(res.order, 60)
    dm = dummy_matrix(d, 0, dummy_penalty(d))
    assert dm[60, 0] == 0.0
    o = res.order
    for i in range(1, 59):  # no improving 2-opt move of the open path is left
        for j in range(i + 1, 59):
            delta = d[o[i - 1], o[j]] + d[o[i], o[j + 1]] - d[o[i - 1], o[i]] - d[o[j], o[j + 1]]
            assert delta > -1e-9 * res.length
