"""Benchmark of the ``branch-and-cut`` solver (issue "No-propagation exact").

Targets (2-core machine): uniform n = 500 median proof <= 60 s, n = 1000 <= 10 min; TSPLIB
kroA200, pr226, lin318, pcb442 proven within 60 s each, rat783 and pr1002 within 10 min;
root gap <= 0.1 %; no run over its time limit by more than 5 %.

Measured:

- problem A (open path from agent 0) on the ``uniform`` family through
  :func:`orderbench.solve.solve` (so every cost is the verifier's), n = 200, 300, 500: proof
  time, root gap (the root node's bound -- HiGHS cut loop, then SCIP's root node -- against
  the proven cost), root LP gap (the HiGHS loop's bound alone), the root LP point's
  fractional edges, tree nodes, cuts by family;
- TSPLIB closed tours (``instances/tsplib``) through the solver's TSP core, the length
  recomputed from the tour and compared with the published optimum;
- overrun: runs with limits far too short for a proof (n = 1000 in 5 s, n = 500 in 2 s).

Every run is appended to a JSONL file as soon as it ends (instance SHA-256, machine data),
and a Markdown summary is written at the end.  Existing result files are never overwritten
unless ``--replace`` is given: a new name with the start time is used instead.

Run: ``.venv/bin/python benchmarks/bench_branch_and_cut.py --quick`` (about 5 min: 2 seeds,
n <= 300 and the ten TSPLIB instances up to pcb442); default: 3 seeds of n = 200, 300, 500;
``--full``: 10 seeds, n = 1000, rat783 and pr1002 (hours).  The issue's table was made by
``--seeds 0 --tsplib eil51 berlin52 st70 eil76 kroA100 ch130 kroA200 pr226 lin318 pcb442
rat783 pr1002 --no-overrun`` (TSPLIB), ``--sizes 500 --seeds 10 --no-tsplib`` (n = 500
and the overrun runs) and ``--sizes 1000 --seeds 1 --no-tsplib --no-overrun``.
"""

from __future__ import annotations

import argparse
import hashlib
import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from _output import RunLog, machine_facts

from orderbench.generate import generate
from orderbench.solve import solve

KIND = "no-propagation"
SOLVER = "branch-and-cut"
ROOT = Path(__file__).resolve().parents[1]
OUT_DIR = ROOT / "results" / "benchmarks"
TSPLIB_DIR = ROOT / "instances" / "tsplib"
TSPLIB_SMALL = ("eil51", "berlin52", "st70", "eil76", "kroA100", "ch130")
TSPLIB_FOUR = ("kroA200", "pr226", "lin318", "pcb442")
TSPLIB_LARGE = ("rat783", "pr1002")
OVERRUN_ALLOWED = 0.05


@dataclass
class Run:
    """One solver run (one JSONL line)."""

    group: str
    instance: str
    n: int
    seed: int
    time_limit_s: float
    status: str
    cost: float | None
    bound: float | None
    reference: float | None
    runtime_s: float
    instance_sha256: str
    stats: dict[str, Any]

    @property
    def optimum(self) -> float | None:
        """The reference optimum, else the proven cost, else None."""
        if self.reference is not None:
            return self.reference
        return self.cost if self.status == "optimal" else None

    def _gap_pct(self, key: str) -> float:
        root = self.stats.get(key)
        ref = self.optimum
        if root is None or ref is None or ref <= 0:
            return float("nan")
        return 100.0 * (ref - root) / ref

    @property
    def root_gap_pct(self) -> float:
        """The root node's bound (HiGHS cut loop, then SCIP's root node) against the
        optimum (the reference, else the proven cost)."""
        return self._gap_pct("root_bound")

    @property
    def root_lp_gap_pct(self) -> float:
        """The HiGHS cut loop's bound alone (before SCIP's root node) against the optimum."""
        return self._gap_pct("root_lp_bound" if "root_lp_bound" in self.stats else "root_bound")

    @property
    def overrun_pct(self) -> float:
        return 100.0 * (self.runtime_s - self.time_limit_s) / self.time_limit_s

    def cuts(self) -> str:
        keys = ("root_subtour_cuts", "root_blossom_cuts", "root_comb_cuts",
                "tree_subtour_cuts", "tree_blossom_cuts", "tree_comb_cuts")
        return "/".join(str(self.stats.get(k, "-")) for k in keys)


class Recorder(RunLog):
    """The run log of this benchmark, with a progress line per run."""

    def show(self, run: Run) -> None:
        print(f"  {run.group:<8} {run.instance:<14} {run.status:<9} cost={run.cost!s:<20} "
              f"{run.runtime_s:7.2f} s  root gap {run.root_gap_pct:.3f} %  "
              f"nodes {run.stats.get('nodes', '-')}", flush=True)


def machine() -> dict[str, Any]:
    return machine_facts("pyscipopt", "highspy")


