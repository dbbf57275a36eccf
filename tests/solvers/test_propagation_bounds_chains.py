"""The informer-chain relaxation (``bounds/chains.py``): its chain distances against plain
enumeration, its bound against the optimum, and what its shortcuts may and may not change.

The bound's validity against ``exact-dp`` and brute force on every family is checked with
the other relaxations in ``test_propagation_bounds.py``; here the parts it is built from.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from orderbench.brute_force import brute_force
from orderbench.generate import generate
from orderbench.problems import make_problem
from orderbench.solvers.propagation.bounds import chains as chains_module
from orderbench.solvers.propagation.bounds.chains import (chain_bound, chain_distances,
                                                          single_chain_bound)
from orderbench.solvers.propagation.bounds.simple import farthest_cluster_bound
from orderbench.solvers.propagation.common import MeetingArrays
from tests.conftest import FAMILY_NAMES, small_instance
from tests.solvers._propagation_helpers import solve_b

REL_TOL = 1e-12
GENERATED = tuple(f for f in FAMILY_NAMES if f != "paper")


def _arrays(instance) -> MeetingArrays:
    return MeetingArrays.from_problem(make_problem(instance, "propagation"))


def _enumerated_chains(arrays: MeetingArrays) -> np.ndarray:
    """Shortest chain to every node by enumerating every chain of distinct agents from 0."""
    n = arrays.n
    pts, can = arrays.points, arrays.can_meet
    best = np.full((n, n), np.inf)
    for length in range(1, n):
        for agents in itertools.permutations(range(1, n), length):
            chain = (0, *agents)
            if not all(can[a, b] for a, b in zip(chain, chain[1:])):
                continue
            nodes = [pts[a, b] for a, b in zip(chain, chain[1:])]
            cost = math.hypot(*nodes[0]) + sum(math.hypot(*(q - p)) for p, q in zip(nodes, nodes[1:]))
            last = (chain[-2], chain[-1])
            best[last] = min(best[last], cost)
    return best


def _bellman_ford_chains(arrays: MeetingArrays, blocked=()) -> np.ndarray:
    """The same labels by plain Bellman-Ford over the arcs ``(x, y) -> (y, z)``, z not x,
    y not blocked; no node has a blocked informer."""
    n = arrays.n
    pts, can = arrays.points, arrays.can_meet
    label = np.full((n, n), np.inf)
    for j in range(1, n):
        if can[0, j]:
            label[0, j] = math.hypot(*pts[0, j])
    for _ in range(n * n):
        changed = False
        for x, y, z in itertools.product(range(n), range(1, n), range(1, n)):
            if z in (x, y) or y in blocked or not can[y, z] or not math.isfinite(label[x, y]):
                continue
            value = label[x, y] + math.hypot(*(pts[y, z] - pts[x, y]))
            if value < label[y, z]:
                label[y, z], changed = value, True
        if not changed:
            break
    return label


@pytest.mark.parametrize("family", FAMILY_NAMES)
@pytest.mark.parametrize("n", [2, 4, 6])
def test_chain_distances_match_bellman_ford_and_stay_below_every_chain(family, n):
    """Dijkstra's chain labels equal Bellman-Ford's, and are at most the shortest chain of
    distinct agents (the relaxation also admits chains that inform an agent twice)."""
    arrays = _arrays(small_instance(family, n, seed=n + 1))
    got = chain_distances(arrays)
    want = _bellman_ford_chains(arrays)
    assert (np.isfinite(got) == np.isfinite(want)).all()
    finite = np.isfinite(want)
    assert got[finite] == pytest.approx(want[finite], rel=1e-12)
    simple = _enumerated_chains(arrays)
    reached = np.isfinite(simple)
    assert (got[reached] <= simple[reached] * (1 + 1e-12)).all()


@pytest.mark.parametrize("family", GENERATED)
def test_blocked_chains_match_bellman_ford_and_only_rise(family):
    """Chains that may not pass through agents 2 and 4 (they may only end there): equal to
    Bellman-Ford with the same rule, and never below the free labels."""
    arrays = _arrays(generate(family, 7, 2))
    blocked = np.zeros(7, dtype=np.bool_)
    blocked[[2, 4]] = True
    got = chain_distances(arrays, blocked=blocked)
    want = _bellman_ford_chains(arrays, blocked=(2, 4))
    assert (np.isfinite(got) == np.isfinite(want)).all()
    finite = np.isfinite(want)
    assert got[finite] == pytest.approx(want[finite], rel=1e-12)
    assert not np.isfinite(got[[2, 4], :]).any()
    free = chain_distances(arrays)
    assert (got[finite] >= free[finite] * (1 - 1e-12)).all()


@pytest.mark.parametrize("family", GENERATED)
def test_single_chain_is_at_least_the_farthest_cluster(family):
    """A chain to a node is at least the straight line to it (triangle inequality)."""
    arrays = _arrays(generate(family, 12, 3))
    single = single_chain_bound(chain_distances(arrays))
    assert single >= farthest_cluster_bound(arrays) * (1 - 1e-9)


def test_two_agents_give_the_optimum():
    """n = 2: the only solution is the meeting (0, 1), which is the single chain."""
    inst = small_instance("uniform", 2, seed=3)
    truth = brute_force(inst, "propagation")
    res = chain_bound(_arrays(inst))
    assert res.bound == pytest.approx(truth.cost, rel=1e-8)
    assert res.bound <= truth.cost


@pytest.mark.parametrize("family", GENERATED)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sets_of_every_agent_stay_below_the_optimum_and_lift_the_single_chain(family, seed):
    """n = 9 with every agent a candidate (sets up to all 8): below exact-dp's optimum, at
    least the single chain, and the agents reported are the candidates'."""
    inst = generate(family, 9, seed)
    opt = solve_b(inst, "exact-dp").cost
    res = chain_bound(_arrays(inst), candidates=8)
    assert res.single_chain <= res.bound <= opt * (1 + REL_TOL)
    assert set(res.agents) <= set(range(1, 9)) and res.sets >= 28


