"""Exceptions with messages meant for the person at the terminal.

The CLI turns every :class:`OrderbenchError` into one line on stderr and a non-zero
exit status; anything else is a bug and keeps its traceback.
"""

from __future__ import annotations


class OrderbenchError(Exception):
    """Base class of errors that carry a complete, user-facing message."""

    exit_status = 2


class InstanceFileError(OrderbenchError, ValueError):
    """An instance (or solution) file cannot be read: the message names file and field."""

    def __init__(self, path: str, field: str | None, problem: str) -> None:
        self.path = str(path)
        self.field = field
        self.problem = problem
        where = f"{self.path}: field '{field}'" if field else self.path
        super().__init__(f"{where}: {problem}")


class SolverNotFoundError(OrderbenchError, KeyError):
    """No registered solver has the requested name (for the requested problem)."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class InstanceTooLargeError(OrderbenchError):
    """A solver refuses an instance it cannot hold in memory or time."""
