"""Arrays and helpers shared by the propagation solvers.

The solvers work on plain contiguous numpy arrays (so that numba kernels can take them):
``points[i, j] = u_ij`` and ``can_meet[i, j]``.  A solution is kept internally as an informee
order plus one informer per step; :func:`to_solution` turns it into the project's
:class:`~orderbench.solution.Solution`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from orderbench.problems import PropagationProblem
from orderbench.solution import Solution


@dataclass(frozen=True)
class MeetingArrays:
    """Contiguous copies of the instance data a propagation kernel needs.

    Attributes
    ----------
    points : ndarray, shape (n, n, 2)
        ``u_ij`` (zero where the pair cannot meet).
    can_meet : ndarray of bool, shape (n, n)
    """

    points: NDArray[np.float64]
    can_meet: NDArray[np.bool_]

    @property
    def n(self) -> int:
        return int(self.can_meet.shape[0])

    @classmethod
    def from_problem(cls, problem: PropagationProblem) -> MeetingArrays:
        points = np.ascontiguousarray(problem.meeting_points, dtype=np.float64)
        can_meet = np.ascontiguousarray(problem.can_meet, dtype=np.bool_)
        return cls(points, can_meet)


@dataclass(frozen=True)
class Sequence:
    """An internal solution: informee order and the informer of each step (both length n-1)."""

    order: NDArray[np.int64]
    informers: NDArray[np.int64]
    cost: float

    def to_solution(self) -> Solution:
        return Solution(tuple(zip(self.informers.tolist(), self.order.tolist())))


def sequence_cost(arrays: MeetingArrays, informers: NDArray[np.int64], order: NDArray[np.int64]) -> float:
    """Polyline length ``0 -> u_{i1 j1} -> ...`` of a meeting sequence (no rule checks)."""
    pts = arrays.points[informers, order]
    legs = np.diff(np.vstack([np.zeros((1, 2)), pts]), axis=0)
    return math.fsum(np.hypot(legs[:, 0], legs[:, 1]).tolist())


def is_valid_sequence(arrays: MeetingArrays, informers: NDArray[np.int64], order: NDArray[np.int64]) -> bool:
    """Every informer informed before its step, every pair able to meet, each informee once."""
    n = arrays.n
    if len(order) != n - 1 or sorted(order.tolist()) != list(range(1, n)):
        return False
    informed = np.zeros(n, dtype=bool)
    informed[0] = True
    for i, j in zip(informers.tolist(), order.tolist()):
        if not (informed[i] and arrays.can_meet[i, j]):
            return False
        informed[j] = True
    return True

