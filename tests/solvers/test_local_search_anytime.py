"""No-propagation local-search: the or3 move, and its anytime reporting (docs/spec.md §10)."""

from __future__ import annotations

import numpy as np
import pytest

from orderbench.generate import generate
from orderbench.progress import Progress
from orderbench.solve import solve
from orderbench.solvers.kit.anytime import AnytimeReporter
from orderbench.solvers.tsp.held_karp import held_karp
from orderbench.solvers.tsp.lk_moves import or3_move
from orderbench.solvers.tsp.local_search import iterated_local_search, neighbour_lists
from orderbench.solvers.tsp.tours import is_permutation, order_length, tour_length
from orderbench.stopping import StoppingRules
from tests.conftest import FAMILY_NAMES, small_instance
from tests.solvers._tsp_helpers import euclidean

KIND = "no-propagation"


@pytest.mark.parametrize("seed", range(4))
def test_or3_move_keeps_a_tour_and_its_gain_is_exact(seed):
    """Every or3 move leaves a permutation whose length fell by exactly the gain returned,
    on random and on grid-rounded points (ties); most random tours offer such moves."""
    rng = np.random.default_rng(seed)
    found = 0
    for trial in range(30):
        n = int(rng.integers(8, 60))
        pts = rng.random((n, 2))
        if trial % 2:
            pts = np.round(pts * 4) / 4 + 1e-3 * rng.random((n, 2))
        d = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
        t = rng.permutation(n).astype(np.int64)
        pos = np.empty(n, dtype=np.int64)
        pos[t] = np.arange(n)
        neigh = neighbour_lists(d, 6)
        touched = np.empty(8, dtype=np.int64)
        length = tour_length(d, t)
        for _ in range(50):
            gain = or3_move(d, neigh, t, pos, int(rng.integers(n)), 1e-12, touched)
            assert is_permutation(t, n) and (t[pos] == np.arange(n)).all()
            new = tour_length(d, t)
            assert new == pytest.approx(length - gain, abs=1e-9)
            found += gain > 0
            length = new
    assert found > 100


def _solve(inst, *, time_limit_s=5.0, stopping=None, **options):
    return solve(inst, KIND, "local-search", time_limit_s=time_limit_s, seed=1,
                 options=options, stopping=stopping)


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_trace_is_monotone_and_ends_at_the_verified_cost(family):
    """Every family: the trace's incumbents fall strictly over increasing times and the
    last one is the verified cost of the returned solution (no trace_mismatch)."""
    rec = _solve(small_instance(family, 40, 3), max_kicks=300)
    assert rec.status in ("feasible", "optimal") and rec.trace
    times = [p[0] for p in rec.trace]
    costs = [p[2] for p in rec.trace if p[1] == "incumbent"]
    assert times == sorted(times) and len(costs) == len(rec.trace)
    assert all(a > b for a, b in zip(costs, costs[1:]))
    assert costs[-1] == pytest.approx(rec.cost, rel=1e-9)
    assert not rec.stats.get("trace_mismatch")


def test_no_improvement_rule_stops_early():
    """With K = 1 kick without improvement the search ends long before its limit."""
    rec = _solve(generate("uniform", 150, 2), time_limit_s=20.0,
                 stopping=StoppingRules(no_improvement_iterations=1))
    assert rec.status == "feasible"
    assert rec.stats["stop_reason"] == "no-improvement-iterations"
    assert rec.runtime_s < 5.0 and rec.stats["kicks"] < 10_000


def test_no_improvement_rule_does_not_stop_while_improving():
    """A large K is not reached within a kick budget: the search runs to its budget."""
    rec = _solve(generate("uniform", 150, 2), time_limit_s=20.0, max_kicks=400,
                 stopping=StoppingRules(no_improvement_iterations=100_000))
    assert rec.stats["kicks"] == 400 and "stop_reason" not in rec.stats


def test_a_certified_bound_equal_to_the_optimum_stops_at_once():
    """Given the optimum (Held-Karp, n = 13) as lower bound, the search stops as soon as
    it has a path of that cost, far below its limit and kick budget."""
    inst = generate("uniform", 13, 4)
    from orderbench.problems import make_problem

    opt = held_karp(np.asarray(make_problem(inst, KIND).distance_matrix), 0).length
    rec = _solve(inst, time_limit_s=20.0, max_kicks=1_000_000,
                 stopping=StoppingRules(lower_bound=opt))
    assert rec.cost == pytest.approx(opt, rel=1e-9)
    assert rec.stats["stop_reason"] == "lower-bound"
    assert rec.stats["kicks"] < 1_000_000 and rec.runtime_s < 5.0


@pytest.mark.parametrize("n", [2, 3, 5])
def test_tiny_instances_stop_exhausted(n):
    """Below 8 agents the path is Held-Karp's optimum: reported, and the search stops."""
    rec = _solve(generate("uniform", n, 0))
    assert rec.status == "optimal" and rec.stats["stop_reason"] == "exhausted"
    assert rec.trace[-1][2] == pytest.approx(rec.cost, rel=1e-12)


def test_same_seed_same_trace_values_with_a_kick_budget():
    """With max_kicks the path and the trace's costs depend on the seed only."""
    inst = generate("uniform", 120, 7)
    a, b = (_solve(inst, time_limit_s=30.0, max_kicks=300) for _ in range(2))
    assert a.meetings == b.meetings and a.trace[-1][2] == b.trace[-1][2]


def test_core_reports_orders_whose_cost_is_their_length():
    """The core's reports are (order, float64 length) pairs: the cost is recomputed from
    the order, and the last report is the returned order; the reporter changes nothing."""
    d = euclidean(200, 11)
    seen = []

    class Spy(AnytimeReporter):
        def improved(self, candidate, cost):
            seen.append((candidate, cost))
            return super().improved(candidate, cost)

    progress = Progress()
    res = iterated_local_search(d, 5, time_limit_s=30, rng=np.random.default_rng(3),
                                max_kicks=500, reporter=Spy(progress, lambda o: _as_solution(o)))
    plain = iterated_local_search(d, 5, time_limit_s=30, rng=np.random.default_rng(3),
                                  max_kicks=500)
    assert res.order == plain.order
    assert seen and seen[-1][0] == res.order
    for order, cost in seen:
        assert order[0] == 5 and cost == order_length(d, order, 5)
    assert progress.best_cost == pytest.approx(res.length, rel=1e-12)


def _as_solution(order):
    from orderbench.solution import Solution

    return Solution(tuple((0, j) for j in order[1:]))


def test_the_time_limit_runs_on_the_clock_given():
    """An injected clock decides when the search ends (benchmarks pass CPU time), the alpha
    ascent's cap included: a clock that jumps 0.25 s per look ends a 5 s search after a
    few chunks of kicks."""
    ticks = iter(range(10**9))
    res = iterated_local_search(euclidean(300, 2), 0, time_limit_s=5.0,
                                rng=np.random.default_rng(0),
                                clock=lambda: 0.25 * float(next(ticks)))
    assert is_permutation(res.order, 300) and res.order[0] == 0
    assert 0 < res.stats["kicks"] < 5_000
