"""The threshold-sweep and priced-group bounds stay below the proven optimum.

Same tolerance as ``test_propagation_bounds.py``: a relative 1e-12 above the optimum at
most (both bounds round themselves down by a relative 1e-9).
"""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest

from orderbench.brute_force import brute_force
from orderbench.generate import generate
from orderbench.problems import make_problem
from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.propagation.bounds.groups import group_bound, kmeans_groups
from orderbench.solvers.propagation.bounds.priced_groups import (GroupedMeetings, PointTree,
                                                                 priced_groups_bound,
                                                                 priced_walk)
from orderbench.solvers.propagation.bounds.threshold import (FAR_TRIPLE_MAX_K, FAR_TRIPLE_MIN_K,
                                                             far_triple_clusters,
                                                             threshold_bound)
from orderbench.solvers.propagation.common import MeetingArrays
from tests.conftest import FAMILY_NAMES, small_instance
from tests.solvers._propagation_helpers import solve_b

REL_TOL = 1e-12
GENERATED = tuple(f for f in FAMILY_NAMES if f != "paper")


def _arrays(instance) -> MeetingArrays:
    return MeetingArrays.from_problem(make_problem(instance, "propagation"))


def _sweep(instance, upper_bound: float, seconds: float = 30.0,
           far_triples: int | None = None) -> float:
    return threshold_bound(_arrays(instance), instance.positions, lower_bound=0.0,
                           upper_bound=upper_bound, deadline_s=time.perf_counter() + seconds,
                           far_triples=far_triples).bound


@pytest.mark.parametrize("family", GENERATED)
@pytest.mark.parametrize("n, seed", [(5, 0), (7, 1), (8, 2), (10, 0), (12, 3), (14, 1)])
@pytest.mark.parametrize("far_triples", [None, 0, 4])
def test_threshold_sweep_proves_at_most_the_exact_dp_optimum(family, n, seed, far_triples):
    """Started far below (0) with an upper bound 50 % above the optimum, the sweeps climb to
    the optimum and never past it: with the far-triple term as the rule sets it (every
    triple at these n), without it, and over 4 clusters per point."""
    inst = generate(family, n, seed)
    opt = solve_b(inst, "exact-dp").cost
    bound = _sweep(inst, 1.5 * opt, far_triples=far_triples)
    assert bound <= opt * (1 + REL_TOL)
    assert bound >= opt * (1 - 1e-6)


def test_far_triple_rule_follows_n_and_the_budget():
    """Every triple where n - 1 <= 30 and the build fits, at most 30 clusters beyond, fewer
    on a short budget, none when not even the smallest table fits."""
    assert far_triple_clusters(3, 60.0) == 0
    assert far_triple_clusters(4, 60.0) == 3
    assert far_triple_clusters(20, 20.0) == 19
    assert far_triple_clusters(50, 84.0) == FAR_TRIPLE_MAX_K
    assert FAR_TRIPLE_MIN_K < far_triple_clusters(50, 40.0) < FAR_TRIPLE_MAX_K
    assert far_triple_clusters(60, 84.0) < far_triple_clusters(50, 84.0)
    assert far_triple_clusters(50, 1e-3) == 0


@pytest.mark.parametrize("family", GENERATED)
@pytest.mark.parametrize("n, seed", [(6, 4), (9, 5), (11, 1)])
@pytest.mark.parametrize("groups", [1, 2, 3])
def test_priced_groups_below_the_optimum_and_above_the_plain_group_dp(family, n, seed, groups):
    """L(lambda) <= optimum for every lambda of the ascent; at lambda = 0 the walk's first
    entries are a path of the plain group DP, so the priced bound is at least that one."""
    inst = generate(family, n, seed)
    opt = solve_b(inst, "exact-dp").cost
    arrays = _arrays(inst)
    priced = priced_groups_bound(arrays, inst.positions, groups=groups, upper_bound=opt,
                                 max_iterations=25, seed=seed)
    plain = group_bound(arrays, inst.positions, seed=seed, groups=groups).bound
    assert priced.bound <= opt * (1 + REL_TOL)
    assert priced.bound >= plain * (1 - 1e-8)


