"""Reference values for instance files: proven optima, best-known values, certified bounds.

``orderbench reference FILE...`` gives each instance's ``reference`` block (docs/spec.md §4.4)
what the solvers can establish, verified:

1. the exact solvers (built-ins tagged ``exact``, each up to its ``max_n``) within the time
   limit: a proof (``optimal``/``infeasible``) ends the work; a solver stopped by its limit
   still contributes its best verified solution and its proven bound;
2. the heuristic runs asked for (``HeuristicRun``: a solver, seeds, time limit), each
   verified; any solver's reported bound counts too, so a bounding solver can be one of them.

The findings are combined into one candidate (lowest verified cost with its meetings and
provenance, highest bound with its provenance) and merged into the stored entry by the
library's rules (:func:`orderbench.reference_values.merge_entry`): proven entries are never
replaced, a best-known value only by a strictly lower one, a bound above a verified value
is a :class:`~orderbench.reference_values.ReferenceConflict` (a bug, exit status 3), never
stored.  Every file is rewritten atomically as soon as a problem's entry changes, so an
interrupted run loses nothing; running again resumes (proven entries are skipped).

:func:`contribute_solution` merges a solution found elsewhere (verified the same way), and
:func:`check_reference_file` re-verifies every stored value from its meetings.
"""

from __future__ import annotations

import datetime
import logging
import math
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

from orderbench.instance import Instance
from orderbench.instance_io import read_instance, write_instance
from orderbench.problems import ProblemKind, make_problem
from orderbench.reference_values import (
    BOUND_TOLERANCE_REL,
    MergeResult,
    Provenance,
    ReferenceConflict,
    ReferenceEntry,
    ReferenceStatus,
    exceeds,
    merge_entry,
)
from orderbench.registry import builtin_entries, load_entry
from orderbench.solution import SolveRecord, Solution, Status
from orderbench.solve import solve
from orderbench.verify import verify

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


#: Limits of a ``--heuristic`` spec: more seeds, or a longer limit per run, is a typo that
#: would keep ``orderbench reference`` busy for years (as ``run --seeds`` is capped).
MAX_HEURISTIC_SEEDS = 10_000
MAX_HEURISTIC_TIME_LIMIT_S = 7 * 24 * 3600.0


@dataclass(frozen=True)
class HeuristicRun:
    """Runs of one solver for references: ``seeds`` seeds of ``time_limit_s`` each."""

    solver: str
    seeds: int = 1
    time_limit_s: float = 60.0
    options: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def parse(cls, text: str, *, default_time_limit_s: float) -> HeuristicRun:
        """``NAME`` or ``NAME:seeds=K,time=S`` (the ``--heuristic`` syntax)."""
        name, _, rest = text.partition(":")
        if not name:
            raise ValueError(f"heuristic {text!r}: no solver name (NAME[:seeds=K,time=S])")
        seeds, limit = 1, default_time_limit_s
        for item in filter(None, rest.split(",")):
            key, sep, value = item.partition("=")
            try:
                if key == "seeds" and sep:
                    seeds = int(value)
                elif key == "time" and sep:
                    limit = float(value)
                else:
                    raise ValueError
            except ValueError:
                raise ValueError(f"heuristic {text!r}: {item!r} is not seeds=K or time=S") from None
        if seeds < 1 or not (math.isfinite(limit) and limit > 0):
            raise ValueError(f"heuristic {text!r}: seeds must be >= 1 and time a positive number")
        if seeds > MAX_HEURISTIC_SEEDS or limit > MAX_HEURISTIC_TIME_LIMIT_S:
            raise ValueError(f"heuristic {text!r}: at most seeds={MAX_HEURISTIC_SEEDS} and "
                             f"time={MAX_HEURISTIC_TIME_LIMIT_S:g} (one week)")
        return cls(name, seeds, limit)


class ReferenceAction(StrEnum):
    """What :func:`update_reference_file` did for one problem of a file."""

    OPTIMAL = "optimal"          # proven now
    INFEASIBLE = "infeasible"    # proven now
    BEST_KNOWN = "best-known"    # a new or better value or bound was stored
    UNCHANGED = "unchanged"      # solved, nothing better than what is stored
    UNPROVEN = "unproven"        # nothing established (no solver applies, none succeeded)
    KEPT = "kept"                # already proven: not solved again


