"""Anytime jobs in the harness: traces stored, killed jobs keep their last incumbent, the
run's stopping rules reach the solver (docs/spec.md §10)."""

from __future__ import annotations

import dataclasses
import json
import sqlite3

from harness_helpers import spec, write_instances

from orderbench.brute_force import brute_force
from orderbench.generate import generate
from orderbench.harness.jobs import StopPolicy
from orderbench.harness.local import WorkerSettings
from orderbench.harness.run import RunConfig, run_benchmark
from orderbench.harness.store import store_path
from orderbench.instance_io import write_instance
from orderbench.report.load import load_results
from orderbench.verify import verify

FAST = WorkerSettings(grace_s=0.5, warmup_time_limit_s=0.5, warmup=False)


def _run(instances, results, solver, **kw):
    config = RunConfig(instances=[str(instances)], solvers=[spec(solver)], results_dir=str(results),
                       workers=1, time_limit_s=kw.pop("time_limit_s", 1.0), progress=False,
                       settings=FAST, problems=["no-propagation"], **kw)
    return run_benchmark(config, command_line=["orderbench", "run"])


def _jobs(results):
    with sqlite3.connect(store_path(results)) as conn:
        conn.row_factory = sqlite3.Row
        return [dict(r) for r in conn.execute("SELECT * FROM jobs")]


def test_killed_job_keeps_its_last_incumbent_verified(tmp_path):
    """The watchdog kills the solve; the record is a timeout with the last incumbent's
    verified cost and meetings, and the relayed trace."""
    folder = tmp_path / "inst"
    (path,) = write_instances(folder, [6])
    _run(folder, tmp_path / "r", "ReportsThenHangs")
    (job,) = _jobs(tmp_path / "r")
    assert job["status"] == "timeout"
    meetings = json.loads(job["meetings"])
    assert meetings == [[0, j] for j in range(1, 6)]
    inst = load_results(tmp_path / "r")
    from orderbench.instance_io import read_instance
    expected = verify(read_instance(path), "no-propagation", meetings).cost
    assert job["cost"] == expected
    assert "verified and kept" in job["message"]
    (trace,) = inst.traces.values()
    assert trace.incumbents[-1].value == expected


def test_killed_job_does_not_keep_a_broken_incumbent(tmp_path):
    """An incumbent that fails the verifier is dropped: a timeout without a cost."""
    folder = tmp_path / "inst"
    write_instances(folder, [5])
    _run(folder, tmp_path / "r", "ReportsBrokenThenHangs")
    (job,) = _jobs(tmp_path / "r")
    assert job["status"] == "timeout" and job["cost"] is None and job["meetings"] is None
    assert "not kept: verifier" in job["message"]


def test_trace_is_stored_and_plugins_without_progress_have_none(tmp_path):
    """A reporting solver's job has a trace row whose last point is the verified cost; a
    solver whose _solve takes no progress has no row."""
    folder = tmp_path / "inst"
    write_instances(folder, [6])
    _run(folder, tmp_path / "a", "CountsIterations", time_limit_s=0.3,
         stop_policy=StopPolicy(at_bound=False))
    _run(folder, tmp_path / "b", "InOrder")
    (job,) = _jobs(tmp_path / "a")
    data = load_results(tmp_path / "a")
    assert list(data.traces) == [job["job_key"]]
    assert data.traces[job["job_key"]].incumbents[-1].value == job["cost"]
    assert load_results(tmp_path / "b").traces == {}


def test_stop_at_bound_ends_an_anytime_job_at_the_optimum(tmp_path):
    """With the instance's proven optimum as its reference, a heuristic already at the
    optimum stops at once (stop_reason lower-bound); without the policy it runs its limit."""
    inst = generate("uniform", 5, seed=3)
    order = list(range(1, 5))
    from orderbench.solution import Solution
    cost = verify(inst, "no-propagation", Solution.from_order(order)).cost
    opt = brute_force(inst, "no-propagation").cost
    # The in-order path is the solver's only incumbent: make it the reference optimum by
    # giving the file a reference equal to it only if it is optimal; otherwise use its
    # cost as a best-known value with that bound (a valid bound: it is the exact optimum).
    assert opt <= cost
    ref = {"no-propagation": {"status": "best-known", "value": cost, "bound": cost}}
    if opt < cost:
        ref = {"no-propagation": {"status": "best-known", "value": cost, "bound": opt}}
    folder = tmp_path / "inst"
    folder.mkdir()
    write_instance(dataclasses.replace(inst, name="u5", reference=ref), folder / "u5.json")
    _run(folder, tmp_path / "on", "CountsIterations", time_limit_s=3.0,
         stop_policy=StopPolicy(at_bound=True, target_rel_gap=0.0))
    (job,) = _jobs(tmp_path / "on")
    stats = json.loads(job["stats"])
    # The target (the reference value, which the incumbent equals) fires at once; the wall
    # time only has to show the job did not run out its 3 s (a margin for a loaded machine).
    assert stats["stop_reason"] in ("lower-bound", "target") and job["wall_s"] < 0.9 * 3.0
    _run(folder, tmp_path / "off", "CountsIterations", time_limit_s=0.5,
         stop_policy=StopPolicy(at_bound=False))
    (job,) = _jobs(tmp_path / "off")
    assert "stop_reason" not in json.loads(job["stats"]) and job["wall_s"] >= 0.5


def test_cli_stopping_flags_reach_the_jobs_and_the_metadata(tmp_path):
    """`run --stop-no-improvement-iterations 3`: the anytime job stops for that reason, and
    the run's metadata records the policy."""
    from orderbench.cli import main
    from orderbench.harness.store import ResultStore

    folder = tmp_path / "inst"
    write_instances(folder, [6])
    assert main(["run", "--instances", str(folder), "--solver", spec("CountsIterations"),
                 "--problem", "no-propagation", "--time-limit", "5", "--results",
                 str(tmp_path / "r"), "--no-progress", "--no-report", "--no-warmup",
                 "--workers", "1", "--stop-no-improvement-iterations", "3"]) == 0
    (job,) = _jobs(tmp_path / "r")
    stats = json.loads(job["stats"])
    assert stats["stop_reason"] == "no-improvement-iterations" and stats["iterations"] == 2
    with ResultStore(tmp_path / "r") as store:
        (run,) = store.runs()
    assert run["metadata"]["settings"]["stop_policy"]["no_improvement_iterations"] == 3
