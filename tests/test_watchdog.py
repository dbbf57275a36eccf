"""`orderbench solve` comes back from a solver that ignores its time limit (issue 11, point 3)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from orderbench.generate import generate
from orderbench.instance_io import write_instance
from orderbench.watchdog import EXIT_STATUS, watchdog

HANGS = Path(__file__).parent / "harness" / "solvers_for_tests.py"


def test_solve_on_a_hanging_solver_is_stopped_with_one_line(tmp_path):
    inst = write_instance(generate("uniform", 5, seed=0), tmp_path / "u5.json")
    proc = subprocess.run(
        [sys.executable, "-c", "import sys; from orderbench.cli import main; sys.exit(main())",
         "solve", str(inst), "--problem", "no-propagation",
         "--solver", f"{HANGS}:Hangs", "--time-limit", "0.5"],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == EXIT_STATUS
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "ignored its 0.5 s time limit" in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr


def test_a_block_that_ends_in_time_is_left_alone():
    with watchdog(30.0):
        total = sum(range(1000))
    assert total == 499500
