"""A solution drawn as in the paper's Figs. 3-4.

Left panel: the common input ``u(t)``, a polyline from the origin through the meeting
points ``u_ij`` in visiting order.  Right panel: the path every agent takes in the
workspace under that input (``x_i + R(theta_i) u(t)``), its start and heading, and the
places ``xhat_ij`` where the meetings happen, numbered by step.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from orderbench.errors import InstanceFileError
from orderbench.instance import Instance
from orderbench.instance_io import atomic_save_figure, read_instance, read_solution_meetings
from orderbench.plots.instance import agent_colours
from orderbench.plots.labels import merged_labels
from orderbench.problems import ProblemKind
from orderbench.solution import Solution
from orderbench.verify import InvalidSolutionError, verify


def plot_input_polyline(instance: Instance, solution: Solution, ax: Axes) -> Axes:
    """The input polyline in u-space with each meeting point labelled ``k: i→j``."""
    poly = solution.polyline(instance)
    ax.plot(poly[:, 0], poly[:, 1], "-", color="0.3", lw=1.5, zorder=1)
    ax.plot([0], [0], "ks", ms=6, zorder=3, label="start u = 0")
    for k in range(1, len(solution.meetings) + 1):
        u = poly[k]
        ax.plot(u[0], u[1], "o", color="tab:red", ms=6, zorder=3,
                label="meeting point u_ij (step: informer→informee)" if k == 1 else None)
    texts = [f"{k}: {i}→{j}" for k, (i, j) in enumerate(solution.meetings, start=1)]
    for label in merged_labels(poly[1:], texts):  # nearly coincident points: one label
        ax.annotate(label.text, (label.x, label.y), textcoords="offset points", xytext=(5, 5),
                    fontsize=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("u₁")
    ax.set_ylabel("u₂")
    ax.set_title("input u(t)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    return ax


def plot_agent_paths(instance: Instance, solution: Solution, ax: Axes,
                     samples_per_leg: int = 32) -> Axes:
    """Every agent's workspace path under the solution's input, meetings marked."""
    poly = solution.polyline(instance)
    paths = instance.positions_along(poly, samples_per_leg)  # (m, n, 2)
    colors = agent_colours(instance.n)
    span = float(np.ptp(paths.reshape(-1, 2), axis=0).max()) if paths.size else 1.0
    arrow = 0.06 * (span if span > 0 else 1.0)
    for i in range(instance.n):
        ax.plot(paths[:, i, 0], paths[:, i, 1], "-", color=colors[i], lw=1.2, alpha=0.85)
        x, th = instance.positions[i], instance.orientations[i]
        ax.plot(x[0], x[1], "o", color=colors[i], ms=7, mec="k")
        ax.arrow(x[0], x[1], arrow * np.cos(th), arrow * np.sin(th), color=colors[i],
                 width=arrow * 0.05, length_includes_head=True)
        ax.annotate(str(i), x, textcoords="offset points", xytext=(-10, -12), fontsize=9,
                    color=colors[i], weight="bold")
    places = np.array([instance.meeting_place(i, j) for i, j in solution.meetings]).reshape(-1, 2)
    for place in places:
        ax.plot(place[0], place[1], "*", color="k", ms=11, zorder=4)
    for label in merged_labels(places, [str(k) for k in range(1, len(places) + 1)], separator=","):
        ax.annotate(label.text, (label.x, label.y), textcoords="offset points", xytext=(6, 4),
                    fontsize=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    # Short enough to fit over a half-width panel (the longer wording was clipped).
    ax.set_title("agent paths (● start, ★ meeting k)")
    ax.grid(True, alpha=0.3)
    return ax


def solution_figure(instance: Instance, problem: str | ProblemKind, meetings: Any) -> Figure:
    """The two-panel figure of a verified solution.

    Raises
    ------
    InvalidSolutionError
        The meetings break a rule of the problem (nothing is drawn).
    """
    kind = str(ProblemKind(problem))
    verdict = verify(instance, kind, meetings)
    if not verdict.ok:
        raise InvalidSolutionError(verdict.violation)
    solution = Solution.from_pairs(meetings)
    fig = Figure(figsize=(11, 5), layout="constrained")
    left, right = fig.subplots(1, 2)
    plot_input_polyline(instance, solution, left)
    plot_agent_paths(instance, solution, right)
    fig.suptitle(f"{instance.name}: {kind}, cost {verdict.cost:.6g} (verified)")
    return fig


def _result_problem(path: Path) -> str | None:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None  # read_solution_meetings reports the file's problem precisely
    return doc.get("problem") if isinstance(doc, dict) else None


def save_solution_figure(instance_path: str | os.PathLike[str], result_path: str | os.PathLike[str],
                         out: str | os.PathLike[str], problem: str | None = None) -> Path:
    """Read an instance and a solve-result file, draw the solution, save it to ``out``.

    Raises
    ------
    InstanceFileError
        Unreadable files, or no problem given and none in the result file.
    InvalidSolutionError
        The solution does not verify.
    """
    instance = read_instance(instance_path)
    meetings = read_solution_meetings(result_path)
    kind = problem or _result_problem(Path(result_path))
    if kind is None:
        raise InstanceFileError(str(result_path), "problem", "is missing; give --problem")
    try:
        kind = str(ProblemKind(kind))
    except ValueError:
        raise InstanceFileError(str(result_path), "problem", f"unknown problem {kind!r}") from None
    fig = solution_figure(instance, kind, meetings)
    out_path = Path(out)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    atomic_save_figure(fig, out_path, dpi=120)
    return out_path
