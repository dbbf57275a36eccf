"""The conformance kit run in a separate, limited process, as ``orderbench check-solver`` runs it.

A solver under test may call ``sys.exit(0)``, ``os._exit(1)``, crash, hang or eat memory.
In-process, any of these ends or blocks the checker, and ``sys.exit(0)`` even passes for a
clean exit.  Here the checks run in a child process (``python -m orderbench.testing.isolated``)
with the harness worker's protections (memory cap, death signal, process-group reaper),
one check at a time; the parent holds a per-check time limit.  A check whose process dies
or overruns is a failure with the reason, and the remaining checks go on in a fresh child.

Protocol (pickled, on the child's private copy of its stdout)::

    parent -> child   IsolatedRequest
    child -> parent   ("plan", label, class_path, [check ids])
                      ("start", check id)
                      ("done", CheckOutcome)
                      ("end",)
"""

from __future__ import annotations

import os
import pickle
import queue
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from typing import Any

from orderbench.testing.report import CheckOutcome, CheckStatus, ConformanceReport

#: Default wall-clock limit of one check (full kit); the quick kit's checks take seconds.
DEFAULT_CHECK_TIME_LIMIT_S = 600.0
#: Default address-space cap of the checking process, in MiB.
DEFAULT_MEMORY_LIMIT_MB = 4096
#: Time a fresh child gets to import the solver and list its checks.
STARTUP_TIME_LIMIT_S = 120.0


@dataclass(frozen=True)
class IsolatedRequest:
    """What the child checks: one solver class of a spec (by index), with options."""

    spec: str
    target_index: int
    options: dict[str, Any]
    problem: str | None
    quick: bool
    checks: list[str] | None
    expected: dict[str, str]
    skip: frozenset[str] = field(default_factory=frozenset)


class _Child:
    """One checking process and the thread that reads its messages."""

    def __init__(self, request: IsolatedRequest, memory_limit_mb: int | None) -> None:
        self.log = tempfile.TemporaryFile()  # noqa: SIM115 - closed in stop()
        cmd = [sys.executable, "-m", "orderbench.testing.isolated"]
        if memory_limit_mb:
            cmd += ["--memory-bytes", str(int(memory_limit_mb) * 2**20)]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=self.log, start_new_session=True)
        self.inbox: queue.Queue = queue.Queue()
        threading.Thread(target=self._read, daemon=True, name="orderbench-check-reader").start()
        assert self.proc.stdin is not None
        try:
            pickle.dump(request, self.proc.stdin, protocol=pickle.HIGHEST_PROTOCOL)
            self.proc.stdin.close()
        except OSError:
            pass  # the child is already gone: its reader reports EOF

    def _read(self) -> None:
        assert self.proc.stdout is not None
        while True:
            try:
                self.inbox.put(pickle.load(self.proc.stdout))
            except Exception:  # noqa: BLE001 - EOF, or garbage from a dying child
                self.inbox.put(("eof",))
                return

    def get(self, timeout_s: float) -> tuple:
        try:
            return self.inbox.get(timeout=max(0.0, timeout_s))
        except queue.Empty:
            return ("overrun",)

    def how_it_ended(self) -> str:
        try:
            code = self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.stop()
            code = self.proc.returncode
        if code is not None and code < 0:
            try:
                how = f"killed by signal {signal.Signals(-code).name}"
            except ValueError:
                how = f"killed by signal {-code}"
        else:
            how = f"exit status {code}"
        self.log.seek(0, os.SEEK_END)
        size = self.log.tell()
        self.log.seek(max(0, size - 300))
        tail = " ".join(self.log.read().decode("utf-8", "replace").split())
        return how + (f"; stderr: {tail}" if tail else "")

    def stop(self) -> None:
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        self.proc.wait()
        self.log.close()


def _failure(check_id: str, expected: dict[str, str], reason: str, elapsed: float) -> CheckOutcome:
    name, _, rest = check_id.partition("[")
    problem = rest[:-1] if rest else None
    reason_expected = expected.get(check_id, expected.get(name))
    status = CheckStatus.FAILED if reason_expected is None else CheckStatus.XFAIL
    return CheckOutcome(check=check_id, name=name, problem=problem, status=status, reason=reason,
                        expected_reason=reason_expected or "", duration_s=elapsed)


