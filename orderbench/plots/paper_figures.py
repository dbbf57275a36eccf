"""The paper's Figs. 1-7 regenerated from the ``paper`` family instance.

:func:`write_paper_figures` writes ``fig1_global_frame.png`` ... ``fig7_unicycles.png``:

1. two agents following one path in a *global* frame keep their relative location;
2. the same path in *local* frames changes it, and a straight input to ``u_01`` makes
   the two agents meet at ``xhat_01``;
3. the optimum without propagation (exhaustive, :func:`orderbench.brute_force`);
4. the optimum with propagation (exhaustive);
5. gathering: the smallest disc before and after the optimal input (SOCP);
6. a shortest collision-free input among the pairs' collision discs;
7. unicycles with a minimum turning radius: two agents meeting along different paths,
   at the same place but with different final headings.

Everything is drawn on :class:`matplotlib.figure.Figure` objects (Agg rendering, no
window, no pyplot state).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from orderbench.brute_force import brute_force
from orderbench.generate import generate
from orderbench.instance import Instance
from orderbench.instance_io import atomic_save_figure
from orderbench.plots.collision import plot_collision
from orderbench.plots.gathering import plot_gathering
from orderbench.plots.instance import plot_instance
from orderbench.plots.unicycle import plot_unicycle
from orderbench.systems.collision import collision_discs, plan_collision_free_input
from orderbench.systems.dubins import paths_to_point
from orderbench.systems.gathering import gather
from orderbench.systems.tangent_graph import segments_free
from orderbench.systems.unicycle import build_tour

FIGURE_NAMES = ("fig1_global_frame", "fig2_local_frames", "fig3_no_propagation",
                "fig4_propagation", "fig5_gathering", "fig6_collision_free", "fig7_unicycles")


def _demo_curve(scale: float, samples: int = 120) -> np.ndarray:
    """A gently curved input u(t), t in [0, 1], from the origin."""
    t = np.linspace(0.0, 1.0, samples)
    return scale * np.column_stack([t, 0.35 * np.sin(math.pi * t)])


def _draw_pair(ax: Axes, paths: np.ndarray, title: str) -> None:
    """Two agents' paths (m, 2, 2) with the segment between them at a few moments."""
    for i, color in ((0, "tab:red"), (1, "tab:blue")):
        ax.plot(paths[:, i, 0], paths[:, i, 1], color=color, lw=1.4, label=f"agent {i}")
        ax.plot(*paths[0, i], "o", color=color, mec="k")
    for k in np.linspace(0, len(paths) - 1, 5).astype(int):
        ax.plot(paths[k, :, 0], paths[k, :, 1], color="0.5", lw=0.7, ls="--")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x (workspace)")
    ax.set_ylabel("y (workspace)")
    ax.legend(fontsize=7)


def _figure_global_frame(instance: Instance) -> Figure:
    fig = Figure(figsize=(5.0, 4.5), layout="constrained")
    ax = fig.add_subplot()
    x = instance.positions[:2]
    u = _demo_curve(float(np.hypot(*(x[1] - x[0]))) * 2)
    paths = x[None, :, :] + u[:, None, :]
    _draw_pair(ax, paths, "Fig. 1: one path in a global frame: the agents keep formation")
    return fig


def _figure_local_frames(instance: Instance) -> Figure:
    fig = Figure(figsize=(10.0, 4.5), layout="constrained")
    a, b = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    two = Instance.from_arrays(instance.positions[:2], instance.orientations[:2])
    u = _demo_curve(float(np.hypot(*(two.positions[1] - two.positions[0]))) * 2)
    _draw_pair(a, two.positions_at(u), "Fig. 2(a): the same path in local frames")
    meet = two.meeting_point(0, 1)
    line = np.linspace(0.0, 1.0, 60)[:, None] * meet[None, :]
    _draw_pair(b, two.positions_at(line), "Fig. 2(b): the input u_01 makes them meet")
    place = two.meeting_place(0, 1)
    b.plot(*place, "kx", ms=10, label="xhat_01")
    b.legend(fontsize=7)
    return fig


def _figure_optimum(instance: Instance, problem: str, title: str) -> Figure:
    best = brute_force(instance, problem)
    work, _ = plot_instance(instance, solution=best.solution)
    fig = work.get_figure()
    assert fig is not None
    fig.suptitle(f"{title}: cost {best.cost:.4f} (exhaustive)", fontsize=11)
    return fig


