"""Restore informer feasibility for a GTSP engine's informee order, then polish it.

Restoration
    The engine's path fixes an informee order; its informers may not be informed yet (the
    GTSP relaxation ignores precedence).  An informee none of whose possible informers is
    informed yet is postponed (:func:`~.layered.repair_order`, a no-op when agent 0 meets
    everyone), and the order gets its exact best informers by the layered shortest path
    (:func:`~.layered.best_informers`).  The result is a valid meeting sequence and the
    cheapest one for that order.
Polish
    The iterated local search of the propagation ``local-search`` solver
    (:func:`~.local_search.iterated_local_search`, the same moves, kicks and stopping rules)
    from the restored sequence; after ``stall_rounds`` rounds without improvement it starts
    further trials (from the caller's restart point) until a stopping rule fires or the
    deadline comes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from orderbench.solvers.kit.anytime import AnytimeReporter
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.propagation.common import MeetingArrays, Sequence
from orderbench.solvers.propagation.layered import best_informers, repair_order
from orderbench.solvers.propagation.local_search import (
    LayeredClock,
    SearchSettings,
    iterated_local_search,
)


def restore(arrays: MeetingArrays, order: np.ndarray, clock: LayeredClock | None = None) -> Sequence:
    """The cheapest valid meeting sequence for ``order`` (postponing unreachable informees).

    ``clock`` (optional) times the layered pass for the caller's later predictions.
    """
    repaired = repair_order(arrays, np.asarray(order, dtype=np.int64))
    seq = (best_informers(arrays, repaired) if clock is None
           else clock.best_informers(arrays, repaired))
    assert seq is not None  # a repaired order always has informers
    return seq


def polish(arrays: MeetingArrays, start: Sequence, deadline: Deadline, rng: np.random.Generator,
           stall_rounds: int, reporter: AnytimeReporter | None = None,
           stats: dict | None = None,
           candidate_informers: tuple[np.ndarray, np.ndarray] | None = None,
           clock: LayeredClock | None = None, restart_from: Sequence | None = None,
           restarts: int | None = 0) -> tuple[Sequence, int]:
    """Iterated local search from ``start``; returns the best sequence and the rounds run.

    ``candidate_informers``, ``clock`` and ``restart_from`` are passed on to
    :func:`~.local_search.iterated_local_search`; ``restarts`` is its number of further
    trials after a stall (None: until the deadline or a stopping rule).
    """
    stats = {} if stats is None else stats
    reporter = reporter if reporter is not None else AnytimeReporter(None, Sequence.to_solution)
    settings = SearchSettings(stall_rounds=int(stall_rounds), restarts=restarts)
    best = iterated_local_search(arrays, start, deadline, rng, settings, reporter, stats,
                                 candidate_informers, clock, restart_from)
    return best, int(stats["rounds"])


def polish_trials(arrays: MeetingArrays, first: Sequence, deadline: Deadline,
                  rng: np.random.Generator, stall_rounds: int,
                  next_start: Callable[[], Sequence],
                  reporter: AnytimeReporter | None = None, stats: dict | None = None,
                  candidate_informers: tuple[np.ndarray, np.ndarray] | None = None,
                  clock: LayeredClock | None = None) -> tuple[Sequence, int]:
    """Polish trials until the deadline or a stopping rule: the first from ``first``, each
    further one from ``next_start()``; returns the best sequence and the rounds run.

    ``stats`` gets ``restarts`` (trials after the first) and ``stopped_by`` of the last.
    """
    stats = {} if stats is None else stats
    reporter = reporter if reporter is not None else AnytimeReporter(None, Sequence.to_solution)
    best, start, trials = first, first, 0
    while True:
        trial_stats: dict = {"rounds": stats.get("rounds", 0)}
        trial, rounds = polish(arrays, start, deadline, rng, stall_rounds, reporter, trial_stats,
                               candidate_informers, clock, restart_from=start, restarts=0)
        stats["rounds"] = rounds
        stats["stopped_by"] = trial_stats["stopped_by"]
        if trial.cost < best.cost:
            best = trial
        if trial_stats["stopped_by"] != "stall" or deadline.expired():
            break
        trials += 1
        start = next_start()
    stats["restarts"] = trials
    return best, int(stats["rounds"])
