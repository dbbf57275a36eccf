"""The local executor: a persistent pool of worker processes with a per-job watchdog.

Workers are plain subprocesses (``python -m orderbench.harness.worker``), not
``multiprocessing`` children: they start from a clean interpreter (no forked numba or
OR-Tools threads), get their thread-count environment at exec time, and can be started
from inside a daemonic process such as a Dask worker.  A worker stays alive between jobs,
so a job costs two small pickled messages, not a process start.

The watchdog is the parent's clock.  The worker announces each phase (warm-up, then the
timed solve); if a phase runs past its limit plus the grace period, the parent SIGKILLs
the worker, records the job as ``timeout``, and starts a replacement.  A worker that dies
by itself (``os.abort``, a segfault, the kernel's OOM killer) is recorded as ``error``
with the signal and the tail of its stderr.
"""

from __future__ import annotations

import logging
import os
import pickle
import queue
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Self

from orderbench.harness.jobs import HarnessError, HarnessParameterError, Job
from orderbench.harness.outcome import JobOutcome, killed_record
from orderbench.harness.worker import (
    WARMUP_COMPILE_ALLOWANCE_S,
    WARMUP_SIZES,
    WorkReply,
    WorkRequest,
)
from orderbench.solution import Status

log = logging.getLogger(__name__)

#: Environment variables that cap the threads of numerical libraries in a worker.
THREAD_ENV_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                   "NUMBA_NUM_THREADS", "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")

#: How a user runs a job again whose worker died (killed from outside, a crash).
RETRY_HINT = "`orderbench run --resume --retry-errors` runs it again"
#: How often the executor looks at the worker logs' sizes while jobs run.
LOG_CHECK_INTERVAL_S = 0.5
#: A worker that has not said "ready" after this long is considered broken.
STARTUP_TIMEOUT_S = 120.0


@dataclass(frozen=True)
class WorkerSettings:
    """How workers are started and limited.

    Attributes
    ----------
    threads : int
        Value of every variable in :data:`THREAD_ENV_VARS` (default 1: one core per job,
        so parallel jobs do not compete for cores).
    memory_limit_mb : int or None
        ``RLIMIT_AS`` of each worker in MiB; None for no cap.
    grace_s : float or None
        Extra time after a job's limit before the worker is killed; None means
        ``2 s + 10 %`` of the limit.
    warmup : bool
        Run each solver untimed, on the instances of
        :data:`~orderbench.harness.worker.WARMUP_SIZES`, in each worker before its first job
        (imports and JIT compilation are then not charged to a timed solve).
    warmup_time_limit_s : float
        Time limit given to each warm-up solve.
    warmup_compile_allowance_s : float
        Extra seconds the warm-up phase may take, for a first compilation of the solver's
        kernels (default :data:`~orderbench.harness.worker.WARMUP_COMPILE_ALLOWANCE_S`).
    max_log_bytes : int
        Cap of a worker's log (its stdout and stderr); a job whose output grows it past the
        cap is stopped and recorded as ``error``.
    """

    threads: int = 1
    memory_limit_mb: int | None = 4096
    grace_s: float | None = None
    warmup: bool = True
    warmup_time_limit_s: float = 0.3
    warmup_compile_allowance_s: float = WARMUP_COMPILE_ALLOWANCE_S
    max_log_bytes: int = 64 * 2**20

    def grace_for(self, time_limit_s: float) -> float:
        """Seconds past ``time_limit_s`` before the watchdog kills a job."""
        return self.grace_s if self.grace_s is not None else 2.0 + 0.1 * time_limit_s

    def environment(self) -> dict[str, str]:
        """The worker's environment: this process's, with the thread variables set."""
        env = dict(os.environ)
        env.update({name: str(self.threads) for name in THREAD_ENV_VARS})
        env["PYTHONUNBUFFERED"] = "1"
        return env


def _signal_name(returncode: int | None) -> str:
    if returncode is None:
        return "unknown exit"
    if returncode < 0:
        try:
            return f"signal {signal.Signals(-returncode).name}"
        except ValueError:
            return f"signal {-returncode}"
    return f"exit status {returncode}"


