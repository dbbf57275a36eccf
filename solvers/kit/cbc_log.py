"""The proven lower bound in a CBC log.

PuLP reports CBC's incumbent but not its bound; a time-limited run proves a bound that
only its log states.  A completed search proves its objective; a stopped one prints
``Lower bound:`` in its summary and ``best possible`` in its progress lines, rounded to a
few digits, so a printed bound is lowered by half a unit of its last digit to stay proven.
"""

from __future__ import annotations

import re

_NUMBER = r"(-?[0-9][0-9.eE+-]*)"
#: The line CBC prints when the search finished (the incumbent is optimal within the gap).
CBC_OPTIMAL_LINE = "Result - Optimal solution found"
#: The log line of a CBC search that stopped at its time limit (found a solution or not).
CBC_STOPPED_ON_TIME_LINE = "Result - Stopped on time"


def cbc_log_bound(log_text: str) -> float | None:
    """The proven lower bound in a CBC log (None when it states none)."""
    if CBC_OPTIMAL_LINE in log_text:
        done = re.findall(r"Search completed - best objective " + _NUMBER, log_text)
        if done:
            return float(done[-1])
        found = re.findall(r"Objective value:\s+" + _NUMBER, log_text)
        if found:
            return float(found[-1])
    for pattern in (r"Lower bound:\s+" + _NUMBER, r"best possible\s+" + _NUMBER):
        found = re.findall(pattern, log_text)
        if found:
            return round_down_printed(found[-1])
    return None


def round_down_printed(text: str) -> float:
    """A printed number less half a unit of its last digit (a bound rounded up would no
    longer be proven)."""
    lower = text.lower()
    mantissa = lower.split("e")[0]
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    exponent = int(lower.split("e")[1]) if "e" in lower else 0
    return float(text) - 0.5 * 10.0 ** (exponent - decimals)
