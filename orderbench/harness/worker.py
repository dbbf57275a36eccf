"""The worker process: ``python -m orderbench.harness.worker``.

A worker is a long-lived child of the harness.  It reads pickled messages on stdin and
writes pickled replies on its original stdout; the solver's own prints are sent to stderr
so they cannot corrupt the protocol.  Messages::

    parent -> worker   WorkRequest             run one job
                       None                    stop
    worker -> parent   ("ready", pid)          started
                       ("phase", job_id, name) "warmup" or "solve" began (the watchdog's clock)
                       ("incumbent", job_id, time_s, meetings, cost)
                                               the solve's latest incumbent (docs/spec.md §10.2)
                       ("done", job_id, WorkReply)

Incumbents are relayed at most every :data:`INCUMBENT_RELAY_INTERVAL_S` (a local search
may improve hundreds of times a second); a relay thread sends the last one held back, so
the parent always has an incumbent at most that old.  If the parent must kill the solve,
it verifies and keeps that incumbent.

The parent owns every limit that a solver could ignore: it kills the worker when a phase
overruns and starts a new one.  The worker only applies what must be set from inside:
the address-space cap (``RLIMIT_AS``), and the death signal that ends it with its parent.
Thread counts come from the environment the parent starts it with.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import pickle
import resource
import sys
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, BinaryIO

if TYPE_CHECKING:  # the worker imports the library only once it has said "ready"
    from orderbench.solution import SolveRecord

#: n of the instances each solver is warmed up on (the point is imports and JIT): a tiny
#: one, and one above the sizes where solvers switch to their large-n code paths (the
#: propagation local search changes engine above n = 30), so that no kernel is compiled for
#: the first time inside a timed solve.  Capped by the solver's ``max_n``.
WARMUP_SIZES = (5, 40)
#: The tiny warm-up size (kept for callers that warm up on one instance).
WARMUP_N = WARMUP_SIZES[0]
#: Seconds a warm-up phase may take beyond its solves' limits: a first numba compilation of a
#: solver's kernels takes 20-30 s on a busy 2-core machine (their cache is then on disk).
WARMUP_COMPILE_ALLOWANCE_S = 240.0


def warmup_sizes(max_n: int | None) -> list[int]:
    """The warm-up sizes for a solver with this ``max_n`` (capped, without repeats)."""
    return sorted({n if not max_n else min(n, max_n) for n in WARMUP_SIZES})
#: Largest reply a worker sends (pickled); the meetings of n = 20,000 take about 0.3 MiB.
MAX_REPLY_BYTES = 8 * 2**20
#: Least seconds between two incumbent messages of one job.
INCUMBENT_RELAY_INTERVAL_S = 0.1


@dataclass(frozen=True)
class WorkRequest:
    """One job for a worker; ``warmup`` asks for an untimed warm-up solve first."""

    job_id: int
    job: Any  # orderbench.harness.jobs.Job (kept untyped: this module imports lazily)
    warmup: bool
    warmup_time_limit_s: float


@dataclass
class WorkReply:
    """A finished job: its docs/spec.md §5 record, with the worker's CPU and wall time."""

    record: SolveRecord
    cpu_s: float
    wall_s: float
    warmed_up: bool
    warmup_error: str = ""
    extra: dict[str, Any] = field(default_factory=dict)


