"""Benchmark of the propagation (problem B) solvers against the targets of issue 4.

Measures, on seeded instances (``orderbench.generate``), with every cost from the verifier:

1. uniform n = 8..12: gaps of the heuristics to the optimum (``exact-dp``) and their time;
   local-search's target is <= 0.5 % on average, <= 3 % at worst, <= 1 s each;
2. ``exact-dp`` proving optimality at n = 16 within 60 s (time, table size, peak RSS);
3. ``milp`` proving n = 10 within 60 s (and n = 8 for scale);
4. every heuristic at n = 200 (19,900 candidate meetings) within its time limit;
5. opt(B) <= opt(A) (``held-karp`` for no-propagation) on every instance of part 1 and 2.

Usage::

    .venv/bin/python benchmarks/bench_propagation.py [--quick] [--replace | --out PATH]

The table is printed and written to a new file in ``results/benchmarks/runs/`` (``--replace``
regenerates the shipped ``results/benchmarks/propagation.md``; ``--out PATH`` names the file).
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import statistics
import sys

import numpy as np

from orderbench.generate import generate
from orderbench.solution import SolveRecord
from orderbench.solve import solve
from _output import add_output_arguments, output_paths, write_table

HEURISTICS = ("greedy", "greedy-lookahead", "local-search", "gtsp")


def run(instance, problem: str, solver: str, time_limit_s: float, **options) -> SolveRecord:
    record = solve(instance, problem, solver, time_limit_s=time_limit_s, seed=0, options=options)
    if record.status in ("invalid", "error"):
        raise RuntimeError(f"{solver} on {instance.name}: {record.status}: {record.message}")
    return record


def pct(x: float) -> str:
    return f"{100 * x:.2f} %"


def part_small(seeds: range, heuristic_limit_s: float, lines: list[str], checks: list[str]) -> None:
    lines += ["## 1. Uniform n = 8..12: gap to the optimum (exact-dp)", "",
              f"Seeds {seeds.start}..{seeds.stop - 1} per n; heuristics get a {heuristic_limit_s:g} s time limit.", "",
              "| n | solver | mean gap | max gap | mean time | max time |",
              "| --- | --- | --- | --- | --- | --- |"]
    overall: dict[str, list[tuple[float, float]]] = {h: [] for h in HEURISTICS}
    for n in range(8, 13):
        per: dict[str, list[tuple[float, float]]] = {h: [] for h in HEURISTICS}
        for seed in seeds:
            inst = generate("uniform", n, seed)
            opt = run(inst, "propagation", "exact-dp", 60.0)
            assert opt.status == "optimal", opt
            opt_a = run(inst, "no-propagation", "held-karp", 60.0)
            best_b = opt.cost
            for h in HEURISTICS:
                rec = run(inst, "propagation", h, heuristic_limit_s)
                gap = rec.cost / opt.cost - 1
                per[h].append((gap, rec.runtime_s))
                best_b = min(best_b, rec.cost)
            if not best_b <= opt_a.cost * (1 + 1e-12):
                checks.append(f"FAIL opt(B) <= opt(A) on {inst.name}: {best_b} > {opt_a.cost}")
            else:
                checks.append(f"ok {inst.name}: opt(B) = {opt.cost:.6f} <= opt(A) = {opt_a.cost:.6f} "
                              f"({pct(1 - opt.cost / opt_a.cost)} shorter)")
        for h in HEURISTICS:
            gaps = [g for g, _ in per[h]]
            times = [t for _, t in per[h]]
            overall[h] += per[h]
            lines.append(f"| {n} | {h} | {pct(statistics.fmean(gaps))} | {pct(max(gaps))} | "
                         f"{statistics.fmean(times):.3f} s | {max(times):.3f} s |")
        print(f"part 1: n = {n} done", file=sys.stderr, flush=True)
    for h in HEURISTICS:
        gaps = [g for g, _ in overall[h]]
        times = [t for _, t in overall[h]]
        lines.append(f"| 8..12 | **{h}** | **{pct(statistics.fmean(gaps))}** | **{pct(max(gaps))}** | "
                     f"{statistics.fmean(times):.3f} s | {max(times):.3f} s |")
    lines.append("")


def part_exact_dp(seeds: range, lines: list[str], checks: list[str]) -> None:
    lines += ["## 2. exact-dp at n = 16 (time limit 60 s)", "",
              "| instance | status | time | table | peak RSS | states kept | states pruned |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    cases = [("uniform", s) for s in seeds] + [("clustered", 0), ("ring", 0), ("near-parallel", 0)]
    for family, seed in cases:
        inst = generate(family, 16, seed)
        rec = run(inst, "propagation", "exact-dp", 60.0)
        st = rec.stats
        lines.append(f"| {inst.name} | {rec.status} | {rec.runtime_s:.2f} s | "
                     f"{st['dp_table_bytes'] / 2**20:.0f} MiB | {st['peak_rss_bytes'] / 2**20:.0f} MiB | "
                     f"{st['states_finite']:,} | {st['states_pruned']:,} |")
        opt_a = run(inst, "no-propagation", "held-karp", 120.0)
        ok = rec.cost <= opt_a.cost * (1 + 1e-12)
        checks.append(f"{'ok' if ok else 'FAIL'} {inst.name}: best(B) = {rec.cost:.6f} <= opt(A) = {opt_a.cost:.6f}")
        print(f"part 2: {inst.name} done", file=sys.stderr, flush=True)
    lines.append("")


def part_milp(cases: list[tuple[int, int, str]], lines: list[str]) -> None:
    lines += ["## 3. milp (time limit 60 s)", "",
              "| instance | backend | status | time | cost | bound | gap |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    for n, seed, backend in cases:
        inst = generate("uniform", n, seed)
        rec = run(inst, "propagation", "milp", 60.0, backend=backend)
        gap = "-" if rec.bound is None else pct(1 - rec.bound / rec.cost)
        bound = "-" if rec.bound is None else f"{rec.bound:.6f}"
        lines.append(f"| {inst.name} | {backend} | {rec.status} | {rec.runtime_s:.1f} s | "
                     f"{rec.cost:.6f} | {bound} | {gap} |")
        print(f"part 3: {inst.name} {backend} done", file=sys.stderr, flush=True)
    lines.append("")


def part_large(limit_s: float, families: tuple[str, ...], lines: list[str]) -> None:
    lines += [f"## 4. n = 200 (19,900 candidate meetings), time limit {limit_s:g} s", "",
              "| instance | solver | status | cost | time |", "| --- | --- | --- | --- | --- |"]
    for family in families:
        inst = generate(family, 200, 0)
        for h in HEURISTICS:
            rec = run(inst, "propagation", h, limit_s)
            lines.append(f"| {inst.name} | {h} | {rec.status} (verified) | {rec.cost:.6f} | {rec.runtime_s:.2f} s |")
            print(f"part 4: {inst.name} {h} done", file=sys.stderr, flush=True)
    lines.append("")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer seeds and shorter limits")
    add_output_arguments(ap, "propagation.md")
    ap.add_argument("--parts", default="1234", help="which parts to run (default 1234)")
    args = ap.parse_args(argv)
    seeds = range(2) if args.quick else range(5)
    lines = ["# Propagation solvers (problem B) — benchmark", "",
             (f"Generated {dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M} UTC by "
             f"`benchmarks/bench_propagation.py{' --quick' if args.quick else ''}` on "
             f"{platform.node()} ({os.cpu_count()} cores, Python {platform.python_version()}, "
             f"numpy {np.__version__}); the machine was shared with other CPU-heavy work, so "
             "times are noisy."), ""]
    checks: list[str] = []
    if "1" in args.parts:
        part_small(seeds, 1.0, lines, checks)
    if "2" in args.parts:
        part_exact_dp(seeds, lines, checks)
    if "3" in args.parts:
        cases = [(10, s, "cbc") for s in seeds] + [(8, s, "cbc") for s in seeds] + [(8, 0, "highs")]
        part_milp(cases, lines)
    if "4" in args.parts:
        part_large(10.0 if args.quick else 30.0, ("uniform",) if args.quick else ("uniform", "clustered"),
                   lines)
    if checks:
        fails = [c for c in checks if c.startswith("FAIL")]
        lines += ["## 5. opt(B) <= opt(A)", "",
                  (f"{len(checks) - len(fails)} of {len(checks)} instances hold "
                  "(opt(A) by held-karp, no-propagation)."), ""]
        lines += [f"- {c}" for c in checks] + [""]
    text = "\n".join(lines)
    write_table(output_paths(args), text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
