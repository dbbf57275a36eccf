"""The kit's integer cost scaling: the stated whole-path rounding bound, also on adversarial
matrices whose costs span 1e-6 to 1e6, and its refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orderbench.solvers.kit.integer_costs import INT_SUM_LIMIT, scale_to_integers
from tests.solvers._tsp_helpers import euclidean


def _adversarial(m: int, seed: int, zeros: bool) -> np.ndarray:
    """Asymmetric costs log-uniform in [1e-6, 1e6], optionally with a block of zero arcs
    (as the dummy node of an open path has)."""
    rng = np.random.default_rng(seed)
    c = 10.0 ** rng.uniform(-6.0, 6.0, (m, m))
    np.fill_diagonal(c, 0.0)
    c[0, 1] = 1e-6  # both extremes present whatever the draw
    c[1, 0] = 1e6
    if zeros:
        c[:, -1] = 0.0
    return c


def _true_length(c: np.ndarray, path: np.ndarray) -> float:
    return math.fsum(c[path[:-1], path[1:]].tolist())


def _check_paths(c: np.ndarray, scaled, paths) -> int:
    checked = 0
    for path in paths:
        true = _true_length(c, path)
        error = abs(scaled.path_length(path) - true)
        assert error <= scaled.path_error_bound_rel * true, (path[:5], error, true)
        checked += 1
    return checked


M = 60


# 1e13 and 1e15 units on the largest arc give bounds of 5e-2 and 5e-4 on a 1e12 cost ratio;
# the last value is the most int64 allows on 60 nodes (bound about 6.5e-6).
@pytest.mark.parametrize("units", [1e13, 1e15, INT_SUM_LIMIT // M])
@pytest.mark.parametrize("zeros", [False, True])
@pytest.mark.parametrize("seed", range(3))
def test_bound_holds_on_adversarial_matrices(units, zeros, seed):
    """Random paths, tours, and paths greedily made of the cheapest arcs (where rounding
    hurts most) all stay within the returned relative bound, which is 0.5 * (cost ratio)
    / units and so well below 1 here."""
    m = M
    c = _adversarial(m, seed, zeros)
    scaled = scale_to_integers(c, max_arc_units=units)
    rng = np.random.default_rng(100 + seed)
    paths = [rng.permutation(m) for _ in range(30)]
    paths += [np.append(p, p[0]) for p in paths[:10]]  # closed tours
    # Cheapest-arc walks: from each start always take the cheapest positive arc to an
    # unvisited node (any unvisited node when only zero arcs are left).
    for first in range(0, m, 6):
        walk = [first]
        visited = np.zeros(m, dtype=bool)
        visited[first] = True
        while len(walk) < m:
            row = np.where(visited | (c[walk[-1]] == 0.0), np.inf, c[walk[-1]])
            nxt = int(np.argmin(row)) if np.isfinite(row).any() else int(np.argmin(visited))
            walk.append(nxt)
            visited[nxt] = True
        paths.append(np.array(walk))
    paths.append(np.array([0, 1]))  # the single smallest arc, 1e-6
    assert _check_paths(c, scaled, paths) == len(paths)
    assert scaled.costs.max() == pytest.approx(units, rel=1e-12)  # float scaling: +-1 unit
    assert scaled.path_error_bound_rel == pytest.approx(0.5 * 1e12 / units, rel=1e-9)


def test_too_few_units_for_the_cost_ratio_give_the_honest_bound_one():
    """With OR-Tools' 1e7 units per node a 1e12 cost ratio rounds the smallest arcs to 0:
    the bound says 100 %, and it still holds."""
    c = _adversarial(M, 0, zeros=False)
    scaled = scale_to_integers(c, max_arc_units=1e7 * M)
    assert scaled.path_error_bound_rel == pytest.approx(1.0)
    assert _check_paths(c, scaled, [np.array([0, 1]), np.arange(M)]) == 2


def test_bound_is_attained_so_it_is_not_loose():
    """A half-unit rounding of the smallest arc reaches the bound exactly (to float error)."""
    c = np.array([[0.0, 0.15], [1.0, 0.0]])
    scaled = scale_to_integers(c, max_arc_units=10)  # scale 10: 0.15 -> 1.5 units -> 2
    error = abs(scaled.path_length(np.array([0, 1])) - 0.15) / 0.15
    assert error == pytest.approx(1 / 3, rel=1e-12)
    assert scaled.path_error_bound_rel == pytest.approx(1 / 3, rel=1e-12)


def test_metric_matrices_get_a_small_bound():
    """Uniform points with 1e7 units per node: every path is within the returned bound,
    and that bound is far below 1e-6."""
    d = euclidean(200, 4, scale=1e-6)
    scaled = scale_to_integers(d, max_arc_units=1e7 * 200)
    rng = np.random.default_rng(0)
    assert _check_paths(d, scaled, [rng.permutation(200) for _ in range(20)]) == 20
    assert scaled.path_error_bound_rel < 1e-6
    assert scaled.scale == pytest.approx(1e7 * 200 / d.max())


def test_costs_below_half_a_unit_round_to_zero_and_the_bound_says_so():
    """An arc far below one unit loses all of its cost: the bound is then 1 (100 %)."""
    c = np.array([[0.0, 1e-9], [1.0, 0.0]])
    scaled = scale_to_integers(c, max_arc_units=100)
    assert scaled.costs[0, 1] == 0
    assert scaled.path_error_bound_rel == pytest.approx(1.0)


def test_all_zero_costs_scale_exactly():
    """A zero matrix stays zero, with bound 0."""
    scaled = scale_to_integers(np.zeros((4, 4)), max_arc_units=1e7)
    assert not scaled.costs.any() and scaled.path_error_bound_rel == 0.0


@pytest.mark.parametrize("costs,units,match", [
    (np.array([[0.0, -1.0], [1.0, 0.0]]), 10, "finite and >= 0"),
    (np.array([[0.0, np.nan], [1.0, 0.0]]), 10, "finite and >= 0"),
    (np.zeros((2, 3)), 10, "square"),
    (np.ones((2, 2)), 0, "max_arc_units must be > 0"),
    (np.ones((4, 4)), INT_SUM_LIMIT, "exceed"),
])
def test_bad_input_is_refused(costs, units, match):
    """Negative, NaN, non-square costs and overflowing unit counts are ValueErrors."""
    with pytest.raises(ValueError, match=match):
        scale_to_integers(costs, max_arc_units=units)
