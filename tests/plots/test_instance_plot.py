"""The instance figure: workspace with heading arrows, input space with meeting points."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from orderbench.generate import generate
from orderbench.plots.instance import (
    plot_input_space,
    plot_instance,
    plot_workspace,
    save_instance_plot,
)
from orderbench.solution import Solution


def test_side_by_side_panels_on_one_figure():
    """plot_instance makes two panels of one figure: workspace left, input space right."""
    work, inputs = plot_instance(generate("uniform", 6, 0))
    assert work.get_figure() is inputs.get_figure()
    assert "workspace" in work.get_title() and "input space" in inputs.get_title()


def test_workspace_has_one_arrow_per_agent_along_its_heading():
    """The quiver holds one arrow per agent, pointing along (cos theta_i, sin theta_i)."""
    inst = generate("ring", 5, 2)
    ax = plot_workspace(inst)
    quiver = next(c for c in ax.collections if c.__class__.__name__ == "Quiver")
    assert quiver.N == 5
    np.testing.assert_allclose(np.arctan2(quiver.V, quiver.U), np.arctan2(
        np.sin(inst.orientations), np.cos(inst.orientations)), atol=1e-12)
    assert [t.get_text() for t in ax.texts] == [str(i) for i in range(5)]


def test_input_space_shows_every_meeting_point_and_the_origin():
    """u_0j points are labelled by j; the other u_ij are drawn; the origin is marked."""
    inst = generate("clustered", 5, 1)
    ax = plot_input_space(inst)
    offsets = np.concatenate([c.get_offsets() for c in ax.collections])
    assert len(offsets) == 10 + 1  # C(5, 2) meeting points and u = 0
    assert sorted(t.get_text() for t in ax.texts) == ["1", "2", "3", "4"]


def test_solution_overlay_draws_the_input_polyline():
    """With a solution, the input path 0 -> u_{i1 j1} -> ... is a line in input space."""
    inst = generate("paper", 4, 0)
    sol = Solution(((0, 2), (2, 1), (2, 3)))
    fig = Figure()
    axes = (fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2))
    _, inputs = plot_instance(inst, axes, solution=sol)
    line = inputs.get_lines()[0]
    np.testing.assert_allclose(line.get_xydata(), sol.polyline(inst))


def test_save_svg_is_reproducible(tmp_path):
    """Saving the same instance twice as SVG gives identical bytes (no timestamp)."""
    inst = generate("near-parallel", 6, 3)
    a = save_instance_plot(inst, tmp_path / "a.svg").read_bytes()
    b = save_instance_plot(inst, tmp_path / "b.svg").read_bytes()
    assert a == b and b"<svg" in a


def test_input_panel_zooms_to_the_solution_when_far_points_would_hide_it():
    """With a solution and meeting points far away, the input view frames the path, not them."""
    from orderbench.brute_force import brute_force

    inst = generate("uniform", 6, 1)  # one u_ij lies ~15 away, the optimal path within 0.3
    opt = brute_force(inst, "propagation").solution
    ax = plot_input_space(inst, Figure().subplots(), solution=opt)
    line = opt.polyline(inst)
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 <= line[:, 0].min() and line[:, 0].max() <= x1
    assert y0 <= line[:, 1].min() and line[:, 1].max() <= y1
    far = np.hypot(inst.meeting_points[..., 0], inst.meeting_points[..., 1]).max()
    assert max(abs(x0), abs(x1), abs(y0), abs(y1)) < far / 3
    assert "zoomed" in ax.get_title()
    # Without a solution nothing is hidden: every meeting point stays in view.
    ax = plot_input_space(inst, Figure().subplots())
    assert "zoomed" not in ax.get_title()
