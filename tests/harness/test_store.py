"""The SQLite results store: WAL mode, one row per job key, clear errors on bad files."""

from __future__ import annotations

import sqlite3

import pytest

from orderbench.harness.jobs import HarnessError, Job
from orderbench.harness.outcome import JobOutcome, failure_record
from orderbench.harness.store import ResultStore, store_path
from orderbench.solution import Status


def _job(seed: int) -> Job:
    return Job(instance_name="i", instance_sha256="abc", instance_doc={}, n=3,
               problem="propagation", solver="s", solver_spec="s", options={"k": 1}, seed=seed,
               time_limit_s=1.0)


def test_store_is_wal_and_commits_each_job(tmp_path):
    """Another connection sees a job as soon as add_outcome returns (committed, WAL)."""
    with ResultStore(tmp_path) as store:
        run = store.start_run("cmd", 1, {})
        job = _job(0)
        store.add_outcome(run, JobOutcome(job, failure_record(job, Status.TIMEOUT, "m", 1.0),
                                          1.0, None, "w"))
        with sqlite3.connect(store_path(tmp_path)) as other:
            assert other.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
            assert other.execute("SELECT status, message FROM jobs").fetchall() == [("timeout", "m")]


def test_same_job_key_is_stored_once(tmp_path):
    """Storing a job again replaces its row: the store never holds a job twice."""
    with ResultStore(tmp_path) as store:
        run = store.start_run("cmd", 1, {})
        for status in (Status.TIMEOUT, Status.ERROR):
            job = _job(0)
            store.add_outcome(run, JobOutcome(job, failure_record(job, status, "", 0.0), 0.0,
                                              None, "w"))
        job = _job(1)
        store.add_outcome(run, JobOutcome(job, failure_record(job, Status.ERROR, "", 0.0), 0.0,
                                          None, "w"))
        assert store.count_jobs() == 2
        assert store.stored_keys() == {_job(0).key, _job(1).key}


def test_missing_or_foreign_files_are_one_line_errors(tmp_path):
    """No store, or a file that is not SQLite, gives a HarnessError naming the path."""
    with pytest.raises(HarnessError, match="no results store"):
        ResultStore(tmp_path / "nothing", create=False)
    store_path(tmp_path).write_bytes(b"this is not a database" * 100)
    with pytest.raises(HarnessError, match="not a results store"):
        ResultStore(tmp_path)
