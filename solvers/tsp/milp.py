"""Exact symmetric TSP by LP cutting planes, reduced-cost fixing and MILP branching.

The formulation has one variable ``x_e in {0, 1}`` per undirected edge, degree constraints
``x(delta(v)) = 2`` and subtour-elimination constraints ``x(delta(S)) >= 2`` added lazily
(Dantzig, Fulkerson and Johnson).  An open path from a fixed start is the closed tour on
the dummy-node matrix of :mod:`orderbench.solvers.tsp.tours` with the edge (dummy, start) forced.

The algorithm, in the order it runs:

1. **Upper bound.** A short iterated local search gives a tour (the warm start and the
   incumbent).
2. **Cutting planes on the LP relaxation** over a sparse edge set (nearest neighbours and the
   incumbent's edges): solve the LP (HiGHS dual simplex through ``scipy.optimize.linprog``),
   separate violated subtour constraints (components on the support graph, Stoer-Wagner
   phase cuts on fractional points, :mod:`orderbench.solvers.tsp.separation`), add them to a pool that is
   never emptied, and re-solve; when no cut is violated, price every edge of the complete
   graph with the LP duals and add those with negative reduced cost (column generation).
3. **Bound and fixing.** For any duals (``pi`` free on degree rows, ``y >= 0`` on cuts) the
   Lagrangian value ``2 sum(pi) + 2 sum(y) + sum_e min(0, r_e)`` is a lower bound on every
   tour, computed here from the duals over all edges, so it is valid whatever the LP's
   tolerances; and a tour using edge e costs at least that bound plus ``r_e``.  Edges with
   ``r_e > UB - LB`` are therefore fixed to 0: what remains is typically 2-4 edges per node.
4. **Branching only if needed.** If the LP optimum is already one integral tour it is
   optimal.  Otherwise the MILP on the remaining edges, with the whole cut pool, is solved by
   PuLP (CBC, or HiGHS); subtours of integer solutions are cut off and the MILP re-solved,
   warm-started from the incumbent, until the MILP optimum is one tour.

On timeout the incumbent is returned with the best lower bound proven so far.

References
----------
G. Dantzig, R. Fulkerson, S. Johnson, "Solution of a large-scale traveling-salesman
problem", Operations Research 2(4), 1954.  D. Applegate, R. Bixby, V. Chvátal, W. Cook,
*The Traveling Salesman Problem: A Computational Study*, Princeton, 2006 (ch. 12, edge
elimination by reduced cost).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
import pulp
from numpy.typing import NDArray
from scipy.optimize import linprog
from scipy.sparse import csr_matrix

from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.kit.mip import MIP_GAP_REL, MipBackend, gap_lower_bound, resolve_backend
from orderbench.solvers.kit.pulp_backends import (
    MIN_BACKEND_TIME_S,
    MipSettings,
    add_variable,
    run_model,
)
from orderbench.solvers.tsp.cuts import CutPool, separate_blossoms
from orderbench.solvers.tsp.local_search import iterated_local_search, neighbour_lists
from orderbench.solvers.tsp.separation import (
    components,
    min_cut_seconds,
    normalise,
    separate_fractional,
)
from orderbench.solvers.tsp.tours import (
    TspResult,
    check_distance_matrix,
    check_start,
    dummy_matrix,
    order_length,
    path_to_tour,
    rotate_tour,
    tour_from_edges,
    tour_length,
    tour_to_path,
)

log = logging.getLogger(__name__)

#: Slack on reduced-cost fixing, in units of the mean edge length: guards the float rounding
#: of the reduced costs (each a sum of a few dozen duals).
FIXING_SLACK = 1e-7
#: Above this many nodes cheap heavy-edge cuts are tried before Stoer-Wagner.  Measured at
#: n = 200: Stoer-Wagner's many phase cuts every round make the later MILP re-solves fewer
#: (7 s vs 16 s on one instance), while at n = 1000 one Stoer-Wagner run takes 2.6 s.
HEURISTIC_SEPARATION_ABOVE = 400
#: Nearest neighbours per node in the initial LP edge set.
LP_NEIGHBOURS = 8
#: Edges added to the MILP model between two looks at the deadline (PuLP adds about 10^4
#: variables per second, so a look every 2048 is a fraction of a second late at most).
BUILD_CHECK_EVERY = 2048
#: Seconds per model variable a backend call takes beyond its time limit (writing the
#: model, the backend reading and presolving it, reading the answer back): measured with
#: CBC, 49,120 variables at n = 500 took 5.4 s on a 1.5 s limit.
BACKEND_OVERHEAD_S_PER_VARIABLE = 8e-5


@dataclass
class _EdgeSet:
    """The LP's edges (i < j) with an index matrix for look-ups."""

    m: int
    ei: NDArray[np.int64] = field(default_factory=lambda: np.empty(0, np.int64))
    ej: NDArray[np.int64] = field(default_factory=lambda: np.empty(0, np.int64))

    def __post_init__(self) -> None:
        self.index = np.full((self.m, self.m), -1, dtype=np.int64)

    def add(self, i: NDArray[np.int64], j: NDArray[np.int64]) -> int:
        a, b = np.minimum(i, j), np.maximum(i, j)
        keep = (a != b) & (self.index[a, b] < 0)
        a, b = a[keep], b[keep]
        if a.size:
            code = np.unique(a * self.m + b)
            a, b = code // self.m, code % self.m
            start = self.ei.size
            self.ei = np.concatenate([self.ei, a])
            self.ej = np.concatenate([self.ej, b])
            self.index[a, b] = self.index[b, a] = np.arange(start, start + a.size)
        return int(a.size)


