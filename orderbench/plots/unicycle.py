"""Unicycle agents, as in the paper's Fig. 7: paths in the workspace under one turning-rate
input, the meeting places, and the headings the agents end with.

Given several tours (e.g. different paths to the same meeting point), each is drawn with
its own line style: the agents meet at the same place whatever the path, but end with
different headings.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from orderbench.plots.instance import agent_colours
from orderbench.systems.unicycle import UnicycleTour

_STYLES = ("-", "--", ":", "-.")


def plot_unicycle(data: UnicycleTour | Sequence[UnicycleTour], ax: Axes | None = None, *,
                  agent_labels: Sequence[str] | None = None) -> Axes:
    """Agent paths ``x_i + R(theta_i) u(t)`` for one or more unicycle tours.

    Parameters
    ----------
    data : UnicycleTour or sequence of UnicycleTour
        Tours of one instance.
    ax : matplotlib Axes, optional
        Where to draw; a new figure's axes if omitted.
    agent_labels : sequence of str, optional
        The name drawn next to each agent (default its index), e.g. the agents' numbers
        in a larger instance the tours' instance was cut from.

    Returns
    -------
    Axes
    """
    tours = [data] if isinstance(data, UnicycleTour) else list(data)
    if not tours:
        raise ValueError("plot_unicycle needs at least one tour")
    ax = Figure(figsize=(6.0, 5.5), layout="constrained").add_subplot() if ax is None else ax
    inst = tours[0].instance
    colors = agent_colours(inst.n)
    names = [str(i) for i in range(inst.n)] if agent_labels is None else list(agent_labels)
    span = float(np.ptp(inst.positions, axis=0).max()) if inst.n > 1 else 1.0
    arrow = 0.06 * (span if span > 0 else 1.0)
    for k, tour in enumerate(tours):
        style = _STYLES[k % len(_STYLES)]
        along = inst.positions_at(tour.input_curve())
        for i in range(inst.n):
            ax.plot(along[:, i, 0], along[:, i, 1], style, color=colors[i], lw=1.0,
                    label=f"{'+'.join(leg.word for leg in tour.legs)}, length {tour.length:.3g}"
                    if i == 0 else None)
            end = along[-1, i]
            h = tour.final_headings[i]
            ax.arrow(end[0], end[1], arrow * np.cos(h), arrow * np.sin(h), color=colors[i],
                     width=arrow * 0.04, length_includes_head=True, alpha=0.8)
        for j in tour.order:
            place = inst.meeting_place(0, j)
            ax.plot(place[0], place[1], "kx", ms=7, zorder=4)
    for i in range(inst.n):
        x, th = inst.positions[i], inst.orientations[i]
        ax.plot(x[0], x[1], "o", color=colors[i], ms=6, mec="k", zorder=4)
        ax.arrow(x[0], x[1], arrow * np.cos(th), arrow * np.sin(th), color=colors[i],
                 width=arrow * 0.05, length_includes_head=True)
        ax.annotate(names[i], x, xytext=(-10, -12), textcoords="offset points", fontsize=9,
                    color=colors[i])
    ax.set_aspect("equal", adjustable="datalim")
    # Two short lines: one long line was clipped at the figure's edge.
    ax.set_title(f"{inst.name}\nunicycles, turning radius {tours[0].turning_radius:g} "
                 "(x: meeting places)", fontsize=9)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.legend(fontsize=7, loc="best", title="agent 0's input")
    return ax
