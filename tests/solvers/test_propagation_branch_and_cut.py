"""Propagation ``branch-and-cut`` (SCIP): cut validity, exactness, bounds, limits, traces."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest

pytest.importorskip("pyscipopt")

from orderbench.generate import generate  # noqa: E402
from orderbench.problems import make_problem  # noqa: E402
from orderbench.progress import Progress  # noqa: E402
from orderbench.solution import Solution  # noqa: E402
from orderbench.solvers.propagation.branch_and_cut import PropagationBranchAndCut  # noqa: E402
from orderbench.solvers.propagation.common import MeetingArrays  # noqa: E402
from orderbench.solvers.propagation.exact_dp import PropagationExactDP  # noqa: E402
from orderbench.solvers.propagation.milp_reduction import reduce_by_bound  # noqa: E402
from orderbench.solvers.propagation.milp_scip_cuts import (  # noqa: E402
    MeetingGraph,
    integral_violations,
    separate_all,
    separate_meeting_cuts,
)
from orderbench.solvers.propagation.milp_scip_model import Index, ScipModel  # noqa: E402
from orderbench.verify import verify  # noqa: E402
from tests.conftest import FAMILY_NAMES, small_instance  # noqa: E402
from tests.solvers._propagation_helpers import solve_b, valid_sequences  # noqa: E402



def _point(index: Index, meetings) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (y, z0, z) vector of a sequence (or of any list of meetings read as a path)."""
    pos = {a: q for q, a in enumerate(index.nodes)}
    arc = {(int(f), int(t)): e for e, (f, t) in enumerate(zip(index.arc_from, index.arc_to))}
    y = np.zeros(len(index.nodes))
    z0 = np.zeros(len(index.first_nodes))
    z = np.zeros(len(index.arc_from))
    q = [pos[a] for a in meetings]
    y[q] = 1.0
    z0[int(np.nonzero(index.first_nodes == q[0])[0][0])] = 1.0
    for a, b in itertools.pairwise(q):
        z[arc[a, b]] = 1.0
    return y, z0, z


def _model(inst) -> tuple[MeetingArrays, ScipModel]:
    arrays = MeetingArrays.from_problem(make_problem(inst, "propagation"))
    return arrays, ScipModel(arrays, reduce_by_bound(arrays, None), 1.0)


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_every_separated_cut_holds_for_every_valid_sequence(family):
    """Cuts separated at random fractional points hold for all valid sequences (n = 5; the
    paper family has n = 4)."""
    arrays, sm = _model(small_instance(family, 5, seed=3))
    idx = sm.index
    graph = MeetingGraph(idx.node_informer, idx.node_cluster, idx.first_nodes, idx.arc_from,
                         idx.arc_to)
    rng = np.random.default_rng(0)
    points = [_point(idx, s) for s in valid_sequences(arrays)]
    assert points
    sy, sz0, sz = (np.array(p) for p in zip(*points))
    agg = [idx.aggregate(*p) for p in points]
    sw, syy = np.array([a[0] for a in agg]), np.array([a[1] for a in agg])
    n_cuts = 0
    for _ in range(30):
        y = rng.random(len(idx.nodes)) * (rng.random(len(idx.nodes)) < 0.5)
        z0 = rng.random(len(idx.first_nodes)) * 0.5
        z = rng.random(len(idx.arc_from)) * (rng.random(len(idx.arc_from)) < 0.1)
        W, Y = idx.aggregate(y, z0, z)
        cluster_cuts = separate_all(W, Y)
        meeting_cuts = separate_meeting_cuts(graph, y, z0, z)
        n_cuts += len(cluster_cuts) + len(meeting_cuts)
        for c in cluster_cuts:
            lhs = sw[:, c.w_mask].sum(axis=1) + syy[:, c.y_mask].sum(axis=1)
            assert lhs.min() >= 1 - 1e-9, c.family
        for c in meeting_cuts:
            lhs = sz[:, c.arcs].sum(axis=1) + sz0[:, c.firsts].sum(axis=1) - sy[:, c.y_terms].sum(axis=1)
            assert lhs.min() >= -1e-9, c.family
    assert n_cuts > 30  # the random points do violate cuts


