"""Iterated local search: optimal on small instances, seeded, anytime within its limit."""

from __future__ import annotations

import time

import numpy as np
import pytest

from orderbench.solvers.tsp.held_karp import held_karp
from orderbench.solvers.tsp.local_search import iterated_local_search
from orderbench.solvers.tsp.tours import dummy_matrix, dummy_penalty, is_permutation, path_length
from tests.solvers._tsp_helpers import euclidean


@pytest.mark.parametrize("n", [8, 11, 14])
@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("start", [0, None])
def test_ils_finds_the_optimum_of_small_instances(n, seed, start):
    """With a few hundred kicks ILS reaches Held-Karp's optimum at n <= 14."""
    d = euclidean(n, 10 * n + seed)
    res = iterated_local_search(d, start, time_limit_s=30, rng=np.random.default_rng(seed),
                                max_kicks=500)
    assert is_permutation(res.order, n) and not res.optimal
    assert res.length == pytest.approx(held_karp(d, start).length, rel=1e-9)


def test_ils_improves_on_its_start_and_keeps_the_start_node():
    """On 300 points the result is a path from the start, shorter than nearest neighbour."""
    from orderbench.solvers.tsp.construct import nearest_neighbour

    d = euclidean(300, 5)
    res = iterated_local_search(d, 17, time_limit_s=30, rng=np.random.default_rng(0),
                                max_kicks=2000)
    assert res.order[0] == 17 and is_permutation(res.order, 300)
    assert res.length < 0.9 * nearest_neighbour(d, 17).length
    assert res.length == pytest.approx(path_length(d, res.order))


def test_ils_same_seed_same_result_and_seeds_matter():
    """With a kick budget the result depends on the seed only."""
    d = euclidean(400, 9)
    runs = [iterated_local_search(d, 0, time_limit_s=60, rng=np.random.default_rng(s),
                                  max_kicks=30).order for s in (4, 4, 5)]
    assert runs[0] == runs[1]
    assert runs[0] != runs[2]


def test_ils_honours_its_time_limit():
    """Without a kick budget the search stops close to the limit, not before."""
    d = euclidean(400, 1)
    t0 = time.perf_counter()
    iterated_local_search(d, 0, time_limit_s=0.6, rng=np.random.default_rng(0))
    elapsed = time.perf_counter() - t0
    assert 0.5 <= elapsed <= 0.6 * 1.1 + 0.5


def test_ils_open_path_never_separates_the_dummy_on_huge_coordinates():
    """Coordinates of 1e7 (near-parallel scale) still give a valid, 2-opt-stable path."""
    d = euclidean(60, 3, scale=1e7)
    res = iterated_local_search(d, 0, time_limit_s=30, rng=np.random.default_rng(1),
                                max_kicks=300)
    assert res.order[0] == 0 and is_permutation(res.order, 60)
    dm = dummy_matrix(d, 0, dummy_penalty(d))
    assert dm[60, 0] == 0.0
    o = res.order
    for i in range(1, 59):  # no improving 2-opt move of the open path is left
        for j in range(i + 1, 59):
            delta = d[o[i - 1], o[j]] + d[o[i], o[j + 1]] - d[o[i - 1], o[i]] - d[o[j], o[j + 1]]
            assert delta > -1e-9 * res.length


def _random_tour_state(n, seed):
    from orderbench.solvers.tsp.local_search import _TourState

    rng = np.random.default_rng(seed)
    return _TourState(rng.permutation(n).astype(np.int64))


@pytest.mark.parametrize("max_depth", [1, 3, 10])
def test_local_search_reports_the_true_change_and_leaves_no_2opt_move(max_depth):
    """From a random tour, the returned change equals the recomputed one; 2-opt stable."""
    from orderbench.solvers.tsp.lk_moves import local_search
    from orderbench.solvers.tsp.local_search import neighbour_lists
    from orderbench.solvers.tsp.tours import tour_length

    n = 80
    d = euclidean(n, 31)
    st = _random_tour_state(n, 2)
    before = tour_length(d, st.t)
    st.queue_all()
    change = local_search(d, neighbour_lists(d, n - 1), st.t, st.pos, st.queue, st.inq,
                          st.state, 1e-12, max_depth, np.array([5, 3]))
    assert is_permutation(st.t, n) and np.array_equal(st.t[st.pos], np.arange(n))
    assert before + change == pytest.approx(tour_length(d, st.t), rel=1e-9)
    t = st.t
    for i in range(n):  # full neighbour lists: no improving 2-opt move is left anywhere
        for j in range(i + 2, n if i > 0 else n - 1):
            a, b, c, e = t[i], t[i + 1], t[j], t[(j + 1) % n]
            assert d[a, c] + d[b, e] - d[a, b] - d[c, e] > -1e-9


