"""The benchmark harness: the run matrix, isolated workers, the results store.

- :mod:`~orderbench.harness.jobs`: jobs, solver resolution, the matrix, the shuffled schedule;
- :mod:`~orderbench.harness.outcome`: a finished job (record and measurements), failure records;
- :mod:`~orderbench.harness.worker`: the worker process (one job at a time, in isolation);
- :mod:`~orderbench.harness.local`: the persistent local worker pool with its watchdog;
- :mod:`~orderbench.harness.dask_executor`: the same jobs as tasks on a Dask cluster;
- :mod:`~orderbench.harness.store`: the SQLite results store;
- :mod:`~orderbench.harness.metadata`: what a run records about itself;
- :mod:`~orderbench.harness.run`: :func:`run_benchmark`, what ``orderbench run`` calls.
"""

from orderbench.harness.jobs import HarnessError, Job, SolverChoice
from orderbench.harness.local import LocalExecutor, WorkerSettings
from orderbench.harness.outcome import JobOutcome
from orderbench.harness.run import RunConfig, RunSummary, run_benchmark
from orderbench.harness.store import ResultStore

__all__ = ["HarnessError", "Job", "JobOutcome", "LocalExecutor", "ResultStore", "RunConfig",
           "RunSummary", "SolverChoice", "WorkerSettings", "run_benchmark"]
