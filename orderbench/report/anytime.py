"""Anytime measures of solver traces: primal gap and integral, time to target, runtime ECDFs.

Definitions (the conventions of MIP benchmarking and of COCO / IOHprofiler):

- **primal gap** of a cost ``c`` against the reference ``r`` (Berthold, *Measuring the
  impact of primal heuristics*, 2013): ``0`` if ``c = r = 0``; ``1`` without an incumbent or
  if ``c * r < 0``; else ``|c - r| / max(|c|, |r|)``, in [0, 1].
- **primal integral** of a trace over a time limit ``T``: the integral over ``[0, T]`` of
  the primal gap of the incumbent held at each moment (a step function), divided by ``T``,
  so it lies in [0, 1]: 0 is the optimum at once, 1 is nothing until the end.
- **time to target** for a relative tolerance ``eps``: the first time the incumbent is at
  most ``r (1 + eps)`` (None if never, within the trace).
- **runtime ECDF** (COCO): over all (instance, target) pairs, the fraction reached by time
  ``t``, on a log time axis; one curve per solver.
- **time-to-target plot** (Aiex, Resende and Ribeiro): for one instance and target, the
  sorted times to target over repeated runs (seeds) against the empirical probability
  ``(i - 1/2) / runs``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from orderbench.progress import Trace, TracePoint

#: The targets the report uses: within 0.1 %, 1 % and 5 % of the reference.
TARGETS_REL = (0.001, 0.01, 0.05)


def primal_gap(cost: float | None, reference: float) -> float:
    """Berthold's primal gap in [0, 1] (1 without a cost)."""
    if cost is None or not math.isfinite(cost):
        return 1.0
    if cost == 0.0 and reference == 0.0:
        return 0.0
    if cost * reference < 0:
        return 1.0
    return min(1.0, abs(cost - reference) / max(abs(cost), abs(reference)))


def primal_integral(incumbents: Sequence[TracePoint], reference: float, time_limit_s: float) -> float:
    """The primal integral over ``[0, time_limit_s]``, divided by ``time_limit_s``.

    ``incumbents`` in time order (a :class:`~orderbench.progress.Trace`'s incumbents);
    points after the limit are ignored.
    """
    if not (time_limit_s > 0):
        raise ValueError(f"time_limit_s must be positive, got {time_limit_s}")
    area, t_prev, gap_prev = 0.0, 0.0, 1.0
    for p in incumbents:
        t = min(max(p.time_s, 0.0), time_limit_s)
        area += gap_prev * (t - t_prev)
        t_prev, gap_prev = t, primal_gap(p.value, reference)
        if t >= time_limit_s:
            break
    area += gap_prev * (time_limit_s - t_prev)
    return area / time_limit_s


def time_to_target(incumbents: Iterable[TracePoint], reference: float, rel_tol: float) -> float | None:
    """First time the incumbent is within ``rel_tol`` of ``reference`` (None if never)."""
    target = reference + rel_tol * abs(reference)
    for p in incumbents:
        if p.value <= target:
            return p.time_s
    return None


@dataclass(frozen=True)
class TargetRun:
    """One (job, target) pair for the ECDF: the time it was reached (None: not reached)."""

    solver: str
    instance: str
    target_rel: float
    time_s: float | None


def target_runs(solver: str, instance: str, trace: Trace, reference: float,
                targets: Sequence[float] = TARGETS_REL) -> list[TargetRun]:
    """The (instance, target) pairs of one job."""
    inc = trace.incumbents
    return [TargetRun(solver, instance, eps, time_to_target(inc, reference, eps)) for eps in targets]


def runtime_ecdf(runs: Sequence[TargetRun], times_s: np.ndarray) -> dict[str, np.ndarray]:
    """Per solver, the fraction of its (instance, target) pairs reached by each time."""
    out: dict[str, np.ndarray] = {}
    for solver in sorted({r.solver for r in runs}):
        mine = [r for r in runs if r.solver == solver]
        reached = np.array([r.time_s for r in mine if r.time_s is not None], dtype=float)
        out[solver] = np.array([(reached <= t).sum() / len(mine) for t in times_s])
    return out


def time_to_target_points(times_s: Sequence[float | None]) -> tuple[np.ndarray, np.ndarray]:
    """Aiex-Resende-Ribeiro points: sorted times of the runs that reached the target and
    their empirical probabilities ``(i - 1/2) / runs`` (runs that did not reach it count
    in the denominator only)."""
    reached = np.sort(np.array([t for t in times_s if t is not None], dtype=float))
    runs = len(times_s)
    probs = (np.arange(1, reached.size + 1) - 0.5) / runs if runs else np.array([])
    return reached, probs


def gap_at(incumbents: Sequence[TracePoint], reference: float, times_s: np.ndarray) -> np.ndarray:
    """The primal gap of the incumbent held at each time (1 before the first)."""
    t = np.array([p.time_s for p in incumbents], dtype=float)
    gaps = np.array([primal_gap(p.value, reference) for p in incumbents], dtype=float)
    idx = np.searchsorted(t, times_s, side="right") - 1
    return np.where(idx >= 0, gaps[np.clip(idx, 0, None)] if gaps.size else 1.0, 1.0)


def gap_quartiles(traces: Sequence[tuple[Trace, float]], times_s: np.ndarray) -> np.ndarray:
    """Median and quartiles of the primal gap over jobs at each time: shape (3, len(times)).

    ``traces`` pairs each job's trace with its reference value.
    """
    if not traces:
        return np.full((3, len(times_s)), np.nan)
    gaps = np.array([gap_at(tr.incumbents, ref, times_s) for tr, ref in traces])
    return np.quantile(gaps, [0.25, 0.5, 0.75], axis=0)
