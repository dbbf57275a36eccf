"""Finished jobs: typed records from the worker to the store, and who imports whom."""

from __future__ import annotations

import ast
import dataclasses
import sqlite3
from pathlib import Path

from harness_helpers import spec, write_instances

import orderbench.harness as harness_package
from orderbench.harness.jobs import Job, build_matrix, resolve_solvers
from orderbench.harness.local import LocalExecutor, WorkerSettings
from orderbench.harness.outcome import JobOutcome
from orderbench.harness.run import find_instance_files, load_instances
from orderbench.harness.store import ResultStore, store_path
from orderbench.solution import SolveRecord, Status

HARNESS = Path(harness_package.__file__).parent


def _imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
    return out


def test_the_store_and_the_outcome_do_not_import_an_executor():
    """The store gets its types from the job modules, never from the local or Dask executor."""
    executors = {"orderbench.harness.local", "orderbench.harness.dask_executor",
                 "orderbench.harness.worker"}
    for module in ("store.py", "outcome.py", "jobs.py"):
        assert not _imported_modules(HARNESS / module) & executors, module


def _job(seed: int = 0) -> Job:
    return Job(instance_name="i", instance_sha256="abc", instance_doc={}, n=3,
               problem="propagation", solver="s", solver_spec="s", options={"k": 1}, seed=seed,
               time_limit_s=1.0)


def test_failure_outcome_records_the_job():
    """JobOutcome.failure: the job's fields in a failed SolveRecord, no CPU time."""
    out = JobOutcome.failure(_job(2), Status.ERROR, "worker died", runtime_s=0.5, worker="w")
    rec = out.record
    assert isinstance(rec, SolveRecord) and rec.status is Status.ERROR
    assert (rec.instance, rec.problem, rec.solver, rec.seed) == ("i", "propagation", "s", 2)
    assert (rec.message, rec.runtime_s, rec.time_limit_s, rec.options) == ("worker died", 0.5, 1.0,
                                                                            {"k": 1})
    assert (out.wall_s, out.cpu_s, out.worker) == (0.5, None, "w")


def test_the_registered_name_travels_from_the_worker_to_the_store(tmp_path):
    """A job stored under another name than its class's (an entry point's alias) keeps that
    name on the worker's SolveRecord and in the store."""
    write_instances(tmp_path / "inst", [4])
    entries = load_instances(find_instance_files([str(tmp_path / "inst")]))
    choices, _ = resolve_solvers([spec("InOrder")], ["no-propagation"])
    (job,) = build_matrix(entries, choices, seeds=1, time_limit_s=5.0).jobs
    job = dataclasses.replace(job, solver="in-order-alias")
    with LocalExecutor(1, WorkerSettings(warmup=False)) as ex:
        (outcome,) = list(ex.run([job]))
    assert isinstance(outcome.record, SolveRecord)
    assert outcome.record.status is Status.FEASIBLE
    assert outcome.record.solver == "in-order-alias"
    with ResultStore(tmp_path / "res") as store:
        store.add_outcome(store.start_run("cmd", 0, {}), outcome)
    with sqlite3.connect(store_path(tmp_path / "res")) as conn:
        assert conn.execute("SELECT solver, status FROM jobs").fetchall() == [
            ("in-order-alias", "feasible")]