def output_paths(stem: str, replace: bool) -> tuple[Path, Path]:
    """The JSONL and Markdown paths: ``stem.*``, or ``stem-<time>.*`` if those exist."""
    OUT_DIR.mkdir(parents=True, exist_ok=True)
    jsonl, md = OUT_DIR / f"{stem}.jsonl", OUT_DIR / f"{stem}.md"
    if not replace and (jsonl.exists() or md.exists()):
        tag = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
        jsonl, md = OUT_DIR / f"{stem}-{tag}.jsonl", OUT_DIR / f"{stem}-{tag}.md"
    return jsonl, md


def run_uniform(rec: Recorder, group: str, n: int, seed: int, limit: float,
                options: dict[str, Any]) -> Run:
    inst = generate("uniform", n, seed)
    r = solve(inst, KIND, SOLVER, time_limit_s=limit, seed=seed, options=options)
    return rec.add(Run(group, f"uniform-{n}-{seed}", n, seed, limit, r.status, r.cost, r.bound,
                       None, r.runtime_s, inst.content_sha256(), dict(r.stats)))


def run_tsplib(rec: Recorder, name: str, limit: float, options: dict[str, Any]) -> Run:
    from orderbench.registry import find_solver_class
    from orderbench.solvers.tsp.tours import is_permutation, tour_length
    from orderbench.solvers.tsp.tsplib import read_optima, read_tsplib

    path = TSPLIB_DIR / f"{name}.tsp"
    d = read_tsplib(path).distance_matrix()
    optimum = read_optima(TSPLIB_DIR / "optima.csv")[name].length
    _, cls = find_solver_class(SOLVER, KIND)
    t0 = time.perf_counter()
    res = cls(**options).solve_matrix(d, None, time_limit_s=limit, seed=0)
    runtime = time.perf_counter() - t0
    ok = is_permutation(res.order, d.shape[0])
    length = tour_length(d, np.asarray(res.order)) if ok else None
    valid_bound = res.lower_bound is None or res.lower_bound <= optimum + 1e-6
    status = ("invalid" if not ok or not valid_bound
              else "optimal" if res.optimal else "feasible")
    sha = hashlib.sha256(path.read_bytes()).hexdigest()
    return rec.add(Run("tsplib", name, d.shape[0], 0, limit, status, length, res.lower_bound,
                       float(optimum), runtime, sha, dict(res.stats)))