def _open_log(path: Path):
    """Open a worker log for appending; a symlink planted there is replaced, not followed
    (it could point anywhere outside the results directory)."""
    flags = os.O_WRONLY | os.O_APPEND | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0)
    try:
        fd = os.open(path, flags, 0o644)
    except OSError:
        if not path.is_symlink():
            raise
        path.unlink()
        fd = os.open(path, flags, 0o644)
    return os.fdopen(fd, "ab")


class _WorkerProcess:
    """One worker subprocess, its reader thread and the job it holds."""

    def __init__(self, index: int, settings: WorkerSettings, inbox: queue.Queue,
                 log_dir: Path) -> None:
        self.index = index
        self.log_path = log_dir / f"worker-{index}.log"
        # Open for the worker's whole life (closed in kill/stop), hence no with-block.
        self.stderr = _open_log(self.log_path)
        cmd = [sys.executable, "-m", "orderbench.harness.worker"]
        if settings.memory_limit_mb:
            cmd += ["--memory-bytes", str(int(settings.memory_limit_mb) * 1024 * 1024)]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=self.stderr, env=settings.environment(),
                                     start_new_session=True)
        self.started = time.monotonic()
        self.ready = False
        self.pid = self.proc.pid
        self.request: WorkRequest | None = None
        self.log_start = 0
        self.phase = "queued"
        self.phase_started = self.started
        self.deadline: float | None = None
        self.dead = False
        #: The job's latest relayed incumbent ``(time_s, meetings, cost)`` and the trace of
        #: those relayed so far (docs/spec.md §10.2): kept if the job must be killed.
        self.incumbent: tuple[float, list[list[int]], float] | None = None
        self.incumbent_trace: list[list[Any]] = []
        self._reader = threading.Thread(target=self._read, args=(inbox,), daemon=True,
                                        name=f"orderbench-worker-{index}-reader")
        self._reader.start()

    def _read(self, inbox: queue.Queue) -> None:
        assert self.proc.stdout is not None
        while True:
            try:
                msg = pickle.load(self.proc.stdout)
            except (EOFError, OSError, pickle.UnpicklingError, ValueError):
                inbox.put((self, ("eof",)))
                return
            except Exception as exc:  # noqa: BLE001 - a reply that cannot be unpickled here
                inbox.put((self, ("bad-reply", f"{type(exc).__name__}: {exc}")))
                continue
            inbox.put((self, msg))

    def submit(self, request: WorkRequest) -> None:
        """Send a request; the watchdog clock starts when the worker reports its phase."""
        assert self.proc.stdin is not None
        self.request = request
        self.incumbent, self.incumbent_trace = None, []
        self.log_start = self.log_bytes()  # the log is shared by every job of this worker
        self.phase = "queued"
        self.phase_started = time.monotonic()
        self.deadline = None
        try:
            pickle.dump(request, self.proc.stdin, protocol=pickle.HIGHEST_PROTOCOL)
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError):
            pass  # the worker is gone; its reader thread reports EOF and the job is re-queued

    def kill(self) -> None:
        """SIGKILL the worker and its process group (solver subprocesses included)."""
        self.dead = True
        self._kill_group()
        self.stderr.close()

    def _kill_group(self) -> None:
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        self.proc.wait()

    def request_stop(self) -> None:
        """Ask the worker to exit (it does when it next reads its input)."""
        try:
            assert self.proc.stdin is not None
            pickle.dump(None, self.proc.stdin)
            self.proc.stdin.close()
        except (OSError, ValueError):
            pass

    def stop(self) -> None:
        """Ask the worker to exit; kill it if it does not within a second."""
        if self.dead:
            return
        self.dead = True
        self.request_stop()
        try:
            self.proc.wait(timeout=1.0)
        except subprocess.TimeoutExpired:
            self._kill_group()
        self.stderr.close()

    def log_bytes(self) -> int:
        """Current size of the worker's log."""
        try:
            return self.log_path.stat().st_size
        except OSError:
            return 0

    def stderr_tail(self, chars: int = 400) -> str:
        """The last characters of the worker's stderr log, on one line."""
        try:
            data = self.log_path.read_bytes()[-chars:]
        except OSError:
            return ""
        return " ".join(data.decode("utf-8", "replace").split())

    @property
    def name(self) -> str:
        """Worker label stored with each job (``local-K:PID``)."""
        return f"local-{self.index}:{self.pid}"


