"""Benchmark of the no-propagation heuristics at n ~ 1000: ``local-search``, ``lkh``, ``ortools``.

Targets (issue "Heuristics", 2-core machine): ``local-search`` at most 0.1 % mean above the
best known value with 10 s and at most 0.5 % with 2 s, on TSPLIB rat783 and pr1002 and on
``uniform`` n = 1000.

- TSPLIB instances (closed tours, EUC_2D): each solver's TSP core (``solve_matrix``) on
  the TSPLIB matrix, the tour checked to be a permutation and its length recomputed in
  float64 (as ``orderbench tsplib`` does); the reference is the published optimum.
- ``uniform`` n = 1000 (problem A, the open path from agent 0): :func:`orderbench.solve.solve`,
  so every cost is the verifier's; one instance per seed; the reference is the best
  verified cost known: of any run on that instance and of a reference run of ``lkh``
  with :data:`REFERENCE_LIMIT_S` (its full default of n trials), so gaps there are
  "above the best known", and 0 for the run that found it.

Every run is flushed to a JSONL file as it finishes, with the instance's SHA-256 and the
machine's load.  Run: ``.venv/bin/python benchmarks/bench_tsp_heuristics.py [--quick]``
(about 8 min on a quiet machine, 2 min with ``--quick``: one seed, half the limits); it
writes ``results/benchmarks/tsp_heuristics.md`` and ``.jsonl`` if they do not exist, else
new files with the UTC time in the name, unless ``--replace``.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from _output import RunLog, machine_facts

from orderbench.generate import generate
from orderbench.registry import find_solver_class
from orderbench.solve import solve
from orderbench.solvers.tsp.tours import is_permutation, tour_length
from orderbench.solvers.tsp.tsplib import read_optima, read_tsplib

KIND = "no-propagation"
ROOT = Path(__file__).resolve().parents[1]
OUT_DIR = ROOT / "results" / "benchmarks"
TSPLIB_DIR = ROOT / "instances" / "tsplib"
TSPLIB_NAMES = ("rat783", "pr1002")
UNIFORM_N = 1000
#: Time limit of the LKH reference run on each uniform instance (not a table row; halved
#: with ``--quick``).
REFERENCE_LIMIT_S = 60.0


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


def configs(quick: bool) -> list[Config]:
    """The settings compared (limits halved with ``--quick``)."""
    f = 0.5 if quick else 1.0
    return [Config(f"local-search {2 * f:g} s", "local-search", 2 * f),
            Config(f"local-search {10 * f:g} s", "local-search", 10 * f),
            Config(f"lkh {10 * f:g} s", "lkh", 10 * f),
            Config(f"ortools {10 * f:g} s", "ortools", 10 * f)]


def machine() -> dict[str, Any]:
    return machine_facts("numba")


class Recorder(RunLog):
    """The run log of this benchmark, with a progress line per run."""

    def show(self, run: Run) -> None:
        print(f"  {run.instance:<14} {run.config:<20} seed={run.seed} cost={run.cost!s:<14} "
              f"{run.runtime_s:6.2f} s  load {run.load_average:.1f}", flush=True)


def run_tsplib(rec: Recorder, name: str, cfg: Config, seed: int) -> Run:
    """A closed tour on a TSPLIB matrix by the solver's TSP core; length recomputed."""
    path = TSPLIB_DIR / f"{name}.tsp"
    dist = read_tsplib(path).distance_matrix()
    _, cls = find_solver_class(cfg.solver, KIND)
    solver = cls()
    t0 = time.perf_counter()
    res = solver.solve_matrix(dist, None, time_limit_s=cfg.time_limit_s, seed=seed)
    runtime = time.perf_counter() - t0
    ok = is_permutation(res.order, dist.shape[0])
    cost = tour_length(dist, np.asarray(res.order)) if ok else None
    sha = hashlib.sha256(path.read_bytes()).hexdigest()
    return rec.add(Run(name, cfg.label, seed, cfg.time_limit_s, cost, runtime, sha,
                       os.getloadavg()[0], dict(res.stats)))


def run_uniform(rec: Recorder, seed: int, cfg: Config) -> Run:
    """Problem A on ``uniform`` n = 1000 through the verification gate."""
    inst = generate("uniform", UNIFORM_N, seed)
    r = solve(inst, KIND, cfg.solver, time_limit_s=cfg.time_limit_s, seed=seed)
    cost = r.cost if r.status in ("optimal", "feasible") else None
    return rec.add(Run(f"uniform-{UNIFORM_N}-{seed}", cfg.label, seed, cfg.time_limit_s, cost,
                       r.runtime_s, inst.content_sha256(), os.getloadavg()[0], r.stats))


def _gap(cost: float | None, ref: float) -> float:
    return float("nan") if cost is None else 100.0 * (cost - ref) / ref


