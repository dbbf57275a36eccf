"""The exact frontier for propagation: how large an n ``exact-bounded`` proves, per family.

For each family and n (ascending) on seeded instances it runs ``exact-bounded`` with a
time limit and records the status, the time, the cost, the proven bound and the DP's
counters (live, pruned and dominated states, peak RSS).  Where ``exact-dp`` can run
(n <= 20) it is run too and the two optima must agree (a disagreement stops the run as a
bug).  The table ends with the largest n proven within the limit per family (every seed
proven), the issue's exact-frontier measure (targets: uniform n = 24 within 60 s, n = 30
within 10 min, at most 4 GiB).

Usage::

    .venv/bin/python benchmarks/bench_exact_frontier.py [--sizes 20,22,24,26]
        [--families uniform,clustered,near-parallel] [--seeds 1] [--first-seed 0]
        [--time-limit 60] [--keep-going] [--options JSON] [--out PATH] [--replace]

``--first-seed 1 --seeds 2`` runs seeds 1 and 2 (the standard instances ``uniform-n30-s1``
and ``-s2`` are ``generate("uniform", 30, seed)``); ``--options`` passes solver options
(e.g. ``'{"splits": 3}'``).

A family's ascent stops after an n none of whose seeds was proven (``--keep-going``
tries the larger ones anyway).

Writes a Markdown table and a JSONL file of raw rows (same stem) under
``results/benchmarks/runs/`` (``--replace``: ``results/benchmarks/exact_frontier.md``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _output import (RunLog, add_output_arguments, machine_facts,  # noqa: E402
                     output_paths, write_table)

from orderbench.generate import generate  # noqa: E402
from orderbench.solve import solve  # noqa: E402
from orderbench.solver_api import warm_up_once  # noqa: E402
from orderbench.solvers.propagation.exact_bounded import PropagationExactBounded  # noqa: E402

FAMILIES = ("uniform", "clustered", "near-parallel")
SIZES = (20, 22, 24, 26)
EXACT_DP_MAX_N = 20
REL = 1e-9


@dataclass(frozen=True)
class Run:
    """One ``exact-bounded`` solve (and exact-dp's optimum where it can run)."""

    family: str
    n: int
    seed: int
    time_limit_s: float
    status: str
    runtime_s: float
    cost: float | None
    bound: float | None
    upper_bound_local_search: float | None
    states_live: int | None
    states_pruned: int | None
    states_dominated: int | None
    dp_mib: float | None
    peak_rss_mib: float | None
    exact_dp_cost: float | None
    load_average: float
    #: Group completion tables: groups x k-means splits (e.g. "15x2").
    completion: str = ""
    #: Exact sweeps run (the threshold schedule's; the last found the optimum or stopped).
    sweeps: int | None = None


class FrontierLog(RunLog):
    def show(self, run: Run) -> None:
        print(f"{run.family:13s} n={run.n:3d} s={run.seed} {run.status:8s} "
              f"{run.runtime_s:7.1f} s cost={run.cost} bound={run.bound} "
              f"live={run.states_live} load={run.load_average:.1f}", file=sys.stderr, flush=True)


def _one(family: str, n: int, seed: int, limit_s: float,
         solver_options: dict[str, object] | None = None) -> Run:
    import os

    inst = generate(family, n, seed=seed)
    start = time.perf_counter()
    rec = solve(inst, "propagation", "exact-bounded", time_limit_s=limit_s, seed=0,
                options=solver_options or {})
    took = time.perf_counter() - start
    if rec.status in ("invalid", "error"):
        raise SystemExit(f"exact-bounded gave {rec.status} on {family} n={n} seed={seed}: "
                         f"{rec.message}")
    dp_cost = None
    if n <= EXACT_DP_MAX_N:
        dp = solve(inst, "propagation", "exact-dp", time_limit_s=max(limit_s, 120.0), seed=0)
        if dp.status == "optimal":
            dp_cost = dp.cost
            if rec.status == "optimal" and not math.isclose(rec.cost, dp.cost, rel_tol=REL):
                raise SystemExit(f"BUG: exact-bounded {rec.cost} != exact-dp {dp.cost} "
                                 f"on {family} n={n} seed={seed}")
    if rec.bound is not None and rec.cost is not None and rec.bound > rec.cost * (1 + REL):
        raise SystemExit(f"BUG: bound {rec.bound} above cost {rec.cost} on {family} n={n}")
    st = rec.stats or {}
    rss = st.get("peak_rss_bytes")
    return Run(family, n, seed, limit_s, rec.status, took, rec.cost, rec.bound,
               st.get("upper_bound_local_search"), st.get("states_live"), st.get("states_pruned"),
               st.get("states_dominated"),
               None if st.get("held_bytes") is None else st["held_bytes"] / 2**20,
               None if rss is None else rss / 2**20, dp_cost,
               os.getloadavg()[0],
               f"{st.get('completion_groups', 0)}x{st.get('completion_splits', 1)}",
               st.get("sweeps"))


def _table(runs: list[Run], meta: dict[str, object], command: str) -> str:
    lines = ["# Exact frontier of propagation (`exact-bounded`)", "",
             f"Command: `{command}`", "",
             f"Machine: {meta['platform']}, {meta['cpus']} cores, load average at start "
             f"{meta['load_average_at_start']}; {meta['date_utc']} UTC.", "",
             "| family | n | seed | limit (s) | status | time (s) | cost | bound | gap | "
             "local-search UB | groups | sweeps | live states | pruned | DP MiB | exact-dp | "
             "load |",
             "|" + " --- |" * 17]
    for r in runs:
        gap = "" if r.cost is None or r.bound is None else f"{(r.cost - r.bound) / r.cost:.2%}"
        ls_gap = ("" if r.upper_bound_local_search is None or r.cost is None
                  else f"+{(r.upper_bound_local_search - r.cost) / r.cost:.1%}")
        lines.append(
            f"| {r.family} | {r.n} | {r.seed} | {r.time_limit_s:g} | {r.status} | "
            f"{r.runtime_s:.1f} | {r.cost:.6g} | {r.bound:.6g} | {gap} | {ls_gap} | "
            f"{r.completion} | {'' if r.sweeps is None else r.sweeps} | "
            f"{r.states_live} | {r.states_pruned} | "
            f"{'' if r.dp_mib is None else f'{r.dp_mib:.0f}'} | "
            f"{'' if r.exact_dp_cost is None else f'{r.exact_dp_cost:.6g}'} | "
            f"{r.load_average:.1f} |")
    lines += ["", "Groups: the group completion tables (groups x k-means splits). Sweeps: the "
              "exact sweeps of the threshold schedule (live states and pruned: the last "
              "one's). DP MiB: the live states of every layer plus the distance tables (all kept "
              "for the "
              "backtrack); the process's peak RSS is in the JSONL rows (it includes exact-dp's "
              "dense table where exact-dp ran). Gap: (cost - bound) / cost. local-search UB: how "
              "far the local-search start was above the final cost.", "",
              "Largest n with every seed proven optimal within the limit:", "",
              "| family | largest n proven |", "| --- | --- |"]
    for fam in dict.fromkeys(r.family for r in runs):
        proven = [r.n for r in runs if r.family == fam]
        ok = [n for n in sorted(set(proven))
              if all(r.status == "optimal" for r in runs if r.family == fam and r.n == n)]
        lines.append(f"| {fam} | {max(ok) if ok else '-'} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", default=",".join(map(str, SIZES)))
    parser.add_argument("--families", default=",".join(FAMILIES))
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--options", default="{}", help="solver options as a JSON object")
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--keep-going", action="store_true",
                        help="try larger n of a family even after an n none of whose seeds "
                             "was proven")
    add_output_arguments(parser, "exact_frontier.md")
    args = parser.parse_args(argv)
    paths = output_paths(args)
    meta = machine_facts("numba")
    log = FrontierLog(paths.sibling(".jsonl"), meta)
    sizes = [int(s) for s in args.sizes.split(",")]
    # Compile (or load) the kernels first: on an empty numba cache the first run paid for
    # the compilation (clustered n = 26 seed 0: 64.8 s against a 60 s limit).
    warm_up_once(PropagationExactBounded)
    for family in args.families.split(","):
        for n in sizes:
            seeds = range(args.first_seed, args.first_seed + args.seeds)
            runs = [log.add(_one(family, n, seed, args.time_limit, json.loads(args.options)))
                    for seed in seeds]
            if not args.keep_going and not any(r.status == "optimal" for r in runs):
                break  # larger n would only time out too
    command = ".venv/bin/python benchmarks/bench_exact_frontier.py " + " ".join(
        a for a in (argv if argv is not None else sys.argv[1:]))
    text = _table(log.runs, meta, command.strip())
    write_table(paths, text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
