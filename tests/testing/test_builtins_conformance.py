"""Every registered built-in solver passes the quick conformance kit.

Parametrised over the entries of ``solvers.BUILTIN_SOLVERS`` as they are when the tests
run (read without importing anything, so one broken built-in fails only its own test).
An empty registry collects no test here; a registered built-in that breaks the contract
fails with the kit's table of reasons.
"""

from __future__ import annotations

import pytest

from orderbench.registry import builtin_entries, solver_class_problem
from orderbench.testing import check_solver


def _unique_targets():
    seen = {}
    for entry in builtin_entries():
        seen.setdefault(entry.target, entry)
    return list(seen.values())


@pytest.mark.parametrize("entry", _unique_targets(), ids=lambda e: f"{e.name}:{e.target}")
def test_builtin_passes_quick_kit(entry):
    """The built-in imports, is a solver, and passes every applicable quick check."""
    cls = entry.load()
    problem = solver_class_problem(cls)
    assert problem is None, f"{entry.target} is not a solver class: {problem}"
    assert cls.name == entry.name, (f"{entry.target} is registered as {entry.name!r} but its "
                                    f"name attribute is {cls.name!r}")
    report = check_solver(cls(), quick=True)
    assert report.ok, f"{report.summary()}\n{report.format_table()}"