def table(runs: list[Run], cfgs: list[Config], references: dict[str, float],
          meta: dict[str, Any], command: str, reference_s: float) -> str:
    """The Markdown report: mean and per-seed gap, mean and max runtime per setting."""
    lines = ["# No-propagation heuristics at n ~ 1000", "",
             f"Command: `{command}`; machine: {meta['platform']}, {meta['cpus']} CPUs, "
             f"load average at start {meta['load_average_at_start'][0]:.1f} "
             "(a shared machine: times are noisy, and every solver gets less than a core "
             "when the load is above the CPU count).", "",
             "Gap = 100 (cost - reference) / reference.  References: TSPLIB published optima; "
             f"uniform: the best verified cost of any run on the instance, including an "
             f"`lkh` reference run with {reference_s:g} s (not a row).", "",
             "| instance | reference | setting | mean gap % | gaps % (per seed) | "
             "mean time s | max time s |",
             "|---|---|---|---|---|---|---|"]
    groups = sorted({r.instance.rsplit("-", 1)[0] if r.instance.startswith("uniform")
                     else r.instance for r in runs})
    for group in groups:
        mine = [r for r in runs if r.instance == group or r.instance.startswith(group + "-")]
        ref_text = (f"{references[group]:g}" if group in references
                    else "best found")
        for cfg in cfgs:
            rs = [r for r in mine if r.config == cfg.label]
            if not rs:
                continue
            gaps = [_gap(r.cost, references[r.instance]) for r in rs]
            times = [r.runtime_s for r in rs]
            lines.append(f"| {group} | {ref_text} | {cfg.label} | {statistics.fmean(gaps):.3f} | "
                         f"{', '.join(f'{g:.3f}' for g in gaps)} | "
                         f"{statistics.fmean(times):.2f} | {max(times):.2f} |")
    return "\n".join(lines) + "\n"


def _out_paths(replace: bool) -> tuple[Path, Path]:
    base = OUT_DIR / "tsp_heuristics"
    md, jsonl = base.with_suffix(".md"), base.with_suffix(".jsonl")
    if replace or not (md.exists() or jsonl.exists()):
        return md, jsonl
    stamp = time.strftime("%Y%m%dT%H%M%S", time.gmtime())
    return (OUT_DIR / f"tsp_heuristics-{stamp}.md", OUT_DIR / f"tsp_heuristics-{stamp}.jsonl")


def main(argv: list[str] | None = None) -> str:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="one seed and half the time limits (a smoke run)")
    parser.add_argument("--seeds", type=int, default=3, help="seeds per instance (default 3)")
    parser.add_argument("--replace", action="store_true",
                        help="overwrite results/benchmarks/tsp_heuristics.{md,jsonl}")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1, got {args.seeds}")
    seeds = range(1 if args.quick else args.seeds)
    cfgs = configs(args.quick)
    OUT_DIR.mkdir(parents=True, exist_ok=True)
    md_path, jsonl_path = _out_paths(args.replace)
    meta = machine()
    rec = Recorder(jsonl_path, meta)
    # Warm up before timing: one short solve per solver on a small instance, so imports,
    # numba compilation or cache loading never fall inside a measured run.
    for cfg in cfgs:
        _, cls = find_solver_class(cfg.solver, KIND)
        cls().solve_matrix(read_tsplib(TSPLIB_DIR / "eil51.tsp").distance_matrix(), None,
                           time_limit_s=0.5, seed=0)
        solve(generate("uniform", 60, 0), KIND, cfg.solver, time_limit_s=0.5, seed=0)

    optima = read_optima(TSPLIB_DIR / "optima.csv")
    references: dict[str, float] = {name: float(optima[name].length) for name in TSPLIB_NAMES}
    for name in TSPLIB_NAMES:
        for seed in seeds:
            for cfg in cfgs:
                run_tsplib(rec, name, cfg, seed)
    reference_s = REFERENCE_LIMIT_S * (0.5 if args.quick else 1.0)
    reference_cfg = Config(f"lkh reference {reference_s:g} s", "lkh", reference_s)
    for seed in seeds:
        for cfg in cfgs:
            run_uniform(rec, seed, cfg)
        run_uniform(rec, seed, reference_cfg)
        key = f"uniform-{UNIFORM_N}-{seed}"
        found = [r.cost for r in rec.runs if r.instance == key and r.cost is not None]
        references[key] = min(found)
    command = "python benchmarks/bench_tsp_heuristics.py" + (" --quick" if args.quick else "")
    if args.seeds != 3 and not args.quick:
        command += f" --seeds {args.seeds}"
    text = table(rec.runs, cfgs, references, meta, command, reference_s)
    md_path.write_text(text)
    print(text)
    print(f"wrote {md_path} and {jsonl_path}")
    return text


if __name__ == "__main__":
    main()
