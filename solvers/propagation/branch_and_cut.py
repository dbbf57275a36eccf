r"""``branch-and-cut`` for problem B: SCIP with cuts separated at every node of its tree.

What is solved (derivations in :mod:`.milp_scip_model` and :mod:`.milp_scip_cuts`):

1. **Upper bound.** A short ``local-search`` run gives a valid sequence (reported to
   ``progress`` as the first incumbent).
2. **Reduction.** Meetings and arcs that no sequence as short as it can use are left out
   (:func:`~.milp_reduction.reduce_by_bound`), so the model keeps every better sequence.
3. **Model.** A GTSP path over the kept meetings (degree rows, one direction per meeting
   point, short-cycle rows, arc-bound rows), with costs divided by the warm start's length.
4. **Tree.** SCIP branch-and-bound, warm-started with the local-search sequence (so its
   cutoff starts at that length), with a constraint handler
   (:mod:`.milp_scip_handler`) that separates generalized subtour, informer-precedence
   and informer-tree cuts at every node and rejects every integral point that is not a
   valid sequence; the cuts are exact max-flow separations on cluster aggregates.
   Branching prefers the meeting binaries.

Why the bound is valid: SCIP's global dual bound bounds every solution of the model,
which holds every sequence shorter than the warm start, and the warm start bounds the
rest; the reported bound is ``min(warm start, dual bound)`` rescaled and rounded down by
:data:`BOUND_ROUNDING_REL` of the scale (SCIP's tolerances act on model units of about 1).

Time limit: the warm start, the reduction and the model build count against
``time_limit_s``; SCIP gets what is left less :data:`RESERVE_S` (its own clock, wall
time); the separators stop separating when that time is up.

Anytime (docs/spec.md §10): the warm start and every new best SCIP solution are reported
as incumbents (length recomputed from the meeting points), and SCIP's dual bound after
each solved node (rescaled, rounded down) as a bound.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from pyscipopt import SCIP_PARAMSETTING

from orderbench.progress import Progress
from orderbench.solution import Solution, SolverResult, Status
from orderbench.solver_api import BaseSolver, SolverTags
from orderbench.solvers.kit import options
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.propagation.common import MeetingArrays, sequence_cost
from orderbench.solvers.propagation.exact_bounded import PropagationExactBounded
from orderbench.solvers.propagation.local_search import PropagationLocalSearch
from orderbench.solvers.propagation.milp_reduction import layer_bounds, reach_bound, reduce_by_bound
from orderbench.solvers.propagation.milp_scip_cuts import CutFamily
from orderbench.solvers.propagation.milp_scip_handler import ProgressReporter, SequenceHandler
from orderbench.solvers.propagation.milp_scip_layers import (
    TEARDOWN_S_PER_COLUMN,
    add_layer_rows,
    start_values,
)
from orderbench.solvers.propagation.milp_scip_model import ScipFormulation, ScipModel

log = logging.getLogger(__name__)

#: Share of the time limit given to the warm-start local search by default, and its cap in
#: seconds (the local search usually stalls, and stops, long before it).
WARM_START_TIME_SHARE = 0.05
WARM_START_MAX_S = 3.0
#: Rounds without improvement after which the warm-start local search stops.
WARM_START_STALL_ROUNDS = 10
#: Seconds kept back after SCIP stops (reading its solution, building the result).
RESERVE_S = 0.15
#: The dual bound is lowered by this share of the scale before it is reported: SCIP's
#: feasibility and optimality tolerances are 1e-6 and 1e-7 in model units (about 1).
BOUND_ROUNDING_REL = 1e-7
#: SCIP is not started with less time than this left.
MIN_TREE_TIME_S = 0.05
#: Time to build the SCIP model per kept arc (measured 1.4e-4 s at n = 14 and 20 on the
#: shared machine); the model is not built unless twice this estimate is left.
BUILD_S_PER_ARC = 1.5e-4
#: Share of the time left after the arc model that the layer rows may take to build
#: (predicted from their leg count); beyond it they are left out.
LAYER_BUILD_SHARE = 0.3


class WarmStart(StrEnum):
    """Where the first incumbent (and so the reduction's upper bound) comes from."""

    LOCAL_SEARCH = "local-search"
    #: ``exact-bounded``'s best sequence within the warm-start time; only its sequence is
    #: used, never its bound: the proof stays SCIP's.
    EXACT_BOUNDED = "exact-bounded"


@dataclass(frozen=True)
class _Settings:
    formulation: ScipFormulation
    warm_start: WarmStart
    warm_start_time_s: float
    cuts: frozenset[CutFamily]
    meeting_cuts: bool
    max_meeting_cuts: int
    meeting_cut_depth: int


def _sequence_cost(arrays: MeetingArrays, solution: Solution) -> float:
    informers = np.array([a[0] for a in solution.meetings], dtype=np.int64)
    informees = np.array([a[1] for a in solution.meetings], dtype=np.int64)
    return sequence_cost(arrays, informers, informees)


class PropagationBranchAndCut(BaseSolver):
    """Exact problem B by SCIP branch-and-cut (see the module docstring).

    Parameters
    ----------
    formulation : {"cuts", "order", "layered"}
        The compact rows: the GTSP path alone, ordered by separated cuts (default), with
        linear-ordering binaries added (see :mod:`.milp_scip_model`), or with time-indexed
        step and leg columns linked to it (:mod:`.milp_scip_layers`).
    warm_start : {"local-search", "exact-bounded"}
        Where the first incumbent (and so the bound reduction's upper bound) comes from:
        propagation ``local-search`` (default) or ``exact-bounded``'s best sequence within the
        warm-start time (only its sequence is used, never its bound).
    warm_start_time_s : float, optional
        Time given to the warm start (default 5 % of the time limit, at most 3 s).
    cuts : str
        Comma-separated cluster-level cut families separated at fractional points, from
        ``gsec``, ``precedence``, ``tree`` (default all); ``gsec`` and ``precedence`` are
        always enforced at integral points, which keeps the model exact.
    meeting_cuts : bool
        Also separate the meeting-level precedence and subtour cuts when no cluster-level
        cut is violated (default true: a much stronger bound, a max-flow per fractional
        meeting).
    max_meeting_cuts : int
        Meeting-level cuts added per separation round at most (default 25).
    meeting_cut_depth : int
        Deepest tree level at which meeting-level cuts are separated (default 0: the root
        only; deeper nodes get the cluster-level families and the root's cuts from SCIP's
        pool).
    """

    name = "branch-and-cut"
    # 2: weak dual reductions (reduced-cost fixing), the layered formulation option, the
    # exact-bounded warm start option.
    version = "2"
    # Not deterministic: the warm start's local search and SCIP stop on wall-clock limits.
    tags = SolverTags(problems=frozenset({"propagation"}), exact=True, deterministic=False,
                      anytime=True, returns_bound=True, max_n=14)

    def __init__(self, formulation: str = "cuts", warm_start_time_s: float | None = None,
                 cuts: str = "gsec,precedence,tree", meeting_cuts: bool = True,
                 max_meeting_cuts: int = 25, meeting_cut_depth: int = 0,
                 warm_start: str = "local-search") -> None:
        self.formulation = formulation
        self.warm_start = warm_start
        self.warm_start_time_s = warm_start_time_s
        self.cuts = cuts
        self.meeting_cuts = meeting_cuts
        self.max_meeting_cuts = max_meeting_cuts
        self.meeting_cut_depth = meeting_cut_depth

    def _settings(self, time_limit_s: float) -> _Settings:
        formulation = ScipFormulation(options.choice(self.name, "formulation", self.formulation,
                                                     [f.value for f in ScipFormulation]))
        warm_s = options.optional_number(self.name, "warm_start_time_s", self.warm_start_time_s,
                                         minimum=0.0, minimum_exclusive=True)
        if not isinstance(self.cuts, str):
            raise ValueError(f"{self.name}: option 'cuts' must be a string, got {self.cuts!r}")
        names = [c.strip() for c in self.cuts.split(",") if c.strip()]
        valid = [f.value for f in CutFamily]
        for c in names:
            options.choice(self.name, "cuts", c, valid)
        warm_start = WarmStart(options.choice(self.name, "warm_start", self.warm_start,
                                              [w.value for w in WarmStart]))
        return _Settings(formulation, warm_start,
                         warm_s if warm_s is not None else min(WARM_START_MAX_S,
                                                              WARM_START_TIME_SHARE * time_limit_s),
                         frozenset(CutFamily(c) for c in names),
                         options.flag(self.name, "meeting_cuts", self.meeting_cuts),
                         options.integer(self.name, "max_meeting_cuts", self.max_meeting_cuts,
                                         minimum=1),
                         options.integer(self.name, "meeting_cut_depth", self.meeting_cut_depth,
                                         minimum=0))

    def _solve(self, problem, *, time_limit_s, seed, progress: Progress):
        settings = self._settings(time_limit_s)
        deadline = Deadline(time_limit_s)
        arrays = MeetingArrays.from_problem(problem)
        stage = deadline.sub(settings.warm_start_time_s)
        if settings.warm_start is WarmStart.EXACT_BOUNDED:
            warm_solver: BaseSolver = PropagationExactBounded()
        else:
            warm_solver = PropagationLocalSearch(stall_rounds=WARM_START_STALL_ROUNDS)
        warm = warm_solver.solve(problem, time_limit_s=max(1e-3, stage.remaining_s()), seed=seed)
        if warm.solution is None:
            return warm
        start = warm.solution
        start_cost = _sequence_cost(arrays, start)
        progress.incumbent(start, start_cost)
        stats: dict = {"formulation": settings.formulation.value, "warm_start_cost": start_cost}
        best = _Best(start, start_cost, progress, arrays)
        scale = start_cost if start_cost > 0 else 1.0
        if start_cost <= 0.0:  # every meeting at the origin: nothing is shorter
            progress.bound(0.0)
            return SolverResult(Status.OPTIMAL, start, bound=0.0, objective=0.0, stats=stats)
        try:
            reduction = reduce_by_bound(arrays, start_cost, keep=start, deadline=deadline)
            # Valid whatever happens next: a sequence shorter than the warm start lies in
            # the reduction, and no walk through the reduction is shorter than this.
            walks = layer_bounds(arrays, reduction, deadline)
            fallback = min(start_cost, walks.walk_lower_bound)
        except TimeoutError as exc:
            return best.result(min(start_cost, reach_bound(arrays)), stats, str(exc))
        stats.update({"meetings_kept": len(reduction.nodes), "arcs_kept": len(reduction.arcs)})
        if 2 * BUILD_S_PER_ARC * len(reduction.arcs) > deadline.remaining_s():
            return best.result(fallback, stats, "branch-and-cut: too little time left to build "
                               f"the model ({len(reduction.arcs)} arcs); the warm start is returned")
        try:
            model = ScipModel(arrays, reduction, scale, settings.formulation, deadline)
            layers = None
            if settings.formulation is ScipFormulation.LAYERED:
                layers = add_layer_rows(model, walks, start_cost / scale, start, deadline,
                                        budget_s=LAYER_BUILD_SHARE * deadline.remaining_s())
                if layers is None:
                    stats["layers"] = "left out: predicted build time over the budget"
                    model.add_arc_bound_rows()
                else:
                    stats.update(layers.size)
        except TimeoutError as exc:
            return best.result(fallback, stats, str(exc))
        stats["build_s"] = deadline.elapsed_s()
        tree_s = deadline.remaining_s() - RESERVE_S
        if layers is not None:
            tree_s -= TEARDOWN_S_PER_COLUMN * model.model.getNVars()
        if tree_s < MIN_TREE_TIME_S:
            return best.result(fallback, stats,
                               "branch-and-cut: the time limit ran out before the tree")
        extra = start_values(layers, model, start) if layers is not None else None
        outcome = _run_tree(model, start, tree_s, settings, best, progress, seed, extra)
        stats.update(outcome)
        bound = min(start_cost, outcome["dual_bound"] * scale - BOUND_ROUNDING_REL * scale)
        bound = max(bound, fallback, 0.0)
        if outcome["status"] == "optimal" or outcome["status"] == "infeasible":
            # "infeasible" here: no sequence shorter than the cutoff, the warm start's length.
            bound = best.cost
        return best.result(bound, stats, "")


class _Best:
    """The best sequence so far; reports each improvement as an incumbent."""

    def __init__(self, solution: Solution, cost: float, progress: Progress,
                 arrays: MeetingArrays) -> None:
        self.solution = solution
        self.cost = cost
        self.progress = progress
        self.arrays = arrays

    def offer(self, solution: Solution) -> None:
        cost = _sequence_cost(self.arrays, solution)
        if cost < self.cost:
            self.solution, self.cost = solution, cost
            self.progress.incumbent(solution, cost)

    def bound(self, value: float) -> None:
        self.progress.bound(min(value, self.cost))

    def result(self, bound: float, stats: dict, message: str) -> SolverResult:
        bound = min(bound, self.cost)
        self.progress.incumbent(self.solution, self.cost)
        self.progress.bound(bound)
        gap = self.cost - bound
        stats["gap"] = gap
        proven = gap <= 1e-6 * max(1.0, abs(self.cost))
        return SolverResult(Status.OPTIMAL if proven else Status.FEASIBLE, self.solution,
                            bound=bound, objective=self.cost, stats=stats, message=message)


def _configure(m, seed: int) -> None:
    """SCIP settings for this model (measured on uniform n = 9 and 10, shared machine).

    Presolve would aggregate columns the cuts refer to, and strong dual reductions could
    fix variables that lazily added cuts need: both off (weak ones, reduced-cost fixing
    against the incumbent, stay on).  SCIP's own separators (MIR
    aggregation, Gomory, ...) and the knapsack-cover separation of linear rows took 7 s
    and 20 s of a 43 s solve of uniform n = 9 without lifting the bound (the handler's
    cuts do that): off, 11 s.  Primal heuristics are off: the warm start is usually
    optimal already, and SCIP's heuristics build points the handler rejects.
    """
    m.hideOutput()
    m.setParam("parallel/maxnthreads", 1)
    m.setParam("timing/clocktype", 2)  # wall clock, as the time limit is meant
    m.setParam("randomization/randomseedshift", int(seed) % 2**31)
    m.setPresolve(SCIP_PARAMSETTING.OFF)
    m.setParam("misc/allowstrongdualreds", False)
    # Weak dual reductions stay on: they let the reduced-cost propagators fix columns whose
    # LP reduced cost lifts the bound above the incumbent (valid for every relaxation of
    # the problem, so whatever cuts come later); dual fixing cannot touch the columns the
    # cuts use, the handler locks them both ways.
    m.setParam("misc/allowweakdualreds", True)
    m.setHeuristics(SCIP_PARAMSETTING.OFF)
    for key, value in m.getParams().items():
        if key.startswith("separating/") and key.endswith("/freq") and value >= 0:
            m.setParam(key, -1)
    m.setParam("constraints/linear/sepafreq", -1)


def _run_tree(model: ScipModel, start: Solution, tree_s: float, settings: _Settings,
              best: _Best, progress: Progress, seed: int,
              start_extra: list | None = None) -> dict:
    """SCIP's search on ``model``; returns its status, dual bound (model units) and counts."""
    m = model.model
    _configure(m, seed)
    end = time.perf_counter() + tree_s
    handler = SequenceHandler(model, end, settings.cuts, settings.meeting_cuts,
                              settings.meeting_cuts, settings.max_meeting_cuts,
                              settings.meeting_cut_depth)
    m.includeConshdlr(handler, "sequence", "valid meeting sequence: subtour, precedence, tree",
                      sepapriority=100, enfopriority=-10, chckpriority=-10, sepafreq=1,
                      needscons=True)
    m.addPyCons(m.createCons(handler, "sequence", initial=False, propagate=False))
    scale = model.scale

    def on_bound(value: float) -> None:
        best.bound(max(0.0, value * scale - BOUND_ROUNDING_REL * scale))

    reporter = ProgressReporter(model, best.offer, on_bound)
    m.includeEventhdlr(reporter, "progress", "incumbents and dual bounds to the solve's Progress")
    if not model.add_start(start, start_extra):
        log.warning("branch-and-cut: SCIP rejected the warm start (a modelling bug?)")
    m.setParam("limits/time", max(MIN_TREE_TIME_S, tree_s))
    m.optimize()
    status = str(m.getStatus())
    if m.getNSols() > 0:
        found = model.sequence(*model.values(m.getSolVal, m.getBestSol()))
        if found is not None:
            best.offer(found)
    dual = float(m.getDualbound())
    if not math.isfinite(dual):
        dual = -math.inf if status != "infeasible" else math.inf
    root = float(m.getDualboundRoot())
    # SCIP's infinity (1e20): the root was cut off by the warm start, i.e. it proved it.
    root_bound = best.cost if root >= m.infinity() else root * scale
    return {"status": status, "dual_bound": dual, "root_bound": root_bound,
            "nodes": int(m.getNNodes()), "lp_iterations": int(m.getNLPIterations()),
            "separation_s": handler.separation_s, **handler.cuts}
