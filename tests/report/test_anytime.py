"""Anytime measures: primal gap and integral, time to target, ECDF and TTT points."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orderbench.progress import Trace, TraceKind, TracePoint
from orderbench.report.anytime import (
    gap_quartiles,
    primal_gap,
    primal_integral,
    runtime_ecdf,
    target_runs,
    time_to_target,
    time_to_target_points,
)


def inc(*pairs):
    return tuple(TracePoint(t, TraceKind.INCUMBENT, v) for t, v in pairs)


@pytest.mark.parametrize("cost, ref, gap", [(None, 1.0, 1.0), (0.0, 0.0, 0.0), (-1.0, 1.0, 1.0),
                                            (2.0, 1.0, 0.5), (1.0, 1.0, 0.0), (1.25, 1.0, 0.2)])
def test_primal_gap(cost, ref, gap):
    """Berthold's definition, in [0, 1]."""
    assert primal_gap(cost, ref) == pytest.approx(gap)


def test_primal_integral_of_a_step_function():
    """Gap 1 for 1 s, 0.5 for 1 s, 0 for 2 s over a 4 s limit: (1 + 0.5) / 4."""
    trace = inc((1.0, 2.0), (2.0, 1.0))
    assert primal_integral(trace, 1.0, 4.0) == pytest.approx(1.5 / 4)
    assert primal_integral((), 1.0, 4.0) == 1.0
    assert primal_integral(inc((0.0, 1.0)), 1.0, 4.0) == 0.0
    assert primal_integral(inc((10.0, 1.0)), 1.0, 4.0) == 1.0  # found after the limit
    with pytest.raises(ValueError):
        primal_integral(trace, 1.0, 0.0)


def test_time_to_target_and_ecdf():
    """Within 1 % at 2 s, within 5 % at 1 s, never within 0.1 %; the ECDF counts pairs."""
    trace = Trace(inc((1.0, 1.04), (2.0, 1.005)))
    assert time_to_target(trace.incumbents, 1.0, 0.05) == 1.0
    assert time_to_target(trace.incumbents, 1.0, 0.01) == 2.0
    assert time_to_target(trace.incumbents, 1.0, 0.001) is None
    runs = target_runs("a", "x", trace, 1.0) + target_runs("b", "x", Trace(), 1.0)
    ecdf = runtime_ecdf(runs, np.array([0.5, 1.0, 3.0]))
    assert ecdf["a"].tolist() == pytest.approx([0.0, 1 / 3, 2 / 3]) and ecdf["b"].tolist() == [0, 0, 0]


def test_time_to_target_points_count_failures_in_the_denominator():
    """Three runs, two reached: probabilities (i - 1/2) / 3."""
    t, p = time_to_target_points([2.0, None, 1.0])
    assert t.tolist() == [1.0, 2.0] and p.tolist() == pytest.approx([0.5 / 3, 1.5 / 3])


def test_gap_quartiles_over_time():
    """Median gap over three jobs at t = 0.5, 1.5, 3."""
    traces = [(Trace(inc((1.0, 2.0))), 1.0), (Trace(inc((1.0, 1.0))), 1.0), (Trace(), 1.0)]
    q = gap_quartiles(traces, np.array([0.5, 1.5, 3.0]))
    assert q.shape == (3, 3) and q[1].tolist() == pytest.approx([1.0, 0.5, 0.5])
    assert math.isnan(gap_quartiles([], np.array([1.0]))[1, 0])
