"""The GTSP solver of problem B: reduction, engines, restoration and the solver itself."""

from __future__ import annotations

import itertools
import sys

import numpy as np
import pytest

from orderbench.generate import generate
from orderbench.problems import make_problem
from orderbench.solve import solve
from orderbench.solvers.propagation.common import (
    MeetingArrays,
    Sequence,
    is_valid_sequence,
    sequence_cost,
)
from orderbench.solvers.propagation.greedy import greedy_sequence
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.propagation.gtsp import GtspEngine, TrialStart, engine_function
from orderbench.solvers.propagation.gtsp_glns import (
    candidate_table,
    lns_iterations,
    point_table,
    random_insertion,
    solve_gtsp_glns,
    stalled,
)
from orderbench.solvers.propagation.gtsp_lkh import arc_scale, noon_bean_matrix
from orderbench.solvers.propagation.gtsp_polish import polish_trials, restore
from orderbench.solvers.kit.integer_costs import scale_to_integers
from orderbench.solvers.propagation.gtsp_reduction import build_reduction
from tests.conftest import FAMILY_NAMES, small_instance
from tests.solvers._propagation_helpers import (
    only_via_relay_instance,
    partly_parallel_instance,
    solve_b,
)

ENGINES = [e.value for e in GtspEngine]
#: Import name of the optional package each engine needs (the others need nothing extra).
ENGINE_PACKAGE = {"pyvrp": "pyvrp", "lkh": "elkai"}


def _needs(engine: str) -> None:
    """Skip the test when the engine's optional package is not installed here."""
    if engine in ENGINE_PACKAGE:
        pytest.importorskip(ENGINE_PACKAGE[engine])


def _arrays(instance) -> MeetingArrays:
    return MeetingArrays.from_problem(make_problem(instance, "propagation"))


def _start(arrays: MeetingArrays) -> Sequence:
    return greedy_sequence(arrays, breadth=8, reoptimise_informers=True)


def _relaxation_optimum(arrays: MeetingArrays) -> float:
    """Brute-force optimum of the GTSP relaxation: every order, informers without precedence."""
    n = arrays.n
    best = np.inf
    for order in itertools.permutations(range(1, n)):
        # Shortest path through the layers C_j1, C_j2, ...: any informer that can meet j.
        prev_pts = np.zeros((1, 2))
        prev_cost = np.zeros(1)
        for j in order:
            pts = arrays.points[np.flatnonzero(arrays.can_meet[:, j]), j]
            legs = np.hypot(pts[:, None, 0] - prev_pts[None, :, 0],
                            pts[:, None, 1] - prev_pts[None, :, 1])
            prev_cost = np.min(prev_cost[None, :] + legs, axis=1)
            prev_pts = pts
        best = min(best, float(prev_cost.min()))
    return best


def test_reduction_has_one_cluster_per_informee():
    """Full reduction: clusters C_1..C_{n-1}, node (i, j) at u_ij, every candidate present."""
    arrays = _arrays(generate("uniform", 7, 0))
    red = build_reduction(arrays, _start(arrays), None)
    clusters = red.clusters()
    assert [int(red.informees[c[0] - 1]) for c in clusters] == list(range(1, 7))
    assert sum(len(c) for c in clusters) == int(arrays.can_meet[:, 1:].sum()) == red.num_nodes - 1
    q = 5
    assert np.allclose(red.points[q + 1], arrays.points[red.informers[q], red.informees[q]])
    dist = red.arc_lengths()
    assert np.all(dist[:, 0] == 0.0) and dist[0, 3] > 0.0  # open path: returning is free


def test_reduced_clusters_keep_the_start_path():
    """With few candidates per cluster the start sequence is still a path of the GTSP."""
    arrays = _arrays(generate("clustered", 12, 2))
    start = _start(arrays)
    red = build_reduction(arrays, start, 2)
    assert all(len(c) <= 3 for c in red.clusters())
    path = red.path_of(start)
    assert red.path_length(path) == pytest.approx(start.cost, rel=1e-12)
    assert red.informee_order(path).tolist() == start.order.tolist()