@dataclass(frozen=True)
class ReferenceOutcome:
    """What was found and done for one (instance, problem)."""

    problem: str
    status: ReferenceAction
    entry: ReferenceEntry | None
    solver: str | None
    runtime_s: float
    message: str = ""

    @property
    def block(self) -> dict[str, Any] | None:
        """The stored JSON block (None when nothing is stored)."""
        return None if self.entry is None else self.entry.to_dict()


@dataclass
class _Findings:
    """The verified facts gathered for one (instance, problem) during one update."""

    value: float | None = None
    meetings: list[list[int]] | None = None
    found_by: Provenance | None = None
    bound: float | None = None
    bound_by: Provenance | None = None
    proven: ReferenceStatus | None = None
    runtime_s: float = 0.0
    solvers: list[str] = field(default_factory=list)

    def add(self, record: SolveRecord, provenance: Provenance) -> None:
        """Take a verified record's cost and trusted bound (records that failed add nothing)."""
        self.runtime_s += record.runtime_s
        self.solvers.append(provenance.solver)
        status = record.status
        if status is Status.INFEASIBLE:
            self.proven = ReferenceStatus.INFEASIBLE
            self.found_by = provenance
            return
        if status.has_solution and record.cost is not None and (
                self.value is None or record.cost < self.value):
            self.value, self.meetings, self.found_by = record.cost, record.meetings, provenance
        if status.bound_is_trusted and record.bound is not None and math.isfinite(record.bound) and (
                self.bound is None or record.bound > self.bound):
            self.bound, self.bound_by = record.bound, provenance
        if status is Status.OPTIMAL:
            self.proven = ReferenceStatus.OPTIMAL

    def candidate(self, old: ReferenceEntry | None) -> ReferenceEntry | None:
        """One entry holding the findings (with the stored value when only a bound is new)."""
        if self.proven is ReferenceStatus.INFEASIBLE:
            return ReferenceEntry(ReferenceStatus.INFEASIBLE, found_by=self.found_by,
                                  source=_source(self.found_by))
        value, meetings, found_by = self.value, self.meetings, self.found_by
        if value is None:
            if old is None or old.value is None or self.bound is None:
                return None
            # Only a bound is new: carry the stored value so the bound can be merged.
            value, meetings, found_by = old.value, old.meetings, old.found_by
        bound = self.bound
        if bound is not None and exceeds(bound, value):
            raise ReferenceConflict(f"{self.bound_by.label() if self.bound_by else 'a solver'} "
                                    f"proved a bound {bound!r} above the verified cost {value!r}")
        optimal = self.proven is ReferenceStatus.OPTIMAL or (
            bound is not None and value - bound <= BOUND_TOLERANCE_REL * max(1.0, abs(value)))
        if optimal and bound is None:
            bound = value
        return ReferenceEntry(ReferenceStatus.OPTIMAL if optimal else ReferenceStatus.BEST_KNOWN,
                              value=value, bound=bound, meetings=meetings, found_by=found_by,
                              bound_by=self.bound_by, source=_source(found_by))


def _source(provenance: Provenance | None) -> str | None:
    if provenance is None:
        return None
    return f"{provenance.solver} (orderbench {provenance.orderbench})"


def _provenance(solver: str, record: SolveRecord, time_limit_s: float, seed: int) -> Provenance:
    from orderbench import __version__

    return Provenance(solver=solver, options=dict(record.options), time_limit_s=time_limit_s,
                      seed=seed, date=datetime.date.today().isoformat(), orderbench=__version__)


def _run(findings: _Findings, instance: Instance, kind: str, solver: str, *, time_limit_s: float,
         seed: int, options: dict[str, Any] | None = None) -> SolveRecord:
    record = solve(instance, kind, solver, time_limit_s=time_limit_s, seed=seed, options=options)
    if record.status.is_failure:
        log.warning("%s %s: %s seed %d gave %s (%s)", instance.name, kind, solver, seed,
                    record.status, record.message)
    findings.add(record, _provenance(solver, record, time_limit_s, seed))
    return record


def _gather(instance: Instance, kind: str, *, time_limit_s: float,
            heuristics: tuple[HeuristicRun, ...], exact: tuple[str, ...] | None = None) -> _Findings:
    findings = _Findings()
    for solver in exact_solvers(kind):
        if solver.max_n is not None and instance.n > solver.max_n:
            continue
        if exact is not None and solver.name not in exact:
            continue
        exact_name = solver.name
        _run(findings, instance, kind, exact_name, time_limit_s=time_limit_s, seed=0)
        if findings.proven is not None:
            return findings
    for run in heuristics:
        for seed in range(run.seeds):
            _run(findings, instance, kind, run.solver, time_limit_s=run.time_limit_s, seed=seed,
                 options=run.options)
    return findings


