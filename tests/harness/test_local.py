"""The local executor: isolation of bad solvers, limits, thread settings, worker reuse."""

from __future__ import annotations

import pytest
from harness_helpers import spec, write_instances

from orderbench.harness.jobs import build_matrix, resolve_solvers
from orderbench.harness.local import THREAD_ENV_VARS, LocalExecutor, WorkerSettings
from orderbench.harness.run import find_instance_files, load_instances

BAD = ["TinyExact", "Raises", "Hangs", "Aborts", "Hog", "Garbage", "SlowWarmup"]


def _jobs(tmp_path, classes, sizes, problems=("no-propagation",), time_limit_s=0.5):
    write_instances(tmp_path / "inst", sizes)
    entries = load_instances(find_instance_files([str(tmp_path / "inst")]))
    choices, _ = resolve_solvers([spec(c) for c in classes], list(problems))
    return build_matrix(entries, choices, seeds=1, time_limit_s=time_limit_s).jobs


@pytest.fixture(scope="module")
def bad_outcomes(tmp_path_factory):
    """One run of every bad solver (and a good one) on one n = 6 instance, 2 workers."""
    jobs = _jobs(tmp_path_factory.mktemp("bad"), BAD, [6])
    settings = WorkerSettings(memory_limit_mb=1024, grace_s=0.5, warmup_time_limit_s=0.5,
                          warmup_compile_allowance_s=0.5)
    with LocalExecutor(2, settings) as ex:
        outcomes = list(ex.run(jobs))
    return {o.job.solver: o for o in outcomes}, len(jobs)


def test_every_bad_job_is_recorded_and_the_run_completes(bad_outcomes):
    """Each job gives exactly one outcome, whatever the solver did."""
    by_solver, n_jobs = bad_outcomes
    assert len(by_solver) == n_jobs == len(BAD)


@pytest.mark.parametrize(("solver", "status", "text"), [
    ("tiny-exact", "optimal", ""),
    ("bad-raise", "error", "RuntimeError: deliberate failure"),
    ("bad-hang", "timeout", "ignored its 0.5 s time limit"),
    ("bad-abort", "error", "SIGABRT"),
    ("bad-hog", "error", "MemoryError"),
    ("bad-garbage", "invalid", "verifier: duplicate-informee"),
    ("bad-warmup", "feasible", ""),
])
def test_bad_solver_statuses(bad_outcomes, solver, status, text):
    """Raise -> error, hang -> timeout (killed), abort -> error with the signal, memory hog ->
    error (MemoryError under RLIMIT_AS), garbage -> invalid with the verifier's message; a
    solver that hangs only in its warm-up still gets its job run."""
    rec = bad_outcomes[0][solver].record
    assert rec.status == status
    assert text in rec.message
    if status != "optimal" and status != "feasible":
        assert rec.cost is None


def test_time_limit_is_enforced_on_a_solver_that_ignores_it(bad_outcomes):
    """The hanging solver is killed within limit + grace (+ scheduling slack), not an hour."""
    rec = bad_outcomes[0]["bad-hang"].record
    assert 0.9 <= rec.runtime_s < 10.0


def test_thread_limits_and_memory_cap_reach_the_worker(tmp_path):
    """Every thread variable is set to the requested count and RLIMIT_AS to the cap."""
    jobs = _jobs(tmp_path, ["EnvReporter"], [4])
    with LocalExecutor(1, WorkerSettings(threads=3, memory_limit_mb=2048)) as ex:
        (outcome,) = list(ex.run(jobs))
    stats = outcome.record.stats
    assert {stats[v] for v in THREAD_ENV_VARS} == {"3"}
    assert stats["rlimit_as"] == 2048 * 1024 * 1024


def test_workers_persist_between_jobs_and_across_runs(tmp_path):
    """One worker serves every job (no process start per job), also in a second run() call."""
    jobs = _jobs(tmp_path, ["EnvReporter"], [4, 5, 6])
    with LocalExecutor(1, WorkerSettings()) as ex:
        pids = [o.record.stats["pid"] for o in ex.run(jobs)]
        pids += [o.record.stats["pid"] for o in ex.run(jobs[:1])]
    assert len(set(pids)) == 1 and len(pids) == 4


def test_a_killed_worker_is_replaced_and_later_jobs_run(tmp_path):
    """After a hang is killed, the following jobs on a single worker still complete."""
    jobs = _jobs(tmp_path, ["Hangs", "InOrder"], [4, 5], time_limit_s=0.3)
    hang = [j for j in jobs if j.solver == "bad-hang"][:1]
    fine = [j for j in jobs if j.solver == "in-order"]
    settings = WorkerSettings(grace_s=0.3, warmup=False)
    with LocalExecutor(1, settings) as ex:
        outcomes = list(ex.run(hang + fine))
    assert [o.record.status for o in outcomes] == ["timeout", "feasible", "feasible"]
    assert outcomes[0].worker != outcomes[1].worker


@pytest.mark.parametrize(("warmup", "calls"), [(True, [3, 4, 5]), (False, [1, 2, 3])])
def test_each_solver_is_warmed_up_once_per_worker(tmp_path, warmup, calls):
    """With warm-up, one untimed solve per warm-up size (WARMUP_SIZES: two) precedes the
    first timed job of a worker, only once."""
    jobs = _jobs(tmp_path, ["CallCounter"], [6, 7, 8])
    with LocalExecutor(1, WorkerSettings(warmup=warmup)) as ex:
        outcomes = list(ex.run(jobs))
    assert [o.record.stats["calls"] for o in outcomes] == calls


@pytest.mark.parametrize(("warmup", "status"), [(True, "feasible"), (False, "timeout")])
def test_the_warm_up_hook_runs_in_the_warm_up_phase(tmp_path, warmup, status):
    """A solver's warm_up() hook (1.5 s here) runs on the warm-up phase's clock, not on the
    job's: with warm-up the 0.3 s job is answered; without, the hook runs inside the job
    (solve() calls it) and the watchdog ends it at limit + grace = 0.6 s."""
    jobs = _jobs(tmp_path, ["SlowWarmUpHook"], [6], time_limit_s=0.3)
    settings = WorkerSettings(grace_s=0.3, warmup=warmup, warmup_time_limit_s=0.3)
    with LocalExecutor(1, settings) as ex:
        outcomes = list(ex.run(jobs))
    assert [o.record.status for o in outcomes] == [status]
