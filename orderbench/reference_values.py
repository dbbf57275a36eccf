"""Reference values of an instance file: what is known about each problem's optimum.

An instance file's ``reference`` block holds, per problem, one :class:`ReferenceEntry`
(docs/spec.md §4.4)::

    "reference": {
      "no-propagation": {"status": "optimal", "value": 5.79, "bound": 5.79,
                         "meetings": [[0, 1], ...], "source": "held-karp (orderbench 0.1.0)",
                         "found_by": {"solver": "held-karp", ...}},
      "propagation":    {"status": "best-known", "value": 0.52, "meetings": [...],
                         "found_by": {"solver": "local-search", "options": {...},
                                      "time_limit_s": 60.0, "seed": 3, "date": "2026-12-15",
                                      "orderbench": "0.2.0"},
                         "bound": 0.49, "bound_by": {"solver": "milp", ...}}}

``status`` is ``optimal`` (value = bound, proven), ``best-known`` (a verified value with
the meetings that achieve it, and the best certified lower bound where one is known) or
``infeasible`` (proven; no value).  Blocks written before statuses other than
``optimal``/``infeasible`` existed read as they are: their ``source`` string stays.

The rules of :func:`merge_entry` are those of the libraries researchers trust (TSPLIB,
CVRPLIB, MIPLIB): a proven entry is never replaced; a best-known value is replaced only by
a strictly lower verified cost; the best bound is kept; a bound above a verified value is a
bug (:class:`ReferenceConflict`) and is never stored.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Any

#: Relative tolerance between a bound and a value: a bound may exceed a value by this much
#: (float sums of the same legs in another order, MIP tolerances), and a value within it
#: of a bound counts as proven optimal.  It is the solve gate's tolerance
#: (``orderbench.solve.BOUND_TOLERANCE_REL``), so the library accepts what the gate accepts.
BOUND_TOLERANCE_REL = 1e-6


class ReferenceStatus(str, Enum):
    """What a reference entry says about the optimum."""

    OPTIMAL = "optimal"
    BEST_KNOWN = "best-known"
    INFEASIBLE = "infeasible"

    def __str__(self) -> str:
        return self.value

    @property
    def is_proven(self) -> bool:
        """The entry is final: the optimum or infeasibility is proven."""
        return self is not ReferenceStatus.BEST_KNOWN


class ReferenceConflict(ValueError):
    """Two facts about one optimum contradict each other (a bug in a solver or a file)."""


@dataclass(frozen=True)
class Provenance:
    """Who produced a value or a bound, and under which protocol."""

    solver: str
    options: dict[str, Any] = field(default_factory=dict)
    time_limit_s: float | None = None
    seed: int | None = None
    date: str | None = None
    orderbench: str | None = None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"solver": self.solver, "options": dict(self.options)}
        for key in ("time_limit_s", "seed", "date", "orderbench"):
            value = getattr(self, key)
            if value is not None:
                out[key] = value
        return out

    @classmethod
    def from_dict(cls, doc: Any, where: str) -> Provenance:
        if not isinstance(doc, dict) or not isinstance(doc.get("solver"), str):
            raise ValueError(f"{where}: must be an object with a 'solver' string")
        options = doc.get("options", {})
        if not isinstance(options, dict):
            raise ValueError(f"{where}.options: must be an object")
        # The fields are hand-written when a result found elsewhere is contributed
        # (docs/contributing-results.md): check their types here, where the message can
        # name the field, not when a table formats them.
        limit, seed = doc.get("time_limit_s"), doc.get("seed")
        if limit is not None and (isinstance(limit, bool) or not isinstance(limit, (int, float))
                                  or not math.isfinite(limit) or limit <= 0):
            raise ValueError(f"{where}.time_limit_s: must be a positive number of seconds, "
                             f"got {limit!r}")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
            raise ValueError(f"{where}.seed: must be an integer, got {seed!r}")
        for key in ("date", "orderbench"):
            if doc.get(key) is not None and not isinstance(doc[key], str):
                raise ValueError(f"{where}.{key}: must be a string, got {doc[key]!r}")
        return cls(solver=doc["solver"], options=options, time_limit_s=limit,
                   seed=seed, date=doc.get("date"), orderbench=doc.get("orderbench"))

    def label(self) -> str:
        """Readable one-liner, e.g. ``local-search (seed 3, 60 s, orderbench 0.2.0)``."""
        parts = [f"seed {self.seed}"] if self.seed is not None else []
        if self.time_limit_s is not None:
            parts.append(f"{self.time_limit_s:g} s")
        if self.orderbench:
            parts.append(f"orderbench {self.orderbench}")
        return self.solver + (f" ({', '.join(parts)})" if parts else "")


@dataclass(frozen=True)
class ReferenceEntry:
    """One problem's reference value of one instance (see the module docstring)."""

    status: ReferenceStatus
    value: float | None = None
    bound: float | None = None
    meetings: tuple[tuple[int, int], ...] | None = None
    found_by: Provenance | None = None
    bound_by: Provenance | None = None
    source: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", ReferenceStatus(self.status))
        for name in ("value", "bound"):
            v = getattr(self, name)
            if v is not None:
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise ValueError(f"{name} must be a finite number, got {v!r}")
                object.__setattr__(self, name, float(v))
        if self.meetings is not None:
            object.__setattr__(self, "meetings",
                               tuple((int(i), int(j)) for i, j in self.meetings))
        if self.status is ReferenceStatus.INFEASIBLE:
            if self.value is not None:
                raise ValueError("an infeasible entry has no value")
            return
        if self.value is None:
            raise ValueError(f"a {self.status} entry needs a value")
        if self.status is ReferenceStatus.OPTIMAL and self.bound is None:
            object.__setattr__(self, "bound", self.value)
        if self.bound is not None and exceeds(self.bound, self.value):
            raise ReferenceConflict(f"bound {self.bound!r} exceeds the value {self.value!r}")

    @property
    def gap(self) -> float | None:
        """``(value - bound) / value`` (0 when optimal; None without a bound or value)."""
        if self.value is None or self.bound is None:
            return None
        if self.value == 0.0:
            return 0.0
        return max(0.0, (self.value - self.bound) / self.value)

    def to_dict(self) -> dict[str, Any]:
        """The JSON block (keys in a fixed order; absent fields left out)."""
        out: dict[str, Any] = {"status": str(self.status)}
        if self.status is not ReferenceStatus.INFEASIBLE:
            out["value"] = self.value
        if self.bound is not None:
            out["bound"] = self.bound
        if self.meetings is not None:
            out["meetings"] = [list(m) for m in self.meetings]
        if self.source is not None:
            out["source"] = self.source
        if self.found_by is not None:
            out["found_by"] = self.found_by.to_dict()
        if self.bound_by is not None:
            out["bound_by"] = self.bound_by.to_dict()
        return out

    @classmethod
    def from_dict(cls, doc: Any, where: str = "reference") -> ReferenceEntry:
        """Validate a stored block; ``where`` prefixes error messages (e.g. the field path).

        Raises
        ------
        ValueError
            A malformed block; :class:`ReferenceConflict` when its bound exceeds its value.
        """
        if not isinstance(doc, dict):
            raise ValueError(f"{where}: must be an object")
        try:
            status = ReferenceStatus(doc.get("status", "optimal"))
        except ValueError:
            known = ", ".join(s.value for s in ReferenceStatus)
            raise ValueError(f"{where}.status: {doc.get('status')!r} is not one of {known}") from None
        meetings = doc.get("meetings")
        if meetings is not None and not (isinstance(meetings, list) and all(
                isinstance(m, list) and len(m) == 2 and all(isinstance(x, int) for x in m)
                for m in meetings)):
            raise ValueError(f"{where}.meetings: must be a list of [informer, informee] pairs")
        found_by = doc.get("found_by")
        bound_by = doc.get("bound_by")
        if doc.get("source") is not None and not isinstance(doc["source"], str):
            raise ValueError(f"{where}.source: must be a string, got {doc['source']!r}")
        try:
            return cls(status=status, value=doc.get("value"), bound=doc.get("bound"),
                       meetings=meetings,
                       found_by=None if found_by is None else Provenance.from_dict(found_by, f"{where}.found_by"),
                       bound_by=None if bound_by is None else Provenance.from_dict(bound_by, f"{where}.bound_by"),
                       source=doc.get("source"))
        except ReferenceConflict as exc:
            raise ReferenceConflict(f"{where}: {exc}") from None
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None

    def source_label(self) -> str:
        """Who found the value, for tables."""
        if self.found_by is not None:
            return self.found_by.label()
        return self.source or ""


