"""The kit's Deadline: remaining time, expiry, reserve and sub-deadlines, on a fake clock."""

from __future__ import annotations

import math
import time

import pytest

from orderbench.solvers.kit.deadline import MONOTONIC_CLOCK, Deadline


class FakeClock:
    """A clock the test moves by hand (no sleeping, no dependence on machine load)."""

    def __init__(self, now: float = 1000.0) -> None:
        self.now = now

    def __call__(self) -> float:
        return self.now

    def advance(self, seconds: float) -> None:
        self.now += seconds


def test_remaining_elapsed_and_expired_follow_the_clock():
    """A 2 s deadline: 2 s left at once, 0.5 s left after 1.5 s, expired at 2 s."""
    clock = FakeClock()
    d = Deadline(2.0, clock=clock)
    assert d.remaining_s() == pytest.approx(2.0) and d.elapsed_s() == 0.0 and not d.expired()
    clock.advance(1.5)
    assert d.remaining_s() == pytest.approx(0.5) and d.elapsed_s() == pytest.approx(1.5)
    assert not d.expired()
    clock.advance(0.5)
    assert d.expired()
    clock.advance(1.0)
    assert d.remaining_s() == pytest.approx(-1.0) and d.expired()


def test_reserve_is_a_capped_share_of_the_limit():
    """reserve_share keeps back share * limit, at most max_reserve_s, from remaining_s."""
    clock = FakeClock()
    assert Deadline(10.0, reserve_share=0.03, clock=clock).remaining_s() == pytest.approx(9.7)
    capped = Deadline(100.0, reserve_share=0.5, max_reserve_s=1.0, clock=clock)
    assert capped.remaining_s() == pytest.approx(99.0)
    assert capped.reserve_s == pytest.approx(1.0)


def test_sub_deadline_never_ends_after_its_parent():
    """A stage's own limit is cut to what the parent has left."""
    clock = FakeClock()
    parent = Deadline(5.0, clock=clock)
    clock.advance(4.0)
    stage = parent.sub(10.0)
    assert stage.remaining_s() == pytest.approx(1.0)
    short = parent.sub(0.25)
    assert short.remaining_s() == pytest.approx(0.25)
    clock.advance(0.5)
    assert short.expired() and not parent.expired()


def test_sub_deadline_by_share_of_the_remaining_time():
    """share=0.1 of 8 s left is 0.8 s, measured from the moment sub is called."""
    clock = FakeClock()
    parent = Deadline(10.0, clock=clock)
    clock.advance(2.0)
    stage = parent.sub(share=0.1)
    assert stage.remaining_s() == pytest.approx(0.8)
    assert stage.elapsed_s() == 0.0


def test_sub_of_an_expired_deadline_is_expired():
    """Once the parent has passed, every sub-deadline is expired from the start."""
    clock = FakeClock()
    parent = Deadline(1.0, clock=clock)
    clock.advance(3.0)
    assert parent.sub(5.0).expired() and parent.sub(share=1.0).expired()


@pytest.mark.parametrize("bad", [-1.0, math.nan, math.inf])
def test_invalid_limits_are_refused(bad):
    """Negative or non-finite budgets are a ValueError naming time_limit_s."""
    with pytest.raises(ValueError, match="time_limit_s"):
        Deadline(bad)
    with pytest.raises(ValueError, match="time_limit_s"):
        Deadline(1.0).sub(bad)


def test_sub_takes_exactly_one_of_limit_and_share():
    """sub() with neither or both arguments, or a share outside [0, 1], is a ValueError."""
    d = Deadline(1.0, clock=FakeClock())
    with pytest.raises(ValueError, match="exactly one"):
        d.sub()
    with pytest.raises(ValueError, match="exactly one"):
        d.sub(1.0, share=0.5)
    with pytest.raises(ValueError, match="share"):
        d.sub(share=1.5)


def test_the_default_clock_is_monotonic():
    """Deadlines run on a clock that never jumps with the system time."""
    assert MONOTONIC_CLOCK is time.perf_counter
    assert time.get_clock_info("perf_counter").monotonic
    assert Deadline(0.0).expired()
    assert not Deadline(3600.0).expired()
