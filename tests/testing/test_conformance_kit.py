"""The conformance kit itself: each check passes a good solver and fails the bug it names."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import time
from pathlib import Path

import pytest
from kit_solvers import (
    BoastfulHeuristic,
    Exhaustive,
    NanBound,
    NeedsMissingPackage,
    PlainProtocolSolver,
    ReturnsDict,
    Sleeper,
    WrongExact,
)

from orderbench.registry import load_file_solver
from orderbench.testing import (
    CHECK_NAMES,
    CheckStatus,
    ConformanceError,
    KitSettings,
    check_solver,
    solver_checks,
)

BROKEN_SPEC = f"{Path(__file__).resolve().parents[2] / 'examples' / 'broken_solver.py'}:BrokenSolver"


def _load_broken():
    return load_file_solver(BROKEN_SPEC)[1]


@pytest.fixture(scope="module")
def broken_report():
    """The quick kit on examples/broken_solver.py (run once: it sleeps past a limit)."""
    return check_solver(_load_broken()(), quick=True)


@pytest.fixture(scope="module")
def exhaustive_report():
    return check_solver(Exhaustive(), quick=True)


def test_exact_solver_passes_every_applicable_check(exhaustive_report):
    """A correct exact solver passes everything except the heuristic-only check (skipped)."""
    statuses = {o.check: o.status for o in exhaustive_report.outcomes}
    assert exhaustive_report.ok, exhaustive_report.format_table()
    assert statuses["optimal_claims_true[no-propagation]"] is CheckStatus.SKIPPED
    assert statuses["matches_brute_force[propagation]"] is CheckStatus.PASSED
    assert statuses["bound_not_above_cost[no-propagation]"] is CheckStatus.PASSED
    assert all(s is not CheckStatus.FAILED for s in statuses.values())


def test_checks_run_per_supported_problem(exhaustive_report):
    """Object checks run once, every other check once per problem in tags.problems."""
    ids = [o.check for o in exhaustive_report.outcomes]
    assert ids.count("protocol") == 1
    assert "small_n[no-propagation]" in ids and "small_n[propagation]" in ids
    assert len(ids) == 3 + 2 * (len(CHECK_NAMES) - 3)


@pytest.mark.parametrize(("check", "needle"), [
    ("constructor_stores_params", "stores passes=2, but the default is 1"),
    ("constructor_stores_params", "sets attributes that are not options: _cache"),
    ("small_n[no-propagation]", "solve() raised IndexError"),
    ("infeasible_instance[no-propagation]", "expected status infeasible, got invalid"),
    ("does_not_mutate_input[no-propagation]", "instance.meta changed"),
    ("deterministic[no-propagation]", "a fresh clone gave"),
    ("matches_brute_force[no-propagation]", "the brute-force optimum is"),
    ("bound_not_above_cost[no-propagation]", "exceeds the verified cost"),
    ("result_pickles[no-propagation]", "pickling the SolverResult failed"),
    ("honours_time_limit[no-propagation]", "with time_limit_s=1"),
])
def test_broken_example_fails_with_clear_reasons(broken_report, check, needle):
    """Every deliberate bug of examples/broken_solver.py is a failed check naming it."""
    outcome = broken_report.outcome(check)
    assert outcome.status is CheckStatus.FAILED
    assert needle in outcome.reason


def test_broken_example_passes_what_it_does_right(broken_report):
    """The bugs do not spill over: the checks of what the broken solver gets right pass."""
    for check in ("protocol", "solver_pickles", "verified_on_families[no-propagation]",
                  "equal_orientations[no-propagation]"):
        assert broken_report.outcome(check).status is CheckStatus.PASSED, check
    assert not broken_report.ok


def test_report_table_json_and_raise(broken_report):
    """The table lists each failure's reason, JSON round-trips, raise_if_failed raises."""
    table = broken_report.format_table()
    assert "FAILED" in table and "instance.meta changed" in table
    doc = json.loads(json.dumps(broken_report.to_dict()))
    assert doc["ok"] is False and doc["counts"]["failed"] == len(broken_report.failures)
    with pytest.raises(ConformanceError, match="does_not_mutate_input"):
        broken_report.raise_if_failed()


def test_expected_failures_become_xfail_and_unexpected_passes_xpass():
    """expected_failed_checks turns a failure into xfail and a pass into xpass (not failed)."""
    report = check_solver(WrongExact(), quick=True, checks=["matches_brute_force", "small_n"],
                          expected_failed_checks={"matches_brute_force": "swaps two meetings",
                                                  "small_n[no-propagation]": "stale entry"})
    mbf = report.outcome("matches_brute_force[no-propagation]")
    assert mbf.status is CheckStatus.XFAIL and mbf.expected_reason == "swaps two meetings"
    assert "claims optimal at cost" in mbf.reason
    assert report.outcome("small_n[no-propagation]").status is CheckStatus.XPASS
    assert report.ok and [o.check for o in report.unexpected_passes] == ["small_n[no-propagation]"]


def test_unknown_expected_check_is_rejected():
    """A typo in expected_failed_checks is an error, not a silently ignored entry."""
    with pytest.raises(ValueError, match="no check named 'matches_brute_forc'"):
        check_solver(Exhaustive(), quick=True, expected_failed_checks={"matches_brute_forc": "x"})


