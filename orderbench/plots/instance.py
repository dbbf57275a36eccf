"""An instance at a glance: the agents in the workspace and the meeting points in input space.

The workspace panel shows each agent at its start ``x_i`` with an arrow along its heading
(the direction it moves for the input ``u = (1, 0)``); agent 0, the one informed at the
start, is drawn in red and every other agent in a colour of its own.  The input-space
panel shows every meeting point ``u_ij`` (small dots), the points ``u_0j`` of problem A
(labelled with j) and the origin ``u = 0`` where every input starts.  With a solution, its input polyline is drawn in input
space and the paths ``x_i + R(theta_i) u(t)`` of the agents in the workspace (as in the
paper's Fig. 6).

Functions build on :class:`matplotlib.figure.Figure` without pyplot, so nothing here opens
a window or depends on the interactive backend.
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from orderbench.instance import Instance
from orderbench.plots.labels import merged_labels
from orderbench.instance_io import atomic_save_figure
from orderbench.solution import Solution

#: Above this many agents, labels would only clutter the figure.
MAX_LABELLED_AGENTS = 30

_INFORMED = "tab:red"
_PATH = "tab:green"
#: One colour per uninformed agent (repeating after eight); red and green mean agent 0 and
#: the input path, so they are left out.
_AGENT_COLOURS = ("tab:blue", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:gray",
                  "tab:olive", "tab:cyan")


def agent_colours(n: int) -> list[str]:
    """Agent 0 in red, every other agent in a colour of its own (cycling past nine)."""
    return [_INFORMED] + [_AGENT_COLOURS[(i - 1) % len(_AGENT_COLOURS)] for i in range(1, n)]


def _new_axes() -> Axes:
    return Figure(figsize=(5.0, 5.0), layout="constrained").add_subplot()


def plot_workspace(instance: Instance, ax: Axes | None = None, *,
                   solution: Solution | None = None) -> Axes:
    """Agents at their start positions with heading arrows (and a solution's agent paths).

    Parameters
    ----------
    instance : Instance
    ax : matplotlib Axes, optional
        Where to draw; a new figure's axes if omitted.
    solution : Solution, optional
        Draw every agent's path along the solution's input polyline and mark the meetings.

    Returns
    -------
    Axes
    """
    ax = _new_axes() if ax is None else ax
    x = instance.positions
    n = instance.n
    colors = agent_colours(n)
    if solution is not None and len(solution):
        along = instance.positions_along(solution.polyline(instance), samples_per_leg=48)
        for i in range(n):
            ax.plot(along[:, i, 0], along[:, i, 1], color=colors[i], lw=0.8, alpha=0.5)
        places = np.array([instance.meeting_place(i, j) for i, j in solution.meetings])
        ax.scatter(places[:, 0], places[:, 1], marker="x", color=_PATH, zorder=4,
                   label="meeting places")
    extent = float(np.ptp(x, axis=0).max()) if n > 1 else 1.0
    length = 0.08 * (extent if extent > 0 else 1.0)
    dx = length * np.cos(instance.orientations)
    dy = length * np.sin(instance.orientations)
    ax.quiver(x[:, 0], x[:, 1], dx, dy, color=colors, angles="xy", scale_units="xy", scale=1.0,
              width=0.006, zorder=3)
    ax.scatter(x[:, 0], x[:, 1], c=colors, s=24, zorder=3)
    if n <= MAX_LABELLED_AGENTS:
        for i in range(n):
            ax.annotate(str(i), x[i], xytext=(4, 4), textcoords="offset points", fontsize=8,
                        color=colors[i])
    # Keep the arrows inside the frame.
    lo = np.minimum(x, x + np.stack([dx, dy], axis=1)).min(axis=0) - 0.5 * length
    hi = np.maximum(x, x + np.stack([dx, dy], axis=1)).max(axis=0) + 0.5 * length
    ax.update_datalim(np.stack([lo, hi]))
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"workspace: {n} agents (agent 0 informed)", fontsize=10)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    return ax


def plot_input_space(instance: Instance, ax: Axes | None = None, *,
                     solution: Solution | None = None) -> Axes:
    """Meeting points ``u_ij`` in input space, the points ``u_0j`` labelled, and the origin.

    Parameters
    ----------
    instance : Instance
    ax : matplotlib Axes, optional
        Where to draw; a new figure's axes if omitted.
    solution : Solution, optional
        Draw its input polyline ``0 -> u_{i1 j1} -> ...`` with the step numbers.

    Returns
    -------
    Axes
    """
    ax = _new_axes() if ax is None else ax
    n = instance.n
    pts = instance.meeting_points
    meet = instance.can_meet
    iu, ju = np.triu_indices(n, k=1)
    keep = meet[iu, ju] & (iu > 0)
    if keep.any():
        other = pts[iu[keep], ju[keep]]
        ax.scatter(other[:, 0], other[:, 1], s=6, color="0.6", label="u_ij (i, j > 0)", zorder=2)
    with_zero = [j for j in range(1, n) if meet[0, j]]
    if with_zero:
        p0 = pts[0, with_zero]
        ax.scatter(p0[:, 0], p0[:, 1], s=28, color=_INFORMED, label="u_0j", zorder=3)
        if n <= MAX_LABELLED_AGENTS:
            for j, p in zip(with_zero, p0):
                ax.annotate(str(j), p, xytext=(4, 4), textcoords="offset points", fontsize=8)
    ax.scatter([0.0], [0.0], marker="*", s=120, color="black", label="u = 0", zorder=4)
    if solution is not None and len(solution):
        line = solution.polyline(instance)
        ax.plot(line[:, 0], line[:, 1], color=_PATH, lw=1.5, zorder=3, label="input u(t)")
        if len(solution) <= MAX_LABELLED_AGENTS:
            texts = [f"{k}: {i}->{j}" for k, (i, j) in enumerate(solution.meetings, start=1)]
            for label in merged_labels(line[1:], texts):
                ax.annotate(label.text, (label.x, label.y), xytext=(4, -10),
                            textcoords="offset points", fontsize=7, color=_PATH)
    ax.set_aspect("equal", adjustable="datalim")
    title = "input space: meeting points"
    if solution is not None and len(solution) and _zoom_to(ax, solution.polyline(instance), pts, meet):
        title += " (zoomed to u(t))"
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("u1")
    ax.set_ylabel("u2")
    ax.legend(fontsize=7, loc="best")
    return ax


#: Zoom the input panel to the solution's path when all meeting points span more than
#: this many times the path's extent (far points would squeeze the path into a corner and
#: pile its step labels on top of each other).
ZOOM_RATIO = 3.0


def _zoom_to(ax: Axes, line: np.ndarray, pts: np.ndarray, meet: np.ndarray) -> bool:
    """Limit the view to the input path (plus a margin) when far points would hide it."""
    every = np.concatenate([line, pts[meet], np.zeros((1, 2))])
    lo, hi = line.min(axis=0), line.max(axis=0)
    path_extent = float((hi - lo).max())
    full_extent = float(np.ptp(every, axis=0).max())
    if path_extent <= 0 or full_extent <= ZOOM_RATIO * path_extent:
        return False
    centre, half = 0.5 * (lo + hi), 0.6 * path_extent
    ax.set_aspect("equal", adjustable="box")  # fixed limits: the box, not the data, adapts
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    return True


def plot_instance(instance: Instance, axes: tuple[Axes, Axes] | None = None, *,
                  solution: Solution | None = None) -> tuple[Axes, Axes]:
    """Workspace and input space side by side (see :func:`plot_workspace`,
    :func:`plot_input_space`).

    Parameters
    ----------
    instance : Instance
    axes : (Axes, Axes), optional
        The two panels; a new 10 x 5 inch figure if omitted.
    solution : Solution, optional
        Overlay a solution on both panels.

    Returns
    -------
    (Axes, Axes)
        The workspace and input-space axes.
    """
    if axes is None:
        fig = Figure(figsize=(10.0, 5.0), layout="constrained")
        axes = (fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2))
        fig.suptitle(instance.name, fontsize=11)
    work, inputs = axes
    plot_workspace(instance, work, solution=solution)
    plot_input_space(instance, inputs, solution=solution)
    return work, inputs


def save_instance_plot(instance: Instance, path: str | os.PathLike[str], *,
                       solution: Solution | None = None, dpi: int = 150) -> Path:
    """Draw :func:`plot_instance` to an image file (type from the suffix: png, svg, pdf)."""
    work, _ = plot_instance(instance, solution=solution)
    fig = work.get_figure()
    assert fig is not None
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    # No timestamps and fixed element ids in SVG/PDF output, so the same instance gives the
    # same file (diffable figures in a repository).
    vector = target.suffix.lower() in (".svg", ".pdf")
    with matplotlib.rc_context({"svg.hashsalt": "orderbench"}):
        atomic_save_figure(fig, target, dpi=dpi, metadata={"Date": None} if vector else None)
    return target
