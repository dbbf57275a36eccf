"""What the checks share: failure signals, one verified solve, and value comparison."""

from __future__ import annotations

import math
import time
import traceback
from dataclasses import dataclass
from typing import Any

import numpy as np

from orderbench.instance import Instance
from orderbench.problems import Problem, ProblemKind, make_problem
from orderbench.solution import Solution, SolveRecord, SolverResult, Status
from orderbench.solve import record_from_result

#: At most this many individual failures are spelled out in one check's reason.
MAX_REASONS = 3


class CheckFailed(AssertionError):
    """A check found a breach of the contract; the message is the reason shown to users."""


class CheckSkipped(Exception):
    """A check does not apply to this solver (tags, missing optional dependency)."""


@dataclass(frozen=True)
class Run:
    """One verified solve: the solver's result and the harness's record of it."""

    instance: Instance
    kind: ProblemKind
    result: SolverResult
    record: SolveRecord
    elapsed_s: float
    time_limit_s: float

    @property
    def where(self) -> str:
        return where(self.instance, self.kind)

    @property
    def status(self) -> Status:
        return self.record.status

    @property
    def meetings(self) -> tuple[tuple[int, int], ...] | None:
        sol = self.result.solution
        return None if sol is None else sol.meetings

    def describe(self) -> str:
        """Status, and the cost or the reason there is none."""
        text = self.record.status.value
        if self.record.cost is not None:
            text += f", cost {self.record.cost:.12g}"
        if self.record.message:
            text += f" ({self.record.message})"
        return text


def where(instance: Instance, kind: ProblemKind | str) -> str:
    return f"{instance.name} ({kind})"


def describe_exception(exc: BaseException) -> str:
    """``Type: message (at file:line in function)``, naming the innermost frame."""
    frames = traceback.extract_tb(exc.__traceback__)
    at = f" (at {frames[-1].filename}:{frames[-1].lineno} in {frames[-1].name})" if frames else ""
    return f"{type(exc).__name__}: {exc}{at}"


def solve_problem(solver: Any, problem: Problem, *, time_limit_s: float, seed: int = 0) -> Run:
    """Call ``solver.solve`` on ``problem`` and verify the answer.

    Raises
    ------
    CheckFailed
        The solver raised, or returned something other than a :class:`SolverResult`
        carrying a :class:`Solution`.
    """
    instance, kind = problem.instance, ProblemKind(problem.kind)
    start = time.perf_counter()
    try:
        result = solver.solve(problem, time_limit_s=time_limit_s, seed=seed)
    except Exception as exc:
        raise CheckFailed(f"{where(instance, kind)}: solve() raised "
                          f"{describe_exception(exc)}") from exc
    elapsed = time.perf_counter() - start
    if not isinstance(result, SolverResult):
        raise CheckFailed(f"{where(instance, kind)}: solve() returned "
                          f"{type(result).__name__}, not a SolverResult")
    if result.solution is not None and not isinstance(result.solution, Solution):
        raise CheckFailed(f"{where(instance, kind)}: result.solution is a "
                          f"{type(result.solution).__name__}, not a Solution")
    record = record_from_result(instance, kind, str(getattr(solver, "name", "?")), result,
                                runtime_s=elapsed, seed=seed, time_limit_s=time_limit_s)
    return Run(instance, kind, result, record, elapsed, time_limit_s)


def solve_instance(solver: Any, instance: Instance, kind: ProblemKind, *, time_limit_s: float,
                   seed: int = 0) -> Run:
    """:func:`solve_problem` on a fresh problem object of ``kind``."""
    return solve_problem(solver, make_problem(instance, kind), time_limit_s=time_limit_s,
                         seed=seed)


def has_verified_solution(run: Run) -> bool:
    return run.record.status.has_solution


class Findings:
    """Collects the problems one check finds, so its reason lists all of them."""

    def __init__(self) -> None:
        self.items: list[str] = []

    def add(self, text: str) -> None:
        self.items.append(text)

    def __bool__(self) -> bool:
        return bool(self.items)

    def raise_if_any(self) -> None:
        if not self.items:
            return
        shown = "; ".join(self.items[:MAX_REASONS])
        more = len(self.items) - MAX_REASONS
        raise CheckFailed(shown + (f"; and {more} more" if more > 0 else ""))


def close(a: float, b: float, rtol: float) -> bool:
    """``a`` equals ``b`` up to ``rtol`` relative (and 1e-12 absolute, for costs near 0)."""
    return abs(a - b) <= rtol * max(abs(a), abs(b)) + 1e-12


def values_equal(a: Any, b: Any) -> bool:
    """Equality of option values as :func:`~orderbench.solver_api.clone` preserves them.

    Arrays compare by content, containers elementwise, NaN equals NaN, and objects with
    ``get_params`` (nested solvers) by class and options, since a clone deep-copies them.
    """
    if a is b:
        return True
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)
                and a.shape == b.shape and a.dtype == b.dtype and bool(np.array_equal(a, b)))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(values_equal(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and type(a) is type(b):
        return len(a) == len(b) and all(values_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if hasattr(a, "get_params") and not isinstance(a, type):
        return type(a) is type(b) and values_equal(a.get_params(), b.get_params())
    try:
        return bool(a == b)
    except Exception:  # noqa: BLE001 - an odd __eq__ falls back to the printed value
        return repr(a) == repr(b)


def params_difference(before: dict[str, Any], after: dict[str, Any]) -> list[str]:
    """``name: before -> after`` for every option that differs."""
    out = []
    for key in sorted(set(before) | set(after)):
        if key not in after:
            out.append(f"{key} disappeared")
        elif key not in before:
            out.append(f"{key} appeared (= {after[key]!r})")
        elif not values_equal(before[key], after[key]):
            out.append(f"{key}: {before[key]!r} -> {after[key]!r}")
    return out
