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
from pathlib import Path
from typing import Any

from orderbench.instance import Instance
from orderbench.instance_io import read_instance, write_instance
from orderbench.problems import ProblemKind
from orderbench.solve import solve

log = logging.getLogger(__name__)

#: Exact solvers tried in turn, with the largest n each is asked to prove.
EXACT_SOLVERS: dict[str, tuple[tuple[str, int], ...]] = {
    "no-propagation": (("held-karp", 12), ("milp", 400)),
    "propagation": (("exact-dp", 16), ("milp", 10)),
}


@dataclass(frozen=True)
class ReferenceOutcome:
    """What ``compute_reference`` found for one (instance, problem)."""

    problem: str
    status: str  # "optimal", "infeasible", or "unproven"
    block: dict[str, Any] | None
    solver: str | None
    runtime_s: float


def compute_reference(instance: Instance, problem: str, *, time_limit_s: float = 60.0) -> ReferenceOutcome:
    """Prove the optimum of ``problem`` on ``instance`` with the first exact solver whose
    size limit admits it; ``block`` is the reference entry to store (None when unproven)."""
    from orderbench import __version__

    kind = str(ProblemKind(problem))
    total = 0.0
    for solver, max_n in EXACT_SOLVERS[kind]:
        if instance.n > max_n:
            continue
        record = solve(instance, kind, solver, time_limit_s=time_limit_s, seed=0)
        total += record.runtime_s
        source = f"{solver} (orderbench {__version__})"
        if record.status == "optimal":
            block = {"value": record.cost, "bound": record.bound, "status": "optimal",
                     "source": source, "meetings": record.meetings}
            return ReferenceOutcome(kind, "optimal", block, solver, total)
        if record.status == "infeasible":
            block = {"value": None, "bound": None, "status": "infeasible", "source": source}
            return ReferenceOutcome(kind, "infeasible", block, solver, total)
        log.info("%s %s: %s gave %s (%s)", instance.name, kind, solver, record.status, record.message)
    return ReferenceOutcome(kind, "unproven", None, None, total)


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
        if not recompute and isinstance(old, dict) and old.get("status") in ("optimal", "infeasible"):
            outcomes.append(ReferenceOutcome(kind, "kept", old, None, 0.0))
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
