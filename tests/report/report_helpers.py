"""Helpers of the report tests: a results store written row by row from hand-made outcomes."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from orderbench.generate import generate
from orderbench.harness.jobs import InstanceEntry, Job, Skip
from orderbench.harness.outcome import JobOutcome
from orderbench.harness.store import ResultStore
from orderbench.instance_io import instance_to_dict
from orderbench.solution import SolveRecord


def entry(name: str, n: int, seed: int, reference: dict | None = None) -> InstanceEntry:
    inst = dataclasses.replace(generate("uniform", n, seed=seed), name=name,
                               reference=reference or {})
    return InstanceEntry(inst, f"{name}.json")


def outcome(e: InstanceEntry, solver: str, status: str, cost: float | None, wall_s: float,
            problem: str = "no-propagation", bound: float | None = None) -> JobOutcome:
    inst = e.instance
    job = Job(instance_name=inst.name, instance_sha256=e.sha256, instance_doc=instance_to_dict(inst),
              n=inst.n, problem=problem, solver=solver, solver_spec=solver, options={}, seed=0,
              time_limit_s=10.0)
    rec = SolveRecord(instance=inst.name, problem=problem, solver=solver, status=status,
                      cost=cost, bound=bound,
                      meetings=[[0, j] for j in range(1, inst.n)] if cost is not None else None,
                      runtime_s=wall_s, seed=0, time_limit_s=10.0)
    return JobOutcome(job, rec, wall_s, wall_s, "hand")


def write_store(results: Path) -> Path:
    """Two solvers on two instances, one skipped cell, stored through ResultStore."""
    a = entry("inst-a", 5, 0)
    b = entry("inst-b", 9, 1, {"no-propagation": {"value": 8.0, "bound": 7.5, "source": "hand"}})
    with ResultStore(results) as store:
        run = store.start_run("orderbench run (hand)", 3, {"settings": {"time_limit_s": 10.0}})
        store.add_instances([a, b])
        for o in (outcome(a, "exact", "optimal", 4.0, 0.5, bound=4.0),
                  outcome(a, "heur", "feasible", 5.0, 0.01),
                  outcome(b, "heur", "feasible", 8.8, 0.02)):
            store.add_outcome(run, o)
        store.add_skips(run, [Skip("inst-b", b.sha256, 9, "no-propagation", "exact",
                                   "n above max_n = 7")])
        store.finish_run(run, {"jobs_run": 3})
    return results
