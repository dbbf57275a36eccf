"""A solver's options as the user sees them: name, type, default, one line of meaning.

The solver protocol makes a solver's options its constructor's keyword arguments
(``docs/spec.md`` and ``docs/plugins.md``), so the constructor signature is the one source of
their names, types and defaults, and the class docstring's numpydoc ``Parameters`` section
the source of their meaning.  :func:`describe_options` reads both for ``orderbench solvers
NAME``; :func:`coerce_options` turns command-line values (JSON, or bare text) into the
parameter's type, so that ``prune=False`` is the boolean False and not the string
``'False'`` (which is truthy, and would leave pruning on).
"""

from __future__ import annotations

import ast
import difflib
import inspect
import json
import re
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from orderbench.errors import ParameterError
from orderbench.solver_api import constructor_params

#: Texts accepted for a boolean option, case-insensitive (JSON, Python and shell habits).
_TRUE = {"true", "1", "yes", "on"}
_FALSE = {"false", "0", "no", "off"}
_NONE = {"none", "null"}


@dataclass(frozen=True)
class OptionInfo:
    """One constructor option of a solver class.

    Attributes
    ----------
    name : str
        The keyword argument.
    type_text : str
        Its annotation as written (``"int | None"``), or ``"-"`` when it has none.
    annotation : object
        The resolved annotation (a type, a union, a ``Literal``), or None when it has none
        or cannot be resolved; what :func:`coerce_value` converts to.
    required : bool
        The constructor has no default for it.
    default : object
        The default (None when ``required``).
    description : str
        The first sentence of its entry in the class docstring's ``Parameters`` section,
        or ``""`` when the docstring does not describe it.
    choices : tuple
        The values the docstring allows (a numpydoc set type ``{"cbc", "highs"}``), or
        ``()`` for any value of the type.  None stays allowed when the default is None.
    """

    name: str
    type_text: str
    annotation: object
    required: bool
    default: object
    description: str
    choices: tuple[object, ...] = ()

    @property
    def default_text(self) -> str:
        """The default as a user would type it (``required`` when there is none)."""
        if self.required:
            return "required"
        return json.dumps(self.default) if _jsonable(self.default) else repr(self.default)


def _jsonable(value: object) -> bool:
    try:
        json.dumps(value)
    except (TypeError, ValueError):
        return False
    return True


@dataclass(frozen=True)
class _DocEntry:
    """One entry of a numpydoc ``Parameters`` section."""

    description: str
    choices: tuple[object, ...]


def _choices(type_text: str) -> tuple[object, ...]:
    """The values of a numpydoc set type (``{"cbc", "highs"}``), or ``()``."""
    m = re.match(r"\s*\{(.+?)\}", type_text)
    if not m:
        return ()
    try:
        values = ast.literal_eval("[" + m.group(1) + "]")
    except (ValueError, SyntaxError):
        return ()
    return tuple(values)


def _docstring_entries(cls: type) -> dict[str, _DocEntry]:
    """``{name: entry}`` from the class docstring's numpydoc ``Parameters`` section: the
    first sentence of each description, and the values of a set type ``{"a", "b"}``."""
    doc = inspect.getdoc(cls) or ""
    lines = doc.splitlines()
    texts: dict[str, str] = {}
    choices: dict[str, tuple[object, ...]] = {}
    try:
        start = next(k for k, line in enumerate(lines[:-1])
                     if line.strip() == "Parameters" and set(lines[k + 1].strip()) == {"-"})
    except StopIteration:
        return {}
    current: list[str] = []
    for k in range(start + 2, len(lines)):
        line = lines[k]
        if k + 1 < len(lines) and line.strip() and set(lines[k + 1].strip()) == {"-"}:
            break  # the next section's title
        if line and not line[0].isspace():
            # "name : type"; several names may share one entry ("a, b : int").
            names, _, type_text = line.partition(":")
            current = [n.strip() for n in names.split(",") if n.strip()]
            texts.update({name: "" for name in current})
            choices.update({name: _choices(type_text) for name in current})
        elif line.strip() and current:
            texts.update({name: (texts[name] + " " + line.strip()).strip() for name in current})
    return {name: _DocEntry(_first_sentence(text), choices[name]) for name, text in texts.items()}


def _first_sentence(text: str) -> str:
    """The description up to its first full stop (the line ``orderbench solvers`` shows)."""
    m = re.search(r"(?<!\be\.g)(?<!\bi\.e)\.(\s|$)", text)
    return text[: m.start() + 1] if m else text


def _hints(cls: type) -> dict[str, Any]:
    """The constructor's resolved annotations; empty when they cannot be resolved
    (a plug-in's annotation may name a type only its own module imports for checking)."""
    try:
        return typing.get_type_hints(cls.__init__)
    except Exception:  # noqa: BLE001 - any failure only means: no types to convert to
        return {}


