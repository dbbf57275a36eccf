"""Anytime progress: the incumbents and bounds a solver reports while it runs.

A solver that accepts a ``progress`` keyword in ``solve`` (optional: plug-ins without it
keep working and are recorded as having no trace) calls

- ``progress.incumbent(solution, cost)`` for each new best solution, with its cost as the
  solver sees it (the verifier recomputes the final one), and
- ``progress.bound(value)`` for each improved lower bound (exact solvers), and
- ``progress.should_stop(iterations)`` once per iteration of its search (anytime
  heuristics): it counts the iterations and answers whether a stopping rule of
  :mod:`orderbench.stopping` has fired (the time limit stays the solver's own deadline),

each stamped with the time since the solve began.  Only improvements are kept (a lower
cost, a higher bound), so a trace is monotone by construction; :meth:`Trace.thinned` bounds
its size for the store while keeping its first and last points (the primal integral and the
final value are unchanged by more than the thinning's time resolution).

The recorder holds the best solution so far: when the harness's watchdog must kill a solve
that ignored its time limit, the last reported incumbent is what is verified and kept.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from orderbench.solution import Solution
from orderbench.stopping import StoppingRules, StopReason

#: Points a stored trace keeps at most (per kind).
MAX_TRACE_POINTS = 200


class TraceKind(StrEnum):
    """What a trace point records."""

    INCUMBENT = "incumbent"
    BOUND = "bound"


@dataclass(frozen=True)
class TracePoint:
    """``value`` (a cost or a bound) reached ``time_s`` seconds after the solve began."""

    time_s: float
    kind: TraceKind
    value: float


@dataclass(frozen=True)
class Trace:
    """A solve's improvements in time order (incumbents non-increasing, bounds non-decreasing)."""

    points: tuple[TracePoint, ...] = ()

    def of(self, kind: TraceKind) -> tuple[TracePoint, ...]:
        return tuple(p for p in self.points if p.kind is kind)

    @property
    def incumbents(self) -> tuple[TracePoint, ...]:
        return self.of(TraceKind.INCUMBENT)

    @property
    def bounds(self) -> tuple[TracePoint, ...]:
        return self.of(TraceKind.BOUND)

    def __len__(self) -> int:
        return len(self.points)

    def thinned(self, max_points: int = MAX_TRACE_POINTS) -> Trace:
        """At most ``max_points`` points per kind: the first, the last, and in between the
        last point of each of ``max_points - 2`` log-spaced time buckets (so early, dense
        improvements are kept at a finer resolution than late ones)."""
        if max_points < 2:
            raise ValueError(f"max_points must be at least 2, got {max_points}")
        kept: list[TracePoint] = []
        for kind in TraceKind:
            pts = self.of(kind)
            if len(pts) <= max_points:
                kept += pts
                continue
            t0, t1 = max(pts[0].time_s, 1e-6), max(pts[-1].time_s, 1e-6)
            buckets = max_points - 2
            chosen: dict[int, TracePoint] = {}
            for p in pts[1:-1]:
                frac = 0.0 if t1 <= t0 else math.log(max(p.time_s, t0) / t0) / math.log(t1 / t0)
                chosen[min(buckets - 1, int(frac * buckets))] = p
            kept += [pts[0], *(chosen[k] for k in sorted(chosen)), pts[-1]]
        return Trace(tuple(sorted(kept, key=lambda p: (p.time_s, p.kind.value))))

    def to_list(self) -> list[list[Any]]:
        """JSON form: ``[[time_s, kind, value], ...]``."""
        return [[p.time_s, p.kind.value, p.value] for p in self.points]

    @classmethod
    def from_list(cls, rows: Any) -> Trace:
        """Read the JSON form (raises ValueError naming the bad row)."""
        if not isinstance(rows, list):
            raise ValueError("a trace must be a list of [time_s, kind, value] rows")
        points = []
        for k, row in enumerate(rows):
            try:
                t, kind, value = row
                points.append(TracePoint(float(t), TraceKind(kind), float(value)))
            except (TypeError, ValueError):
                raise ValueError(f"trace row {k} is {row!r}, not [time_s, kind, value]") from None
        return cls(tuple(points))


