"""Bad input found by the user-side audit: each case is one error line and exit status 2
(never a traceback, a hang or a silent no-op), and nothing is started or written first."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from orderbench.cli import main
from orderbench.generate import generate
from orderbench.instance_io import write_instance


@pytest.fixture
def instance_file(tmp_path: Path) -> Path:
    return write_instance(generate("uniform", 5, seed=0), tmp_path / "u5.json")


def _status(argv: list[str]) -> int:
    """main's exit status, argparse's own usage errors (SystemExit) included."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code)


def _error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [line for line in err.strip().splitlines() if not line.startswith(("usage:", " "))]
    assert len(lines) == 1 and ": error: " in lines[0], err
    return lines[0]


# --- run ----------------------------------------------------------------------------------

def test_run_refuses_a_huge_worker_count_before_starting(instance_file, tmp_path, capsys):
    """--workers 100000 used to start 100,000 interpreters (the machine's load went to 86)."""
    results = tmp_path / "r"
    assert main(["run", "--instances", str(instance_file), "--solvers", "greedy",
                 "--results", str(results), "--no-progress", "--workers", "100000"]) == 2
    assert "--workers must be an integer in [1, 1024]" in _error_line(capsys)
    assert not (results / "orderbench.sqlite").exists()


def test_more_workers_than_jobs_starts_one_process_per_job(monkeypatch):
    """prestart keeps to the jobs it is told of: 1000 workers for 2 jobs spawn 2."""
    from orderbench.harness.local import LocalExecutor

    spawned = []
    executor = LocalExecutor(1000)
    monkeypatch.setattr(executor, "_spawn", lambda: spawned.append(1) or executor._pool.append(1))
    executor.prestart(2)
    assert len(spawned) == 2
    executor._pool.clear()
    executor.prestart()  # without a job count: every worker, as before
    assert len(spawned) == 2 + 1000
    executor._pool.clear()
