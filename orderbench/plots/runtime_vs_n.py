"""Runtime against n on log-log axes, with each solver's fitted growth exponent."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.ticker import NullFormatter

from orderbench.solution import Status

#: Runtimes below this are timer noise and would distort the fit.
FIT_FLOOR_S = 1e-3
#: A job that ran past this share of its time limit was stopped by the limit (anytime
#: solvers stop a little before it): its time measures the limit, not the growth.
LIMIT_SHARE = 0.9


def finished_before_limit(jobs: pd.DataFrame) -> pd.Series:
    """Solved jobs that ended on their own, before :data:`LIMIT_SHARE` of their limit."""
    solved = jobs["status"].isin(Status.members_where("is_solved"))
    if "time_limit_s" not in jobs:
        return solved
    return solved & (jobs["wall_s"] < LIMIT_SHARE * jobs["time_limit_s"])


@dataclass(frozen=True)
class GrowthFit:
    """``t ~ c * n**exponent`` fitted by least squares on log t vs log n."""

    exponent: float
    coefficient: float
    points: int


def fit_growth_exponent(n: np.ndarray, runtime_s: np.ndarray) -> GrowthFit | None:
    """Least-squares slope of ``log t`` on ``log n`` (None with fewer than 2 distinct n)."""
    n = np.asarray(n, dtype=np.float64)
    t = np.maximum(np.asarray(runtime_s, dtype=np.float64), FIT_FLOOR_S)
    keep = np.isfinite(n) & np.isfinite(t) & (n > 0)
    n, t = n[keep], t[keep]
    if len(np.unique(n)) < 2:
        return None
    slope, intercept = np.polyfit(np.log(n), np.log(t), 1)
    return GrowthFit(float(slope), float(np.exp(intercept)), len(n))


def plot_runtime_vs_n(jobs: pd.DataFrame, ax: Axes | None = None, *,
                      title: str | None = None) -> Axes:
    """Median runtime of solved jobs per n and solver, with the fitted exponent in the legend.

    The exponent is fitted on the jobs that finished before their time limit only
    (:func:`finished_before_limit`); a solver with fewer than two sizes of those says so.

    Parameters
    ----------
    jobs : DataFrame
        Jobs of one problem kind with columns ``solver, n, status, wall_s`` and
        ``time_limit_s`` (seconds),
        e.g. a slice of :attr:`orderbench.report.analysis.Analysis.labelled_jobs`.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4))
    solved = jobs[jobs["status"].isin(Status.members_where("is_solved"))]
    finished = finished_before_limit(jobs)
    for solver, g in solved.groupby("solver", sort=True):
        med = g.groupby("n")["wall_s"].median().clip(lower=FIT_FLOOR_S)
        # Fit only the jobs that finished on their own: the time of a job stopped by its
        # limit is the limit, and fitting it gives meaningless exponents (n^8.7).
        own = g[finished.loc[g.index]]
        fit = fit_growth_exponent(own["n"].to_numpy(), own["wall_s"].to_numpy())
        # "+ 0.0" turns a rounded -0.00 into 0.00 for flat (floored) curves.
        if fit:
            label = f"{solver} (t ∝ n^{round(fit.exponent, 2) + 0.0:.2f})"
        elif len(own) < len(g):
            label = f"{solver} (stopped by the time limit: no fit)"
        else:
            label = str(solver)
        (line,) = ax.plot(med.index, med.to_numpy(), marker="o", label=label)
        if fit:
            ns = np.array([med.index.min(), med.index.max()], dtype=float)
            ax.plot(ns, fit.coefficient * ns ** fit.exponent, ls=":", color=line.get_color())
    ax.set_xscale("log")
    ax.set_yscale("log")
    sizes = sorted(int(v) for v in solved["n"].unique())
    if sizes:  # label the sizes that were run, as plain numbers
        ax.set_xticks(sizes, [str(v) for v in sizes])
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("n (agents)")
    # Say so on the axis: a solver faster than the floor is drawn at it, not at its time.
    ax.set_ylabel(f"median runtime of solved jobs (s, floor {FIT_FLOOR_S * 1e3:g} ms)")
    ax.grid(True, which="both", alpha=0.3)
    if len(solved):
        ax.legend(fontsize="small")
    if title:
        ax.set_title(title)
    return ax