def test_integer_rounding_stays_within_its_bound():
    """A path's rounded length is within half a unit per arc (kit's stated bound) of its length."""
    arrays = _arrays(generate("uniform", 8, 1))
    red = build_reduction(arrays, _start(arrays), None)
    dist = red.arc_lengths()
    scaled = scale_to_integers(dist, max_arc_units=1000)
    rng = np.random.default_rng(0)
    for _ in range(20):
        path = [0] + [int(rng.choice(c)) for c in red.clusters()]
        true = sum(dist[a, b] for a, b in itertools.pairwise(path))
        rounded = sum(int(scaled.costs[a, b]) for a, b in itertools.pairwise(path)) / scaled.scale
        assert abs(rounded - true) <= 0.5 * (len(path) - 1) / scaled.scale + 1e-12
        assert abs(rounded - true) <= scaled.path_error_bound_rel * true + 1e-12
    with pytest.raises(ValueError, match="max_arc_units"):
        scale_to_integers(dist, max_arc_units=0)


@pytest.mark.parametrize("seed", range(4))
def test_full_gtsp_relaxation_is_a_lower_bound(seed):
    """The relaxation over all candidates (precedence dropped) never exceeds opt(B)."""
    inst = generate("uniform", 6, seed)
    relaxed = _relaxation_optimum(_arrays(inst))
    opt = solve(inst, "propagation", "exact-dp", time_limit_s=30, seed=0)
    assert opt.status == "optimal"
    assert relaxed <= opt.cost + 1e-9


def test_relaxation_loses_the_precedence():
    """Dropping the precedence is a real relaxation: strictly below opt(B) on some instance."""
    gaps = []
    for seed in range(4):
        inst = generate("uniform", 6, seed)
        opt = solve(inst, "propagation", "exact-dp", time_limit_s=30, seed=0).cost
        gaps.append(opt - _relaxation_optimum(_arrays(inst)))
    assert max(gaps) > 1e-6


def test_noon_bean_tour_pays_the_gtsp_path_plus_constants():
    """The canonical ATSP tour of a GTSP path costs its rounded length plus (K + 1) M."""
    arrays = _arrays(generate("uniform", 6, 3))
    red = build_reduction(arrays, _start(arrays), None)
    matrix, node_map = noon_bean_matrix(red)
    clusters = red.clusters()
    dist = red.arc_lengths()
    rounded = np.rint(dist * arc_scale(dist, len(clusters))).astype(np.int64)
    big_m = int(rounded.max()) * (len(clusters) + 2)
    position = {node: q for q, node in enumerate(node_map)}
    rng = np.random.default_rng(1)
    for _ in range(5):
        path = [int(rng.choice(c)) for c in clusters]
        tour = [0]
        for c, entry in zip(clusters, path):  # enter at the chosen node, run around the cycle
            members = [int(v) for v in c]
            k = members.index(entry)
            tour.extend(position[v] for v in members[k:] + members[:k])
        cost = sum(int(matrix[a, b]) for a, b in itertools.pairwise(tour + [0]))
        legs = sum(int(rounded[a, b]) for a, b in itertools.pairwise([0, *path]))
        assert cost == legs + (len(clusters) + 1) * big_m


@pytest.mark.parametrize("engine", ENGINES)
def test_each_engine_returns_a_gtsp_path(engine):
    """Every engine's raw answer visits each cluster exactly once."""
    _needs(engine)
    arrays = _arrays(generate("uniform", 8, 4))
    start = _start(arrays)
    red = build_reduction(arrays, start, None)
    path = engine_function(GtspEngine(engine))(red, time_limit_s=0.5, seed=0,
                                               initial_path=red.path_of(start))
    assert path is not None
    assert sorted(int(red.informees[v - 1]) for v in path) == list(range(1, 8))
    restored = restore(arrays, red.informee_order(path))
    assert is_valid_sequence(arrays, restored.informers, restored.order)


@pytest.mark.parametrize("engine", ["glns", "ortools"])
def test_precedence_engines_keep_informers_informed(engine):
    """glns and ortools model the precedence: their raw path is a valid meeting sequence."""
    arrays = _arrays(only_via_relay_instance())
    start = _start(arrays)
    red = build_reduction(arrays, start, None)
    path = engine_function(GtspEngine(engine))(red, time_limit_s=0.5, seed=0,
                                               initial_path=red.path_of(start))
    informers = red.informers[np.array(path) - 1]
    order = red.informees[np.array(path) - 1]
    assert is_valid_sequence(arrays, informers, order)


