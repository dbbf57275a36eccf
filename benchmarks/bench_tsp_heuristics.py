"""Benchmark of the no-propagation heuristics at n ~ 1000: ``local-search``, ``lkh``, ``ortools``.

Targets (issue 17, 2-core machine): ``local-search`` at most 0.1 % mean above the optimum
(best known value) with 10 s and at most 0.5 % with 2 s, on TSPLIB rat783 and pr1002 and
on the three ``uniform`` n = 1000 instances of ``instances/standard``; ``lkh`` and
``ortools`` recorded next to it.  Issue 13: tracing costs ``local-search`` at most 2 % of
its kicks per second at n = 1000 (``--trace-overhead``).

- TSPLIB instances (closed tours, EUC_2D): each solver's TSP core (``solve_matrix``) on
  the TSPLIB matrix, the tour checked to be a permutation and its length recomputed in
  float64 (as ``orderbench tsplib`` does); the reference is the published optimum.
- ``uniform-n1000-s{0,1,2}`` (problem A, the open path from agent 0):
  :func:`orderbench.solve.solve`, so every cost is the verifier's; the reference is the
  instance file's best known value (``instances/standard/manifest.csv``, with its proven
  bound about 0.02-0.07 % below), so a negative gap beats the best known value.
- ``--cpu-clock``: ``local-search`` alone, its time limit on this process's CPU time
  (``time.process_time``) instead of the wall clock, so the table says what the search
  does with 2 and 10 s of one core however loaded the shared machine is (uniform costs
  verified by :func:`orderbench.verify.verify`).  Not a harness setting: the harness's
  limits are wall-clock seconds.
- ``--trace-overhead``: ``local-search``'s core on ``uniform-n1000-s0`` with a fixed
  kick budget (so the search does the same work with and without reporting), alternately
  with a :class:`~orderbench.progress.Progress` and without; the overhead is the median
  over pairs of the ratio of CPU times (``time.process_time``, which a shared machine's
  load disturbs much less than wall-clock time) minus one.

Every run is flushed to a JSONL file as it finishes, with the instance's SHA-256 and the
machine's load.  Run: ``.venv/bin/python benchmarks/bench_tsp_heuristics.py`` (three
seeds: about 10 min on a quiet machine; ``--quick``: one seed, half the limits, 2 min;
``--trace-overhead``: about 2 min).  It writes a new file
``results/benchmarks/runs/tsp_heuristics-TIMESTAMP.md`` (and ``.jsonl``) unless
``--replace`` (the shipped ``results/benchmarks/tsp_heuristics.md``) or ``--out PATH``.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import os
import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from _output import RunLog, add_output_arguments, machine_facts, output_paths, write_table

from orderbench.instance_io import read_instance
from orderbench.problems import make_problem
from orderbench.progress import Progress
from orderbench.registry import find_solver_class
from orderbench.solve import solve
from orderbench.solution import Solution
from orderbench.solvers.kit.anytime import AnytimeReporter
from orderbench.solvers.kit.seeding import rng_from_seed
from orderbench.solvers.no_propagation.local_search import LocalSearchSolver, _solution_of_path
from orderbench.solvers.tsp.tours import is_permutation, tour_length
from orderbench.solvers.tsp.local_search import iterated_local_search
from orderbench.solvers.tsp.tsplib import read_optima, read_tsplib
from orderbench.verify import verify

KIND = "no-propagation"
ROOT = Path(__file__).resolve().parents[1]
TSPLIB_DIR = ROOT / "instances" / "tsplib"
STANDARD_DIR = ROOT / "instances" / "standard"
TSPLIB_NAMES = ("rat783", "pr1002")
UNIFORM_NAMES = ("uniform-n1000-s0", "uniform-n1000-s1", "uniform-n1000-s2")
#: Kicks per run of the trace-overhead measurement (a few CPU seconds at n = 1000).
OVERHEAD_KICKS = 20_000


@dataclass(frozen=True)
class Config:
    """One solver setting of the table."""

    label: str
    solver: str
    time_limit_s: float


@dataclass
class Run:
    """One solver run on one instance (one JSONL line)."""

    instance: str
    config: str
    seed: int
    time_limit_s: float
    cost: float | None
    runtime_s: float
    instance_sha256: str
    load_average: float
    stats: dict[str, Any]


@dataclass
class OverheadRun:
    """One run of the trace-overhead measurement."""

    traced: bool
    kicks: int
    cpu_s: float
    wall_s: float
    incumbents: int
    reporting_cpu_s: float
    load_average: float


class TimedReporter(AnytimeReporter):
    """An AnytimeReporter that adds up the CPU time spent in its calls (the Solution
    conversion, Progress's bookkeeping and the stopping rules)."""

    cpu_s = 0.0

    def improved(self, candidate: Any, cost: float) -> bool:
        c0 = time.process_time()
        try:
            return super().improved(candidate, cost)
        finally:
            self.cpu_s += time.process_time() - c0

    def should_stop(self, iterations: int = 1) -> bool:
        c0 = time.process_time()
        try:
            return super().should_stop(iterations)
        finally:
            self.cpu_s += time.process_time() - c0


def configs(quick: bool) -> list[Config]:
    """The settings compared (limits halved with ``--quick``)."""
    f = 0.5 if quick else 1.0
    return [Config(f"local-search {2 * f:g} s", "local-search", 2 * f),
            Config(f"local-search {10 * f:g} s", "local-search", 10 * f),
            Config(f"lkh {10 * f:g} s", "lkh", 10 * f),
            Config(f"ortools {10 * f:g} s", "ortools", 10 * f)]


class Recorder(RunLog):
    """The run log of this benchmark, with a progress line per run."""

    def show(self, run: Run | OverheadRun) -> None:
        if isinstance(run, OverheadRun):
            print(f"  traced={run.traced!s:<5} kicks={run.kicks} cpu={run.cpu_s:.2f} s "
                  f"reporting={run.reporting_cpu_s:.4f} s "
                  f"wall={run.wall_s:.2f} s incumbents={run.incumbents} "
                  f"load {run.load_average:.1f}", flush=True)
            return
        print(f"  {run.instance:<18} {run.config:<20} seed={run.seed} cost={run.cost!s:<20} "
              f"{run.runtime_s:6.2f} s  load {run.load_average:.1f}", flush=True)


def run_tsplib(rec: Recorder, name: str, cfg: Config, seed: int) -> Run:
    """A closed tour on a TSPLIB matrix by the solver's TSP core; length recomputed."""
    path = TSPLIB_DIR / f"{name}.tsp"
    dist = read_tsplib(path).distance_matrix()
    _, cls = find_solver_class(cfg.solver, KIND)
    t0 = time.perf_counter()
    res = cls().solve_matrix(dist, None, time_limit_s=cfg.time_limit_s, seed=seed)
    runtime = time.perf_counter() - t0
    ok = is_permutation(res.order, dist.shape[0])
    cost = tour_length(dist, np.asarray(res.order)) if ok else None
    sha = hashlib.sha256(path.read_bytes()).hexdigest()
    return rec.add(Run(name, cfg.label, seed, cfg.time_limit_s, cost, runtime, sha,
                       os.getloadavg()[0], dict(res.stats)))


def run_standard(rec: Recorder, name: str, cfg: Config, seed: int) -> Run:
    """Problem A on an ``instances/standard`` file through the verification gate."""
    inst = read_instance(STANDARD_DIR / f"{name}.json")
    r = solve(inst, KIND, cfg.solver, time_limit_s=cfg.time_limit_s, seed=seed)
    cost = r.cost if r.status in ("optimal", "feasible") else None
    return rec.add(Run(name, cfg.label, seed, cfg.time_limit_s, cost, r.runtime_s,
                       inst.content_sha256(), os.getloadavg()[0], r.stats))


def run_cpu_clock(rec: Recorder, name: str, cfg: Config, seed: int) -> Run:
    """local-search's core with a budget of CPU seconds; the cost recomputed or verified."""
    if name in TSPLIB_NAMES:
        path = TSPLIB_DIR / f"{name}.tsp"
        dist, start, sha = (read_tsplib(path).distance_matrix(), None,
                            hashlib.sha256(path.read_bytes()).hexdigest())
    else:
        inst = read_instance(STANDARD_DIR / f"{name}.json")
        dist, start, sha = (np.asarray(make_problem(inst, KIND).distance_matrix), 0,
                            inst.content_sha256())
    t0 = time.perf_counter()
    res = iterated_local_search(dist, start, time_limit_s=cfg.time_limit_s,
                                rng=rng_from_seed(seed), clock=time.process_time)
    runtime = time.perf_counter() - t0
    if start is None:
        cost = (tour_length(dist, np.asarray(res.order))
                if is_permutation(res.order, dist.shape[0]) else None)
    else:
        verdict = verify(inst, KIND, Solution.from_order(res.order[1:]))
        cost = verdict.cost if verdict.ok else None
    return rec.add(Run(name, cfg.label, seed, cfg.time_limit_s, cost, runtime, sha,
                       os.getloadavg()[0], dict(res.stats)))


def best_known(names: tuple[str, ...]) -> dict[str, float]:
    """The no-propagation best known values of ``instances/standard/manifest.csv``."""
    with (STANDARD_DIR / "manifest.csv").open() as f:
        rows = {row["name"]: row for row in csv.DictReader(f)}
    return {name: float(rows[name]["no-propagation_value"]) for name in names}


def _gap(cost: float | None, ref: float) -> float:
    return float("nan") if cost is None else 100.0 * (cost - ref) / ref


def table(runs: list[Run], cfgs: list[Config], references: dict[str, float],
          meta: dict[str, Any], command: str) -> str:
    """The Markdown report: mean and per-seed gap, mean and max runtime per setting."""
    lines = ["# No-propagation heuristics at n ~ 1000", "",
             f"Command: `{command}`; machine: {meta['platform']}, {meta['cpus']} CPUs, "
             f"load average at start {meta['load_average_at_start'][0]:.1f}, at the end "
             f"{os.getloadavg()[0]:.1f} (a shared machine: times are noisy, and every solver "
             "gets less than a core when the load is above the CPU count).", "",
             "Gap = 100 (cost - reference) / reference.  References: TSPLIB published optima "
             "(closed tours); `uniform-n1000-s*` (open paths from agent 0, verified costs): "
             "the best known value of `instances/standard/manifest.csv` (negative: better).",
             "",
             "| instance | reference | setting | mean gap % | gaps % (per seed) | "
             "mean time s | max time s | mean kicks |",
             "|---|---|---|---|---|---|---|---|"]
    for name in references:
        for cfg in cfgs:
            rs = [r for r in runs if r.instance == name and r.config == cfg.label]
            if not rs:
                continue
            gaps = [_gap(r.cost, references[name]) for r in rs]
            times = [r.runtime_s for r in rs]
            kicks = [r.stats.get("kicks") for r in rs]
            kick_text = (f"{statistics.fmean(kicks):.0f}" if all(isinstance(k, int) for k in kicks)
                         else "-")
            lines.append(f"| {name} | {references[name]:.6g} | {cfg.label} | "
                         f"{statistics.fmean(gaps):.3f} | {', '.join(f'{g:.3f}' for g in gaps)} "
                         f"| {statistics.fmean(times):.2f} | {max(times):.2f} | {kick_text} |")
    lines += phase_table(runs, cfgs, references)
    lines += ["", "Mean gap per setting over all instances:", "",
              "| setting | mean gap % | max gap % |", "|---|---|---|"]
    for cfg in cfgs:
        gaps = [_gap(r.cost, references[r.instance]) for r in runs if r.config == cfg.label]
        if gaps:
            lines.append(f"| {cfg.label} | {statistics.fmean(gaps):.3f} | {max(gaps):.3f} |")
    return "\n".join(lines) + "\n"


#: local-search's phases (its stats, wall seconds) in the order they run.
PHASES = ("candidates_s", "construction_s", "descent_s", "kicks_s")


def phase_table(runs: list[Run], cfgs: list[Config], references: dict[str, float]) -> list[str]:
    """Where local-search's time goes: mean wall seconds per phase (candidate lists with
    the alpha ascent, the starting tour, the first descent, the kicks), the gap after the
    first descent and the kicks per second of the kick phase."""
    lines = ["", "Where local-search's time goes (mean wall seconds per phase; gap after "
             "the first descent; kicks per second of the kick phase):", "",
             "| instance | setting | candidates s | construction s | first descent s | "
             "kicks s | descent gap % | kicks per s |", "|---|---|---|---|---|---|---|---|"]
    for name in references:
        for cfg in cfgs:
            rs = [r for r in runs if r.instance == name and r.config == cfg.label
                  and all(p in r.stats for p in PHASES)]
            if not rs:
                continue
            means = [statistics.fmean(float(r.stats[p]) for r in rs) for p in PHASES]
            descent = statistics.fmean(_gap(float(r.stats["descent_length"]), references[name])
                                       for r in rs)
            rate = statistics.fmean(r.stats["kicks"] / max(float(r.stats["kicks_s"]), 1e-9)
                                    for r in rs)
            lines.append(f"| {name} | {cfg.label} | "
                         + " | ".join(f"{m:.3f}" for m in means)
                         + f" | {descent:.2f} | {rate:.0f} |")
    return lines if len(lines) > 5 else []


def overhead(rec: Recorder, pairs: int, kicks: int) -> str:
    """Kicks per CPU second of local-search's core with and without a Progress."""
    inst = read_instance(STANDARD_DIR / "uniform-n1000-s0.json")
    dist = np.asarray(make_problem(inst, KIND).distance_matrix)
    solver = LocalSearchSolver(max_kicks=kicks)
    ratios: list[float] = []
    for pair in range(pairs):
        cpu: dict[bool, float] = {}
        # Alternate which goes first, so a change of the machine's load hits both.
        for traced in ((False, True) if pair % 2 == 0 else (True, False)):
            progress = Progress() if traced else None
            reporter = TimedReporter(progress, _solution_of_path) if traced else None
            c0, t0 = time.process_time(), time.perf_counter()
            res = solver.solve_matrix(dist, 0, time_limit_s=3600.0, seed=pair,
                                      reporter=reporter)
            c1, t1 = time.process_time(), time.perf_counter()
            cpu[traced] = c1 - c0
            rec.add(OverheadRun(traced, int(res.stats["kicks"]), c1 - c0, t1 - t0,
                                len(progress.trace().incumbents) if progress else 0,
                                reporter.cpu_s if reporter else 0.0, os.getloadavg()[0]))
        ratios.append(cpu[True] / cpu[False])
    runs = [r for r in rec.runs if isinstance(r, OverheadRun)]
    rate = {traced: statistics.median(r.kicks / r.cpu_s for r in runs if r.traced == traced)
            for traced in (False, True)}
    over = 100.0 * (statistics.median(ratios) - 1.0)
    points = statistics.median(r.incumbents for r in runs if r.traced)
    share = statistics.median(100.0 * r.reporting_cpu_s / r.cpu_s for r in runs if r.traced)
    return "\n".join([
        "## Trace overhead of local-search (issue 13: at most 2 %)", "",
        f"`uniform-n1000-s0`, {kicks} kicks per run (same seed, same work with and without "
        f"a Progress), {pairs} pairs run alternately; CPU time by `time.process_time`.", "",
        "| | kicks per CPU second (median) | incumbents reported (median) |", "|---|---|---|",
        f"| without progress | {rate[False]:.0f} | - |",
        f"| with progress | {rate[True]:.0f} | {points:.0f} |", "",
        f"Overhead (median over pairs of CPU-time ratio - 1): **{over:.2f} %** "
        f"(pairs: {', '.join(f'{100 * (x - 1):.2f}' for x in ratios)} %); "
        f"target <= 2 %: {'met' if over <= 2.0 else 'MISSED'}.", "",
        f"CPU time inside the reporter's calls (converting to a Solution, Progress, the "
        f"stopping rules; not the O(n) order of each report), a measure the load does "
        f"not blur: median **{share:.3f} %** of the run.", ""])


def warm_up(cfgs: list[Config]) -> None:
    """One short solve per solver, so imports, numba compilation or cache loading never
    fall inside a measured run."""
    small = read_tsplib(TSPLIB_DIR / "eil51.tsp").distance_matrix()
    inst = read_instance(STANDARD_DIR / "uniform-n50-s0.json")
    for solver in sorted({c.solver for c in cfgs}):
        _, cls = find_solver_class(solver, KIND)
        cls().solve_matrix(small, None, time_limit_s=0.5, seed=0)
        solve(inst, KIND, solver, time_limit_s=0.5, seed=0)


def main(argv: list[str] | None = None) -> str:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="one seed and half the time limits (a smoke run)")
    parser.add_argument("--seeds", type=int, default=3, help="seeds per instance (default 3)")
    parser.add_argument("--cpu-clock", action="store_true",
                        help="only local-search, its limits in CPU seconds of this process")
    parser.add_argument("--trace-overhead", action="store_true",
                        help="only measure local-search's tracing overhead at n = 1000")
    parser.add_argument("--pairs", type=int, default=4,
                        help="runs with and without tracing for --trace-overhead (default 4)")
    add_output_arguments(parser, "tsp_heuristics.md")
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.pairs < 1:
        parser.error("--seeds and --pairs must be >= 1")
    paths = output_paths(args)
    meta = machine_facts("numba")
    rec = Recorder(paths.sibling(".jsonl"), meta)
    command = "python benchmarks/bench_tsp_heuristics.py"
    if args.trace_overhead:
        warm_up([Config("warm-up", "local-search", 0.5)])
        command += " --trace-overhead" + (f" --pairs {args.pairs}" if args.pairs != 4 else "")
        text = (f"# Trace overhead of local-search\n\nCommand: `{command}`; machine: "
                f"{meta['platform']}, {meta['cpus']} CPUs, load average at start "
                f"{meta['load_average_at_start'][0]:.1f}.\n\n"
                + overhead(rec, args.pairs, OVERHEAD_KICKS))
        write_table(paths, text)
        print(text)
        return text
    seeds = range(1 if args.quick else args.seeds)
    cfgs = configs(args.quick)
    if args.cpu_clock:
        cfgs = [Config(c.label.replace(" s", " CPU s"), c.solver, c.time_limit_s)
                for c in cfgs if c.solver == "local-search"]
        command += " --cpu-clock"
    warm_up(cfgs)
    optima = read_optima(TSPLIB_DIR / "optima.csv")
    references = {name: float(optima[name].length) for name in TSPLIB_NAMES}
    references.update(best_known(UNIFORM_NAMES))
    for seed in seeds:
        for cfg in cfgs:
            for name in TSPLIB_NAMES + UNIFORM_NAMES:
                if args.cpu_clock:
                    run_cpu_clock(rec, name, cfg, seed)
                elif name in TSPLIB_NAMES:
                    run_tsplib(rec, name, cfg, seed)
                else:
                    run_standard(rec, name, cfg, seed)
    command += " --quick" if args.quick else (f" --seeds {args.seeds}" if args.seeds != 3 else "")
    text = table(rec.runs, cfgs, references, meta, command)
    write_table(paths, text)
    print(text)
    return text


if __name__ == "__main__":
    main()
