"""Run one solver on one problem and turn its answer into a verified :class:`SolveRecord`.

This is the single place where a solver's claim meets the verifier: the record's cost is
always the verifier's, a solution that breaks a rule becomes status ``invalid``, and a
claim of infeasibility on a feasible instance is ``invalid`` too.
"""

from __future__ import annotations

import json
import logging
import math
import time
import traceback
from typing import Any

import numpy as np

from orderbench.instance import Instance
from orderbench.problems import ProblemKind, make_problem
from orderbench.progress import Progress, Trace
from orderbench.registry import find_solver_class, solver_name
from orderbench.solution import Solution, SolveRecord, SolverResult, Status
from orderbench.solver_api import accepts_progress, reports_progress, warm_up_once
from orderbench.stopping import StoppingRules
from orderbench.verify import verify

log = logging.getLogger(__name__)

#: A claimed bound may exceed the verified cost by this relative amount before the record
#: is flagged (solvers with integer-scaled costs or MILP tolerances round a little).
BOUND_TOLERANCE_REL = 1e-6
#: A bound this far below 0 is refused (a MILP's -1e-9 is rounding, -1 is a bug).
NEGATIVE_BOUND_TOLERANCE = 1e-9
#: A result is flagged ``over_time_limit`` past ``limit * (1 + REL) + S`` seconds.
OVER_LIMIT_TOLERANCE_REL = 0.10
OVER_LIMIT_TOLERANCE_S = 0.5
#: Messages longer than this are cut (a plug-in's 20 MB message must not fill the store).
MAX_MESSAGE_CHARS = 4000
#: Stats whose JSON is longer than this are replaced by a note.
MAX_STATS_BYTES = 256 * 1024
#: A trace's last incumbent may differ from the verified cost by this relative amount
#: (solvers compute costs in their own arithmetic; integer-scaled ones round).
TRACE_TOLERANCE_REL = 1e-6


def record_from_result(
    instance: Instance,
    problem: str | ProblemKind,
    solver_name: str,
    result: SolverResult,
    *,
    runtime_s: float,
    seed: int,
    time_limit_s: float | None,
    options: dict[str, Any] | None = None,
    trace: Trace | None = None,
) -> SolveRecord:
    """Verify a solver's result and build the docs/spec.md §5 record: the one way a record with a
    solution is made.

    ``solver_name`` is the name the record is stored under (the registered name, which
    for a plug-in may differ from its class's ``name``).  ``trace`` is the solve's
    anytime trace (docs/spec.md §10.2), stored thinned; its last incumbent is checked
    against the verified cost and a mismatch is flagged in the stats and the message.
    """
    kind = str(ProblemKind(problem))
    status = Status(result.status)
    cost = None
    meetings = None
    message = cap_message(result.message)  # before the gate appends its own notes
    bound = result.bound
    if bound is not None and not math.isfinite(bound):
        # NaN says nothing and +-inf cannot be stored as JSON; +inf beside a solution is
        # a claim above every cost, and is judged as such below.
        if bound > 0 and status.has_solution:
            message = f"claimed bound {bound!r} exceeds every cost"
            status = Status.INVALID
        bound = None
    canonical = _canonical_solution(result.solution) if status.has_solution else None
    if status.has_solution and not isinstance(result.solution, Solution):
        status = Status.INVALID
        message = (f"the result's solution is a {type(result.solution).__name__}, not an "
                   "orderbench.solution.Solution")
    elif isinstance(canonical, str):
        status, message = Status.INVALID, f"the result's solution is malformed: {canonical}"
    elif canonical is not None:
        # The meetings are read once into a plain Solution, and that one object is both
        # verified and stored: a subclass cannot show the verifier one order and the
        # record another.
        meetings = canonical.to_list()
        verdict = verify(instance, kind, canonical)
        if verdict.ok:
            cost = verdict.cost
        else:
            status, message = Status.INVALID, f"verifier: {verdict.violation}"
    elif status is Status.INFEASIBLE:
        prob = make_problem(instance, kind)
        if prob.is_feasible():
            status, message = Status.INVALID, "solver claims infeasible, but the instance is feasible"
    if cost is not None and bound is not None and bound > cost * (1 + BOUND_TOLERANCE_REL) + 1e-12:
        status = Status.INVALID
        message = f"claimed bound {bound!r} exceeds the verified cost {cost!r}"
    if bound is not None and bound < -NEGATIVE_BOUND_TOLERANCE:
        # Every cost is a length, so a negative "lower bound" is no claim a correct solver
        # makes: storing it would pass a bug off as a weak bound.
        status = Status.INVALID
        message = f"claimed bound {bound!r} is negative (costs are lengths, never below 0)"
    if status is Status.OPTIMAL and bound is None and cost is not None:
        bound = cost
    stats = _capped_stats(_json_safe(dict(result.stats)))
    if "stats_dropped" in stats:
        note = f"the solver's stats were dropped: {stats['stats_dropped']}"
        message = f"{message}; {note}" if message else note
    trace_rows = None
    if trace is not None:
        trace_rows = trace.thinned().to_list()
        mismatch = trace_mismatch(trace, cost)
        if mismatch:
            stats["trace_mismatch"] = True
            message = f"{message}; {mismatch}" if message else mismatch
    if over_time_limit(runtime_s, time_limit_s):
        stats["over_time_limit"] = True
        note = (f"returned after {float(runtime_s):.3g} s, over its {float(time_limit_s):g} s "
                "time limit")
        message = f"{message}; {note}" if message else note
    return SolveRecord(
        instance=instance.name, problem=kind, solver=solver_name, status=status,
        cost=cost, bound=bound, meetings=meetings, runtime_s=float(runtime_s), seed=int(seed),
        time_limit_s=time_limit_s, message=cap_message(message), stats=stats,
        options=dict(options or {}), trace=trace_rows,
    )