def _collision_case(instance: Instance):
    """Start at u = 0 and a goal behind a collision disc, so the path must bend."""
    x = instance.positions
    gap = min(math.hypot(*(x[i] - x[j])) for i in range(instance.n) for j in range(i))
    rho = 0.3 * gap
    discs = collision_discs(instance, rho)
    centres = np.array([d.centre for d in discs])
    radii = np.array([d.radius for d in discs])
    best = None
    typical = float(np.median(np.hypot(centres[:, 0], centres[:, 1])))
    for d in discs:
        norm = float(np.hypot(*d.centre))
        if norm == 0 or d.radius > 2.0 * norm:
            continue
        goal = d.centre * (1.0 + 1.5 * d.radius / norm)
        free_goal = all(math.hypot(*(goal - c)) > r for c, r in zip(centres, radii))
        if free_goal and not segments_free(np.zeros((1, 2)), goal[None], centres, radii)[0]:
            result = plan_collision_free_input(instance, rho, [0.0, 0.0], goal)
            # Show the goal whose shortest path detours most (relative to the straight line).
            # Keep the figure legible: no goals far beyond the typical meeting point.
            if float(np.hypot(*goal)) > 3.0 * typical:
                continue
            detour = result.length - float(np.hypot(*goal)) if result.found else 0.0
            if result.found and (best is None or detour > best[0]):
                best = (detour, result)
    if best is not None:
        return best[1]
    return plan_collision_free_input(instance, rho, [0.0, 0.0], centres[0] * 3.0)


def _figure_unicycles(instance: Instance) -> Figure:
    best = brute_force(instance, "no-propagation")
    assert best.solution is not None
    j = best.solution.informees[0]
    pair = Instance.from_arrays(instance.positions[[0, j]], instance.orientations[[0, j]],
                                name=f"{instance.name}: agents 0 and {j}")
    target = pair.meeting_point(0, 1)
    rho = 0.45 * float(np.hypot(*target))
    tours = [build_tour(pair, rho, [1], [path]) for path in paths_to_point(target, rho)[:3]]
    ax = plot_unicycle(tours, agent_labels=["0", str(j)])
    fig = ax.get_figure()
    assert fig is not None
    fig.suptitle("Fig. 7: unicycles meet at the same place;\nthe final headings depend on the path",
                 fontsize=10)
    return fig


def write_paper_figures(out_dir: str | os.PathLike[str], instance: Instance | None = None,
                        fmt: str = "png", dpi: int = 150) -> list[Path]:
    """Draw Figs. 1-7 and write them to ``out_dir`` (created if needed).

    Parameters
    ----------
    out_dir : path
    instance : Instance, optional
        Defaults to ``generate("paper", 4, 0)``.
    fmt : str
        Image format (file suffix): png, svg or pdf.
    dpi : int

    Returns
    -------
    list of Path
        The files written, in figure order.
    """
    inst = generate("paper", 4, 0) if instance is None else instance
    target = Path(out_dir)
    target.mkdir(parents=True, exist_ok=True)
    gathering_ax = plot_gathering(gather(inst))
    gathering_fig = gathering_ax.get_figure()
    assert gathering_fig is not None
    gathering_fig.suptitle("Fig. 5: gathering: the input that packs the agents into the "
                           "smallest disc", fontsize=10)
    work, _ = plot_collision(_collision_case(inst))
    collision_fig = work.get_figure()
    assert collision_fig is not None
    collision_fig.suptitle("Fig. 6: a shortest collision-free input", fontsize=11)
    figures = [
        _figure_global_frame(inst),
        _figure_local_frames(inst),
        _figure_optimum(inst, "no-propagation", "Fig. 3: without propagation"),
        _figure_optimum(inst, "propagation", "Fig. 4: with propagation"),
        gathering_fig,
        collision_fig,
        _figure_unicycles(inst),
    ]
    written = []
    for name, fig in zip(FIGURE_NAMES, figures):
        assert fig is not None
        path = target / f"{name}.{fmt}"
        # No timestamps in vector output, so regenerating gives the same file.
        atomic_save_figure(fig, path, dpi=dpi, metadata=None if fmt == "png" else {"Date": None})
        written.append(path)
    return written
