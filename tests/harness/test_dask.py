"""The Dask executor against a LocalCluster on loopback (2 worker processes)."""

from __future__ import annotations

import sqlite3

import pytest
from harness_helpers import spec

from orderbench.harness.local import WorkerSettings
from orderbench.harness.run import RunConfig, run_benchmark
from orderbench.harness.store import store_path

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():
    """A 2-process LocalCluster bound to 127.0.0.1, no dashboard."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None,
                                  silence_logs=40) as c:
        yield c


def test_dask_run_streams_results_into_the_store(cluster, small_set, tmp_path):
    """Jobs run on the Dask workers, isolated (the hang is killed), and land in one store."""
    results = tmp_path / "results"
    config = RunConfig(
        instances=[str(small_set)], problems=["propagation"],
        solvers=[spec("TinyExact"), spec("Hangs"), spec("EnvReporter")], results_dir=str(results),
        executor="dask", scheduler=cluster.scheduler_address, time_limit_s=0.5, progress=False,
        settings=WorkerSettings(grace_s=0.5, warmup=False),
    )
    summary = run_benchmark(config)
    with sqlite3.connect(store_path(results)) as conn:
        rows = conn.execute("SELECT solver, status, worker, stats FROM jobs").fetchall()
    assert summary.jobs_run == len(rows) == 3 * 4
    by_solver = {}
    for solver, status, worker, _ in rows:
        by_solver.setdefault(solver, set()).add(status)
        assert worker.startswith("dask tcp://127.0.0.1:")
    assert by_solver == {"tiny-exact": {"optimal"}, "bad-hang": {"timeout"},
                         "env-reporter": {"feasible"}}
    assert len({w.split(" / ")[0] for _, _, w, _ in rows}) == 2  # both Dask workers took jobs


def test_dask_without_scheduler_is_an_error(small_set, tmp_path):
    """The Dask executor needs a scheduler: the error names the parameter (the CLI: --scheduler)."""
    from orderbench.harness.jobs import HarnessError

    config = RunConfig(instances=[str(small_set)], solvers=[spec("InOrder")],
                       results_dir=str(tmp_path), executor="dask", progress=False)
    with pytest.raises(HarnessError, match="^scheduler ") as info:
        run_benchmark(config)
    assert info.value.phrased("--scheduler").startswith("--scheduler ")


@pytest.mark.parametrize("address", ["notanaddress", "nosuchproto://127.0.0.1:8786"])
def test_malformed_scheduler_address_is_a_harness_error(address):
    """--scheduler without a port (or with an unknown protocol) is one error, not a ValueError."""
    from orderbench.harness.dask_executor import DaskExecutor
    from orderbench.harness.jobs import HarnessError

    with pytest.raises(HarnessError, match="not a scheduler address"):
        DaskExecutor(address, connect_timeout_s=1.0)


def test_no_answer_within_the_longest_wait_is_an_error_not_a_hang(cluster, small_set, tmp_path,
                                                                   monkeypatch):
    """A cluster that never answers (here: the wait shortened below a job's limit) gives each
    unanswered job an error naming the wait, and the run ends instead of waiting forever."""
    from orderbench.harness.dask_executor import DaskExecutor

    monkeypatch.setattr(DaskExecutor, "longest_wait_s", lambda self, jobs: 1.0)
    results = tmp_path / "results"
    config = RunConfig(
        instances=[str(small_set)], problems=["propagation"], solvers=[spec("Hangs")],
        results_dir=str(results), executor="dask", scheduler=cluster.scheduler_address,
        time_limit_s=3.0, progress=False, settings=WorkerSettings(grace_s=0.5, warmup=False))
    summary = run_benchmark(config)
    with sqlite3.connect(store_path(results)) as conn:
        rows = conn.execute("SELECT status, message FROM jobs").fetchall()
    assert summary.jobs_run == len(rows) == 4
    assert all(status == "error" and "no answer from the Dask cluster within 1 s" in message
               for status, message in rows)
