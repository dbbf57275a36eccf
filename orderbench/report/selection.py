"""Selecting part of a results store before it is analysed.

One store may hold several runs (a quick-suite run and a user's own set, say).  The report,
the figures and the exports of a selection are computed from the selected jobs only:
:func:`select` filters the loaded frames *before* :func:`orderbench.report.analyse`, so the
best known values, the wins and the performance profiles are those of the selection.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import PurePath

import pandas as pd

from orderbench.errors import ParameterError
from orderbench.report.load import ResultsData


@dataclass(frozen=True)
class Selection:
    """Which jobs of a store to keep; an empty field keeps everything.

    Attributes
    ----------
    runs : tuple of int
        Run ids (``run_id``; the report's first lines and ``export`` show them).
    instances : tuple of str
        Glob patterns (``fnmatch``), matched against the instance's name and the path of
        its file as given to ``orderbench run`` (``'my-set/*.json'``, ``'uniform-n1*'``).
    problems : tuple of str
        Problem kinds.
    solvers : tuple of str
        Registered solver names as stored (glob patterns allowed: ``'milp*'``).
    """

    runs: tuple[int, ...] = ()
    instances: tuple[str, ...] = ()
    problems: tuple[str, ...] = ()
    solvers: tuple[str, ...] = ()

    @property
    def is_everything(self) -> bool:
        """No field restricts the store."""
        return not (self.runs or self.instances or self.problems or self.solvers)

    def describe(self) -> str:
        """The selection in words, for the report's header (``""`` for everything)."""
        parts = []
        if self.runs:
            parts.append("run " + ", ".join(str(r) for r in self.runs))
        if self.instances:
            parts.append("instances " + ", ".join(self.instances))
        if self.problems:
            parts.append("problem " + ", ".join(self.problems))
        if self.solvers:
            parts.append("solver " + ", ".join(self.solvers))
        return "; ".join(parts)


def _matches(patterns: Sequence[str], *texts: str) -> bool:
    for text in texts:
        if not text:
            continue
        candidates = {text, PurePath(text).name}
        for pattern in patterns:
            if any(fnmatch.fnmatchcase(c, pattern) for c in candidates):
                return True
            # "my-set/*.json" names a folder relative to where the run was started.
            if "/" in pattern and fnmatch.fnmatchcase(text, "*/" + pattern.lstrip("./")):
                return True
    return False


def _keep_rows(frame: pd.DataFrame, selection: Selection, shas: set[str] | None) -> pd.Series:
    keep = pd.Series(True, index=frame.index)
    if not len(frame):
        return keep
    if selection.runs and "run_id" in frame:
        keep &= frame["run_id"].astype("Int64").isin(list(selection.runs))
    if selection.problems and "problem" in frame:
        keep &= frame["problem"].isin(list(selection.problems))
    if selection.solvers and "solver" in frame:
        keep &= frame["solver"].map(lambda s: any(fnmatch.fnmatchcase(str(s), p)
                                                  for p in selection.solvers))
    if shas is not None and "instance_sha256" in frame:
        keep &= frame["instance_sha256"].isin(shas) | (
            frame["instance"].map(lambda name: _matches(selection.instances, str(name))))
    return keep


def select(results: ResultsData, selection: Selection) -> ResultsData:
    """The part of a loaded store a selection keeps (jobs, skips and their runs).

    Raises
    ------
    ParameterError
        Parameter ``selection``: nothing in the store matches (the message says which
        filter and what the store holds), so a typo does not print an empty report.
    """
    if selection.is_everything:
        return results
    shas: set[str] | None = None
    if selection.instances:
        inst = results.instances
        shas = {sha for sha, name, path in zip(inst["sha256"], inst["name"], inst["path"])
                if _matches(selection.instances, str(name), str(path))}
    jobs = results.jobs.loc[_keep_rows(results.jobs, selection, shas)].reset_index(drop=True)
    skips = results.skips.loc[_keep_rows(results.skips, selection, shas)].reset_index(drop=True)
    if not len(jobs) and not len(skips):
        raise ParameterError("selection", f"no stored job matches {selection.describe()} "
                             f"({_holdings(results)})")
    runs = results.runs
    if len(runs) and "run_id" in runs:
        used = set(jobs["run_id"].dropna().astype(int)) | set(skips["run_id"].dropna().astype(int))
        runs = runs.loc[runs["run_id"].astype(int).isin(used)].reset_index(drop=True)
    return replace(results, jobs=jobs, skips=skips, runs=runs)


def _holdings(results: ResultsData) -> str:
    """What a store holds, for the message of an empty selection."""
    jobs = results.jobs
    if not len(jobs):
        return "the store has no jobs"
    runs = ", ".join(str(int(r)) for r in sorted(jobs["run_id"].dropna().unique()))
    solvers = ", ".join(sorted(jobs["solver"].unique()))
    problems = ", ".join(sorted(jobs["problem"].unique()))
    return f"the store has runs {runs}; problems {problems}; solvers {solvers}"
