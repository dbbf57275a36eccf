"""Propagation heuristics' fast kernels and anytime behaviour (grid greedy, vectorised layered
pass, candidate re-insertion, k-d tree reduction, progress traces and stopping rules)."""

from __future__ import annotations

import itertools
import math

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
from orderbench.solvers.propagation.greedy import greedy_kernel, greedy_sequence
from orderbench.solvers.propagation.greedy_grid import greedy_grid
from orderbench.solvers.propagation.gtsp_glns import candidate_table
from orderbench.solvers.propagation.gtsp_reduction import build_reduction
from orderbench.solvers.propagation.layered import best_informers, repair_order
from orderbench.solvers.kit.anytime import AnytimeReporter
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.propagation.local_search import (
    PropagationLocalSearch,
    iterated_local_search,
    reinsert_descent_candidates,
    lns_burst,
)
from orderbench.stopping import StoppingRules
from tests.conftest import FAMILY_NAMES, small_instance
from tests.solvers._propagation_helpers import (
    only_via_relay_instance,
    partly_parallel_instance,
    solve_b,
)

ANYTIME = ("local-search", "gtsp")
CONSTRUCTIVE = ("greedy", "greedy-lookahead")


def _arrays(instance) -> MeetingArrays:
    return MeetingArrays.from_problem(make_problem(instance, "propagation"))


def _instances():
    """Small instances of every family plus the two with pairs that cannot meet."""
    out = [small_instance(f, n, s) for f in FAMILY_NAMES for n in (6, 25) for s in (0, 1)]
    return out + [only_via_relay_instance(), partly_parallel_instance()]


@pytest.mark.parametrize("breadth", [1, 8])
def test_grid_greedy_builds_the_same_sequences_as_the_full_scan(breadth):
    """The grid's ring search finds the same nearest candidates: identical sequences."""
    for inst in _instances() + [generate("near-parallel", 80, 2), generate("clustered", 80, 1)]:
        arrays = _arrays(inst)
        ref_inf, ref_order = greedy_kernel(arrays.points, arrays.can_meet, breadth)
        informers, order = greedy_grid(arrays, breadth)
        assert order.tolist() == ref_order.tolist(), inst.name
        assert informers.tolist() == ref_inf.tolist(), inst.name
        assert is_valid_sequence(arrays, informers, order)


def _brute_force_informers(arrays: MeetingArrays, order: tuple[int, ...]) -> float:
    best = math.inf
    for informers in itertools.product(*[[0, *order[:k]] for k in range(len(order))]):
        inf = np.array(informers, dtype=np.int64)
        if is_valid_sequence(arrays, inf, np.array(order, dtype=np.int64)):
            best = min(best, sequence_cost(arrays, inf, np.array(order, dtype=np.int64)))
    return best


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_layered_pass_is_the_best_informer_choice_on_every_family(family):
    """Vectorised layered pass = brute force over informers; its informers cost that much."""
    cases = [small_instance(family, 6, 5), only_via_relay_instance(), partly_parallel_instance()]
    rng = np.random.default_rng(3)
    for inst in cases:
        arrays = _arrays(inst)
        for _ in range(4):
            order = repair_order(arrays, rng.permutation(np.arange(1, arrays.n)))
            seq = best_informers(arrays, order)
            assert seq is not None and is_valid_sequence(arrays, seq.informers, seq.order)
            truth = _brute_force_informers(arrays, tuple(order.tolist()))
            assert seq.cost == pytest.approx(truth, rel=1e-12)
            assert sequence_cost(arrays, seq.informers, seq.order) == pytest.approx(seq.cost, rel=1e-12)


def _reference_reduction(arrays, incumbent, per_cluster):
    """The former pairwise-distance construction of the reduced clusters."""
    anchors = arrays.points[incumbent.informers, incumbent.order]
    chosen = dict(zip(incumbent.order.tolist(), incumbent.informers.tolist()))
    pairs = []
    for j in range(1, arrays.n):
        informers = np.flatnonzero(arrays.can_meet[:, j])
        if len(informers) > per_cluster:
            pts = arrays.points[informers, j]
            near = np.min(np.hypot(pts[:, None, 0] - anchors[None, :, 0],
                                   pts[:, None, 1] - anchors[None, :, 1]), axis=1)
            keep = set(informers[np.argsort(near, kind="stable")[:per_cluster]].tolist())
            keep.add(chosen[j])
            informers = np.array(sorted(keep))
        pairs += [(int(i), j) for i in informers]
    return pairs


def test_reduced_clusters_match_the_pairwise_construction():
    """The k-d tree reduction keeps exactly the informers the pairwise scan kept."""
    for inst in _instances():
        arrays = _arrays(inst)
        start = greedy_sequence(arrays, 1)
        for per_cluster in (1, 3, 10):
            red = build_reduction(arrays, start, per_cluster)
            got = list(zip(red.informers.tolist(), red.informees.tolist()))
            assert got == _reference_reduction(arrays, start, per_cluster), inst.name