@dataclass
class _LpState:
    """The last LP solution and its duals (``lam`` on the pool's rows, in ``<=`` form)."""

    x: NDArray[np.float64]
    pi: NDArray[np.float64]
    lam: NDArray[np.float64]


def _tour_edges(tour: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    return tour, np.roll(tour, -1)


def _solve_lp(cost: NDArray[np.float64], edges: _EdgeSet, pool: CutPool,
              fixed_mask: NDArray[np.bool_], time_limit_s: float) -> _LpState | None:
    m, ne = edges.m, edges.ei.size
    c = cost[edges.ei, edges.ej]
    rows = np.concatenate([edges.ei, edges.ej])
    cols = np.concatenate([np.arange(ne), np.arange(ne)])
    a_eq = csr_matrix((np.ones(2 * ne), (rows, cols)), shape=(m, ne))
    a_ub, b_ub = pool.rows(edges.ei, edges.ej)
    lb = np.where(fixed_mask[edges.ei, edges.ej], 1.0, 0.0)
    bounds = np.stack([lb, np.ones(ne)], axis=1)
    res = linprog(c, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=2.0 * np.ones(m), bounds=bounds,
                  method="highs-ds", options={"time_limit": max(time_limit_s, 1e-3)})
    if res.status != 0:
        log.debug("LP not solved: %s", res.message)
        return None
    # Duals of "<=" rows are <= 0 for a minimisation; clipping keeps the bound valid.
    lam = np.zeros(len(pool)) if not len(pool) else np.minimum(0.0, res.ineqlin.marginals)
    return _LpState(np.asarray(res.x), np.asarray(res.eqlin.marginals), lam)


def _reduced_costs(cost: NDArray[np.float64], pool: CutPool, pi: NDArray[np.float64],
                   lam: NDArray[np.float64]) -> NDArray[np.float64]:
    """``r_ij = c_ij - pi_i - pi_j - sum_k lam_k a_k(ij)`` for every pair (dense)."""
    r = cost - pi[:, None] - pi[None, :]
    if len(pool):
        r = r - pool.dual_term(lam)
    return r


def _lagrangian_bound(r: NDArray[np.float64], pi: NDArray[np.float64], lam: NDArray[np.float64],
                      pool: CutPool, fixed_mask: NDArray[np.bool_]) -> float:
    """Lower bound on every tour from duals (pi free, lam <= 0) and their reduced costs:
    ``c x = r x + pi A_eq x + lam A_ub x >= r x + 2 sum(pi) + lam b_ub`` for every tour x."""
    iu, ju = np.triu_indices(r.shape[0], k=1)
    ru = r[iu, ju]
    fixed = fixed_mask[iu, ju]
    cut_part = float(lam @ pool.rhs()) if len(pool) else 0.0
    return float(2.0 * pi.sum() + cut_part + ru[fixed].sum()
                 + np.minimum(ru[~fixed], 0.0).sum())



@dataclass
class _MilpOutcome:
    tour: NDArray[np.int64] | None
    bound: float | None
    solved: bool


def _solve_milp(cost: NDArray[np.float64], ei: NDArray[np.int64], ej: NDArray[np.int64],
                fixed_mask: NDArray[np.bool_], pool: CutPool,
                incumbent: NDArray[np.int64], backend: MipBackend,
                deadline: Deadline, threads: int) -> _MilpOutcome:
    """One MILP solve on edges (ei, ej) with the pool's cuts, warm-started from ``incumbent``,
    within ``deadline``: building the model counts (PuLP builds 10^5 edges at n = 500 in
    tens of seconds), so the build stops when the deadline passes and the backend gets only
    what is left after it.

    Subtours are cut off by re-solving rather than forbidden by a compact flow formulation:
    measured at n = 200, single-commodity flow constraints made the one MILP solve slower
    than all the re-solves together (24 s vs 3 s, and no proof in 60 s vs 23 s).
    """
    m = cost.shape[0]
    prob = pulp.LpProblem("tsp", pulp.LpMinimize)
    in_tour = np.zeros((m, m), dtype=bool)
    ta, tb = _tour_edges(incumbent)
    in_tour[ta, tb] = in_tour[tb, ta] = True
    xs = []
    for k, (a, b) in enumerate(zip(ei.tolist(), ej.tolist())):
        if k % BUILD_CHECK_EVERY == 0 and deadline.expired():
            log.info("milp: time limit while building the model (%d of %d edges)", k, ei.size)
            return _MilpOutcome(None, None, False)
        # cat=LpBinary would reset the bounds to [0, 1] and drop the forced edges.
        v = add_variable(prob, f"x{k}", 1 if fixed_mask[a, b] else 0, 1, cat=pulp.LpInteger)
        v.setInitialValue(1 if in_tour[a, b] else 0)
        xs.append(v)
    prob += pulp.LpAffineExpression([(x, float(cost[a, b])) for x, a, b in zip(xs, ei, ej)])
    incident: list[list[pulp.LpVariable]] = [[] for _ in range(m)]
    for x, a, b in zip(xs, ei.tolist(), ej.tolist()):
        incident[a].append(x)
        incident[b].append(x)
    for v in range(m):
        prob += pulp.LpAffineExpression([(x, 1.0) for x in incident[v]]) == 2, f"deg{v}"
    for k, cut in enumerate(pool.subtours):
        if deadline.expired():
            return _MilpOutcome(None, None, False)
        cross = np.nonzero(cut[ei] != cut[ej])[0]
        prob += pulp.LpAffineExpression([(xs[e], 1.0) for e in cross]) >= 2, f"sub{k}"
    for k, blossom in enumerate(pool.blossoms):
        coef = blossom.coefficients(ei, ej)
        nz = np.nonzero(coef)[0]
        prob += (pulp.LpAffineExpression([(xs[e], float(coef[e])) for e in nz])
                 <= blossom.rhs), f"blossom{k}"
    # Writing the model for the backend, its reading and presolve and reading its answer
    # are outside the backend's own limit: the backend gets what is left after them.
    time_limit_s = deadline.remaining_s() - BACKEND_OVERHEAD_S_PER_VARIABLE * len(xs)
    if time_limit_s <= MIN_BACKEND_TIME_S:
        return _MilpOutcome(None, None, False)
    try:
        run_model(prob, backend, MipSettings(time_limit_s, threads=threads, warm_start=True))
    except pulp.PulpSolverError as exc:
        # CBC can exit without a solution file (killed for memory on a model of 10^5 edges
        # at n = 1000, or given a sub-second limit): no tour and no bound from this solve;
        # the caller keeps its incumbent and its LP bound.
        log.info("milp: %s stopped without a solution (%s)", backend, exc)
        return _MilpOutcome(None, None, False)
    status = pulp.LpStatus[prob.status]
    values = np.array([x.varValue if x.varValue is not None else 0.0 for x in xs])
    chosen = values > 0.5
    optimal = status == "Optimal" and prob.sol_status == pulp.LpSolutionOptimal
    if not chosen.any() or prob.sol_status not in (pulp.LpSolutionOptimal,
                                                   pulp.LpSolutionIntegerFeasible):
        return _MilpOutcome(None, None, False)
    obj = float(sum(cost[a, b] for a, b in zip(ei[chosen], ej[chosen])))
    comps = components(m, ei[chosen], ej[chosen])
    if len(comps) > 1:
        pool.subtours.extend(normalise(c) for c in comps if not c[0])
        return _MilpOutcome(None, gap_lower_bound(obj) if optimal else None, False)
    tour = tour_from_edges(m, ei[chosen], ej[chosen])
    return _MilpOutcome(tour, gap_lower_bound(obj) if optimal else None, optimal)


def solve_tsp_milp(
    dist: NDArray[np.float64],
    start: int | None = 0,
    *,
    time_limit_s: float,
    rng: np.random.Generator,
    backend: MipBackend | str = "auto",
    warm_start_time_s: float | None = None,
    threads: int = 1,
) -> TspResult:
    """Optimal open path from ``start`` (closed tour for ``start=None``), proven.

    Parameters
    ----------
    dist : ndarray, shape (n, n)
        Symmetric float64 distances (never rounded: the LP works on ``dist`` divided by its
        mean incumbent edge, for conditioning only).
    start : int or None
        First node of an open path, or None for a closed tour.
    time_limit_s : float
        Wall-clock budget for the whole solve.
    rng : numpy.random.Generator
        Seeds the heuristic that gives the first incumbent.
    backend : MipBackend or {"auto", "cbc", "highs"}
        MILP solver behind PuLP for the branching stage (``"auto"``: see
        :mod:`orderbench.solvers.kit.mip`).
    warm_start_time_s : float, optional
        Time for the first incumbent, the warm start (default: 0.2 s + 4 ms per node, at
        most 15 % of the limit).
    threads : int
        MILP backend threads.

    Returns
    -------
    TspResult
        ``optimal=True`` with ``lower_bound`` (the optimum up to the MILP's 1e-9 relative
        gap) when proven; otherwise the incumbent with the best proven lower bound.
    """
    deadline = Deadline(time_limit_s)
    mip_backend = resolve_backend(backend)
    d = check_distance_matrix(dist)
    n = d.shape[0]
    check_start(n, start)
    if start is None:
        cost = d
        fixed = np.zeros((n, n), dtype=bool)
    else:
        cost = dummy_matrix(d, start, 0.0)
        fixed = np.zeros((n + 1, n + 1), dtype=bool)
        fixed[n, start] = fixed[start, n] = True
    m = cost.shape[0]
    stats: dict[str, float | int] = {"lp_rounds": 0, "cuts": 0, "milp_solves": 0}

    def finish(tour: NDArray[np.int64], bound: float | None, optimal: bool) -> TspResult:
        order = rotate_tour(tour, 0) if start is None else tour_to_path(tour, start, n)
        length = order_length(d, order, start)
        if bound is not None:
            bound = min(bound, length)
        stats["runtime_s"] = round(deadline.elapsed_s(), 4)
        return TspResult(order, length, bound, optimal, dict(stats))

    if m <= 3:  # a single tour exists
        tour = np.arange(m, dtype=np.int64)
        return finish(tour, tour_length(cost, tour), True)

    h_time = warm_start_time_s if warm_start_time_s is not None else min(
        0.2 + 0.004 * n, 0.15 * time_limit_s)
    # A warm-start time given as an option may exceed the limit: the stage never outlives it.
    heur = iterated_local_search(d, start, time_limit_s=max(deadline.sub(h_time).remaining_s(),
                                                            1e-3), rng=rng)
    incumbent = (np.array(heur.order, dtype=np.int64) if start is None
                 else path_to_tour(heur.order, n))
    ub = tour_length(cost, incumbent)
    stats["heuristic_s"] = round(deadline.elapsed_s(), 4)
    if ub <= 0.0:
        return finish(incumbent, 0.0, True)
    scale = ub / m
    c = cost / scale
    ub_c = ub / scale

    edges = _EdgeSet(m)
    nb = neighbour_lists(c, LP_NEIGHBOURS)
    edges.add(np.repeat(np.arange(m), nb.shape[1]), nb.ravel())
    edges.add(*_tour_edges(incumbent))
    fi, fj = np.nonzero(np.triu(fixed))
    edges.add(fi, fj)
    pool = CutPool(m)
    best_lb = -np.inf
    best_r: NDArray[np.float64] | None = None
    lp: _LpState | None = None
    lp_pool = pool.copy()
    while not deadline.expired():
        state = _solve_lp(c, edges, pool, fixed, deadline.remaining_s())
        stats["lp_rounds"] += 1
        if state is None:
            break
        lp, lp_pool = state, pool.copy()
        if deadline.expired():
            break
        exact = m <= HEURISTIC_SEPARATION_ABOVE or (
            deadline.remaining_s() > 2 * min_cut_seconds(m))
        cuts = separate_fractional(m, edges.ei, edges.ej, lp.x, exact=exact,
                                   heuristics_first=m > HEURISTIC_SEPARATION_ABOVE)
        if not cuts and not exact:
            # No time for an exact min-cut: some subtour cut may still be violated, but the
            # Lagrangian bound below is valid for any duals and the MILP stage checks its
            # integer solutions' components itself.
            stats["min_cut_skipped"] = 1
        if cuts:
            pool.subtours.extend(cuts)
            stats["cuts"] += len(cuts)
            continue
        blossoms = separate_blossoms(m, edges.ei, edges.ej, lp.x)
        if blossoms:
            pool.blossoms.extend(blossoms)
            stats["blossoms"] = stats.get("blossoms", 0) + len(blossoms)
            continue
        r = _reduced_costs(c, pool, lp.pi, lp.lam)
        lb = _lagrangian_bound(r, lp.pi, lp.lam, pool, fixed)
        if lb > best_lb:
            best_lb, best_r = lb, r
        iu, ju = np.nonzero(np.triu(r < -1e-9, k=1) & (edges.index < 0))
        if iu.size == 0:
            break
        worst = np.argsort(r[iu, ju])[: max(2 * m, 50)]
        edges.add(iu[worst], ju[worst])
    if best_r is None and lp is not None:
        # Out of time before the cuts converged: the last duals still give a valid bound.
        best_r = _reduced_costs(c, lp_pool, lp.pi, lp.lam)
        best_lb = _lagrangian_bound(best_r, lp.pi, lp.lam, lp_pool, fixed)
        stats["lp_converged"] = 0
    stats["lp_edges"] = int(edges.ei.size)
    stats["lagrangian_bound"] = float(best_lb * scale) if best_r is not None else None
    stats["lp_s"] = round(deadline.elapsed_s(), 4)
    bound = best_lb * scale if best_r is not None else None
    if best_r is None or lp is None or stats.get("lp_converged") == 0:
        return finish(incumbent, bound, False)
    if best_lb >= ub_c * (1 - MIP_GAP_REL):
        return finish(incumbent, bound, True)
    x = lp.x
    if np.all(np.minimum(x, 1 - x) < 1e-9):  # integral LP optimum with no violated cut
        chosen = x > 0.5
        if len(components(m, edges.ei[chosen], edges.ej[chosen])) == 1:
            tour = tour_from_edges(m, edges.ei[chosen], edges.ej[chosen])
            return finish(tour, bound, True)
    keep = np.triu(best_r <= (ub_c - best_lb) + FIXING_SLACK, k=1) | np.triu(fixed)
    ta, tb = _tour_edges(incumbent)
    keep[np.minimum(ta, tb), np.maximum(ta, tb)] = True
    ki, kj = np.nonzero(keep)
    stats["milp_edges"] = int(ki.size)
    while True:
        remaining = deadline.remaining_s()
        if remaining <= MIN_BACKEND_TIME_S:
            break
        out = _solve_milp(c, ki, kj, fixed, pool, incumbent, mip_backend, deadline, threads)
        stats["milp_solves"] += 1
        if out.tour is not None:
            length = tour_length(cost, out.tour)
            if length < ub:
                ub, incumbent = length, out.tour
        if out.bound is not None:
            # Every tour shorter than the incumbent uses only kept edges, so the MILP's
            # optimum bounds the problem (capped by the incumbent itself).
            bound = max(bound if bound is not None else -np.inf, min(out.bound * scale, ub))
        if out.solved:
            return finish(incumbent, bound, True)
        if out.tour is None and out.bound is None:
            break  # time limit inside the MILP without an improving tour
    return finish(incumbent, bound, False)
