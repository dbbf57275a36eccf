"""`orderbench check-solver` runs the checks isolated: exits, crashes, hangs and memory
blow-ups of the solver are failures with a reason, never a silent pass (issue 11, point 3)."""

from __future__ import annotations

from pathlib import Path

import pytest

from orderbench.cli import main

KIT_SOLVERS = Path(__file__).with_name("kit_solvers.py")


@pytest.mark.parametrize(("cls", "needle"), [
    ("ExitsCleanly", "exit status 0"),
    ("HardExit", "exit status 1"),
    ("Segfaults", "signal SIGSEGV"),
    ("HangsForever", "did not finish within its 3 s limit"),
    ("EatsMemory", "MemoryError"),
])
def test_a_solver_that_ends_or_blocks_the_checker_fails_with_the_reason(cls, needle, capsys):
    status = main(["check-solver", f"{KIT_SOLVERS}:{cls}", "--quick", "--check", "small_n",
                   "--check", "protocol", "--check-time-limit", "3", "--memory-limit", "700"])
    out = capsys.readouterr().out
    assert status == 1, out
    assert needle in out and "FAILED: 1 check(s) failed" in out
    # The checks after the one that killed its process still ran, in a fresh process.
    assert "protocol" in out


def test_an_isolated_failure_can_be_expected(capsys):
    status = main(["check-solver", f"{KIT_SOLVERS}:HardExit", "--quick", "--check", "small_n",
                   "--expect-fail", "small_n=exits", "--check-time-limit", "30"])
    out = capsys.readouterr().out
    assert status == 0 and "XFAIL" in out


def test_check_time_limit_must_be_positive(capsys):
    assert main(["check-solver", f"{KIT_SOLVERS}:HardExit", "--check-time-limit", "0"]) == 2
    assert "--check-time-limit" in capsys.readouterr().err
