"""Reference values for instance files: proven optima written into the file (SPEC 4).

``orderbench reference FILE...`` solves each instance with an exact solver and stores the
verified optimum in the file's ``reference`` block, so that gaps can be computed without
re-solving and outside tools can compare against the same numbers::

    "reference": {"no-propagation": {"value": 1.23, "bound": 1.23, "status": "optimal",
                                     "source": "held-karp (orderbench 0.1.0)",
                                     "meetings": [[0, 3], ...]}}

Only proven results are written: an optimum (value = verified cost, bound = the solver's
proven bound) or a proof of infeasibility.  A solver that times out leaves the file as it
was.  Every file is rewritten atomically as soon as its values are known, so an interrupted
run loses nothing already computed.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any

from orderbench.instance import Instance
from orderbench.instance_io import read_instance, write_instance
from orderbench.problems import ProblemKind
from orderbench.registry import builtin_entries, load_entry
from orderbench.solution import Status
from orderbench.solve import solve

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ExactSolver:
    """An exact solver a reference is proven with, and the largest n it is asked to prove."""

    name: str
    max_n: int | None


def exact_solvers(problem: str | ProblemKind) -> list[ExactSolver]:
    """The built-in exact solvers of ``problem``, in the order they are tried.

    Taken from the registry's tags: every built-in tagged ``exact``, capped at its
    ``max_n``.  A size cap marks a solver built for small instances (a dynamic program,
    exponential in n), which proves them fastest where it applies: capped solvers are
    tried first, the one reaching furthest first, and uncapped ones (MILP) last.  Plug-ins
    are left out, so that a reference value always names an orderbench solver.
    """
    kind = str(ProblemKind(problem))
    found = []
    for entry in builtin_entries():
        cls = load_entry(entry)
        if cls is not None and cls.tags.exact and cls.tags.supports(kind):
            found.append(ExactSolver(entry.name, cls.tags.max_n))
    return sorted(found, key=lambda s: (s.max_n is None, -(s.max_n or 0)))


class ReferenceStatus(StrEnum):
    """What :func:`update_reference_file` did for one problem of a file."""

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    UNPROVEN = "unproven"
    KEPT = "kept"


@dataclass(frozen=True)
class ReferenceOutcome:
    """What ``compute_reference`` found for one (instance, problem)."""

    problem: str
    status: ReferenceStatus
    block: dict[str, Any] | None
    solver: str | None
    runtime_s: float


def compute_reference(instance: Instance, problem: str, *, time_limit_s: float = 60.0) -> ReferenceOutcome:
    """Prove the optimum of ``problem`` on ``instance`` with the first exact solver whose
    size limit admits it; ``block`` is the reference entry to store (None when unproven)."""
    from orderbench import __version__

    kind = str(ProblemKind(problem))
    total = 0.0
    for exact in exact_solvers(kind):
        if exact.max_n is not None and instance.n > exact.max_n:
            continue
        solver = exact.name
        record = solve(instance, kind, solver, time_limit_s=time_limit_s, seed=0)
        total += record.runtime_s
        source = f"{solver} (orderbench {__version__})"
        if record.status is Status.OPTIMAL:
            block = {"value": record.cost, "bound": record.bound, "status": Status.OPTIMAL.value,
                     "source": source, "meetings": record.meetings}
            return ReferenceOutcome(kind, ReferenceStatus.OPTIMAL, block, solver, total)
        if record.status is Status.INFEASIBLE:
            block = {"value": None, "bound": None, "status": Status.INFEASIBLE.value,
                     "source": source}
            return ReferenceOutcome(kind, ReferenceStatus.INFEASIBLE, block, solver, total)
        log.info("%s %s: %s gave %s (%s)", instance.name, kind, solver, record.status, record.message)
    return ReferenceOutcome(kind, ReferenceStatus.UNPROVEN, None, None, total)


def update_reference_file(path: str | Path, problems: tuple[str, ...], *, time_limit_s: float = 60.0,
                          recompute: bool = False) -> list[ReferenceOutcome]:
    """Add proven reference values to an instance file, in place.

    Problems that already have a proven entry are kept unless ``recompute``.
    """
    instance = read_instance(path)
    reference = dict(instance.reference)
    outcomes = []
    for kind in problems:
        old = reference.get(kind)
        proven = isinstance(old, dict) and old.get("status") in Status.members_where("is_proven")
        if proven and not recompute:
            outcomes.append(ReferenceOutcome(kind, ReferenceStatus.KEPT, old, None, 0.0))
            continue
        outcome = compute_reference(instance, kind, time_limit_s=time_limit_s)
        outcomes.append(outcome)
        if outcome.block is not None:
            reference[kind] = outcome.block
    if reference != instance.reference:
        updated = Instance(instance.positions, instance.orientations, name=instance.name,
                           meta=instance.meta, reference=reference)
        write_instance(updated, path)
    return outcomes
