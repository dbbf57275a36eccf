"""``parametrize_with_checks``: the conformance kit as parametrised pytest tests."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

from orderbench.testing._support import CheckSkipped
from orderbench.testing.kit import BoundCheck, expected_reason, solver_checks, validate_expected

Expected = Mapping[str, str] | Callable[[Any], Mapping[str, str] | None] | None


class PytestCheck:
    """A check as a pytest test body: ``check(solver)`` skips with pytest when the check
    does not apply, and otherwise behaves like the :class:`BoundCheck`."""

    def __init__(self, bound: BoundCheck) -> None:
        self.bound = bound

    def __call__(self, solver: Any) -> None:
        import pytest

        try:
            self.bound(solver)
        except CheckSkipped as exc:
            pytest.skip(str(exc))

    def __repr__(self) -> str:
        return repr(self.bound)


def parametrize_with_checks(solvers: Iterable[Any], *, quick: bool = True,
                            expected_failed_checks: Expected = None) -> Any:
    """A ``pytest.mark.parametrize`` over every (solver, check) pair of the kit.

    Parameters
    ----------
    solvers : iterable of Solver
        Configured solver objects.
    quick : bool
        Quick settings (the default here: test suites should stay fast).
    expected_failed_checks : dict or callable, optional
        ``{check: reason}`` for every solver, or a function ``solver -> dict`` (or None).
        Those checks are marked ``xfail`` (not strict: an unexpected pass shows as XPASS).

    Examples
    --------
    ::

        from orderbench.testing import parametrize_with_checks

        @parametrize_with_checks([MySolver(), MySolver(restarts=1)])
        def test_conformance(solver, check):
            check(solver)
    """
    import pytest

    params = []
    for solver in solvers:
        expected = (expected_failed_checks(solver) if callable(expected_failed_checks)
                    else expected_failed_checks) or {}
        validate_expected(expected)
        for bound in solver_checks(solver, quick=quick):
            reason = expected_reason(bound, expected)
            marks = [pytest.mark.xfail(reason=reason, strict=False)] if reason else []
            params.append(pytest.param(solver, PytestCheck(bound), marks=marks,
                                       id=f"{_solver_id(solver)}-{bound.id}"))
    return pytest.mark.parametrize("solver, check", params)


def _solver_id(solver: Any) -> str:
    name = getattr(solver, "name", "") or type(solver).__name__
    try:
        params = solver.get_params()
    except Exception:  # noqa: BLE001 - a broken get_params still gets an id
        params = {}
    args = ",".join(f"{k}={v!r}" for k, v in params.items())
    return f"{name}({args})" if len(args) <= 40 else f"{name}({args[:37]}...)"