@pytest.mark.parametrize("family", GENERATED)
def test_fewer_jump_sources_only_lower_the_bound(family, monkeypatch):
    """With one exact jump source (the rest through the next label) the bound is valid and at
    most the one with every source."""
    inst = generate(family, 10, 5)
    arrays = _arrays(inst)
    full = chain_bound(arrays, candidates=6).bound
    monkeypatch.setattr(chains_module, "MAX_SOURCES", 1)
    sparse = chain_bound(arrays, candidates=6).bound
    assert sparse <= full * (1 + 1e-12)
    assert sparse <= solve_b(inst, "exact-dp").cost * (1 + REL_TOL)


def test_the_cap_only_lowers_values_to_it():
    """Capped at a value below the uncapped bound, the bound is that value (never above);
    capped above it, the bound is unchanged."""
    arrays = _arrays(generate("clustered", 10, 1))
    free = chain_bound(arrays).bound
    assert chain_bound(arrays, upper_bound=0.5 * free).bound <= 0.5 * free
    assert chain_bound(arrays, upper_bound=2.0 * free).bound == pytest.approx(free, rel=1e-12)


def test_a_spent_deadline_leaves_the_single_chain():
    """With no time left no set is evaluated: the bound is the single chain's."""
    arrays = _arrays(generate("uniform", 12, 0))
    res = chain_bound(arrays, deadline_s=0.0)
    assert res.sets == 0 and res.bound == res.single_chain > 0.0


def test_sets_lift_the_bound_on_a_clustered_instance():
    """Where far agents sit in different clusters, the chains to two or more of them in
    time order prove much more than the single chain (clustered n = 12, seed 0)."""
    inst = generate("clustered", 12, 0)
    res = chain_bound(_arrays(inst))
    assert len(res.agents) >= 2
    assert res.bound > 1.2 * res.single_chain
