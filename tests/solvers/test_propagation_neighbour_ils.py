"""The neighbour-list engine of propagation ``local-search`` (``neighbour_ils``): its move is
the full re-insertion scan's move when the lists hold every path point, and every move,
kick and round keeps a valid meeting sequence whose length the kernels report exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orderbench.generate import FAMILIES, generate
from orderbench.problems import make_problem
from orderbench.solve import solve
from orderbench.solvers.propagation.common import (
    MeetingArrays,
    Sequence,
    is_valid_sequence,
    sequence_cost,
)
from orderbench.solvers.propagation.gtsp_glns import candidate_table
from orderbench.solvers.propagation.gtsp_reduction import build_reduction
from orderbench.solvers.propagation.layered import best_informers, repair_order
from orderbench.solvers.propagation.local_search import LNS_CHUNK_MIN
from orderbench.solvers.propagation.neighbour_ils import (
    best_move,
    descend_all,
    ils_rounds,
    neighbour_table,
    sync_points,
)

from tests.solvers._propagation_helpers import solve_b

FAMILY_SIZES = [(family, 4 if family == "paper" else 30) for family in FAMILIES]


def _arrays(family: str, n: int, seed: int) -> MeetingArrays:
    return MeetingArrays.from_problem(make_problem(generate(family, n, seed), "propagation"))


def _random_sequence(arrays: MeetingArrays, rng: np.random.Generator) -> Sequence:
    order = repair_order(arrays, rng.permutation(np.arange(1, arrays.n)))
    seq = best_informers(arrays, order)
    assert seq is not None
    return seq


def _brute_force_best_move(arrays, cand, ncand, order, informers, k):
    """Every position and every candidate informer of step k's informee, precedence kept:
    the lowest change of the path length (math.inf if none)."""
    m = len(order)
    j = int(order[k])
    base = sequence_cost(arrays, informers, order)
    rest_o = np.delete(order, k)
    rest_i = np.delete(informers, k)
    best = math.inf
    for t in range(m):
        for a in cand[j, :ncand[j]].tolist():
            new_o = np.insert(rest_o, t, j)
            new_i = np.insert(rest_i, t, a)
            if (new_o == order).all() and (new_i == informers).all():
                continue
            if is_valid_sequence(arrays, new_i, new_o):
                best = min(best, sequence_cost(arrays, new_i, new_o) - base)
    return best


@pytest.mark.parametrize("family,n", FAMILY_SIZES)
def test_best_move_with_every_path_point_listed_is_the_full_scan(family, n):
    """With all path points in the neighbour lists the move is the best re-insertion over
    every position and candidate informer (brute force), or none when nothing improves."""
    arrays = _arrays(family, n, 3)
    rng = np.random.default_rng(1)
    seq = _random_sequence(arrays, rng)
    cand, ncand = candidate_table(build_reduction(arrays, seq, 6), arrays.n)
    near = neighbour_table(arrays, seq, cand, ncand, near_points=arrays.n)
    m = len(seq.order)
    pos_of = np.full(arrays.n, -1, dtype=np.int64)
    pos_of[seq.order] = np.arange(m)
    xs, ys = np.zeros(m + 1), np.zeros(m + 1)
    sync_points(arrays.points, seq.order, seq.informers, xs, ys, 0, m)
    for k in range(m):
        delta, left, _, _ = best_move(arrays.points, cand, ncand, near, seq.order, seq.informers,
                                      pos_of, xs, ys, k)
        expected = _brute_force_best_move(arrays, cand, ncand, seq.order, seq.informers, k)
        if left == -2:
            assert not expected < -1e-12 * max(seq.cost, 1.0)
        else:
            assert delta == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("family,n", FAMILY_SIZES)
def test_descent_and_rounds_keep_valid_sequences_and_report_their_lengths(family, n):
    """From a random start: the descent never lengthens the path, the rounds' best is valid,
    no longer than the start, and the returned lengths are the sequences' lengths."""
    arrays = _arrays(family, n, 5)
    seq = _random_sequence(arrays, np.random.default_rng(2))
    cand, ncand = candidate_table(build_reduction(arrays, seq, 8), arrays.n)
    near = neighbour_table(arrays, seq, cand, ncand, near_points=4)
    order, informers = seq.order.copy(), seq.informers.copy()
    _, converged = descend_all(arrays.points, cand, ncand, near, order, informers, 10**6)
    assert converged
    assert is_valid_sequence(arrays, informers, order)
    descended = sequence_cost(arrays, informers, order)
    assert descended <= seq.cost * (1 + 1e-12)
    best_o, best_i = order.copy(), informers.copy()
    cur, found, _, _ = ils_rounds(arrays.points, cand, ncand, near, order, informers, best_o,
                                  best_i, 300, 5, 0.0, 7, 10 * len(order))
    for o, i, length in ((order, informers, cur), (best_o, best_i, found)):
        assert is_valid_sequence(arrays, i, o)
        assert length == pytest.approx(sequence_cost(arrays, i, o), rel=1e-12)
    assert found <= descended * (1 + 1e-12)