def check_solver_isolated(spec: str, target_index: int = 0, *,
                          options: dict[str, Any] | None = None,
                          problem: str | None = None, quick: bool = False,
                          checks: list[str] | None = None,
                          expected_failed_checks: dict[str, str] | None = None,
                          check_time_limit_s: float = DEFAULT_CHECK_TIME_LIMIT_S,
                          memory_limit_mb: int | None = DEFAULT_MEMORY_LIMIT_MB,
                          ) -> ConformanceReport:
    """Run the kit on ``find_solver_classes(spec)[target_index]`` in a limited child process.

    Parameters
    ----------
    spec : str
        Registered name or ``path/to/file.py:Class``.
    check_time_limit_s : float
        Wall-clock limit of each check; one that overruns is killed and failed.
    memory_limit_mb : int or None
        Address-space cap of the checking process.

    Returns
    -------
    ConformanceReport
        Every check, including those whose process died or overran (as failures with
        the reason).  Never a pass for a check that did not report one.

    Raises
    ------
    RuntimeError
        The child could not even list the checks (the solver cannot be loaded there);
        the message gives how it ended.
    """
    expected = dict(expected_failed_checks or {})
    request = IsolatedRequest(spec, target_index, dict(options or {}), problem, quick, checks,
                              expected)
    done: dict[str, CheckOutcome] = {}
    plan: list[str] | None = None
    report: ConformanceReport | None = None
    while plan is None or len(done) < len(plan):
        child = _Child(IsolatedRequest(**{**request.__dict__, "skip": frozenset(done)}),
                       memory_limit_mb)
        current: str | None = None
        started = time.monotonic()
        limit = STARTUP_TIME_LIMIT_S
        try:
            while True:
                msg = child.get(started + limit - time.monotonic())
                kind = msg[0]
                if kind == "plan":
                    _, label, class_path, ids = msg
                    plan = ids
                    if report is None:
                        report = ConformanceReport(solver=label, solver_class=class_path,
                                                   quick=quick)
                elif kind == "start":
                    current, started, limit = msg[1], time.monotonic(), check_time_limit_s
                elif kind == "done":
                    done[msg[1].check] = msg[1]
                    current, started, limit = None, time.monotonic(), STARTUP_TIME_LIMIT_S
                elif kind == "end":
                    break
                elif kind in ("eof", "overrun"):
                    elapsed = time.monotonic() - started
                    if kind == "overrun":
                        child.stop()
                        why = (f"the check did not finish within its {limit:g} s limit; "
                               "its process was killed")
                    else:
                        why = f"the solver ended the checking process ({child.how_it_ended()})"
                    if plan is None:
                        raise RuntimeError(f"{spec}: the solver could not be loaded for checking: "
                                           f"{why}")
                    if current is None:  # between checks: blame the next one
                        current = next(c for c in plan if c not in done)
                    done[current] = _failure(current, expected, why, elapsed)
                    break
        finally:
            child.stop()
    assert report is not None and plan is not None
    report.outcomes.extend(done[c] for c in plan)
    return report


def _child_main(argv: list[str] | None = None) -> int:
    import argparse

    from orderbench.harness.worker import (
        _cap_memory,
        _set_parent_death_signal,
        _start_group_reaper,
    )

    parser = argparse.ArgumentParser(prog="orderbench.testing.isolated")
    parser.add_argument("--memory-bytes", type=int, default=0)
    args = parser.parse_args(argv)
    _set_parent_death_signal()
    reaper_pipe = _start_group_reaper()  # noqa: F841 - held open for the process's life
    out = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # a solver's prints go to stderr, never into the protocol
    sys.stdout = sys.stderr
    _cap_memory(args.memory_bytes)
    request: IsolatedRequest = pickle.load(sys.stdin.buffer)

    def send(message: Any) -> None:
        pickle.dump(message, out, protocol=pickle.HIGHEST_PROTOCOL)
        out.flush()

    from orderbench.registry import find_solver_classes
    from orderbench.testing.kit import (
        _class_path,
        _label,
        expected_reason,
        run_check,
        solver_checks,
    )

    _entry, cls = find_solver_classes(request.spec)[request.target_index]
    solver = cls(**request.options)
    bound_checks = solver_checks(solver, problem=request.problem, quick=request.quick,
                                 checks=request.checks)
    send(("plan", _label(solver), _class_path(cls), [b.id for b in bound_checks]))
    for bound in bound_checks:
        if bound.id in request.skip:
            continue
        send(("start", bound.id))
        send(("done", run_check(bound, solver, expected_reason(bound, request.expected))))
    send(("end",))
    return 0


if __name__ == "__main__":
    # Run the copy imported under the real name, so outcomes pickle as orderbench.testing.*.
    from orderbench.testing.isolated import _child_main as _main  # noqa: PLW0406

    sys.exit(_main())