def keep_incumbent(record: SolveRecord, instance: Instance, meetings: Any, time_s: float,
                   trace_rows: list[list[Any]] | None) -> SolveRecord:
    """A ``timeout`` record of a killed solve with the solve's last reported incumbent kept
    (docs/spec.md §10.2), if the verifier accepts it; else the record says why not.

    The incumbent goes through the verifier like any solution, so a killed solve can never
    store an unverified cost.
    """
    def noted(note: str) -> SolveRecord:
        record.message = f"{record.message}; {note}" if record.message else note
        return record

    try:
        solution = Solution.from_pairs(meetings)
        verdict = verify(instance, record.problem, solution)
    except Exception as exc:  # noqa: BLE001 - a broken incumbent must not lose the record
        return noted(f"its last incumbent could not be verified ({type(exc).__name__}: {exc})")
    if not verdict.ok:
        return noted(f"its last incumbent was not kept: verifier: {verdict.violation}")
    record.cost, record.meetings = verdict.cost, solution.to_list()
    record.trace = None if trace_rows is None else [list(r) for r in trace_rows]
    record.stats = {**record.stats, "kept_incumbent_time_s": float(time_s)}
    return noted(f"its last incumbent (reported at {time_s:.3g} s) was verified and kept")


def trace_mismatch(trace: Trace, verified_cost: float | None) -> str:
    """Why a trace's last incumbent disagrees with the verified cost ('' if it agrees).

    A trace without incumbents agrees with anything (the solver reported only bounds, or
    nothing); a verified cost without a trace point, or a final incumbent that differs
    from it by more than :data:`TRACE_TOLERANCE_REL`, does not.
    """
    incumbents = trace.incumbents
    if not incumbents or verified_cost is None:
        return ""
    last = incumbents[-1].value
    if abs(last - verified_cost) <= TRACE_TOLERANCE_REL * max(1.0, abs(verified_cost)):
        return ""
    return (f"trace mismatch: the last reported incumbent costs {last!r}, the verified "
            f"solution {verified_cost!r}")


