"""Benchmark of the propagation heuristics ``gtsp`` and ``local-search`` against the targets
of the issue "Heuristics that compete with the field's best" (items 1 and 4).

Measures, on the instances of ``instances/standard/`` and against the references of its
``manifest.csv`` (every cost from the verifier):

1. n = 10, 15, 20 (four families, three seeds: 36 instances): gap of ``gtsp`` (each engine
   chosen with ``--engines``) and ``local-search`` to the proven optimum (``exact-dp``'s, as
   stored in the manifest), each with the same limit (5 s).  Target for ``gtsp``: mean gap
   <= 0.5 %, worst gap <= 3 %.
2. n = 100 (every family, seeds 0-2) and 500 (every family, seeds 0-1): ``gtsp`` and
   ``local-search`` with 60 s, gaps to the manifest's best-known value (negative: better),
   and the mean gap per family and n.  Target for ``gtsp``: within 1 % of the best known
   value, or better than ``local-search``.
3. n = 1000 with 10 s: both solvers' time (the limit must hold within 5 %) and gap.

Every contender first solves one small instance unrecorded, so that loading numba's
compiled kernels is not charged to the first measured run.

Usage::

    .venv/bin/python benchmarks/bench_gtsp.py [--quick] [--parts 123] [--engines glns,pyvrp]
                                              [--large-limit S] [--large-only n500-s0,...]
                                              [--seeds 0,1] [--ablations] [--no-local-search]
                                              [--replace | --out PATH]

The full run takes about 50 minutes with the default engine (each further engine adds
about 3 minutes to part 1 and 2 minutes per large instance).  Every record is appended to
a JSON-lines file next to the table as soon as it is measured (a crash loses nothing).  A run
that ends below the manifest's best-known value is saved as a solve-result file in
``<table>.solutions/``, with the ``orderbench reference --solution`` command that stores it.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path

from orderbench.instance_io import read_instance
from orderbench.solve import solve
from _output import (
    OutputPaths,
    RunLog,
    add_output_arguments,
    finish_table,
    keep_if_better,
    machine_facts,
    output_paths,
)

ENGINES = ("glns", "pyvrp", "lkh", "ortools")
STANDARD = Path(__file__).resolve().parents[1] / "instances" / "standard"
FAMILIES = ("uniform", "clustered", "ring", "near-parallel")


@dataclass(frozen=True)
class Plan:
    """What one run measures."""

    small_sizes: tuple[int, ...]
    small_seeds: tuple[int, ...]
    small_limit_s: float
    large: tuple[str, ...]  # instance names
    large_limit_s: float
    short_limit_s: float | None  # local-search's extra column in part 2 (None: none)
    huge: tuple[str, ...]
    huge_limit_s: float


#: Part 2: every family at n = 100 with three seeds and at n = 500 with two (a third
#: would add 16 minutes), each instance 60 s per contender.
LARGE = tuple(f"{family}-n{n}-s{seed}" for n, seeds in ((100, (0, 1, 2)), (500, (0, 1)))
              for family in FAMILIES for seed in seeds)

FULL = Plan((10, 15, 20), (0, 1, 2), 5.0, LARGE, 60.0, None,
            ("uniform-n1000-s0", "clustered-n1000-s0", "ring-n1000-s0", "near-parallel-n1000-s0"),
            10.0)
QUICK = Plan((10, 15), (0,), 2.0, ("uniform-n100-s0",), 10.0, 5.0, ("uniform-n1000-s0",), 10.0)


@dataclass
class Run:
    """One measured solve."""

    part: int
    label: str
    instance: str
    n: int
    time_limit_s: float
    status: str
    cost: float | None
    reference: float
    gap: float | None
    runtime_s: float
    trace_points: int
    stats: dict = field(default_factory=dict)


class Log(RunLog):
    """The run log; solutions better than the library's are kept next to the table."""

    def __init__(self, paths: OutputPaths, meta: dict[str, object]) -> None:
        super().__init__(paths.sibling(".jsonl"), meta)
        self.paths = paths

    def show(self, run: Run) -> None:
        gap = "-" if run.gap is None else f"{100 * run.gap:+.3f} %"
        print(f"part {run.part}: {run.instance:24s} {run.label:14s} {gap:>10s} "
              f"{run.runtime_s:6.2f} s", file=sys.stderr, flush=True)


