"""Benchmark of the gathering SOCP (issue 7).

Target: n = 10,000 agents "in a few seconds".

For each n and seed the script solves one ``uniform`` instance with both methods of
:func:`orderbench.systems.gathering.gather` after a warm-up solve (cvxpy's first call
imports and caches a lot):

- ``socp``: cvxpy + Clarabel.  Building the cvxpy model (one vectorised SOC constraint)
  and compiling it to Clarabel's conic form is timed on its own as well
  (``build+compile s``), so a regression to a Python loop of n constraints would show up
  there;
- ``cutting-plane``: Welzl's circle + Kelley cuts with a certified gap (the independent
  method the tests compare against).

Columns: median wall-clock seconds over the seeds (whole ``gather`` call: r0, model,
solve, exact radius at the returned input), iterations, mean r / r0, and the largest
relative difference in r between the two methods.

Run: ``.venv/bin/python benchmarks/bench_gathering.py`` (prints the table and writes it to a new file in results/benchmarks/runs/;
``--replace`` regenerates the shipped results/benchmarks/gathering.md).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import clarabel
import cvxpy
import numpy as np

from orderbench.generate import generate
from orderbench.systems.enclosing_circle import smallest_enclosing_circle
from orderbench.systems.gathering import build_socp, gather
from _output import add_output_arguments, output_paths, write_table

TARGET_N = 10_000
TARGET_S = 5.0  # "a few seconds"


def _time_build(instance) -> float:
    """Seconds to build the cvxpy model and compile it to Clarabel's conic form."""
    c0 = smallest_enclosing_circle(instance.positions)
    x = (instance.positions - c0.centre) / c0.radius
    start = time.perf_counter()
    problem, _ = build_socp(x, instance.orientations)
    problem.get_problem_data(cvxpy.CLARABEL)
    return time.perf_counter() - start


def run(sizes: list[int], seeds: int) -> str:
    gather(generate("uniform", 50, 999), "socp")  # warm-up: imports, cvxpy caches
    gather(generate("uniform", 50, 999), "cutting-plane")
    rows = []
    for n in sizes:
        times: dict[str, list[float]] = {"socp": [], "cutting-plane": []}
        iters: dict[str, list[int]] = {"socp": [], "cutting-plane": []}
        ratios, diffs, builds = [], [], []
        for seed in range(seeds):
            inst = generate("uniform", n, seed)
            builds.append(_time_build(inst))
            res = {}
            for method in ("socp", "cutting-plane"):
                start = time.perf_counter()
                res[method] = gather(inst, method)
                times[method].append(time.perf_counter() - start)
                iters[method].append(res[method].iterations)
            ratios.append(res["socp"].ratio)
            r_a, r_b = res["socp"].radius, res["cutting-plane"].radius
            diffs.append(abs(r_a - r_b) / r_b)
        rows.append((n, statistics.median(builds), statistics.median(times["socp"]),
                     statistics.median(iters["socp"]), statistics.median(times["cutting-plane"]),
                     statistics.median(iters["cutting-plane"]), float(np.mean(ratios)),
                     max(diffs)))
        print(f"n = {n}: done", flush=True)
    lines = [
        "# Gathering SOCP benchmark",
        "",
        (f"Command: `.venv/bin/python benchmarks/bench_gathering.py --sizes "
        f"{' '.join(map(str, sizes))} --seeds {seeds}`"),
        "",
        (f"Machine: {platform.machine()}, {os.cpu_count()} cores, {platform.system()} "
        f"{platform.release()}, Python {platform.python_version()}, cvxpy {cvxpy.__version__}, "
        f"clarabel {clarabel.__version__}. Shared with other CPU-heavy jobs while it ran, so "
        "times are noisy (upper estimates)."),
        "",
        ("Instances: `uniform` family, seeds 0.."
        f"{seeds - 1}; times are medians over the seeds of the whole `gather()` call."),
        "",
        ("| n | cvxpy build+compile s | socp s | socp iters | cutting-plane s | cuts | mean r/r0 | "
        "max rel. diff in r |"),
        "|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for n, build, ts, its, tc, itc, ratio, diff in rows:
        lines.append(f"| {n} | {build:.3f} | {ts:.3f} | {its:.0f} | {tc:.3f} | {itc:.0f} | "
                     f"{ratio:.4f} | {diff:.1e} |")
    target = [r for r in rows if r[0] == TARGET_N]
    if target:
        t = target[0][2]
        verdict = "met" if t <= TARGET_S else "missed"
        lines += ["", (f"Target n = {TARGET_N:,} in a few seconds (<= {TARGET_S:g} s): "
                  f"{verdict} (socp {t:.2f} s, cutting-plane {target[0][4]:.2f} s).")]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 10_000, 30_000])
    parser.add_argument("--seeds", type=int, default=3)
    add_output_arguments(parser, "gathering.md")
    args = parser.parse_args()
    text = run(args.sizes, args.seeds)
    write_table(output_paths(args), text)
    print(text)


if __name__ == "__main__":
    main()
