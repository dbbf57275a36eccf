"""Benchmark of the propagation lower bounds (``lower-bound``) against the best known value.

For each family (uniform, clustered, near-parallel) and n (20, 50, 100, 200, 500) on
seeded instances it records every relaxation's bound and time, the solver's reported
bound (their maximum) and the best known cost:

- the standard instances' ``propagation_value`` (``instances/standard/manifest.csv``: the
  proven optimum at n = 20, the best of long ``gtsp`` / ``local-search`` runs beyond)
  where the instance is listed (the generated instance of that name is the same);
- otherwise n <= 20: the ``exact-dp`` optimum; larger n: the best verified cost of
  ``local-search`` over a few seeds;
- and the ``lower-bound`` solver's own local-search solution if it is better.

The gap of a bound is ``(best known - bound) / best known``; targets (issue "Propagation
at scale"): at most 5 % at n = 50 and 10 % at n = 100, bound time at most 60 s at n = 100
and 10 min at n = 500.  A bound above a verified cost stops the run as a bug.

Usage::

    .venv/bin/python benchmarks/bench_propagation_bounds.py [--quick] [--sizes 20,50]
        [--families uniform,clustered] [--seeds 2] [--out results/benchmarks/propagation_bounds.md]
        [--replace]

With ``--candidates`` it instead runs the candidate relaxations of round 2 side by side on
the same instances, each alone with the same budget (n = 20 against the exact-dp optimum,
50 and 100 against the best local-search cost): the threshold sweep, the priced group
DP, the plain group DP and the neighbour tree; it writes
``results/benchmarks/propagation_bound_candidates.md``.

With ``--no-precedence`` it instead measures, at n = 10, how far the exact optimum of the
GTSP *without* precedence (each cluster once, any informer) is below the propagation
optimum: the ceiling of every relaxation that forgets who is informed.

Writes a Markdown table and a JSONL file of raw rows (same stem).  An existing output is
never overwritten unless ``--replace`` is given: the next free ``-2``, ``-3``, ... name is
used instead.
"""

from __future__ import annotations

import argparse
import csv
import datetime as dt
import json
import os
import platform
import statistics
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numba
import numpy as np

from orderbench.generate import generate
from orderbench.solution import SolveRecord
from orderbench.solve import solve
from orderbench.problems import make_problem
from orderbench.solvers.propagation.bounds.groups import group_bound
from orderbench.solvers.propagation.bounds.neighbour_tree import neighbour_tree_bound
from orderbench.solvers.propagation.bounds.priced_groups import priced_groups_bound
from orderbench.solvers.propagation.bounds.solver import Relaxation
from orderbench.solvers.propagation.bounds.threshold import NARROW_MAX_N as THRESHOLD_NARROW_MAX_N
from orderbench.solvers.propagation.bounds.wide_sweep import FAR_CLUSTERS
from orderbench.solvers.propagation.bounds.threshold import threshold_bound
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.propagation.common import MeetingArrays
from orderbench.solvers.propagation.exact_bounded import sparse_dp
from orderbench.solvers.propagation.exact_bounded_tables import Tables

FAMILIES = ("uniform", "clustered", "near-parallel")
SIZES = (20, 50, 100, 200, 500)
EXACT_MAX_N = 20
TARGET_GAP = {50: 0.05, 100: 0.10}
TARGET_TIME_S = {100: 60.0, 500: 600.0}


@dataclass(frozen=True)
class Row:
    """One instance: best known value, how it was found, and every bound with its time."""

    instance: str
    family: str
    n: int
    seed: int
    best_known: float
    best_known_by: str
    bound: float
    bound_time_s: float
    time_limit_s: float
    relaxations: dict[str, float]
    relaxation_times_s: dict[str, float]
    groups: int

    def gap(self, value: float | None = None) -> float:
        return (self.best_known - (self.bound if value is None else value)) / self.best_known


def run(instance, solver: str, time_limit_s: float, seed: int = 0,
        options: dict | None = None) -> SolveRecord:
    record = solve(instance, "propagation", solver, time_limit_s=time_limit_s, seed=seed,
                   options=options)
    if record.status in ("invalid", "error"):
        raise RuntimeError(f"{solver} on {instance.name}: {record.status}: {record.message}")
    return record