def test_candidate_reinsertion_keeps_sequences_valid_and_never_worse():
    """Re-insertion with candidate informers: valid sequences, cost never above the start."""
    for inst in _instances():
        arrays = _arrays(inst)
        start = greedy_sequence(arrays, 1)
        for per_cluster in (2, arrays.n):
            cand, ncand = candidate_table(build_reduction(arrays, start, per_cluster), arrays.n)
            order, informers = start.order.copy(), start.informers.copy()
            _, _, converged = reinsert_descent_candidates(arrays.points, order, informers, cand,
                                                          ncand, 10**6, 0)
            assert converged
            assert is_valid_sequence(arrays, informers, order), inst.name
            assert sequence_cost(arrays, informers, order) <= start.cost * (1 + 1e-12)


def test_lns_burst_gives_valid_sequences():
    """The glns kick keeps the precedence on every family (and on relay instances); a burst
    that improves returns its best, which is never above where it started."""
    rng = np.random.default_rng(0)
    for inst in _instances():
        arrays = _arrays(inst)
        start = greedy_sequence(arrays, 1)
        table = candidate_table(build_reduction(arrays, start, 3), arrays.n)
        seq = start
        for steps in (1, 5, 30):
            out = lns_burst(arrays, seq, table, rng, steps, 0.005)
            assert is_valid_sequence(arrays, out.informers, out.order), inst.name
            assert out.cost == pytest.approx(sequence_cost(arrays, out.informers, out.order))
            assert out.cost <= seq.cost * (1 + 0.005) + 1e-12
            seq = out


def _check_trace(record) -> None:
    """Incumbents in time order, costs non-increasing, the last one the verified cost."""
    assert record.trace, record
    times = [t for t, kind, _ in record.trace]
    costs = [v for _, kind, v in record.trace if kind == "incumbent"]
    assert times == sorted(times)
    assert all(b < a for a, b in itertools.pairwise(costs))
    assert costs[-1] == pytest.approx(record.cost, rel=1e-9)
    assert not record.stats.get("trace_mismatch")


@pytest.mark.parametrize("name", ANYTIME + CONSTRUCTIVE)
def test_traces_are_monotone_and_end_at_the_verified_cost(name):
    """Every propagation heuristic reports; the trace's last point is the verified cost."""
    for inst in (small_instance("ring", 9, 1), generate("near-parallel", 40, 0),
                 only_via_relay_instance()):
        _check_trace(solve_b(inst, name, time_limit_s=1.0))


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_gtsp_finds_the_optimum_of_small_instances(family):
    """At n = 7 gtsp's engine and polish reach exact-dp's optimum on every family."""
    inst = small_instance(family, 7, 4)
    opt = solve(inst, "propagation", "exact-dp", time_limit_s=30, seed=0)
    rec = solve_b(inst, "gtsp", time_limit_s=2.0)
    assert rec.cost == pytest.approx(opt.cost, rel=1e-9)
    _check_trace(rec)


@pytest.mark.parametrize("name", ANYTIME)
def test_target_rule_stops_at_once(name):
    """A target every sequence meets ends the search at its first incumbent."""
    inst = generate("uniform", 60, 3)
    rec = solve(inst, "propagation", name, time_limit_s=20.0, seed=0,
                stopping=StoppingRules(target_cost=1e9))
    assert rec.status == "feasible"
    assert rec.stats["stop_reason"] == "target"
    assert len(rec.trace) <= 2  # the start (and gtsp's restored engine path at most)
    _check_trace(rec)


@pytest.mark.parametrize("name", ANYTIME)
def test_certified_bound_stops_the_search(name):
    """With exact-dp's optimum as the certified bound the search stops once it reaches it."""
    inst = generate("clustered", 8, 2)
    opt = solve(inst, "propagation", "exact-dp", time_limit_s=30, seed=0)
    rec = solve(inst, "propagation", name, time_limit_s=20.0, seed=0,
                stopping=StoppingRules(lower_bound=opt.cost))
    assert rec.cost == pytest.approx(opt.cost, rel=1e-9)
    assert rec.stats["stop_reason"] == "lower-bound"


def test_no_improvement_rule_ends_local_search_before_its_stall_rounds():
    """no_improvement_iterations = 1 (rounds) stops local-search long before 1000 stall rounds."""
    inst = generate("uniform", 50, 1)
    rec = solve(inst, "propagation", "local-search", time_limit_s=20.0, seed=0,
                options={"stall_rounds": 1000}, stopping=StoppingRules(no_improvement_iterations=1))
    assert rec.stats["stop_reason"] == "no-improvement-iterations"
    assert rec.stats["rounds"] < 1000
    _check_trace(rec)


def test_local_search_on_two_informees_is_exhausted():
    """n = 3: one descent tries both orders, so the search stops at once as exhausted."""
    inst = generate("uniform", 3, 0)
    rec = solve(inst, "propagation", "local-search", time_limit_s=10.0, seed=0)
    assert rec.stats["stop_reason"] == "exhausted" and rec.stats["rounds"] == 1


