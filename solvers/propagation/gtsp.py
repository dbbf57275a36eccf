"""Problem B through a generalized TSP: reduce, solve with a GTSP engine, restore, polish.

Reduction (:mod:`.gtsp_reduction`)
    One GTSP cluster per informee ``j``: its nodes are the meeting points ``u_ij`` of its
    possible informers ``i`` (``can_meet[i, j]``).  A GTSP path from the origin visits one
    node of every cluster; its length is the input polyline.  Every valid meeting sequence
    is such a path, so the GTSP is a **relaxation**: it drops the rule that an informer is
    informed before it informs.  For n above ``full_candidates_max_n`` each cluster keeps
    only ``candidates_per_cluster`` informers near the greedy start's route (plus the
    start's own), which keeps the engines fast and no longer relaxes problem B.
Engine (option ``engine``)
    ``"glns"`` (default): a GLNS-style removal and insertion search whose every state keeps
    the informer precedence, so nothing is relaxed (:mod:`.gtsp_glns`).  ``"pyvrp"``:
    PyVRP's iterated local search, one required mutually exclusive client group per
    cluster (:mod:`.gtsp_pyvrp`; relaxed).  ``"lkh"``: the Noon-Bean transformation to an
    asymmetric TSP solved by LKH through elkai (:mod:`.gtsp_lkh`; relaxed).  ``"ortools"``:
    OR-Tools routing with one disjunction per cluster and the informer precedence as
    routing dimensions (:mod:`.gtsp_ortools`; nothing relaxed).  The engine gets
    ``engine_time_share`` of the time limit and the greedy start's path as a warm start
    where it takes one; ``glns`` hands the rest of its share to the polish once it stalls
    (``engine_stops_when_stalled``: on ring instances at n = 100 it sits in a poor basin
    for most of its share, while the polish's restarts find far better ones).  The start is the propagation local search's
    (:func:`~.local_search.start_sequence`: the better of the plain and the look-ahead
    greedy, informers re-chosen exactly when that fits the limit).
Restoration and polish (:mod:`.gtsp_polish`)
    The engine's informee order gets its exact best informers by the layered shortest path
    (informees that nobody informed can meet yet are postponed first), which makes any
    order feasible and is optimal for that order; the integer rounding of the engines'
    arc costs no longer matters.  The better of this and the greedy start is then polished
    by the propagation local search's iterated local search until a stopping rule fires or
    the time is up; each time ``stall_rounds`` rounds bring nothing, it starts a new trial
    (the engine's basin is sometimes a poor one: ring instances at n = 100), and the best
    of all trials is kept.  For n > 30 each new trial starts from a new path built by
    cheapest insertion in a random order (option ``trial_start``): trials from one start,
    the greedy one, kept ending in the same few basins.
Anytime (docs/spec.md §10)
    The start, every improvement of the ``glns`` engine (checked after each kernel call,
    which also asks the stopping rules, counting LNS iterations), the restored sequence and
    every improvement of the polish (counting its rounds) are reported as incumbents; the
    other engines report nothing while they run.

The engines are heuristics (and the relaxed ones' optimum is lost in the restoration), so
the solver reports ``feasible`` with no bound.  Every returned sequence is checked with the
verifier's rules before it leaves the solver.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Protocol

import numpy as np

from orderbench.solution import SolverResult, Status
from orderbench.solver_api import BaseSolver, SolverTags, warm_up_once
from orderbench.solvers.kit import options
from orderbench.solvers.kit.anytime import AnytimeReporter
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.kit.warm_up import warm_up_by_solving
from orderbench.solvers.propagation.common import (
    MeetingArrays,
    Sequence,
    is_valid_sequence,
    sequence_cost,
)
from orderbench.solvers.propagation.gtsp_glns import candidate_table, random_insertion
from orderbench.solvers.propagation.gtsp_polish import polish, polish_trials, restore
from orderbench.solvers.propagation.gtsp_reduction import GtspReduction, build_reduction
from orderbench.solvers.propagation.local_search import (
    LayeredClock,
    PropagationLocalSearch,
    SearchSettings,
    start_sequence,
)


class TrialStart(str, Enum):
    """Where the polish's trials after the first one start (n > 30)."""

    GREEDY = "greedy"  # the greedy start, every time (versions 1 to 3)
    RANDOM_INSERTION = "random-insertion"  # a new random-insertion path each time