def test_glns_kernel_is_seeded_and_never_worsens_the_best():
    """Same seed, same iterations, same path; the best never gets longer than the start."""
    arrays = _arrays(generate("ring", 15, 0))
    start = _start(arrays)
    red = build_reduction(arrays, start, None)
    points, (cand, ncand) = point_table(red, arrays.n), candidate_table(red, arrays.n)
    results = []
    for _ in range(2):
        cur_o, cur_i = start.order.copy(), start.informers.copy()
        best_o, best_i = cur_o.copy(), cur_i.copy()
        _, best_cost, _ = lns_iterations(points, cand, ncand, cur_o, cur_i, best_o, best_i,
                                         200, 5, 0.01, 42)
        assert is_valid_sequence(arrays, best_i, best_o)
        results.append((best_o.tolist(), best_i.tolist(), best_cost))
    assert results[0] == results[1]
    assert results[0][2] <= start.cost + 1e-12


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_random_insertion_is_a_valid_seeded_path(family):
    """A random-insertion path keeps the precedence on every family (also where agent 0
    meets only some agents), and a seed gives the same path."""
    for inst in (small_instance(family, 15, 1), only_via_relay_instance(),
                 partly_parallel_instance()):
        arrays = _arrays(inst)
        red = build_reduction(arrays, _start(arrays), None)
        cand, ncand = candidate_table(red, arrays.n)
        informees = np.arange(1, arrays.n, dtype=np.int64)
        paths = [random_insertion(arrays.points, cand, ncand, informees, seed)
                 for seed in (3, 3, 4, 5)]
        for order, informers in paths:
            assert sorted(order.tolist()) == informees.tolist()
            assert is_valid_sequence(arrays, informers, order)
        assert paths[0][0].tolist() == paths[1][0].tolist()
        assert paths[0][1].tolist() == paths[1][1].tolist()


def test_random_insertion_seeds_give_different_paths():
    """The trial starts are diverse: five seeds, more than one path."""
    arrays = _arrays(generate("uniform", 15, 1))
    red = build_reduction(arrays, _start(arrays), None)
    cand, ncand = candidate_table(red, arrays.n)
    informees = np.arange(1, arrays.n, dtype=np.int64)
    orders = {tuple(random_insertion(arrays.points, cand, ncand, informees, seed)[0].tolist())
              for seed in range(5)}
    assert len(orders) > 1


def test_polish_trials_start_each_trial_where_told():
    """After each stall a new trial starts from ``next_start()``; the best of all trials is
    returned (never worse than the first start), until the deadline."""
    arrays = _arrays(generate("ring", 40, 0))
    first = _start(arrays)
    red = build_reduction(arrays, first, None)
    cand, ncand = candidate_table(red, arrays.n)
    rng = np.random.default_rng(0)
    starts = []

    def next_start():
        order, informers = random_insertion(arrays.points, cand, ncand, first.order,
                                            int(rng.integers(2**31 - 1)))
        starts.append(Sequence(order, informers, sequence_cost(arrays, informers, order)))
        return starts[-1]

    stats: dict = {}
    best, rounds = polish_trials(arrays, first, Deadline(1.5), rng, 2, next_start, stats=stats)
    assert stats["restarts"] == len(starts) >= 1
    assert stats["stopped_by"] == "time" and rounds >= 3 * (len(starts) + 1)
    assert best.cost <= first.cost
    assert is_valid_sequence(arrays, best.informers, best.order)
    assert best.cost == pytest.approx(sequence_cost(arrays, best.informers, best.order))


@pytest.mark.parametrize("trial_start", [t.value for t in TrialStart])
def test_every_trial_start_restarts_and_is_verified(trial_start):
    """Above n = 30 the polish restarts after stalls from either kind of start."""
    rec = solve_b(generate("ring", 40, 0), "gtsp", time_limit_s=2.0, trial_start=trial_start,
                  stall_rounds=3)
    assert rec.status == "feasible"
    assert rec.stats["polish_restarts"] >= 1
    assert rec.cost <= rec.stats["start_cost"]


def test_glns_stall_rule():
    """The engine stalls only after a fifth of its limit, and only when its best improved
    by less than 0.5 % since half of the time so far."""
    history = [(0.5, 2.0), (1.0, 1.9), (2.0, 1.895), (4.0, 1.894)]
    assert not stalled(history, 1.9, 10.0)  # before a fifth of the limit
    assert stalled(history, 4.0, 10.0)  # 1.895 at 2 s (half of 4 s), then 1.894: 0.05 %
    improving = history[:-1] + [(4.0, 1.85)]
    assert not stalled(improving, 4.0, 10.0)  # 2.4 % better than at 2 s
    assert not stalled([], 4.0, 10.0)
    assert not stalled([(3.0, 2.0)], 4.0, 10.0)  # nothing from the first half to compare


