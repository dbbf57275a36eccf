"""Polyak-step subgradient ascent on "each agent is informed exactly once" prices.

The step Lagrangian (:mod:`.lagrangian`) and the priced group DP (:mod:`.priced_groups`)
relax the same constraints the same way: for prices ``lambda`` (one per agent, agent 0's
fixed at 0), a relaxed walk minimises ``length - sum_k lambda_{informee_k}``, and
``L(lambda) = walk value + sum_j lambda_j`` is at most the cost of every solution (for a
solution the price terms cancel).  This module is the ascent both share:

- the certified value: ``L(lambda)`` lowered by a relative 1e-9 of the magnitudes it sums
  (plus 1e-12), so float rounding cannot lift it above a verified cost;
- the subgradient ``g_j = 1 - (how often the walk informs j)``, ``g_0 = 0``;
- the Polyak step ``theta (UB - L) / ||g||^2``, with ``UB - L`` floored at
  ``min_gap_share * UB`` (a walk at the upper bound still moves), and ``theta`` halved after
  ``patience`` iterations without a better bound;
- stopping when ``g = 0`` (the walk informs every agent once: it is a solution), ``theta``
  falls below ``theta_min``, ``max_iterations`` are done or another iteration, as long as
  the last one, would end after ``deadline_s`` (``time.perf_counter`` time).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: A relaxed walk for the given node prices: its value and how often it uses each
#: candidate meeting (None: no walk, the ascent stops).
WalkOracle = Callable[[NDArray[np.float64]], "tuple[float, NDArray[np.float64]] | None"]


@dataclass(frozen=True)
class StepRule:
    """The Polyak step's scale: start, halving patience, floor, and the floor of UB - L."""

    theta_start: float
    patience: int
    theta_min: float
    min_gap_share: float


@dataclass(frozen=True)
class AscentOutcome:
    """The best certified ``L(lambda)`` (0 at worst), the iterations run and the last prices."""

    bound: float
    iterations: int
    prices: NDArray[np.float64]


def certified_value(walk_value: float, prices: NDArray[np.float64],
                    upper_bound: float) -> tuple[float, float]:
    """``(L(lambda), L(lambda) rounded down)`` for a walk of value ``walk_value``."""
    total = float(walk_value) + math.fsum(prices[1:].tolist())
    slack = 1e-9 * (abs(float(walk_value)) + float(np.abs(prices).sum()) + upper_bound) + 1e-12
    return total, total - slack


def ascend(walk: WalkOracle, informee: NDArray[np.int64], n: int, *, upper_bound: float,
           max_iterations: int, deadline_s: float, rule: StepRule,
           prices: NDArray[np.float64] | None = None) -> AscentOutcome:
    """Run the ascent (module docstring) from ``prices`` (zeros if None).

    ``walk(node_cost)`` gets the price of each candidate meeting, ``-lambda[informee]``,
    and returns the walk's value and the number of times it uses each meeting."""
    lam = np.zeros(n) if prices is None else np.array(prices, dtype=np.float64)
    best = 0.0
    theta = rule.theta_start
    stall = 0
    it = 0
    for it in range(1, max_iterations + 1):
        began = time.perf_counter()
        found = walk(np.ascontiguousarray(-lam[informee]))
        if found is None:
            break
        value, uses = found
        total, bound = certified_value(value, lam, upper_bound)
        if bound > best:
            best = bound
            stall = 0
        else:
            stall += 1
            if stall >= rule.patience:
                theta *= 0.5
                stall = 0
        g = 1.0 - np.bincount(informee, weights=uses, minlength=n)
        g[0] = 0.0
        norm2 = float(g @ g)
        # Another iteration takes about as long as this one: stop if it would end late.
        now = time.perf_counter()
        if norm2 == 0.0 or theta < rule.theta_min or now + (now - began) > deadline_s:
            break
        lam += theta * max(upper_bound - total, rule.min_gap_share * upper_bound) / norm2 * g
    return AscentOutcome(max(best, 0.0), it, lam)