def test_integral_check_accepts_exactly_the_valid_sequences():
    """A path is rejected iff an informer comes after its informee; cycles are rejected."""
    arrays, sm = _model(generate("uniform", 5, seed=1))
    idx = sm.index
    valid = set(valid_sequences(arrays))
    for order in itertools.permutations(range(1, 5)):
        for informers in itertools.product(range(5), repeat=4):
            seq = tuple(zip(informers, order))
            if any(i == j or not arrays.can_meet[i, j] for i, j in seq) or seq[0][0] != 0:
                continue
            try:
                point = _point(idx, seq)
            except KeyError:  # an arc the model leaves out (its successor informs an informed agent)
                continue
            W, Y = idx.aggregate(*point)
            assert (not integral_violations(W, Y)) == (seq in valid), seq
    # Two cycles: the path 0 -> (0,1) -> (1,2) plus a cycle (0,3) -> (0,4) -> (0,3).
    pos = {a: q for q, a in enumerate(idx.nodes)}
    y = np.zeros(len(idx.nodes))
    y[[pos[0, 1], pos[1, 2], pos[0, 3], pos[0, 4]]] = 1
    z0 = (idx.first_nodes == pos[0, 1]).astype(float)
    z = np.zeros(len(idx.arc_from))
    for a, b in [((0, 1), (1, 2)), ((0, 3), (0, 4)), ((0, 4), (0, 3))]:
        z[np.nonzero((idx.arc_from == pos[a]) & (idx.arc_to == pos[b]))[0]] = 1
    assert integral_violations(*idx.aggregate(y, z0, z))


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_agrees_with_exact_dp(family):
    """branch-and-cut proves exact-dp's optimum on small instances of every family."""
    sizes = (4,) if family == "paper" else (5, 6, 7)
    for n in sizes:
        inst = small_instance(family, n, seed=20 + n)
        exact = solve_b(inst, "exact-dp")
        rec = solve_b(inst, "branch-and-cut", time_limit_s=60.0)
        assert rec.status == "optimal", (n, rec.message, rec.stats)
        assert rec.cost == pytest.approx(exact.cost, rel=1e-7)
        assert rec.bound <= exact.cost * (1 + 1e-9)
        assert rec.bound >= exact.cost * (1 - 1e-6)


def test_cluster_cuts_only_and_order_formulation_are_exact():
    """The weaker option sets still prove the optimum (n = 6)."""
    inst = generate("uniform", 6, seed=2)
    exact = solve_b(inst, "exact-dp")
    for options in ({"meeting_cuts": False}, {"formulation": "order"},
                    {"cuts": "", "meeting_cuts": False}):
        rec = solve_b(inst, "branch-and-cut", time_limit_s=60.0, **options)
        assert rec.status == "optimal", options
        assert rec.cost == pytest.approx(exact.cost, rel=1e-7), options


def test_stops_at_the_time_limit_with_a_valid_bound():
    """A short limit at n = 12 stops SCIP at its limit; the bound stays below the optimum.

    The wall-clock margin is loose on purpose (a shared machine); the benchmark measures
    the 5 % target (every 60 s run returned within 60.6 s).
    """
    inst = generate("uniform", 12, seed=4)
    problem = make_problem(inst, "propagation")
    optimum = PropagationExactDP().solve(problem, time_limit_s=60, seed=0).objective
    solver = PropagationBranchAndCut()
    solver.solve(make_problem(generate("uniform", 5, seed=0), "propagation"),
                 time_limit_s=5, seed=0)  # loads the numba kernels (cached, not compiled)
    limit = 3.0
    t0 = time.perf_counter()
    res = solver.solve(problem, time_limit_s=limit, seed=0)
    elapsed = time.perf_counter() - t0
    assert res.stats.get("status") == "timelimit" or res.message, res.stats
    assert elapsed <= 2 * limit + 2.0
    assert res.bound is not None and res.bound <= optimum * (1 + 1e-9)
    assert res.objective >= optimum * (1 - 1e-9)


def test_trace_is_monotone_and_ends_at_the_verified_cost():
    """Incumbents fall, bounds rise and stay below every incumbent; the last = verified."""
    inst = generate("clustered", 8, seed=5)
    problem = make_problem(inst, "propagation")
    progress = Progress()
    res = PropagationBranchAndCut().solve(problem, time_limit_s=20, seed=0, progress=progress)
    trace = progress.trace() if callable(getattr(progress, "trace", None)) else progress.trace
    incumbents = [p.value for p in trace.incumbents]
    bounds = [p.value for p in trace.bounds]
    assert incumbents and bounds
    assert incumbents == sorted(incumbents, reverse=True)
    assert bounds == sorted(bounds)
    assert max(bounds) <= min(incumbents) * (1 + 1e-12)
    verdict = verify(inst, "propagation", res.solution.meetings)
    assert verdict.ok
    assert incumbents[-1] == pytest.approx(verdict.cost, rel=1e-9)
    assert res.bound == pytest.approx(bounds[-1], rel=1e-12)
    times = [p.time_s for p in trace.points]
    assert times == sorted(times)


def test_solution_is_a_solution_object():
    """The result's solution is the project's Solution type and verifies."""
    inst = generate("near-parallel", 6, seed=0)
    res = PropagationBranchAndCut().solve(make_problem(inst, "propagation"), time_limit_s=20, seed=0)
    assert isinstance(res.solution, Solution)
    assert verify(inst, "propagation", res.solution.meetings).ok
