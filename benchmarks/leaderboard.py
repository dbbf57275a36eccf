"""The leaderboard: every built-in solver on a suite of the library, under its protocol.

Runs ``orderbench run`` once per size tier of the suite (each tier with its time limit; the
store is resumable, so an interrupted run continues where it stopped), calibrates the
machine (``orderbench calibrate``), and writes per problem and tier the table of
:mod:`orderbench.report.leaderboard` plus the performance-profile figures (cost and
runtime) of each problem.

By default it writes a new folder ``results/benchmarks/runs/leaderboard-TIMESTAMP/``;
``--replace`` regenerates the committed ``results/leaderboard/``.

    .venv/bin/python benchmarks/leaderboard.py --suite standard --replace    # hours
    .venv/bin/python benchmarks/leaderboard.py --suite main                  # minutes
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import pandas as pd
from _output import RESULTS_DIR

from orderbench import calibration, library
from orderbench.harness.run import RunConfig, run_benchmark
from orderbench.instance_io import atomic_write_text
from orderbench.plots.profiles import plot_performance_profile
from orderbench.report import analyse, load_results
from orderbench.report.leaderboard import leaderboard, render_leaderboard
from orderbench.report.profiles import performance_profile
from orderbench.report.selection import Selection, select

COMMITTED = RESULTS_DIR.parent / "leaderboard"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="standard", choices=sorted(library.SUITES))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=None, help="output folder")
    parser.add_argument("--replace", action="store_true", help=f"regenerate {COMMITTED}")
    args = parser.parse_args(argv)
    if args.out is not None and args.replace:
        sys.exit("error: give --out or --replace, not both")
    out = args.out or (COMMITTED if args.replace else RESULTS_DIR / "runs" /
                       f"leaderboard-{time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())}")
    suite = library.get_suite(args.suite)
    store_dir = out / "store"
    started = time.time()
    for tier, paths in suite.tier_files():
        files = [str(p) for p in paths]
        print(f"tier {tier.name}: {len(files)} instances, {tier.time_limit_s:g} s per job",
              file=sys.stderr, flush=True)
        run_benchmark(RunConfig(instances=files, time_limit_s=tier.time_limit_s,
                                seeds=suite.solver_seeds, workers=args.workers,
                                results_dir=str(store_dir), resume=True, progress=True))
    cal = calibration.calibrate()
    # Only the suite's instances: a resumed store may hold jobs of instances a redefined
    # suite no longer has, and they must not enter its tables.
    suite_only = Selection(instances=tuple(row.name for row in suite.rows()))
    analysis = analyse(select(load_results(store_dir), suite_only))
    # The runs' own wall time (a resumed leaderboard only adds what was missing).
    runs = analysis.runs
    wall_s = float((runs["finished_at"] - runs["started_at"]).sum()) if len(runs) else \
        time.time() - started
    tables = leaderboard(analysis, suite, cal.speed_factor)
    scope = ("" if suite.name == "standard" else
             f" This is the short `{suite.name}` protocol; the full leaderboard is "
             "`--suite standard` (every size tier of the library, hours).")
    header = [f"# Leaderboard: suite `{suite.name}`", "",
              f"{suite.description}{scope}", "",
              f"Machine: {cal.machine}; speed factor {cal.speed_factor:.3f} "
              f"(`orderbench calibrate`: normalised = raw x factor). The runs took {wall_s / 60:.1f} "
              f"min with {args.workers} workers (the store is in `store/`, not committed). Regenerate: `.venv/bin/python benchmarks/leaderboard.py "
              f"--suite {suite.name}{' --replace' if args.replace else ''}` (it resumes from `store/` "
              f"when present). The speed factor is measured when the tables are written; "
              f"`machine.json` holds it."]
    atomic_write_text(out / "README.md", render_leaderboard(tables, suite, header))
    frames = [t.table.assign(problem=t.problem, tier=t.tier.name, time_limit_s=t.tier.time_limit_s)
              for t in tables]
    if frames:
        atomic_write_text(out / "leaderboard.csv", pd.concat(frames).to_csv(index=False))
    atomic_write_text(out / "machine.json", json.dumps(cal.to_dict(), indent=1) + "\n")
    _figures(analysis, out)
    print(f"leaderboard written to {out}", file=sys.stderr)
    return 0


def _figures(analysis, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    jobs = analysis.jobs
    for problem in sorted(jobs["problem"].unique()):
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        for ax, measure in zip(axes, ("cost", "runtime")):
            profile = performance_profile(jobs[jobs["problem"] == problem], measure)
            solvers = sorted(jobs.loc[jobs["problem"] == problem, "solver"].unique())
            plot_performance_profile(profile, ax=ax, measure=measure, solvers=solvers,
                                     title=f"{problem}: {measure} profile")
        fig.tight_layout()
        tmp = out / f".profile-{problem}.svg.tmp"
        # No date in the file: a regenerated leaderboard with the same numbers is the same
        # bytes, so its diff shows only what changed.
        with matplotlib.rc_context({"svg.hashsalt": "orderbench"}):  # and no random ids
            fig.savefig(tmp, format="svg", metadata={"Date": None})
        plt.close(fig)
        tmp.replace(out / f"profile-{problem}.svg")


if __name__ == "__main__":
    sys.exit(main())