class Progress:
    """What a solver reports to; the solve gate creates one per solve.

    Parameters
    ----------
    clock : callable, optional
        Seconds on a monotonic clock (tests pass a fake one).
    on_incumbent : callable, optional
        Called with ``(time_s, solution, cost)`` for each new incumbent (the harness's
        worker forwards the incumbent to the watchdog with it).
    stopping : StoppingRules, optional
        The rules :meth:`should_stop` checks (default: none, the time limit only).
    """

    def __init__(self, clock: Callable[[], float] = time.perf_counter,
                 on_incumbent: Callable[[float, Solution, float], None] | None = None,
                 stopping: StoppingRules | None = None) -> None:
        self._clock = clock
        self._start = clock()
        self._on_incumbent = on_incumbent
        self._points: list[TracePoint] = []
        self._trace_best: dict[TraceKind, float] = {}
        self.stopping = stopping or StoppingRules()
        self.best_cost: float = math.inf
        self.best_bound: float = -math.inf
        self.best_solution: Solution | None = None
        self.iterations = 0
        self._iterations_at_best = 0
        self._time_at_best = 0.0
        #: Set by the first :meth:`should_stop` that answered True (or :meth:`stop`).
        self.stop_reason: StopReason | None = None

    def elapsed_s(self) -> float:
        return self._clock() - self._start

    def start_clock(self) -> None:
        """Count trace times from now: the solve gate calls it when the timed solve starts,
        after the untimed warm-up (whose compilation is no part of the solve's time)."""
        if self._points:
            raise RuntimeError("the clock of a progress that already has trace points cannot restart")
        self._start = self._clock()

    def incumbent(self, solution: Solution, cost: float) -> bool:
        """Report a solution; kept (True) only if strictly cheaper than the best so far."""
        cost = float(cost)
        if not math.isfinite(cost) or cost >= self.best_cost:
            return False
        if not isinstance(solution, Solution):
            raise TypeError(f"progress.incumbent takes a Solution, got {type(solution).__name__}")
        t = self.elapsed_s()
        self.best_cost, self.best_solution = cost, solution
        self._iterations_at_best, self._time_at_best = self.iterations, t
        self._append(TracePoint(t, TraceKind.INCUMBENT, cost))
        if self._on_incumbent is not None:
            self._on_incumbent(t, solution, cost)
        return True

    def replay(self, time_s: float, kind: TraceKind, value: float) -> bool:
        """Add a point known only from a solver's log (a MIP's incumbents and bounds, read
        after its run), at its own time since the solve began: it goes into the trace (if
        it improves on the trace) but is no incumbent to keep, and bounds are only what the
        log proves (the caller rounds them down)."""
        value, kind = float(value), TraceKind(kind)
        if not math.isfinite(value):
            return False
        last_time = self._points[-1].time_s if self._points else 0.0
        return self._append(TracePoint(max(float(time_s), last_time), kind, value))

    def _append(self, point: TracePoint) -> bool:
        """Append a point if it improves on the trace's last one of its kind (so traces are
        monotone even when replayed log values, rounded, interleave with exact ones)."""
        last = self._trace_best.get(point.kind)
        if last is not None and (point.value >= last if point.kind is TraceKind.INCUMBENT
                                 else point.value <= last):
            return False
        self._trace_best[point.kind] = point.value
        self._points.append(point)
        return True

    def bound(self, value: float) -> bool:
        """Report a proven lower bound; kept (True) only if strictly higher than the best."""
        value = float(value)
        if not math.isfinite(value) or value <= self.best_bound:
            return False
        self.best_bound = value
        self._append(TracePoint(self.elapsed_s(), TraceKind.BOUND, value))
        return True

    def should_stop(self, iterations: int = 1) -> bool:
        """Count ``iterations`` more iterations of the search and say whether a stopping
        rule has fired (then :attr:`stop_reason` says which; it stays set)."""
        self.iterations += int(iterations)
        if self.stop_reason is not None:
            return True
        if self.stopping.is_time_limit_only:
            return False
        reason = self.stopping.reason_to_stop(
            best_cost=self.best_cost,
            iterations_since_improvement=self.iterations - self._iterations_at_best,
            seconds_since_improvement=self.elapsed_s() - self._time_at_best)
        if reason is not None:
            self.stop_reason = reason
        return reason is not None

    def stop(self, reason: StopReason) -> None:
        """Record that the solver ended its search for ``reason`` (e.g. exhausted)."""
        if self.stop_reason is None:
            self.stop_reason = StopReason(reason)

    def trace(self) -> Trace:
        return Trace(tuple(self._points))
