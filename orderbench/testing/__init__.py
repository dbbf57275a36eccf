"""The conformance kit: does a solver keep the contract of :mod:`orderbench.solver_api`?

In the manner of scikit-learn's ``check_estimator``: small named checks, chosen by the
solver's :class:`~orderbench.solver_api.SolverTags`, run on any solver, built-in or
third-party.

- :func:`check_solver` runs them all and returns a :class:`ConformanceReport`;
- :func:`parametrize_with_checks` turns them into pytest tests;
- ``orderbench check-solver NAME`` runs them from the command line.

The checks (see :data:`CHECK_NAMES` and ``docs/plugins.md``): ``protocol``,
``constructor_stores_params``, ``solver_pickles``, and per problem
``verified_on_families``, ``small_n``, ``infeasible_instance``, ``equal_orientations``,
``does_not_mutate_input``, ``deterministic``, ``matches_brute_force`` (exact),
``optimal_claims_true`` (heuristics), ``bound_not_above_cost``, ``result_pickles`` and
``honours_time_limit``.
"""

from orderbench.testing._support import CheckFailed, CheckSkipped
from orderbench.testing.checks import CHECK_NAMES, CHECKS, Check
from orderbench.testing.kit import BoundCheck, check_solver, run_check, solver_checks
from orderbench.testing.pytest_helpers import parametrize_with_checks
from orderbench.testing.report import CheckOutcome, CheckStatus, ConformanceError, ConformanceReport
from orderbench.testing.settings import KitSettings

__all__ = [
    "CHECKS", "CHECK_NAMES", "BoundCheck", "Check", "CheckFailed", "CheckOutcome",
    "CheckSkipped", "CheckStatus", "ConformanceError", "ConformanceReport", "KitSettings",
    "check_solver", "parametrize_with_checks", "run_check", "solver_checks",
]