def bound_time_limit_s(n: int, quick: bool) -> float:
    """The limit given to ``lower-bound`` (within the issue's time targets)."""
    full = {20: 30.0, 50: 60.0, 100: 60.0, 200: 300.0, 500: 600.0}
    fast = {20: 20.0, 50: 30.0, 100: 60.0, 200: 120.0, 500: 300.0}
    return (fast if quick else full).get(n, 60.0)


MANIFEST = Path(__file__).resolve().parents[1] / "instances" / "standard" / "manifest.csv"


def manifest_value(name: str) -> tuple[float, str] | None:
    """The standard instances' propagation value (``instances/standard/manifest.csv``:
    the generated instance of the same name is the same instance), if listed."""
    if not MANIFEST.exists():
        return None
    with MANIFEST.open(encoding="utf-8") as fh:
        for rec in csv.DictReader(fh):
            if rec["name"] == name and rec.get("propagation_value"):
                return float(rec["propagation_value"]), f"manifest: {rec['propagation_source']}"
    return None


def best_known(instance, n: int, ls_seeds: int, ls_time_s: float) -> tuple[float, str]:
    listed = manifest_value(instance.name)
    if listed is not None:
        return listed
    if n <= EXACT_MAX_N:
        rec = run(instance, "exact-dp", 120.0)
        if rec.status == "optimal":
            return float(rec.cost), "exact-dp (optimal)"
    costs = [float(run(instance, "local-search", ls_time_s, seed=s).cost) for s in range(ls_seeds)]
    return min(costs), f"local-search best of {ls_seeds} seeds x {ls_time_s:g} s"


def measure(family: str, n: int, seed: int, quick: bool,
            time_limit_s: float | None = None, options: dict | None = None) -> Row:
    inst = generate(family, n, seed)
    ls_time_s = 3.0 if quick else min(60.0, 5.0 + n / 10.0)
    known, how = best_known(inst, n, 1 if quick else 3, ls_time_s)
    limit = time_limit_s if time_limit_s is not None else bound_time_limit_s(n, quick)
    rec = run(inst, "lower-bound", limit, seed=seed, options=options)
    if rec.cost is not None and rec.cost < known:
        known, how = float(rec.cost), "lower-bound's local search"
    if rec.bound is None or rec.bound > known * (1 + 1e-9):
        raise RuntimeError(f"BUG: bound {rec.bound!r} above the verified cost {known!r} "
                           f"on {inst.name}")
    relax = {r.value: float(rec.stats[f"bound_{r.value}"]) for r in Relaxation}
    times = {r.value: float(rec.stats[f"time_s_{r.value}"]) for r in Relaxation}
    return Row(inst.name, family, n, seed, known, how, float(rec.bound), rec.runtime_s, limit,
               relax, times, int(rec.stats.get("groups", 0)))


@numba.njit(cache=True)
def gtsp_without_precedence(informer, informee, xy, n):  # pragma: no cover - numba
    """Exact shortest path from the origin through one meeting per informee, the first
    one with agent 0, informers otherwise free (DP over visited informees, last meeting)."""
    m = informer.shape[0]
    F = np.full((1 << (n - 1), m), np.inf)
    for q in range(m):
        if informer[q] == 0:
            F[1 << (informee[q] - 1), q] = np.hypot(xy[q, 0], xy[q, 1])
    for S in range(1, 1 << (n - 1)):
        for p in range(m):
            v = F[S, p]
            if v == np.inf:
                continue
            for q in range(m):
                b = 1 << (informee[q] - 1)
                if S & b:
                    continue
                d = v + np.hypot(xy[q, 0] - xy[p, 0], xy[q, 1] - xy[p, 1])
                if d < F[S | b, q]:
                    F[S | b, q] = d
    return F[(1 << (n - 1)) - 1].min()


