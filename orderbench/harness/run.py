"""One benchmark run: resolve instances and solvers, build and shuffle the matrix, run the
jobs on an executor and store each outcome as it arrives.

:func:`run_benchmark` is what ``orderbench run`` calls; tests and scripts call it directly.
"""

from __future__ import annotations

import contextlib
import glob
import logging
import math
import secrets
import sys
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from orderbench.harness.jobs import (
    HarnessError,
    MAX_TIME_LIMIT_S,
    HarnessParameterError,
    InstanceEntry,
    Matrix,
    SolverChoice,
    StopPolicy,
    build_matrix,
    check_problems,
    resolve_solvers,
    shuffled,
)
from orderbench.harness.local import THREAD_ENV_VARS, LocalExecutor, WorkerSettings
from orderbench.harness.lock import run_lock
from orderbench.harness.metadata import run_metadata
from orderbench.harness.outcome import JobOutcome
from orderbench.harness.store import ResultStore
from orderbench.instance_io import read_instance

log = logging.getLogger(__name__)

#: The default instance set of ``orderbench run`` with no arguments.
DEFAULT_INSTANCES = "instances/quick"
#: Default per-job time limit: most quick-suite jobs finish far sooner; exact solvers on
#: the largest quick instances may use it, which keeps the default run to a few minutes.
DEFAULT_TIME_LIMIT_S = 10.0
DEFAULT_RESULTS_DIR = "results"
#: Statuses that ``--resume --retry-errors`` runs again.
RETRIED_STATUSES = ("error",)
#: The executors a run can use (:attr:`RunConfig.executor`).
EXECUTORS = ("local", "dask")


@dataclass
class RunConfig:
    """Everything ``orderbench run`` takes.

    Attributes
    ----------
    instances : list of str
        Instance files, directories (every ``*.json`` inside) or glob patterns; empty
        means :data:`DEFAULT_INSTANCES`.
    problems : list of str
        Problem kinds; empty means both.
    solvers : list of str or None
        Solver names or file specs; None means every registered solver that applies.
    options : dict
        ``{solver: {option: value}}``.
    time_limit_s, seeds, workers :
        Per-job limit, number of seeds (non-deterministic solvers), parallel jobs.
    executor : str
        ``"local"`` or ``"dask"`` (then ``scheduler`` is the address).
    results_dir : str
        Directory of the store and the report.
    resume : bool
        Skip jobs already in the store (without it, stored jobs are re-run and replaced).
    retry_errors : bool
        With ``resume``: run again the stored jobs of status ``error`` (a worker killed from
        outside, a crash that may not recur); their rows are replaced.
    schedule_seed : int or None
        Seed of the shuffled order; None draws one (and records it).
    settings : WorkerSettings
        Threads, memory cap, grace, warm-up.
    progress : bool
        Show a progress bar on stderr.
    stop_policy : StopPolicy
        Stopping rules of the anytime jobs (docs/spec.md §10.3); by default a heuristic stops
        when it reaches the instance's certified lower bound.
    """

    instances: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    solvers: list[str] | None = None
    options: dict[str, dict[str, Any]] = field(default_factory=dict)
    time_limit_s: float = DEFAULT_TIME_LIMIT_S
    seeds: int = 1
    workers: int = 2
    executor: str = "local"
    scheduler: str | None = None
    results_dir: str = DEFAULT_RESULTS_DIR
    resume: bool = False
    retry_errors: bool = False
    schedule_seed: int | None = None
    settings: WorkerSettings = field(default_factory=WorkerSettings)
    progress: bool = True
    stop_policy: StopPolicy = field(default_factory=StopPolicy)


@dataclass
class RunSummary:
    """What a run did, for the closing line and the ``runs`` table."""

    run_id: int
    results_dir: str
    jobs_in_matrix: int
    jobs_run: int
    jobs_already_stored: int
    cells_skipped: int
    status_counts: dict[str, int]
    wall_s: float
    schedule_seed: int
    interrupted: bool = False
    notes: list[str] = field(default_factory=list)

    def line(self) -> str:
        """One clean summary line."""
        counts = ", ".join(f"{v} {k}" for k, v in sorted(self.status_counts.items())) or "nothing"
        extra = []
        if self.jobs_already_stored:
            extra.append(f"{self.jobs_already_stored} already stored")
        if self.cells_skipped:
            extra.append(f"{self.cells_skipped} cells skipped as n > max_n")
        more = f" ({'; '.join(extra)})" if extra else ""
        verb = "interrupted after" if self.interrupted else "ran"
        return (f"orderbench run: {verb} {self.jobs_run} jobs in {self.wall_s:.1f} s: "
                f"{counts}{more}; results in {self.results_dir}")

    def to_dict(self) -> dict[str, Any]:
        """The summary as a JSON-ready dict (stored with the run)."""
        return asdict(self)


