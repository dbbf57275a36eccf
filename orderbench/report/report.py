"""The benchmark report: build the tables from a store, render them, write them to results/."""

from __future__ import annotations

import datetime as dt
import logging
import os
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from orderbench.harness.reference import (
    bound_violations,
    reference_conflicts,
    reference_table,
    with_references,
)
from orderbench.instance_io import atomic_write_text
from orderbench.report.formatting import latex_escape, to_latex, to_markdown
from orderbench.report.load import ResultsData, load_results
from orderbench.report.tables import (
    SGM_SHIFT_S,
    by_size_table,
    label_configurations,
    skipped_table,
    summary_table,
)

log = logging.getLogger(__name__)

FORMATS = ("md", "latex", "csv")
_EXTENSIONS = {"md": "md", "latex": "tex"}


@dataclass
class Report:
    """Every table of a report, as DataFrames."""

    results_dir: str
    jobs: pd.DataFrame
    references: pd.DataFrame
    summary: pd.DataFrame
    by_size: pd.DataFrame
    skipped: pd.DataFrame
    bound_violations: pd.DataFrame
    invalid: pd.DataFrame
    errors: pd.DataFrame
    runs: pd.DataFrame
    notes: list[str] = field(default_factory=list)
    reference_conflicts: pd.DataFrame = field(default_factory=pd.DataFrame)

    @property
    def has_bugs(self) -> bool:
        """A verified cost, or an instance file's reference value, lies below a proven bound."""
        return len(self.bound_violations) > 0 or len(self.reference_conflicts) > 0


def build_report(data: ResultsData, results_dir: str = "") -> Report:
    """All report tables of the loaded store."""
    refs = reference_table(data.jobs, data.instances)
    jobs = label_configurations(with_references(data.jobs, refs))
    violations = bound_violations(data.jobs, refs)
    if len(violations):
        log.error("%d verified cost(s) below a proven bound: a solver claims a bound it does "
                  "not have, or an instance file's reference is wrong", len(violations))
    conflicts = reference_conflicts(refs)
    if len(conflicts):
        log.error("%d instance-file reference value(s) below a proven bound: the file or the "
                  "bound is wrong, and those gaps are measured against it", len(conflicts))
    bad_cols = ["problem", "solver", "instance", "seed", "message"]
    invalid = jobs.loc[jobs["status"] == "invalid", bad_cols].reset_index(drop=True)
    errors = (jobs.loc[jobs["status"] == "error", bad_cols]
              .groupby(["problem", "solver"], sort=True)
              .agg(jobs=("instance", "size"), first_message=("message", "first"))
              .reset_index())
    return Report(
        results_dir=str(results_dir), jobs=jobs, references=refs,
        summary=summary_table(jobs, data.skips), by_size=by_size_table(jobs),
        skipped=skipped_table(data.skips), bound_violations=violations, invalid=invalid,
        errors=errors, runs=data.runs, reference_conflicts=conflicts,
    )


def report_from_store(results_dir: str | os.PathLike[str]) -> Report:
    """Load the store of ``results_dir`` and build its report."""
    return build_report(load_results(results_dir), str(results_dir))


def _run_lines(report: Report) -> list[str]:
    if report.runs is None or not len(report.runs):
        return []
    last = report.runs.iloc[-1]
    meta = last["metadata"] or {}
    git = meta.get("git", {}) or {}
    commit = (git.get("commit") or "unknown")[:12] + (" (dirty)" if git.get("dirty") else "")
    started = dt.datetime.fromtimestamp(float(last["started_at"]), dt.UTC)
    settings = meta.get("settings", {})
    return [
        (f"{len(report.jobs)} stored jobs from {len(report.runs)} run(s); latest run "
         f"{int(last['run_id'])} started {started:%Y-%m-%d %H:%M} UTC."),
        (f"Machine: {meta.get('cpu_model', '?')}, {meta.get('cpu_count', '?')} CPUs; Python "
         f"{meta.get('python', '?')}; orderbench {meta.get('orderbench_version', '?')} at git "
         f"{commit}."),
        (f"Latest run settings: time limit {settings.get('time_limit_s', '?')} s, "
         f"{settings.get('workers', '?')} workers ({settings.get('executor', '?')}), "
         f"{settings.get('threads_per_job', '?')} thread(s) per job, schedule seed "
         f"{last['schedule_seed']}."),
    ]


