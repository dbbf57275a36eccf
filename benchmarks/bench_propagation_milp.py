"""Benchmark of the exact MILPs for propagation (problem B): SCIP branch-and-cut vs PuLP.

Measures, on seeded instances (``orderbench.generate``), every cost from the verifier:

1. proof time of ``branch-and-cut`` (SCIP, cuts separated in the tree), of ``milp`` (PuLP
   and CBC, lifted MTZ) and of ``exact-dp`` at n = 8, 10, 12, 14 x seeds x (uniform,
   clustered, near-parallel), with the gap left at the time limit; the target is n = 14
   proven within 60 s;
2. the formulations side by side: the root bound (share of the optimum), nodes and proof
   time of ``branch-and-cut`` with meeting-level cuts (default), with its first incumbent
   from ``exact-bounded`` instead of a local search (``warm_start="exact-bounded"``), with
   the time-indexed layer rows (``formulation="layered"``), with cluster-level cuts only
   (``meeting_cuts=false``) and of the PuLP model.

Usage::

    OMP_NUM_THREADS=1 nice -n 10 .venv/bin/python benchmarks/bench_propagation_milp.py \
        [--sizes 8,10,12,14] [--seeds 3] [--time-limit 60] [--milp-sizes 8,10] \
        [--compare-sizes 8,10,12] [--variants "meeting cuts,exact-bounded start,layered"] \
        [--replace | --out PATH]

The table is printed and written to a new file in ``results/benchmarks/runs/`` (``--replace``
regenerates the shipped ``results/benchmarks/propagation_milp.md``); every run is appended
to a ``.jsonl`` log next to it as soon as it finishes.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from dataclasses import dataclass
from pathlib import Path

from orderbench.generate import generate
from orderbench.solve import solve
from _output import RunLog, add_output_arguments, machine_facts, output_paths, require_modules, write_table

FAMILIES = ("uniform", "clustered", "near-parallel")


@dataclass
class Run:
    family: str
    n: int
    seed: int
    solver: str
    variant: str
    status: str
    time_s: float
    cost: float | None
    bound: float | None
    optimum: float | None
    root_bound: float | None
    nodes: int | None
    load_average: float

    @property
    def proven(self) -> bool:
        return self.status == "optimal"

    @property
    def gap(self) -> float | None:
        if self.cost is None or self.bound is None or self.cost <= 0:
            return None
        return (self.cost - self.bound) / self.cost


class Log(RunLog):
    def show(self, run: Run) -> None:
        gap = "-" if run.gap is None else f"{100 * run.gap:.2f} %"
        print(f"{run.family:13s} n={run.n:2d} s={run.seed} {run.solver:15s} {run.variant:14s} "
              f"{run.status:9s} {run.time_s:7.2f} s  gap {gap}  nodes {run.nodes}", flush=True)


VARIANTS = {
    "meeting cuts": ("branch-and-cut", {}),
    "exact-bounded start": ("branch-and-cut", {"warm_start": "exact-bounded"}),
    "layered": ("branch-and-cut", {"formulation": "layered", "warm_start": "exact-bounded"}),
    "cluster cuts": ("branch-and-cut", {"meeting_cuts": False}),
    "pulp mtz": ("milp", {}),
    "exact-dp": ("exact-dp", {}),
}


def run_one(log: Log, inst, family: str, n: int, seed: int, variant: str, limit_s: float,
            optimum: float | None) -> Run:
    solver, options = VARIANTS[variant]
    t0 = time.perf_counter()
    rec = solve(inst, "propagation", solver, time_limit_s=limit_s, seed=0, options=options)
    elapsed = time.perf_counter() - t0
    if rec.status in ("invalid", "error"):
        raise RuntimeError(f"{solver} on {inst.name}: {rec.status}: {rec.message}")
    if optimum is not None and rec.bound is not None and rec.bound > optimum * (1 + 1e-9):
        raise RuntimeError(f"{solver} on {inst.name}: bound {rec.bound} above the optimum {optimum}")
    stats = rec.stats or {}
    root = stats.get("root_bound")
    return log.add(Run(family, n, seed, solver, variant, rec.status, elapsed, rec.cost, rec.bound,
                       optimum, root if root is None or math.isfinite(root) else None,
                       stats.get("nodes"), __import__("os").getloadavg()[0]))


def _fmt_time(runs: list[Run]) -> str:
    proven = [r for r in runs if r.proven]
    if not proven:
        return "-"
    return f"{statistics.median(r.time_s for r in proven):.1f} / {max(r.time_s for r in proven):.1f}"


def _fmt_gap(runs: list[Run]) -> str:
    open_ = [r.gap for r in runs if not r.proven and r.gap is not None]
    return "-" if not open_ else f"{100 * max(open_):.1f} %"


def table(runs: list[Run], sizes: list[int], limit_s: float) -> list[str]:
    lines = ["## 1. Proof time (proven within the limit; median / max time of the proven runs; "
             "largest gap left by the others)", "",
             f"Time limit {limit_s:g} s per run.", "",
             "| family | n | branch-and-cut proven | time (s) | open gap "
             "| exact-bounded start proven | time (s) | open gap | layered proven | time (s) | open gap "
             "| milp (PuLP) proven | time (s) "
             "| open gap | exact-dp proven | time (s) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for family in FAMILIES:
        for n in sizes:
            cells = [family, str(n)]
            for variant, with_gap in (("meeting cuts", True), ("exact-bounded start", True),
                                      ("layered", True), ("pulp mtz", True), ("exact-dp", False)):
                rs = [r for r in runs if r.family == family and r.n == n and r.variant == variant]
                if not rs:
                    cells += ["not run", "-"] + (["-"] if with_gap else [])
                    continue
                cells += [f"{sum(r.proven for r in rs)} / {len(rs)}", _fmt_time(rs)]
                if with_gap:
                    cells.append(_fmt_gap(rs))
            lines.append("| " + " | ".join(cells) + " |")
    return lines


def compare_table(runs: list[Run], sizes: list[int]) -> list[str]:
    lines = ["", "## 2. Formulations side by side (seed 0 of each family)", "",
             "Root bound as a share of the optimum (SCIP's root dual bound; for the PuLP model "
             "not reported), proof time or the gap left.", "",
             "| family | n | meeting cuts: root | time / gap | nodes "
             "| exact-bounded start: root | time / gap | nodes | layered: root | time / gap | nodes "
             "| cluster cuts: root | time / gap | nodes | PuLP mtz: time / gap |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]

    def cell(r: Run | None) -> list[str]:
        if r is None:
            return ["not run", "-", "-"]
        if r.root_bound is None or not r.optimum:
            root = "-"
        elif r.root_bound >= 1e19:  # SCIP's infinity: the warm start's cutoff closed the root
            root = "1 (root)"
        else:
            root = f"{min(r.root_bound / r.optimum, 1.0):.3f}"
        res = f"{r.time_s:.1f} s" if r.proven else f"gap {100 * (r.gap or 0):.1f} %"
        return [root, res, str(r.nodes)]

    for family in FAMILIES:
        for n in sizes:
            pick = {v: next((r for r in runs if r.family == family and r.n == n and r.seed == 0
                             and r.variant == v), None) for v in VARIANTS}
            p = pick["pulp mtz"]
            pulp = "not run" if p is None else (f"{p.time_s:.1f} s" if p.proven
                                                else f"gap {100 * (p.gap or 0):.1f} %")
            if all(v is None for v in pick.values()):
                continue
            lines.append("| " + " | ".join([family, str(n), *cell(pick["meeting cuts"]),
                                            *cell(pick["exact-bounded start"]),
                                            *cell(pick["layered"]),
                                            *cell(pick["cluster cuts"]), pulp]) + " |")
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="8,10,12,14")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--milp-sizes", default="8,10,12,14",
                        help="sizes at which the PuLP milp runs (it is the slowest)")
    parser.add_argument("--milp-seeds", type=int, default=None,
                        help="seeds of the PuLP milp (default: --seeds)")
    parser.add_argument("--compare-sizes", default="8,10,12",
                        help="sizes of part 2's cluster-cuts-only runs (seed 0)")
    parser.add_argument("--variants", default="meeting cuts,exact-bounded start,layered",
                        help="branch-and-cut variants run on every instance (comma-separated: "
                             "meeting cuts, exact-bounded start, layered, cluster cuts)")
    parser.add_argument("--from-log", type=Path, default=None,
                        help="only render the tables from an earlier run's .jsonl log")
    add_output_arguments(parser, "propagation_milp.md")
    args = parser.parse_args(argv)
    if args.from_log is not None:  # the command shown is then this one's, not the run's
        meta, runs = read_log(args.from_log)
        text = render(args, meta, runs)
        print(text)
        write_table(output_paths(args), text)
        return
    require_modules({"pyscipopt": "pyscipopt", "pulp": "pulp"})
    sizes = [int(s) for s in args.sizes.split(",") if s]
    milp_sizes = {int(s) for s in args.milp_sizes.split(",") if s}
    milp_seeds = args.seeds if args.milp_seeds is None else args.milp_seeds
    compare_sizes = [int(s) for s in args.compare_sizes.split(",") if s]
    paths = output_paths(args)
    meta = machine_facts("pyscipopt", "pulp")
    log = Log(paths.sibling(".jsonl"), meta)
    limit = args.time_limit
    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    for v in variants:
        if v not in VARIANTS or VARIANTS[v][0] != "branch-and-cut":
            parser.error(f"unknown branch-and-cut variant {v!r}")
    for n in sizes:
        for family in FAMILIES:
            for seed in range(args.seeds):
                inst = generate(family, n, seed)
                exact = run_one(log, inst, family, n, seed, "exact-dp", limit, None)
                optimum = exact.cost if exact.proven else None
                for variant in variants:
                    run_one(log, inst, family, n, seed, variant, limit, optimum)
                if seed == 0 and n in compare_sizes:
                    run_one(log, inst, family, n, seed, "cluster cuts", limit, optimum)
                if n in milp_sizes and seed < milp_seeds:
                    run_one(log, inst, family, n, seed, "pulp mtz", limit, optimum)
    text = render(args, meta, log.runs)
    print(text)
    write_table(paths, text)


def read_log(path: Path) -> tuple[dict, list[Run]]:
    """The machine facts and runs of a ``.jsonl`` log written by :class:`Log`."""
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    # Logs of several runs may be concatenated: later "meta" rows are skipped.
    return rows[0]["meta"], [Run(**r) for r in rows[1:] if "meta" not in r]


def _arg(value: str) -> str:
    """A list argument as it must be typed (an empty one quoted)."""
    return value if value else '""'


def render(args: argparse.Namespace, meta: dict, runs: list[Run]) -> str:
    """The markdown page of a run."""
    limit = args.time_limit
    sizes = sorted({r.n for r in runs})
    compare_sizes = sorted({r.n for r in runs if r.seed == 0})
    lines = ["# Exact MILPs for propagation: SCIP branch-and-cut vs PuLP", "",
             "Command: `OMP_NUM_THREADS=1 nice -n 10 .venv/bin/python benchmarks/bench_propagation_milp.py "
             f"--sizes {args.sizes} --seeds {args.seeds} --time-limit {limit:g} --milp-sizes {_arg(args.milp_sizes)} "
             + (f"--milp-seeds {args.milp_seeds} " if args.milp_seeds is not None else "")
             + f"--compare-sizes {_arg(args.compare_sizes)} --variants \"{args.variants}\"`", "",
             "Machine: " + ", ".join(f"{k} {v}" for k, v in meta.items()), "",
             f"Load average (1 min) during the runs: {min(r.load_average for r in runs):.1f} to "
             f"{max(r.load_average for r in runs):.1f} (a shared 2-core machine: times are noisy).", ""]
    lines += table(runs, sizes, limit)
    lines += compare_table(runs, compare_sizes)
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
