"""Figure functions of the systems: they draw on given axes and handle failure results."""

from __future__ import annotations

import pytest
from matplotlib.figure import Figure

from orderbench.generate import generate
from orderbench.plots.collision import plot_collision
from orderbench.plots.gathering import plot_gathering
from orderbench.plots.unicycle import plot_unicycle
from orderbench.systems.collision import plan_collision_free_input
from orderbench.systems.gathering import gather
from orderbench.systems.unicycle import order_without_propagation


def test_plot_gathering_uses_given_axes():
    """plot_gathering draws both discs on the axes it is given."""
    ax = Figure().add_subplot()
    assert plot_gathering(gather(generate("paper", 4, 0)), ax) is ax
    assert len(ax.patches) == 3  # r0 disc, filled r disc, r outline


def test_plot_collision_without_a_path():
    """A failed plan still draws the discs and names the status."""
    res = plan_collision_free_input(generate("paper", 4, 0), 0.2, [0, 0], [1, 1])
    _work, space = plot_collision(res)
    assert not res.found
    assert str(res.status) in space.get_title()
    assert len(space.patches) == len(res.discs)


def test_plot_unicycle_several_tours_and_empty():
    """Several tours share one axes (one legend entry each); an empty list is an error."""
    inst = generate("paper", 4, 0)
    tours = [order_without_propagation(inst, r) for r in (0.02, 0.1)]
    ax = plot_unicycle(tours)
    assert len(ax.get_legend().get_texts()) == 2
    with pytest.raises(ValueError):
        plot_unicycle([])