class GtspEngine(str, Enum):
    """The GTSP engines the solver can run."""

    GLNS = "glns"
    PYVRP = "pyvrp"
    LKH = "lkh"
    ORTOOLS = "ortools"


#: Largest share of the time left that the exact informer choice for a valid engine path
#: may be predicted to take (the polish re-chooses informers too when it has the time).
RESTORE_SHARE = 0.5

#: Up to this n the polish scores every move exactly; its trials stall quickly there, and
#: one restart from the greedy start is enough (above, it restarts until the time is up).
EXACT_SCORING_MAX_N = SearchSettings().exact_scoring_max_n

#: Engines whose paths keep the informer precedence (valid meeting sequences as they are).
PRECEDENCE_ENGINES = frozenset({GtspEngine.GLNS, GtspEngine.ORTOOLS})


@dataclass(frozen=True)
class CandidateDefaults:
    """An engine's default cluster sizes.

    Attributes
    ----------
    full_candidates_max_n : int
        Up to this n every candidate meeting is a node.
    candidates_per_cluster : int
        Informers kept per cluster above it.
    """

    full_candidates_max_n: int
    candidates_per_cluster: int


#: Default cluster sizes per engine.  A GLNS insertion is O(n * candidates): every
#: candidate is affordable at n = 100, but at n = 500 forty per cluster found a 17 % shorter
#: path in 30 s than all 499 (more iterations); the model-building engines need small
#: clusters beyond a few hundred nodes.
CANDIDATE_DEFAULTS = {GtspEngine.GLNS: CandidateDefaults(150, 40),
                      GtspEngine.PYVRP: CandidateDefaults(30, 5),
                      GtspEngine.LKH: CandidateDefaults(30, 5),
                      GtspEngine.ORTOOLS: CandidateDefaults(16, 5)}


class EngineFunction(Protocol):
    """A GTSP engine: a path through one node per cluster (origin left out), or None.

    ``initial_path`` is a valid meeting sequence's path (the greedy start) that an engine
    may start from; engines that keep the precedence return valid sequences only.
    """

    def __call__(self, reduction: GtspReduction, *, time_limit_s: float, seed: int,
                 initial_path: list[int] | None = None) -> list[int] | None: ...


def engine_function(engine: GtspEngine) -> EngineFunction:
    """The function behind an engine (imported lazily: its package may be missing)."""
    if engine is GtspEngine.GLNS:
        from orderbench.solvers.propagation.gtsp_glns import solve_gtsp_glns
        return solve_gtsp_glns
    if engine is GtspEngine.PYVRP:
        from orderbench.solvers.propagation.gtsp_pyvrp import solve_gtsp_pyvrp
        return solve_gtsp_pyvrp
    if engine is GtspEngine.LKH:
        from orderbench.solvers.propagation.gtsp_lkh import solve_gtsp_lkh
        return solve_gtsp_lkh
    from orderbench.solvers.propagation.gtsp_ortools import solve_gtsp_ortools
    return solve_gtsp_ortools