def describe_options(cls: type) -> list[OptionInfo]:
    """Every constructor option of a solver class, in signature order.

    Parameters
    ----------
    cls : type
        A solver class (built-in, plug-in or loaded from a file).

    Returns
    -------
    list of OptionInfo
    """
    signature = inspect.signature(cls.__init__)
    hints = _hints(cls)
    documented = _docstring_entries(cls)
    out = []
    for name in constructor_params(cls):
        param = signature.parameters[name]
        required = param.default is inspect.Parameter.empty
        if param.annotation is inspect.Parameter.empty:
            type_text = "-"
        elif isinstance(param.annotation, str):
            type_text = param.annotation
        else:
            type_text = inspect.formatannotation(param.annotation)
        annotation = hints.get(name)
        if annotation is None and not required and param.default is not None:
            annotation = type(param.default)  # unannotated: the default's type is the contract
        entry = documented.get(name, _DocEntry("", ()))
        out.append(OptionInfo(name=name, type_text=type_text, annotation=annotation,
                              required=required, default=None if required else param.default,
                              description=entry.description, choices=entry.choices))
    return out


class _Mismatch(Exception):
    """A value that is not of the wanted type (the caller names the option)."""


def _type_name(annotation: object) -> str:
    return re.sub(r"\btyping\.", "", inspect.formatannotation(annotation))


def coerce_value(annotation: object, value: Any) -> Any:
    """``value`` (JSON-decoded, or the bare text when it was not JSON) as ``annotation``.

    Raises
    ------
    ValueError
        The value cannot be read as that type (the message says which type).
    """
    try:
        return _coerce(annotation, value)
    except _Mismatch:
        raise ValueError(f"must be {_type_name(annotation)}, got {value!r}") from None


def _coerce(annotation: object, value: Any) -> Any:
    if annotation is None or annotation is Any or annotation is object:
        return value
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        members = typing.get_args(annotation)
        if type(None) in members and (value is None or
                                      (isinstance(value, str) and value.lower() in _NONE)):
            return None
        for member in members:
            if member is type(None):
                continue
            try:
                return _coerce(member, value)
            except _Mismatch:
                continue
        raise _Mismatch
    if origin is typing.Literal:
        choices = typing.get_args(annotation)
        if value in choices:
            return value
        raise _Mismatch
    if annotation is type(None):
        if value is None or (isinstance(value, str) and value.lower() in _NONE):
            return None
        raise _Mismatch
    if annotation is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in _TRUE | _FALSE:
            return value.lower() in _TRUE
        if isinstance(value, int) and value in (0, 1):
            return bool(value)
        raise _Mismatch
    if annotation is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)
        raise _Mismatch
    if annotation is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        raise _Mismatch
    if annotation is str:
        if isinstance(value, str):
            return value
        raise _Mismatch
    if isinstance(annotation, type):
        if isinstance(value, annotation):
            return value
        raise _Mismatch
    return value  # a generic we do not check (list[int], a Protocol): the solver does


def coerce_options(cls: type, options: Mapping[str, Any], *, solver: str) -> dict[str, Any]:
    """Command-line option values converted to the types of ``cls``'s constructor.

    Parameters
    ----------
    cls : type
        The solver class the options are for.
    options : mapping
        ``{key: value}`` with values JSON-decoded (or bare text).
    solver : str
        The name the user gave the solver, for the messages.

    Returns
    -------
    dict
        The same keys, values of the parameters' types.

    Raises
    ------
    ParameterError
        Parameter ``options``, item the option (``solver:key``): an option the constructor
        does not take (with the closest name, and the list of options) or a value of the
        wrong type.
    """
    infos = {info.name: info for info in describe_options(cls)}
    out: dict[str, Any] = {}
    for key, value in options.items():
        info = infos.get(key)
        if info is None:
            close = difflib.get_close_matches(key, list(infos), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            known = ", ".join(infos) or "none"
            raise ParameterError("options", f"solver {solver!r} has no option {key!r}{hint} "
                                 f"(its options: {known}; see orderbench solvers {solver})",
                                 item=f"{solver}:{key}")
        try:
            out[key] = coerce_value(info.annotation, value)
        except ValueError as exc:
            raise ParameterError("options", f"option {key!r} of solver {solver!r} {exc}",
                                 item=f"{solver}:{key}") from None
        allowed = info.choices + ((None,) if info.default is None and not info.required else ())
        if info.choices and out[key] not in allowed:
            listed = ", ".join(json.dumps(c) if _jsonable(c) else repr(c) for c in allowed)
            raise ParameterError("options", f"option {key!r} of solver {solver!r} must be one "
                                 f"of {listed}, got {value!r}", item=f"{solver}:{key}")
    return out
