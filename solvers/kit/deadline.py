"""The wall-clock budget of one solve.

A solver gets ``time_limit_s`` and must return within it, model building and result
conversion included.  :class:`Deadline` fixes the end on a monotonic clock when the solve
starts (so later stages cannot each restart the clock), keeps an optional reserve for the
work done after the search stops, and hands a stage of the solve a sub-deadline that never
ends after its parent.  The clock is injectable so that tests can drive it without sleeping.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

#: The default clock: monotonic (never jumps with the system time) and of high resolution.
MONOTONIC_CLOCK: Callable[[], float] = time.perf_counter


class Deadline:
    """A fixed end time on a monotonic clock.

    Parameters
    ----------
    time_limit_s : float
        Budget from now, in seconds (>= 0).
    reserve_share : float
        Share of the budget (at most ``max_reserve_s``) kept back for the work a solver does
        after its search stops (a final exact informer choice, building the result), so that
        the whole call stays within ``time_limit_s``; ``remaining_s`` excludes it.
    max_reserve_s : float
        Cap on that reserve, in seconds.
    clock : callable, optional
        Returns the current time in seconds; monotonic.  Default :data:`MONOTONIC_CLOCK`.

    Raises
    ------
    ValueError
        If ``time_limit_s`` is negative or not finite, or the reserve arguments are negative.
    """

    def __init__(self, time_limit_s: float, *, reserve_share: float = 0.0,
                 max_reserve_s: float = 1.0, clock: Callable[[], float] = MONOTONIC_CLOCK) -> None:
        limit = float(time_limit_s)
        if not math.isfinite(limit) or limit < 0:
            raise ValueError(f"time_limit_s must be a finite number >= 0, got {time_limit_s!r}")
        if reserve_share < 0 or max_reserve_s < 0:
            raise ValueError("reserve_share and max_reserve_s must be >= 0, "
                             f"got {reserve_share!r} and {max_reserve_s!r}")
        self._clock = clock
        self.start_s = clock()
        self.time_limit_s = limit
        self.reserve_s = min(float(max_reserve_s), float(reserve_share) * limit)
        self.end_s = self.start_s + limit - self.reserve_s

    def remaining_s(self) -> float:
        """Seconds left before the end (negative once it has passed)."""
        return self.end_s - self._clock()

    def expired(self) -> bool:
        """The end has been reached."""
        return self._clock() >= self.end_s

    def elapsed_s(self) -> float:
        """Seconds since the deadline was created."""
        return self._clock() - self.start_s

    def sub(self, time_limit_s: float | None = None, *, share: float | None = None) -> Deadline:
        """A deadline for one stage: ``time_limit_s`` from now, or ``share`` of what is left,
        but never later than this deadline's end.

        Parameters
        ----------
        time_limit_s : float, optional
            The stage's own budget in seconds.
        share : float, optional
            Fraction (0 to 1) of the remaining time; exactly one of the two is given.
        """
        if (time_limit_s is None) == (share is None):
            raise ValueError("Deadline.sub takes exactly one of time_limit_s and share")
        left = max(0.0, self.remaining_s())
        if share is not None:
            if not 0.0 <= share <= 1.0:
                raise ValueError(f"share must be between 0 and 1, got {share!r}")
            wanted = share * left
        else:
            wanted = float(time_limit_s)  # type: ignore[arg-type]
            if not math.isfinite(wanted) or wanted < 0:
                raise ValueError(f"time_limit_s must be a finite number >= 0, got {time_limit_s!r}")
        return Deadline(min(wanted, left), clock=self._clock)

    def __repr__(self) -> str:
        return f"Deadline(time_limit_s={self.time_limit_s!r}, remaining_s={self.remaining_s():.3f})"
