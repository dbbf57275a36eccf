"""Progress reporting: only improvements kept, monotone traces, bounded thinning."""

from __future__ import annotations

import pytest

from orderbench.progress import Progress, Trace, TraceKind, TracePoint
from orderbench.solution import Solution


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_only_improvements_are_kept_with_their_time():
    """A worse or equal incumbent or a lower bound is ignored; times are since the start."""
    clock = FakeClock()
    seen = []
    p = Progress(clock, on_incumbent=lambda t, s, c: seen.append((t, c)))
    clock.t = 100.5
    assert p.incumbent(Solution.from_order([1, 2]), 3.0)
    assert not p.incumbent(Solution.from_order([2, 1]), 3.0)
    clock.t = 101.0
    assert p.incumbent(Solution.from_order([2, 1]), 2.5) and p.bound(1.0)
    assert not p.bound(0.5) and not p.bound(float("nan")) and not p.incumbent(Solution(()), float("inf"))
    tr = p.trace()
    assert [(q.time_s, q.kind, q.value) for q in tr.points] == [
        (0.5, TraceKind.INCUMBENT, 3.0), (1.0, TraceKind.INCUMBENT, 2.5), (1.0, TraceKind.BOUND, 1.0)]
    assert p.best_solution == Solution.from_order([2, 1]) and seen == [(0.5, 3.0), (1.0, 2.5)]


def test_incumbent_must_be_a_solution():
    """A bare list is a TypeError (the harness verifies Solutions only)."""
    with pytest.raises(TypeError, match="takes a Solution"):
        Progress().incumbent([(0, 1)], 1.0)


def test_thinning_keeps_first_last_and_monotonicity():
    """10,000 improvements thin to at most 200 per kind, first and last kept, still monotone."""
    pts = [TracePoint(0.001 * (k + 1), TraceKind.INCUMBENT, 1000.0 - k) for k in range(10_000)]
    pts += [TracePoint(0.5, TraceKind.BOUND, 1.0)]
    thin = Trace(tuple(sorted(pts, key=lambda p: p.time_s))).thinned(200)
    inc = thin.incumbents
    assert len(inc) <= 200 and inc[0] == pts[0] and inc[-1] == pts[9_999]
    assert all(a.time_s <= b.time_s and a.value >= b.value for a, b in zip(inc, inc[1:]))
    assert thin.bounds == (pts[-1],)
    short = Trace(tuple(pts[:5]))
    assert short.thinned(200) == short


def test_json_round_trip_and_bad_rows():
    """to_list / from_list are inverse; a malformed row is named."""
    tr = Trace((TracePoint(0.1, TraceKind.INCUMBENT, 2.0), TracePoint(0.2, TraceKind.BOUND, 1.0)))
    assert Trace.from_list(tr.to_list()) == tr
    with pytest.raises(ValueError, match="trace row 1"):
        Trace.from_list([[0.1, "incumbent", 2.0], [0.2, "guess", 1.0]])