def test_the_engine_is_reproducible_and_verified_through_the_solver():
    """local-search with the neighbour-list engine forced at n = 40 (10 candidate
    informers; a finite number of trials ends by stalling): a verified answer, the same for
    the same seed, and no longer than the start."""
    inst = generate("ring", 40, 0)
    opts = dict(neighbour_lists_min_n=0, reinsertion_candidates=10, stall_rounds=3, restarts=1)
    first = solve_b(inst, "local-search", time_limit_s=30.0, seed=4, **opts)
    again = solve_b(inst, "local-search", time_limit_s=30.0, seed=4, **opts)
    assert first.stats["engine"] == "neighbour-lists"
    assert first.stats["stopped_by"] == "stall"
    assert first.meetings == again.meetings
    assert first.cost <= first.stats["start_cost"] * (1 + 1e-12)


@pytest.mark.parametrize("opts", [dict(lns_chunks=True, informer_pass_rounds=0),
                                  dict(lns_chunks=False, informer_pass_rounds=1),
                                  dict(lns_chunks=True, informer_pass_rounds=2),
                                  dict(lns_chunks=True, walk_steps_per_informee=0.1,
                                       walk_threshold=0.005)])
def test_removal_insertion_rounds_and_informer_passes_are_reproducible(opts):
    """The neighbour-list engine with removal-insertion rounds and/or exact informer passes
    (forced at n = 40, a finite number of trials ending by stalling): verified, the same
    for the same seed, never above the start; the rounds run the operators asked for."""
    inst = generate("clustered", 40, 1)
    base = dict(neighbour_lists_min_n=0, reinsertion_candidates=10, stall_rounds=4, restarts=1)
    first = solve_b(inst, "local-search", time_limit_s=30.0, seed=2, **base, **opts)
    again = solve_b(inst, "local-search", time_limit_s=30.0, seed=2, **base, **opts)
    assert first.stats["stopped_by"] == "stall"
    assert first.meetings == again.meetings
    assert first.cost <= first.stats["start_cost"] * (1 + 1e-12)
    assert (first.stats["lns_chunk_rounds"] > 0) == opts["lns_chunks"]
    assert first.stats["kick_rounds"] > 0


@pytest.mark.parametrize("share", [0.1, 1.0, 2.0])
def test_walk_rounds_run_the_asked_number_of_removal_insertion_steps(share):
    """Every walk round of the neighbour-list engine runs max(8, round(share * m))
    removal-insertion steps (forced at n = 40; the search ends by stalling far from the
    limit, so no round is cut short by the clock), and the answer is verified."""
    inst = generate("uniform", 40, 2)
    rec = solve_b(inst, "local-search", time_limit_s=60.0, seed=1, neighbour_lists_min_n=0,
                  reinsertion_candidates=10, stall_rounds=3, restarts=1,
                  walk_steps_per_informee=share)
    assert rec.stats["stopped_by"] == "stall"
    assert rec.stats["lns_chunk_rounds"] > 0
    per_round = max(LNS_CHUNK_MIN, round(share * (inst.n - 1)))
    assert rec.stats["walk_steps"] == rec.stats["lns_chunk_rounds"] * per_round


@pytest.mark.parametrize("option,value,message", [
    ("walk_steps_per_informee", 0, "walk_steps_per_informee must be > 0, got 0"),
    ("walk_steps_per_informee", -1.0, "walk_steps_per_informee must be > 0, got -1.0"),
    ("walk_steps_per_informee", True, "walk_steps_per_informee must be a finite number"),
    ("walk_threshold", -0.01, "walk_threshold must be >= 0, got -0.01"),
    ("walk_threshold", "1", "walk_threshold must be a finite number"),
])
def test_walk_options_refuse_bad_values(option, value, message):
    """A walk round needs steps and a threshold of at least 0: other values are one-line
    errors naming the option."""
    rec = solve(generate("uniform", 6, 0), "propagation", "local-search", time_limit_s=5,
                seed=0, options={option: value})
    assert rec.status == "error"
    assert f"local-search: {message}" in rec.message
