"""Crash test of the store: kill -9 of the main process and of workers, then ``--resume``.

Each round starts ``orderbench run --resume`` on one results directory and, at a random
moment, SIGKILLs either the main process or one of its workers (a worker kill lets the run
go on with a replacement, and the main process is killed later in the round).  After the
rounds, one ``--resume`` run completes the matrix, and ``--resume --retry-errors`` re-runs
the jobs recorded as ``error`` because their worker was killed.  The table gives:

- jobs expected (the matrix), stored, duplicated (keys stored twice) and lost (never stored);
- solves that ran more than once (jobs in flight when their process was killed);
- ``error`` rows left after ``--resume`` and after ``--resume --retry-errors``;
- processes of the run still alive 10 s after a kill of the main process (must be 0).

Timings depend on the machine's load (the kill moments are random, so only the counts
matter).  Run::

    .venv/bin/python benchmarks/bench_crash_resume.py --rounds 12 --seed 0

The table goes to a new file in results/benchmarks/runs/ (``--replace``: the shipped
results/benchmarks/crash_resume.md).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from orderbench.solution import Solution, SolverResult, Status
from orderbench.solver_api import BaseSolver, SolverTags

BOTH = frozenset({"no-propagation", "propagation"})
RUN = [sys.executable, "-c", "import sys; from orderbench.cli import main; sys.exit(main())", "run"]


class Sleepy(BaseSolver):
    """Sleeps a little (so kills land mid-job), logs each solve, answers in index order."""

    name = "sleepy"
    tags = SolverTags(problems=BOTH, exact=False, deterministic=False)

    def __init__(self, sleep_s: float = 0.3, log_path: str = ""):
        self.sleep_s = sleep_s
        self.log_path = log_path

    def _solve(self, problem, *, time_limit_s, seed):
        if self.log_path:  # logged as the solve starts: a job killed in flight shows too
            with open(self.log_path, "a", encoding="utf-8") as fh:
                fh.write(f"{problem.instance.name} {problem.kind} {seed}\n")
        time.sleep(self.sleep_s)
        return SolverResult(Status.FEASIBLE, Solution.from_order(range(1, problem.n)))


@dataclasses.dataclass
class Tally:
    """What the rounds did and what the store holds at the end."""

    rounds: int = 0
    main_kills: int = 0
    worker_kills: int = 0
    finished_runs: int = 0
    stray_processes: int = 0
    expected: int = 0
    stored: int = 0
    duplicated: int = 0
    lost: int = 0
    solved_more_than_once: int = 0
    errors_after_resume: int = 0
    errors_after_retry: int = 0
    lost_after_retry: int = 0


def _children(pid: int) -> list[int]:
    """Worker processes whose parent is ``pid``."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_bytes()
            cmdline = Path(f"/proc/{entry}/cmdline").read_bytes()
        except OSError:
            continue
        fields = stat[stat.rfind(b")") + 2:].split()
        if int(fields[1]) == pid and b"orderbench.harness.worker" in cmdline and fields[0] != b"Z":
            found.append(int(entry))
    return found


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_bytes()
    except OSError:
        return False
    return stat[stat.rfind(b")") + 2:].split()[0] != b"Z"


