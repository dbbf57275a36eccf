"""Benchmark of the ``gtsp`` propagation solver's engines against the targets of issue "Heuristics".

Measures, on seeded uniform instances (``orderbench.generate``), every cost from the verifier:

1. n = 10..20: gap of each engine (``engine=glns|pyvrp|lkh|ortools``) and of ``local-search``
   to the proven optimum (``exact-dp``), each heuristic with the same time limit (5 s; the
   target is a mean gap <= 0.5 % and a worst gap <= 3 %);
2. n = 100 and 500: every engine and ``local-search`` with the same limit (60 s), gaps to the
   best value any of them found (the target: within 1 % of it, or better than
   ``local-search``).

Usage::

    .venv/bin/python benchmarks/bench_gtsp.py [--quick] [--replace] [--out PATH.md]

Every record is appended to a JSON-lines file next to the table as soon as it is measured
(a crash loses nothing).  Without ``--replace`` an existing output is never overwritten:
the run writes ``gtsp-2.md`` (and ``gtsp-2.jsonl``), ``gtsp-3.md``, ...
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import statistics
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from orderbench.generate import generate
from orderbench.solution import SolveRecord
from orderbench.solve import solve

ENGINES = ("glns", "pyvrp", "lkh", "ortools")


@dataclass(frozen=True)
class Plan:
    """What one run measures."""

    small_sizes: tuple[int, ...]
    small_seeds: tuple[int, ...]
    small_limit_s: float
    large_cases: tuple[tuple[int, int], ...]  # (n, seed)
    large_limit_s: float


FULL = Plan((10, 12, 14, 16, 18, 20), (0, 1, 2), 5.0, ((100, 0), (100, 1), (500, 0)), 60.0)
QUICK = Plan((10, 13, 16), (0, 1), 1.0, ((100, 0),), 10.0)


#: The engines and reference heuristics measured (``--engines`` narrows the engines).
SELECTED_ENGINES: list[str] = list(ENGINES)


def contenders() -> list[tuple[str, str, dict]]:
    """(label, solver, options) of every heuristic measured."""
    engines = [(f"gtsp[{e}]", "gtsp", {"engine": e}) for e in SELECTED_ENGINES]
    return engines + [("local-search", "local-search", {})]


def fresh_paths(out: Path, replace: bool) -> tuple[Path, Path]:
    """The table and JSON-lines paths: ``out`` itself, or the first free ``stem-k`` variant."""
    if replace or not (out.exists() or out.with_suffix(".jsonl").exists()):
        return out, out.with_suffix(".jsonl")
    k = 2
    while True:
        cand = out.with_name(f"{out.stem}-{k}{out.suffix}")
        if not (cand.exists() or cand.with_suffix(".jsonl").exists()):
            return cand, cand.with_suffix(".jsonl")
        k += 1


class Recorder:
    """Runs solves and appends every record to the JSON-lines file at once."""

    def __init__(self, path: Path) -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("", encoding="utf-8")

    def run(self, instance, solver: str, time_limit_s: float, label: str, **options) -> SolveRecord:
        record = solve(instance, "propagation", solver, time_limit_s=time_limit_s, seed=0,
                       options=options)
        if record.status in ("invalid", "error"):
            raise RuntimeError(f"{label} on {instance.name}: {record.status}: {record.message}")
        with self.path.open("a", encoding="utf-8") as fh:
            fh.write(json.dumps({"label": label, "instance": instance.name, "n": instance.n,
                                 "time_limit_s": time_limit_s, "status": record.status,
                                 "cost": record.cost, "runtime_s": record.runtime_s,
                                 "stats": record.stats}) + "\n")
        return record


def pct(x: float) -> str:
    return f"{100 * x:.2f} %"


def part_small(plan: Plan, rec: Recorder, lines: list[str]) -> None:
    sizes = f"{plan.small_sizes[0]}..{plan.small_sizes[-1]}"
    lines += [f"## 1. Uniform n = {sizes}: gap to the optimum (exact-dp)", "",
              f"Seeds {', '.join(map(str, plan.small_seeds))} per n; every heuristic gets "
              f"{plan.small_limit_s:g} s.", "",
              "| heuristic | mean gap | max gap | optimal | mean time | max time |",
              "| --- | --- | --- | --- | --- | --- |"]
    per: dict[str, list[tuple[float, float]]] = {label: [] for label, _, _ in contenders()}
    detail = ["", "| instance | opt | " + " | ".join(per) + " |",
              "| --- | --- | " + " | ".join("---" for _ in per) + " |"]
    for n in plan.small_sizes:
        for seed in plan.small_seeds:
            inst = generate("uniform", n, seed)
            opt = rec.run(inst, "exact-dp", 300.0, "exact-dp")
            if opt.status != "optimal":
                raise RuntimeError(f"exact-dp did not prove {inst.name}: {opt.status}")
            cells = []
            for label, solver, options in contenders():
                r = rec.run(inst, solver, plan.small_limit_s, label, **options)
                gap = r.cost / opt.cost - 1
                if gap < -1e-9:
                    raise RuntimeError(f"{label} below the optimum on {inst.name}: "
                                       f"{r.cost} < {opt.cost}")
                per[label].append((gap, r.runtime_s))
                cells.append(pct(gap))
            detail.append(f"| {inst.name} | {opt.cost:.6f} | " + " | ".join(cells) + " |")
            print(f"part 1: {inst.name} done", file=sys.stderr, flush=True)
    for label, rows in per.items():
        gaps = [g for g, _ in rows]
        times = [t for _, t in rows]
        lines.append(f"| {label} | {pct(statistics.fmean(gaps))} | {pct(max(gaps))} | "
                     f"{sum(g <= 1e-9 for g in gaps)}/{len(gaps)} | "
                     f"{statistics.fmean(times):.2f} s | "
                     f"{max(times):.2f} s |")
    lines += detail + [""]


def part_large(plan: Plan, rec: Recorder, lines: list[str]) -> None:
    lines += ["## 2. Large uniform instances: gap to the best value found", "",
              f"Every heuristic gets {plan.large_limit_s:g} s; the best known value is the "
              "least cost any of them found in this run.", "",
              "| instance | best known | "
              + " | ".join(label for label, _, _ in contenders()) + " |",
              "| --- | --- | " + " | ".join("---" for _ in contenders()) + " |"]
    for n, seed in plan.large_cases:
        inst = generate("uniform", n, seed)
        results = {label: rec.run(inst, solver, plan.large_limit_s, label, **options)
                   for label, solver, options in contenders()}
        best = min(r.cost for r in results.values())
        cells = [f"{pct(r.cost / best - 1)} ({r.runtime_s:.0f} s)" for r in results.values()]
        lines.append(f"| {inst.name} | {best:.6f} | " + " | ".join(cells) + " |")
        print(f"part 2: {inst.name} done", file=sys.stderr, flush=True)
    lines.append("")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer and smaller cases, shorter limits")
    ap.add_argument("--out", default="results/benchmarks/gtsp.md", help="table path (markdown)")
    ap.add_argument("--replace", action="store_true", help="overwrite existing output files")
    ap.add_argument("--parts", default="12", help="which parts to run (default 12)")
    ap.add_argument("--engines", default=",".join(ENGINES),
                    help=f"comma-separated gtsp engines to measure (default {','.join(ENGINES)})")
    args = ap.parse_args(argv)
    chosen = [e for e in args.engines.split(",") if e]
    unknown = sorted(set(chosen) - set(ENGINES))
    if unknown or not chosen:
        ap.error(f"--engines: unknown engine(s) {', '.join(unknown) or '(none given)'}; "
                 f"choose from {', '.join(ENGINES)}")
    SELECTED_ENGINES[:] = chosen
    plan = QUICK if args.quick else FULL
    out, jsonl = fresh_paths(Path(args.out), args.replace)
    rec = Recorder(jsonl)
    lines = ["# gtsp engines (propagation) — benchmark", "",
             (f"Generated {dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M} UTC by "
              f"`benchmarks/bench_gtsp.py{' --quick' if args.quick else ''}` on "
              f"{platform.node()} ({os.cpu_count()} cores, Python {platform.python_version()}, "
              f"numpy {np.__version__}, load average {os.getloadavg()[0]:.1f} at the start); "
              "the machine was shared with other CPU-heavy work, so times are noisy and a "
              "time-limited search does less than it would alone."), ""]
    if "1" in args.parts:
        part_small(plan, rec, lines)
    if "2" in args.parts:
        part_large(plan, rec, lines)
    lines.append(f"Load average at the end: {os.getloadavg()[0]:.1f}. Records: `{jsonl}`.")
    text = "\n".join(lines) + "\n"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
