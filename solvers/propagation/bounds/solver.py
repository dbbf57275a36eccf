"""``lower-bound``: certified lower bounds for propagation, paired with a local-search solution.

The solver runs ``local-search`` for a share of the time limit (its solution is returned,
and its cost steers the subgradient steps), then every relaxation of this package within
the time that is left, and reports the largest bound.  Each relaxation is a valid lower
bound on its own (see its module), so their maximum is too.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from orderbench.solution import SolverResult, Status
from orderbench.solver_api import BaseSolver, SolverTags, warm_up_once
from orderbench.solvers.propagation.bounds.candidates import CandidateNodes, in_neighbours
from orderbench.solvers.propagation.bounds.chains import chain_bound, predicted_dijkstra_s
from orderbench.solvers.propagation.bounds.groups import group_bound
from orderbench.solvers.propagation.bounds.lagrangian import lagrangian_bound
from orderbench.solvers.propagation.bounds.neighbour_tree import neighbour_tree_bound
from orderbench.solvers.propagation.bounds.simple import farthest_cluster_bound
from orderbench.solvers.propagation.bounds.threshold import NARROW_MAX_N, sweep_fits, threshold_bound
from orderbench.solvers.propagation.bounds.wide_sweep import WideTables, wide_sweep
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.kit.warm_up import warm_up_by_solving
from orderbench.solvers.propagation.common import MeetingArrays
from orderbench.solvers.propagation.local_search import PropagationLocalSearch

log = logging.getLogger(__name__)

#: Distance evaluations per second assumed when sizing work to the time left (a loaded
#: core of the development machine; a faster one just finishes early).
EVALS_PER_S = 1e8
#: Share of the relaxations' budget the neighbour-tree ascent may use (it converges in a
#: few hundred iterations; at n = 500 one takes about 0.1 s).
TREE_TIME_SHARE = 0.2
#: Share of the time left (after local search) the group DP may plan to use: it gives
#: the best bound beyond n = 14 in every measurement, the step Lagrangian never does.
GROUP_TIME_SHARE = 0.6
#: Arc relaxations per step-Lagrangian iteration aimed at when choosing how many exact
#: predecessors to keep (about 0.5 s at that speed).
LAGRANGIAN_WORK_PER_ITERATION = 5e7
#: Where the threshold sweep runs (n <= its MAX_N) it gives the best bound in every
#: measurement, so the others get small shares and the step Lagrangian is left out:
#: the tree's and the groups' shares of the budget there.
TREE_TIME_SHARE_WITH_SWEEP = 0.05
GROUP_TIME_SHARE_WITH_SWEEP = 0.1
#: Share of the budget the informer-chain DP may use, run first: where the narrow sweep
#: runs (n <= 60) the chains are ahead on uniform instances and far ahead on clustered
#: ones (uniform / clustered n = 50 seed 0: 0.64 / 0.90 of the best known with 12
#: candidates in 53 / 34 s, the sweep 0.61 / 0.59 in 120 s), and its bound is where the
#: sweep starts; past n = 60 it is the best bound in every measurement (0.53 to 0.80 at
#: n = 100 in 18 s, the wide sweep 0.27 to 0.30 in 60 s; 0.24 to 0.30 at n = 500 and
#: 1000, the tree 0.06 to 0.13).
CHAIN_TIME_SHARE_NARROW = 0.3
CHAIN_TIME_SHARE_WIDE = 0.6
CHAIN_TIME_SHARE = 0.7
#: About what the sweep gets of the budget (the rest after the chains, the tree and the groups).
SWEEP_SHARE = (1.0 - CHAIN_TIME_SHARE_NARROW) * (1.0 - TREE_TIME_SHARE_WITH_SWEEP
                                                 - GROUP_TIME_SHARE_WITH_SWEEP)


class Relaxation(str, Enum):
    """The relaxations the solver computes (names used in ``stats`` and the benchmark)."""

    FARTHEST_CLUSTER = "farthest-cluster"
    INFORMER_CHAINS = "informer-chains"
    NEIGHBOUR_TREE = "neighbour-tree"
    GROUPS = "groups"
    STEP_LAGRANGIAN = "step-lagrangian"
    THRESHOLD_SWEEP = "threshold-sweep"

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class RelaxationValue:
    """One relaxation's bound, the wall-clock time it took and a size detail
    (iterations of an ascent, or the number of groups)."""

    relaxation: Relaxation
    bound: float
    runtime_s: float
    detail: int = 0


@dataclass(frozen=True)
class BoundSettings:
    """How much work each relaxation may do (the solver's options, checked)."""

    group_dp_work: float = 2e9
    tree_iterations: int = 500
    lagrangian_iterations: int = 200
    neighbours_k: int = 8
    threshold_sweep: bool = True
    triples: bool = True
    chains: bool = True

    def __post_init__(self) -> None:
        if not self.group_dp_work >= 0:
            raise ValueError(f"group_dp_work must be >= 0, got {self.group_dp_work}")
        for name in ("tree_iterations", "lagrangian_iterations"):
            if int(getattr(self, name)) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if int(self.neighbours_k) < 1:
            raise ValueError(f"neighbours_k must be >= 1, got {self.neighbours_k}")


def _timed(relaxation: Relaxation, run: Callable[[], tuple[float, int]],
           on_bound: Callable[[float], object] | None = None) -> RelaxationValue:
    """Run one relaxation (returning its bound and detail), time it, and pass its bound to
    ``on_bound`` as soon as it is known."""
    start = time.perf_counter()
    bound, detail = run()
    took = time.perf_counter() - start
    value = RelaxationValue(relaxation, max(0.0, float(bound)), took, int(detail))
    if on_bound is not None:
        on_bound(value.bound)
    return value


def compute_bounds(arrays: MeetingArrays, positions: NDArray[np.float64], *, upper_bound: float,
                   time_limit_s: float, seed: int = 0,
                   settings: BoundSettings | None = None,
                   on_bound: Callable[[float], object] | None = None) -> list[RelaxationValue]:
    """Every relaxation of :mod:`orderbench.solvers.propagation.bounds` on one instance.

    Parameters
    ----------
    arrays : MeetingArrays
        A feasible instance with n >= 2.
    positions : ndarray, shape (n, 2)
        The agents' start positions (the group relaxation clusters them).
    upper_bound : float
        Cost of a known solution; it steers the subgradient steps and caps the chain
        labels (a value at or above it is reported as it), never a bound of its own.
    time_limit_s : float
        Wall-clock budget for all relaxations together, spent in this order: the
        informer-chain DP (up to :data:`CHAIN_TIME_SHARE_NARROW` where the narrow sweep
        runs, :data:`CHAIN_TIME_SHARE_WIDE` where the wide one does, else
        :data:`CHAIN_TIME_SHARE`; left out when one Dijkstra run is predicted to take
        over half of that), then, of what is left, the neighbour-tree ascent (up to :data:`TREE_TIME_SHARE` of it), the group DP (up to
        :data:`GROUP_TIME_SHARE` of what is left; its first r is sized from
        :data:`EVALS_PER_S`, larger r from the measured time), the step Lagrangian (the
        rest; left out, bound 0, if one iteration would not fit).  Where the threshold
        sweep runs (3 <= n <= 60, ``settings.threshold_sweep``) the tree and the groups get
        :data:`TREE_TIME_SHARE_WITH_SWEEP` and :data:`GROUP_TIME_SHARE_WITH_SWEEP`, the
        step Lagrangian is left out and the sweep, started from the best bound so far,
        gets the rest.  Every iterate of an ascent is a valid bound, so stopping early
        only weakens the result.
    seed : int
        Seeds the k-means of the group relaxation.
    on_bound : callable, optional
        Called with each relaxation's bound as soon as it is computed (the solver forwards
        it to ``progress.bound``, docs/spec.md §10).
    """
    settings = settings or BoundSettings()
    deadline_s = time.perf_counter() + float(time_limit_s)
    n = arrays.n
    # The plan with the sweep only where it will run (its tables fit what it would get).
    sweep = bool(settings.threshold_sweep) and sweep_fits(n, SWEEP_SHARE * time_limit_s)
    chain_share = (CHAIN_TIME_SHARE if not sweep else
                   CHAIN_TIME_SHARE_NARROW if n <= NARROW_MAX_N else CHAIN_TIME_SHARE_WIDE)
    out = [_timed(Relaxation.FARTHEST_CLUSTER, lambda: (farthest_cluster_bound(arrays), 0),
                  on_bound)]

    def chains():
        planned_s = chain_share * (deadline_s - time.perf_counter())
        # Its first Dijkstra is not interruptible: left out if it would not fit.
        if not settings.chains or predicted_dijkstra_s(n) > 0.5 * planned_s:
            return 0.0, 0
        res = chain_bound(arrays, upper_bound=upper_bound,
                          deadline_s=time.perf_counter() + planned_s)
        return res.bound, len(res.agents)
    out.append(_timed(Relaxation.INFORMER_CHAINS, chains, on_bound))
    # The older relaxations share what is left, in the proportions they had alone.
    start = time.perf_counter()
    rest_s = max(0.0, deadline_s - start)
    tree_share = TREE_TIME_SHARE_WITH_SWEEP if sweep else TREE_TIME_SHARE

    def tree():
        res = neighbour_tree_bound(arrays, upper_bound=upper_bound,
                                   max_iterations=settings.tree_iterations,
                                   deadline_s=start + tree_share * rest_s)
        return res.bound, res.iterations
    out.append(_timed(Relaxation.NEIGHBOUR_TREE, tree, on_bound))

    def groups():
        now = time.perf_counter()
        share = GROUP_TIME_SHARE_WITH_SWEEP if sweep else GROUP_TIME_SHARE
        planned_s = share * (deadline_s - now)
        work = min(float(settings.group_dp_work), planned_s * EVALS_PER_S)
        res = group_bound(arrays, positions, seed=seed, budget=work, deadline_s=now + planned_s)
        return res.bound, res.groups
    out.append(_timed(Relaxation.GROUPS, groups, on_bound))

    def lagrangian():
        if int(settings.lagrangian_iterations) == 0 or sweep:
            return 0.0, 0
        cand = CandidateNodes.from_arrays(arrays)
        steps = max(1, arrays.n - 1)
        # Small instances afford (nearly) every arc exactly; large ones the minimum k.
        k = max(int(settings.neighbours_k),
                min(cand.size - 1, int(LAGRANGIAN_WORK_PER_ITERATION // max(1, steps * cand.size))))
        iteration_s = 2.0 * steps * cand.size * max(k, 1) / EVALS_PER_S
        if deadline_s - time.perf_counter() < iteration_s:
            return 0.0, 0
        res = lagrangian_bound(cand, in_neighbours(cand, max(k, 1)), upper_bound=upper_bound,
                               max_iterations=int(settings.lagrangian_iterations),
                               deadline_s=deadline_s)
        return res.bound, res.iterations
    out.append(_timed(Relaxation.STEP_LAGRANGIAN, lagrangian, on_bound))

    def threshold():
        if not sweep:
            return 0.0, 0
        known = max(v.bound for v in out)
        res = threshold_bound(arrays, positions, lower_bound=known, upper_bound=upper_bound,
                              deadline_s=deadline_s, seed=seed,
                              far_triples=None if settings.triples else 0)
        return res.bound, res.sweeps
    out.append(_timed(Relaxation.THRESHOLD_SWEEP, threshold, on_bound))
    return out


class PropagationLowerBound(BaseSolver):
    """Best of several certified relaxations, with a local-search solution beside it.

    Parameters
    ----------
    upper_bound_time_share : float
        Share of the time limit given to ``local-search`` for the solution (its cost is
        also the target of the subgradient steps).
    group_dp_work : float
        Distance evaluations planned for the first group DP (it also stays within 0.6 of
        the time left); r then grows by one while the predicted time of the next DP fits.
    tree_iterations : int
        Subgradient iterations of the neighbour-tree Lagrangian.
    lagrangian_iterations : int
        Subgradient iterations of the step Lagrangian (0 leaves it out).
    neighbours_k : int
        Fewest nearest predecessors the step Lagrangian keeps exactly per meeting.
    threshold_sweep : bool
        Run the threshold sweep (``exact-bounded``'s DP with targets below the optimum,
        n <= 60), which then gets most of the time.
    triples : bool
        Add the far-triple term to the narrow sweep's completion bound where
        :func:`~orderbench.solvers.propagation.bounds.threshold.far_triple_clusters`
        switches it on.
    chains : bool
        Run the informer-chain DP (:mod:`~orderbench.solvers.propagation.bounds.chains`)
        first; false leaves it out.
    """

    name = "lower-bound"
    # 2: the threshold sweep past n = 60 (wide sweep with the far-pair term).
    # 3: the far-triple term in the narrow sweep (triples).
    # 4: the informer-chain DP (chains), first, with its bound the sweep's start.
    version = "4"
    tags = SolverTags(problems=frozenset({"propagation"}), exact=False, deterministic=True,
                      anytime=True, returns_bound=True)

    @classmethod
    def warm_up(cls) -> None:
        # The upper bound's local search has its own large-n kernels.  A solve of n = 12
        # runs the tree and the group DP; the sweeps are called directly.  (The harness's
        # warm-up solves reach no sweep: at n = 5 the local search's solution is proven
        # first, at n = 40 the 0.3 s are too short for the sweep's tables; on an empty cache
        # a 5 s solve at n = 20 then ran 3 sweeps instead of 16.)
        warm_up_once(PropagationLocalSearch)
        warm_up_by_solving(cls(), "propagation")
        _warm_up_sweeps()

    def __init__(self, upper_bound_time_share: float = 0.3, group_dp_work: float = 2e9,
                 tree_iterations: int = 500, lagrangian_iterations: int = 200,
                 neighbours_k: int = 8, threshold_sweep: bool = True,
                 triples: bool = True, chains: bool = True) -> None:
        self.upper_bound_time_share = upper_bound_time_share
        self.group_dp_work = group_dp_work
        self.tree_iterations = tree_iterations
        self.lagrangian_iterations = lagrangian_iterations
        self.neighbours_k = neighbours_k
        self.threshold_sweep = threshold_sweep
        self.triples = triples
        self.chains = chains

    def _solve(self, problem, *, time_limit_s, seed, progress=None):
        share = float(self.upper_bound_time_share)
        if not 0.0 < share < 1.0:
            raise ValueError(f"lower-bound: upper_bound_time_share must be in (0, 1), got {share}")
        try:
            settings = BoundSettings(float(self.group_dp_work), int(self.tree_iterations),
                                     int(self.lagrangian_iterations), int(self.neighbours_k),
                                     bool(self.threshold_sweep), bool(self.triples),
                                     bool(self.chains))
        except ValueError as exc:
            raise ValueError(f"lower-bound: {exc}") from None
        deadline = Deadline(time_limit_s, reserve_share=0.05)
        heuristic = PropagationLocalSearch().solve(problem, time_limit_s=share * time_limit_s,
                                                   seed=seed)
        assert heuristic.solution is not None and heuristic.objective is not None
        cost = float(heuristic.objective)
        on_bound = None
        if progress is not None:
            # The solution first (the only incumbent: the relaxations do not change it),
            # then each relaxation's bound when it is known (capped at the cost).
            progress.incumbent(heuristic.solution, cost)

            def on_bound(value: float) -> None:
                progress.bound(min(value, cost))
        values = compute_bounds(MeetingArrays.from_problem(problem), problem.instance.positions,
                                upper_bound=cost, time_limit_s=max(deadline.remaining_s(), 1e-3),
                                seed=seed, settings=settings, on_bound=on_bound)
        best = max(values, key=lambda v: v.bound)
        bound = min(best.bound, cost)
        stats: dict[str, object] = {f"bound_{v.relaxation.value}": v.bound for v in values}
        stats.update({f"time_s_{v.relaxation.value}": v.runtime_s for v in values})
        detail = {v.relaxation: v.detail for v in values}
        stats.update(best_relaxation=best.relaxation.value, upper_bound=cost,
                     chain_agents=detail[Relaxation.INFORMER_CHAINS],
                     groups=detail[Relaxation.GROUPS],
                     threshold_sweeps=detail[Relaxation.THRESHOLD_SWEEP],
                     runtime_s=deadline.elapsed_s())
        log.debug("lower-bound: %s", stats)
        return SolverResult(Status.FEASIBLE, heuristic.solution, bound=bound, objective=cost,
                            stats=stats)


def _warm_up_sweeps() -> None:
    """Compile (or load from numba's cache) the kernels of the relaxations a solve of a tiny
    instance does not reach, on a tiny instance (:meth:`PropagationLowerBound.warm_up`):
    the threshold sweep (up to n = 14 the group DP with singletons is already exact), the
    step Lagrangian (n > 127, or budgets too short for the sweep), the wide sweep
    (n > 60) and the informer chains (left out of short budgets).  A first compilation inside a 10 s solve at n = 100 (the step Lagrangian)
    overran it by 3 s."""
    from orderbench.generate import generate
    from orderbench.problems import make_problem

    inst = generate("uniform", 8, 0)
    arrays = MeetingArrays.from_problem(make_problem(inst, "propagation"))
    cand = CandidateNodes.from_arrays(arrays)
    lagrangian_bound(cand, in_neighbours(cand, 2), upper_bound=1e3, max_iterations=2,
                     deadline_s=time.perf_counter() + 60.0)
    threshold_bound(arrays, inst.positions, lower_bound=0.0, upper_bound=1e3,
                    deadline_s=time.perf_counter() + 60.0, max_groups=4)
    chain_bound(arrays, upper_bound=1e3, max_agents=3)
    wide_sweep(arrays, 1e3, deadline=Deadline(60.0), max_bytes=math.inf,
               tables=WideTables(arrays, inst.positions, groups=2, lo_bits=3))
