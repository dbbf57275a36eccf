"""exact-bounded: the sparse bounded DP proves the same optima as exact-dp and brute force,
its completion bound is admissible, and every bound it reports stays below the optimum."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orderbench.brute_force import brute_force
from orderbench.generate import generate
from orderbench.problems import make_problem
from orderbench.progress import Progress
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.propagation.common import MeetingArrays
from orderbench.solvers.propagation.exact_bounded import (THRESHOLD_GROWTH,
                                                          PropagationExactBounded, next_threshold,
                                                          root_bound, sparse_dp)
from orderbench.solvers.propagation.exact_bounded_tables import Tables, completion
from tests.conftest import FAMILY_NAMES, small_instance
from tests.solvers._propagation_helpers import solve_b as _solve_b

REL = 1e-9
GENERATED = tuple(f for f in FAMILY_NAMES if f != "paper")


def solve_b(instance, solver, time_limit_s: float = 60.0, **options):
    """The shared helper with a limit that also covers a cold numba cache (compiling the
    kernels takes several seconds on a loaded machine; a solve itself takes far less)."""
    return _solve_b(instance, solver, time_limit_s=time_limit_s, **options)


def _arrays(instance) -> MeetingArrays:
    return MeetingArrays.from_problem(make_problem(instance, "propagation"))


class _ExpiresAfter:
    """A deadline that expires after ``calls`` checks (stops a sweep mid-way, deterministically)."""

    def __init__(self, calls: int) -> None:
        self.calls = calls

    def expired(self) -> bool:
        self.calls -= 1
        return self.calls < 0


@pytest.mark.parametrize("family", FAMILY_NAMES)
@pytest.mark.parametrize("n", [2, 3, 4, 5, 6])
def test_matches_brute_force(family, n):
    """The proven optimum equals brute force for n <= 6 on every family (paper included)."""
    inst = small_instance(family, n, seed=n + 3)
    truth = brute_force(inst, "propagation")
    rec = solve_b(inst, "exact-bounded")
    assert rec.status == "optimal"
    assert rec.cost == pytest.approx(truth.cost, rel=REL)
    assert rec.bound <= rec.cost * (1 + 1e-12)


@pytest.mark.parametrize("family", GENERATED)
@pytest.mark.parametrize("n,seed", [(7, 0), (9, 2), (11, 4)])
def test_matches_exact_dp(family, n, seed):
    """The optimum equals exact-dp's on every generated family, n = 7, 9, 11, with the default
    beams, with no beam (the exact sweep alone) and with tiny beams that must truncate."""
    inst = generate(family, n, seed)
    opt = solve_b(inst, "exact-dp")
    assert opt.status == "optimal"
    for options in ({}, {"beam_width": 0}, {"beam_width": 3}, {"beam_width": 0, "max_groups": 0},
                    {"beam_width": 0, "max_groups": 3, "max_free_groups": 4, "splits": 3},
                    {"beam_width": 0, "thresholds": False, "max_free_groups": 0},
                    {"beam_width": 0, "max_groups": 0, "max_free_groups": 5},
                    {"beam_width": 0, "triples": False}):
        rec = solve_b(inst, "exact-bounded", **options)
        assert rec.status == "optimal", options
        assert rec.cost == pytest.approx(opt.cost, rel=REL), options
        assert rec.bound <= opt.cost * (1 + 1e-12)


@pytest.mark.parametrize("family", GENERATED)
@pytest.mark.parametrize("groups,free_groups,triples", [(0, 0, False), (0, 0, True),
                                                        (4, 0, False), (0, 4, False),
                                                        (3, 5, True), (8, 0, False),
                                                        (8, 0, True), (0, 8, False)])
def test_completion_bound_is_admissible_along_the_optimal_path(family, groups, free_groups,
                                                               triples):
    """For every prefix of an optimal sequence, length so far + h <= the optimum, with the
    pair bound alone, with the triple term, with a few groups, free groups or both, and
    with singleton groups (then the group term is the exact cost to go)."""
    inst = generate(family, 9, 7)
    rec = solve_b(inst, "exact-dp")
    arrays = _arrays(inst)
    tab = Tables.of(arrays, inst.positions, seed=3, groups=groups, free_groups=free_groups,
                    triples=triples)
    assert tab.triples == triples
    assert tab.groups == groups and tab.free_groups == free_groups
    n = arrays.n
    pts = arrays.points
    meetings = [tuple(m) for m in rec.meetings]
    length, here, mask = 0.0, np.zeros(2), 0
    for step, (i, j) in enumerate(meetings):
        length += math.hypot(*(pts[i, j] - here))
        here = pts[i, j]
        mask |= 1 << (j - 1)
        if step == len(meetings) - 1:
            break
        code = min(i, j) * n + max(i, j)
        h = completion(tab.H, tab.P, code, mask, n, math.inf, tab.col, tab.W, tab.group_masks,
                       tab.F, tab.free_masks, tab.T3, tab.tri, tab.FV, tab.FK)
        assert length + h <= rec.cost * (1 + 1e-12), (step, length, h, rec.cost)
        if groups == n - 1:
            # Singleton groups: W is the exact cost to go, so the bound is tight here (up
            # to the float32 storage, rounded down by a few 1e-7 per group entered).
            assert length + h == pytest.approx(rec.cost, rel=1e-5)


@pytest.mark.parametrize("family", GENERATED)
@pytest.mark.parametrize("n", [5, 8, 11])
def test_triple_term_is_at_most_the_exact_cost_to_go(family, n):
    """At random states the triple term (h with only it and the pair term) is at most the
    exact cost to go (the group term with singleton groups), and at least the pair term."""
    inst = generate(family, n, 2)
    arrays = _arrays(inst)
    plain = Tables.of(arrays)
    tri = Tables.of(arrays, triples=True)
    exact = Tables.of(arrays, inst.positions, groups=n - 1)
    rng = np.random.default_rng(n)
    higher = 0
    for _ in range(300):
        mask = int(rng.integers(1, 1 << (n - 1)))
        informed = [0] + [k for k in range(1, n) if (mask >> (k - 1)) & 1]
        i, j = sorted(rng.choice(informed, size=2, replace=False)) if len(informed) > 1 \
            else (0, informed[0])
        if i == j or mask == (1 << (n - 1)) - 1:
            continue
        code = int(i) * n + int(j)
        args = (code, mask, n, math.inf)
        h_pair = completion(plain.H, plain.P, *args, plain.col, plain.W, plain.group_masks,
                            plain.F, plain.free_masks, plain.T3, plain.tri, plain.FV, plain.FK)
        h_tri = completion(tri.H, tri.P, *args, tri.col, tri.W, tri.group_masks, tri.F,
                           tri.free_masks, tri.T3, tri.tri, tri.FV, tri.FK)
        R = sum(1 << g for g in range(n - 1) if not mask & int(exact.group_masks[0, g]))
        to_go = float(exact.W[0, R, exact.col[code]])
        assert h_pair <= h_tri * (1 + 1e-6)
        assert h_tri <= to_go * (1 + 1e-6) + 1e-12, (mask, code, h_tri, to_go)
        higher += h_tri > h_pair * (1 + 1e-9)
    if n >= 8:
        assert higher > 0  # the term adds something


def _h(tab: Tables, code: int, mask: int, n: int) -> float:
    return completion(tab.H, tab.P, code, mask, n, math.inf, tab.col, tab.W, tab.group_masks,
                      tab.F, tab.free_masks, tab.T3, tab.tri, tab.FV, tab.FK)


def _random_states(n: int, rng: np.random.Generator, count: int):
    """(code, mask) of random states with at least one uninformed agent."""
    for _ in range(count):
        mask = int(rng.integers(1, (1 << (n - 1)) - 1))
        informed = [0] + [k for k in range(1, n) if (mask >> (k - 1)) & 1]
        i, j = sorted(int(x) for x in rng.choice(informed, size=2, replace=False))
        yield i * n + j, mask


@pytest.mark.parametrize("family", GENERATED)
@pytest.mark.parametrize("n", [6, 9, 12])
def test_far_triples_over_every_cluster_are_the_triple_term(family, n):
    """With K = n - 1 the far-triple term is the triple term at every state (the same
    maximum, found as the first uninformed triple of the sorted list)."""
    inst = generate(family, n, 3)
    arrays = _arrays(inst)
    full = Tables.of(arrays, triples=True)
    far = Tables.of(arrays, far_triples=n - 1)
    assert far.far_triples == n - 1 and not far.triples
    for code, mask in _random_states(n, np.random.default_rng(n + 1), 300):
        assert _h(far, code, mask, n) == pytest.approx(_h(full, code, mask, n), rel=1e-6)


@pytest.mark.parametrize("family", GENERATED)
@pytest.mark.parametrize("n,K", [(9, 4), (12, 6), (14, 8)])
def test_far_triple_term_lies_between_the_pair_and_the_triple_terms(family, n, K):
    """With fewer clusters the far-triple term is at most the triple term (a maximum over
    fewer triples) and at most the exact cost to go, at least the pair term, and above it
    at some states."""
    inst = generate(family, n, 4)
    arrays = _arrays(inst)
    plain = Tables.of(arrays)
    full = Tables.of(arrays, triples=True)
    far = Tables.of(arrays, far_triples=K)
    exact = Tables.of(arrays, inst.positions, groups=n - 1) if n <= 12 else None
    higher = 0
    for code, mask in _random_states(n, np.random.default_rng(K), 300):
        h_pair, h_far, h_full = (_h(t, code, mask, n) for t in (plain, far, full))
        assert h_pair <= h_far * (1 + 1e-6)
        assert h_far <= h_full * (1 + 1e-6) + 1e-12
        if exact is not None:
            R = sum(1 << g for g in range(n - 1) if not mask & int(exact.group_masks[0, g]))
            assert h_far <= float(exact.W[0, R, exact.col[code]]) * (1 + 1e-6) + 1e-12
        higher += h_far > h_pair * (1 + 1e-9)
    assert higher > 0


@pytest.mark.parametrize("family", GENERATED)
@pytest.mark.parametrize("checks", [0, 1, 2, 4])
def test_stopped_sweep_bound_stays_below_the_optimum(family, checks):
    """A sweep stopped by time (after a few chunks) or memory proves at most the optimum,
    whatever upper bound it was given (also one far above the optimum)."""
    inst = generate(family, 11, 5)
    opt = solve_b(inst, "exact-dp").cost
    arrays = _arrays(inst)
    for ub in (opt, 2.0 * opt):
        res = sparse_dp(arrays, ub, deadline=_ExpiresAfter(checks), max_bytes=math.inf)
        assert res.status == "time"
        assert res.bound <= opt * (1 + 1e-12)
    mem = sparse_dp(arrays, 2.0 * opt, deadline=Deadline(60.0), max_bytes=1.0)
    assert mem.status == "memory" and mem.bound <= opt * (1 + 1e-12)


@pytest.mark.parametrize("family", GENERATED)
def test_threshold_sweeps_bound_or_find_the_optimum(family):
    """A sweep with a threshold below the optimum finds nothing and proves a bound above
    the threshold and at most the optimum; at or above the optimum it finds the optimum
    (the two facts the threshold schedule relies on), with and without group terms."""
    inst = generate(family, 10, 6)
    opt = solve_b(inst, "exact-dp").cost
    arrays = _arrays(inst)
    for tab in (Tables.of(arrays), Tables.of(arrays, inst.positions, groups=4, free_groups=3),
                Tables.of(arrays, inst.positions, groups=3, triples=True),
                Tables.of(arrays, inst.positions, groups=3, far_triples=5)):
        assert root_bound(arrays, tab) <= opt * (1 + 1e-12)
        for share in (0.3, 0.8, 0.95, 0.999):
            res = sparse_dp(arrays, share * opt, deadline=Deadline(60.0), max_bytes=math.inf,
                            tables=tab)
            assert res.status == "exhausted" and res.meetings is None, share
            assert share * opt < res.bound <= opt * (1 + 1e-12), share
        for share in (1.0, 1.05, 2.0):
            res = sparse_dp(arrays, share * opt, deadline=Deadline(60.0), max_bytes=math.inf,
                            tables=tab)
            assert res.status == "optimal", share
            assert res.best == pytest.approx(opt, rel=REL)
            # The per-layer profile covers every layer and adds up to the live states.
            assert len(res.layer_states) == res.layers_done == arrays.n - 1
            assert sum(res.layer_states) == res.states_live


def test_next_threshold_stays_between_the_bounds():
    """Thresholds lie in [lower, upper], snap to upper near it, and follow the fitted growth."""
    assert next_threshold(1.0, 2.0, []) == pytest.approx(1.25)
    assert next_threshold(2.0, 2.0, []) == 2.0
    assert next_threshold(1.6, 2.0, [(1.5, 10)]) == pytest.approx(1.8)  # half the gap
    assert next_threshold(1.95, 2.0, [(1.9, 10), (1.92, 10)]) == 2.0  # a quarter, 2 ^ 2
    assert next_threshold(1.0, 2.0, [(0.5, 10), (0.6, 10)]) == 2.0
    t = next_threshold(1.3, 2.0, [(1.2, 100), (1.3, 1000)])
    # states x10 per 0.1, so x THRESHOLD_GROWTH is ln(growth) / ln 10 of a step further
    assert t == pytest.approx(1.3 + 0.1 * math.log(THRESHOLD_GROWTH) / math.log(10))
    for tried in ([], [(1.1, 5)], [(1.1, 5), (1.2, 5)], [(1.1, 50), (1.2, 5)]):
        assert 1.2 <= next_threshold(1.2, 2.0, tried) <= 2.0


def test_time_limit_returns_a_verified_solution_and_a_valid_bound():
    """At n = 30 (its max_n) with 3 s the solver stops, returns the heuristic solution and a
    bound below it."""
    inst = generate("uniform", 30, 0)
    rec = solve_b(inst, "exact-bounded", time_limit_s=3.0)
    assert rec.status in ("feasible", "optimal")
    assert 0.0 < rec.bound <= rec.cost * (1 + 1e-12)


def test_progress_trace_ends_with_the_returned_solution():
    """Incumbents (local search, beams, DP) and bounds (per layer) are reported; the last
    incumbent is the verified cost, and no bound exceeds it."""
    inst = generate("clustered", 12, 3)
    problem = make_problem(inst, "propagation")
    progress = Progress()
    res = PropagationExactBounded().solve(problem, time_limit_s=30.0, seed=0, progress=progress)
    trace = progress.trace()
    assert trace.incumbents and trace.bounds
    assert trace.incumbents[-1].value == pytest.approx(res.objective, rel=1e-12)
    assert trace.bounds[-1].value == pytest.approx(res.objective, rel=1e-9)
    assert all(p.value <= res.objective * (1 + 1e-12) for p in trace.bounds)


@pytest.mark.parametrize("option,value", [("max_memory_gib", 0), ("beam_width", -1),
                                          ("beam_time_share", 2.0), ("max_groups", 30),
                                          ("max_free_groups", -1), ("gtsp_time_share", 1.5),
                                          ("splits", 0), ("split_candidates", 0),
                                          ("group_time_share", -0.1), ("thresholds", "yes"),
                                          ("upper_bound_time_share", "x")])
def test_bad_option_is_named(option, value):
    """A bad option fails with a message naming it."""
    inst = generate("uniform", 5, 0)
    with pytest.raises(ValueError, match=option):
        PropagationExactBounded(**{option: value}).solve(make_problem(inst, "propagation"),
                                                         time_limit_s=5.0, seed=0)