class LocalExecutor:
    """Runs jobs on ``workers`` persistent worker processes.

    Parameters
    ----------
    workers : int
        Number of worker processes (jobs in parallel).
    settings : WorkerSettings
        Thread, memory, grace and warm-up settings.
    log_dir : path, optional
        Where the workers' stderr goes (``worker-K.log``); a temporary directory if None.

    Examples
    --------
    >>> with LocalExecutor(2, WorkerSettings()) as ex:       # doctest: +SKIP
    ...     for outcome in ex.run(jobs):
    ...         store.add_outcome(run_id, outcome)
    """

    def __init__(self, workers: int, settings: WorkerSettings | None = None,
                 log_dir: str | os.PathLike[str] | None = None) -> None:
        if workers < 1:
            raise HarnessParameterError("workers", f"must be at least 1, got {workers}")
        self.workers = int(workers)
        self.settings = settings or WorkerSettings()
        self._tmp = None
        if log_dir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="orderbench-workers-")
            log_dir = self._tmp.name
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self._inbox: queue.Queue = queue.Queue()
        self._pool: list[_WorkerProcess] = []
        self._next_index = 0
        self._next_job_id = 0
        self._no_warmup: set[tuple[str, str]] = set()
        self._failed_starts = 0
        self._requeued: set[str] = set()
        self._last_log_check = 0.0

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop every worker (all asked at once, then each waited for)."""
        for w in self._pool:
            if not w.dead:
                w.request_stop()
        for w in self._pool:
            w.stop()
        self._pool.clear()
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def prestart(self, jobs: int | None = None) -> None:
        """Start the workers now, so their start-up overlaps with the caller's set-up: all
        of them, or as many as ``jobs`` can keep busy (a run of 3 jobs with ``--workers
        1000`` starts 3 processes, not a thousand)."""
        wanted = self.workers if jobs is None else min(self.workers, max(0, int(jobs)))
        while len(self._pool) < wanted:
            self._spawn()

    def _spawn(self) -> _WorkerProcess:
        w = _WorkerProcess(self._next_index, self.settings, self._inbox, self.log_dir)
        self._next_index += 1
        self._pool.append(w)
        return w

    def _replace(self, w: _WorkerProcess) -> None:
        if w in self._pool:
            self._pool.remove(w)
        if not w.dead:
            w.kill()

    def _request(self, job: Job) -> WorkRequest:
        self._next_job_id += 1
        warm = self.settings.warmup and (job.solver_spec, job.problem) not in self._no_warmup
        return WorkRequest(self._next_job_id, job, warm,
                           min(self.settings.warmup_time_limit_s, job.time_limit_s))

    def run(self, jobs: Iterable[Job]) -> Iterator[JobOutcome]:
        """Run the jobs (in the given order) and yield each outcome as it finishes.

        Raises
        ------
        HarnessError
            Workers die before they ever get ready (broken installation, memory cap too
            small to start Python).
        """
        pending: deque[Job] = deque(jobs)
        if not pending:
            return
        while len([w for w in self._pool if not w.dead]) < min(self.workers, len(pending)):
            self._spawn()
        idle = [w for w in self._pool if w.request is None]
        busy: dict[int, _WorkerProcess] = {}
        try:
            while pending or busy:
                while pending and idle:
                    w = idle.pop()
                    req = self._request(pending.popleft())
                    w.submit(req)
                    busy[req.job_id] = w
                yield from self._wait(busy, idle, pending)
        except BaseException:
            # Interrupted (or a fatal error): the jobs in flight are lost, the workers ended.
            for w in list(busy.values()):
                self._replace(w)
            raise

    def _deadline_of(self, w: _WorkerProcess) -> float:
        if w.deadline is not None:
            return w.deadline
        return w.started + STARTUP_TIMEOUT_S if not w.ready else w.phase_started + STARTUP_TIMEOUT_S

    def _wait(self, busy: dict[int, _WorkerProcess], idle: list[_WorkerProcess],
              pending: deque[Job]) -> Iterator[JobOutcome]:
        next_deadline = min(self._deadline_of(w) for w in busy.values())
        # Wake at least every LOG_CHECK_INTERVAL_S to look at the log sizes.
        timeout = min(max(0.0, next_deadline - time.monotonic()), LOG_CHECK_INTERVAL_S)
        try:
            w, msg = self._inbox.get(timeout=timeout)
        except queue.Empty:
            now = time.monotonic()
            for job_id, w in list(busy.items()):
                if now >= self._deadline_of(w):
                    yield from self._overrun(w, busy, idle, pending, job_id, now)
            yield from self._check_logs(busy, idle)
            return
        yield from self._check_logs(busy, idle)
        if w.dead:
            return  # a message from a worker already killed and replaced
        kind = msg[0]
        if kind == "ready":
            w.ready = True
            self._failed_starts = 0
        elif kind == "phase":
            _, job_id, phase = msg
            if w.request is None or w.request.job_id != job_id:
                return
            w.phase, w.phase_started = phase, time.monotonic()
            req = w.request
            if phase == "warmup":
                # A warm-up may compile a solver's kernels for the first time on this
                # machine: that is what it is for, so it gets room for it.
                limit = (req.warmup_time_limit_s * len(WARMUP_SIZES)
                         + self.settings.warmup_compile_allowance_s)
            else:
                limit = req.job.time_limit_s
            w.deadline = w.phase_started + limit + self.settings.grace_for(limit)
        elif kind == "incumbent":
            _, job_id, time_s, meetings, cost = msg
            if w.request is not None and w.request.job_id == job_id:
                w.incumbent = (time_s, meetings, cost)
                w.incumbent_trace.append([time_s, "incumbent", cost])
        elif kind == "done":
            _, job_id, reply = msg
            busy.pop(job_id, None)
            job = w.request.job if w.request is not None else None
            w.request, w.deadline = None, None
            if reply.extra.get("leftovers"):
                # Threads or processes the solver left behind would slow the next jobs
                # of this worker: a fresh one takes its place (the record says why).
                log.info("%s left %s running; its worker is replaced",
                         job.label() if job is not None else "a job", reply.extra["leftovers"])
                self._replace(w)
                idle.append(self._spawn())
            else:
                idle.append(w)
            if job is not None:
                yield self._finished(job, reply, w)
        elif kind == "bad-reply":
            if w.request is not None:
                job_id = w.request.job_id
                busy.pop(job_id, None)
                job = w.request.job
                w.request = None
                idle.append(w)
                yield JobOutcome.failure(job, Status.ERROR,
                                         f"the worker's reply could not be read: {msg[1]}",
                                         runtime_s=0.0, worker=w.name)
        elif kind == "eof":
            yield from self._died(w, busy, idle, pending)

    def _finished(self, job: Job, reply: WorkReply, w: _WorkerProcess) -> JobOutcome:
        if reply.warmup_error:
            log.info("warm-up of %s (%s) failed: %s", job.solver, job.problem, reply.warmup_error)
        return JobOutcome(job, reply.record, reply.wall_s, reply.cpu_s, w.name,
                          warmup_error=reply.warmup_error)

    def _overrun(self, w: _WorkerProcess, busy: dict[int, _WorkerProcess],
                 idle: list[_WorkerProcess], pending: deque[Job], job_id: int,
                 now: float) -> Iterator[JobOutcome]:
        busy.pop(job_id, None)
        req = w.request
        assert req is not None
        job = req.job
        elapsed = now - w.phase_started
        if w.phase == "warmup":
            # The warm-up is not the job: run the job again, without warm-up, in a fresh worker.
            log.info("warm-up of %s (%s) overran its %g s limit; its jobs run without warm-up",
                        job.solver, job.problem, req.warmup_time_limit_s)
            self._no_warmup.add((job.solver_spec, job.problem))
            pending.appendleft(job)
            self._replace(w)
            idle.append(self._spawn())
            return
        if w.phase == "solve":
            msg = (f"killed by the harness after {elapsed:.1f} s: the solver ignored its "
                   f"{job.time_limit_s:g} s time limit (grace {self.settings.grace_for(job.time_limit_s):.1f} s)")
        else:
            msg = f"the worker did not start the job within {STARTUP_TIMEOUT_S:g} s"
            elapsed = 0.0
        log.info("%s: %s", job.label(), msg)
        incumbent, trace = w.incumbent, list(w.incumbent_trace)
        self._replace(w)
        idle.append(self._spawn())
        if w.phase == "solve" and incumbent is not None:
            yield JobOutcome(job, killed_record(job, msg, elapsed, incumbent, trace), elapsed,
                             None, w.name)
            return
        yield JobOutcome.failure(job, Status.TIMEOUT, msg, runtime_s=elapsed, worker=w.name)

    def _check_logs(self, busy: dict[int, _WorkerProcess],
                    idle: list[_WorkerProcess]) -> Iterator[JobOutcome]:
        now = time.monotonic()
        if now - self._last_log_check < LOG_CHECK_INTERVAL_S:
            return
        self._last_log_check = now
        for job_id, w in list(busy.items()):
            if not w.dead and w.log_bytes() - w.log_start > self.settings.max_log_bytes:
                yield from self._chatty(w, busy, idle, job_id)

    def _chatty(self, w: _WorkerProcess, busy: dict[int, _WorkerProcess],
                idle: list[_WorkerProcess], job_id: int) -> Iterator[JobOutcome]:
        """Stop a job whose output has grown its worker log past the cap."""
        busy.pop(job_id, None)
        req = w.request
        assert req is not None
        elapsed = time.monotonic() - w.phase_started
        cap = self.settings.max_log_bytes
        self._replace(w)
        try:  # keep the first part of the log (the cause is usually near its start)
            os.truncate(w.log_path, w.log_start + cap)
            with _open_log(w.log_path) as fh:
                fh.write(b"\n[orderbench: log cut here, the solver wrote past the cap]\n")
        except OSError:
            pass
        idle.append(self._spawn())
        yield JobOutcome.failure(
            req.job, Status.ERROR, f"the solver wrote more than {cap / 2**20:g} MiB to "
            f"stdout/stderr; stopped after {elapsed:.1f} s (log {w.log_path} cut at the cap)",
            runtime_s=elapsed, worker=w.name)

    def _died(self, w: _WorkerProcess, busy: dict[int, _WorkerProcess],
              idle: list[_WorkerProcess], pending: deque[Job]) -> Iterator[JobOutcome]:
        w.proc.wait()
        how = _signal_name(w.proc.returncode)
        tail = w.stderr_tail()
        was_ready = w.ready
        req = w.request
        if w in idle:
            idle.remove(w)
        self._replace(w)
        if req is not None:
            busy.pop(req.job_id, None)
        if not was_ready:
            self._failed_starts += 1
            if self._failed_starts >= 3:
                raise HarnessError(f"worker processes die before they start ({how}): {tail}")
        if req is not None and w.phase == "queued" and req.job.key not in self._requeued:
            # The worker died before it began this job (it was idle or starting): the job
            # is not to blame, so it gets one more try on a fresh worker.
            self._requeued.add(req.job.key)
            pending.appendleft(req.job)
        elif req is not None and was_ready and w.phase == "warmup":
            log.info("the worker died warming up %s (%s) (%s); its jobs run without warm-up",
                     req.job.solver, req.job.problem, how)
            self._no_warmup.add((req.job.solver_spec, req.job.problem))
            pending.appendleft(req.job)
        elif req is not None and was_ready:
            elapsed = time.monotonic() - w.phase_started if w.phase == "solve" else 0.0
            where = "while solving" if w.phase == "solve" else "before the job began"
            msg = (f"worker process died {where} ({how})" + (f"; stderr: {tail}" if tail else "")
                   + f"; {RETRY_HINT}")
            yield JobOutcome.failure(req.job, Status.ERROR, msg, runtime_s=elapsed,
                                     worker=w.name)
        elif req is not None and not was_ready:
            pending.appendleft(req.job)  # never started: give it to the replacement
        if pending or busy or req is not None:
            idle.append(self._spawn())
