"""Dolan-Moré performance profiles: one step curve per solver."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
from matplotlib.axes import Axes


def plot_performance_profile(profile: pd.DataFrame, ax: Axes | None = None, *,
                             measure: str = "runtime", title: str | None = None,
                             solvers: Sequence[str] | None = None) -> Axes:
    """Draw ``rho_s(tau)`` for each solver of a profile table.

    Parameters
    ----------
    profile : DataFrame
        Rows ``solver, tau, fraction`` of one problem kind
        (:func:`orderbench.report.profiles.performance_profile`).
    ax : matplotlib Axes, optional
        Where to draw; a new figure if None.
    measure : str
        "runtime" or "cost" (axis label only).
    solvers : sequence of str, optional
        Every solver of the run.  One that solved no case has no rows in ``profile``; it
        is drawn as a flat line at 0 (and named in the legend) instead of vanishing.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4))
    tau_max = float(profile["tau"].max()) if len(profile) else 2.0
    tau_max = max(tau_max * 1.5, 2.0)
    styles = ("-", "--", "-.", ":")  # solvers often coincide (all at 1): keep each visible
    names = sorted(set(profile["solver"]) | set(solvers or ())) if len(profile) else []
    if not len(profile):
        # No case to rank (e.g. every instance proven infeasible): say so, draw no lines.
        word = "runtime" if measure == "runtime" else "cost"
        ax.text(0.5, 0.5, f"nothing to rank: no solver has a {word} on any case",
                transform=ax.transAxes, ha="center", va="center", color="0.4")
    for k, solver in enumerate(names):
        g = profile[profile["solver"] == solver]
        if not len(g):
            taus, steps = np.array([1.0, tau_max]), np.zeros(2)
            ax.step(taus, steps, where="post", label=f"{solver} (solved none)",
                    ls=styles[k % len(styles)], lw=1.8 - 0.2 * (k % 4))
            continue
        taus = np.concatenate([[1.0], g["tau"].to_numpy(), [tau_max]])
        fracs = g["fraction"].to_numpy()
        steps = np.concatenate([[0.0 if g["tau"].iloc[0] > 1.0 else fracs[0]], fracs, [fracs[-1]]])
        ax.step(taus, steps, where="post", label=str(solver), ls=styles[k % len(styles)],
                lw=1.8 - 0.2 * (k % 4))
    ax.set_xscale("log")
    ax.set_xlim(1.0, tau_max)
    ax.set_ylim(-0.02, 1.02)  # a solver at 0 stays visible above the axis
    what = "runtime" if measure == "runtime" else "cost"
    ax.set_xlabel(f"τ ({what} within a factor τ of the best)")
    ax.set_ylabel("fraction of instances")
    ax.grid(True, which="both", alpha=0.3)
    if names:
        ax.legend(loc="lower right", fontsize="small")
    if title:
        ax.set_title(title)
    return ax
