"""Collision-free inputs, as in the paper's Fig. 6.

Left: the paths ``x_i + R(theta_i) u(t)`` of the agents in the workspace, each agent
drawn as a disc of its radius at the start and at the goal.  Right: the input curve
``u(t)`` among the shaded collision discs (one per pair, centred at ``u_ij``).
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from orderbench.plots.instance import agent_colours
from orderbench.systems.collision import CollisionFreePath

#: Above this many agents, per-agent discs and labels only clutter the figure.
MAX_LABELLED_AGENTS = 30


def plot_collision(data: CollisionFreePath,
                   ax: tuple[Axes, Axes] | None = None) -> tuple[Axes, Axes]:
    """Workspace paths and the u-space obstacles with the planned input.

    Parameters
    ----------
    data : CollisionFreePath
    ax : (Axes, Axes), optional
        The workspace and u-space panels; a new 10 x 5 inch figure if omitted.

    Returns
    -------
    (Axes, Axes)
    """
    if ax is None:
        fig = Figure(figsize=(10.0, 5.0), layout="constrained")
        ax = (fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2))
    work, space = ax
    inst = data.instance
    rho = data.agent_radius
    colors = agent_colours(inst.n)
    inputs = data.polyline() if data.found else np.array([data.start, data.goal])
    along = inst.positions_at(inputs)  # (m, n, 2)
    for i in range(inst.n):
        if data.found:
            work.plot(along[:, i, 0], along[:, i, 1], color=colors[i], lw=1.0)
        for k, style in ((0, "-"), (-1, ":")):
            work.add_patch(Circle(tuple(along[k, i]), rho, fill=False, ls=style, color=colors[i]))
        if inst.n <= MAX_LABELLED_AGENTS:
            work.annotate(str(i), along[0, i], xytext=(4, 4), textcoords="offset points",
                          fontsize=8, color=colors[i])
    work.update_datalim(np.concatenate([along.reshape(-1, 2) - rho, along.reshape(-1, 2) + rho]))
    work.autoscale_view()
    work.set_aspect("equal", adjustable="datalim")
    work.set_title("(a) workspace: agent paths (solid disc start, dotted goal)", fontsize=9)
    work.set_xlabel("x")
    work.set_ylabel("y")

    for d in data.discs:
        space.add_patch(Circle(tuple(d.centre), d.radius, color="0.5", alpha=0.35, lw=0))
        if inst.n <= MAX_LABELLED_AGENTS:
            # "(1,3)", not "13": with ten or more agents "113" could be (1,13) or (11,3).
            space.annotate(f"({d.i},{d.j})", d.centre, fontsize=7, ha="center", va="center")
    if data.found:
        space.plot(inputs[:, 0], inputs[:, 1], color="tab:red", lw=1.6,
                   label=f"u(t), length {data.length:.4g}")
    space.plot(*data.start, "ks", ms=6, label="start")
    space.plot(*data.goal, "k*", ms=10, label="goal")
    pts = [inputs, np.array([data.start, data.goal])]
    pts += [np.array([d.centre - d.radius, d.centre + d.radius]) for d in data.discs
            if d.radius < 20 * (1 + np.ptp(inputs, axis=0).max())]
    space.update_datalim(np.concatenate(pts))
    space.autoscale_view()
    space.set_aspect("equal", adjustable="datalim")
    title = "(b) input space: collision discs" if data.found else f"(b) {data.status}"
    space.set_title(title, fontsize=9)
    space.set_xlabel("u1")
    space.set_ylabel("u2")
    space.legend(fontsize=7, loc="best")
    return work, space