def _set_parent_death_signal() -> None:
    """Ask Linux to SIGKILL this worker when the harness dies (even by SIGKILL)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes
        import signal

        libc = ctypes.CDLL(None, use_errno=True)
        pr_set_pdeathsig = 1
        libc.prctl(pr_set_pdeathsig, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):  # best effort: EOF on stdin also ends the worker
        pass


def _start_group_reaper() -> int:
    """Start a tiny process that SIGKILLs this worker's process group once the worker is gone.

    When the harness is killed, the worker dies with it (death signal), but a solver's own
    subprocesses (CBC) would run on, reparented to init.  The reaper, a double-forked
    process in the worker's group (so it is not the worker's child and the watchdog's group
    kill ends it too), notices the worker's end and takes the whole group down.  Returns the
    write end of the pipe whose closing the reaper waits for (kept open for life).
    """
    import select
    import signal

    worker_pid = os.getpid()
    read_end, write_end = os.pipe()  # not inherited by exec'd children (PEP 446)
    first = os.fork()
    if first == 0:  # pragma: no cover - runs in the forked processes
        try:
            if os.fork() != 0:
                os._exit(0)
            os.close(write_end)
            while True:
                ready, _, _ = select.select([read_end], [], [], 1.0)
                if ready and not os.read(read_end, 1):
                    break  # every write end closed: the worker is gone
                try:
                    os.kill(worker_pid, 0)
                except ProcessLookupError:
                    break  # gone, while a forked child still holds the pipe open
            os.killpg(os.getpgid(0), signal.SIGKILL)
        finally:
            os._exit(0)
    os.close(read_end)
    os.waitpid(first, 0)
    return write_end


def _set_child_subreaper() -> None:
    """Adopt orphaned descendants, so a solver's grandchildren are found after its job."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        pr_set_child_subreaper = 36
        ctypes.CDLL(None, use_errno=True).prctl(pr_set_child_subreaper, 1, 0, 0, 0)
    except (OSError, AttributeError):
        pass


def _child_processes() -> list[str]:
    """Descendants of this worker still alive (``pid name``); zombies are reaped."""
    try:  # the common case costs one system call: no children at all
        os.waitid(os.P_ALL, 0, os.WEXITED | os.WNOHANG | os.WNOWAIT)
    except ChildProcessError:
        return []
    while True:  # reap the exited ones (a zombie is no leftover)
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return []
        if pid == 0:
            break
    me = os.getpid()
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", "rb") as fh:
                stat = fh.read()
        except OSError:
            continue
        name = stat[stat.find(b"(") + 1:stat.rfind(b")")].decode("utf-8", "replace")
        fields = stat[stat.rfind(b")") + 2:].split()
        if len(fields) > 1 and int(fields[1]) == me and fields[0] != b"Z":
            found.append(f"{entry} {name}")
    return found


def _leftovers(threads_before: set[int]) -> str:
    """What a job left running in this worker: Python threads and child processes."""
    import threading

    threads = [t.name for t in threading.enumerate()
               if t.ident not in threads_before and t.is_alive()]
    children = _child_processes()
    parts = []
    if threads:
        parts.append(f"{len(threads)} thread(s) ({', '.join(threads[:5])})")
    if children:
        parts.append(f"{len(children)} child process(es) ({', '.join(children[:5])})")
        for child in children:
            try:
                os.kill(int(child.split()[0]), 9)
            except (ProcessLookupError, PermissionError):
                pass
    return " and ".join(parts)


def _cap_memory(limit_bytes: int | None) -> None:
    if not limit_bytes:
        return
    _soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    if hard != resource.RLIM_INFINITY:
        limit_bytes = min(limit_bytes, hard)
    resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, hard))


def _cpu_seconds() -> float:
    """CPU time of this process (all threads) plus its waited-for children (e.g. CBC)."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


class _IncumbentRelay:
    """Sends a job's incumbents to the parent: at once if the last message is older than
    :data:`INCUMBENT_RELAY_INTERVAL_S`, else held back and sent by a relay thread.

    The thread is started once per worker (before any job, so the leftover check of a job
    does not count it) and holds the pending incumbent only, never a queue.
    """

    def __init__(self, send: Any) -> None:
        import threading

        self._send = send
        self._lock = threading.Lock()
        self._job_id: int | None = None
        self._pending: tuple[int, float, Any, float] | None = None
        self._last_sent = 0.0
        threading.Thread(target=self._loop, daemon=True, name="orderbench-incumbent-relay").start()

    def begin(self, job_id: int) -> None:
        with self._lock:
            self._job_id, self._pending, self._last_sent = job_id, None, 0.0

    def end(self) -> None:
        with self._lock:
            self._job_id, self._pending = None, None

    def offer(self, time_s: float, solution: Any, cost: float) -> None:
        """The progress recorder's ``on_incumbent`` hook."""
        with self._lock:
            if self._job_id is None:
                return
            self._pending = (self._job_id, time_s, solution, cost)
            if time.monotonic() - self._last_sent >= INCUMBENT_RELAY_INTERVAL_S:
                self._flush()

    def _flush(self) -> None:  # with the lock held
        if self._pending is None:
            return
        job_id, time_s, solution, cost = self._pending
        self._pending = None
        self._last_sent = time.monotonic()
        self._send(("incumbent", job_id, time_s, solution.to_list(), cost))

    def _loop(self) -> None:
        while True:
            time.sleep(INCUMBENT_RELAY_INTERVAL_S)
            with self._lock:
                if self._job_id is not None:
                    self._flush()


