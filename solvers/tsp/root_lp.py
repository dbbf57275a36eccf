"""The root of the branch-and-cut: an incremental LP over a sparse edge set, with pricing.

The LP is the subtour relaxation with blossoms, ``min c x`` subject to ``x(delta(v)) = 2``,
``x(delta(S)) >= 2`` and blossom rows ``x(E(H)) + x(T) <= |H| + (|T| - 1) / 2``, over a
sparse edge set (nearest neighbours plus the incumbent's edges).  It is kept in one HiGHS
model (``highspy``): cuts are appended as rows and priced edges as columns, and every
re-solve is a warm-started dual (after rows) or primal (after columns) simplex, which is
what makes many cheap rounds affordable.

Validity of the bound does not depend on the sparse edge set or on the LP's tolerances:
for any duals (``pi`` free on degree rows, ``y >= 0`` on subtour rows, ``y <= 0`` on
blossom rows) the Lagrangian value ``2 sum(pi) + 2 sum(y_S) + sum(y_B b_B) + sum_e
min(0, r_e)``, with reduced costs ``r_e`` computed over *all* edges of the complete graph,
bounds every tour from below; and a tour using edge e costs at least that bound plus
``r_e``, so edges with ``r_e > UB - LB`` cannot be in a tour better than ``UB`` (fixing).

References
----------
D. Applegate, R. Bixby, V. Chvátal, W. Cook, *The Traveling Salesman Problem: A
Computational Study*, Princeton, 2006 (ch. 12: pricing and edge elimination).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import highspy
import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.kit.silence import stdout_silenced
from orderbench.solvers.tsp.combs import separate_combs
from orderbench.solvers.tsp.cuts import Blossom, Comb, CutPool, separate_blossoms
from orderbench.solvers.tsp.shrinking import separate_subtours_exact

log = logging.getLogger(__name__)

#: Most priced-in edges per pricing round, per node (the most negative reduced costs first).
PRICED_PER_NODE = 2
#: Time of one Lagrangian bound per (cut + node) and node pair, an estimate until one has
#: been timed (its dual term is a (cuts x nodes) matrix product: measured 0.36 s at
#: m = 1001 with 650 cuts).
LAGRANGIAN_S_PER_UNIT = 2.5e-10
#: Reduced costs above ``-PRICING_TOLERANCE`` count as non-negative.
PRICING_TOLERANCE = 1e-9


@dataclass
class RootLp:
    """The root LP's outcome.

    Attributes
    ----------
    ei, ej : ndarray of int
        The LP's edges (i < j) when it stopped.
    x : ndarray of float
        The last LP solution on those edges (empty if no LP was solved).
    pool : CutPool
        Every cut separated (the pool is never emptied; all its cuts are valid).
    bound : float
        The best Lagrangian lower bound proven (``-inf`` if none).
    reduced_costs : ndarray or None
        The dense reduced costs of the duals that gave ``bound``.
    converged : bool
        No violated subtour (separated exactly) and no blossom found by the heuristic, and
        no negative reduced cost remained: ``bound`` is the LP optimum over the complete graph.
    stats : dict
        Rounds, cuts by family, priced edges, times.
    """

    ei: NDArray[np.int64]
    ej: NDArray[np.int64]
    x: NDArray[np.float64]
    pool: CutPool
    bound: float = -np.inf
    reduced_costs: NDArray[np.float64] | None = None
    converged: bool = False
    stats: dict[str, float | int] = field(default_factory=dict)


class _IncrementalLp:
    """One HiGHS model holding the degree rows, the pool's rows and the edge columns."""

    def __init__(self, cost: NDArray[np.float64], forced: NDArray[np.bool_]) -> None:
        self.cost = cost
        self.forced = forced
        self.m = cost.shape[0]
        with stdout_silenced():  # HiGHS banner must not reach --json output
            self.h = highspy.Highs()
        self.h.setOptionValue("output_flag", False)
        self.h.setOptionValue("threads", 1)
        self.index = np.full((self.m, self.m), -1, dtype=np.int64)
        self.ei = np.empty(0, np.int64)
        self.ej = np.empty(0, np.int64)
        self.pool = CutPool(self.m)
        self.subtour_rows: list[int] = []
        self.blossom_rows: list[int] = []
        self.comb_rows: list[int] = []
        two = np.full(self.m, 2.0)
        self.h.addRows(self.m, two, two, 0, np.zeros(1, np.int32), np.zeros(0, np.int32),
                       np.zeros(0))

    def add_edges(self, i: NDArray[np.int64], j: NDArray[np.int64]) -> int:
        """Add the edges not in the LP yet (with their coefficients in every row)."""
        a, b = np.minimum(i, j), np.maximum(i, j)
        keep = (a != b) & (self.index[a, b] < 0)
        if not keep.any():
            return 0
        code = np.unique(a[keep] * self.m + b[keep])
        a, b = code // self.m, code % self.m
        k = a.size
        first = self.ei.size
        self.ei = np.concatenate([self.ei, a])
        self.ej = np.concatenate([self.ej, b])
        self.index[a, b] = self.index[b, a] = np.arange(first, first + k)
        columns = [[(int(p), 1.0), (int(q), 1.0)] for p, q in zip(a, b)]
        if self.pool.subtours:
            memb = np.array(self.pool.subtours)
            cross = memb[:, a] != memb[:, b]
            for r, col in zip(*np.nonzero(cross)):
                columns[col].append((self.subtour_rows[r], 1.0))
        for r, cut in zip(self.blossom_rows + self.comb_rows,
                          [*self.pool.blossoms, *self.pool.combs]):
            coef = cut.coefficients(a, b)
            for col in np.nonzero(coef)[0]:
                columns[col].append((r, float(coef[col])))
        starts = np.zeros(k, np.int32)
        idx: list[int] = []
        val: list[float] = []
        for c, col in enumerate(columns):
            starts[c] = len(idx)
            idx.extend(r for r, _ in col)
            val.extend(v for _, v in col)
        lower = np.where(self.forced[a, b], 1.0, 0.0)
        self.h.addCols(k, self.cost[a, b], lower, np.ones(k), len(idx), starts,
                       np.array(idx, np.int32), np.array(val))
        return k

    def _add_row(self, cols: NDArray[np.int64], coef: NDArray[np.float64], lower: float,
                 upper: float) -> int:
        row = self.h.getNumRow()
        self.h.addRow(lower, upper, cols.size, cols.astype(np.int32), coef)
        return row

    def add_subtours(self, sets: list[NDArray[np.bool_]]) -> None:
        for s in sets:
            cols = np.nonzero(s[self.ei] != s[self.ej])[0]
            row = self._add_row(cols, np.ones(cols.size), 2.0, highspy.kHighsInf)
            self.subtour_rows.append(row)
            self.pool.subtours.append(s)

    def add_blossoms(self, blossoms: list[Blossom]) -> None:
        for b in blossoms:
            coef = b.coefficients(self.ei, self.ej)
            cols = np.nonzero(coef)[0]
            self.blossom_rows.append(self._add_row(cols, coef[cols], -highspy.kHighsInf, b.rhs))
            self.pool.blossoms.append(b)

    def add_combs(self, combs: list[Comb]) -> None:
        for c in combs:
            coef = c.coefficients(self.ei, self.ej)
            cols = np.nonzero(coef)[0]
            self.comb_rows.append(self._add_row(cols, coef[cols], -highspy.kHighsInf, c.rhs))
            self.pool.combs.append(c)

    def solve(self, time_limit_s: float) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """The LP solution and row duals, or None when HiGHS did not reach optimality."""
        self.h.setOptionValue("time_limit", max(time_limit_s, 1e-3))
        self.h.run()
        if self.h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            log.debug("root LP not solved: %s", self.h.modelStatusToString(self.h.getModelStatus()))
            return None
        sol = self.h.getSolution()
        return np.asarray(sol.col_value), np.asarray(sol.row_dual)

    def lagrangian(self, row_dual: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        """The Lagrangian bound of these duals (signs clipped, so valid for any input) and
        the dense reduced costs over all node pairs."""
        pi = row_dual[: self.m]
        y_sub = np.maximum(0.0, row_dual[self.subtour_rows]) if self.subtour_rows else np.zeros(0)
        y_bl = np.minimum(0.0, row_dual[self.blossom_rows]) if self.blossom_rows else np.zeros(0)
        y_cb = np.minimum(0.0, row_dual[self.comb_rows]) if self.comb_rows else np.zeros(0)
        # CutPool stores cuts in "<=" form: subtour -x(delta S) <= -2, so its dual is -y_S.
        lam = np.concatenate([-y_sub, y_bl, y_cb])
        r = self.cost - pi[:, None] - pi[None, :]
        if len(self.pool):
            r = r - self.pool.dual_term(lam)
        np.fill_diagonal(r, np.inf)
        iu, ju = np.triu_indices(self.m, k=1)
        ru = r[iu, ju]
        forced = self.forced[iu, ju]
        cut_part = float(lam @ self.pool.rhs()) if len(self.pool) else 0.0
        bound = float(2.0 * pi.sum() + cut_part + ru[forced].sum()
                      + np.minimum(ru[~forced], 0.0).sum())
        return bound, r


def solve_root_lp(cost: NDArray[np.float64], forced: NDArray[np.bool_],
                  initial_edges: tuple[NDArray[np.int64], NDArray[np.int64]],
                  deadline: Deadline, *, extra_blossoms: list[Blossom] | None = None,
                  use_combs: bool = True) -> RootLp:
    """Cutting planes and pricing at the root until nothing is violated or time runs out.

    Parameters
    ----------
    cost : ndarray, shape (m, m)
        Symmetric edge costs (already scaled for conditioning).
    forced : ndarray of bool, shape (m, m)
        Edges fixed to 1 (the dummy-start edge of an open path).
    initial_edges : (ndarray, ndarray)
        The sparse starting edge set.
    deadline : Deadline
        When to stop (the bound of the last duals is kept).
    extra_blossoms : list of Blossom, optional
        Rows added before the first solve (the test hook for invalid cuts uses it).
    use_combs : bool
        Separate combs (:func:`~orderbench.solvers.tsp.combs.separate_combs`) with the
        blossoms when no subtour is violated.

    Returns
    -------
    RootLp
    """
    t0 = time.perf_counter()
    m = cost.shape[0]
    lp = _IncrementalLp(cost, forced)
    fi, fj = np.nonzero(np.triu(forced))
    lp.add_edges(np.concatenate([initial_edges[0], fi]), np.concatenate([initial_edges[1], fj]))
    if extra_blossoms:
        lp.add_blossoms(extra_blossoms)
    stats: dict[str, float | int] = {"root_rounds": 0, "root_subtour_cuts": 0,
                                     "root_blossom_cuts": 0, "root_comb_cuts": 0,
                                     "priced_edges": 0}
    out = RootLp(lp.ei, lp.ej, np.zeros(0), lp.pool, stats=stats)
    round_s = 0.0  # the longest round so far (LP solve, separation, pricing)
    lagrangian_s = 0.0  # the longest Lagrangian bound computation so far
    t_round = time.perf_counter()
    while not deadline.expired():
        now = time.perf_counter()
        round_s = max(round_s, now - t_round)
        t_round = now
        # A round starts only if one as long as the longest so far still fits, and the
        # Lagrangian bound of the last duals after it: neither the separation after the
        # LP solve nor that bound can be interrupted (at n = 1000 on the loaded machine,
        # 0.4-0.5 s of them after the deadline took a 5-s solve 6 % over its limit).
        lagrangian_s = max(lagrangian_s, LAGRANGIAN_S_PER_UNIT * (len(lp.pool) + m) * m * m)
        if stats["root_rounds"] and deadline.remaining_s() < round_s + lagrangian_s:
            break
        solved = lp.solve(deadline.remaining_s())
        stats["root_rounds"] += 1
        if solved is None:
            break
        x, duals = solved
        out.x = x
        cuts = separate_subtours_exact(m, lp.ei, lp.ej, x)
        if cuts:
            lp.add_subtours(cuts)
            stats["root_subtour_cuts"] += len(cuts)
            continue
        blossoms = separate_blossoms(m, lp.ei, lp.ej, x)
        combs = separate_combs(m, lp.ei, lp.ej, x) if use_combs else []
        if blossoms or combs:
            lp.add_blossoms(blossoms)
            lp.add_combs(combs)
            stats["root_blossom_cuts"] += len(blossoms)
            stats["root_comb_cuts"] += len(combs)
            continue
        t_lag = time.perf_counter()
        bound, r = lp.lagrangian(duals)
        lagrangian_s = max(lagrangian_s, time.perf_counter() - t_lag)
        if bound > out.bound:
            out.bound, out.reduced_costs = bound, r
        iu, ju = np.nonzero(np.triu(r < -PRICING_TOLERANCE, k=1) & (lp.index < 0))
        if iu.size == 0:
            out.converged = True
            break
        worst = np.argsort(r[iu, ju])[: max(PRICED_PER_NODE * m, 50)]
        stats["priced_edges"] += lp.add_edges(iu[worst], ju[worst])
    if out.reduced_costs is None and out.x.size:
        # Out of time before the cuts settled: the last duals still give a valid bound.
        solved_duals = lp.h.getSolution().row_dual
        if len(solved_duals) == lp.h.getNumRow():
            out.bound, out.reduced_costs = lp.lagrangian(np.asarray(solved_duals))
    out.ei, out.ej = lp.ei, lp.ej
    if out.x.size != lp.ei.size:  # edges were priced in after the last solve
        out.x = np.concatenate([out.x, np.zeros(lp.ei.size - out.x.size)])
    stats["root_s"] = round(time.perf_counter() - t0, 4)
    stats["lp_edges"] = int(lp.ei.size)
    return out
