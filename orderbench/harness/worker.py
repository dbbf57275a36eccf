"""The worker process: ``python -m orderbench.harness.worker``.

A worker is a long-lived child of the harness.  It reads pickled messages on stdin and
writes pickled replies on its original stdout; the solver's own prints are sent to stderr
so they cannot corrupt the protocol.  Messages::

    parent -> worker   WorkRequest             run one job
                       None                    stop
    worker -> parent   ("ready", pid)          started
                       ("phase", job_id, name) "warmup" or "solve" began (the watchdog's clock)
                       ("done", job_id, WorkReply)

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

#: n of the instance each solver is warmed up on (small: the point is imports and JIT).
WARMUP_N = 5


@dataclass(frozen=True)
class WorkRequest:
    """One job for a worker; ``warmup`` asks for an untimed warm-up solve first."""

    job_id: int
    job: Any  # orderbench.harness.jobs.Job (kept untyped: this module imports lazily)
    warmup: bool
    warmup_time_limit_s: float


@dataclass
class WorkReply:
    """A finished job: its SPEC 5 record, with the worker's CPU and wall time."""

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


class _Worker:
    """State kept between jobs: loaded instances and classes, which solvers are warm."""

    def __init__(self, out: BinaryIO) -> None:
        self.out = out
        self.instances: dict[str, Any] = {}
        self.classes: dict[tuple[str, str], type] = {}
        self.warm: set[tuple[str, str]] = set()

    def send(self, message: Any) -> None:
        """Write one pickled message to the parent."""
        pickle.dump(message, self.out, protocol=pickle.HIGHEST_PROTOCOL)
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
            self.classes[key] = find_solver_class(spec, problem)[1]
        return self.classes[key]

    def warm_up(self, request: WorkRequest, cls: type) -> str:
        """Solve a tiny instance untimed; returns the error message, if any."""
        from orderbench.generate import generate
        from orderbench.solution import Status
        from orderbench.solve import solve

        job = request.job
        n = WARMUP_N if not cls.tags.max_n else min(WARMUP_N, cls.tags.max_n)
        tiny = generate("uniform", n, seed=0)
        self.send(("phase", request.job_id, "warmup"))
        rec = solve(tiny, job.problem, cls(**job.options), time_limit_s=request.warmup_time_limit_s,
                    seed=0, name=job.solver)
        self.warm.add((job.solver_spec, job.problem))
        return rec.message if rec.status is Status.ERROR else ""

    def run(self, request: WorkRequest) -> WorkReply:
        """Run one request: set-up, optional warm-up, the timed solve, verification."""
        from orderbench.harness.outcome import failure_record
        from orderbench.solution import Status
        from orderbench.solve import solve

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
        except Exception as exc:  # noqa: BLE001 - a broken solver class or option is recorded
            self.send(("phase", request.job_id, "solve"))
            rec = failure_record(job, Status.ERROR, "setting up the solver failed: "
                                 f"{type(exc).__name__}: {exc}", 0.0)
            return WorkReply(rec, 0.0, 0.0, warmed, warmup_error)
        self.send(("phase", request.job_id, "solve"))
        cpu0, wall0 = _cpu_seconds(), time.perf_counter()
        # The record carries the job's solver name (the registered one), which for a
        # plug-in may differ from its class's ``name`` attribute.
        rec = solve(instance, job.problem, solver, time_limit_s=job.time_limit_s, seed=job.seed,
                    options=job.options, name=job.solver)
        cpu, wall = _cpu_seconds() - cpu0, time.perf_counter() - wall0
        return WorkReply(rec, cpu, wall, warmed, warmup_error)


def main(argv: list[str] | None = None) -> int:
    """The worker loop: start, then serve requests until EOF or a stop message."""
    parser = argparse.ArgumentParser(prog="orderbench.harness.worker")
    parser.add_argument("--memory-bytes", type=int, default=0)
    args = parser.parse_args(argv)
    _set_parent_death_signal()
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
