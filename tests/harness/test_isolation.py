"""A solver cannot distort other jobs: leftovers, huge answers, endless output, planted
symlinks, and subprocesses outliving a killed harness (issue 11, points 2, 6, 10)."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from harness_helpers import spec, write_instances

from orderbench.harness.jobs import build_matrix, resolve_solvers
from orderbench.harness.local import LocalExecutor, WorkerSettings
from orderbench.harness.run import find_instance_files, load_instances

FAST = WorkerSettings(grace_s=1.0, warmup=False)


def _jobs(tmp_path: Path, classes: list[str], sizes: list[int], options=None, time_limit_s=5.0):
    write_instances(tmp_path / "inst", sizes)
    entries = load_instances(find_instance_files([str(tmp_path / "inst")]))
    choices, _ = resolve_solvers([spec(c) for c in classes], ["no-propagation"], options)
    return build_matrix(entries, choices, seeds=1, time_limit_s=time_limit_s).jobs


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rsplit(b")", 1)[1].split()[0] != b"Z"
    except OSError:
        return False


def _wait_dead(pids: list[int], timeout_s: float = 60.0) -> list[int]:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end and any(_alive(p) for p in pids):
        time.sleep(0.1)
    return [p for p in pids if _alive(p)]


def test_a_leftover_thread_is_recorded_and_its_worker_replaced(tmp_path):
    jobs = _jobs(tmp_path, ["LeavesThread", "InOrder"], [5])
    with LocalExecutor(1, FAST) as ex:
        outcomes = {o.job.solver: o for o in ex.run(jobs)}
    bad, good = outcomes["bad-thread"], outcomes["in-order"]
    assert bad.record.status == "feasible"
    assert "leftover-spinner" in bad.record.stats["harness_leftovers"]
    assert "worker was replaced" in bad.record.message
    assert "harness_leftovers" not in good.record.stats
    assert good.worker != bad.worker  # the next job ran in a fresh worker


def test_a_leftover_child_process_is_killed_and_recorded(tmp_path):
    pid_file = tmp_path / "pids.txt"
    jobs = _jobs(tmp_path, ["LeavesChild"], [5],
                 options={"bad-child": {"pid_file": str(pid_file)}})
    with LocalExecutor(1, FAST) as ex:
        (outcome,) = list(ex.run(jobs))
    assert "child process" in outcome.record.stats["harness_leftovers"]
    pids = [int(x) for x in pid_file.read_text().split()]
    assert _wait_dead(pids) == []


def test_subprocesses_of_a_running_job_die_with_a_killed_harness(tmp_path):
    """kill -9 of the main process: the solver's child (CBC, here a sleep) must not run on."""
    pid_file = tmp_path / "pids.txt"
    inst = tmp_path / "inst"
    write_instances(inst, [5])
    code = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from test_isolation import _jobs, FAST
        from orderbench.harness.local import LocalExecutor
        from pathlib import Path
        jobs = _jobs(Path({str(tmp_path)!r}), ["LeavesChild"], [5], time_limit_s=600,
                     options={{"bad-child": {{"pid_file": {str(pid_file)!r}, "hang": True}}}})
        with LocalExecutor(1, FAST) as ex:
            list(ex.run(jobs))
    """)
    main = subprocess.Popen([sys.executable, "-c", code])
    try:
        end = time.monotonic() + 120
        while not (pid_file.exists() and pid_file.read_text().strip()):
            assert time.monotonic() < end and main.poll() is None, "the job never started"
            time.sleep(0.1)
        pids = [int(x) for x in pid_file.read_text().split()]
        assert all(_alive(p) for p in pids)
    finally:
        main.send_signal(signal.SIGKILL)
        main.wait(timeout=60)
    assert _wait_dead(pids) == []


def test_a_huge_answer_is_an_error_not_a_timeout(tmp_path):
    jobs = _jobs(tmp_path, ["HugeAnswer"], [5], options=None, time_limit_s=1.0)
    jobs += _jobs(tmp_path / "b", ["HugeAnswer"], [5],
                  options={"bad-huge": {"where": "stats"}}, time_limit_s=1.0)
    with LocalExecutor(1, FAST) as ex:
        outcomes = list(ex.run(jobs))
    message_job = next(o for o in outcomes if o.job.options == {})
    stats_job = next(o for o in outcomes if o.job.options)
    # A long message is cut and huge stats dropped, with a note; the answer is kept.
    assert message_job.record.status == "feasible" and len(message_job.record.message) < 5000
    assert stats_job.record.status == "feasible"
    assert "stats_dropped" in stats_job.record.stats and len(message_job.worker) > 0


def test_a_reply_over_the_cap_becomes_an_error_record(tmp_path):
    """The worker's backstop for whatever else could make a reply huge."""
    import dataclasses

    from orderbench.harness import worker

    (job,) = _jobs(tmp_path, ["InOrder"], [5])
    rec = dataclasses.replace(_record(job), stats={"blob": "x" * (worker.MAX_REPLY_BYTES + 1)})
    reply = worker._capped(worker.WorkRequest(1, job, False, 1.0),
                           worker.WorkReply(rec, 0.1, 0.1, False))
    assert reply.record.status == "error" and "MiB cap" in reply.record.message


def _record(job):
    from orderbench.harness.outcome import failure_record
    from orderbench.solution import Status

    return failure_record(job, Status.TIMEOUT, "", 0.1)


def test_endless_output_is_stopped_at_the_log_cap(tmp_path):
    jobs = _jobs(tmp_path, ["Chatty"], [5], time_limit_s=120)
    settings = WorkerSettings(grace_s=1.0, warmup=False, max_log_bytes=2 * 2**20)
    logs = tmp_path / "logs"
    with LocalExecutor(1, settings, log_dir=logs) as ex:
        (outcome,) = list(ex.run(jobs))
    assert outcome.record.status == "error" and "MiB to stdout/stderr" in outcome.record.message
    assert (logs / "worker-0.log").stat().st_size < 3 * 2**20


def test_a_planted_log_symlink_is_not_followed(tmp_path):
    logs = tmp_path / "results" / "logs"
    logs.mkdir(parents=True)
    outside = tmp_path / "outside.txt"
    outside.write_text("keep me")
    (logs / "worker-0.log").symlink_to(outside)
    jobs = _jobs(tmp_path, ["InOrder"], [5])
    with LocalExecutor(1, FAST, log_dir=logs) as ex:
        (outcome,) = list(ex.run(jobs))
    assert outcome.record.status == "feasible"
    assert outside.read_text() == "keep me"
    assert not (logs / "worker-0.log").is_symlink()
