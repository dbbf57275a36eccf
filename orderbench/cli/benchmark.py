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
    from orderbench.report.load import ResultsData
    from orderbench.report.selection import Selection


def register(sub: argparse._SubParsersAction) -> None:
    """Add the benchmark sub-commands to the ``orderbench`` parser."""
    from orderbench.cli.conventions import add_output_argument, add_problem_argument
    from orderbench.harness.run import DEFAULT_RESULTS_DIR, DEFAULT_TIME_LIMIT_S

    p = sub.add_parser(
        "run", help="run the benchmark matrix and write the report",
        description="Run instances x (problem, solver, options) x seeds, each job in an isolated "
                    "worker process, store every result in RESULTS/orderbench.sqlite as it "
                    "finishes, then write the report. With no arguments: instances/quick, both "
                    "problems, every registered solver that applies.")
    p.add_argument("--suite", default=None, metavar="NAME",
                   help="run a suite of the instance library (orderbench instances lists them) "
                        "under its protocol: each size tier with its own time limit; results "
                        "go to results/NAME unless --results is given")
    p.add_argument("--instances", nargs="+", default=[], metavar="PATH_OR_GLOB",
                   help="instance files, directories or glob patterns (default instances/quick)")
    add_problem_argument(p, action="append", default=[], dest="problems",
                         help="no-propagation (A) or propagation (B); may repeat (default both)")
    p.add_argument("--solver", action="append", default=[], dest="solvers", metavar="NAME",
                   help="solver name or path/to/file.py:Class, may repeat or be a comma list "
                        "(default: every registered solver)")
    p.add_argument("--solvers", action="append", dest="solvers", help=argparse.SUPPRESS)
    p.add_argument("--option", action="append", default=[], metavar="SOLVER:KEY=VALUE",
                   help="a solver option, read as the option's type (orderbench solvers NAME "
                        "lists them), may repeat")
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
                   help=f"results directory (default {DEFAULT_RESULTS_DIR}/); one per instance "
                        "set keeps their reports apart")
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
    p.add_argument("--no-stop-at-bound", action="store_true",
                   help="let heuristics run to their limit even when their incumbent reaches the "
                        "instance's certified lower bound (by default they stop there: no cost "
                        "changes, only the time after the optimum; docs/spec.md §10.3)")
    p.add_argument("--stop-at-target", type=float, default=None, metavar="PCT",
                   help="time-to-target runs: stop a heuristic as soon as it is within PCT %% of "
                        "the instance's reference value")
    p.add_argument("--stop-no-improvement", type=float, default=None, metavar="S",
                   help="stop a heuristic after S seconds without a new incumbent")
    p.add_argument("--stop-no-improvement-iterations", type=int, default=None, metavar="K",
                   help="stop a heuristic after K iterations (kicks, restarts) without a new incumbent")
    p.add_argument("--no-report", action="store_true", help="do not write the report at the end")
    p.set_defaults(func=cmd_run)

    r = sub.add_parser("report", help="summarise a results store (or a selection of it)",
                       description="Tables per instance, per instance size and per solver and "
                                   "problem (the summary, last), written to RESULTS/report.{md,"
                                   "tex,html} or report_*.csv and printed. The selection "
                                   "options keep part of the store; references, wins and "
                                   "profiles are computed over that part.")
    _add_store_arguments(r, DEFAULT_RESULTS_DIR)
    r.add_argument("--format", choices=("md", "latex", "csv", "html"), default="md", dest="fmt",
                   help="md (default), latex, csv, or html: one self-contained page with the "
                        "tables and the figures")
    r.add_argument("--baseline", default=None, metavar="DIR",
                   help="compare with the results store in DIR: per instance better / worse / "
                        "tie and a Wilcoxon signed-rank test (the same selection applies)")
    add_output_argument(r, metavar="DIR", default=None,
                        help="directory the report files go to (default RESULTS)")
    r.set_defaults(func=cmd_report)

    q = sub.add_parser("plot", help="performance profiles, gap and runtime vs n",
                       description="Write the figures of a results store (or a selection of "
                                   "it) to RESULTS/plots/.")
    _add_store_arguments(q, DEFAULT_RESULTS_DIR)
    add_output_argument(q, metavar="DIR", default=None,
                        help="output directory (default RESULTS/plots)")
    q.add_argument("--format", choices=("png", "pdf", "svg"), default="png", dest="fmt")
    q.set_defaults(func=cmd_plot)

    e = sub.add_parser("export", help="write every stored job as CSV and Parquet",
                       description="RESULTS/jobs, references and traces (one row per trace point) as .csv and .parquet, of "
                                   "the whole store or a selection. In Python: "
                                   "pandas.read_csv('results/jobs.csv').")
    _add_store_arguments(e, DEFAULT_RESULTS_DIR)
    add_output_argument(e, metavar="DIR", default=None,
                        help="output directory (default RESULTS)")
    e.add_argument("--format", choices=("csv", "parquet", "both"), default="both", dest="fmt")
    e.set_defaults(func=cmd_export)

    s = sub.add_parser("plot-solution", help="draw a solution: input polyline and agent paths",
                       description="Left: the input u(t), a polyline through the meeting points "
                                   "u_ij. Right: every agent's path in the workspace with the "
                                   "meetings marked (as in the paper's Figs. 3-4).")
    s.add_argument("instance", help="instance file (docs/spec.md §4)")
    s.add_argument("result", help="solve-result JSON (docs/spec.md §5) or a bare list of meetings")
    add_problem_argument(s, default=None,
                         help="problem, A or B (default: the result file's 'problem')")
    add_output_argument(s, metavar="FILE", default=None,
                        help="output image: .png, .svg or .pdf (default RESULT.png)")
    s.set_defaults(func=cmd_plot_solution)


