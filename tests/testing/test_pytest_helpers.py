"""parametrize_with_checks: one pytest parameter per (solver, check), xfail marks, ids."""

from __future__ import annotations

import pytest
from kit_solvers import Exhaustive, WrongExact

from orderbench.testing import CheckFailed, parametrize_with_checks


def _params(mark):
    assert mark.name == "parametrize" and mark.args[0] == "solver, check"
    return mark.args[1]


def test_one_parameter_per_solver_and_check():
    """Each solver contributes every check id, prefixed by its name and options."""
    params = _params(parametrize_with_checks([Exhaustive(), WrongExact()]).mark)
    ids = [p.id for p in params]
    assert "test-exhaustive(note='')-small_n[propagation]" in ids
    assert "test-wrong-exact(note='')-matches_brute_force[no-propagation]" in ids
    assert len(ids) == len(set(ids))


def test_expected_failures_are_non_strict_xfail():
    """Listed checks carry a non-strict xfail mark (an unexpected pass shows as XPASS)."""
    mark = parametrize_with_checks(
        [WrongExact()], expected_failed_checks={"matches_brute_force": "swaps two meetings"}).mark
    marked = {p.id: p.marks for p in _params(mark) if p.marks}
    assert list(marked) == ["test-wrong-exact(note='')-matches_brute_force[no-propagation]"]
    (xfail,) = next(iter(marked.values()))
    assert xfail.name == "xfail" and xfail.kwargs == {"reason": "swaps two meetings",
                                                      "strict": False}


def test_expected_failures_may_depend_on_the_solver():
    """A callable maps each solver to its own expected failures."""
    mark = parametrize_with_checks(
        [Exhaustive(), WrongExact()],
        expected_failed_checks=lambda s: {"small_n": "x"} if isinstance(s, WrongExact) else None,
    ).mark
    marked = [p.id for p in _params(mark) if p.marks]
    assert marked == ["test-wrong-exact(note='')-small_n[no-propagation]"]


def test_a_parameter_check_raises_assertion_with_the_reason():
    """The check object of a failing check raises CheckFailed, an AssertionError."""
    params = _params(parametrize_with_checks([WrongExact()]).mark)
    solver, check = next(p.values for p in params if p.id.endswith("matches_brute_force[no-propagation]"))
    with pytest.raises(AssertionError, match="claims optimal at cost") as info:
        check(solver)
    assert isinstance(info.value, CheckFailed)


def test_a_check_that_does_not_apply_skips():
    """A check whose tags exclude the solver calls pytest.skip with the reason."""
    params = _params(parametrize_with_checks([WrongExact()]).mark)
    solver, check = next(p.values for p in params if p.id.endswith("optimal_claims_true[no-propagation]"))
    with pytest.raises(pytest.skip.Exception, match="exact solvers are held to"):
        check(solver)
