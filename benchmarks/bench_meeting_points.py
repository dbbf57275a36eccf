"""Benchmark of the vectorised all-pairs meeting points (issue 2).

Target: all ~2 million meeting points of n = 2000 agents "in well under a second".

For each n the script times :func:`orderbench.geometry.all_meeting_points` (median of
``--repeats`` runs after one warm-up run) on a ``uniform`` and a ``near-parallel``
instance, and for comparison the textbook one-line numpy formula
``(z_j - z_i) / (exp(i theta_i) - exp(i theta_j))``, which is faster but loses digits on
near-parallel pairs: the last column is the largest relative difference between the two
(orderbench's formula is checked against 60-digit arithmetic in tests/test_geometry.py, so
this difference is the textbook formula's error).

Run: ``.venv/bin/python benchmarks/bench_meeting_points.py`` (prints the table and writes it to a new file in results/benchmarks/runs/;
``--replace`` regenerates the shipped results/benchmarks/meeting_points.md).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

from orderbench.generate import generate
from orderbench.geometry import all_meeting_points
from _output import add_output_arguments, output_paths, write_table

TARGET_N = 2000
TARGET_S = 1.0


def textbook_meeting_points(positions: np.ndarray, orientations: np.ndarray) -> np.ndarray:
    """The direct complex formula, for comparison only (cancels for close orientations)."""
    z = positions[:, 0] + 1j * positions[:, 1]
    e = np.exp(1j * orientations)
    with np.errstate(divide="ignore", invalid="ignore"):
        return (z[None, :] - z[:, None]) / (e[:, None] - e[None, :])


def median_time(fn, repeats: int) -> float:
    fn()  # warm-up: page faults of the first large allocation, lazy imports
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def max_relative_difference(points: np.ndarray, can_meet: np.ndarray, other: np.ndarray) -> float:
    ours = points[..., 0] + 1j * points[..., 1]
    mask = can_meet & (np.abs(ours) > 0)
    return float(np.max(np.abs(other[mask] - ours[mask]) / np.abs(ours[mask])))


def run(sizes: list[int], repeats: int) -> str:
    rows = []
    for n in sizes:
        for family in ("uniform", "near-parallel"):
            inst = generate(family, n, 0)
            x, th = inst.positions, inst.orientations
            t_ours = median_time(lambda x=x, th=th: all_meeting_points(x, th), repeats)
            t_text = median_time(lambda x=x, th=th: textbook_meeting_points(x, th), repeats)
            points, can_meet = all_meeting_points(x, th)
            diff = max_relative_difference(points, can_meet, textbook_meeting_points(x, th))
            rows.append((n, family, n * (n - 1) // 2, t_ours, t_text, diff))
            print(f"n = {n:5d} {family:<14} {t_ours:.4f} s (textbook {t_text:.4f} s)", flush=True)
    target = [r for r in rows if r[0] == TARGET_N]
    worst = max((r[3] for r in target), default=None)
    command = ("Command: `.venv/bin/python benchmarks/bench_meeting_points.py` "
               f"(median of {repeats} runs after a warm-up).")
    machine = (f"Machine: {platform.machine()}, {os.cpu_count()} cores, "
               f"Python {platform.python_version()}, numpy {np.__version__}; shared with other "
               "CPU-heavy work, so timings are noisy.")
    header = ("| n | family | pairs | all_meeting_points (s) | textbook formula (s) | "
              "textbook max rel. error |")
    lines = ["# All-pairs meeting points", "", command, machine, "", header,
             "|---:|---|---:|---:|---:|---:|"]
    for n, family, pairs, t_ours, t_text, diff in rows:
        lines.append(f"| {n} | {family} | {pairs:,} | {t_ours:.4f} | {t_text:.4f} | {diff:.1e} |")
    lines.append("")
    if worst is not None:
        verdict = "met" if worst < TARGET_S else "missed"
        lines.append(f"Target: n = {TARGET_N} in well under {TARGET_S:.0f} s: **{verdict}** "
                     f"(slowest family {worst:.3f} s, {TARGET_S / worst:.0f}x margin).")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 500, 1000, 2000, 4000])
    parser.add_argument("--repeats", type=int, default=5)
    add_output_arguments(parser, "meeting_points.md")
    args = parser.parse_args()
    table = run(args.sizes, args.repeats)
    write_table(output_paths(args), table)
    print(table)


if __name__ == "__main__":
    main()