def _add_store_arguments(parser: argparse.ArgumentParser, default_dir: str) -> None:
    """``--results`` and the selection options that report, plot and export share."""
    from orderbench.cli.conventions import add_problem_argument

    parser.add_argument("--results", default=default_dir, metavar="DIR", dest="results_dir",
                        help=f"results directory (default {default_dir}/)")
    chosen = parser.add_argument_group("selection (each may repeat; default: everything)")
    chosen.add_argument("--run", action="append", type=int, default=[], dest="runs",
                        metavar="ID", help="only jobs of this run (ids: the report's header)")
    chosen.add_argument("--instances", action="extend", nargs="+", default=[], metavar="GLOB",
                        help="only instances whose name or file path matches, e.g. "
                             "'my-set/*.json' or 'uniform-*'")
    add_problem_argument(chosen, action="append", default=[], dest="problems",
                         help="only this problem (A or B accepted)")
    chosen.add_argument("--solver", action="append", default=[], dest="solvers", metavar="NAME",
                        help="only this solver (registered name; a glob or a comma list)")


def _solver_list(items: list[str] | None) -> list[str] | None:
    """``--solver`` values (repeated and/or comma lists) as one list; None when not given."""
    if not items:
        return None
    names = [s.strip() for text in items for s in text.split(",") if s.strip()]
    if not names:
        raise OrderbenchError("--solver: no solver named")
    return names


