"""Validation of solver options, with one-line messages naming the solver and the option.

A solver's constructor only stores its options (the contract of
:mod:`orderbench.solver_api`); its ``_solve`` passes each through one of these functions
before use.  Values arrive from Python or from the CLI's ``--option key=JSON``, so a
boolean written as the string ``"false"`` or a count written as ``2.5`` must be refused
rather than silently taken as true or truncated.  Every function returns the value in its
canonical type or raises ``ValueError("<solver>: <option> must be ..., got <value>")``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable


def choice(solver: str, option: str, value: object, allowed: Iterable[str]) -> str:
    """``value`` if it is one of ``allowed`` (strings)."""
    names = tuple(allowed)
    if not isinstance(value, str) or value not in names:
        raise ValueError(f"{solver}: {option} must be one of {', '.join(names)}, got {value!r}")
    return value


def flag(solver: str, option: str, value: object) -> bool:
    """``value`` if it is a boolean (``True``/``False``, not a string or a number)."""
    if not isinstance(value, bool):
        raise ValueError(f"{solver}: {option} must be true or false, got {value!r}")
    return value


def integer(solver: str, option: str, value: object, *, minimum: int) -> int:
    """``value`` as an int if it is an integer >= ``minimum`` (an integral float is taken,
    a boolean is not)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{solver}: {option} must be an integer >= {minimum}, got {value!r}")
    if isinstance(value, numbers.Integral):
        number = int(value)
    elif math.isfinite(float(value)) and float(value).is_integer():
        number = int(float(value))
    else:
        raise ValueError(f"{solver}: {option} must be an integer >= {minimum}, got {value!r}")
    if number < minimum:
        raise ValueError(f"{solver}: {option} must be >= {minimum}, got {value!r}")
    return number


def optional_integer(solver: str, option: str, value: object, *, minimum: int) -> int | None:
    """None, or ``value`` checked by :func:`integer`."""
    return None if value is None else integer(solver, option, value, minimum=minimum)


def number(solver: str, option: str, value: object, *, minimum: float = -math.inf,
           maximum: float = math.inf, minimum_exclusive: bool = False) -> float:
    """``value`` as a float if it is a finite number in the range (``minimum`` excluded when
    ``minimum_exclusive``)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{solver}: {option} must be a finite number, got {value!r}")
    x = float(value)
    low_ok = x > minimum if minimum_exclusive else x >= minimum
    if not low_ok or x > maximum:
        low = f"> {minimum:g}" if minimum_exclusive else f">= {minimum:g}"
        rule = low if maximum == math.inf else f"{low} and <= {maximum:g}"
        raise ValueError(f"{solver}: {option} must be {rule}, got {value!r}")
    return x


def optional_number(solver: str, option: str, value: object, *, minimum: float = -math.inf,
                    maximum: float = math.inf, minimum_exclusive: bool = False) -> float | None:
    """None, or ``value`` checked by :func:`number`."""
    if value is None:
        return None
    return number(solver, option, value, minimum=minimum, maximum=maximum,
                  minimum_exclusive=minimum_exclusive)