def compute_reference(instance: Instance, problem: str, *, time_limit_s: float = 60.0,
                      heuristics: tuple[HeuristicRun, ...] = (),
                      stored: ReferenceEntry | None = None,
                      exact: tuple[str, ...] | None = None) -> ReferenceOutcome:
    """Establish what can be established about ``problem`` on ``instance`` and merge it
    with the ``stored`` entry (see the module docstring).

    ``exact`` names the exact solvers to try (default: every built-in exact solver that
    applies, :func:`exact_solvers`).

    Raises
    ------
    ReferenceConflict
        A solver's bound exceeds a verified cost, or a finding contradicts a proven entry.
    """
    kind = str(ProblemKind(problem))
    findings = _gather(instance, kind, time_limit_s=time_limit_s, heuristics=heuristics,
                       exact=exact)
    solvers = ", ".join(dict.fromkeys(findings.solvers)) or None
    candidate = findings.candidate(stored)
    if candidate is None:
        why = ("no exact solver applies at this size and no heuristic was asked for"
               if not findings.solvers else "no solver found a solution or a proof")
        return ReferenceOutcome(kind, ReferenceAction.UNPROVEN, stored, solvers,
                                findings.runtime_s, why)
    merged: MergeResult = merge_entry(stored, candidate)
    if not merged.changed:
        return ReferenceOutcome(kind, ReferenceAction.UNCHANGED, merged.entry, solvers,
                                findings.runtime_s, merged.reason)
    action = {ReferenceStatus.OPTIMAL: ReferenceAction.OPTIMAL,
              ReferenceStatus.INFEASIBLE: ReferenceAction.INFEASIBLE,
              ReferenceStatus.BEST_KNOWN: ReferenceAction.BEST_KNOWN}[merged.entry.status]
    return ReferenceOutcome(kind, action, merged.entry, solvers, findings.runtime_s, merged.reason)


def stored_entry(instance: Instance, problem: str, where: str) -> ReferenceEntry | None:
    """The instance's entry for ``problem`` (None if absent); a malformed block is a ValueError."""
    block = instance.reference.get(problem)
    return None if block is None else ReferenceEntry.from_dict(block, where)


def _store_entry(instance: Instance, kind: str, entry: ReferenceEntry, path: Path) -> Instance:
    """The instance with ``entry`` as its ``kind`` reference, written to ``path`` atomically."""
    reference = dict(instance.reference)
    reference[kind] = entry.to_dict()
    updated = Instance(instance.positions, instance.orientations, name=instance.name,
                       meta=instance.meta, reference=reference)
    write_instance(updated, path)
    return updated


def update_reference_file(path: str | Path, problems: tuple[str, ...], *, time_limit_s: float = 60.0,
                          recompute: bool = False,
                          heuristics: tuple[HeuristicRun, ...] = (),
                          exact: tuple[str, ...] | None = None) -> list[ReferenceOutcome]:
    """Improve an instance file's reference entries, in place (atomically, per problem).

    Proven entries are kept without solving unless ``recompute``, which solves again and
    checks the new finding against the proven entry (a contradiction is a conflict).
    ``exact`` restricts the exact solvers tried (see :func:`compute_reference`).
    """
    path = Path(path)
    instance = read_instance(path)
    outcomes = []
    for kind in problems:
        old = stored_entry(instance, kind, f"{path}: reference.{kind}")
        if old is not None and old.status.is_proven and not recompute:
            outcomes.append(ReferenceOutcome(kind, ReferenceAction.KEPT, old, None, 0.0,
                                             f"already {old.status}"))
            continue
        outcome = compute_reference(instance, kind, time_limit_s=time_limit_s,
                                    heuristics=heuristics, stored=old, exact=exact)
        outcomes.append(outcome)
        if outcome.entry is not None and outcome.entry != old:
            instance = _store_entry(instance, kind, outcome.entry, path)
    return outcomes