def test_heuristic_claiming_optimal_wrongly_fails():
    """A heuristic that says 'optimal' above the optimum fails optimal_claims_true."""
    report = check_solver(BoastfulHeuristic(), quick=True, checks=["optimal_claims_true"])
    outcome = report.outcome("optimal_claims_true[no-propagation]")
    assert outcome.status is CheckStatus.FAILED
    assert "brute-force optimum" in outcome.reason


def test_wrong_return_type_is_named():
    """solve() returning something else than a SolverResult is reported as such."""
    report = check_solver(ReturnsDict(), quick=True, checks=["small_n"])
    assert "returned dict, not a SolverResult" in report.outcome("small_n[no-propagation]").reason


def test_missing_optional_dependency_skips_solving_checks():
    """A solver whose optional dependency is absent is skipped, naming the package."""
    assert importlib.util.find_spec("orderbench_no_such_package") is None
    report = check_solver(NeedsMissingPackage(), quick=True)
    assert report.outcome("protocol").status is CheckStatus.PASSED
    small = report.outcome("small_n[no-propagation]")
    assert small.status is CheckStatus.SKIPPED and "orderbench_no_such_package" in small.reason


def test_problem_option_restricts_and_validates():
    """problem= checks one problem only; a problem the tags do not name is an error."""
    ids = [b.id for b in solver_checks(Exhaustive(), problem="propagation", quick=True)]
    assert "small_n[propagation]" in ids and "small_n[no-propagation]" not in ids
    with pytest.raises(ValueError, match="does not solve propagation"):
        solver_checks(WrongExact(), problem="propagation")


def test_a_class_is_instantiated_with_defaults():
    """check_solver accepts a class and checks its default-constructed instance."""
    report = check_solver(Exhaustive, quick=True, checks=["protocol"])
    assert report.solver == "Exhaustive(note='')" and report.ok


def test_full_settings_are_a_superset_of_quick():
    """The full mode checks at least as many and as large instances as the quick mode."""
    quick, full = KitSettings.quick(), KitSettings.full()
    assert len(full.brute_force_specs) > len(quick.brute_force_specs)
    assert full.family_n >= quick.family_n
    assert all(s.n <= 6 for s in full.brute_force_specs)
    assert full.limit_check_time_limit_s >= quick.limit_check_time_limit_s


def test_the_guide_example_passes(tmp_path):
    """The solver shown in docs/plugins.md is conformant as printed."""
    import re

    guide = (Path(__file__).resolve().parents[2] / "docs" / "plugins.md").read_text()
    code = next(c for c in re.findall(r"```python\n(.*?)```", guide, re.DOTALL) if "class " in c)
    path = tmp_path / "guide_solver.py"
    path.write_text(code)
    cls = load_file_solver(f"{path}:RandomOrder")[1]
    report = check_solver(cls(), quick=True)
    assert report.ok, report.format_table()


def test_a_solver_that_never_returns_is_abandoned():
    """The time-limit check gives up on a solver far past its limit instead of hanging."""
    settings = dataclasses.replace(KitSettings.quick(), limit_check_time_limit_s=0.1,
                                   limit_slack_s=0.1, limit_abandon_s=0.3)
    start = time.perf_counter()
    report = check_solver(Sleeper(sleep_s=3.0), settings=settings, checks=["honours_time_limit"])
    assert time.perf_counter() - start < 2.5
    outcome = report.outcome("honours_time_limit[no-propagation]")
    assert outcome.status is CheckStatus.FAILED and "(abandoned)" in outcome.reason


def test_nan_bound_is_not_a_bound():
    """A NaN bound (which compares False with everything) fails the bound check."""
    report = check_solver(NanBound(), quick=True, checks=["bound_not_above_cost"],
                          problem="no-propagation")
    outcome = report.outcome("bound_not_above_cost[no-propagation]")
    assert outcome.status is CheckStatus.FAILED and "not a finite number" in outcome.reason


def test_a_protocol_only_solver_without_base_class_passes():
    """The kit needs only the Solver protocol, not BaseSolver."""
    report = check_solver(PlainProtocolSolver(reverse=True), quick=True)
    assert report.ok, report.format_table()


def test_a_limit_ignored_is_caught_on_the_busiest_machine(monkeypatch):
    """At the largest load stretch only the overhead beyond the limit is stretched, so the
    broken example (sleeping 3 L + 3 s) still fails the time-limit check: the check cannot
    pass for a solver that ignores its limit, however busy the machine is."""
    import orderbench.testing.settings as kit_settings

    monkeypatch.setattr(kit_settings.os, "getloadavg", lambda: (1000.0, 1000.0, 1000.0))
    assert kit_settings.load_stretch() == kit_settings.MAX_LOAD_STRETCH
    quick = KitSettings.quick()
    overhead_s = quick.limit_check_time_limit_s * (quick.limit_factor - 1) + quick.limit_slack_s
    assert quick.allowed_s(quick.limit_check_time_limit_s) == pytest.approx(
        quick.limit_check_time_limit_s + overhead_s * kit_settings.MAX_LOAD_STRETCH)
    report = check_solver(_load_broken()(), quick=True, checks=["honours_time_limit"],
                          problem="no-propagation")
    outcome = report.outcome("honours_time_limit[no-propagation]")
    assert outcome.status is CheckStatus.FAILED and "with time_limit_s=1" in outcome.reason
    assert "(abandoned)" not in outcome.reason
