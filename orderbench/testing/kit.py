"""Running the conformance checks on one solver: :func:`check_solver`.

A solver is checked in two parts: checks of the object (protocol, constructor, pickling),
then, for every problem it supports, checks of what it returns.  Each check gets a fresh
clone of the solver, so no state of one check leaks into the next; if the solver cannot be
cloned (which the constructor check reports), the object itself is used.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from orderbench.problems import ProblemKind
from orderbench.solver_api import SolverTags, clone
from orderbench.testing._support import CheckFailed, CheckSkipped, describe_exception
from orderbench.testing.checks import CHECK_NAMES, CHECKS, Check, missing_dependencies
from orderbench.testing.report import CheckOutcome, CheckStatus, ConformanceReport
from orderbench.testing.settings import KitSettings

log = logging.getLogger(__name__)

#: Checks that look only at the solver object run even when optional dependencies are
#: missing (nothing is solved).
_OBJECT_CHECKS = frozenset(c.name for c in CHECKS if not c.per_problem)


@dataclass(frozen=True)
class BoundCheck:
    """One check for one problem, ready to run on a solver: ``bound_check(solver)``.

    Calling it returns when the check passes and raises :class:`CheckFailed` (an
    ``AssertionError``) with the reason when it fails, or :class:`CheckSkipped`.
    """

    check: Check
    problem: ProblemKind | None
    settings: KitSettings

    @property
    def name(self) -> str:
        return self.check.name

    @property
    def id(self) -> str:
        return self.name if self.problem is None else f"{self.name}[{self.problem}]"

    def __call__(self, solver: Any) -> None:
        tags = getattr(solver, "tags", None)
        if self.check.name not in _OBJECT_CHECKS:
            if not isinstance(tags, SolverTags):
                raise CheckSkipped("the solver has no valid tags (see the protocol check)")
            missing = missing_dependencies(tags)
            if missing:
                raise CheckSkipped(f"optional dependency not installed: {', '.join(missing)}")
        if isinstance(tags, SolverTags):
            reason = self.check.applies(tags)
            if reason is not None:
                raise CheckSkipped(reason)
        self.check.func(solver, self.problem, self.settings)

    def __repr__(self) -> str:
        return f"<check {self.id}>"


def _problems_of(solver: Any, problem: str | ProblemKind | None) -> list[ProblemKind]:
    tags = getattr(solver, "tags", None)
    supported = sorted(tags.problems) if isinstance(tags, SolverTags) else []
    if problem is None:
        return [ProblemKind(p) for p in supported]
    kind = ProblemKind(problem)
    if str(kind) not in supported:
        raise ValueError(f"{type(solver).__name__} does not solve {kind} problems "
                         f"(tags.problems = {supported})")
    return [kind]


def solver_checks(solver: Any, *, problem: str | ProblemKind | None = None,
                  quick: bool = False, settings: KitSettings | None = None,
                  checks: list[str] | None = None) -> list[BoundCheck]:
    """The checks :func:`check_solver` runs on ``solver``, in order.

    Parameters
    ----------
    solver : Solver
    problem : str, optional
        Check only this problem (default: every problem in ``solver.tags.problems``).
    quick : bool
        Use :meth:`KitSettings.quick` instead of :meth:`KitSettings.full`.
    settings : KitSettings, optional
        Overrides ``quick``.
    checks : list of str, optional
        Only the checks with these names.
    """
    settings = settings or (KitSettings.quick() if quick else KitSettings.full())
    if checks is not None:
        unknown = sorted(set(checks) - set(CHECK_NAMES))
        if unknown:
            raise ValueError(f"unknown checks {unknown}; checks are: {', '.join(CHECK_NAMES)}")
    problems = _problems_of(solver, problem)
    out = []
    for check in CHECKS:
        if checks is not None and check.name not in checks:
            continue
        kinds: list[ProblemKind | None] = list(problems) if check.per_problem else [None]
        out.extend(BoundCheck(check, kind, settings) for kind in kinds)
    return out


def expected_reason(bound: BoundCheck, expected: Mapping[str, str]) -> str | None:
    """The reason ``expected`` gives for this check: by id (``name[problem]``) or name."""
    if bound.id in expected:
        return expected[bound.id]
    return expected.get(bound.name)


def validate_expected(expected: Mapping[str, str]) -> None:
    """Reject keys that name no check (a typo would silently expect nothing)."""
    for key in expected:
        name = key.partition("[")[0]
        if name not in CHECK_NAMES:
            raise ValueError(f"expected_failed_checks: no check named {name!r}; checks are: "
                             f"{', '.join(CHECK_NAMES)}")


def _fresh(solver: Any) -> Any:
    try:
        return clone(solver)
    except Exception:  # noqa: BLE001 - the constructor check reports why
        return solver


def run_check(bound: BoundCheck, solver: Any, expected: str | None = None) -> CheckOutcome:
    """Run one check and turn its result into an outcome (never raises for a solver's
    fault: a crash inside a check is a failure with the exception as reason)."""
    subject = solver if bound.problem is None else _fresh(solver)
    start = time.perf_counter()
    try:
        bound(subject)
    except CheckSkipped as exc:
        status, reason = CheckStatus.SKIPPED, str(exc)
    except CheckFailed as exc:
        status, reason = CheckStatus.FAILED, str(exc)
    except Exception as exc:  # noqa: BLE001 - e.g. get_params() raising inside a check
        status, reason = CheckStatus.FAILED, f"the check crashed: {describe_exception(exc)}"
    else:
        status, reason = CheckStatus.PASSED, ""
    elapsed = time.perf_counter() - start
    if expected is not None:
        if status is CheckStatus.FAILED:
            status = CheckStatus.XFAIL
        elif status is CheckStatus.PASSED:
            status = CheckStatus.XPASS
    log.info("check %s: %s %s", bound.id, status, reason)
    return CheckOutcome(check=bound.id, name=bound.name,
                        problem=None if bound.problem is None else str(bound.problem),
                        status=status, reason=reason, expected_reason=expected or "",
                        duration_s=elapsed)


def check_solver(solver: Any, *, problem: str | ProblemKind | None = None, quick: bool = False,
                 expected_failed_checks: Mapping[str, str] | None = None,
                 checks: list[str] | None = None,
                 settings: KitSettings | None = None) -> ConformanceReport:
    """Run the conformance kit on a solver and report every check.

    Parameters
    ----------
    solver : Solver or solver class
        A configured solver object (a class is instantiated with its defaults).
    problem : str, optional
        Check only this problem kind (default: every kind the tags name).
    quick : bool
        Smaller instances and shorter limits (a few seconds per solver).
    expected_failed_checks : dict, optional
        ``{check: reason}`` for known gaps; ``check`` is a name (every problem) or
        ``name[problem]``.  Such a failure is reported as ``xfail``, a pass as ``xpass``.
    checks : list of str, optional
        Run only the checks with these names (see :data:`CHECK_NAMES`).
    settings : KitSettings, optional
        Sizes and limits; overrides ``quick``.

    Returns
    -------
    ConformanceReport
        ``report.ok`` is False when a check failed; ``report.raise_if_failed()`` raises.

    Raises
    ------
    ValueError
        Unknown check names, or a problem the solver does not support.

    Examples
    --------
    >>> from orderbench.testing import check_solver
    >>> report = check_solver(MySolver(), quick=True)       # doctest: +SKIP
    >>> print(report.format_table())                        # doctest: +SKIP
    """
    if isinstance(solver, type):
        solver = solver()
    expected = dict(expected_failed_checks or {})
    validate_expected(expected)
    report = ConformanceReport(solver=_label(solver), solver_class=_class_path(type(solver)),
                               quick=quick if settings is None else settings.quick_mode)
    for bound in solver_checks(solver, problem=problem, quick=quick, settings=settings,
                               checks=checks):
        report.outcomes.append(run_check(bound, solver, expected_reason(bound, expected)))
    return report


def _label(solver: Any) -> str:
    try:
        return repr(solver)
    except Exception:  # noqa: BLE001 - a broken get_params must not hide the report
        return type(solver).__name__


def _class_path(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"
