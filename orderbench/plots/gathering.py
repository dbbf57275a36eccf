"""Gathering, as in the paper's Fig. 5: the agents and their smallest disc before and after.

Start positions are hollow markers inside the dashed disc of radius ``r0``; each agent's
straight motion ``x_i -> x_i + R(theta_i) u`` is a thin line; the positions after the
optimal input are filled markers inside the solid disc of radius ``r``.
"""

from __future__ import annotations

from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from orderbench.systems.gathering import GatheringResult

#: Above this many agents, per-agent motion lines only clutter the figure.
MAX_DRAWN_MOTIONS = 200


def plot_gathering(data: GatheringResult, ax: Axes | None = None) -> Axes:
    """Agents and smallest enclosing discs before and after the gathering input.

    Parameters
    ----------
    data : GatheringResult
    ax : matplotlib Axes, optional
        Where to draw; a new figure's axes if omitted.

    Returns
    -------
    Axes
    """
    ax = Figure(figsize=(5.5, 5.0), layout="constrained").add_subplot() if ax is None else ax
    before = data.instance.positions
    after = data.positions_after
    if len(before) <= MAX_DRAWN_MOTIONS:
        for p, q in zip(before, after):
            ax.plot([p[0], q[0]], [p[1], q[1]], color="0.6", lw=0.7, zorder=1)
    ax.add_patch(Circle(tuple(data.centre_at_zero), data.radius_at_zero, fill=False, ls="--",
                        color="tab:blue", label=f"before: r0 = {data.radius_at_zero:.4g}"))
    ax.add_patch(Circle(tuple(data.centre), data.radius, fill=True, alpha=0.12, color="tab:red"))
    ax.add_patch(Circle(tuple(data.centre), data.radius, fill=False, color="tab:red",
                        label=f"after: r = {data.radius:.4g}"))
    size = 28 if len(before) <= MAX_DRAWN_MOTIONS else 4
    ax.scatter(before[:, 0], before[:, 1], s=size, facecolors="none", edgecolors="tab:blue",
               zorder=3, label="start x_i")
    ax.scatter(after[:, 0], after[:, 1], s=size, color="tab:red", zorder=3,
               label="x_i + R(θ_i) u")
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_title(f"{data.instance.name}: gathering, r / r0 = {data.ratio:.3f}", fontsize=10)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.legend(fontsize=7, loc="best")
    return ax