class _Worker:
    """State kept between jobs: loaded instances and classes, which solvers are warm."""

    def __init__(self, out: BinaryIO) -> None:
        import threading

        self.out = out
        self._out_lock = threading.Lock()  # the relay thread writes too
        self.instances: dict[str, Any] = {}
        self.classes: dict[tuple[str, str], type] = {}
        self.warm: set[tuple[str, str]] = set()
        self.relay = _IncumbentRelay(self.send)

    def send(self, message: Any) -> None:
        """Write one pickled message to the parent."""
        data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
        with self._out_lock:
            self.out.write(data)
            self.out.flush()

    def instance(self, job: Any) -> Any:
        """The job's instance, parsed once per content hash and checked against it."""
        from orderbench.instance_io import instance_from_dict

        inst = self.instances.get(job.instance_sha256)
        if inst is None:
            inst = instance_from_dict(job.instance_doc, job.instance_path or job.instance_name)
            if inst.content_sha256() != job.instance_sha256:
                raise ValueError(f"instance {job.instance_name}: content hash mismatch")
            self.instances[job.instance_sha256] = inst
        return inst

    def solver_class(self, spec: str, problem: str) -> type:
        """The solver class of a spec and problem, loaded once per worker."""
        from orderbench.registry import find_solver_class

        key = (spec, problem)
        if key not in self.classes:
            self.classes[key] = find_solver_class(spec, problem).solver_class
        return self.classes[key]

    def warm_up(self, request: WorkRequest, cls: type) -> str:
        """Run the class's :meth:`~orderbench.solver_api.BaseSolver.warm_up` hook and solve
        the :data:`WARMUP_SIZES` instances, untimed; returns the first error message."""
        from orderbench.generate import generate
        from orderbench.solution import Status
        from orderbench.solve import solve

        from orderbench.solver_api import warm_up_once

        job = request.job
        self.send(("phase", request.job_id, "warmup"))
        error = ""
        try:
            # The class's own hook first: the kernels of code paths that the small
            # warm-up solves below never reach (solve() would run it too, but inside the
            # job's "solve" phase, on the watchdog's clock).
            warm_up_once(cls)
        except Exception as exc:  # noqa: BLE001 - recorded like a failed warm-up solve
            error = f"warm_up() failed: {type(exc).__name__}: {exc}"
        for n in warmup_sizes(cls.tags.max_n):
            rec = solve(generate("uniform", n, seed=0), job.problem, cls(**job.options),
                        time_limit_s=request.warmup_time_limit_s, seed=0, name=job.solver)
            if rec.status is Status.ERROR and not error:
                error = rec.message
        self.warm.add((job.solver_spec, job.problem))
        return error

    def run(self, request: WorkRequest) -> WorkReply:
        """Run one request: set-up, optional warm-up, the timed solve, verification."""
        from orderbench.harness.outcome import failure_record
        from orderbench.progress import Progress
        from orderbench.solution import Status
        from orderbench.solve import solve
        from orderbench.stopping import StoppingRules

        job = request.job
        warmup_error = ""
        warmed = False
        try:
            instance = self.instance(job)
            cls = self.solver_class(job.solver_spec, job.problem)
            if request.warmup and (job.solver_spec, job.problem) not in self.warm:
                warmup_error = self.warm_up(request, cls)
                warmed = True
            solver = cls(**job.options)
            stopping = StoppingRules.from_dict(getattr(job, "stopping", {}) or {})
        except Exception as exc:  # noqa: BLE001 - a broken solver class or option is recorded
            self.send(("phase", request.job_id, "solve"))
            rec = failure_record(job, Status.ERROR, "setting up the solver failed: "
                                 f"{type(exc).__name__}: {exc}", 0.0)
            return WorkReply(rec, 0.0, 0.0, warmed, warmup_error)
        import threading

        threads_before = {t.ident for t in threading.enumerate()}
        self.send(("phase", request.job_id, "solve"))
        self.relay.begin(request.job_id)
        progress = Progress(on_incumbent=self.relay.offer, stopping=stopping)
        cpu0, wall0 = _cpu_seconds(), time.perf_counter()
        # The record carries the job's solver name (the registered one), which for a
        # plug-in may differ from its class's ``name`` attribute.
        try:
            rec = solve(instance, job.problem, solver, time_limit_s=job.time_limit_s,
                        seed=job.seed, options=job.options, name=job.solver, progress=progress)
        finally:
            self.relay.end()
        cpu, wall = _cpu_seconds() - cpu0, time.perf_counter() - wall0
        reply = WorkReply(rec, cpu, wall, warmed, warmup_error)
        left = _leftovers(threads_before)
        if left:
            # Whatever keeps running would steal time from the next jobs of this worker: the
            # parent replaces the worker, and the record says why.
            reply.extra["leftovers"] = left
            note = f"the solver left {left} running after it returned; the worker was replaced"
            reply.record = dataclasses.replace(
                rec, message=f"{rec.message}; {note}" if rec.message else note,
                stats={**rec.stats, "harness_leftovers": left})
        return reply


