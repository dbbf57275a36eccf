"""Exceptions with messages meant for the person at the terminal.

The CLI turns every :class:`OrderbenchError` into one line on stderr and a non-zero
exit status; anything else is a bug and keeps its traceback.

Library code names what it was given in the library's own terms (a file and its field, a
parameter of a function); front ends rephrase that in theirs.  :class:`ParameterError`
carries the parameter's name apart from the message, so the CLI can say ``--time-limit``
where the library says ``time_limit_s``.
"""

from __future__ import annotations


class OrderbenchError(Exception):
    """Base class of errors that carry a complete, user-facing message."""

    exit_status = 2


class FieldError(OrderbenchError, ValueError):
    """A document (a file, or a dict read from one) has a missing or bad field.

    Parameters
    ----------
    path : str
        Where the document came from: a file name, or a description such as
        ``"solve record"``.
    field : str or None
        The field at fault; None when the document as a whole is bad.
    problem : str
        What is wrong, as a phrase (``"is missing"``, ``"must be a number, got 'x'"``).
    """

    def __init__(self, path: str, field: str | None, problem: str) -> None:
        self.path = str(path)
        self.field = field
        self.problem = problem
        where = f"{self.path}: field '{field}'" if field else self.path
        super().__init__(f"{where}: {problem}")


class InstanceFileError(FieldError):
    """An instance (or solution) file cannot be read: the message names file and field."""


class RecordError(FieldError):
    """A solve record (docs/spec.md §5) cannot be read back: the message names its source and field."""


class ParameterError(OrderbenchError, ValueError):
    """A library function got an argument it cannot use; the message names the parameter.

    Parameters
    ----------
    parameter : str
        The parameter's name in the library (``time_limit_s``, ``workers``, ``options``).
    detail : str
        What is wrong with it (``"must be at least 1, got 0"``).
    item : str, optional
        The entry of a collection argument at fault (a solver name in ``options``, one
        pattern of ``patterns``).

    Examples
    --------
    >>> err = ParameterError("workers", "must be at least 1, got 0")
    >>> str(err)
    'workers must be at least 1, got 0'
    >>> err.phrased("--workers")
    '--workers must be at least 1, got 0'
    >>> err = ParameterError("options", "no solver of this run is called 'x'", item="x")
    >>> str(err)
    "options 'x': no solver of this run is called 'x'"
    >>> err.phrased("--option")
    "--option x: no solver of this run is called 'x'"
    """

    def __init__(self, parameter: str, detail: str, *, item: str | None = None) -> None:
        self.parameter = parameter
        self.detail = detail
        self.item = item
        super().__init__(self._message(parameter, repr(item) if item is not None else None))

    def _message(self, name: str, item: str | None) -> str:
        return f"{name} {self.detail}" if item is None else f"{name} {item}: {self.detail}"

    def phrased(self, name: str) -> str:
        """The same message with the parameter called ``name`` (a front end's own word)."""
        return self._message(name, self.item)


class SolverNotFoundError(OrderbenchError, KeyError):
    """No registered solver has the requested name (for the requested problem)."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class InstanceTooLargeError(OrderbenchError):
    """A solver refuses an instance it cannot hold in memory or time."""
