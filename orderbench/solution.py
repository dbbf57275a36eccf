"""Solutions, solver results and the solve-result record of SPEC 5."""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from enum import Enum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from orderbench.instance import Instance


class Status(str, Enum):
    """Outcome of a solve (SPEC 5).  ``INVALID`` is the harness's verdict on a solver whose
    returned solution failed the verifier."""

    OPTIMAL = "optimal"
    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    TIMEOUT = "timeout"
    ERROR = "error"
    INVALID = "invalid"

    def __str__(self) -> str:
        return self.value

    @property
    def has_solution(self) -> bool:
        """A verified solution comes with it: ``optimal`` or ``feasible``."""
        return self in (Status.OPTIMAL, Status.FEASIBLE)

    @property
    def is_solved(self) -> bool:
        """The solver answered the question: a solution, or a proof that none exists."""
        return self in (Status.OPTIMAL, Status.FEASIBLE, Status.INFEASIBLE)

    @property
    def is_proven(self) -> bool:
        """The answer is proven: an optimum, or infeasibility."""
        return self in (Status.OPTIMAL, Status.INFEASIBLE)

    @property
    def is_failure(self) -> bool:
        """Something went wrong that is not a time-out: ``error`` or ``invalid``."""
        return self in (Status.ERROR, Status.INVALID)

    @property
    def bound_is_trusted(self) -> bool:
        """A bound reported with this status passed the verification gate.

        ``invalid`` records are excluded (their bound may be why they are invalid); ``error``
        records carry none.
        """
        return self in (Status.OPTIMAL, Status.FEASIBLE, Status.TIMEOUT)

    @classmethod
    def members_where(cls, predicate: str) -> tuple[str, ...]:
        """The values of the statuses with a property, for pandas ``isin`` filters.

        >>> Status.members_where("is_proven")
        ('optimal', 'infeasible')
        """
        return tuple(s.value for s in cls if getattr(s, predicate))


Meeting = tuple[int, int]


@dataclass(frozen=True)
class Solution:
    """A sequence of meetings ``(informer, informee)`` in visiting order.

    For no-propagation every informer is 0; :meth:`from_order` builds that case from an
    order of agents.
    """

    meetings: tuple[Meeting, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "meetings", tuple((int(i), int(j)) for i, j in self.meetings))

    @classmethod
    def from_order(cls, informees: Iterable[int]) -> Solution:
        """No-propagation solution: agent 0 meets the given agents in this order."""
        return cls(tuple((0, int(j)) for j in informees))

    @classmethod
    def from_pairs(cls, pairs: Iterable[Sequence[int]]) -> Solution:
        return cls(tuple((int(p[0]), int(p[1])) for p in pairs))

    @property
    def informees(self) -> list[int]:
        return [j for _, j in self.meetings]

    @property
    def informers(self) -> list[int]:
        return [i for i, _ in self.meetings]

    def polyline(self, instance: Instance) -> NDArray[np.float64]:
        """Inputs visited: the origin, then each meeting point; shape (len + 1, 2)."""
        pts = [np.zeros(2)]
        pts += [instance.meeting_points[i, j] for i, j in self.meetings]
        return np.array(pts, dtype=np.float64)

    def to_list(self) -> list[list[int]]:
        return [[i, j] for i, j in self.meetings]

    def __len__(self) -> int:
        return len(self.meetings)


@dataclass
class SolverResult:
    """What a solver's ``solve`` returns.

    Parameters
    ----------
    status : Status
        ``optimal`` only when proven; ``feasible`` for a solution without proof;
        ``infeasible`` when proven that none exists; ``timeout`` when no solution was found.
    solution : Solution or None
        Required for ``optimal`` and ``feasible``.
    bound : float or None
        A proven lower bound on the optimum, if the solver has one.
    objective : float or None
        The solver's own claim of the cost.  Informational only: reported costs always
        come from the verifier.
    stats : dict
        Solver-specific numbers (iterations, nodes, peak memory, ...), JSON-serialisable.
    message : str
        Human-readable detail (why infeasible, why it stopped).
    """

    status: Status
    solution: Solution | None = None
    bound: float | None = None
    objective: float | None = None
    stats: dict[str, Any] = field(default_factory=dict)
    message: str = ""

    def __post_init__(self) -> None:
        self.status = Status(self.status)
        if self.status.has_solution and self.solution is None:
            raise ValueError(f"a result with status {self.status} needs a solution")
        if self.bound is not None:
            self.bound = float(self.bound)


@dataclass
class SolveRecord:
    """The solve-result JSON of SPEC 5: a solver's outcome with the verifier's cost."""

    instance: str
    problem: str
    solver: str
    status: str
    cost: float | None
    bound: float | None
    meetings: list[list[int]] | None
    runtime_s: float
    seed: int
    time_limit_s: float | None
    message: str = ""
    stats: dict[str, Any] = field(default_factory=dict)
    options: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def to_json(self, indent: int | None = None) -> str:
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False, default=_json_default)

    @property
    def solution(self) -> Solution | None:
        return None if self.meetings is None else Solution.from_pairs(self.meetings)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Enum):
        return obj.value
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