def find_instance_files(patterns: Sequence[str]) -> list[Path]:
    """Instance files from files, directories and glob patterns (sorted, unique).

    Raises
    ------
    HarnessError
        A pattern matches nothing (the default set is looked up next to the package too).
    """
    if not patterns:
        default = Path(DEFAULT_INSTANCES)
        if not default.is_dir():
            beside_package = Path(__file__).resolve().parents[2] / DEFAULT_INSTANCES
            if beside_package.is_dir():
                default = beside_package
        if not default.is_dir():
            raise HarnessParameterError("patterns", "not given, and there is no default "
                                        f"instance set at {DEFAULT_INSTANCES}/")
        patterns = [str(default)]
    files: list[Path] = []
    for pattern in patterns:
        if not pattern.strip():  # Path("") is the current folder: every *.json in it
            raise HarnessParameterError("patterns", "is empty: name files, folders or globs",
                                        item=pattern)
        p = Path(pattern)
        if p.is_dir():
            found = sorted(p.glob("*.json"))
        elif p.is_file():
            found = [p]
        else:
            found = sorted(Path(x) for x in glob.glob(pattern, recursive=True) if Path(x).is_file())
        if not found:
            raise HarnessParameterError("patterns", "no instance files found", item=pattern)
        files.extend(found)
    return list(dict.fromkeys(f.resolve() for f in files))


def load_instances(files: Sequence[Path]) -> list[InstanceEntry]:
    """Read every file (an unreadable one stops the run with its file and field named)."""
    entries = []
    for f in files:
        entries.append(InstanceEntry(read_instance(f), str(f)))
    return entries


def _progress_bar(total: int, enabled: bool):
    if not enabled or total == 0:
        return None
    from tqdm import tqdm

    # delay: runs that end within a few seconds show no bar at all; disable=None: no bar
    # when stderr is not a terminal (CI logs would fill with carriage returns).
    return tqdm(total=total, unit="job", file=sys.stderr, delay=3.0, dynamic_ncols=True,
                leave=False, disable=None, mininterval=0.5)


def _check_executor(config: RunConfig) -> None:
    if config.executor not in EXECUTORS:
        raise HarnessParameterError("executor", f"must be one of {', '.join(EXECUTORS)}, got "
                                    f"{config.executor!r}")
    if config.executor == "dask" and not config.scheduler:
        raise HarnessParameterError("scheduler", "is needed with the Dask executor (its address)")
    if config.executor == "local" and config.workers < 1:
        raise HarnessParameterError("workers", f"must be at least 1, got {config.workers}")
    if config.schedule_seed is not None and not 0 <= config.schedule_seed < 2**63:
        # Stored as SQLite INTEGER (signed 64 bits).
        raise HarnessParameterError("schedule_seed", "must be in [0, 2**63 - 1], got "
                                    f"{config.schedule_seed}")
    grace = config.settings.grace_s
    if grace is not None and not (math.isfinite(grace) and 0 <= grace <= MAX_TIME_LIMIT_S):
        raise HarnessParameterError("grace_s", f"must be in [0, {MAX_TIME_LIMIT_S:g}] seconds, "
                                    f"got {grace}")


def _make_executor(config: RunConfig, jobs: int):
    if config.executor == "local":
        executor = LocalExecutor(config.workers, config.settings,
                                 log_dir=Path(config.results_dir) / "logs")
        # Workers import numpy & co. (~0.5 s); start them now, while the parent opens the
        # store and writes the run's metadata: no more than the run's jobs can keep busy.
        executor.prestart(jobs)
        return executor
    from orderbench.harness.dask_executor import DaskExecutor

    assert config.scheduler is not None
    return DaskExecutor(config.scheduler, config.settings)


@dataclass
class _Plan:
    entries: list[InstanceEntry]
    choices: list[SolverChoice]
    notes: list[str]
    matrix: Matrix
    problems: list[str]


def _plan(config: RunConfig) -> _Plan:
    problems = check_problems(config.problems)
    entries = load_instances(find_instance_files(config.instances))
    choices, notes = resolve_solvers(config.solvers, problems, config.options)
    if not choices:
        raise HarnessError("no solvers to run: none is registered for "
                           f"{', '.join(problems)} (see `orderbench solvers`)")
    matrix = build_matrix(entries, choices, seeds=config.seeds, time_limit_s=config.time_limit_s,
                          stop_policy=config.stop_policy)
    return _Plan(entries, choices, notes, matrix, problems)


