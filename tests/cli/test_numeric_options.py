"""Time limits, seeds, worker counts and grace periods out of range are one-line errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from orderbench.cli import main
from orderbench.generate import generate
from orderbench.instance_io import write_instance


@pytest.fixture
def instance_file(tmp_path: Path) -> Path:
    return write_instance(generate("uniform", 4, seed=0), tmp_path / "u4.json")


def _error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("orderbench: error: "), err
    return lines[0]


@pytest.mark.parametrize("limit", ["inf", "nan", "0", "-1"])
@pytest.mark.parametrize("command", ["solve", "reference"])
def test_time_limit_must_be_finite_and_positive(command, limit, instance_file, capsys):
    """solve / reference --time-limit inf, nan, 0, -1: exit 2 naming --time-limit."""
    args = [command, str(instance_file), "--time-limit", limit]
    if command == "solve":
        args += ["--problem", "no-propagation", "--solver", "greedy"]
    assert main(args) == 2
    assert "--time-limit" in _error_line(capsys)


def test_solve_rejects_a_negative_seed(instance_file, capsys):
    """solve --seed -1 is a usage error, not a solver error recorded as a result."""
    assert main(["solve", str(instance_file), "--problem", "propagation", "--solver",
                 "local-search", "--seed", "-1"]) == 2
    assert "--seed" in _error_line(capsys)


@pytest.mark.parametrize("extra, flag", [
    (["--time-limit", "inf"], "--time-limit"),
    (["--schedule-seed", "-1"], "--schedule-seed"),
    (["--workers", "0"], "--workers"),
    (["--grace", "nan"], "--grace"),
])
def test_run_rejects_out_of_range_numbers_before_starting(extra, flag, instance_file, tmp_path,
                                                           capsys):
    """run with inf limit, negative schedule seed, 0 workers or NaN grace: exit 2, no store."""
    results = tmp_path / "results"
    assert main(["run", "--instances", str(instance_file), "--solvers", "greedy",
                 "--results", str(results), "--no-progress", *extra]) == 2
    assert flag in _error_line(capsys)
    assert not (results / "orderbench.sqlite").exists()
