"""The kit's option validation: canonical values in, one-line ValueErrors naming the solver
and the option out."""

from __future__ import annotations

import math

import pytest

from orderbench.solvers.kit import options


def test_choice_accepts_only_listed_strings():
    """choice returns a listed value and names the choices otherwise."""
    assert options.choice("milp", "formulation", "flow", ["mtz", "flow"]) == "flow"
    for bad in ("dfj", None, 3):
        with pytest.raises(ValueError, match="milp: formulation must be one of mtz, flow, got"):
            options.choice("milp", "formulation", bad, ["mtz", "flow"])


def test_flag_refuses_strings_and_numbers():
    """Only True and False are flags: "false" would otherwise be truthy."""
    assert options.flag("greedy", "reoptimise_informers", False) is False
    for bad in ("false", 0, 1, None):
        with pytest.raises(ValueError, match="greedy: reoptimise_informers must be true or false"):
            options.flag("greedy", "reoptimise_informers", bad)


def test_integer_takes_integral_values_at_or_above_the_minimum():
    """3 and 3.0 are 3; 2.5, True, "3" and values below the minimum are refused."""
    assert options.integer("x", "threads", 3, minimum=1) == 3
    assert options.integer("x", "threads", 3.0, minimum=1) == 3
    for bad in (2.5, True, "3", math.inf, None):
        with pytest.raises(ValueError, match="x: threads must be an integer >= 1"):
            options.integer("x", "threads", bad, minimum=1)
    with pytest.raises(ValueError, match="x: threads must be >= 1, got 0"):
        options.integer("x", "threads", 0, minimum=1)
    assert options.optional_integer("x", "max_kicks", None, minimum=0) is None
    assert options.optional_integer("x", "max_kicks", 0, minimum=0) == 0


def test_number_checks_finiteness_and_range():
    """number returns a float inside the range, exclusive minimum when asked."""
    assert options.number("x", "share", 0.5, minimum=0.0, maximum=1.0) == 0.5
    assert options.number("x", "share", 1, minimum=0.0, maximum=1.0) == 1.0
    with pytest.raises(ValueError, match=r"x: share must be >= 0 and <= 1, got 1.5"):
        options.number("x", "share", 1.5, minimum=0.0, maximum=1.0)
    with pytest.raises(ValueError, match=r"x: warm_start_time_s must be > 0, got 0"):
        options.number("x", "warm_start_time_s", 0, minimum=0.0, minimum_exclusive=True)
    for bad in (math.nan, math.inf, "1", True):
        with pytest.raises(ValueError, match="x: share must be a finite number"):
            options.number("x", "share", bad)
    assert options.optional_number("x", "warm_start_time_s", None, minimum=0.0) is None
