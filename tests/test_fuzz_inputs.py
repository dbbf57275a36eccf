"""The fuzzing script (benchmarks/fuzz_inputs.py) runs in CI: zero tracebacks, zero hangs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
SCRIPT = REPO_ROOT / "benchmarks" / "fuzz_inputs.py"

sys.path.insert(0, str(SCRIPT.parent))
import fuzz_inputs  # noqa: E402  (a script, not a package)


def test_fuzzing_the_cli_finds_no_traceback_and_no_hang(tmp_path):
    """A bounded run (the budget stops new cases; a hang ends the process with its stack)."""
    out = tmp_path / "fuzz.md"
    proc = subprocess.run([sys.executable, str(SCRIPT), "--time-budget", "25", "--seed", "11",
                           "--case-timeout", "90", "--out", str(out)],
                          capture_output=True, text=True, cwd=REPO_ROOT, timeout=400)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    table = out.read_text()
    all_row = next(line for line in table.splitlines() if line.startswith("| all |"))
    cases, failures = (int(c) for c in all_row.strip("|").split("|")[1:3])
    assert cases >= 20 and failures == 0


@pytest.mark.parametrize("argv, needle", [
    (["info", "/nonexistent.json"], ""),
    (["verify", "/nonexistent.json", "/nonexistent.json"], ""),
])
def test_a_refusal_keeps_the_rule(argv, needle):
    assert fuzz_inputs.run_case(fuzz_inputs.Case("t", argv)) == needle


def test_the_rule_catches_a_traceback(monkeypatch):
    """The checker itself: an exception escaping main() is reported, not swallowed."""
    import orderbench.cli

    def broken(argv):
        raise ZeroDivisionError("planted")

    monkeypatch.setattr(orderbench.cli, "main", broken)
    assert "ZeroDivisionError: planted" in fuzz_inputs.run_case(fuzz_inputs.Case("t", ["info"]))