def over_time_limit(runtime_s: float, time_limit_s: float | None) -> bool:
    """Did a solve return later than its limit allows (:data:`OVER_LIMIT_TOLERANCE_REL` and
    :data:`OVER_LIMIT_TOLERANCE_S` of slack for start-up and the answer's hand-over)?"""
    if time_limit_s is None:
        return False
    allowed = float(time_limit_s) * (1 + OVER_LIMIT_TOLERANCE_REL) + OVER_LIMIT_TOLERANCE_S
    return float(runtime_s) > allowed


def _capped_stats(stats: dict[str, Any]) -> dict[str, Any]:
    """The stats, or a note in their place when their JSON is over :data:`MAX_STATS_BYTES`
    (every record is a row of the store; 20 MB of stats per job fill it)."""
    try:
        size = len(json.dumps(stats, default=str))
    except (TypeError, ValueError, RecursionError):
        return {"stats_dropped": "not serialisable as JSON"}
    if size <= MAX_STATS_BYTES:
        return stats
    return {"stats_dropped": f"{size} bytes of JSON, over the {MAX_STATS_BYTES}-byte cap"}


def cap_message(message: str, limit_chars: int | None = None) -> str:
    """A message cut to ``limit_chars`` (default :data:`MAX_MESSAGE_CHARS`), saying so."""
    limit = MAX_MESSAGE_CHARS if limit_chars is None else limit_chars
    if not isinstance(message, str):
        message = str(message)
    if len(message) <= limit:
        return message
    return f"{message[:limit]}... [message cut: {len(message)} characters in all]"


def _canonical_solution(solution: Any) -> Solution | str | None:
    """A plain :class:`Solution` with the solver's meetings read once, or why it cannot be."""
    if not isinstance(solution, Solution):
        return None
    try:
        return Solution(tuple(tuple(m) for m in solution.meetings))
    except (TypeError, ValueError) as exc:
        return str(exc)


def _json_safe(value: Any) -> Any:
    """Stats as plain JSON: numpy scalars and arrays unwrapped, inf and NaN as strings.

    Solvers commonly report ``inf`` (no upper bound yet); strict JSON has no such number,
    and ``solve --json`` must print valid JSON whatever a plug-in puts in its stats.
    """
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def _private_copy(instance: Instance) -> Instance:
    """An equal instance with its own arrays (and its own copy of computed meeting points)."""
    copy = Instance(instance.positions, instance.orientations, name=instance.name,
                    meta=instance.meta, reference=instance.reference)
    cached = instance.__dict__.get("_pairs")
    if cached is not None:  # reuse the O(n^2) meeting points, copied, rather than recompute
        points, can_meet = (np.array(a, copy=True) for a in cached)
        points.setflags(write=False)
        can_meet.setflags(write=False)
        copy.__dict__["_pairs"] = (points, can_meet)
    return copy


def _same_instance(pristine: Instance, given: Instance) -> bool:
    """The copy a solver had still equals the pristine instance (bit for bit)."""
    if not (np.array_equal(pristine.positions, given.positions)
            and np.array_equal(pristine.orientations, given.orientations)):
        return False
    cached = given.__dict__.get("_pairs")
    if cached is None:
        return True
    points, can_meet = cached
    return (np.array_equal(points, pristine.meeting_points, equal_nan=True)
            and np.array_equal(can_meet, pristine.can_meet))


