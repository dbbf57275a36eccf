"""Partition crossover (GPX) and the trials of the iterated local search."""

from __future__ import annotations

import numpy as np
import pytest

from orderbench.generate import FAMILIES, generate
from orderbench.problems import make_problem
from orderbench.solvers.tsp.held_karp import held_karp
from orderbench.solvers.tsp.lk_merge import partition_crossover
from orderbench.solvers.tsp.local_search import iterated_local_search
from orderbench.solvers.tsp.tours import is_permutation, path_length, tour_length
from tests.solvers._tsp_helpers import euclidean


def _circle(n: int) -> np.ndarray:
    ang = 2 * np.pi * np.arange(n) / n
    p = np.column_stack([np.cos(ang), np.sin(ang)])
    return np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])


def test_child_takes_the_better_region_of_each_parent():
    """Two tours each spoiled in a different place give the unspoiled (optimal) tour."""
    d = _circle(40)
    a = np.arange(40)
    a[3:6] = a[3:6][::-1]
    b = np.arange(40)
    b[22:26] = b[22:26][::-1]
    child, gain, switched = partition_crossover(d, a, b, 1e-12)
    assert is_permutation(child, 40) and switched >= 1
    assert tour_length(d, child) == pytest.approx(tour_length(d, np.arange(40)), rel=1e-12)
    assert tour_length(d, a) - tour_length(d, child) == pytest.approx(gain, rel=1e-9)


def test_identical_parents_give_a_copy_with_no_gain():
    """Nothing differs: the child is the first parent and no component switches."""
    d = euclidean(30, 2)
    a = np.random.default_rng(0).permutation(30)
    child, gain, switched = partition_crossover(d, a, np.roll(a[::-1], 7), 1e-12)
    assert np.array_equal(child, a) and gain == 0.0 and switched == 0


@pytest.mark.parametrize("seed", range(12))
def test_child_is_a_tour_never_longer_than_its_first_parent(seed):
    """Random pairs (one a mutation of the other, or unrelated): a Hamiltonian cycle,
    length(first) - gain exactly, never longer than the first parent."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(8, 120))
    d = euclidean(n, 100 + seed)
    a = rng.permutation(n)
    b = a.copy()
    for _ in range(int(rng.integers(1, 6))):  # a few segment reversals
        i, j = sorted(rng.choice(n, 2, replace=False))
        b[i:j + 1] = b[i:j + 1][::-1]
    if seed % 3 == 0:
        b = rng.permutation(n)
    for x, y in ((a, b), (b, a)):
        child, gain, switched = partition_crossover(d, x, y, 1e-12)
        assert is_permutation(child, n)
        assert tour_length(d, child) <= tour_length(d, x) + 1e-9
        assert tour_length(d, x) - tour_length(d, child) == pytest.approx(gain, abs=1e-9)
        assert (switched == 0) == (gain == 0.0)


# "paper" has 4 agents only, which Held-Karp answers without any kick.
@pytest.mark.parametrize("family", sorted(set(FAMILIES) - {"paper"}))
def test_trials_reach_the_optimum_of_small_instances_of_every_family(family):
    """Short trials (a restart every 40 kicks, so many merges) still end at Held-Karp's
    optimum on problem A's matrices of every family, near-parallel included."""
    for seed in range(2):
        inst = generate(family, 12, seed=seed)
        d = np.asarray(make_problem(inst, "no-propagation").distance_matrix)
        res = iterated_local_search(d, 0, time_limit_s=30, rng=np.random.default_rng(seed),
                                    max_kicks=600, restart_after=40, restart_kicks=5)
        assert res.order[0] == 0 and is_permutation(res.order, 12)
        assert res.length == pytest.approx(held_karp(d, 0).length, rel=1e-9)
        assert res.stats["trials"] > 1


def test_trials_are_deterministic_for_a_seed_and_a_kick_budget():
    """Restarts and merges happen at fixed kick counts: same seed, same path."""
    d = euclidean(300, 4)
    runs = [iterated_local_search(d, 0, time_limit_s=60, rng=np.random.default_rng(s),
                                  max_kicks=1500, restart_after=100, restart_kicks=10)
            for s in (3, 3)]
    # The stats also time the phases (wall seconds), which differ from run to run.
    counts = [{k: v for k, v in r.stats.items() if not k.endswith("_s")} for r in runs]
    assert runs[0].order == runs[1].order and counts[0] == counts[1]
    assert {"kicks", "trials", "merges", "descent_length"} <= counts[0].keys()
    assert runs[0].stats["trials"] > 2
    assert runs[0].length == pytest.approx(path_length(d, runs[0].order))


def test_trial_options_are_checked():
    """restart_after below 1 and negative restart_kicks are refused by name."""
    d = euclidean(20, 1)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="restart_after"):
        iterated_local_search(d, 0, time_limit_s=1, rng=rng, max_kicks=1, restart_after=0)
    with pytest.raises(ValueError, match="restart_kicks"):
        iterated_local_search(d, 0, time_limit_s=1, rng=rng, max_kicks=1, restart_kicks=-1)