def _selection(args: argparse.Namespace) -> Selection:
    from orderbench.report.selection import Selection

    return Selection(runs=tuple(args.runs), instances=tuple(args.instances),
                     problems=tuple(args.problems), solvers=tuple(_solver_list(args.solvers) or ()))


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

    from orderbench.cli import arguments as arg
    from orderbench.harness.jobs import StopPolicy, parse_solver_options
    from orderbench.harness.local import WorkerSettings
    from orderbench.harness.run import DEFAULT_RESULTS_DIR, RunConfig, run_benchmark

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
    if args.workers is not None and args.workers > arg.MAX_WORKERS:  # below 1: the harness says
        arg.check_int(args.workers, "--workers", minimum=1, maximum=arg.MAX_WORKERS)
    arg.check_int(args.memory_limit_mb, "--memory-limit", minimum=0, maximum=2**40)
    arg.check_patterns(args.instances, "--instances")
    arg.check_seconds(args.stop_no_improvement, "--stop-no-improvement")
    arg.check_int(args.stop_no_improvement_iterations, "--stop-no-improvement-iterations",
                  minimum=1, maximum=2**62)
    if args.stop_at_target is not None and not (math.isfinite(args.stop_at_target)
                                                and args.stop_at_target >= 0):
        raise OrderbenchError(f"--stop-at-target must be a percentage >= 0, got {args.stop_at_target}")
    if args.retry_errors and not args.resume:
        raise OrderbenchError("--retry-errors needs --resume (without it every job runs again)")
    if args.suite is not None and args.results_dir == DEFAULT_RESULTS_DIR:
        # One store per suite, so that reports never mix sets run at other times.
        args.results_dir = os.path.join(DEFAULT_RESULTS_DIR, args.suite)
    settings = WorkerSettings(threads=args.threads, memory_limit_mb=args.memory_limit_mb or None,
                              grace_s=args.grace_s, warmup=not args.no_warmup)
    config = RunConfig(
        instances=args.instances, problems=args.problems, solvers=_solver_list(args.solvers),
        options=_typed_run_options(parse_solver_options(args.option)),
        time_limit_s=args.time_limit_s,
        seeds=args.seeds,
        workers=args.workers if args.workers is not None else os.cpu_count() or 1, executor=args.executor,
        scheduler=args.scheduler, results_dir=args.results_dir, resume=args.resume,
        retry_errors=args.retry_errors,
        schedule_seed=args.schedule_seed, settings=settings, progress=not args.no_progress,
        stop_policy=StopPolicy(
            at_bound=not args.no_stop_at_bound,
            target_rel_gap=None if args.stop_at_target is None else args.stop_at_target / 100,
            no_improvement_s=args.stop_no_improvement,
            no_improvement_iterations=args.stop_no_improvement_iterations),
    )
    command_line = ["orderbench", *sys.argv[1:]]
    if args.suite is not None:
        summaries = [run_benchmark(tier_config, command_line=command_line)
                     for tier_config in _suite_configs(args, config)]
    else:
        summaries = [run_benchmark(config, command_line=command_line)]
    status = 0
    if not args.no_report:
        status = _report(args.results_dir, "md")
    for summary in summaries:
        print(summary.line())
    if args.suite is None:
        _mixed_store_note(args.results_dir, summaries[0].run_id)
    return status


def _suite_configs(args: argparse.Namespace, base):
    """One run configuration per size tier of ``--suite``: its files and its time limit."""
    import dataclasses

    from orderbench.harness.run import DEFAULT_TIME_LIMIT_S
    from orderbench.library import get_suite

    if args.instances:
        raise OrderbenchError("give --suite or --instances, not both")
    if args.time_limit_s != DEFAULT_TIME_LIMIT_S:
        raise OrderbenchError("--time-limit does not go with --suite: a suite sets the limit "
                              "of each size tier (orderbench instances lists them)")
    suite = get_suite(args.suite)
    return [dataclasses.replace(base, instances=[str(f) for f in files],
                                time_limit_s=tier.time_limit_s,
                                seeds=max(base.seeds, suite.solver_seeds))
            for tier, files in suite.tier_files()]


def _mixed_store_note(results_dir: str, run_id: int) -> None:
    """Say so when the store also holds other instances than this run's: the report of
    the whole store then mixes sets, which a user who just ran one set does not expect."""
    from orderbench.report import load_results

    results = load_results(results_dir)
    jobs = results.jobs
    if not len(jobs):
        return
    # The run's instances are those it was given (its metadata), not those its jobs touched:
    # a --resume runs only the missing jobs, which may leave whole instances out.
    run = results.runs.loc[results.runs["run_id"].astype(int) == run_id]
    settings = (run.iloc[0]["metadata"] or {}).get("settings", {}) if len(run) else {}
    paths = set(settings.get("instances") or ())
    mine = set(results.instances.loc[results.instances["path"].isin(paths), "sha256"])
    mine |= set(jobs.loc[jobs["run_id"] == run_id, "instance_sha256"])
    others = sorted({int(r) for r, sha in zip(jobs["run_id"], jobs["instance_sha256"])
                     if sha not in mine})
    if mine and others:
        print(f"orderbench: note: {results_dir} also holds other instances (from run "
              f"{', '.join(map(str, others))}), and the report covers the whole store; for "
              f"this run alone: orderbench report --results {results_dir} --run {run_id}; to "
              "keep instance sets apart, give each its own --results DIR", file=sys.stderr)