def exceeds(bound: float, value: float) -> bool:
    """The bound is above the value by more than the rounding tolerance."""
    return bound > value + BOUND_TOLERANCE_REL * max(1.0, abs(value))


@dataclass(frozen=True)
class MergeResult:
    """What :func:`merge_entry` decided."""

    entry: ReferenceEntry | None
    changed: bool
    reason: str


def merge_entry(old: ReferenceEntry | None, new: ReferenceEntry) -> MergeResult:
    """Combine a stored entry with a new verified finding, by the library's rules.

    - a proven entry (optimal / infeasible) is never replaced, and a finding that
      contradicts it raises :class:`ReferenceConflict`;
    - a value replaces a best-known value only when strictly lower;
    - the larger of two bounds is kept (with its provenance);
    - a proven new entry replaces a best-known one if it is consistent with it;
    - any bound above any verified value raises :class:`ReferenceConflict`.
    """
    if old is None:
        return MergeResult(new, True, "new entry")
    _check_consistent(old, new)
    if old.status.is_proven:
        return MergeResult(old, False, f"kept: already {old.status}")
    if new.status.is_proven:
        return MergeResult(new, True, f"now {new.status}")
    value, meetings, found_by, source = old.value, old.meetings, old.found_by, old.source
    reasons = []
    assert value is not None and new.value is not None  # best-known entries carry values
    if new.value < value:
        value, meetings, found_by, source = new.value, new.meetings, new.found_by, new.source
        reasons.append(f"value {old.value!r} -> {new.value!r}")
    bound, bound_by = old.bound, old.bound_by
    if new.bound is not None and (bound is None or new.bound > bound):
        bound, bound_by = new.bound, new.bound_by
        reasons.append(f"bound {old.bound!r} -> {new.bound!r}")
    if not reasons:
        return MergeResult(old, False, "kept: no lower value or higher bound")
    proven = bound is not None and value - bound <= BOUND_TOLERANCE_REL * max(1.0, abs(value))
    merged = replace(old, status=ReferenceStatus.OPTIMAL if proven else ReferenceStatus.BEST_KNOWN,
                     value=value, meetings=meetings, found_by=found_by, source=source,
                     bound=bound, bound_by=bound_by)
    return MergeResult(merged, True, "; ".join(reasons))


def _check_consistent(a: ReferenceEntry, b: ReferenceEntry) -> None:
    """Raise :class:`ReferenceConflict` when the two entries cannot both be true."""
    if (a.status is ReferenceStatus.INFEASIBLE) != (b.status is ReferenceStatus.INFEASIBLE):
        raise ReferenceConflict("one entry proves infeasibility, the other has a value")
    if a.status is ReferenceStatus.INFEASIBLE:
        return
    for lower, upper, what in ((a.bound, b.value, "the stored bound exceeds the new value"),
                               (b.bound, a.value, "the new bound exceeds the stored value")):
        if lower is not None and upper is not None and exceeds(lower, upper):
            # An optimum's bound is its value, so this also catches a cost below an optimum.
            raise ReferenceConflict(f"{what} ({lower!r} > {upper!r})")