def references() -> dict[str, float]:
    """The manifest's propagation value of every standard instance."""
    with (STANDARD / "manifest.csv").open(encoding="utf-8") as fh:
        return {row["name"]: float(row["propagation_value"]) for row in csv.DictReader(fh)
                if row["propagation_value"]}


#: ``--ablations``: the round-6 change switched off, measured next to the defaults (the
#: round-5 one, ``gtsp`` with ``engine_stops_when_stalled`` false, is in
#: ``results/benchmarks/gtsp_round5_10s.md``; the round-4 one, ``local-search`` with
#: ``lns_chunks`` false and ``informer_pass_rounds`` 0, in ``gtsp_round4_10s.md``).
ABLATIONS = [("gtsp[greedy restarts]", "gtsp", {"engine": "glns", "trial_start": "greedy"})]

#: Solver seeds of every measurement (``--seeds``; part 2 reports the mean over them).
SEEDS: tuple[int, ...] = (0,)


#: Whether ``--ablations`` was given, and ``--no-local-search`` was not (set by :func:`main`).
ABLATE = False
WITH_LOCAL_SEARCH = True


def contenders(engines: list[str]) -> list[tuple[str, str, dict]]:
    """(label, solver, options) of every heuristic measured (with ``--ablations``: also
    :data:`ABLATIONS`; with ``--no-local-search``: no ``local-search``)."""
    return ([(f"gtsp[{e}]", "gtsp", {"engine": e}) for e in engines]
            + ([("local-search", "local-search", {})] if WITH_LOCAL_SEARCH else [])
            + (ABLATIONS if ABLATE else []))


def measure(log: Log, part: int, name: str, label: str, solver: str, options: dict,
            limit_s: float, refs: dict[str, float], seed: int = 0) -> Run:
    inst = read_instance(STANDARD / f"{name}.json")
    rec = solve(inst, "propagation", solver, time_limit_s=limit_s, seed=seed, options=options)
    if rec.status in ("invalid", "error"):
        raise RuntimeError(f"{label} on {name}: {rec.status}: {rec.message}")
    if (rec.stats or {}).get("trace_mismatch"):
        raise RuntimeError(f"{label} on {name}: the trace's last point is not the verified cost")
    ref = refs[name]
    gap = None if rec.cost is None else rec.cost / ref - 1
    keep_if_better(log.paths, rec, STANDARD / f"{name}.json", ref, label=label)
    stats = {k: v for k, v in (rec.stats or {}).items() if isinstance(v, (int, float, str))}
    stats["seed"] = seed
    return log.add(Run(part, label, name, inst.n, limit_s, rec.status, rec.cost, ref, gap,
                       rec.runtime_s, len(rec.trace or ()), stats))


def pct(x: float) -> str:
    return f"{100 * x:+.2f} %"


def part_small(plan: Plan, engines: list[str], log: Log, refs: dict, lines: list[str]) -> None:
    names = [f"{f}-n{n}-s{s}" for n in plan.small_sizes for f in FAMILIES for s in plan.small_seeds]
    per: dict[str, list[Run]] = {}
    for label, solver, options in contenders(engines):
        per[label] = [measure(log, 1, nm, label, solver, options, plan.small_limit_s, refs)
                      for nm in names]
    lines += [f"## 1. n = {', '.join(map(str, plan.small_sizes))}: gap to the optimum (exact-dp)",
              "", f"{len(names)} instances of `instances/standard/` (families "
              f"{', '.join(FAMILIES)}; seeds {', '.join(map(str, plan.small_seeds))}); every "
              f"heuristic gets {plan.small_limit_s:g} s; the optimum is the manifest's "
              "`exact-dp` value.", "",
              "| heuristic | mean gap | max gap | optimal | mean time | max time |",
              "| --- | ---: | ---: | ---: | ---: | ---: |"]
    for label, runs in per.items():
        gaps = [r.gap for r in runs]
        times = [r.runtime_s for r in runs]
        lines.append(f"| {label} | {pct(statistics.fmean(gaps))} | {pct(max(gaps))} | "
                     f"{sum(g <= 1e-9 for g in gaps)}/{len(gaps)} | "
                     f"{statistics.fmean(times):.2f} s | {max(times):.2f} s |")
    lines += ["", "| instance | " + " | ".join(per) + " |",
              "| --- | " + " | ".join("---:" for _ in per) + " |"]
    for k, nm in enumerate(names):
        lines.append(f"| {nm} | " + " | ".join(pct(runs[k].gap) for runs in per.values()) + " |")
    lines.append("")