def _typed_run_options(options: dict[str, dict[str, object]]) -> dict[str, dict[str, object]]:
    """``run --option`` values converted to each solver's parameter types."""
    from orderbench.cli.solving import typed_options
    from orderbench.errors import SolverNotFoundError

    out = {}
    for solver, items in options.items():
        try:
            out[solver] = typed_options(solver, None, items)
        except SolverNotFoundError:
            out[solver] = items  # the harness names the solver that is not in the run
    return out


def _load_selected(results_dir: str, selection: Selection | None = None) -> ResultsData:
    """The store of ``results_dir``, the selection kept (a missing store, or a selection
    that keeps nothing, is a one-line error)."""
    from orderbench.report import load_results
    from orderbench.report.selection import select

    results = load_results(results_dir)
    if selection is not None:
        try:
            results = select(results, selection)
        except ParameterError as exc:
            raise OrderbenchError(f"{results_dir}: {exc.detail}") from None
    return results


def _analyse_store(results_dir: str, selection: Selection | None = None) -> Analysis:
    """Load, select and analyse: the one step report, export and plot share."""
    from orderbench.report import analyse

    return analyse(_load_selected(results_dir, selection))


def _report(results_dir: str, fmt: str, selection: Selection | None = None,
            baseline_dir: str | None = None, out_dir: str | None = None) -> int:
    from orderbench.report import build_report, render, write_report
    from orderbench.report.comparison import compare

    from orderbench.report import analyse

    results = _load_selected(results_dir, selection)
    analysis = analyse(results)
    comparison = None
    if baseline_dir is not None:
        comparison = compare(analysis, _analyse_store(baseline_dir, selection), baseline_dir)
        if not len(comparison.cases):
            raise OrderbenchError(f"--baseline {baseline_dir}: no case in common with "
                                  f"{results_dir} (same instance content, problem and solver "
                                  "configuration)")
    report = build_report(analysis, comparison=comparison,
                          selection=selection.describe() if selection is not None else "")
    target = out_dir if out_dir is not None else results_dir
    if fmt == "html":
        from orderbench.plots.html_report import write_html_report

        files = dict(zip(results.instances["sha256"], results.instances["path"]))
        paths = [write_html_report(report, Path(target) / "report.html", files)]
    else:
        paths = write_report(report, target, fmt)
        print(render(report, fmt))
    # A message, not data: `report --format latex > table.tex` gets only the table.
    print(f"report written to {', '.join(str(p) for p in paths)}", file=sys.stderr)
    if report.has_bugs:
        analysis = report.analysis
        print(f"orderbench: BUG: {len(analysis.bound_violations)} verified cost(s) and "
              f"{len(analysis.reference_conflicts)} reference value(s) below a proven bound; see "
              "the report's first section", file=sys.stderr)
        return 3
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    """``orderbench report``."""
    return _report(args.results_dir, args.fmt, _selection(args), args.baseline, args.output)


def cmd_export(args: argparse.Namespace) -> int:
    """``orderbench export``: prints the files written."""
    from orderbench.report.export import EXPORT_FORMATS, export_analysis

    formats = EXPORT_FORMATS if args.fmt == "both" else (args.fmt,)
    out = args.output if args.output is not None else args.results_dir
    for path in export_analysis(_analyse_store(args.results_dir, _selection(args)), out, formats):
        print(path)
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    """``orderbench plot``: prints the files written."""
    from orderbench.plots.benchmark_figures import write_benchmark_figures

    out = Path(args.output) if args.output else Path(args.results_dir) / "plots"
    analysis = _analyse_store(args.results_dir, _selection(args))
    for path in write_benchmark_figures(analysis, out, fmt=args.fmt):
        print(path)
    return 0


def cmd_plot_solution(args: argparse.Namespace) -> int:
    """``orderbench plot-solution``: prints the image written."""
    from orderbench.cli.figures import figure_path
    from orderbench.cli.instances import check_solution_is_for
    from orderbench.instance_io import read_instance, read_solution_document
    from orderbench.plots.solution import save_solution_figure

    out = figure_path(args.output) if args.output else Path(args.result).with_suffix(".png")
    check_solution_is_for(read_solution_document(args.result), read_instance(args.instance),
                          args.result, args.instance)
    path = save_solution_figure(args.instance, args.result, out, problem=args.problem)
    print(path)
    return 0