def solve(
    instance: Instance,
    problem: str | ProblemKind,
    solver: str | Any,
    *,
    time_limit_s: float = 60.0,
    seed: int = 0,
    options: dict[str, Any] | None = None,
    name: str | None = None,
    stopping: StoppingRules | None = None,
    progress: Progress | None = None,
) -> SolveRecord:
    """Solve ``instance`` for ``problem`` with ``solver`` (a name or a solver object).

    Parameters
    ----------
    solver : str or solver
        A registered name or ``path/to/file.py:Class`` spec (built with ``options``), or
        a solver object.
    name : str, optional
        The solver name to record.  By default: the registered name when ``solver`` is a
        name, else the object's ``name`` attribute (or its class name).
    stopping : StoppingRules, optional
        Stopping rules beyond the time limit (docs/spec.md §10.3), for solvers that report
        progress.
    progress : Progress, optional
        The recorder to pass (the harness's worker gives one that forwards incumbents to
        its parent); by default a new one with ``stopping``.  Its trace is stored with the
        record when the solver takes ``progress``; otherwise the record has no trace.

    Exceptions raised by the solver become status ``error`` with the exception text; the
    time is wall-clock time of the solver's ``solve`` call.
    """
    kind = str(ProblemKind(problem))
    if isinstance(solver, str):
        entry, cls = find_solver_class(solver, kind)
        name = name or solver_name(entry, cls)
        solver = cls(**(options or {}))
    name = name or getattr(solver, "name", type(solver).__name__)
    params = solver.get_params() if hasattr(solver, "get_params") else {}
    # The solver works on a copy: the verifier (and the harness's instance cache) keep a
    # pristine instance whatever the solver writes into its arrays.
    given = _private_copy(instance)
    prob = make_problem(given, kind)

    def failed(status: Status, message: str, runtime_s: float) -> SolveRecord:
        return SolveRecord.failed(instance=instance.name, problem=kind, solver=name,
                                  status=status, message=message, runtime_s=runtime_s,
                                  seed=seed, time_limit_s=time_limit_s, options=params)

    reports = reports_progress(solver)
    if progress is None:
        progress = Progress(stopping=stopping)
    elif stopping is not None:
        progress.stopping = stopping
    try:
        # Kernels the solver compiles on first use are compiled here, outside the timed
        # region (a no-op after the first call per class in this process).
        warm_up_once(type(solver))
    except Exception as exc:  # noqa: BLE001 - a broken warm-up is the solver's error
        log.debug("warm-up of %s raised:\n%s", name, traceback.format_exc())
        return failed(Status.ERROR, f"warm-up failed: {type(exc).__name__}: {exc}", 0.0)
    start = time.perf_counter()
    if not len(progress.trace()):
        progress.start_clock()  # trace times count from here, not from before the warm-up
    try:
        # A BaseSolver takes progress in solve() even when its _solve does not report.
        if accepts_progress(getattr(solver, "solve", None)):
            result = solver.solve(prob, time_limit_s=time_limit_s, seed=seed, progress=progress)
        else:
            result = solver.solve(prob, time_limit_s=time_limit_s, seed=seed)
    except Exception as exc:  # noqa: BLE001 - the record says what went wrong; the caller goes on
        runtime = time.perf_counter() - start
        log.debug("solver %s raised:\n%s", name, traceback.format_exc())
        return failed(Status.ERROR, f"{type(exc).__name__}: {exc}", runtime)
    runtime = time.perf_counter() - start
    if not isinstance(result, SolverResult):
        return failed(Status.INVALID, f"solve() returned {type(result).__name__}, not a "
                      "SolverResult", runtime)
    if not _same_instance(instance, given):
        return failed(Status.INVALID, "the solver modified its input instance (positions, "
                      "orientations or meeting points)", runtime)
    try:
        if reports and progress.stop_reason is not None and isinstance(result.stats, dict):
            result.stats.setdefault("stop_reason", progress.stop_reason.value)
        return record_from_result(instance, kind, name, result, runtime_s=runtime, seed=seed,
                                  time_limit_s=time_limit_s, options=params,
                                  trace=progress.trace() if reports else None)
    except Exception as exc:  # noqa: BLE001 - a result too broken to record is the solver's fault
        log.debug("recording the result of %s failed:\n%s", name, traceback.format_exc())
        return failed(Status.INVALID, "the solver's result cannot be recorded: "
                      f"{type(exc).__name__}: {exc}", runtime)