def part_large(plan: Plan, engines: list[str], log: Log, refs: dict, lines: list[str]) -> None:
    cols = [(label, solver, options, plan.large_limit_s) for label, solver, options
            in contenders(engines)]
    if plan.short_limit_s is not None:
        cols.append(("local-search", "local-search", {}, plan.short_limit_s))
    heads = [f"{label} {limit:g} s" for label, _, _, limit in cols]
    short = ("" if plan.short_limit_s is None
             else f", and `local-search` also {plan.short_limit_s:g} s")
    seeds = ("" if SEEDS == (0,) else
             f"; each cell is the mean over the solver seeds {', '.join(map(str, SEEDS))} "
             "(worst: the highest gap of them; time: the longest run)")
    lines += ["## 2. n = 100 and 500: gap to the best known value", "",
              "Gaps to the manifest's best-known value (negative: better than it); every "
              f"contender gets {plan.large_limit_s:g} s{short}{seeds}.  Below the table: the "
              "mean gap per family and n, and per n.", "",
              "| instance | best known | " + " | ".join(heads) + " |",
              "| --- | ---: | " + " | ".join("---:" for _ in cols) + " |"]
    per: dict[tuple[str, int], list[list[float]]] = {}
    for nm in plan.large:
        cells = []
        for label, solver, options, limit in cols:
            runs = [measure(log, 2, nm, label, solver, options, limit, refs, seed)
                    for seed in SEEDS]
            cells.append((statistics.fmean(r.gap for r in runs), max(r.runtime_s for r in runs),
                          runs[0].n, max(r.gap for r in runs)))
        lines.append(f"| {nm} | {refs[nm]:.6g} | "
                     + " | ".join(f"{pct(g)} ({'' if len(SEEDS) == 1 else f'worst {pct(w)}, '}"
                                  f"{t:.0f} s)" for g, t, _, w in cells) + " |")
        per.setdefault((nm.rsplit("-n", 1)[0], cells[0][2]), []).append([c[0] for c in cells])
    lines += ["", "| family | n | instances | " + " | ".join(f"mean gap, {h}" for h in heads)
              + " |", "| --- | ---: | ---: | " + " | ".join("---:" for _ in cols) + " |"]
    for (family, n), gaps in sorted(per.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        means = [statistics.fmean(g[c] for g in gaps) for c in range(len(cols))]
        lines.append(f"| {family} | {n} | {len(gaps)} | " + " | ".join(map(pct, means)) + " |")
    for n in sorted({n for _, n in per}):
        gaps = [g for (_, size), rows in per.items() if size == n for g in rows]
        means = [statistics.fmean(g[c] for g in gaps) for c in range(len(cols))]
        lines.append(f"| all | {n} | {len(gaps)} | " + " | ".join(map(pct, means)) + " |")
    lines.append("")


def part_huge(plan: Plan, engines: list[str], log: Log, refs: dict, lines: list[str]) -> None:
    lines += [f"## 3. n = 1000 with {plan.huge_limit_s:g} s: the time limit", "",
              "Time is the solver's own (the solve gate's clock); the limit holds when it is "
              f"at most {1.05 * plan.huge_limit_s:g} s.", "",
              "| instance | heuristic | gap to best known | time | trace points |",
              "| --- | --- | ---: | ---: | ---: |"]
    for nm in plan.huge:
        for label, solver, options in contenders(engines):
            r = measure(log, 3, nm, label, solver, options, plan.huge_limit_s, refs)
            lines.append(f"| {nm} | {label} | {pct(r.gap)} | {r.runtime_s:.2f} s | "
                         f"{r.trace_points} |")
    lines.append("")


def warm_up(engines: list[str]) -> None:
    """Load every contender's compiled kernels once, unrecorded (numba's cache)."""
    for n in (15, 200):
        inst = read_instance(STANDARD / f"uniform-n{n}-s0.json")
        for _, solver, options in contenders(engines):
            solve(inst, "propagation", solver, time_limit_s=1.0, seed=0, options=options)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer and smaller cases, shorter limits")
    ap.add_argument("--parts", default="123", help="which parts to run (default 123)")
    ap.add_argument("--engines", default="glns",
                    help=f"comma-separated gtsp engines to measure (default glns; all: "
                         f"{','.join(ENGINES)})")
    ap.add_argument("--ablations", action="store_true",
                    help="also measure gtsp with its polish restarting from the greedy "
                         "start (trial_start greedy, the round-5 default)")
    ap.add_argument("--no-local-search", action="store_true",
                    help="leave local-search out (gtsp engines and ablations only)")
    ap.add_argument("--seeds", default="0",
                    help="comma-separated solver seeds of every part-2 measurement "
                         "(default 0; cells show the mean)")
    ap.add_argument("--large-limit", type=float, default=None,
                    help="seconds per contender in part 2 (default: 60, --quick 10)")
    ap.add_argument("--large-only", default="",
                    help="part 2 keeps the instances whose names contain one of these "
                         "comma-separated strings (e.g. n500-s0,ring-n100-s0)")
    add_output_arguments(ap, "gtsp.md")
    args = ap.parse_args(argv)
    engines = [e for e in args.engines.split(",") if e]
    global ABLATE, SEEDS, WITH_LOCAL_SEARCH
    ABLATE = bool(args.ablations)
    WITH_LOCAL_SEARCH = not args.no_local_search
    SEEDS = tuple(int(x) for x in args.seeds.split(",") if x)
    if not SEEDS:
        ap.error("--seeds: give at least one seed")
    unknown = sorted(set(engines) - set(ENGINES))
    if unknown or not engines:
        ap.error(f"--engines: unknown engine(s) {', '.join(unknown) or '(none given)'}; "
                 f"choose from {', '.join(ENGINES)}")
    plan = QUICK if args.quick else FULL
    if args.large_limit is not None:
        plan = replace(plan, large_limit_s=float(args.large_limit))
    if args.large_only:
        keys = [k for k in args.large_only.split(",") if k]
        plan = replace(plan, large=tuple(nm for nm in plan.large if any(k in nm for k in keys)))
    paths = output_paths(args)
    facts = machine_facts("numba", "scipy")
    log = Log(paths, facts)
    refs = references()
    warm_up(engines)
    command = "benchmarks/bench_gtsp.py" + (" --quick" if args.quick else "") + (
        f" --parts {args.parts}" if args.parts != "123" else "") + (
        f" --engines {args.engines}" if args.engines != "glns" else "") + (
        f" --large-limit {args.large_limit:g}" if args.large_limit is not None else "") + (
        f" --large-only {args.large_only}" if args.large_only else "") + (
        " --ablations" if args.ablations else "") + (
        " --no-local-search" if args.no_local_search else "") + (
        f" --seeds {args.seeds}" if args.seeds != "0" else "")
    lines = ["# Propagation gtsp and local-search: benchmark", "",
             f"Generated {facts['date_utc']} UTC by `{command}` ({facts['cpus']} cores, Python "
             f"{facts['python']}, numpy {facts['numpy']}, numba {facts['numba']}; load average "
             f"{facts['load_average_at_start'][0]:.1f} at the start).  The machine was shared "
             "with other CPU-heavy work, so times are noisy and a time-limited search does "
             "less than it would alone.", ""]
    if "1" in args.parts:
        part_small(plan, engines, log, refs, lines)
    if "2" in args.parts:
        part_large(plan, engines, log, refs, lines)
    if "3" in args.parts:
        part_huge(plan, engines, log, refs, lines)
    return finish_table(paths, lines)


if __name__ == "__main__":
    raise SystemExit(main())
