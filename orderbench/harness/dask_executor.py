"""Running the jobs on a Dask cluster (``orderbench run --executor dask --scheduler ADDRESS``).

Each job is one Dask task.  The task does not run the solver in the Dask worker itself (a
hanging or crashing solver would take the Dask worker down with it): it hands the job to
a :class:`~orderbench.harness.local.LocalExecutor` with one worker process, kept alive in
the Dask worker process between tasks, so the same watchdog, memory cap, thread limits
and warm-up apply as in a local run.  Outcomes come back as the tasks finish and the
caller stores each one at once, in the same results store as a local run.

The Dask workers need orderbench installed (and any file-spec solver at the same path);
instances travel inside the jobs, so no shared file system is needed for them.
"""

from __future__ import annotations

import atexit
import logging
import threading
import uuid
from collections.abc import Iterable, Iterator, Sequence
from typing import Self

from orderbench.harness.jobs import HarnessError, HarnessParameterError, Job
from orderbench.harness.local import STARTUP_TIMEOUT_S, LocalExecutor, WorkerSettings
from orderbench.harness.outcome import JobOutcome
from orderbench.solution import Status

log = logging.getLogger(__name__)

_local = threading.local()
_executors: list[LocalExecutor] = []
_executors_lock = threading.Lock()


def _close_executors() -> None:
    with _executors_lock:
        for ex in _executors:
            ex.close()
        _executors.clear()


atexit.register(_close_executors)


def run_job_in_dask_worker(job: Job, settings: WorkerSettings) -> JobOutcome:
    """The Dask task: run one job in this Dask worker's persistent isolated worker process.

    One :class:`LocalExecutor` per thread of the Dask worker, so a Dask worker with k
    threads runs k jobs at once, each in its own process.
    """
    ex: LocalExecutor | None = getattr(_local, "executor", None)
    if ex is None or ex.settings != settings:
        if ex is not None:
            ex.close()
        ex = LocalExecutor(1, settings)
        _local.executor = ex
        with _executors_lock:
            _executors.append(ex)
    outcomes = list(ex.run([job]))
    if len(outcomes) != 1:
        raise HarnessError(f"{job.label()}: expected one outcome, got {len(outcomes)}")
    out = outcomes[0]
    try:
        from distributed import get_worker

        out.worker = f"dask {get_worker().address} / {out.worker}"
    except (ImportError, ValueError):
        pass
    return out


class DaskExecutor:
    """Runs jobs as tasks on the Dask scheduler at ``address``.

    Parameters
    ----------
    address : str
        Scheduler address, e.g. ``tcp://127.0.0.1:8786``.
    settings : WorkerSettings
        Limits applied in the isolated worker process on each Dask worker.

    Raises
    ------
    HarnessError
        ``distributed`` is not installed or the scheduler cannot be reached.
    """

    def __init__(self, address: str, settings: WorkerSettings | None = None,
                 connect_timeout_s: float = 20.0) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise HarnessError("the Dask executor needs the 'dask' extra: "
                               "pip install 'orderbench[dask]'") from None
        self.settings = settings or WorkerSettings()
        try:
            self.client = Client(address, timeout=connect_timeout_s)
        except (OSError, TimeoutError) as exc:
            raise HarnessError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
        except ValueError as exc:  # distributed's parser: no port, unknown protocol, ...
            raise HarnessParameterError("address", f"not a scheduler address ({exc})",
                                        item=address) from None
        self.address = address

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Disconnect from the scheduler."""
        self.client.close()

    @property
    def workers(self) -> int:
        """Total threads of the Dask workers (jobs that can run at once)."""
        info = self.client.scheduler_info()
        return sum(w.get("nthreads", 1) for w in info.get("workers", {}).values())

    def longest_wait_s(self, jobs: Sequence[Job]) -> float:
        """How long ``jobs`` can take run one after another on a single worker: each its
        limit, the watchdog's grace and a worker (re)start, plus the warm-up once.  The
        run waits no longer for answers."""
        per_job_s = sum(job.time_limit_s + self.settings.grace_for(job.time_limit_s)
                        + STARTUP_TIMEOUT_S for job in jobs)
        warmup_s = self.settings.warmup_compile_allowance_s if self.settings.warmup else 0.0
        return per_job_s + warmup_s + STARTUP_TIMEOUT_S

    def run(self, jobs: Iterable[Job]) -> Iterator[JobOutcome]:
        """Submit every job and yield the outcomes as they arrive."""
        from distributed import as_completed

        jobs = list(jobs)
        if not jobs:
            return
        tag = uuid.uuid4().hex[:8]
        # priority keeps Dask close to the recorded shuffled order (earlier = higher).
        futures = []
        job_of: dict[str, Job] = {}
        for k, job in enumerate(jobs):
            key = f"orderbench-{tag}-{k}"
            job_of[key] = job
            futures.append(self.client.submit(run_job_in_dask_worker, job, self.settings,
                                              pure=False, key=key, priority=len(jobs) - k,
                                              retries=0))
        wait_s = self.longest_wait_s(jobs)
        pending = {fut.key: fut for fut in futures}
        try:
            try:
                for fut in as_completed(futures, timeout=wait_s):
                    pending.pop(fut.key, None)
                    try:
                        yield fut.result()
                    except Exception as exc:  # noqa: BLE001 - the Dask task failed (worker lost...)
                        job = job_of[fut.key]
                        msg = f"the Dask task failed: {type(exc).__name__}: {exc}"
                        yield JobOutcome.failure(job, Status.ERROR, msg, runtime_s=0.0,
                                                 worker="dask")
            except TimeoutError:
                # Every job is bounded (its limit, the watchdog's grace, a worker start),
                # so no answer by now means the cluster lost them: say so, never hang.
                for key in list(pending):
                    msg = (f"no answer from the Dask cluster within {wait_s:.0f} s (the "
                           "longest these jobs can take one after another); the task was "
                           "cancelled")
                    yield JobOutcome.failure(job_of[key], Status.ERROR, msg, runtime_s=0.0,
                                             worker="dask")
        finally:
            for fut in futures:
                if not fut.done():
                    fut.cancel()
