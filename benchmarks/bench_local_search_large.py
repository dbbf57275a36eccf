"""Benchmark of propagation ``local-search`` at n = 100-1000 against ``gtsp``.

The issue "Heuristics that compete with the field's best", item 4: ``local-search`` where
another method beats it, with its round-5 walk rounds measured in the same run.

Measures, on the instances of ``instances/standard/`` and against the references of its
``manifest.csv`` (every cost from the verifier), each cell the mean over the solver seeds:

1. n = 500, every family, instance seeds 0 and 1, 10 s: ``local-search``, ``local-search``
   with round 5's walk (``walk_steps_per_informee`` 0.1, ``walk_threshold`` 0.005), with
   round 5's threshold alone, and ``gtsp``; gaps to the best known value.  Goal:
   ``local-search`` within 1 point of ``gtsp`` on average.
2. n = 100, every family, instance seed 0, 10 s: the same without the threshold-alone
   column (below n = 150 the walk options change nothing: the two ``local-search`` columns
   show the runs' noise).
3. uniform n = 10, 15, 20, instance seeds 0-2, 5 s: both ``local-search`` columns against
   the proven optimum (``exact-dp``'s value in the manifest).
4. uniform n = 1000, 10 s: both ``local-search`` columns' time (the harness requires a run
   to stop within 5 % of its limit) and gap.
5. n = 100, ring-n100-s0..s2 and the other families' seed-0 instances, 10 s:
   ``local-search`` against ``restart_start`` ``"start"`` (trials after the first from the
   start sequence, version 5), one row per instance and solver seed, then mean and worst.

Every contender first solves two instances unrecorded, so that loading numba's compiled
kernels is not charged to the first measured run.

Usage::

    .venv/bin/python benchmarks/bench_local_search_large.py [--parts 12345] [--seeds 0,1]
                                                            [--replace | --out PATH]

The full run takes about 20 minutes.  Every record is appended to a JSON-lines file next to
the table as soon as it is measured.
"""

from __future__ import annotations

import argparse
import statistics

from _output import add_output_arguments, finish_table, machine_facts, output_paths
from bench_gtsp import FAMILIES, STANDARD, Log, measure, pct, references

from orderbench.instance_io import read_instance
from orderbench.solve import solve

#: (label, solver, options) of the contenders.
LOCAL_SEARCH = ("local-search", "local-search", {})
ROUND5_WALK = ("local-search[round-5 walk]", "local-search",
               {"walk_steps_per_informee": 0.1, "walk_threshold": 0.005})
ROUND5_THRESHOLD = ("local-search[0.5 % walk]", "local-search", {"walk_threshold": 0.005})
START_RESTARTS = ("local-search[restarts from the start]", "local-search",
                  {"restart_start": "start"})
GTSP = ("gtsp", "gtsp", {})
CONTENDERS = [LOCAL_SEARCH, ROUND5_WALK, ROUND5_THRESHOLD, GTSP]

N500 = tuple(f"{family}-n500-s{seed}" for family in FAMILIES for seed in (0, 1))
N100 = tuple(f"{family}-n100-s0" for family in FAMILIES)
SMALL = tuple(f"uniform-n{n}-s{seed}" for n in (10, 15, 20) for seed in (0, 1, 2))
HUGE = ("uniform-n1000-s0",)
RESTART_N100 = ("ring-n100-s0", "ring-n100-s1", "ring-n100-s2", "uniform-n100-s0",
                "clustered-n100-s0", "near-parallel-n100-s0")


def warm_up() -> None:
    """Load every contender's compiled kernels once, unrecorded (numba's cache)."""
    for n in (15, 200):
        inst = read_instance(STANDARD / f"uniform-n{n}-s0.json")
        for _, solver, options in CONTENDERS:
            solve(inst, "propagation", solver, time_limit_s=1.0, seed=0, options=options)


def part_gaps(log: Log, part: int, title: str, names: tuple[str, ...], contenders: list,
              limit_s: float, seeds: tuple[int, ...], refs: dict, lines: list[str]) -> None:
    """One table: every instance's mean gap (over ``seeds``) per contender, then the mean."""
    lines += [f"## {part}. {title}", "",
              f"Each cell: the mean gap to the manifest's value over the solver seeds "
              f"{', '.join(map(str, seeds))} (negative: better than it); {limit_s:g} s per run; "
              "in brackets the longest run's time.", "",
              "| instance | reference | " + " | ".join(f"`{c[0]}`" for c in contenders) + " |",
              "| --- | ---: | " + " | ".join("---:" for _ in contenders) + " |"]
    means: list[list[float]] = [[] for _ in contenders]
    for nm in names:
        cells = []
        for c, (label, solver, options) in enumerate(contenders):
            runs = [measure(log, part, nm, label, solver, options, limit_s, refs, seed)
                    for seed in seeds]
            gap = statistics.fmean(r.gap for r in runs)
            means[c].append(gap)
            cells.append(f"{pct(gap)} ({max(r.runtime_s for r in runs):.1f} s)")
        lines.append(f"| {nm} | {refs[nm]:.6g} | " + " | ".join(cells) + " |")
    lines.append(f"| mean of {len(names)} | | " + " | ".join(pct(statistics.fmean(m)) for m in means)
                 + " |")
    lines.append("")


