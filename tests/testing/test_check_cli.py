"""`orderbench check-solver`: the table, reasons and exit status."""

from __future__ import annotations

from pathlib import Path

import pytest

from orderbench.cli import main

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
BROKEN = f"{EXAMPLES / 'broken_solver.py'}:BrokenSolver"
GOOD = (f"{EXAMPLES / 'orderbench-example-solver/src/orderbench_example_solver/solver.py'}"
        ":RandomRestartNearestNeighbour")


def test_broken_file_solver_fails_with_reasons(capsys):
    """A failing solver exits 1 and the table gives the reason of each failure."""
    status = main(["check-solver", BROKEN, "--quick", "--check", "small_n",
                   "--check", "does_not_mutate_input", "--check", "protocol"])
    out = capsys.readouterr().out
    assert status == 1
    assert "small_n[no-propagation]" in out and "solve() raised IndexError" in out
    assert "instance.meta changed during solve()" in out
    assert "FAILED: 2 check(s) failed" in out


def test_expected_failures_make_it_pass(capsys):
    """--expect-fail turns the known failures into XFAIL and the exit status into 0."""
    status = main(["check-solver", BROKEN, "--quick", "--check", "small_n",
                   "--expect-fail", "small_n=crashes on n = 2"])
    out = capsys.readouterr().out
    assert status == 0 and "XFAIL" in out and "crashes on n = 2" in out


def test_good_file_solver_passes_for_one_problem(capsys):
    """--problem limits the run; a conformant solver exits 0 with no failure rows."""
    status = main(["check-solver", GOOD, "--quick", "--problem", "propagation",
                   "--option", "restarts=3"])
    out = capsys.readouterr().out
    assert status == 0
    assert "RandomRestartNearestNeighbour(restarts=3, candidates=2)" in out
    assert "[no-propagation]" not in out and "FAILED" not in out


@pytest.mark.parametrize(("argv", "needle"), [
    (["check-solver", "no-such-solver"], "no solver named 'no-such-solver'"),
    (["check-solver", "nowhere/missing.py:Cls"], "no such solver file"),
    (["check-solver", BROKEN, "--check", "no_such_check"], "unknown checks"),
    (["check-solver", BROKEN, "--expect-fail", "small_n"], "must be CHECK=REASON"),
    (["check-solver", BROKEN, "--option", "nope=1"], "has no option 'nope' (its options: passes"),
    (["check-solver", BROKEN, "--problem", "propagation"], "does not solve propagation"),
])
def test_bad_input_is_one_line_error(capsys, argv, needle):
    """Bad names, files, checks and options give one error line and exit status 2."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
