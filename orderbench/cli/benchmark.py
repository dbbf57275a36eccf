"""Benchmark commands: ``run``, ``report``, ``plot``, ``export``, ``plot-solution``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from orderbench.errors import OrderbenchError, ParameterError

#: The ``orderbench run`` flag behind each library parameter its errors may name.
RUN_FLAGS: dict[str, str] = {
    "patterns": "--instances", "items": "--option", "options": "--option",
    "time_limit_s": "--time-limit", "seeds": "--seeds", "workers": "--workers",
    "executor": "--executor", "scheduler": "--scheduler", "address": "--scheduler",
    "schedule_seed": "--schedule-seed", "grace_s": "--grace",
}

if TYPE_CHECKING:  # the report package is imported by the commands that use it
    from orderbench.report.analysis import Analysis


def register(sub: argparse._SubParsersAction) -> None:
    """Add the benchmark sub-commands to the ``orderbench`` parser."""
    from orderbench.harness.run import DEFAULT_RESULTS_DIR, DEFAULT_TIME_LIMIT_S

    p = sub.add_parser(
        "run", help="run the benchmark matrix and write the report",
        description="Run instances x (problem, solver, options) x seeds, each job in an isolated "
                    "worker process, store every result in RESULTS/orderbench.sqlite as it "
                    "finishes, then write the report. With no arguments: instances/quick, both "
                    "problems, every registered solver that applies.")
    p.add_argument("--instances", nargs="+", default=[], metavar="PATH_OR_GLOB",
                   help="instance files, directories or glob patterns (default instances/quick)")
    p.add_argument("--problem", action="append", default=[], dest="problems",
                   choices=("no-propagation", "propagation"), help="problem (may repeat; default both)")
    p.add_argument("--solvers", default=None, metavar="A,B,C",
                   help="comma-separated solver names or path/to/file.py:Class (default: all)")
    p.add_argument("--option", action="append", default=[], metavar="SOLVER:KEY=VALUE",
                   help="a solver option (JSON value), may repeat")
    p.add_argument("--time-limit", type=float, default=DEFAULT_TIME_LIMIT_S, metavar="S",
                   dest="time_limit_s", help=f"per-job time limit (default {DEFAULT_TIME_LIMIT_S:g} s)")
    p.add_argument("--seeds", type=int, default=1, metavar="K",
                   help="seeds 0..K-1 for non-deterministic solvers (default 1)")
    p.add_argument("--workers", type=int, default=None, metavar="W",
                   help="parallel jobs (default: number of CPUs)")
    p.add_argument("--executor", choices=("local", "dask"), default="local")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="Dask scheduler address (with --executor dask)")
    p.add_argument("--results", default=DEFAULT_RESULTS_DIR, metavar="DIR", dest="results_dir",
                   help=f"results directory (default {DEFAULT_RESULTS_DIR}/)")
    p.add_argument("--resume", action="store_true",
                   help="skip jobs already stored (otherwise they are re-run and replaced)")
    p.add_argument("--retry-errors", action="store_true", dest="retry_errors",
                   help="with --resume: run again the stored jobs of status error")
    p.add_argument("--schedule-seed", type=int, default=None, metavar="SEED",
                   help="seed of the shuffled job order (default: drawn and recorded)")
    p.add_argument("--threads", type=int, default=1,
                   help="threads per job (OMP/OPENBLAS/MKL/NUMBA_NUM_THREADS; default 1)")
    p.add_argument("--memory-limit", type=int, default=4096, metavar="MB", dest="memory_limit_mb",
                   help="address-space cap per worker in MiB, 0 for none (default 4096)")
    p.add_argument("--grace", type=float, default=None, metavar="S", dest="grace_s",
                   help="seconds past the time limit before a job is killed (default 2 + 10%%)")
    p.add_argument("--no-warmup", action="store_true",
                   help="do not warm each solver up once per worker before its timed jobs")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-report", action="store_true", help="do not write the report at the end")
    p.set_defaults(func=cmd_run)

    r = sub.add_parser("report", help="summarise a results store",
                       description="Tables per solver and problem and per instance size, written "
                                   "to RESULTS/report.{md,tex} or report_*.csv and printed.")
    r.add_argument("--results", default=DEFAULT_RESULTS_DIR, metavar="DIR", dest="results_dir")
    r.add_argument("--format", choices=("md", "latex", "csv"), default="md", dest="fmt")
    r.set_defaults(func=cmd_report)

    q = sub.add_parser("plot", help="performance profiles, gap and runtime vs n",
                       description="Write the figures of a results store to RESULTS/plots/.")
    q.add_argument("--results", default=DEFAULT_RESULTS_DIR, metavar="DIR", dest="results_dir")
    q.add_argument("--out", default=None, metavar="DIR", help="output directory (default RESULTS/plots)")
    q.add_argument("--format", choices=("png", "pdf", "svg"), default="png", dest="fmt")
    q.set_defaults(func=cmd_plot)

    e = sub.add_parser("export", help="write every stored job as CSV and Parquet",
                       description="RESULTS/jobs.{csv,parquet} and references.{csv,parquet}.")
    e.add_argument("--results", default=DEFAULT_RESULTS_DIR, metavar="DIR", dest="results_dir")
    e.add_argument("--out", default=None, metavar="DIR", help="output directory (default RESULTS)")
    e.add_argument("--format", choices=("csv", "parquet", "both"), default="both", dest="fmt")
    e.set_defaults(func=cmd_export)

    s = sub.add_parser("plot-solution", help="draw a solution: input polyline and agent paths",
                       description="Left: the input u(t), a polyline through the meeting points "
                                   "u_ij. Right: every agent's path in the workspace with the "
                                   "meetings marked (as in the paper's Figs. 3-4).")
    s.add_argument("instance", help="instance file (SPEC 4)")
    s.add_argument("result", help="solve-result JSON (SPEC 5) or a bare list of meetings")
    s.add_argument("--problem", choices=("no-propagation", "propagation"), default=None,
                   help="problem (default: the result file's 'problem')")
    s.add_argument("-o", "--out", default=None, metavar="FILE",
                   help="output image: .png, .svg or .pdf (default RESULT.png)")
    s.set_defaults(func=cmd_plot_solution)


def _solver_list(text: str | None) -> list[str] | None:
    if text is None:
        return None
    items = [s.strip() for s in text.split(",") if s.strip()]
    if not items:
        raise OrderbenchError("--solvers: no solver named")
    return items


def cmd_run(args: argparse.Namespace) -> int:
    """``orderbench run``: the run, then the report and one summary line.

    The library names its parameters in its errors; the user reads the flags they typed.
    """
    try:
        return _run(args)
    except ParameterError as exc:
        raise OrderbenchError(exc.phrased(RUN_FLAGS.get(exc.parameter, exc.parameter))) from None


def _run(args: argparse.Namespace) -> int:
    import math
    import os

    from orderbench.harness.jobs import parse_solver_options
    from orderbench.harness.local import WorkerSettings
    from orderbench.harness.run import RunConfig, run_benchmark

    from orderbench.cli import arguments as arg

    if args.threads < 1:
        raise OrderbenchError(f"--threads must be at least 1, got {args.threads}")
    if args.memory_limit_mb < 0:
        raise OrderbenchError(f"--memory-limit must be >= 0, got {args.memory_limit_mb}")
    # NaN would give the watchdog a deadline it never reaches (no kill, a busy loop).
    if args.grace_s is not None and not (math.isfinite(args.grace_s) and args.grace_s >= 0):
        raise OrderbenchError(f"--grace must be a number of seconds >= 0, got {args.grace_s}")
    arg.check_seconds(args.grace_s, "--grace", allow_zero=True)
    arg.check_int(args.schedule_seed, "--schedule-seed", minimum=0, maximum=arg.MAX_SEED)
    arg.check_int(args.threads, "--threads", minimum=1, maximum=1024)
    arg.check_int(args.memory_limit_mb, "--memory-limit", minimum=0, maximum=2**40)
    arg.check_patterns(args.instances, "--instances")
    if args.retry_errors and not args.resume:
        raise OrderbenchError("--retry-errors needs --resume (without it every job runs again)")
    settings = WorkerSettings(threads=args.threads, memory_limit_mb=args.memory_limit_mb or None,
                              grace_s=args.grace_s, warmup=not args.no_warmup)
    config = RunConfig(
        instances=args.instances, problems=args.problems, solvers=_solver_list(args.solvers),
        options=parse_solver_options(args.option), time_limit_s=args.time_limit_s,
        seeds=args.seeds,
        workers=args.workers if args.workers is not None else os.cpu_count() or 1, executor=args.executor,
        scheduler=args.scheduler, results_dir=args.results_dir, resume=args.resume,
        retry_errors=args.retry_errors,
        schedule_seed=args.schedule_seed, settings=settings, progress=not args.no_progress,
    )
    summary = run_benchmark(config, command_line=["orderbench", *sys.argv[1:]])
    status = 0
    if not args.no_report:
        status = _report(args.results_dir, "md")
    print(summary.line())
    return status


def _analyse_store(results_dir: str) -> Analysis:
    """Load the store of ``results_dir`` and analyse it: the one step report, export and
    plot share (a missing store is a one-line error from the loader)."""
    from orderbench.report import analyse, load_results

    return analyse(load_results(results_dir))


def _report(results_dir: str, fmt: str) -> int:
    from orderbench.report import build_report, render, write_report

    report = build_report(_analyse_store(results_dir))
    paths = write_report(report, results_dir, fmt)
    print(render(report, fmt))
    print(f"report written to {', '.join(str(p) for p in paths)}")
    if report.has_bugs:
        analysis = report.analysis
        print(f"orderbench: BUG: {len(analysis.bound_violations)} verified cost(s) and "
              f"{len(analysis.reference_conflicts)} reference value(s) below a proven bound; see "
              "the report's first section", file=sys.stderr)
        return 3
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    """``orderbench report``."""
    return _report(args.results_dir, args.fmt)


def cmd_export(args: argparse.Namespace) -> int:
    """``orderbench export``: prints the files written."""
    from orderbench.report.export import EXPORT_FORMATS, export_analysis

    formats = EXPORT_FORMATS if args.fmt == "both" else (args.fmt,)
    out = args.out if args.out is not None else args.results_dir
    for path in export_analysis(_analyse_store(args.results_dir), out, formats):
        print(path)
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    """``orderbench plot``: prints the files written."""
    from orderbench.plots.benchmark_figures import write_benchmark_figures

    out = Path(args.out) if args.out else Path(args.results_dir) / "plots"
    for path in write_benchmark_figures(_analyse_store(args.results_dir), out, fmt=args.fmt):
        print(path)
    return 0


def cmd_plot_solution(args: argparse.Namespace) -> int:
    """``orderbench plot-solution``: prints the image written."""
    from orderbench.cli.figures import figure_path
    from orderbench.plots.solution import save_solution_figure

    out = figure_path(args.out) if args.out else Path(args.result).with_suffix(".png")
    path = save_solution_figure(args.instance, args.result, out, problem=args.problem)
    print(path)
    return 0