def test_glns_needs_a_start():
    """Without an initial path the precedence engine has nothing to keep and says None."""
    arrays = _arrays(generate("uniform", 5, 0))
    red = build_reduction(arrays, _start(arrays), None)
    assert solve_gtsp_glns(red, time_limit_s=0.1, seed=0, initial_path=None) is None


@pytest.mark.parametrize("engine", ENGINES)
def test_solver_runs_every_engine(engine):
    """``--option engine=...``: each engine gives a verified solution within a loose limit."""
    _needs(engine)
    rec = solve_b(generate("clustered", 9, 1), "gtsp", time_limit_s=1.0, engine=engine)
    assert rec.status == "feasible"
    assert rec.stats["engine"] == engine
    assert rec.runtime_s < 10.0  # loose: a shared machine and numba loading add overhead


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_never_below_the_optimum_on_every_family(family):
    """On small instances of every family the result is verified and >= exact-dp's optimum."""
    inst = small_instance(family, 7, 3)
    opt = solve(inst, "propagation", "exact-dp", time_limit_s=30, seed=0)
    rec = solve_b(inst, "gtsp", time_limit_s=0.5)
    assert opt.status == "optimal" and rec.status == "feasible"
    assert rec.cost >= opt.cost - 1e-9 * max(1.0, opt.cost)


@pytest.mark.parametrize("engine", ["pyvrp", "lkh"])
def test_relaxed_engines_are_restored_on_relay_instances(engine):
    """Agents 0 cannot meet are postponed and re-informed: the result is still verified."""
    _needs(engine)
    for inst in (only_via_relay_instance(), partly_parallel_instance()):
        rec = solve_b(inst, "gtsp", time_limit_s=0.5, engine=engine)
        assert rec.status == "feasible"


@pytest.mark.parametrize(("engine", "module", "package"),
                         [("pyvrp", "pyvrp", "pyvrp"), ("lkh", "elkai", "elkai")])
def test_missing_engine_package_is_a_clear_error(monkeypatch, engine, module, package):
    """Without the engine's package the record is an error naming the package to install."""
    monkeypatch.setitem(sys.modules, module, None)  # makes ``import module`` fail
    rec = solve(generate("uniform", 6, 0), "propagation", "gtsp", time_limit_s=1,
                seed=0, options={"engine": engine})
    assert rec.status == "error"
    assert f"pip install {package}" in rec.message and engine in rec.message


@pytest.mark.parametrize(("options", "text"), [
    ({"engine": "concorde"}, "engine must be one of"),
    ({"engine_time_share": 0.0}, "engine_time_share must be > 0 and <= 1"),
    ({"candidates_per_cluster": 0}, "candidates_per_cluster must be >= 1"),
    ({"stall_rounds": 0}, "stall_rounds must be >= 1"),
    ({"full_candidates_max_n": 0}, "full_candidates_max_n must be >= 1"),
    ({"trial_start": "random"}, "trial_start must be one of"),
])
def test_bad_options_are_one_line_errors(options, text):
    """A bad option gives an error record that names it."""
    rec = solve(generate("uniform", 5, 0), "propagation", "gtsp", time_limit_s=1, seed=0,
                options=options)
    assert rec.status == "error" and text in rec.message and "\n" not in rec.message


def test_reduced_clusters_still_give_verified_solutions():
    """Above full_candidates_max_n the clusters are reduced and the result stays verified."""
    rec = solve_b(generate("uniform", 14, 2), "gtsp", time_limit_s=1.0,
                  full_candidates_max_n=5, candidates_per_cluster=2)
    assert rec.status == "feasible" and rec.stats["nodes"] <= 13 * 3


def test_large_instances_get_the_engines_reduced_clusters():
    """At n = 200 glns keeps 40 informers per cluster (plus the start's), near its limit."""
    rec = solve_b(generate("uniform", 200, 0), "gtsp", time_limit_s=2.0)
    assert rec.status == "feasible"
    assert 199 * 40 <= rec.stats["nodes"] <= 199 * 41
    assert rec.cost <= rec.stats["start_cost"]
    assert rec.runtime_s < 20.0  # loose: numba loading and a shared machine add overhead
