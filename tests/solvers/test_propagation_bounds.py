"""Lower bounds for propagation: every relaxation stays below the proven optimum.

Tolerance: a bound may exceed the optimum by at most a relative ``REL_TOL`` = 1e-12.  The
relaxations round themselves down by a relative 1e-9 of the magnitudes they sum, so even
the group DP, which is exact with singleton groups, lands strictly below the verifier's
cost; 1e-12 only absorbs the verifier's own last-bit rounding.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from orderbench.brute_force import brute_force
from orderbench.cli import main
from orderbench.generate import generate
from orderbench.problems import make_problem
from orderbench.solve import solve
from orderbench.solvers.propagation.bounds.candidates import CandidateNodes, in_neighbours
from orderbench.solvers.propagation.bounds.chains import chain_bound
from orderbench.solvers.propagation.bounds.groups import (dp_work, group_bound, group_count,
                                                          kmeans_groups)
from orderbench.solvers.propagation.bounds.lagrangian import lagrangian_bound, walk_bound
from orderbench.solvers.propagation.bounds.neighbour_tree import neighbour_tree_bound
from orderbench.solvers.propagation.bounds.simple import farthest_cluster_bound
from orderbench.solvers.propagation.bounds.solver import Relaxation
from orderbench.solvers.propagation.common import MeetingArrays
from tests.conftest import FAMILY_NAMES, small_instance
from tests.solvers._propagation_helpers import solve_b

REL_TOL = 1e-12
GENERATED = tuple(f for f in FAMILY_NAMES if f != "paper")


def _arrays(instance) -> MeetingArrays:
    return MeetingArrays.from_problem(make_problem(instance, "propagation"))


def _all_relaxations(instance, upper_bound: float) -> dict[str, float]:
    """Every relaxation, the group one with 2, 3 and n - 1 groups (exact for n - 1)."""
    arrays = _arrays(instance)
    cand = CandidateNodes.from_arrays(arrays)
    out = {
        "farthest": farthest_cluster_bound(arrays),
        "tree": neighbour_tree_bound(arrays, upper_bound=upper_bound, max_iterations=100).bound,
        "lagrangian": lagrangian_bound(cand, in_neighbours(cand, 4), upper_bound=upper_bound,
                                       max_iterations=60, deadline_s=math.inf).bound,
        "lagrangian-all-arcs": lagrangian_bound(cand, in_neighbours(cand, cand.size),
                                                upper_bound=upper_bound, max_iterations=60,
                                                deadline_s=math.inf).bound,
    }
    for r in (2, 3, instance.n - 1):
        out[f"groups-{r}"] = group_bound(arrays, instance.positions, seed=1, groups=r).bound
    out["chains"] = chain_bound(arrays).bound
    out["chains-every-agent"] = chain_bound(arrays, candidates=instance.n).bound
    out["chains-capped"] = chain_bound(arrays, upper_bound=upper_bound).bound
    return out


@pytest.mark.parametrize("family", GENERATED)
@pytest.mark.parametrize("n", [5, 6, 7, 8, 9, 10])
@pytest.mark.parametrize("seed", [0, 1])
def test_every_relaxation_below_exact_dp_optimum(family, n, seed):
    """Each relaxation (and the solver's reported bound) is at most the exact-dp optimum."""
    inst = generate(family, n, seed)
    opt = solve_b(inst, "exact-dp")
    assert opt.status == "optimal"
    for name, value in _all_relaxations(inst, opt.cost).items():
        assert math.isfinite(value) and value >= 0.0, name
        assert value <= opt.cost * (1 + REL_TOL), f"{name}: {value!r} > optimum {opt.cost!r}"
    rec = solve_b(inst, "lower-bound", time_limit_s=10.0)
    assert rec.bound <= opt.cost * (1 + REL_TOL)


@pytest.mark.parametrize("family", FAMILY_NAMES)
@pytest.mark.parametrize("n", [2, 3, 4, 5, 6])
def test_every_relaxation_below_brute_force(family, n):
    """Against exhaustive enumeration (n <= 6, the paper's example included)."""
    inst = small_instance(family, n, seed=n + 3)
    truth = brute_force(inst, "propagation")
    for name, value in _all_relaxations(inst, truth.cost).items():
        assert value <= truth.cost * (1 + REL_TOL), f"{name}: {value!r} > optimum {truth.cost!r}"


@pytest.mark.parametrize("family", GENERATED)
def test_group_relaxation_with_singleton_groups_is_the_optimum(family):
    """With one group per informee the group DP is the exact problem: it finds the optimum."""
    inst = generate(family, 9, 4)
    opt = solve_b(inst, "exact-dp")
    res = group_bound(_arrays(inst), inst.positions, seed=0, groups=99)
    assert res.groups == 8
    assert res.bound == pytest.approx(opt.cost, rel=1e-8)


def test_fewer_groups_never_give_more_than_the_optimum_and_more_groups_help_here():
    """On a clustered instance the bound grows from 1 group to singletons (the exact value)."""
    inst = generate("clustered", 9, 2)
    arrays = _arrays(inst)
    values = [group_bound(arrays, inst.positions, seed=0, groups=r).bound for r in (1, 8)]
    assert values[0] < values[1]


def test_group_count_follows_the_budget():
    """r grows with the work budget and never exceeds n - 1."""
    assert group_count(12, 132, budget=1e12) == 11
    small = group_count(50, 2450, budget=1e8)
    large = group_count(50, 2450, budget=1e10)
    assert 1 <= small < large <= 49
    assert dp_work(large, 2450) <= 1e10 < dp_work(large + 1, 2450)
    assert group_count(500, 249500, budget=2e9) == 1


def test_kmeans_groups_cover_every_label():
    """Agent 0 alone in group 0; groups 1..r all non-empty; deterministic per generator."""
    pos = generate("clustered", 40, 3).positions
    labels = kmeans_groups(pos, 6, np.random.default_rng(7))
    assert labels[0] == 0 and (labels[1:] >= 1).all()
    assert set(labels[1:].tolist()) == set(range(1, 7))
    again = kmeans_groups(pos, 6, np.random.default_rng(7))
    assert (labels == again).all()


def test_in_neighbours_floor_bounds_every_left_out_predecessor():
    """Listed predecessors are admissible and sorted; every admissible one left out is at
    least ``floor`` away (what makes the sparse step Lagrangian valid)."""
    cand = CandidateNodes.from_arrays(_arrays(generate("uniform", 8, 5)))
    nb = in_neighbours(cand, 3)
    d = np.hypot(*(cand.xy[:, None, :] - cand.xy[None, :, :]).transpose(2, 0, 1))
    for q in range(cand.size):
        listed = [p for p in nb.nodes[q] if p >= 0]
        assert np.all(np.diff(nb.dist[q, :len(listed)]) >= 0)
        for p in range(cand.size):
            twin = cand.informer[p] == cand.informee[q] and cand.informee[p] == cand.informer[q]
            admissible = p != q and cand.informee[p] != cand.informee[q] and not twin
            if p in listed:
                assert admissible
            elif admissible:
                assert d[p, q] >= nb.floor[q]


def test_walk_rebuild_is_independent_of_the_checkpoint_spacing():
    """The minimising walk's value and visits are the same whatever the block size, and the
    walk makes exactly n - 1 visits."""
    inst = generate("ring", 9, 2)
    cand = CandidateNodes.from_arrays(_arrays(inst))
    nb = in_neighbours(cand, 5)
    cost = np.random.default_rng(0).random(cand.size) * -0.1
    steps = inst.n - 1
    results = [walk_bound(cand.informer, cand.informee, cand.xy, nb.nodes, nb.dist, nb.floor,
                          cost, steps, block) for block in (1, 3, steps)]
    for value, visits in results:
        assert value == results[0][0]
        assert (visits == results[0][1]).all()
        assert visits.sum() == steps


def test_neighbour_tree_ascent_improves_on_the_plain_tree():
    """The multipliers lift the bound above the nearest-neighbour tree (mu = 0)."""
    inst = generate("uniform", 12, 1)
    res = neighbour_tree_bound(_arrays(inst), upper_bound=solve_b(inst, "exact-dp").cost)
    assert res.bound > res.plain_bound > 0.0


def test_farthest_cluster_is_the_largest_nearest_cluster_distance():
    """Hand-checked on the paper's example: the max over informees of the closest u_ij."""
    inst = generate("paper", 4, 0)
    pts = np.asarray(inst.meeting_points)
    expected = max(min(math.hypot(*pts[i, j]) for i in range(4) if i != j) for j in (1, 2, 3))
    assert farthest_cluster_bound(_arrays(inst)) == pytest.approx(expected, rel=1e-15)


def test_solver_reports_a_verified_solution_and_every_relaxation():
    """``lower-bound`` returns local search's solution, the max bound, and each value."""
    inst = generate("clustered", 14, 0)
    rec = solve_b(inst, "lower-bound", time_limit_s=10.0)
    assert rec.status in ("feasible", "optimal")
    assert 0.0 < rec.bound <= rec.cost
    values = {r.value: rec.stats[f"bound_{r.value}"] for r in Relaxation}
    assert rec.bound == pytest.approx(max(values.values()), rel=1e-12)
    assert rec.stats["best_relaxation"] in values


@pytest.mark.parametrize("option, value", [("upper_bound_time_share", 1.5),
                                           ("tree_iterations", -1), ("neighbours_k", 0)])
def test_solver_names_a_bad_option(option, value):
    """A bad option ends as status error with a one-line message naming it."""
    rec = solve(generate("uniform", 6, 0), "propagation", "lower-bound", time_limit_s=5.0,
                options={option: value})
    assert rec.status == "error"
    assert option in rec.message and "\n" not in rec.message


def test_solver_is_listed(capsys):
    """``orderbench solvers`` shows lower-bound as a propagation solver with a bound."""
    assert main(["solvers", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert rows["lower-bound"]["problems"] == ["propagation"]
    assert rows["lower-bound"]["returns_bound"] is True


def test_group_relaxation_grows_r_while_time_allows():
    """From r = 1 (a budget of one evaluation) the group count grows to n - 1 when time is
    ample, ending at the exact optimum; without a deadline it stays at the start."""
    import time

    inst = generate("uniform", 9, 6)
    arrays = _arrays(inst)
    opt = solve_b(inst, "exact-dp")
    fixed = group_bound(arrays, inst.positions, seed=0, budget=1.0)
    grown = group_bound(arrays, inst.positions, seed=0, budget=1.0,
                        deadline_s=time.perf_counter() + 600.0)
    assert fixed.largest_tried == 1
    assert grown.largest_tried == 8
    assert grown.bound == pytest.approx(opt.cost, rel=1e-8)


def test_solver_reports_the_solution_and_each_relaxation_as_progress():
    """lower-bound reports its local-search solution as the incumbent and each improving
    relaxation as a bound; the last bound is the returned one (docs/spec.md §10)."""
    from orderbench.progress import Progress
    from orderbench.solvers.propagation.bounds.solver import PropagationLowerBound

    inst = generate("clustered", 20, 1)
    progress = Progress()
    res = PropagationLowerBound().solve(make_problem(inst, "propagation"), time_limit_s=4.0,
                                        seed=0, progress=progress)
    trace = progress.trace()
    assert len(trace.incumbents) == 1
    assert trace.incumbents[-1].value == pytest.approx(res.objective, rel=1e-12)
    assert trace.bounds and trace.bounds[-1].value == pytest.approx(res.bound, rel=1e-12)
    assert [p.value for p in trace.bounds] == sorted(p.value for p in trace.bounds)