def part_seeds(log: Log, part: int, title: str, names: tuple[str, ...], contenders: list,
               limit_s: float, seeds: tuple[int, ...], refs: dict, lines: list[str]) -> None:
    """One table: every run's gap (one row per instance and solver seed), then mean and worst."""
    lines += [f"## {part}. {title}", "",
              f"Each cell: one run's gap to the manifest's value (negative: better than it); "
              f"{limit_s:g} s per run; in brackets its time.", "",
              "| instance | seed | reference | " + " | ".join(f"`{c[0]}`" for c in contenders)
              + " |",
              "| --- | ---: | ---: | " + " | ".join("---:" for _ in contenders) + " |"]
    gaps: list[list[float]] = [[] for _ in contenders]
    for nm in names:
        for seed in seeds:
            cells = []
            for c, (label, solver, options) in enumerate(contenders):
                run = measure(log, part, nm, label, solver, options, limit_s, refs, seed)
                gaps[c].append(run.gap)
                cells.append(f"{pct(run.gap)} ({run.runtime_s:.1f} s)")
            lines.append(f"| {nm} | {seed} | {refs[nm]:.6g} | " + " | ".join(cells) + " |")
    for what, fn in (("mean", statistics.fmean), ("worst", max)):
        lines.append(f"| {what} of {len(gaps[0])} | | | " + " | ".join(pct(fn(g)) for g in gaps)
                     + " |")
    lines.append("")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", default="12345", help="which parts to run (default 12345)")
    ap.add_argument("--seeds", default="0,1", help="comma-separated solver seeds (default 0,1)")
    add_output_arguments(ap, "local_search_large.md")
    args = ap.parse_args(argv)
    seeds = tuple(int(x) for x in args.seeds.split(",") if x)
    if not seeds:
        ap.error("--seeds: give at least one seed")
    paths = output_paths(args)
    facts = machine_facts("numba", "scipy")
    log = Log(paths, facts)
    refs = references()
    warm_up()
    command = "benchmarks/bench_local_search_large.py" + (
        f" --parts {args.parts}" if args.parts != "12345" else "") + (
        f" --seeds {args.seeds}" if args.seeds != "0,1" else "")
    lines = ["# Propagation local-search at n = 100-1000: benchmark", "",
             f"Generated {facts['date_utc']} UTC by `{command}` ({facts['cpus']} cores, Python "
             f"{facts['python']}, numpy {facts['numpy']}, numba {facts['numba']}; load average "
             f"{facts['load_average_at_start'][0]:.1f} at the start).  The machine was shared "
             "with other CPU-heavy work, so a time-limited search does less than it would "
             "alone.", ""]
    ls_only = [LOCAL_SEARCH, ROUND5_WALK]
    restart_pair = [LOCAL_SEARCH, START_RESTARTS]
    if "1" in args.parts:
        part_gaps(log, 1, "n = 500, 10 s: gap to the best known value", N500, CONTENDERS, 10.0,
                  seeds, refs, lines)
    if "2" in args.parts:
        part_gaps(log, 2, "n = 100, 10 s: gap to the best known value", N100,
                  [LOCAL_SEARCH, ROUND5_WALK, GTSP], 10.0, seeds, refs, lines)
    if "3" in args.parts:
        part_gaps(log, 3, "uniform n = 10, 15, 20, 5 s: gap to the optimum", SMALL, ls_only, 5.0,
                  seeds, refs, lines)
    if "4" in args.parts:
        part_gaps(log, 4, "uniform n = 1000, 10 s: the time limit (at most 10.5 s)", HUGE,
                  ls_only, 10.0, seeds, refs, lines)
    if "5" in args.parts:
        part_seeds(log, 5, "n = 100, 10 s: where the re-insertion engine's trials start",
                   RESTART_N100, restart_pair, 10.0, seeds, refs, lines)
    return finish_table(paths, lines)


if __name__ == "__main__":
    raise SystemExit(main())