def test_large_instance_search_improves_the_start():
    """n = 300 (re-insertion engine with neighbour lists, candidate informers): verified,
    better than its start."""
    inst = generate("uniform", 300, 0)
    rec = solve_b(inst, "local-search", time_limit_s=60.0, stall_rounds=2, restarts=0)
    assert rec.stats["engine"] == "neighbour-lists" and rec.stats["stopped_by"] == "stall"
    assert rec.cost < rec.stats["start_cost"]
    _check_trace(rec)


def test_sequence_to_solution_round_trips():
    """Sequence.to_solution pairs informers with informees in order (the reporter's input)."""
    seq = Sequence(np.array([2, 1]), np.array([0, 2]), 1.0)
    assert seq.to_solution().meetings == ((0, 2), (2, 1))


def test_reinsertion_engine_is_reproducible_when_it_stalls():
    """Same seed, same meetings on the re-insertion engine (n = 45) when it stops by stalling
    (after its last allowed restart: the restarts and the kicks' glns bursts are seeded too)."""
    inst = generate("clustered", 45, 3)
    # Compiling the kernels in the first run would slow it by seconds: load them first.
    solve(generate("uniform", 35, 0), "propagation", "local-search", time_limit_s=5.0, seed=0)
    runs = [solve(inst, "propagation", "local-search", time_limit_s=60.0, seed=5,
                  options={"stall_rounds": 15, "restarts": 2}) for _ in range(2)]
    assert all(r.stats["engine"] == "reinsertion" and r.stats["stopped_by"] == "stall"
               and r.stats["restarts"] == 2 for r in runs)
    assert runs[0].meetings == runs[1].meetings


def test_reinsertion_engine_restarts_until_the_time_limit_by_default():
    """restarts=None (default, n > 30): a stalled trial is followed by others from the start
    until the limit; the answer is the best of all trials and the trace ends at it."""
    inst = generate("ring", 40, 2)
    rec = solve(inst, "propagation", "local-search", time_limit_s=3.0, seed=1,
                options={"stall_rounds": 3})
    assert rec.stats["engine"] == "reinsertion" and rec.stats["restarts"] >= 1
    assert rec.stats["stopped_by"] == "time"
    assert rec.cost <= rec.stats["start_cost"]
    _check_trace(rec)


def test_reinsertion_trials_after_the_first_start_from_new_random_insertion_paths():
    """31 <= n < 150: every trial after the first starts from ``next_start()``, a valid
    random-insertion path with a verified cost, a different one each time and none the
    start; ``"start"``, n <= 30 and n >= 150 keep the start sequence (no ``next_start``)."""
    inst = generate("ring", 40, 2)
    problem = make_problem(inst, "propagation")
    arrays = MeetingArrays.from_problem(problem)
    start = greedy_sequence(arrays)
    solver = PropagationLocalSearch(stall_rounds=3)
    rng = np.random.default_rng(0)
    next_start = solver._next_start(arrays, start, rng, solver.settings())
    starts = []

    def recorded() -> Sequence:
        starts.append(next_start())
        return starts[-1]

    stats: dict = {}
    best = iterated_local_search(arrays, start, Deadline(1.5), rng, solver.settings(),
                                 AnytimeReporter(None, Sequence.to_solution), stats,
                                 next_start=recorded)
    assert stats["restarts"] == len(starts) >= 2
    for seq in starts:
        assert is_valid_sequence(arrays, seq.informers, seq.order)
        assert seq.cost == pytest.approx(sequence_cost(arrays, seq.informers, seq.order))
    orders = {tuple(seq.order.tolist()) for seq in starts}
    assert len(orders) == len(starts) and tuple(start.order.tolist()) not in orders
    assert best.cost <= min([start.cost] + [seq.cost for seq in starts])
    settings = solver.settings()
    assert PropagationLocalSearch(restart_start="start")._next_start(
        arrays, start, rng, settings) is None
    small = MeetingArrays.from_problem(make_problem(generate("ring", 20, 0), "propagation"))
    assert solver._next_start(small, greedy_sequence(small), rng, settings) is None
    lists = PropagationLocalSearch(neighbour_lists_min_n=40)
    assert lists._next_start(arrays, start, rng, lists.settings()) is None


def test_restart_start_rejects_unknown_values():
    with pytest.raises(ValueError, match="restart_start"):
        PropagationLocalSearch(restart_start="best").settings()


def test_exact_scoring_engine_does_not_restart_by_default():
    """restarts=None on n <= 30 keeps the old rule: the first stall ends the search."""
    rec = solve(generate("uniform", 12, 0), "propagation", "local-search", time_limit_s=30.0,
                seed=0, options={"stall_rounds": 5})
    assert rec.stats["engine"] == "exact-scoring" and rec.stats["restarts"] == 0
    assert rec.stats["stopped_by"] == "stall"
