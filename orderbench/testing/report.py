"""Outcomes of conformance checks and the report :func:`~orderbench.testing.check_solver` returns."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from enum import StrEnum
from typing import Any


class CheckStatus(StrEnum):
    """How one check ended.

    ``XFAIL`` is a failure listed in ``expected_failed_checks``; ``XPASS`` is a check listed
    there that passed after all (the list is out of date).
    """

    PASSED = "passed"
    FAILED = "failed"
    XFAIL = "xfail"
    XPASS = "xpass"
    SKIPPED = "skipped"


@dataclass(frozen=True)
class CheckOutcome:
    """One check run on one solver.

    Attributes
    ----------
    check : str
        The check's id, ``name`` or ``name[problem]``.
    name : str
        The check's name (the key of ``expected_failed_checks``).
    problem : str or None
        The problem kind checked, or None for checks of the solver object itself.
    status : CheckStatus
    reason : str
        Why it failed or was skipped (empty when passed).
    expected_reason : str
        The reason given in ``expected_failed_checks`` (XFAIL and XPASS only).
    duration_s : float
        Wall-clock time of the check.
    """

    check: str
    name: str
    problem: str | None
    status: CheckStatus
    reason: str = ""
    expected_reason: str = ""
    duration_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["status"] = str(self.status)
        return d


class ConformanceError(AssertionError):
    """A solver failed conformance checks; the message lists each failure and its reason."""


@dataclass
class ConformanceReport:
    """Every check run on one solver, in order.

    ``ok`` is False exactly when some check failed; expected failures (``xfail``) do not
    count, and unexpected passes (``xpass``) are listed but do not fail the report.
    """

    solver: str
    solver_class: str
    quick: bool
    outcomes: list[CheckOutcome] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.failures

    @property
    def failures(self) -> list[CheckOutcome]:
        return [o for o in self.outcomes if o.status is CheckStatus.FAILED]

    @property
    def unexpected_passes(self) -> list[CheckOutcome]:
        return [o for o in self.outcomes if o.status is CheckStatus.XPASS]

    def outcome(self, check: str) -> CheckOutcome:
        """The outcome of the check with this id (``name`` or ``name[problem]``)."""
        for o in self.outcomes:
            if o.check == check:
                return o
        raise KeyError(f"no check {check!r} in this report; checks: "
                       f"{', '.join(o.check for o in self.outcomes)}")

    def counts(self) -> dict[str, int]:
        out = {str(s): 0 for s in CheckStatus}
        for o in self.outcomes:
            out[str(o.status)] += 1
        return out

    def summary(self) -> str:
        """One line: counts per status and the total time."""
        parts = [f"{v} {k}" for k, v in self.counts().items() if v]
        total = sum(o.duration_s for o in self.outcomes)
        return f"{self.solver}: {', '.join(parts) or 'no checks'} in {total:.1f} s"

    def format_table(self) -> str:
        """A fixed-width table: check, result, time and the reason of every non-pass."""
        width = max([len("check")] + [len(o.check) for o in self.outcomes])
        lines = [f"{'check':<{width}}  {'result':<7}  {'time':>6}  reason",
                 f"{'-' * width}  {'-' * 7}  {'-' * 6}  {'-' * 6}"]
        for o in self.outcomes:
            reason = o.reason
            if o.status is CheckStatus.XFAIL:
                reason = f"expected: {o.expected_reason} (got: {o.reason})"
            elif o.status is CheckStatus.XPASS:
                reason = f"listed as expected to fail ({o.expected_reason}) but passed"
            lines.append(f"{o.check:<{width}}  {str(o.status).upper():<7}  "
                         f"{o.duration_s:>5.2f}s  {reason}".rstrip())
        return "\n".join(lines)

    def raise_if_failed(self) -> None:
        """Raise :class:`ConformanceError` listing every failed check."""
        if self.failures:
            lines = [f"{o.check}: {o.reason}" for o in self.failures]
            raise ConformanceError(f"{self.solver} failed {len(lines)} conformance check(s):\n  "
                                   + "\n  ".join(lines))

    def to_dict(self) -> dict[str, Any]:
        return {"solver": self.solver, "solver_class": self.solver_class, "quick": self.quick,
                "ok": self.ok, "counts": self.counts(),
                "outcomes": [o.to_dict() for o in self.outcomes]}
