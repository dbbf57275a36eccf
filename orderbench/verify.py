"""The independent verifier: every reported cost comes from here.

It uses nothing of any solver: it recomputes each meeting point from the instance
(:mod:`orderbench.geometry`) and the polyline length in float64 with compensated summation.
On a violation it names the rule and the step (1-based, as in docs/spec.md §3).

Rules are checked in this order, and the first broken one is reported:

1. ``malformed`` (the whole list is parsed first: a pair of two integers per step);
2. ``wrong-length`` when there are more than n - 1 meetings (such a list cannot be valid
   whatever it holds; a shorter list is judged step by step and ends in ``agent-missing``);
3. step by step, k = 1, 2, ...: ``index-out-of-range``, ``self-meeting``,
   ``informer-not-agent-0`` (no-propagation only), ``cannot-meet``,
   ``informer-not-informed``, ``duplicate-informee``;
4. ``agent-missing`` for the agents never informed (the list was too short).

Facts about the pair itself (indices, geometry) come before facts about the order, so a
step that names two parallel agents is reported as ``cannot-meet`` wherever it stands.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from orderbench.errors import OrderbenchError
from orderbench.instance import Instance
from orderbench.problems import Problem, ProblemKind
from orderbench.solution import Solution

#: The rules a solution can break, by name.
RULES = {
    "malformed": "meetings must be a list of [informer, informee] integer pairs",
    "wrong-length": "a solution has exactly n - 1 meetings",
    "index-out-of-range": "agents are numbered 0..n-1",
    "self-meeting": "informer and informee are different agents",
    "informer-not-agent-0": "without propagation only agent 0 informs",
    "cannot-meet": "the two agents must be able to meet (different orientations)",
    "informer-not-informed": "the informer must be informed before the step",
    "duplicate-informee": "every agent 1..n-1 is informed exactly once (agent 0 from the start)",
    "agent-missing": "every agent 1..n-1 must be informed",
}


@dataclass(frozen=True)
class Violation:
    """A broken rule; ``step`` is the 1-based meeting index, or None for the whole sequence."""

    rule: str
    step: int | None
    message: str

    def __str__(self) -> str:
        where = f"step {self.step}: " if self.step is not None else ""
        return f"{self.rule}: {where}{self.message}"


@dataclass(frozen=True)
class Verdict:
    """Result of verification: either a cost or the first violation found."""

    cost: float | None
    violation: Violation | None

    @property
    def ok(self) -> bool:
        return self.violation is None


class InvalidSolutionError(OrderbenchError):
    """A solution breaks a rule of docs/spec.md §8 (the rules of §2 and §3, in order)."""

    exit_status = 1

    def __init__(self, violation: Violation) -> None:
        self.violation = violation
        super().__init__(f"invalid solution: {violation}")


def _is_index(v: Any) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def _as_pairs(meetings: Any) -> list[tuple[int, int]] | Violation:
    """The meetings as integer pairs, or the ``malformed`` violation (step = offending row)."""
    if isinstance(meetings, Solution):
        return list(meetings.meetings)
    if isinstance(meetings, np.ndarray):
        if meetings.size == 0:
            meetings = []
        elif meetings.ndim != 2 or meetings.shape[1] != 2:
            return Violation("malformed", None,
                             f"expected an (m, 2) array of pairs, got shape {meetings.shape}")
        else:
            meetings = list(meetings)
    if not isinstance(meetings, (list, tuple)):
        return Violation("malformed", None, f"expected a list of pairs, got {type(meetings).__name__}")
    pairs = []
    for k, m in enumerate(meetings, start=1):
        if isinstance(m, np.ndarray):
            m = m.tolist() if m.ndim == 1 else m
        if not isinstance(m, (list, tuple)) or len(m) != 2:
            return Violation("malformed", k, f"expected [informer, informee], got {m!r}")
        if not (_is_index(m[0]) and _is_index(m[1])):
            return Violation("malformed", k, f"agent indices must be integers, got {m!r}")
        pairs.append((int(m[0]), int(m[1])))
    return pairs


def polyline_length(instance: Instance, pairs: Sequence[tuple[int, int]]) -> float:
    """Length in u-space of ``0 -> u_{i1 j1} -> ...``, meeting points recomputed per pair."""
    prev = np.zeros(2)
    legs = []
    for i, j in pairs:
        u = instance.meeting_point(i, j)
        legs.append(math.hypot(u[0] - prev[0], u[1] - prev[1]))
        prev = u
    return math.fsum(legs)


def verify(instance: Instance, problem: str | ProblemKind, meetings: Any) -> Verdict:
    """Check a meeting sequence against every rule of docs/spec.md §2 (no-propagation) or 3
    (propagation) and recompute its cost.

    Parameters
    ----------
    instance : Instance
    problem : {"no-propagation", "propagation"}
    meetings : Solution or sequence of (informer, informee)

    Returns
    -------
    Verdict
        ``cost`` (float64) when valid, otherwise the first ``violation``.
    """
    kind = ProblemKind(problem)
    parsed = _as_pairs(meetings)
    if isinstance(parsed, Violation):
        return Verdict(None, parsed)
    n = instance.n
    if len(parsed) > n - 1:
        return Verdict(None, Violation(
            "wrong-length", None, f"expected n - 1 = {n - 1} meetings, got {len(parsed)}"))
    informed = [False] * n
    informed[0] = True
    for k, (i, j) in enumerate(parsed, start=1):
        for who, a in (("informer", i), ("informee", j)):
            if not 0 <= a < n:
                return Verdict(None, Violation(
                    "index-out-of-range", k, f"{who} {a} is not an agent (0..{n - 1})"))
        if i == j:
            return Verdict(None, Violation("self-meeting", k, f"agent {i} cannot meet itself"))
        if kind is ProblemKind.NO_PROPAGATION and i != 0:
            return Verdict(None, Violation(
                "informer-not-agent-0", k, f"informer is {i}, but without propagation only agent 0 informs"))
        if not instance.can_meet[i, j]:
            return Verdict(None, Violation(
                "cannot-meet", k, f"agents {i} and {j} have equal orientations and never meet"))
        if not informed[i]:
            return Verdict(None, Violation(
                "informer-not-informed", k, f"informer {i} is not yet informed"))
        if informed[j]:
            why = "agent 0 is informed from the start" if j == 0 else f"agent {j} is already informed"
            return Verdict(None, Violation("duplicate-informee", k, why))
        informed[j] = True
    missing = [a for a in range(n) if not informed[a]]
    if missing:
        return Verdict(None, Violation(
            "agent-missing", None,
            f"agents {missing} are never informed ({len(parsed)} of {n - 1} meetings)"))
    return Verdict(polyline_length(instance, parsed), None)


def verify_problem(problem: Problem, meetings: Any) -> Verdict:
    """:func:`verify` for a problem object."""
    return verify(problem.instance, problem.kind, meetings)


def verified_cost(instance: Instance, problem: str | ProblemKind, meetings: Any) -> float:
    """The verified cost, or :class:`InvalidSolutionError` naming the broken rule."""
    verdict = verify(instance, problem, meetings)
    if verdict.violation is not None:
        raise InvalidSolutionError(verdict.violation)
    assert verdict.cost is not None
    return verdict.cost