def test_lk_chains_beat_plain_2opt_with_or_opt():
    """Depth-10 LK chains end shorter than depth 1 (2-opt + Or-opt) from the same tours."""
    from orderbench.solvers.tsp.lk_moves import local_search
    from orderbench.solvers.tsp.local_search import neighbour_lists
    from orderbench.solvers.tsp.tours import tour_length

    d = euclidean(300, 4)
    neigh = neighbour_lists(d, 8)
    totals = {}
    for depth in (1, 10):
        lengths = []
        for seed in range(3):
            st = _random_tour_state(300, seed)
            st.queue_all()
            local_search(d, neigh, st.t, st.pos, st.queue, st.inq, st.state, 1e-12, depth,
                         np.array([5, 3]))
            lengths.append(tour_length(d, st.t))
        totals[depth] = sum(lengths)
    assert totals[10] < totals[1]


def test_segment_swap_replaces_exactly_three_edges():
    """swap_after_cuts turns a|b..c|d..e|f into a|d..e|b..c|f and keeps pos consistent."""
    from orderbench.solvers.tsp.lk_kicks import swap_after_cuts

    for cuts in [(2, 5, 9), (0, 1, 2), (3, 10, 11), (1, 7, 11)]:
        t = np.arange(12, dtype=np.int64)
        pos = np.arange(12, dtype=np.int64)
        a, b, c, d, e, f = swap_after_cuts(t, pos, np.empty(12, dtype=np.int64), *cuts)
        assert np.array_equal(t[pos], np.arange(12)) and is_permutation(t, 12)
        edges = {frozenset((int(t[k]), int(t[(k + 1) % 12]))) for k in range(12)}
        old = {frozenset((k, (k + 1) % 12)) for k in range(12)}
        removed = {frozenset((a, b)), frozenset((c, d)), frozenset((e, f))}
        added = {frozenset((a, d)), frozenset((e, b)), frozenset((c, f))}
        assert len(removed) == 3 and edges == (old - removed) | added


def _kruskal_cost(d, nodes, forced=None):
    """Minimum spanning tree cost on ``nodes`` containing edge ``forced`` (Kruskal)."""
    parent = {v: v for v in nodes}

    def root(v):
        while parent[v] != v:
            v = parent[v]
        return v

    total = 0.0
    edges = sorted((d[i, j], i, j) for i in nodes for j in nodes if i < j)
    if forced is not None:
        edges.insert(0, (d[forced], *forced))
    for w, i, j in edges:
        ri, rj = root(i), root(j)
        if ri != rj:
            parent[ri] = rj
            total += w
    return total


def test_alpha_lists_match_the_definition_on_a_small_matrix():
    """Without ascent, alpha(i, j) = (shortest 1-tree with edge ij) - (shortest 1-tree)."""
    from orderbench.solvers.tsp.lk_alpha import alpha_lists

    n = 8
    d = euclidean(n, 12)
    rest = list(range(1, n))
    tree = _kruskal_cost(d, rest)
    c0 = sorted(d[0, 1:])
    best = tree + c0[0] + c0[1]
    alpha = np.full((n, n), np.inf)
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            if 0 in (i, j):
                other = i + j
                second = [w for w in sorted(d[0, 1:]) if w != d[0, other]][0]
                alpha[i, j] = tree + d[0, other] + second - best
            else:
                alpha[i, j] = (_kruskal_cost(d, rest, (min(i, j), max(i, j)))
                               + c0[0] + c0[1] - best)
    lists = alpha_lists(d, n - 1, upper_bound=10.0, steps=0)
    for i in range(n):
        expected = sorted((j for j in range(n) if j != i), key=lambda j: (round(alpha[i, j], 12),
                                                                          d[i, j]))
        assert list(lists[i]) == expected, i


