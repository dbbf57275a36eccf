"""The search tree of the branch-and-cut: SCIP with a subtour constraint handler.

The model has one binary per edge left after reduced-cost fixing, the degree equations and
the root's cut pool as linear rows.  The exponentially many subtour constraints live in a
constraint handler (:class:`SubtourHandler`) that SCIP calls at every node of its tree:

- ``conscheck`` / ``consenfolp`` / ``consenfops``: an integral point whose chosen edges
  form more than one cycle is infeasible; enforcement cuts off every one of its cycles;
- ``conssepalp``: separation of fractional points at every node -- exact subtour
  separation (Stoer-Wagner phase cuts on the support graph shrunk by
  :mod:`~orderbench.solvers.tsp.shrinking`) and, when no subtour is violated,
  Padberg-Hong blossoms and block combs (:mod:`~orderbench.solvers.tsp.combs`, on the
  support graph only: :data:`TREE_COMBS_COARSE`).  Every cut is also put into SCIP's
  global cut pool, from which SCIP re-separates it at later nodes.

SCIP brings the rest of Concorde's recipe that is not TSP-specific: reliability (strong)
branching, with its strong-branching effort capped (:data:`STRONG_BRANCHING_ITER_OFFSET`),
node selection, reduced-cost fixing at every node (:data:`ALLOW_WEAK_DUAL_REDUCTIONS`), its
general-purpose cuts (at the root: Gomory and zero-half cuts, which include blossoms and
combs; not the aggregation separator, :data:`NO_SEPARATION`) and the LP warm starts.
The incumbent tour is handed in as a solution, so SCIP's cutoff starts at the heuristic's
length.

Presolve is off: it would aggregate the edge variables of low-degree nodes, and the cuts
built here refer to the original edge columns.

References
----------
M. Padberg and G. Rinaldi, "A branch-and-cut algorithm for the resolution of large-scale
symmetric traveling salesman problems", SIAM Review 33(1), 1991.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pyscipopt import (
    SCIP_EVENTTYPE,
    SCIP_PARAMSETTING,
    SCIP_RESULT,
    Conshdlr,
    Eventhdlr,
    Model,
    quicksum,
)

from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.tsp.combs import separate_combs
from orderbench.solvers.tsp.cuts import Blossom, Comb, CutPool, separate_blossoms
from orderbench.solvers.tsp.separation import components, normalise
from orderbench.solvers.tsp.shrinking import separate_subtours_exact
from orderbench.solvers.tsp.tours import tour_from_edges

log = logging.getLogger(__name__)

#: The root pool's rows may leave the node LPs once slack (SCIP ages them out; they stay
#: constraints).  Measured on uniform n = 500 (problem A, seed 0, 45 s of tree, shared
#: machine): 45 nodes instead of 13 in the same time, the same dual bound; pcb442 and
#: kroA200 proven in about the same time either way.
POOL_ROWS_REMOVABLE = True
#: Strong branching capped at half the node LPs' simplex iterations plus this many (SCIP's
#: default adds 100,000, so relpscost strong-branches up to 100 candidates at nearly every
#: node while its pseudocosts stay unreliable: with thousands of edge variables they
#: always are).  Measured on uniform n = 500 (problem A, tree only from the same root,
#: 100 s, shared machine at load 5-7): seed 0 gap left 0.0029 % against 0.0052 % with the
#: default (450 against 46 nodes; strong branching 16 s against 58 s), seed 3 0.0018 %
#: against 0.0026 %; seeds 4 and 7 proven in about the same time (56 / 33 s against
#: 57 / 37 s).  Fewer candidates (10, lookahead 3) measured between the two, pure
#: pseudocosts and best-first node selection worse.
STRONG_BRANCHING_ITER_OFFSET = 1000
#: Comb separation at the tree's nodes on the support graph only, not on its two shrunk
#: versions (the root uses all three): a third of the work per call, and the node count
#: grows less than the node rate.  Measured with the strong-branching cap above, seed 0
#: (as there): proven in 98 s of tree (860 nodes) where all three levels left 0.0029 %.
TREE_COMBS_COARSE = False
#: Combs are separated at every this-many-th separation call that found no subtour
#: (0: never in the tree).
TREE_COMB_PERIOD = 1

#: SCIP's weak dual reductions (on): above all its reduced-cost fixing (``propagating/redcost``
#: and ``rootredcost``), which returns at once when they are not allowed.  Valid here: the
#: node LP is a relaxation (the subtour handler's constraints only add rows), and fixing
#: an edge whose LP reduced cost exceeds ``cutoff - LP value`` removes only tours no better
#: than the incumbent.  The lock-based dual fixings that would not be valid cannot happen:
#: :meth:`SubtourHandler.conslock` locks every edge variable both ways.  Strong dual
#: reductions stay off.
ALLOW_WEAK_DUAL_REDUCTIONS = True
#: Separation that never runs (not even at the root): SCIP's aggregation separator
#: (c-MIR, flow covers) and the linear constraint handler's own separation (relaxed
#: knapsack covers of the pool's rows).  Measured by SCIP's statistics (uniform n = 500,
#: problem A, seed 1, the full-gap pass at 16,186 edges): 6.6 s and 16.5 s in 22 root
#: rounds for 0 and 1 applied cuts, while Gomory and zero-half applied 40 in 1.2 s.
NO_SEPARATION = ("separating/aggregation/freq", "constraints/linear/sepafreq")


@dataclass
class TreeOutcome:
    """What the tree search ended with (costs in the caller's scaled units).

    Attributes
    ----------
    tour : ndarray of int or None
        SCIP's best tour (a node order), if it has one.
    dual_bound : float
        SCIP's global dual bound over the restricted edge set.
    optimal : bool
        SCIP proved its best tour optimal on the restricted edge set.
    status : str
        SCIP's status (``optimal``, ``timelimit``, ...).
    nodes : int
        Branch-and-bound nodes processed.
    cuts : dict
        Cuts added by this module inside the tree, by family.
    pool : CutPool
        Every subtour and blossom added inside the tree (to validate them afterwards).
    build_s : float
        Time spent building the SCIP model before its search started.
    root_bound : float
        SCIP's dual bound at the end of its root node (after its cut rounds and root
        strong branching), ``-inf`` if the root was not finished; like ``dual_bound`` it
        holds for the restricted edge set only.
    """

    tour: NDArray[np.int64] | None
    dual_bound: float
    optimal: bool
    status: str
    nodes: int
    cuts: dict[str, int] = field(default_factory=dict)
    pool: CutPool | None = None
    build_s: float = 0.0
    root_bound: float = -np.inf


class SubtourHandler(Conshdlr):  # type: ignore[misc]
    """Subtour elimination (enforced) and blossom separation on the edge variables."""

    def __init__(self, m: int, ei: NDArray[np.int64], ej: NDArray[np.int64],
                 variables: list[Any], deadline: Deadline, use_combs: bool = True) -> None:
        self.m = m
        self.use_combs = use_combs
        self.ei = ei
        self.ej = ej
        self.variables = variables
        self.deadline = deadline
        self.cuts = {"tree_subtour_cuts": 0, "tree_blossom_cuts": 0, "tree_comb_cuts": 0}
        self.pool = CutPool(m)
        self.transformed: list[Any] = []
        self.comb_calls = 0

    def consinitsol(self, constraints: list[Any]) -> None:
        self.transformed = [self.model.getTransformedVar(v) for v in self.variables]

    def _values(self, solution: Any = None) -> NDArray[np.float64]:
        vars_ = self.transformed or self.variables
        if solution is None and self.transformed:
            # The current LP point: ``Variable.getLPSol`` skips getSolVal's argument and
            # stage checks, about 3-5 times cheaper per call (measured 0.07 against 0.2-1 us;
            # the tree reads every edge variable at every separation call).
            return np.fromiter((v.getLPSol() for v in vars_), dtype=np.float64,
                               count=len(vars_))
        get = self.model.getSolVal
        return np.fromiter((get(solution, v) for v in vars_), dtype=np.float64,
                           count=len(vars_))

    def _cycles(self, x: NDArray[np.float64]) -> list[NDArray[np.bool_]]:
        """The node sets (without node 0) of the cycles of an integral point, if several."""
        chosen = x > 0.5
        comps = components(self.m, self.ei[chosen], self.ej[chosen])
        if len(comps) == 1:
            return []
        return [normalise(c) for c in comps if not c[0]] or [normalise(comps[0])]

    def _add_subtour(self, s: NDArray[np.bool_], force: bool) -> None:
        cross = np.nonzero(s[self.ei] != s[self.ej])[0]
        row = self.model.createEmptyRowUnspec(name="subtour", lhs=2.0, rhs=None, local=False,
                                              removable=True)
        self.model.cacheRowExtensions(row)
        for e in cross.tolist():
            self.model.addVarToRow(row, self.transformed[e], 1.0)
        self.model.flushRowExtensions(row)
        self.model.addCut(row, forcecut=force)
        self.model.addPoolCut(row)
        self.model.releaseRow(row)
        self.pool.subtours.append(s)
        self.cuts["tree_subtour_cuts"] += 1

    def _add_blossom(self, b: Blossom | Comb) -> None:
        family = "comb" if isinstance(b, Comb) else "blossom"
        coef = b.coefficients(self.ei, self.ej)
        nz = np.nonzero(coef)[0]
        row = self.model.createEmptyRowUnspec(name=family, lhs=None, rhs=b.rhs, local=False,
                                              removable=True)
        self.model.cacheRowExtensions(row)
        for e in nz.tolist():
            self.model.addVarToRow(row, self.transformed[e], float(coef[e]))
        self.model.flushRowExtensions(row)
        self.model.addCut(row, forcecut=False)
        self.model.addPoolCut(row)
        self.model.releaseRow(row)
        if isinstance(b, Comb):
            self.pool.combs.append(b)
        else:
            self.pool.blossoms.append(b)
        self.cuts[f"tree_{family}_cuts"] += 1

    def conscheck(self, constraints: list[Any], solution: Any, checkintegrality: bool,
                  checklprows: bool, printreason: bool, completely: bool) -> dict[str, Any]:
        x = self._values(solution)
        ok = not self._cycles(x)
        return {"result": SCIP_RESULT.FEASIBLE if ok else SCIP_RESULT.INFEASIBLE}

    def consenfolp(self, constraints: list[Any], nusefulconss: int,
                   solinfeasible: bool) -> dict[str, Any]:
        cycles = self._cycles(self._values())
        for s in cycles:
            self._add_subtour(s, force=True)
        return {"result": SCIP_RESULT.SEPARATED if cycles else SCIP_RESULT.FEASIBLE}

    def consenfops(self, constraints: list[Any], nusefulconss: int, solinfeasible: bool,
                   objinfeasible: bool) -> dict[str, Any]:
        ok = not self._cycles(self._values())
        return {"result": SCIP_RESULT.FEASIBLE if ok else SCIP_RESULT.INFEASIBLE}

    def conssepalp(self, constraints: list[Any], nusefulconss: int) -> dict[str, Any]:
        if self.deadline.expired():
            return {"result": SCIP_RESULT.DIDNOTRUN}
        x = self._values()
        found = separate_subtours_exact(self.m, self.ei, self.ej, x)
        for s in found:
            self._add_subtour(s, force=False)
        if not found:
            combs: list[Blossom | Comb] = [*separate_blossoms(self.m, self.ei, self.ej, x)]
            self.comb_calls += 1
            if self.use_combs and TREE_COMB_PERIOD > 0 and self.comb_calls % TREE_COMB_PERIOD == 0:
                combs += separate_combs(self.m, self.ei, self.ej, x, coarse=TREE_COMBS_COARSE)
            for b in combs:
                self._add_blossom(b)
            found = combs  # type: ignore[assignment]
        return {"result": SCIP_RESULT.SEPARATED if found else SCIP_RESULT.DIDNOTFIND}

    def conslock(self, constraint: Any, locktype: int, nlockspos: int, nlocksneg: int) -> None:
        # Locked both ways: no dual reduction may fix an edge from the objective alone,
        # since which edges the subtour constraints need is not known in advance.
        for v in self.variables:
            self.model.addVarLocks(v, nlockspos + nlocksneg, nlockspos + nlocksneg)


class ProgressEvents(Eventhdlr):  # type: ignore[misc]
    """Hands SCIP's new best tours and improved global dual bounds to callbacks.

    ``BESTSOLFOUND`` gives each improved primal solution (it is a tour: the subtour handler
    rejects every other integral point); ``NODESOLVED`` is when the global dual bound can
    have moved.  The callbacks get scaled costs; the caller converts and filters them.
    """

    def __init__(self, m: int, ei: NDArray[np.int64], ej: NDArray[np.int64],
                 variables: list[Any], on_tour: Callable[[NDArray[np.int64]], None] | None,
                 on_bound: Callable[[float], None] | None) -> None:
        self.m = m
        self.ei = ei
        self.ej = ej
        self.variables = variables
        self.on_tour = on_tour
        self.on_bound = on_bound
        self.last_bound = -np.inf

    def eventinit(self) -> None:
        if self.on_tour is not None:
            self.model.catchEvent(SCIP_EVENTTYPE.BESTSOLFOUND, self)
        if self.on_bound is not None:
            self.model.catchEvent(SCIP_EVENTTYPE.NODESOLVED, self)

    def eventexit(self) -> None:
        if self.on_tour is not None:
            self.model.dropEvent(SCIP_EVENTTYPE.BESTSOLFOUND, self)
        if self.on_bound is not None:
            self.model.dropEvent(SCIP_EVENTTYPE.NODESOLVED, self)

    def eventexec(self, event: Any) -> None:
        if event.getType() == SCIP_EVENTTYPE.BESTSOLFOUND and self.on_tour is not None:
            tour = _tour_of(self.model, self.model.getBestSol(), self.variables, self.m,
                            self.ei, self.ej)
            if tour is not None:
                self.on_tour(tour)
        elif self.on_bound is not None:
            bound = float(self.model.getDualbound())
            if bound > self.last_bound:
                self.last_bound = bound
                self.on_bound(bound)


def _tour_of(model: Model, sol: Any, variables: list[Any], m: int, ei: NDArray[np.int64],
             ej: NDArray[np.int64]) -> NDArray[np.int64] | None:
    """The tour of a SCIP solution (None if its chosen edges are not one Hamiltonian cycle)."""
    x = np.array([model.getSolVal(sol, v) for v in variables])
    chosen = x > 0.5
    if chosen.sum() != m or len(components(m, ei[chosen], ej[chosen])) != 1:
        return None
    return tour_from_edges(m, ei[chosen], ej[chosen])


def _general_cuts_at_root_only(model: Model) -> None:
    """SCIP's general-purpose separators (Gomory, zero-half, MIR, ...) at the root only.

    Measured (shared machine, noisy): with all of them off, kroA200 needed 949 nodes
    instead of 109 (its root gap is 0.9 %, and zero-half cuts include blossoms and combs);
    with them at every tenth depth as by default, uniform n = 300 (problem A, root gap
    0.03 %) took 33-39 s in the tree instead of 11-20 s, their dense rows slowing every
    node LP.  Primal heuristics are off too: they only build subtour-ridden points that
    the handler rejects.
    """
    model.setHeuristics(SCIP_PARAMSETTING.OFF)
    for key, value in model.getParams().items():
        if key.startswith("separating/") and key.endswith("/freq") and value > 0:
            model.setParam(key, 0)
    model.setParam("separating/rapidlearning/freq", -1)
    for key in NO_SEPARATION:
        model.setParam(key, -1)



def solve_tree(cost: NDArray[np.float64], ei: NDArray[np.int64], ej: NDArray[np.int64],
               forced: NDArray[np.bool_], pool: CutPool, incumbent: NDArray[np.int64],
               deadline: Deadline, objective_limit: float | None = None,
               use_combs: bool = True,
               on_tour: Callable[[NDArray[np.int64]], None] | None = None,
               on_bound: Callable[[float], None] | None = None) -> TreeOutcome:
    """Branch-and-cut with SCIP on the edges (ei, ej), warm-started from ``incumbent``.

    Parameters
    ----------
    cost : ndarray, shape (m, m)
        Scaled symmetric costs.
    ei, ej : ndarray of int
        The edges kept after reduced-cost fixing (they include the incumbent's).
    forced : ndarray of bool, shape (m, m)
        Edges fixed to 1.
    pool : CutPool
        The root's cuts, added as rows of the initial LP.
    incumbent : ndarray of int
        A tour on the kept edges.
    deadline : Deadline
        When SCIP must stop.
    objective_limit : float, optional
        Only tours shorter than this are searched for (SCIP's objective limit); status
        ``infeasible`` then means that there is none on these edges.
    use_combs : bool
        Separate block combs at the tree's nodes too.
    on_tour, on_bound : callable, optional
        Called (from SCIP's event handler, :class:`ProgressEvents`) with each new best tour
        and each improved global dual bound (scaled units, restricted edge set).

    Returns
    -------
    TreeOutcome
    """
    m = cost.shape[0]
    t_build = time.perf_counter()
    model = Model("tsp")
    model.hideOutput()
    model.setPresolve(SCIP_PARAMSETTING.OFF)
    model.setParam("misc/allowstrongdualreds", False)
    model.setParam("misc/allowweakdualreds", ALLOW_WEAK_DUAL_REDUCTIONS)
    model.setParam("parallel/maxnthreads", 1)
    model.setParam("branching/relpscost/sbiterofs", STRONG_BRANCHING_ITER_OFFSET)
    _general_cuts_at_root_only(model)
    xs = [model.addVar(vtype="B", lb=1.0 if forced[a, b] else 0.0, obj=float(cost[a, b]),
                       name=f"x{a}_{b}") for a, b in zip(ei.tolist(), ej.tolist())]
    incident: list[list[Any]] = [[] for _ in range(m)]
    for v, a, b in zip(xs, ei.tolist(), ej.tolist()):
        incident[a].append(v)
        incident[b].append(v)
    for node in range(m):
        model.addCons(quicksum(incident[node]) == 2, name=f"deg{node}")
    for k, s in enumerate(pool.subtours):
        cross = np.nonzero(s[ei] != s[ej])[0]
        model.addCons(quicksum(xs[e] for e in cross) >= 2, name=f"sub{k}",
                      removable=POOL_ROWS_REMOVABLE)
    for k, b in enumerate([*pool.blossoms, *pool.combs]):
        coef = b.coefficients(ei, ej)
        nz = np.nonzero(coef)[0]
        model.addCons(quicksum(float(coef[e]) * xs[e] for e in nz) <= b.rhs, name=f"bl{k}",
                      removable=POOL_ROWS_REMOVABLE)
    handler = SubtourHandler(m, ei, ej, xs, deadline, use_combs)
    model.includeConshdlr(handler, "subtour", "subtour elimination and blossoms",
                          sepapriority=100, enfopriority=-10, chckpriority=-10, sepafreq=1,
                          needscons=True)
    model.addPyCons(model.createCons(handler, "tour", initial=False, propagate=False))
    if on_tour is not None or on_bound is not None:
        model.includeEventhdlr(ProgressEvents(m, ei, ej, xs, on_tour, on_bound), "progress",
                               "reports new tours and dual bounds")
    in_tour = np.zeros((m, m), dtype=bool)
    in_tour[incumbent, np.roll(incumbent, -1)] = True
    in_tour |= in_tour.T
    start_cost = float(cost[incumbent, np.roll(incumbent, -1)].sum())
    if objective_limit is not None:
        model.setObjlimit(objective_limit)
    if objective_limit is None or start_cost < objective_limit:
        sol = model.createSol()
        for v, a, b in zip(xs, ei.tolist(), ej.tolist()):
            model.setSolVal(sol, v, 1.0 if in_tour[a, b] else 0.0)
        if not model.addSol(sol):
            log.warning("the incumbent tour was rejected as a SCIP start (it violates a row)")
    build_s = time.perf_counter() - t_build
    remaining = deadline.remaining_s()
    if remaining <= 0.01:
        return TreeOutcome(None, -np.inf, False, "timelimit", 0, dict(handler.cuts),
                           handler.pool, build_s)
    model.setParam("limits/time", remaining)
    model.optimize()
    status = str(model.getStatus())
    tour = _tour_of(model, model.getBestSol(), xs, m, ei, ej) if model.getNSols() > 0 else None
    nodes = int(model.getNNodes())
    # The root's bound once its node is done (SCIP returns its infinity when the root was
    # cut off by the incumbent or the objective limit; the caller caps it).
    root_bound = float(model.getDualboundRoot()) if nodes > 0 else -np.inf
    return TreeOutcome(tour, float(model.getDualbound()), status == "optimal", status,
                       nodes, dict(handler.cuts), handler.pool, build_s, root_bound)
