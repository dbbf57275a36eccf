"""Range checks of the numeric command-line options, shared by every sub-command.

argparse turns ``--time-limit 1e300`` into a float and ``--seeds 100000000`` into an int
without complaint; what the library later does with them (an overflowing deadline, a
matrix of a hundred million jobs, a seed SQLite cannot store) is a traceback or a hang.
These checks run right after parsing, so a value out of range is one line naming the flag
(exit status 2), before anything is started or written.
"""

from __future__ import annotations

import math

from orderbench.errors import OrderbenchError

#: The longest time limit or grace period accepted: one week (a deadline the clocks,
#: ``time.sleep`` and JSON all hold exactly).
MAX_SECONDS = 7 * 24 * 3600.0
#: Seeds are stored as SQLite INTEGER (signed 64 bits).
MAX_SEED = 2**63 - 1
#: Seeds per job of one run: more is a typo, not an experiment.
MAX_SEEDS_PER_RUN = 10_000
#: Instances one ``generate`` call writes.
MAX_GENERATE_COUNT = 100_000
#: Resolution of a PNG figure (at 1200 dpi a figure is already ~100 megapixels).
MAX_DPI = 1200
#: Worker processes of one local run: each is a Python interpreter with numpy loaded, so
#: more than this is a typo (a cluster is what ``--executor dask`` is for).
MAX_WORKERS = 1024
#: Timed repetitions per calibration kernel (each takes about 0.1 s).
MAX_CALIBRATION_REPEATS = 1000


class ArgumentRangeError(OrderbenchError):
    """A numeric option outside its range; the message names the flag."""

    exit_status = 2


def check_seconds(value: float | None, flag: str, *, allow_zero: bool = False,
                  maximum: float = MAX_SECONDS) -> float | None:
    """``value`` if it is a finite number of seconds in range (``> 0``, or ``>= 0`` with
    ``allow_zero``, and at most ``maximum``); None passes through.

    Raises
    ------
    ArgumentRangeError
        NaN, infinite, negative (or zero), or above ``maximum``.

    Examples
    --------
    >>> check_seconds(10.0, "--time-limit")
    10.0
    >>> check_seconds(1e300, "--time-limit")
    Traceback (most recent call last):
    ...
    orderbench.cli.arguments.ArgumentRangeError: --time-limit must be a positive number of seconds in (0, 604800], got 1e+300
    """
    if value is None:
        return None
    kind = "a number of seconds in [0" if allow_zero else "a positive number of seconds in (0"
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0) and value <= maximum
    if not ok:
        raise ArgumentRangeError(f"{flag} must be {kind}, {maximum:g}], got {value:g}")
    return float(value)


def check_int(value: int | None, flag: str, *, minimum: int, maximum: int) -> int | None:
    """``value`` if ``minimum <= value <= maximum``; None passes through.

    Raises
    ------
    ArgumentRangeError
        Out of range (the message gives the range).
    """
    if value is None:
        return None
    if not minimum <= value <= maximum:
        shown = str(value) if abs(value) < 10**30 else f"a {len(str(abs(value)))}-digit number"
        raise ArgumentRangeError(f"{flag} must be an integer in [{minimum}, {maximum}], "
                                 f"got {shown}")
    return int(value)


def check_patterns(patterns: list[str], flag: str) -> list[str]:
    """File or glob patterns, none of them empty (``''`` would match the current folder).

    Raises
    ------
    ArgumentRangeError
        A pattern is empty or only spaces.
    """
    for pattern in patterns:
        if not pattern.strip():
            raise ArgumentRangeError(f"{flag}: an empty path or pattern matches nothing; "
                                     "name files, folders or globs")
    return patterns