def _sections(report: Report) -> list[tuple[str, pd.DataFrame, str]]:
    """(title, table, text before it) in report order."""
    out: list[tuple[str, pd.DataFrame, str]] = []
    if len(report.reference_conflicts):
        out.append(("BUG: reference value below a proven bound", report.reference_conflicts,
                    ("An instance file gives a best known value below a lower bound that a "
                     "solver or the file claims as proven. One of the two is wrong; the gaps of "
                     "these cases are measured against that value.")))
    if len(report.bound_violations):
        out.append(("BUG: verified cost below a proven bound", report.bound_violations,
                    ("These costs were recomputed by the verifier and lie below a lower bound "
                     "that a solver or an instance file claimed as proven. One of the two is "
                     "wrong.")))
    legend = ("solved = optimal, feasible or infeasible; proven = optimal or infeasible; gap = "
              "cost / best known - 1 over jobs with a verified cost; sgm = shifted geometric "
              f"mean of the wall time (shift {SGM_SHIFT_S:g} s, unsolved jobs at their time "
              "limit); wins: lowest cost per instance, ties to the faster solver; skipped = "
              "cells not run (see below).")
    out.append(("Summary per solver and problem", report.summary, legend))
    if len(report.skipped):
        out.append(("Skipped", report.skipped,
                    "Exact solvers are not run on instances above their max_n."))
    if len(report.invalid):
        out.append(("Invalid solutions", report.invalid,
                    "Solutions the verifier rejected (the solver's claim is not counted)."))
    if len(report.errors):
        out.append(("Errors", report.errors, "Jobs that ended in an error, by solver."))
    out.append(("Per instance size", report.by_size, ""))
    return out


def render(report: Report, fmt: str = "md") -> str:
    """The report as Markdown, LaTeX or CSV (CSV: the summary table only)."""
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {FORMATS}, got {fmt!r}")
    if fmt == "csv":
        return report.summary.to_csv(index=False)
    parts: list[str] = []
    if fmt == "md":
        parts.append("# orderbench report\n")
        parts += [line + "  " for line in _run_lines(report)]
        for title, table, text in _sections(report):
            parts.append(f"\n## {title}\n")
            if text:
                parts.append(text + "\n")
            parts.append(to_markdown(table))
    else:
        parts.append("% orderbench report")
        parts += [f"% {line}" for line in _run_lines(report)]
        for title, table, text in _sections(report):
            parts.append(f"\n\\subsection*{{{latex_escape(title)}}}")
            if text:
                parts.append(latex_escape(text) + "\n")
            parts.append(to_latex(table))
    return "\n".join(parts)


def write_report(report: Report, results_dir: str | os.PathLike[str], fmt: str = "md") -> list[Path]:
    """Write the report into ``results_dir``; returns the files written.

    ``md`` -> ``report.md``, ``latex`` -> ``report.tex``, ``csv`` -> ``report_summary.csv``,
    ``report_by_size.csv`` and ``report_flags.csv`` (bound violations).
    """
    out_dir = Path(results_dir)
    if fmt == "csv":
        paths = [out_dir / "report_summary.csv", out_dir / "report_by_size.csv",
                 out_dir / "report_flags.csv"]
        for path, table in zip(paths, (report.summary, report.by_size, report.bound_violations)):
            atomic_write_text(path, table.to_csv(index=False))
        return paths
    path = out_dir / f"report.{_EXTENSIONS[fmt]}"
    atomic_write_text(path, render(report, fmt))
    return [path]