def contribute_solution(path: str | Path, problem: str, meetings: Any,
                        found_by: Provenance) -> ReferenceOutcome:
    """Offer a solution found elsewhere (a benchmark run, another code) to a file's entry.

    The verifier recomputes its cost; the entry is then merged by the library's rules, as
    for a solver's finding: it replaces a best-known value only when strictly lower, a
    proven entry is kept, and a cost below a proven optimum (or below a stored bound) is a
    :class:`~orderbench.reference_values.ReferenceConflict`.  The file is rewritten
    atomically only when the entry changes.

    Raises
    ------
    InvalidSolutionError
        The meetings break a rule of the problem (the verifier's violation).
    ReferenceConflict
        The verified cost contradicts the stored entry.
    """
    from orderbench.verify import InvalidSolutionError

    path = Path(path)
    kind = str(ProblemKind(problem))
    instance = read_instance(path)
    verdict = verify(instance, kind, meetings)
    if verdict.violation is not None:
        raise InvalidSolutionError(verdict.violation)
    pairs = [[int(i), int(j)] for i, j in meetings]
    old = stored_entry(instance, kind, f"{path}: reference.{kind}")
    findings = _Findings(value=verdict.cost, meetings=pairs, found_by=found_by,
                         solvers=[found_by.solver])
    candidate = findings.candidate(old)
    assert candidate is not None  # a verified value always makes a candidate
    merged = merge_entry(old, candidate)
    if not merged.changed:
        return ReferenceOutcome(kind, ReferenceAction.UNCHANGED, merged.entry, found_by.solver,
                                0.0, f"{merged.reason} (its verified cost {verdict.cost!r})")
    _store_entry(instance, kind, merged.entry, path)
    action = (ReferenceAction.OPTIMAL if merged.entry.status is ReferenceStatus.OPTIMAL
              else ReferenceAction.BEST_KNOWN)
    return ReferenceOutcome(kind, action, merged.entry, found_by.solver, 0.0, merged.reason)


class CheckVerdict(StrEnum):
    """The outcome of re-verifying one stored entry."""

    OK = "ok"
    WRONG = "wrong"    # the stored value is not what its meetings cost, or they are invalid
    BUG = "bug"        # a bound above a verified value: a solver or the verifier is wrong


@dataclass(frozen=True)
class ReferenceCheck:
    """One stored entry, re-verified."""

    path: str
    problem: str
    verdict: CheckVerdict
    message: str


def check_reference_file(path: str | Path) -> list[ReferenceCheck]:
    """Re-verify every stored entry of a file from its meetings.

    Checks: the meetings are a valid solution whose verified cost equals the stored value
    (to 1e-12 relative); the bound does not exceed the value; an optimal entry's bound is
    its value; an infeasible entry's problem is infeasible.
    """
    path = Path(path)
    instance = read_instance(path)
    out = []
    for kind, block in sorted(instance.reference.items()):
        where = f"{path}: reference.{kind}"
        try:
            ProblemKind(kind)
            entry = ReferenceEntry.from_dict(block, where)
        except ReferenceConflict as exc:
            out.append(ReferenceCheck(str(path), kind, CheckVerdict.BUG, str(exc)))
            continue
        except ValueError as exc:
            out.append(ReferenceCheck(str(path), kind, CheckVerdict.WRONG, str(exc)))
            continue
        out.append(ReferenceCheck(str(path), kind, *_check_entry(instance, kind, entry)))
    return out


def _check_entry(instance: Instance, kind: str, entry: ReferenceEntry) -> tuple[CheckVerdict, str]:
    if entry.status is ReferenceStatus.INFEASIBLE:
        if make_problem(instance, kind).is_feasible():
            return CheckVerdict.BUG, "stored as infeasible, but the instance is feasible"
        return CheckVerdict.OK, "infeasible (checked)"
    if entry.meetings is None:
        return CheckVerdict.WRONG, f"{entry.status} value {entry.value!r} has no meetings to verify"
    verdict = verify(instance, kind, Solution.from_pairs(entry.meetings))
    if not verdict.ok:
        return CheckVerdict.WRONG, f"the stored meetings are not a solution: {verdict.violation}"
    assert entry.value is not None
    if abs(verdict.cost - entry.value) > 1e-12 * max(1.0, abs(entry.value)):
        return CheckVerdict.WRONG, (f"the stored value {entry.value!r} is not the verified cost "
                                    f"{verdict.cost!r} of its meetings")
    if entry.status is ReferenceStatus.OPTIMAL and entry.bound is not None and \
            entry.value - entry.bound > BOUND_TOLERANCE_REL * max(1.0, abs(entry.value)):
        return CheckVerdict.WRONG, f"optimal, but its bound {entry.bound!r} is below its value"
    return CheckVerdict.OK, f"{entry.status} {verdict.cost!r} (verified)"