def _descendants_of_group(pgids: set[int]) -> list[int]:
    """Live processes in the given process groups (workers, their reapers, solver children)."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_bytes()
        except OSError:
            continue
        fields = stat[stat.rfind(b")") + 2:].split()
        if int(fields[3]) in pgids and fields[0] != b"Z":
            found.append(int(entry))
    return found


def _command(instances: Path, results: Path, solve_log: Path, sleep_s: float,
             extra: list[str]) -> list[str]:
    return [*RUN, "--instances", str(instances), "--solvers", f"{Path(__file__).resolve()}:Sleepy",
            "--option", f"sleepy:sleep_s={sleep_s}", "--option", f'sleepy:log_path="{solve_log}"',
            "--seeds", "3", "--workers", "2", "--results", str(results), "--no-progress",
            "--no-report", "--no-warmup", "--time-limit", "30", *extra]


def _solves_started(solve_log: Path) -> int:
    try:
        return solve_log.read_bytes().count(b"\n")
    except OSError:
        return 0


def _round(cmd: list[str], solve_log: Path, rng: np.random.Generator, tally: Tally) -> None:
    before = _solves_started(solve_log)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    seen_groups: set[int] = set()
    kill_worker = rng.random() < 0.5
    # The kill lands at a random moment once jobs are running (start-up takes seconds on
    # a loaded machine; a kill before any job would test little).
    started_by = time.monotonic() + 120.0
    while (proc.poll() is None and _solves_started(solve_log) == before
           and time.monotonic() < started_by):
        seen_groups.update(_children(proc.pid))  # a worker leads its own process group
        time.sleep(0.02)
    first_kill_at = time.monotonic() + float(rng.uniform(0.0, 1.5))
    while proc.poll() is None and time.monotonic() < first_kill_at:
        seen_groups.update(_children(proc.pid))
        time.sleep(0.02)
    if proc.poll() is not None:
        tally.finished_runs += 1
        return
    if kill_worker:
        workers = _children(proc.pid)
        if workers:
            os.kill(int(rng.choice(workers)), signal.SIGKILL)
            tally.worker_kills += 1
        # The run goes on with a replacement worker; the main process dies a bit later.
        later = time.monotonic() + float(rng.uniform(0.3, 2.0))
        while proc.poll() is None and time.monotonic() < later:
            seen_groups.update(_children(proc.pid))
            time.sleep(0.02)
        if proc.poll() is not None:
            tally.finished_runs += 1
            return
    seen_groups.update(_children(proc.pid))
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    tally.main_kills += 1
    end = time.monotonic() + 10.0
    while time.monotonic() < end and _descendants_of_group(seen_groups):
        time.sleep(0.1)
    tally.stray_processes += len(_descendants_of_group(seen_groups))


def _store_counts(results: Path) -> tuple[set[tuple], int, int]:
    with sqlite3.connect(results / "orderbench.sqlite") as conn:
        rows = conn.execute("SELECT instance, problem, seed, status FROM jobs").fetchall()
        dup = conn.execute("SELECT COUNT(*) FROM (SELECT instance, problem, solver, seed, "
                           "COUNT(*) AS c FROM jobs GROUP BY 1, 2, 3, 4 HAVING c > 1)"
                           ).fetchone()[0]
    keys = {(i, p, s) for i, p, s, _ in rows}
    errors = sum(1 for *_, st in rows if st == "error")
    return keys, int(dup), errors


def run(rounds: int, seed: int, instances_n: int, sleep_s: float) -> Tally:
    """Run the crash rounds and the final resumes in a temporary folder."""
    from orderbench.generate import generate
    from orderbench.instance_io import write_instance

    rng = np.random.default_rng(seed)
    tally = Tally(rounds=rounds)
    with tempfile.TemporaryDirectory(prefix="orderbench-crash-") as tmp:
        folder = Path(tmp)
        inst_dir = folder / "instances"
        inst_dir.mkdir()
        names = []
        for k in range(instances_n):
            inst = dataclasses.replace(generate("uniform", 5 + k % 4, seed=k), name=f"crash-{k}")
            write_instance(inst, inst_dir / f"{inst.name}.json")
            names.append(inst.name)
        expected = {(n, p, s) for n in names for p in sorted(BOTH) for s in range(3)}
        tally.expected = len(expected)
        results, solve_log = folder / "results", folder / "solves.log"
        for _ in range(rounds):
            _round(_command(inst_dir, results, solve_log, sleep_s, ["--resume"]), solve_log, rng,
                   tally)
        subprocess.run(_command(inst_dir, results, solve_log, sleep_s, ["--resume"]),
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        keys, tally.duplicated, tally.errors_after_resume = _store_counts(results)
        tally.stored = len(keys)
        tally.lost = len(expected - keys)
        subprocess.run(_command(inst_dir, results, solve_log, sleep_s,
                                ["--resume", "--retry-errors"]),
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        keys, dup, tally.errors_after_retry = _store_counts(results)
        tally.duplicated = max(tally.duplicated, dup)
        tally.lost_after_retry = len(expected - keys)
        solves: dict[str, int] = {}
        for line in solve_log.read_text().splitlines():
            solves[line] = solves.get(line, 0) + 1
        tally.solved_more_than_once = sum(1 for c in solves.values() if c > 1)
    return tally


def table(tally: Tally, seed: int) -> str:
    """The Markdown table of one crash test."""
    rows = [
        ("rounds (each an `orderbench run --resume`)", tally.rounds),
        ("kill -9 of the main process", tally.main_kills),
        ("kill -9 of a worker", tally.worker_kills),
        ("rounds that finished before their kill", tally.finished_runs),
        ("processes alive 10 s after a main-process kill", tally.stray_processes),
        ("jobs expected", tally.expected),
        ("jobs stored", tally.stored),
        ("jobs duplicated", tally.duplicated),
        ("jobs lost", tally.lost),
        ("`error` rows after --resume (worker killed)", tally.errors_after_resume),
        ("`error` rows after --resume --retry-errors", tally.errors_after_retry),
        ("jobs lost after --retry-errors", tally.lost_after_retry),
        ("solves run more than once (in flight at a kill)", tally.solved_more_than_once),
    ]
    lines = [f"# Crash test: kill -9 and --resume (seed {seed})", "",
             "| measure | value |", "|---|---:|"]
    lines += [f"| {name} | {value} |" for name, value in rows]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _output import add_output_arguments, output_paths, write_table

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=12, help="kill rounds (default 12, min 10)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the kill moments (default 0)")
    parser.add_argument("--instances", type=int, default=40, metavar="K",
                        help="instances in the matrix (x 2 problems x 3 seeds; default 40)")
    parser.add_argument("--sleep", type=float, default=0.3, metavar="S",
                        help="seconds each solve sleeps (default 0.3)")
    add_output_arguments(parser, "crash_resume.md")
    args = parser.parse_args(argv)
    if args.rounds < 10:
        parser.error("--rounds must be at least 10")
    paths = output_paths(args)
    tally = run(args.rounds, args.seed, args.instances, args.sleep)
    text = table(tally, args.seed)
    print(text)
    write_table(paths, text)
    ok = (tally.duplicated == 0 and tally.lost == 0 and tally.lost_after_retry == 0
          and tally.errors_after_retry == 0 and tally.stray_processes == 0)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
