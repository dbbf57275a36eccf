"""OR-Tools routing on the TSP core: the open path model and the integer scaling bound."""

from __future__ import annotations

import numpy as np
import pytest

from orderbench.solvers.tsp.held_karp import held_karp
from orderbench.solvers.tsp.routing import ROUNDING_UNITS, integer_costs, solve_tsp_routing
from orderbench.solvers.tsp.tours import is_permutation, path_length
from tests.solvers._tsp_helpers import euclidean


@pytest.mark.parametrize("scale", [1e-6, 1.0, 1e9])
def test_integer_costs_keep_whole_path_rounding_below_1e6_relative(scale):
    """For any path the rounded length differs from the true one by < 1e-6 relative."""
    d = euclidean(200, 4, scale=scale)
    scaled = integer_costs(d)
    costs, s = scaled.costs, scaled.scale
    assert costs.max() <= ROUNDING_UNITS * 200 + 1
    rng = np.random.default_rng(0)
    for _ in range(20):
        path = rng.permutation(200)
        true = path_length(d, path)
        rounded = costs[path[:-1], path[1:]].sum() / s
        assert abs(rounded - true) <= 1e-6 * true


@pytest.mark.parametrize("start", [0, 4, None])
def test_routing_open_path_starts_at_start_and_ends_anywhere(start):
    """Small instances: OR-Tools finds the optimum with the start fixed and a free end."""
    for seed in range(3):
        d = euclidean(9, seed)
        res = solve_tsp_routing(d, start, time_limit_s=0.3)
        assert is_permutation(res.order, 9)
        assert res.order[0] == (0 if start is None else start)
        assert res.length == pytest.approx(held_karp(d, start).length, rel=1e-9)


def test_routing_rejects_unknown_metaheuristic():
    """A misspelt metaheuristic is a ValueError, not an OR-Tools crash."""
    with pytest.raises(ValueError, match="metaheuristic"):
        solve_tsp_routing(euclidean(6, 0), 0, time_limit_s=0.2, metaheuristic="NOPE")