class PropagationGTSP(BaseSolver):
    """GTSP reduction solved by a GTSP engine, restored exactly and polished.

    Parameters
    ----------
    engine : str
        ``"pyvrp"``, ``"lkh"`` or ``"ortools"`` (see the module docstring).
    engine_time_share : float
        Share of the time limit given to the engine (0 < share <= 1); the rest polishes.
    full_candidates_max_n : int or None
        Up to this n every candidate meeting is a node; above it clusters are reduced.
        None takes the engine's default (:data:`CANDIDATE_DEFAULTS`: n <= 150 for
        ``glns``, n <= 30 for ``pyvrp`` and ``lkh``, n <= 16 for ``ortools``).
    candidates_per_cluster : int or None
        Informers kept per cluster on larger instances; None takes the engine's default
        (40 for ``glns``, 5 for the others).
    stall_rounds : int
        The polish stops after this many rounds without improvement (100, as
        ``local-search``: with 20 the polish ended half-way through a 60 s limit at n = 100).
    engine_stops_when_stalled : bool
        The ``glns`` engine hands its time over to the polish once it stalls (see
        :data:`~.gtsp_glns.STALL_MIN_SHARE`); true (the default since version 3) lets
        the polish's trials from the greedy start have that time; false runs the whole
        share.  On ring-n100-s0 (60 s) the engine reached +35.7 % over the best known
        after 4 s and stayed there for the rest of its 28 s share (a local optimum its
        removals and 1 % threshold cannot leave); with the rule it ended after 5.9 s and
        the run ended at +1.2 % instead of +2.7 % (and +14.7 % in round 4).  Round 3 had
        measured it as no gain with the kernel then five times slower (n = 100, 10 s:
        11.6 % against 9.2 %), when the engine rarely stalled within its share.
    trial_start : str
        Where the polish's trials after the first one start for n > 30:
        ``"random-insertion"`` (the default since version 4), a new path each time, built
        by :func:`~.gtsp_glns.random_insertion` (the informees in a random order, each at
        its cheapest precedence-keeping place); ``"greedy"`` (versions 1 to 3), the greedy
        start each time.  For n <= 30 the one restart starts from the greedy start.
    """

    name = "gtsp"
    # 2: the polish runs the neighbour-list kick rounds from n = 150.
    # 3: the glns kernel five times faster (contiguous path points, sqrt); the engine hands
    # its time to the polish once it stalls (engine_stops_when_stalled on).
    # 4: the polish's trials after the first start from random-insertion paths (n > 30).
    version = "4"
    tags = SolverTags(problems=frozenset({"propagation"}), exact=False, deterministic=False,
                      anytime=True)

    @classmethod
    def warm_up(cls) -> None:
        # The polish is local-search's iterated local search (its large-n engines), and the
        # reduced clusters of n > 150 are reached at n = 12 with the full-candidate switch
        # moved down and fewer informers per cluster than agents.
        warm_up_once(PropagationLocalSearch)
        warm_up_by_solving(cls(full_candidates_max_n=2, candidates_per_cluster=3), "propagation")
        # The random-insertion trial starts run only for n > 30, after a stall: one informee
        # informed by agent 0, with the solve's argument types (the problem's meeting
        # points are read-only, a type of its own for numba).
        points = np.zeros((2, 2, 2))
        points.flags.writeable = False
        random_insertion(points, np.zeros((2, 1), dtype=np.int64),
                         np.array([0, 1], dtype=np.int64), np.array([1], dtype=np.int64), 0)

    def __init__(self, engine: str = "glns", engine_time_share: float = 0.5,
                 full_candidates_max_n: int | None = None,
                 candidates_per_cluster: int | None = None,
                 stall_rounds: int = 100, engine_stops_when_stalled: bool = True,
                 trial_start: str = "random-insertion") -> None:
        self.engine = engine
        self.trial_start = trial_start
        self.engine_stops_when_stalled = engine_stops_when_stalled
        self.engine_time_share = engine_time_share
        self.full_candidates_max_n = full_candidates_max_n
        self.candidates_per_cluster = candidates_per_cluster
        self.stall_rounds = stall_rounds

    def _check_options(self) -> GtspEngine:
        try:
            engine = GtspEngine(self.engine)
        except ValueError:
            names = ", ".join(repr(e.value) for e in GtspEngine)
            raise ValueError(f"gtsp: engine must be one of {names}, got {self.engine!r}") from None
        options.number(self.name, "engine_time_share", self.engine_time_share, minimum=0.0,
                       maximum=1.0, minimum_exclusive=True)
        for opt in ("full_candidates_max_n", "candidates_per_cluster"):
            options.optional_integer(self.name, opt, getattr(self, opt), minimum=1)
        options.integer(self.name, "stall_rounds", self.stall_rounds, minimum=1)
        options.flag(self.name, "engine_stops_when_stalled", self.engine_stops_when_stalled)
        if self.trial_start not in {t.value for t in TrialStart}:
            names = ", ".join(repr(t.value) for t in TrialStart)
            raise ValueError(f"gtsp: trial_start must be one of {names}, "
                             f"got {self.trial_start!r}")
        return engine

    def _solve(self, problem, *, time_limit_s, seed, progress):
        engine = self._check_options()
        solve_engine = engine_function(engine)
        deadline = Deadline(time_limit_s, reserve_share=0.05, max_reserve_s=3.0)
        rng = rng_from_seed(seed)
        arrays = MeetingArrays.from_problem(problem)
        reporter = AnytimeReporter(progress, Sequence.to_solution)
        clock = LayeredClock(arrays.n)  # learns the layered pass's time in the start
        start = start_sequence(arrays, deadline, clock)
        reporter.improved(start, start.cost)
        defaults = CANDIDATE_DEFAULTS[engine]
        full_max_n = (defaults.full_candidates_max_n if self.full_candidates_max_n is None
                      else int(self.full_candidates_max_n))
        per_cluster = (defaults.candidates_per_cluster if self.candidates_per_cluster is None
                       else int(self.candidates_per_cluster))
        reduction = build_reduction(arrays, start, None if arrays.n <= full_max_n else per_cluster)
        stats: dict = {"engine": engine.value, "nodes": reduction.num_nodes - 1,
                       "start_cost": start.cost, "engine_path_length": None,
                       "restored_cost": None}
        best = start
        stats["start_s"] = deadline.elapsed_s()
        engine_s = max(0.01, float(self.engine_time_share) * deadline.remaining_s())
        hook = {}
        if engine is GtspEngine.GLNS:
            hook["on_progress"] = _glns_reporter(arrays, reporter)
            hook["stop_when_stalled"] = bool(self.engine_stops_when_stalled)
        path = None
        if not reporter.should_stop(0):  # a rule may be met by the start already
            path = solve_engine(reduction, time_limit_s=engine_s, seed=int(seed),
                                initial_path=reduction.path_of(start), **hook)
        stats["engine_s"] = deadline.elapsed_s() - stats["start_s"]
        if path is not None:
            stats["engine_path_length"] = reduction.path_length(path)
            if clock.fits(deadline, RESTORE_SHARE) or engine not in PRECEDENCE_ENGINES:
                restored = restore(arrays, reduction.informee_order(path), clock)
            else:  # a valid path already; its exact informer choice would overrun the limit
                nodes = np.asarray(path, dtype=np.int64) - 1
                order, informers = reduction.informees[nodes], reduction.informers[nodes]
                restored = Sequence(order, informers, sequence_cost(arrays, informers, order))
            stats["restored_cost"] = restored.cost
            if restored.cost < best.cost:
                best = restored
                reporter.improved(best, best.cost)
        if reporter.progress is not None and reporter.progress.stop_reason is not None:
            stats["polish_rounds"] = 0  # a stopping rule fired in the engine
        else:
            polish_stats: dict = {}
            # The reduced clusters are the polish's candidate informers (the same rule).
            table = candidate_table(reduction, arrays.n) if arrays.n > full_max_n else None
            # The engine's basin can be a poor one (ring instances at n = 100: 20 % above
            # what the search finds from the start), and one instance's searches end 20 %
            # apart: after a stall the polish starts further trials until the time is up,
            # and the best of all is kept; starts of their own make them diverse.
            trial_start = TrialStart(self.trial_start)
            if trial_start is TrialStart.GREEDY or arrays.n <= EXACT_SCORING_MAX_N:
                best, rounds = polish(arrays, best, deadline, rng, int(self.stall_rounds),
                                      reporter, polish_stats, table, clock, restart_from=start,
                                      restarts=None if arrays.n > EXACT_SCORING_MAX_N else 1)
            else:
                cand = candidate_table(reduction, arrays.n)

                def next_start() -> Sequence:
                    order, informers = random_insertion(arrays.points, cand[0], cand[1],
                                                        start.order,
                                                        int(rng.integers(2**31 - 1)))
                    # The greedy start's nodes are in the clusters, so every informee fits.
                    assert len(order) == len(start.order)
                    return Sequence(order, informers, sequence_cost(arrays, informers, order))

                best, rounds = polish_trials(arrays, best, deadline, rng, int(self.stall_rounds),
                                             next_start, reporter, polish_stats, table, clock)
            stats["polish_rounds"] = rounds
            stats["polish_restarts"] = polish_stats["restarts"]
            stats["stopped_by"] = polish_stats["stopped_by"]
        reporter.improved(best, best.cost)
        assert is_valid_sequence(arrays, best.informers, best.order)
        stats["runtime_s"] = deadline.elapsed_s()
        return SolverResult(Status.FEASIBLE, best.to_solution(), objective=best.cost, stats=stats)


def _glns_reporter(arrays: MeetingArrays, reporter: AnytimeReporter):
    """The glns engine's progress hook: report its (valid) best path, ask the stopping rules."""
    def hook(informers, order, length, iterations) -> bool:
        if length < reporter.best_cost:
            # The kernel's path length sums the same legs as sequence_cost (to ~1e-15).
            seq = Sequence(order.copy(), informers.copy(), sequence_cost(arrays, informers, order))
            reporter.improved(seq, seq.cost)
        return reporter.should_stop(int(iterations))
    return hook


__all__ = ["GtspEngine", "GtspReduction", "PropagationGTSP", "engine_function"]