@pytest.mark.parametrize("family", GENERATED)
def test_priced_groups_with_singletons_is_the_optimum(family):
    """With one group per informee no inner meeting is left: the walk is the exact DP."""
    inst = generate(family, 9, 7)
    opt = solve_b(inst, "exact-dp").cost
    res = priced_groups_bound(_arrays(inst), inst.positions, groups=99, upper_bound=opt,
                              max_iterations=3)
    assert res.groups == 8
    assert res.bound == pytest.approx(opt, rel=1e-8)


@pytest.mark.parametrize("family", FAMILY_NAMES)
@pytest.mark.parametrize("n", [3, 4, 5, 6])
def test_both_bounds_below_brute_force(family, n):
    """Against exhaustive enumeration (n <= 6, the paper's example included)."""
    inst = small_instance(family, n, seed=n + 11)
    truth = brute_force(inst, "propagation").cost
    assert _sweep(inst, 2.0 * truth) <= truth * (1 + REL_TOL)
    for groups in (1, 2, inst.n - 1):
        value = priced_groups_bound(_arrays(inst), inst.positions, groups=groups,
                                    upper_bound=truth, max_iterations=20).bound
        assert value <= truth * (1 + REL_TOL), groups


def test_threshold_sweep_stopped_early_is_still_below_the_optimum():
    """A deadline that cuts the sweeps short leaves a smaller, still valid bound; a budget
    too short for the tables leaves the given bound unchanged."""
    inst = generate("uniform", 16, 2)
    opt = solve_b(inst, "exact-dp").cost
    bound = _sweep(inst, opt * 1.3, seconds=0.6)
    assert 0.0 < bound <= opt * (1 + REL_TOL)
    arrays = _arrays(inst)
    skipped = threshold_bound(arrays, inst.positions, lower_bound=0.25, upper_bound=opt,
                              deadline_s=time.perf_counter() + 1e-3)
    assert skipped.bound == 0.25 and skipped.sweeps == 0


def _reference_walk(gm: GroupedMeetings, node_cost, steps: int) -> float:
    """The relaxed walk of :func:`priced_walk` by plain enumeration of every state."""
    m = gm.xy.shape[0]
    cap = {mask: sum(int(gm.sizes[g]) for g in range(gm.r) if mask >> g & 1)
           for mask in range(1 << gm.r)}
    layer = {}
    for t in range(m):
        if gm.from_group[t] == 0:
            layer[(1 << (gm.to_group[t] - 1), t)] = math.hypot(*gm.xy[t]) + node_cost[t]
    for k in range(1, steps):
        nxt: dict[tuple[int, int], float] = {}
        for (mask, q), v in layer.items():
            for t in range(m):
                g = gm.to_group[t] - 1
                f = gm.from_group[t]
                if f != 0 and not mask >> (f - 1) & 1:
                    continue
                if gm.informee[t] == gm.informee[q] or gm.pair[t] == gm.pair[q]:
                    continue
                if mask >> g & 1:
                    if k + 1 > cap[mask]:
                        continue
                    target = mask
                else:
                    target = mask | 1 << g
                d = v + math.dist(gm.xy[q], gm.xy[t]) + node_cost[t]
                if d < nxt.get((target, t), math.inf):
                    nxt[(target, t)] = d
        layer = nxt
    full = (1 << gm.r) - 1
    return min((v for (mask, _), v in layer.items() if mask == full), default=math.inf)


@pytest.mark.parametrize("family, groups", list(itertools.product(GENERATED, [1, 2, 3])))
def test_priced_walk_kd_tree_search_is_exact(family, groups):
    """The k-d tree branch-and-bound gives the same minimum as enumerating every state,
    with random prices of both signs, and its walk makes n - 1 meetings."""
    inst = generate(family, 6, 9)
    labels = kmeans_groups(np.asarray(inst.positions), groups, rng_from_seed(0))
    gm = GroupedMeetings.of(_arrays(inst), labels)
    cost = np.random.default_rng(groups).normal(0.0, 0.2, size=gm.xy.shape[0])
    tree = PointTree.of(gm.xy)
    value, uses = priced_walk(gm.xy, gm.informee, gm.from_group, gm.to_group, gm.pair,
                              gm.sizes, cost, inst.n - 1, tree.order, tree.lo, tree.hi,
                              tree.box, tree.first_leaf)
    assert value == pytest.approx(_reference_walk(gm, cost, inst.n - 1), rel=1e-12, abs=1e-12)
    assert uses.sum() == inst.n - 1