def _capped(request: WorkRequest, reply: WorkReply) -> WorkReply:
    """The reply, or an ``error`` record in its place when it is over :data:`MAX_REPLY_BYTES`.

    A reply of hundreds of megabytes takes seconds to pass through the pipe (the watchdog
    would call it a timeout) and bloats the store; the record says what happened instead.
    """
    try:
        size = len(pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL))
    except Exception:  # noqa: BLE001 - unpicklable stats are handled by the caller
        return reply
    if size <= MAX_REPLY_BYTES:
        return reply
    from orderbench.harness.outcome import failure_record
    from orderbench.solution import Status

    rec = failure_record(request.job, Status.ERROR,
                         f"the solver's result is {size / 2**20:.1f} MiB, over the "
                         f"{MAX_REPLY_BYTES / 2**20:g} MiB cap of a result (message, stats "
                         "and meetings); it was not stored", reply.record.runtime_s)
    return dataclasses.replace(reply, record=rec)


def main(argv: list[str] | None = None) -> int:
    """The worker loop: start, then serve requests until EOF or a stop message."""
    parser = argparse.ArgumentParser(prog="orderbench.harness.worker")
    parser.add_argument("--memory-bytes", type=int, default=0)
    args = parser.parse_args(argv)
    _set_parent_death_signal()
    reaper_pipe = _start_group_reaper()  # noqa: F841 - held open for the worker's life
    _set_child_subreaper()
    # Keep the protocol channel private, then point fd 1 at stderr so that a solver's
    # print() or a C library writing to stdout cannot interleave with pickled replies.
    out = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    inp = sys.stdin.buffer
    _cap_memory(args.memory_bytes)
    worker = _Worker(out)
    worker.send(("ready", os.getpid()))
    while True:
        try:
            request = pickle.load(inp)
        except EOFError:
            return 0
        if request is None:
            return 0
        reply = worker.run(request)
        reply = _capped(request, reply)
        try:
            worker.send(("done", request.job_id, reply))
        except (pickle.PicklingError, TypeError, AttributeError) as exc:
            reply.record = dataclasses.replace(
                reply.record, stats={},
                message=f"{reply.record.message} (solver stats not picklable: {exc})".strip())
            worker.send(("done", request.job_id, reply))


if __name__ == "__main__":
    # Run the copy of this module imported under its real name, so that the reply
    # classes pickle as orderbench.harness.worker.*, not __main__.*.
    from orderbench.harness.worker import main as _main  # noqa: PLW0406

    sys.exit(_main())