def no_precedence_report(families: list[str], seeds: int, header: list[str]) -> str:
    lines = header + ["## Exact GTSP without precedence vs the propagation optimum (n = 10)", "",
                      "| instance | optimum (exact-dp) | without precedence | ratio |",
                      "| --- | --- | --- | --- |"]
    for family in families:
        for seed in range(seeds):
            inst = generate(family, 10, seed)
            opt = run(inst, "exact-dp", 120.0)
            cm = np.asarray(inst.can_meet)
            i, j = np.nonzero(cm)
            keep = j != 0
            i, j = i[keep].astype(np.int64), j[keep].astype(np.int64)
            xy = np.ascontiguousarray(np.asarray(inst.meeting_points)[i, j], dtype=np.float64)
            relaxed = float(gtsp_without_precedence(i, j, xy, inst.n))
            lines.append(f"| {inst.name} | {opt.cost:.5f} | {relaxed:.5f} | "
                         f"{relaxed / opt.cost:.3f} |")
    return "\n".join(lines + [""])


CANDIDATE_BUDGET_S = {20: 20.0, 50: 60.0, 100: 60.0}
#: Seconds per (step x group set x meeting) of one priced-group iteration, measured at
#: n = 50 on the loaded development machine; r is chosen so that an iteration takes about
#: a twentieth of the budget.  Beyond n = 50 one iteration alone exceeds the budget.
PRICED_S_PER_UNIT = 3.6e-6
PRICED_MAX_N = 50


def priced_group_count(n: int, budget_s: float) -> int:
    m = n * (n - 1)
    unit = (n - 1) * m * PRICED_S_PER_UNIT
    r = 1
    while r < n - 1 and unit * 2 ** (r + 1) <= budget_s / 20:
        r += 1
    return r


ROUND3_CANDIDATES = ["threshold-sweep", "wide-sweep", "wide-sweep-no-far-pairs"]


def candidates_report(families: list[str], sizes: list[int], seeds: int,
                      header: list[str], names: list[str] | None = None) -> str:
    """Each candidate alone on the same instances with the same budget (round 2's four,
    or ``names``: round 3's :data:`ROUND3_CANDIDATES`: the sweep of ``exact-bounded``
    (n <= 60), the wide sweep, the wide sweep without its far-pair term)."""
    names = names or ["threshold-sweep", "priced-groups", "groups", "neighbour-tree"]
    lines = header + ["## Candidate relaxations side by side (each alone, same budget)", "",
                      "Cells: bound / best known (time s, detail: sweeps, groups r or "
                      "iterations). `-`: not run at this n (threshold sweep n <= "
                      f"{THRESHOLD_NARROW_MAX_N}: 63-bit set masks and an 8 n^4-byte pair "
                      "table; "
                      f"priced groups n <= {PRICED_MAX_N}: one iteration alone exceeds the "
                      "budget beyond).", "",
                      "| instance | budget (s) | best known | by | " + " | ".join(names) + " |",
                      "| --- | --- | --- | --- | " + " | ".join("---" for _ in names) + " |"]
    for n in sizes:
        for family in families:
            for seed in range(seeds):
                inst = generate(family, n, seed)
                known, how = best_known(inst, n, 2, min(60.0, 5.0 + n / 10.0))
                arrays = MeetingArrays.from_problem(make_problem(inst, "propagation"))
                budget = CANDIDATE_BUDGET_S.get(n, 60.0)
                cells = []
                for name in names:
                    start = time.perf_counter()
                    deadline = start + budget
                    if name == "threshold-sweep":
                        if n > THRESHOLD_NARROW_MAX_N:
                            cells.append("-")
                            continue
                        res = threshold_bound(arrays, inst.positions, lower_bound=0.0,
                                              upper_bound=known, deadline_s=deadline, seed=seed,
                                              wide=False)
                        value, detail = res.bound, f"{res.sweeps} sweeps"
                    elif name.startswith("wide-sweep"):
                        far = 0 if name.endswith("no-far-pairs") else FAR_CLUSTERS
                        res = threshold_bound(arrays, inst.positions, lower_bound=0.0,
                                              upper_bound=known, deadline_s=deadline, seed=seed,
                                              wide=True, far_clusters=far)
                        value, detail = res.bound, f"{res.sweeps} sweeps"
                    elif name == "priced-groups":
                        if n > PRICED_MAX_N:
                            cells.append("-")
                            continue
                        r = priced_group_count(n, budget)
                        res = priced_groups_bound(arrays, inst.positions, groups=r,
                                                  upper_bound=known, max_iterations=1000,
                                                  deadline_s=deadline, seed=seed)
                        value, detail = res.bound, f"r = {r}, {res.iterations} it."
                    elif name == "groups":
                        res = group_bound(arrays, inst.positions, seed=seed,
                                          budget=budget * 1e8, deadline_s=deadline)
                        value, detail = res.bound, f"r = {res.groups}"
                    else:
                        res = neighbour_tree_bound(arrays, upper_bound=known,
                                                   max_iterations=5000, deadline_s=deadline)
                        value, detail = res.bound, f"{res.iterations} it."
                    took = time.perf_counter() - start
                    if value > known * (1 + 1e-9):
                        raise RuntimeError(f"BUG: {name} bound {value!r} above the verified "
                                           f"cost {known!r} on {inst.name}")
                    cells.append(f"{value / known:.3f} ({took:.1f} s, {detail})")
                    print(f"{inst.name} {name}: {cells[-1]}", file=sys.stderr, flush=True)
                lines.append(f"| {inst.name} | {budget:g} | {known:.5f} | {how} | "
                             + " | ".join(cells) + " |")
    return "\n".join(lines + [""])


