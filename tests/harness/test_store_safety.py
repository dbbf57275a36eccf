"""One live run per store, and a way to retry errors (issue 11, points 4 and 5)."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from harness_helpers import spec

from orderbench.harness.local import WorkerSettings
from orderbench.harness.lock import LOCK_FILENAME, StoreBusyError, run_lock
from orderbench.harness.run import RunConfig, run_benchmark
from orderbench.harness.store import store_path

FAST = WorkerSettings(grace_s=0.5, warmup=False)


def _config(instances: Path, results: Path, solvers: list[str], **kw) -> RunConfig:
    return RunConfig(instances=[str(instances)], solvers=[spec(s) for s in solvers],
                     results_dir=str(results), workers=1, time_limit_s=2.0, progress=False,
                     settings=FAST, problems=["no-propagation"], **kw)


def _statuses(results: Path) -> list[tuple[str, int]]:
    with sqlite3.connect(store_path(results)) as conn:
        return conn.execute("SELECT status, run_id FROM jobs ORDER BY job_key").fetchall()


def test_a_second_live_run_on_the_same_store_is_refused(small_set, tmp_path):
    results = tmp_path / "results"
    with run_lock(results):  # stands for a live run
        with pytest.raises(StoreBusyError, match=f"pid {os.getpid()}.*another --results"):
            run_benchmark(_config(small_set, results, ["InOrder"]))
    assert not store_path(results).exists()
    assert run_benchmark(_config(small_set, results, ["InOrder"])).jobs_run == 4


def test_a_killed_run_does_not_leave_the_store_locked(tmp_path):
    """The lock dies with its holder, even by SIGKILL (the file stays, harmlessly)."""
    results = tmp_path / "results"
    code = textwrap.dedent(f"""
        import sys, time
        from orderbench.harness.lock import run_lock
        with run_lock({str(results)!r}):
            print("locked", flush=True)
            time.sleep(600)
    """)
    holder = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(StoreBusyError, match=f"pid {holder.pid}"):
            with run_lock(results):
                pass
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=60)
    with run_lock(results) as path:
        assert path.name == LOCK_FILENAME


def test_a_planted_symlink_at_the_lock_is_replaced_not_followed(tmp_path):
    results = tmp_path / "results"
    results.mkdir()
    outside = tmp_path / "outside.txt"
    outside.write_text("keep me")
    (results / LOCK_FILENAME).symlink_to(outside)
    with run_lock(results) as path:
        assert not path.is_symlink()
    assert outside.read_text() == "keep me"


def test_resume_retry_errors_runs_stored_errors_again(small_set, tmp_path):
    results = tmp_path / "results"
    run_benchmark(_config(small_set, results, ["Raises", "InOrder"]))
    first = _statuses(results)
    assert sorted({s for s, _ in first}) == ["error", "feasible"]
    plain = run_benchmark(_config(small_set, results, ["Raises", "InOrder"], resume=True))
    assert plain.jobs_run == 0
    retry = run_benchmark(_config(small_set, results, ["Raises", "InOrder"], resume=True,
                                  retry_errors=True))
    errors = sum(1 for s, _ in first if s == "error")
    assert retry.jobs_run == errors == 4
    after = _statuses(results)
    assert len(after) == len(first)  # replaced, never duplicated
    assert {run for s, run in after if s == "error"} == {retry.run_id}
    assert {run for s, run in after if s == "feasible"} == {1}


def test_cli_retry_errors_needs_resume(small_set, tmp_path, capsys):
    from orderbench.cli import main

    assert main(["run", "--instances", str(small_set), "--solvers", "greedy", "--results",
                 str(tmp_path / "r"), "--no-progress", "--retry-errors"]) == 2
    assert "--retry-errors needs --resume" in capsys.readouterr().err