def test_alpha_candidates_hold_most_optimal_edges_of_pcb442_with_six_per_node():
    """The default 6 alpha-nearest candidates contain >= 99 % of an optimal tour's edges."""
    from pathlib import Path

    from orderbench.solvers.tsp.construct import nearest_neighbour
    from orderbench.solvers.tsp.lk_alpha import alpha_lists
    from orderbench.solvers.tsp.tsplib import read_tsplib

    folder = Path(__file__).resolve().parents[2] / "instances" / "tsplib"
    d = read_tsplib(folder / "pcb442.tsp").distance_matrix()
    text = (folder / "pcb442.opt.tour").read_text().split("TOUR_SECTION")[1].split()
    tour = [int(x) - 1 for x in text if x.isdigit()]
    lists = [set(row) for row in alpha_lists(d, 6, nearest_neighbour(d, None).length).tolist()]
    covered = sum(b in lists[a] or a in lists[b]
                  for a, b in zip(tour, tour[1:] + tour[:1], strict=True))
    assert covered >= 0.99 * len(tour)


def test_bad_options_are_refused_with_their_name():
    """max_depth, walk_share, candidates and construction are checked with a message
    naming them."""
    d = euclidean(20, 1)
    rng = np.random.default_rng(0)
    for kwargs, word in [({"max_depth": 0}, "max_depth"), ({"walk_share": 2.0}, "walk_share"),
                         ({"candidates": "quadrant"}, "candidates"),
                         ({"construction": "christofides"}, "construction")]:
        with pytest.raises(ValueError, match=word):
            iterated_local_search(d, 0, time_limit_s=1, rng=rng, max_kicks=1, **kwargs)


def test_accept_slack_still_returns_the_best_tour_seen():
    """With a slack the walk may get worse, but the result is never above the descent's."""
    d = euclidean(200, 6)
    rng = np.random.default_rng(0)
    descent = iterated_local_search(d, 0, time_limit_s=30, rng=rng, max_kicks=0)
    slack = iterated_local_search(d, 0, time_limit_s=30, rng=np.random.default_rng(1),
                                  max_kicks=300, accept_slack=2.0)
    assert slack.order[0] == 0 and is_permutation(slack.order, 200)
    assert slack.length <= descent.length
    assert slack.length == pytest.approx(path_length(d, slack.order))
    with pytest.raises(ValueError, match="accept_slack"):
        iterated_local_search(d, 0, time_limit_s=1, rng=rng, max_kicks=1, accept_slack=-1.0)


def test_random_walk_kicks_give_valid_improving_paths():
    """walk_share=1 (every kick a random-walk kick) still returns a valid, improved path."""
    d = euclidean(200, 7)
    descent = iterated_local_search(d, 3, time_limit_s=30, rng=np.random.default_rng(0),
                                    max_kicks=0)
    walk = iterated_local_search(d, 3, time_limit_s=30, rng=np.random.default_rng(0),
                                 max_kicks=300, walk_share=1.0)
    assert walk.order[0] == 3 and is_permutation(walk.order, 200)
    assert walk.length <= descent.length and walk.stats["kicks"] == 300


@pytest.mark.parametrize("construction", ["auto", "greedy", "nearest-neighbour"])
@pytest.mark.parametrize("start", [0, None])
def test_both_starting_tours_give_valid_descents(construction, start):
    """Greedy and nearest-neighbour starts both give a valid path or tour after the first
    descent (no kick), and the stats say where the time went."""
    d = euclidean(250, 12)
    res = iterated_local_search(d, start, time_limit_s=30, rng=np.random.default_rng(0),
                                max_kicks=0, construction=construction)
    assert is_permutation(res.order, 250) and res.order[0] == 0
    for phase in ("candidates_s", "construction_s", "descent_s", "kicks_s"):
        assert res.stats[phase] >= 0.0
    # No kick: the result is the descent's tour (an open path's length without the dummy).
    assert res.stats["descent_length"] == pytest.approx(res.length, rel=1e-9)


def test_an_open_path_starts_from_nearest_neighbour_by_default():
    """"auto" is nearest neighbour on an open path (greedy can leave an outlier inside it,
    which no LK move fixes) and greedy on a closed tour."""
    d = euclidean(120, 13)
    for start, same_as in ((0, "nearest-neighbour"), (None, "greedy")):
        a, b = (iterated_local_search(d, start, time_limit_s=30, rng=np.random.default_rng(0),
                                      max_kicks=0, construction=c).order
                for c in ("auto", same_as))
        assert a == b
