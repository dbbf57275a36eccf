"""Exact symmetric TSP by branch-and-cut: root LP with pricing, then SCIP's tree with separation.

The formulation has one binary ``x_e`` per undirected edge, degree equations
``x(delta(v)) = 2``, subtour constraints ``x(delta(S)) >= 2`` and blossoms.  An open path
from a fixed start is the closed tour on the dummy-node matrix of
:mod:`orderbench.solvers.tsp.tours` with the edge (dummy, start) forced to 1.

The algorithm, in the order it runs (after Concorde's, Applegate, Bixby, Chvátal and Cook):

1. **Upper bound.** LKH-3 (through elkai, when installed) and iterated local search (2-opt + Or-opt,
   :func:`~orderbench.solvers.tsp.local_search.iterated_local_search`) gives the incumbent.
2. **Root LP** (:mod:`~orderbench.solvers.tsp.root_lp`): cutting planes (exact subtour
   separation by Stoer-Wagner phase cuts on the shrunk support graph of
   :mod:`~orderbench.solvers.tsp.shrinking`, Padberg-Hong blossoms, block combs of
   :mod:`~orderbench.solvers.tsp.combs`) over a sparse edge set
   (8 nearest neighbours and the incumbent's edges) in one incremental HiGHS model, and
   pricing of the complete graph by reduced costs; the Lagrangian bound of its duals is a
   valid lower bound whatever the edge set.
3. **Reduced-cost fixing.** Edges with ``r_e > t`` cannot be in a tour shorter than
   ``LB + t``; only the others enter the tree, so ``min(LB + t, tree bound)`` is a valid
   bound of the complete problem.  ``t = UB - LB`` keeps every edge of a better tour; when
   that is far more than 10 edges per node (near-degenerate instances with a heuristic
   tour slightly above the optimum), a first pass uses the smaller ``t`` that keeps 10
   per node and asks SCIP only for tours below ``LB + t`` (its objective limit): a tour
   found there is the global optimum, and if there is none, ``LB + t`` is a proven bound
   and the next pass doubles the number of edges (at most up to the full gap).
4. **Tree** (:mod:`~orderbench.solvers.tsp.scip_tree`): SCIP branch-and-cut on the kept
   edges with the root's pool as rows, a subtour constraint handler enforcing tours and
   separating subtours, blossoms and combs at every node, SCIP's reduced-cost fixing
   against its node LPs, reliability branching with its strong branching capped, warm
   started from the incumbent; the tree's cuts are kept for the next pass.
5. **Anytime reporting** (optional callbacks): each shorter tour (warm starts, SCIP's
   new best solutions) and each higher valid bound (the root's once its pool has been
   checked on the warm-start tour, then SCIP's global dual bound capped at the pass's
   cutoff) as soon as it is known; the returned tour last.
6. **Validation.** Every cut of the pool must hold for every tour known to be feasible
   (the heuristic's and the final one), and the bound must not exceed any of their
   lengths.  A contradiction means an invalid cut (a bug): the result is then returned
   as merely feasible, without a bound, with the reason in ``stats["validation_error"]``.

Why SCIP for the tree and not a hand-written search over HiGHS: both were measured after
the same root, fixing and cut pool, separating the same cuts at every node
(``benchmarks/compare_tree_engines.py``; uniform problem A, shared machine with load 8-10,
so noisy).  A depth-first HiGHS tree (branch on the edge nearest 1/2, prune by the node LP)
won where the tree is small (both n = 100 and one n = 150 instance: 0.4-0.9 s against
SCIP's 0.6-1.7 s, mostly set-up) and lost on the three harder ones (one n = 150, both
n = 200): 14-20 s and 600-1100 nodes where SCIP took 1.5-5 s and 1-7 nodes -- SCIP's
reliability (strong) branching and its root cuts are what the tree needs, and writing
them again in Python is not competitive.  HiGHS stays the root's LP solver because the
root needs the full duals over all edges for pricing, and one incremental HiGHS model
gives them cheaply.

The root bound reported (``stats["root_bound"]``) is the root node's: the HiGHS loop's
bound (``stats["root_lp_bound"]``) raised by SCIP's root node of the first pass (its
general-purpose cuts, this module's separation and root strong branching), capped at that
pass's cutoff like every tree bound.  ``stats`` also counts the fractional edges of the
HiGHS root point (``root_fractional_edges``, ``root_fractional_nodes`` and, for an open
path, ``root_fractional_dummy_edges``).  Measured on uniform n = 500 (problem A, seeds
0-9): 97-382 fractional edges touching 83-295 nodes, yet the dummy's edges integral at
the root on 9 of the 10 seeds (the tenth splits the end 1/2-1/2 between two far points),
and only the LP's end survives reduced-cost fixing among the dummy's 500 edges: the free
end is not what makes these LPs fractional.  Problem A's meeting points are heavy-tailed
(a few lie tens to hundreds of times farther out than the median), and on the two seeds
with the weakest roots (0.09 % and 0.16 % below the warm-start tour, against 0.002-0.03 %
on the others) the costliest fractional edges are 1/2-edges at those far points; the
combs that cut them off (a tooth with two handle nodes, a handle closed by a path of
1-edges: :mod:`~orderbench.solvers.tsp.combs`) took seed 2's root LP gap to 0.002 %.

Costs are divided by the mean incumbent edge for conditioning, except when they are all
integers (TSPLIB), where the integral objective lets SCIP round its bound up.

What combs bought (root LP alone, TSPLIB closed tours, ``(optimum - root bound) /
optimum``, without -> with combs): eil51 0.31 -> 0.06 %, st70 0.26 -> 0.05 %, kroA100
0.50 -> 0.08 %, ch130 0.21 -> 0.11 %, kroA200 0.86 -> 0.70 %, lin318 0.18 -> 0.12 %,
pcb442 0.19 -> 0.09 %; pr226 unchanged at 0.04 %.  With them kroA200, pr226, lin318 and
pcb442 were proven in 3-33 s (``results/benchmarks/``).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.tsp.cuts import Blossom, CutPool
from orderbench.solvers.tsp.local_search import iterated_local_search, neighbour_lists
from orderbench.solvers.tsp.root_lp import RootLp, solve_root_lp
from orderbench.solvers.tsp.scip_tree import solve_tree
from orderbench.solvers.tsp.tours import (
    TspResult,
    check_distance_matrix,
    check_start,
    dummy_matrix,
    order_length,
    path_to_tour,
    rotate_tour,
    tour_length,
    tour_to_path,
)

log = logging.getLogger(__name__)

#: Nearest neighbours per node in the root LP's first edge set.
LP_NEIGHBOURS = 8
#: Slack on reduced-cost fixing, in units of the mean edge length: guards the float
#: rounding of reduced costs (each a sum of a few hundred duals).
FIXING_SLACK = 1e-6
#: Relative tolerance of the validation checks (cut left-hand sides, bound against lengths).
VALIDATION_TOLERANCE = 1e-7
#: Edges per node kept in the first tree pass when the full gap would keep many more.
TREE_EDGES_PER_NODE = 10
#: Time to build the SCIP model, per kept edge (measured 1.8e-4 s at n = 1000 on the
#: shared machine); the tree is not started without twice that much time left.
BUILD_S_PER_EDGE = 2e-4
#: Time kept back at the end for validation and returning: this share of the limit plus
#: :data:`RESERVE_S` (measured: 0.25 s of work outside the tree at n = 1000).
RESERVE_SHARE = 0.02
RESERVE_S = 0.1
#: Share of the warm-start time given to LKH-3 (the local search gets the rest).  Measured
#: on uniform n = 500 (problem A, seeds 0-9, warm start 5.2 s): with a share of 0.4 LKH's
#: tour was the shorter one (or tied) on all ten seeds, so it gets most of the time now.
LKH_SHARE = 0.75
#: Least share of the time limit given to the warm start.  At n = 1000 with 600 s the
#: incumbent decides the proof, and LKH's 7.7 s of the old default (0.2 s + 10 ms per
#: node) are wall-clock seconds: nice'd beside normal-priority work LKH returned no tour
#: in them (uniform n = 1000, problem A, seed 0, load 3-4), the local search's path,
#: 0.036 % above the best known one, became the incumbent, and the tree ended 600 s at a
#: 0.004 % gap; on a quiet machine 7.7 s and 30 s both find the best known path.  With
#: 30 s (5 %) LKH found it at load 3, and the solve was proven in 104 s.  5 % of the
#: limit changes nothing at n = 500 with 60 s (5.2 s either way).
WARM_START_LIMIT_SHARE = 0.05
#: Most of that share at n = 1000, growing with n ** 2 (LKH's ascent, what fails first
#: under load, grows faster).
WARM_START_LARGE_S = 30.0
#: LKH runs only with this much time (its preprocessing cannot be interrupted: about
#: 0.5 s at n = 500 on the shared machine) and from this many nodes.
LKH_MIN_S = 1.0
LKH_MIN_NODES = 100
#: Relative amount by which a reported bound is rounded down (SCIP's dual bounds carry its
#: feasibility tolerance of 1e-6 on rows; their objective effect is far smaller).
SAFE_BOUND_REL = 1e-9


@dataclass(frozen=True)
class _Problem:
    """The closed-tour form of the request: ``cost`` on m nodes with ``forced`` edges."""

    dist: NDArray[np.float64]
    start: int | None
    cost: NDArray[np.float64]
    forced: NDArray[np.bool_]

    @property
    def n(self) -> int:
        return int(self.dist.shape[0])

    @property
    def m(self) -> int:
        return int(self.cost.shape[0])

    def order(self, tour: NDArray[np.int64]) -> tuple[int, ...]:
        if self.start is None:
            return rotate_tour(tour, 0)
        return tour_to_path(tour, self.start, self.n)


def _closed_form(dist: NDArray[np.float64], start: int | None) -> _Problem:
    n = dist.shape[0]
    if start is None:
        return _Problem(dist, None, dist, np.zeros((n, n), dtype=bool))
    forced = np.zeros((n + 1, n + 1), dtype=bool)
    forced[n, start] = forced[start, n] = True
    return _Problem(dist, start, dummy_matrix(dist, start, 0.0), forced)


def _tour_edges(tour: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    return tour, np.roll(tour, -1)


def _edge_mask(m: int, tour: NDArray[np.int64]) -> NDArray[np.bool_]:
    mask = np.zeros((m, m), dtype=bool)
    a, b = _tour_edges(tour)
    mask[a, b] = mask[b, a] = True
    return mask


def violated_cut(pool: CutPool, tour: NDArray[np.int64]) -> str | None:
    """A description of the first pool cut that the tour violates, or None.

    Every subtour, blossom and comb inequality holds for every tour, so a violated one is a
    cut that is not valid.
    """
    m = pool.m
    a, b = _tour_edges(np.asarray(tour, dtype=np.int64))
    for k, s in enumerate(pool.subtours):
        crossing = int(np.count_nonzero(s[a] != s[b]))
        if crossing < 2:
            return f"subtour cut {k} (|S| = {int(s.sum())}) is crossed {crossing} times"
    in_tour = set((np.minimum(a, b) * m + np.maximum(a, b)).tolist())
    for k, blossom in enumerate(pool.blossoms):
        inside = int(np.count_nonzero(blossom.handle[a] & blossom.handle[b]))
        t = blossom.teeth
        teeth_used = sum(code in in_tour
                         for code in (np.minimum(t[:, 0], t[:, 1]) * m
                                      + np.maximum(t[:, 0], t[:, 1])).tolist())
        lhs = inside + teeth_used
        if lhs > blossom.rhs + VALIDATION_TOLERANCE:
            return f"blossom cut {k} has lhs {lhs:g} > rhs {blossom.rhs:g}"
    for k, comb in enumerate(pool.combs):
        lhs = float(comb.coefficients(a, b).sum())
        if lhs > comb.rhs + VALIDATION_TOLERANCE:
            return f"comb cut {k} has lhs {lhs:g} > rhs {comb.rhs:g}"
    return None


def invalid_blossom_for_testing(tour: NDArray[np.int64]) -> Blossom:
    """An *invalid* cut that ``tour`` violates: a "blossom" with two teeth.

    The handle is the first half of the tour and the teeth are its two boundary edges, so
    ``x(E(H)) + x(T) = |H| + 1 > |H| + 1/2``.  Only the tests use it, to check that the
    validation step catches a wrong cut instead of reporting a false optimum.
    """
    m = tour.size
    half = max(2, m // 2)
    handle = np.zeros(m, dtype=bool)
    handle[tour[:half]] = True
    teeth = np.array([[tour[-1], tour[0]], [tour[half - 1], tour[half]]], dtype=np.int64)
    return Blossom(handle, teeth)


def _scale(cost: NDArray[np.float64], ub: float, m: int) -> float:
    """1 for integral costs (SCIP then uses an integral objective), else the mean tour edge."""
    if np.all(cost == np.round(cost)) and cost.max() < 2.0 ** 40:
        return 1.0
    return ub / m


#: Called with each new best order (as returned) and its length, in the caller's units.
OrderCallback = Callable[[tuple[int, ...], float], None]
#: Called with each improved valid lower bound, in the caller's units.
BoundCallback = Callable[[float], None]


class _Reporter:
    """Forwards improvements only (shorter orders, higher bounds) to optional callbacks.

    Bounds are turned into the caller's units by the scale and rounded down a little
    (``SAFE_BOUND_REL``), and never exceed the shortest known tour: SCIP's bounds carry its
    feasibility tolerance, and a trace bound above the verified optimum would be a lie.
    """

    def __init__(self, prob: _Problem, on_order: OrderCallback | None,
                 on_bound: BoundCallback | None) -> None:
        self.prob = prob
        self.on_order = on_order
        self.on_bound = on_bound
        self.best_length = math.inf
        self.best_bound = -math.inf

    def tour(self, tour: NDArray[np.int64]) -> None:
        length = tour_length(self.prob.cost, tour)
        if length < self.best_length:
            self.best_length = length
            if self.on_order is not None:
                order = self.prob.order(tour)
                self.on_order(order, order_length(self.prob.dist, order, self.prob.start))

    def bound(self, value: float) -> None:
        value = min(value - SAFE_BOUND_REL * abs(value), self.best_length)
        if value > self.best_bound:
            self.best_bound = value
            if self.on_bound is not None:
                self.on_bound(value)


def _warm_start(prob: _Problem, time_s: float, rng: np.random.Generator,
                stats: dict[str, float | int | str | None], report: _Reporter
                ) -> NDArray[np.int64]:
    """The first incumbent: LKH-3 (when ``elkai`` is installed and the budget allows its
    uninterruptible preprocessing) on :data:`LKH_SHARE` of ``time_s``, then the iterated
    local search on the rest; the shorter tour wins.

    Measured on uniform n = 500 (problem A, seeds 0-2): LKH's 1-s tour was shorter than
    the 5-s local search's on two seeds (by 0.025 % and 0.003 %) and longer on the third;
    on seeds 0-9 LKH's 2-s tour was never longer than the local search's 3-s tour (hence
    :data:`LKH_SHARE`); a tree whose cutoff is the optimum only has to prove the bound.
    """
    d, start = prob.dist, prob.start
    tours: list[tuple[float, NDArray[np.int64], str]] = []
    lkh_s = LKH_SHARE * time_s
    if prob.n >= LKH_MIN_NODES and lkh_s >= LKH_MIN_S:
        try:
            from orderbench.solvers.tsp.lkh import solve_tsp_lkh
        except ImportError:  # elkai is optional
            solve_tsp_lkh = None
        if solve_tsp_lkh is not None:
            t0 = time.perf_counter()
            res = solve_tsp_lkh(d, start, time_limit_s=lkh_s,
                                seed=int(rng.integers(2 ** 31 - 1)))
            time_s -= time.perf_counter() - t0
            tour = (np.array(res.order, dtype=np.int64) if start is None
                    else path_to_tour(res.order, prob.n))
            tours.append((tour_length(prob.cost, tour), tour, "lkh"))
            report.tour(tour)
    heur = iterated_local_search(d, start, time_limit_s=max(time_s, 1e-3), rng=rng)
    tour = (np.array(heur.order, dtype=np.int64) if start is None
            else path_to_tour(heur.order, prob.n))
    tours.append((tour_length(prob.cost, tour), tour, "local-search"))
    report.tour(tour)
    length, best, source = min(tours, key=lambda t: t[0])
    stats["heuristic_length"] = length
    stats["heuristic_source"] = source
    return best


def default_heuristic_time_s(n: int, time_limit_s: float) -> float:
    """The warm start's default budget: 0.2 s + 10 ms per node, or, when that is more,
    :data:`WARM_START_LIMIT_SHARE` of the limit up to :data:`WARM_START_LARGE_S` times
    ``(n / 1000) ** 2``; at most 15 % of the limit.

    The second term only matters for large instances with long limits (30 s at n = 1000
    with 600 s, 18 s for rat783): small ones are proven in seconds and would only wait."""
    extra_s = min(WARM_START_LIMIT_SHARE * time_limit_s, WARM_START_LARGE_S * (n / 1000) ** 2)
    return min(max(0.2 + 0.01 * n, extra_s), 0.15 * time_limit_s)


def _deadline(time_limit_s: float) -> Deadline:
    """The solve's deadline, keeping back ``RESERVE_SHARE`` of the limit plus ``RESERVE_S``
    (at most half the limit) for validation and returning."""
    reserve_s = min(RESERVE_SHARE * time_limit_s + RESERVE_S, 0.5 * time_limit_s)
    share = reserve_s / time_limit_s if time_limit_s > 0 else 0.0
    return Deadline(time_limit_s, reserve_share=share, max_reserve_s=reserve_s)


def solve_tsp_branch_and_cut(
    dist: NDArray[np.float64],
    start: int | None = 0,
    *,
    time_limit_s: float,
    rng: np.random.Generator,
    heuristic_time_s: float | None = None,
    inject_invalid_cut: bool = False,
    use_combs: bool = True,
    on_order: OrderCallback | None = None,
    on_bound: BoundCallback | None = None,
) -> TspResult:
    """Optimal open path from ``start`` (closed tour for ``start=None``), proven by branch-and-cut.

    Parameters
    ----------
    dist : ndarray, shape (n, n)
        Symmetric float64 distances.
    start : int or None
        First node of an open path, or None for a closed tour.
    time_limit_s : float
        Wall-clock budget for the whole solve (heuristic, root, tree).
    rng : numpy.random.Generator
        Seeds the heuristic that gives the first incumbent.
    heuristic_time_s : float, optional
        Time for the first incumbent (default :func:`default_heuristic_time_s`: 0.2 s +
        10 ms per node, or 5 % of the limit up to 30 s * (n / 1000) ** 2 when that is more,
        at most 15 % of the limit).
    inject_invalid_cut : bool
        Test hook: add :func:`invalid_blossom_for_testing` to the root pool.  The result must
        then carry ``stats["validation_error"]`` and no optimality claim.
    use_combs : bool
        Separate combs (:mod:`~orderbench.solvers.tsp.combs`) at the root and in the tree
        (default True; False gives the subtour + blossom code, for comparisons).
    on_order, on_bound : callable, optional
        Anytime reporting: each new best order with its length (the warm-start path, then
        every better tour of the tree) and each improved valid lower bound (the root's,
        then the tree's global dual bound capped as in step 3).  The returned order was
        reported last.

    Returns
    -------
    TspResult
        ``optimal=True`` with ``lower_bound`` equal to the length (up to SCIP's tolerance)
        when proven; otherwise the best tour with the best valid lower bound.  ``stats``
        has ``root_bound`` (the root node's) and ``root_lp_bound`` (the HiGHS loop's),
        ``root_gap`` and ``root_lp_gap`` (against the returned length), ``nodes``, cuts by
        family and the root point's fractional edge counts.
    """
    t_start = time.perf_counter()
    deadline = _deadline(time_limit_s)
    d = check_distance_matrix(dist)
    check_start(d.shape[0], start)
    prob = _closed_form(d, start)
    m = prob.m
    stats: dict[str, float | int | str | None] = {}
    report = _Reporter(prob, on_order, on_bound)

    def finish(tour: NDArray[np.int64], bound: float | None, optimal: bool) -> TspResult:
        order = prob.order(tour)
        length = order_length(d, order, start)
        report.tour(tour)
        if bound is not None:
            bound = min(bound, length)
            report.bound(bound)
        for key in ("root", "root_lp"):
            root_bound = stats.get(f"{key}_bound")
            if isinstance(root_bound, float) and length > 0:
                stats[f"{key}_gap"] = max(0.0, (length - root_bound) / length)
        stats["runtime_s"] = round(time.perf_counter() - t_start, 4)
        return TspResult(order, length, bound, optimal, dict(stats))

    if m <= 3:  # a single tour exists
        tour = np.arange(m, dtype=np.int64)
        return finish(tour, tour_length(prob.cost, tour), True)

    h_time = heuristic_time_s if heuristic_time_s is not None else default_heuristic_time_s(
        prob.n, time_limit_s)
    incumbent = _warm_start(prob, min(h_time, deadline.remaining_s()), rng, stats, report)
    ub = tour_length(prob.cost, incumbent)
    stats["heuristic_s"] = round(time.perf_counter() - t_start, 4)
    if ub <= 0.0:
        return finish(incumbent, 0.0, True)
    scale = _scale(prob.cost, ub, m)
    c = prob.cost / scale
    ub_c = ub / scale

    nb = neighbour_lists(c, LP_NEIGHBOURS)
    first_i = np.concatenate([np.repeat(np.arange(m), nb.shape[1]), _tour_edges(incumbent)[0]])
    first_j = np.concatenate([nb.ravel(), _tour_edges(incumbent)[1]])
    extra = [invalid_blossom_for_testing(incumbent)] if inject_invalid_cut else None
    root = solve_root_lp(c, prob.forced, (first_i, first_j), deadline,
                         extra_blossoms=extra, use_combs=use_combs)
    stats.update(root.stats)
    bound_c = root.bound if root.reduced_costs is not None else None
    stats["root_bound"] = stats["root_lp_bound"] = None if bound_c is None else bound_c * scale
    stats.update(_fractionality(root, prob))
    stats["root_converged"] = int(root.converged)
    stats.update({"nodes": 0, "tree_subtour_cuts": 0, "tree_blossom_cuts": 0,
                  "tree_comb_cuts": 0})
    pools = [root.pool]
    best_tour, best_len = incumbent, ub

    def validated(tour: NDArray[np.int64], bound: float | None, optimal: bool) -> TspResult:
        problem = _validation_error(pools, [incumbent, tour], bound, [ub, best_len], prob.cost)
        if problem is not None:
            log.error("branch-and-cut result rejected by validation: %s", problem)
            stats["validation_error"] = problem
            return finish(tour, None, False)
        return finish(tour, bound, optimal)

    if bound_c is None or root.reduced_costs is None:
        return validated(best_tour, None, False)
    if violated_cut(root.pool, incumbent) is not None:
        # A root cut that the heuristic's tour violates: no bound of it may be reported.
        return validated(best_tour, None, False)
    bound = bound_c * scale
    report.bound(bound)
    if bound_c >= ub_c - 1e-9 * abs(ub_c) or (scale == 1.0 and math.ceil(bound_c - 1e-6) >= ub_c):
        return validated(best_tour, ub, True)
    if not root.converged or deadline.expired():
        return validated(best_tour, bound, False)

    r = root.reduced_costs
    always = np.triu(_edge_mask(m, incumbent) | prob.forced, k=1)
    threshold = _first_threshold(r, ub_c - bound_c, TREE_EDGES_PER_NODE * m)
    tree_pool = CutPool(m)
    stats["tree_passes"] = 0
    while True:
        # Every tour shorter than bound + threshold uses kept edges only (r_e is a lower
        # bound on what edge e adds above the root bound).
        cutoff_c = bound_c + threshold
        keep = np.triu(r <= threshold + FIXING_SLACK, k=1) | always
        ki, kj = np.nonzero(keep)
        stats["tree_edges"] = int(ki.size)
        stats["tree_passes"] += 1
        if deadline.remaining_s() < 2 * BUILD_S_PER_EDGE * ki.size:
            # Not even time to build the SCIP model: the root's bound is the answer.
            pools.append(tree_pool)
            return validated(best_tour, bound, False)
        seed_pool = root.pool.copy()
        seed_pool.extend(tree_pool)
        start_tour = best_tour if keep[_upper(best_tour)].all() else incumbent
        # Below the full gap, SCIP only looks for tours under the cutoff: the others may
        # use dropped edges, and proving that none is below it is the bound wanted.
        full = threshold >= (best_len / scale - bound_c) * (1 - 1e-12)
        limit_c = None if full else cutoff_c
        pass_cutoff_c = cutoff_c

        def tree_bound(value_c: float, cap_c: float = pass_cutoff_c) -> None:
            # The restricted tree's bound, capped at the pass's cutoff, bounds every tour.
            report.bound(min(value_c, cap_c) * scale)

        t_tree = time.perf_counter()
        tree = solve_tree(c, ki.astype(np.int64), kj.astype(np.int64), prob.forced, seed_pool,
                          start_tour, deadline, objective_limit=limit_c, use_combs=use_combs,
                          on_tour=report.tour, on_bound=tree_bound)
        stats["tree_s"] = round(float(stats.get("tree_s", 0.0)) + time.perf_counter() - t_tree, 4)
        log.info("tree pass %d: %d edges, threshold %.3g of gap %.3g, %s after %.1f s, "
                 "%d nodes, dual bound %.9g (cutoff %.9g)", stats["tree_passes"], ki.size,
                 threshold, best_len / scale - bound_c, tree.status,
                 time.perf_counter() - t_tree, tree.nodes, tree.dual_bound, cutoff_c)
        stats["nodes"] = int(stats["nodes"]) + tree.nodes
        stats["tree_status"] = tree.status
        stats["tree_build_s"] = round(float(stats.get("tree_build_s", 0.0)) + tree.build_s, 4)
        for key, value in tree.cuts.items():
            stats[key] = int(stats.get(key, 0)) + value
        if tree.pool is not None:
            tree_pool.extend(tree.pool)
        if tree.tour is not None:
            length = tour_length(prob.cost, tree.tour)
            if length < best_len:
                best_tour, best_len = tree.tour, length
        best_c = best_len / scale
        if stats["tree_passes"] == 1 and np.isfinite(tree.root_bound):
            # The root node's bound: the HiGHS loop's, raised by SCIP's root node (its cut
            # rounds and root strong branching), capped like every bound of this pass.
            # SCIP's infinity means the root closed its restricted problem: no tour on the
            # kept edges below min(cutoff, best tour), the tree's included.
            stats["root_bound"] = max(bound_c, min(tree.root_bound, pass_cutoff_c, best_c)) * scale
        if tree.status == "infeasible" and limit_c is not None:
            # No tour on the kept edges is below the cutoff, so none at all: the cutoff is
            # a bound, and the next pass doubles the edge set (at most to the full gap).
            bound = max(bound, min(cutoff_c * scale, best_len))
            report.bound(bound)
            if deadline.expired():
                pools.append(tree_pool)
                return validated(best_tour, bound, False)
            threshold = _next_threshold(r, threshold, best_c - bound_c, 2 * int(ki.size))
            continue
        if np.isfinite(tree.dual_bound):
            bound = max(bound, min(tree.dual_bound, cutoff_c) * scale)
        if tree.optimal and best_c <= cutoff_c * (1 + 1e-12):
            pools.append(tree_pool)
            return validated(best_tour, max(bound, min(tree.dual_bound * scale, best_len)),
                             True)
        if not tree.optimal or deadline.expired():
            pools.append(tree_pool)
            return validated(best_tour, bound, False)
        # The restricted optimum lies above the cutoff: widen the edge set up to it.
        threshold = best_c - bound_c


def _fractionality(root: RootLp, prob: _Problem) -> dict[str, int]:
    """How fractional the root LP's last point is: its fractional edges, the nodes they
    touch, and (open paths) the fractional edges at the dummy node (the free end)."""
    x = root.x
    frac = (x > 1e-6) & (x < 1.0 - 1e-6)
    out = {"root_fractional_edges": int(frac.sum()),
           "root_fractional_nodes": int(np.unique(np.r_[root.ei[frac], root.ej[frac]]).size)}
    if prob.start is not None:
        dummy = prob.n
        out["root_fractional_dummy_edges"] = int(
            (frac & ((root.ei == dummy) | (root.ej == dummy))).sum())
    return out


def _next_threshold(r: NDArray[np.float64], threshold: float, gap: float,
                    target_edges: int) -> float:
    """The threshold of the next pass: about ``target_edges`` edges (twice the last pass),
    at least ``gap / 64`` higher (many reduced costs are tied at 0), at most the gap.

    Growing the edge count rather than the threshold keeps the SCIP model buildable on
    instances whose far outliers make the gap worth hundreds of edges per node.
    """
    ru = r[np.triu_indices(r.shape[0], k=1)]
    k = min(target_edges, ru.size - 1)
    by_count = float(np.partition(ru, k)[k])
    return min(gap, max(by_count, threshold + gap / 64.0))


def _upper(tour: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    a, b = _tour_edges(tour)
    return np.minimum(a, b), np.maximum(a, b)


def _first_threshold(r: NDArray[np.float64], gap: float, target_edges: int) -> float:
    """The reduced-cost threshold of the first tree pass.

    The full gap ``UB - LB`` keeps every edge that may be in a better tour; when that is far
    more than ``target_edges`` edges (a heuristic tour a little above the optimum on a
    near-degenerate instance keeps tens of edges per node), the first pass keeps only the
    ``target_edges`` smallest reduced costs and proves optimality if its tour lies below
    ``LB + threshold``; otherwise the next pass widens the set to the tour it found.
    """
    ru = r[np.triu_indices(r.shape[0], k=1)]
    if np.count_nonzero(ru <= gap) <= 1.5 * target_edges:
        return gap
    return float(min(gap, max(np.partition(ru, target_edges)[target_edges], gap / 8.0)))


def _validation_error(pools: list[CutPool], tours: list[NDArray[np.int64]], bound: float | None,
                      lengths: list[float], cost: NDArray[np.float64]) -> str | None:
    """Why the cuts or the bound contradict the known feasible tours, or None."""
    for tour in tours:
        for pool in pools:
            problem = violated_cut(pool, tour)
            if problem is not None:
                return f"{problem} by a known feasible tour"
    if bound is not None:
        shortest = min(min(lengths), *(tour_length(cost, t) for t in tours))
        if bound > shortest * (1 + VALIDATION_TOLERANCE) + VALIDATION_TOLERANCE:
            return f"lower bound {bound:.10g} exceeds a known tour of length {shortest:.10g}"
    return None