def summary(meta: dict[str, Any], runs: list[Run], command: str) -> str:
    lines = ["# branch-and-cut (no-propagation exact)", "",
             f"Measured {meta['date_utc']} UTC on {meta['platform']}, {meta['cpus']} cores, "
             f"Python {meta['python']}, PySCIPOpt {meta['pyscipopt']}; load average at start "
             f"{tuple(round(x, 2) for x in meta['load_average_at_start'])} (a shared machine: "
             f"timings are noisy). Command: `{command}`.", "",
             "## Targets", "", "| target | measured | met? |", "|---|---|---|"]
    for n, target in ((500, 60.0), (1000, 600.0)):
        group = [r for r in runs if r.group == "uniform" and r.n == n]
        if group:
            times = [r.runtime_s if r.status == "optimal" else float("inf") for r in group]
            med = statistics.median(times)
            proven = sum(r.status == "optimal" for r in group)
            lines.append(f"| uniform n = {n} median proof <= {target:g} s | proven {proven}/"
                         f"{len(group)}, median {med:.1f} s | {'yes' if med <= target else 'NO'} |")
    for names, target in ((TSPLIB_FOUR, 60.0), (TSPLIB_LARGE, 600.0)):
        group = [r for r in runs if r.group == "tsplib" and r.instance in names]
        if group:
            ok = all(r.status == "optimal" and r.runtime_s <= target for r in group)
            text = ", ".join(f"{r.instance} {r.runtime_s:.1f} s" if r.status == "optimal"
                             else f"{r.instance} not proven (bound {r.bound})" for r in group)
            lines.append(f"| TSPLIB {', '.join(names)} proven <= {target:g} s | {text} | "
                         f"{'yes' if ok else 'NO'} |")
    for label, attr in (("root gap (root node: HiGHS loop + SCIP's root) <= 0.1 %",
                         "root_gap_pct"),
                        ("root LP gap (HiGHS cut loop alone) <= 0.1 %", "root_lp_gap_pct")):
        gaps = [getattr(r, attr) for r in runs if r.group in ("uniform", "tsplib")]
        gaps = [g for g in gaps if g == g]
        if gaps:
            lines.append(f"| {label} | median {statistics.median(gaps):.3f} %, max "
                         f"{max(gaps):.3f} % | {'yes' if max(gaps) <= 0.1 else 'NO'} |")
    worst = max(runs, key=lambda r: r.overrun_pct)
    lines.append(f"| no overrun > 5 % of the limit | worst {worst.overrun_pct:+.1f} % "
                 f"({worst.instance}, {worst.runtime_s:.2f} s for {worst.time_limit_s:g} s) | "
                 f"{'yes' if worst.overrun_pct <= 100 * OVERRUN_ALLOWED else 'NO'} |")
    invalid = [r for r in runs if r.status in ("invalid", "error")]
    lines.append(f"| no invalid result | {len(invalid)} invalid or error | "
                 f"{'yes' if not invalid else 'NO'} |")
    lines += ["", "## Runs", "",
              "| group | instance | limit s | status | cost | bound | time s | root gap % | "
              "root LP gap % | root frac. edges | nodes | "
              "cuts root sub/blossom/comb, tree sub/blossom/comb | tree edges |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        cost = "-" if r.cost is None else f"{r.cost:.6f}"
        bound = "-" if r.bound is None else f"{r.bound:.6f}"
        lines.append(f"| {r.group} | {r.instance} | {r.time_limit_s:g} | {r.status} | {cost} | "
                     f"{bound} | {r.runtime_s:.2f} | {r.root_gap_pct:.3f} | "
                     f"{r.root_lp_gap_pct:.3f} | {r.stats.get('root_fractional_edges', '-')} | "
                     f"{r.stats.get('nodes', '-')} | {r.cuts()} | "
                     f"{r.stats.get('tree_edges', '-')} |")
    lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> str:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true",
                      help="2 seeds of n = 200 and 300, the four TSPLIB instances")
    size.add_argument("--full", action="store_true",
                      help="10 seeds, n up to 1000, rat783 and pr1002")
    parser.add_argument("--limit", type=float, default=60.0, metavar="S",
                        help="time limit of the proof runs (default 60; n = 1000 and the "
                        "large TSPLIB instances get 600)")
    parser.add_argument("--sizes", type=int, nargs="+", metavar="N",
                        help="uniform sizes to run (default by mode: 200 300 [500 [1000]])")
    parser.add_argument("--seeds", type=int, metavar="K",
                        help="seeds 0..K-1 per uniform size (default by mode: 2, 3 or 10; "
                        "0 runs no uniform instance)")
    parser.add_argument("--no-tsplib", action="store_true", help="skip the TSPLIB runs")
    parser.add_argument("--tsplib", nargs="+", metavar="NAME",
                        help="TSPLIB instances to run (default: the six small ones and "
                        "kroA200, pr226, lin318, pcb442; --full adds rat783 and pr1002)")
    parser.add_argument("--no-combs", action="store_true",
                        help="run without comb separation (use_combs=false), to compare")
    parser.add_argument("--no-overrun", action="store_true",
                        help="skip the short-limit overrun runs")
    parser.add_argument("--replace", action="store_true",
                        help="overwrite results/benchmarks/branch_and_cut.{jsonl,md}")
    args = parser.parse_args(argv)
    if args.seeds is not None and args.seeds < 0:
        parser.error(f"--seeds must be >= 0, got {args.seeds}")
    if not args.limit > 0:
        parser.error(f"--limit must be positive, got {args.limit}")
    seeds = range(args.seeds if args.seeds is not None else 2 if args.quick else 10 if args.full
                  else 3)
    options: dict[str, Any] = {"use_combs": False} if args.no_combs else {}
    sizes = (200, 300) if args.quick else (200, 300, 500, 1000) if args.full else (200, 300, 500)
    if args.sizes:
        sizes = tuple(args.sizes)
    meta = machine()
    jsonl, md = output_paths("branch_and_cut", args.replace)
    rec = Recorder(jsonl, meta)
    # Warm-up: imports, numba cache, SCIP and HiGHS start-up.
    solve(generate("uniform", 30, 999), KIND, SOLVER, time_limit_s=5.0)
    print("uniform (problem A)", flush=True)
    for n in sizes:
        for s in seeds:
            run_uniform(rec, "uniform", n, s, 600.0 if n >= 1000 else args.limit, options)
    print("TSPLIB (closed tours)", flush=True)
    names = tuple(args.tsplib) if args.tsplib else (
        TSPLIB_SMALL + TSPLIB_FOUR + (TSPLIB_LARGE if args.full else ()))
    for name in () if args.no_tsplib else names:
        run_tsplib(rec, name, 600.0 if name in TSPLIB_LARGE else args.limit, options)
    if not args.no_overrun:
        print("overrun (limits too short for a proof)", flush=True)
        for n, limit in ((500, 2.0), (1000, 5.0)):
            run_uniform(rec, "overrun", n, 0, limit, options)
    command = "benchmarks/bench_branch_and_cut.py " + " ".join(
        a for a, on in (("--quick", args.quick), ("--full", args.full),
                        ("--no-tsplib", args.no_tsplib), ("--no-combs", args.no_combs),
                        ("--no-overrun", args.no_overrun)) if on)
    if args.seeds is not None:
        command += f" --seeds {args.seeds}"
    if args.sizes:
        command += " --sizes " + " ".join(map(str, args.sizes))
    if args.tsplib:
        command += " --tsplib " + " ".join(args.tsplib)
    if args.limit != 60.0:
        command += f" --limit {args.limit:g}"
    text = summary(meta, rec.runs, command.strip())
    md.write_text(text)
    print(text)
    print(f"written: {jsonl.relative_to(ROOT)}, {md.relative_to(ROOT)}")
    return text


if __name__ == "__main__":
    main()
