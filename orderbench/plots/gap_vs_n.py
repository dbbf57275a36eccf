"""Mean gap to the best known value against the number of agents."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.axes import Axes


def plot_gap_vs_n(jobs: pd.DataFrame, ax: Axes | None = None, *, title: str | None = None) -> Axes:
    """One line per solver: mean gap (percent) over the jobs of each n that have a cost.

    Parameters
    ----------
    jobs : DataFrame
        Jobs of one problem kind with columns ``solver, n, gap`` (a fraction), e.g. a
        slice of :attr:`orderbench.report.analysis.Analysis.labelled_jobs`.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4))
    finite = jobs[np.isfinite(jobs["gap"].astype(float))]
    for solver, g in finite.groupby("solver", sort=True):
        per_n = g.groupby("n")["gap"].mean() * 100
        ax.plot(per_n.index, per_n.to_numpy(), marker="o", label=str(solver))
    sizes = sorted(int(v) for v in finite["n"].unique())
    if sizes:  # n is an integer: tick the sizes that were run, not 4.2, 4.4, ...
        ax.set_xticks(sizes, [str(v) for v in sizes])
    ax.set_xlabel("n (agents)")
    ax.set_ylabel("mean gap to best known (%)")
    ax.grid(True, alpha=0.3)
    if len(finite):
        ax.legend(fontsize="small")
    if title:
        ax.set_title(title)
    return ax
