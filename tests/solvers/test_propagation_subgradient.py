"""The shared subgradient ascent of the priced relaxations (bounds/subgradient.py)."""

from __future__ import annotations

import math
import time

import numpy as np

from orderbench.solvers.propagation.bounds.subgradient import StepRule, ascend, certified_value

RULE = StepRule(theta_start=1.0, patience=2, theta_min=1e-3, min_gap_share=1e-3)


def test_the_certified_value_is_below_the_lagrangian_value():
    prices = np.array([0.0, 0.5, -0.25, 2.0])
    total, bound = certified_value(1.5, prices, upper_bound=4.0)
    assert total == math.fsum([1.5, 0.5, -0.25, 2.0])
    assert total - 1e-8 < bound < total


def test_a_walk_that_informs_everyone_once_stops_the_ascent():
    """g = 0: the walk is a solution, L(lambda) is its cost, nothing is left to gain."""
    informee = np.array([1, 2, 3])
    calls = []

    def walk(node_cost):
        calls.append(node_cost.copy())
        return 2.0, np.ones(3)

    out = ascend(walk, informee, 4, upper_bound=3.0, max_iterations=50,
                 deadline_s=time.perf_counter() + 10, rule=RULE)
    assert out.iterations == 1 and len(calls) == 1
    assert 2.0 - 1e-8 < out.bound < 2.0


def test_prices_rise_on_agents_the_walk_leaves_out_and_the_bound_never_falls():
    """A walk that informs agent 1 twice and agent 2 never: lambda_2 goes up, lambda_1 down,
    and the returned bound is the best of the iterations (here the walk ignores prices, so
    L grows with sum(lambda) = lambda_1 + lambda_2 only through the step)."""
    informee = np.array([1, 1, 2])

    def walk(node_cost):
        return 1.0, np.array([1.0, 1.0, 0.0])

    out = ascend(walk, informee, 3, upper_bound=2.0, max_iterations=3,
                 deadline_s=time.perf_counter() + 10, rule=RULE)
    assert out.iterations == 3
    assert out.prices[0] == 0.0 and out.prices[2] > 0.0 > out.prices[1]
    assert out.bound >= 1.0 - 1e-8


def test_no_walk_stops_at_once_with_the_trivial_bound():
    out = ascend(lambda node_cost: None, np.array([1]), 2, upper_bound=1.0, max_iterations=9,
                 deadline_s=time.perf_counter() + 10, rule=RULE)
    assert out.iterations == 1 and out.bound == 0.0