def triples_probe_report(families: list[str], sizes: list[int], seeds: int, header: list[str],
                         clusters: list[int], shares: list[float], groups: int,
                         sweep_s: float, out: Path | None = None) -> str:
    """One exact sweep of the narrow threshold sweep per (instance, threshold, K) with the
    same group tables (``groups`` x 2 k-means splits, seeds 0 and 1) and the far-triple
    term over the K farthest clusters (0: off; n - 1: the full triple term): the table's
    build time, and the sweep's outcome, live states and time, side by side.  Live states
    are the load-independent measure of what the term prunes.  The table is rewritten to
    ``out`` after every row."""
    lines = header + ["## The far-triple term: one sweep per threshold, same group tables", "",
                      f"Groups: {groups} x 2 splits. K: clusters per point of the far-triple "
                      "term (0: off; n - 1: every triple, the full triple term). Threshold: "
                      "share of the best known value. Sweep limit "
                      f"{sweep_s:g} s; a sweep that runs out reports the bound of its last "
                      "finished layer.", "",
                      "| instance | best known | K | build (s) | threshold | status | bound / "
                      "best known | live states | peak layer states | layers done | sweep (s) "
                      "| load |",
                      "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for n in sizes:
        for family in families:
            for seed in range(seeds):
                inst = generate(family, n, seed)
                known, _ = best_known(inst, n, 2, min(60.0, 5.0 + n / 10.0))
                arrays = MeetingArrays.from_problem(make_problem(inst, "propagation"))
                base = Tables.of(arrays, inst.positions, seed=seed, groups=groups, splits=2)
                for K in clusters:
                    began = time.perf_counter()
                    tab = Tables.of(arrays, inst.positions, seed=seed, groups=groups, splits=2,
                                    far_triples=min(K, n - 1), base=base)
                    built = time.perf_counter() - began
                    for share in shares:
                        began = time.perf_counter()
                        res = sparse_dp(arrays, share * known, deadline=Deadline(sweep_s),
                                        max_bytes=1.5 * 2**30, tables=tab)
                        took = time.perf_counter() - began
                        if res.bound > known * (1 + 1e-9):
                            raise RuntimeError(f"BUG: sweep bound {res.bound!r} above the "
                                               f"verified cost {known!r} on {inst.name}")
                        load = os.getloadavg()[0]
                        lines.append(f"| {inst.name} | {known:.5f} | {min(K, n - 1)} | "
                                     f"{built:.1f} | {share:.3f} | {res.status} | "
                                     f"{res.bound / known:.4f} | {res.states_live} | "
                                     f"{res.peak_layer_states} | {res.layers_done} | "
                                     f"{took:.1f} | {load:.1f} |")
                        print(lines[-1], file=sys.stderr, flush=True)
                        if out is not None:
                            out.write_text("\n".join(lines + [""]), encoding="utf-8")
    return "\n".join(lines + [""])


def free_path(path: Path, replace: bool) -> Path:
    """``path`` itself with ``--replace`` or when unused, else the first unused ``stem-K``."""
    if replace or not (path.exists() or path.with_suffix(".jsonl").exists()):
        return path
    k = 2
    while True:
        cand = path.with_name(f"{path.stem}-{k}{path.suffix}")
        if not (cand.exists() or cand.with_suffix(".jsonl").exists()):
            return cand
        k += 1


def pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def report(rows: list[Row], header: list[str]) -> str:
    names = [r.value for r in Relaxation]
    lines = header + [
        "## Gap of each relaxation to the best known value, and time", "",
        "| instance | best known | by | " + " | ".join(names) + " | reported | time (s) | groups |",
        "| --- | --- | --- | " + " | ".join("---" for _ in names) + " | --- | --- | --- |"]
    for r in rows:
        cells = [f"{pct(r.gap(r.relaxations[x]))} ({r.relaxation_times_s[x]:.1f} s)" for x in names]
        lines.append(f"| {r.instance} | {r.best_known:.5f} | {r.best_known_by} | "
                     + " | ".join(cells) + f" | **{pct(r.gap())}** | "
                     f"{r.bound_time_s:.1f} / {r.time_limit_s:g} | {r.groups} |")
    lines += ["", "## Summary by family and n (mean gap of the reported bound; targets)", "",
              "| family | n | instances | mean gap | worst gap | mean time (s) | gap target "
              "| time target |",
              "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    keys = sorted({(r.family, r.n) for r in rows}, key=lambda k: (k[1], k[0]))
    for family, n in keys:
        sub = [r for r in rows if (r.family, r.n) == (family, n)]
        gaps = [r.gap() for r in sub]
        mean_t = statistics.fmean(r.bound_time_s for r in sub)
        gt = TARGET_GAP.get(n)
        tt = TARGET_TIME_S.get(n)
        gap_ok = gt is not None and max(gaps) <= gt
        time_ok = tt is not None and mean_t <= tt
        gap_txt = "-" if gt is None else f"<= {pct(gt)}: " + ("met" if gap_ok else "NOT met")
        time_txt = "-" if tt is None else f"<= {tt:g} s: " + ("met" if time_ok else "NOT met")
        lines.append(f"| {family} | {n} | {len(sub)} | {pct(statistics.fmean(gaps))} "
                     f"| {pct(max(gaps))} "
                     f"| {mean_t:.1f} | {gap_txt} | {time_txt} |")
    lines.append("")
    return "\n".join(lines)


DEFAULT_OUT = "results/benchmarks/propagation_bounds.md"
NO_PRECEDENCE_OUT = "results/benchmarks/propagation_no_precedence.md"
CANDIDATES_OUT = "results/benchmarks/propagation_bound_candidates.md"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="one seed, 3 s local search, shorter bound limits, n = 20, 50, 100")
    ap.add_argument("--sizes", default=None,
                    help="comma-separated n (default 20,50,100,200,500; quick 20,50,100)")
    ap.add_argument("--families", default=",".join(FAMILIES), help="comma-separated families")
    ap.add_argument("--seeds", type=int, default=None,
                    help="instances per (family, n) (default 3, quick 1)")
    ap.add_argument("--out", default=None,
                    help=f"Markdown output (default {DEFAULT_OUT}, or {NO_PRECEDENCE_OUT})")
    ap.add_argument("--replace", action="store_true", help="overwrite --out if it exists")
    ap.add_argument("--time-limit", type=float, default=None,
                    help="lower-bound's limit in s for every n (default: per n, 60 s at n = 50)")
    ap.add_argument("--no-precedence", action="store_true",
                    help="only the n = 10 comparison with the GTSP without precedence")
    ap.add_argument("--candidates", action="store_true",
                    help="the round-2 candidate relaxations side by side (n = 20, 50, 100)")
    ap.add_argument("--round3", action="store_true",
                    help="with --candidates: round 3's (narrow sweep, wide sweep with and "
                         "without the far-pair term) instead")
    ap.add_argument("--triples-probe", action="store_true",
                    help="instead: one sweep per threshold with and without the far-triple "
                         "term (n = 50)")
    ap.add_argument("--far-triples", default="0,12,20",
                    help="with --triples-probe: comma-separated K (0: off; n - 1: full)")
    ap.add_argument("--shares", default="0.6",
                    help="with --triples-probe: thresholds as shares of the best known value")
    ap.add_argument("--groups", type=int, default=9,
                    help="with --triples-probe: groups per split (two splits)")
    ap.add_argument("--sweep-limit", type=float, default=40.0,
                    help="with --triples-probe: seconds per sweep")
    ap.add_argument("--options", default="{}",
                    help="lower-bound's options as a JSON object (the solver rows)")
    args = ap.parse_args(argv)
    args.options = json.loads(args.options)
    default_sizes = ("50" if args.triples_probe else "20,50,100" if args.quick or args.candidates
                     else ",".join(map(str, SIZES)))
    try:
        args.sizes = [int(x) for x in (args.sizes or default_sizes).split(",")]
    except ValueError:
        ap.error(f"--sizes: expected comma-separated integers, got {args.sizes!r}")
    args.families = [f for f in args.families.split(",") if f]
    for f in args.families:
        if f not in FAMILIES:
            ap.error(f"--families: unknown family {f!r}; choose from {', '.join(FAMILIES)}")
    if args.seeds is None:
        args.seeds = 1 if args.quick or args.candidates or args.triples_probe else 3
    if args.seeds < 1 or any(n < 2 for n in args.sizes):
        ap.error("--seeds must be >= 1 and every size >= 2")
    if args.out is None:
        args.out = (NO_PRECEDENCE_OUT if args.no_precedence
                    else CANDIDATES_OUT if args.candidates else DEFAULT_OUT)
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    out = free_path(Path(args.out), args.replace)
    out.parent.mkdir(parents=True, exist_ok=True)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    command = " ".join(argv if argv is not None else sys.argv[1:])
    header = ["# Propagation lower bounds — benchmark", "",
              (f"Generated {dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M} UTC by "
               f"`benchmarks/bench_propagation_bounds.py {command}` on {platform.node()} "
               f"({os.cpu_count()} cores, load average {load:.1f} at the start, Python "
               f"{platform.python_version()}, numpy {np.__version__}); the machine was shared "
               "with other CPU-heavy work, so times are noisy."), "",
              "Gap = (best known - bound) / best known; every cost is the verifier's.", ""]
    if args.candidates:
        text = candidates_report(args.families, args.sizes, args.seeds, header,
                                 ROUND3_CANDIDATES if args.round3 else None)
        out.write_text(text, encoding="utf-8")
        print(text)
        return 0
    if args.triples_probe:
        text = triples_probe_report(args.families, args.sizes, args.seeds, header,
                                    [int(x) for x in args.far_triples.split(",")],
                                    [float(x) for x in args.shares.split(",")], args.groups,
                                    args.sweep_limit, out)
        out.write_text(text, encoding="utf-8")
        print(text)
        return 0
    if args.no_precedence:
        text = no_precedence_report(args.families, args.seeds, header)
        out.write_text(text, encoding="utf-8")
        print(text)
        return 0
    raw = out.with_suffix(".jsonl")
    raw.write_text("", encoding="utf-8")
    rows: list[Row] = []
    for n in args.sizes:
        for family in args.families:
            for seed in range(args.seeds):
                row = measure(family, n, seed, args.quick, args.time_limit, args.options)
                rows.append(row)
                # Flushed per row, like the report: a crash loses nothing measured.
                with raw.open("a", encoding="utf-8") as fh:
                    fh.write(json.dumps(asdict(row)) + "\n")
                print(f"{row.instance}: gap {pct(row.gap())} in {row.bound_time_s:.1f} s",
                      file=sys.stderr, flush=True)
                out.write_text(report(rows, header), encoding="utf-8")
    print(report(rows, header))
    print(f"written: {out} and {raw}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