def _metadata(config: RunConfig, plan: _Plan, argv: list[str], schedule_seed: int) -> dict[str, Any]:
    solvers = {f"{c.name} ({c.problem})": {"name": c.name, "spec": c.spec, "problem": c.problem,
                                           "version": c.version, "options": c.options,
                                           "tags": c.tags} for c in plan.choices}
    settings = {
        "executor": config.executor, "scheduler": config.scheduler, "workers": config.workers,
        "threads_per_job": config.settings.threads,
        "thread_env_vars": list(THREAD_ENV_VARS),
        "memory_limit_mb": config.settings.memory_limit_mb, "grace_s": config.settings.grace_s,
        "grace_rule": "2 s + 10% of the limit", "warmup": config.settings.warmup,
        "time_limit_s": config.time_limit_s, "seeds": config.seeds, "problems": plan.problems,
        "resume": config.resume, "retry_errors": config.retry_errors, "instances": [e.path for e in plan.entries],
        "stop_policy": asdict(config.stop_policy),
    }
    from orderbench import calibration  # numba: imported only when a run starts

    cal, source = calibration.for_run()
    return run_metadata(solvers=solvers, settings=settings, command_line=argv,
                        calibration={**cal.to_dict(), "source": source.value},
                        schedule_seed=schedule_seed)


def run_benchmark(config: RunConfig, command_line: Sequence[str] | None = None) -> RunSummary:
    """Run the matrix of ``config``, storing every outcome as it finishes.

    Raises
    ------
    HarnessError, InstanceFileError
        Bad instances, solvers or settings (before any job runs).
    """
    t0 = time.perf_counter()
    argv = list(command_line if command_line is not None else sys.argv)
    _check_executor(config)
    plan = _plan(config)  # every argument error surfaces here, before anything is started
    with contextlib.ExitStack() as stack:
        # Before any worker starts: a second live run on this store is refused, not merged.
        stack.enter_context(run_lock(config.results_dir))
        executor = stack.enter_context(_make_executor(config, len(plan.matrix.jobs)))
        schedule_seed = (secrets.randbelow(2**31) if config.schedule_seed is None
                         else int(config.schedule_seed))
        store = stack.enter_context(ResultStore(config.results_dir))
        # A stored job counts as done only if it ran the same solver version: a solver whose
        # algorithm changed (version bumped) is re-run, and its row replaced.
        stored = (store.stored_versions(except_statuses=RETRIED_STATUSES if config.retry_errors
                                        else ()) if config.resume else {})
        todo = [j for j in plan.matrix.jobs if stored.get(j.key) != j.solver_version]
        schedule = shuffled(todo, schedule_seed)
        run_id = store.start_run(" ".join(argv), schedule_seed,
                                 _metadata(config, plan, argv, schedule_seed))
        store.add_instances(plan.entries)
        store.add_skips(run_id, plan.matrix.skips)
        for note in plan.notes:
            log.warning("%s", note)
        summary = RunSummary(run_id, str(config.results_dir), len(plan.matrix.jobs), 0,
                             len(plan.matrix.jobs) - len(todo), len(plan.matrix.skips), {}, 0.0,
                             schedule_seed, notes=plan.notes)
        counts: Counter[str] = Counter()
        bar = _progress_bar(len(schedule), config.progress)
        try:
            for outcome in executor.run(schedule):
                _store(store, run_id, outcome, counts)
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix_str(_postfix(counts), refresh=False)
        except KeyboardInterrupt:
            summary.interrupted = True
            raise
        finally:
            if bar is not None:
                bar.close()
            summary.jobs_run = sum(counts.values())
            summary.status_counts = dict(counts)
            summary.wall_s = time.perf_counter() - t0
            store.finish_run(run_id, summary.to_dict())
    return summary


def _store(store: ResultStore, run_id: int, outcome: JobOutcome, counts: Counter[str]) -> None:
    store.add_outcome(run_id, outcome)
    status = outcome.record.status
    counts[status.value] += 1
    if status.is_failure:
        log.info("%s: %s: %s", outcome.job.label(), status, outcome.record.message)


def _postfix(counts: Counter[str]) -> str:
    return " ".join(f"{k}={v}" for k, v in sorted(counts.items()))

