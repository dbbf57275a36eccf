"""Finding solvers by name: the built-ins, entry-point plug-ins and files.

Built-ins are listed in :data:`solvers.BUILTIN_SOLVERS`; third-party packages add solvers
through the entry-point group ``orderbench.solvers`` (name = solver name, value =
``module:Class``); ``path/to/file.py:Class`` loads a class from a file.  Nothing is imported
until it is needed, and a plug-in that fails to import is reported with a warning naming it,
never by crashing the host.
"""

from __future__ import annotations

import difflib
import hashlib
import importlib
import importlib.util
import logging
import sys
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from enum import StrEnum
from importlib.metadata import entry_points
from pathlib import Path
from types import ModuleType
from typing import NamedTuple

from orderbench.errors import SolverNotFoundError
from orderbench.problems import ProblemKind

log = logging.getLogger(__name__)

ENTRY_POINT_GROUP = "orderbench.solvers"


class SolverSource(StrEnum):
    """Where a registered solver comes from (:attr:`SolverEntry.source`)."""

    BUILT_IN = "built-in"
    ENTRY_POINT = "entry point"
    FILE = "file"


@dataclass(frozen=True)
class SolverEntry:
    """A solver known by name: ``target`` is ``module:Class`` (or, for a file,
    ``path/to/file.py:Class``), ``source`` where it came from.

    ``distribution`` and ``distribution_version`` name the installed package that
    declared an entry point.  ``source`` may be given as its string value.
    """

    name: str
    target: str
    source: SolverSource
    distribution: str | None = None
    distribution_version: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "source", SolverSource(self.source))

    @property
    def origin(self) -> str:
        """Where the solver came from, for people: ``built-in``, ``entry point (dist 1.0)``
        or ``file path/to/x.py``."""
        if self.source is SolverSource.FILE:
            return f"file {self.target.rpartition(':')[0]}"
        if self.source is SolverSource.ENTRY_POINT and self.distribution is not None:
            return f"entry point ({self.distribution} {self.distribution_version})"
        return str(self.source)

    def load(self) -> type:
        """Import and return the solver class (raises ImportError/AttributeError)."""
        if self.source is SolverSource.FILE:
            return _load_from_file(self.target)
        # Entry-point syntax: "module:Class", "module:Outer.Inner", optional " [extras]".
        module_name, _, attr = self.target.partition(":")
        obj = importlib.import_module(module_name.strip())
        for part in attr.split("[")[0].strip().split("."):
            obj = getattr(obj, part)
        return obj


def solver_name(entry: SolverEntry, cls: type) -> str:
    """The name results of this solver are stored under: the registered name, or for a
    file (whose spec is a path) the class's ``name``."""
    return str(cls.name) if entry.source is SolverSource.FILE else entry.name


def _load_from_file(spec: str) -> type:
    path_text, sep, cls_name = spec.rpartition(":")
    if not sep or not path_text or not cls_name:
        raise SolverNotFoundError(f"solver file spec must be path/to/module.py:ClassName, got {spec!r}")
    path = Path(path_text)
    if not path.is_file():
        raise SolverNotFoundError(f"{path}: no such solver file")
    module = _import_file(path)
    try:
        return getattr(module, cls_name)
    except AttributeError:
        raise SolverNotFoundError(f"{path}: has no class {cls_name!r}") from None


def file_module_name(path: str | Path) -> str:
    """The module name a solver file is imported under.

    Derived from the resolved path with SHA-1 (not ``hash()``, which is salted per
    process), so the name is the same in every process and loading the file again
    returns the same module and classes.
    """
    digest = hashlib.sha1(str(Path(path).resolve()).encode("utf-8")).hexdigest()[:16]
    return f"orderbench_plugin_{digest}"


def _import_file(path: Path) -> ModuleType:
    mod_name = file_module_name(path)
    mtime = path.stat().st_mtime_ns
    loaded = sys.modules.get(mod_name)
    # Re-executing an unchanged file would create new class objects under the old names,
    # and instances of the first ones would no longer pickle.
    if loaded is not None and getattr(loaded, "__orderbench_mtime_ns__", None) == mtime:
        return loaded
    module_spec = importlib.util.spec_from_file_location(mod_name, path)
    if module_spec is None or module_spec.loader is None:
        raise SolverNotFoundError(f"{path}: cannot be imported as a Python module")
    module = importlib.util.module_from_spec(module_spec)
    sys.modules[mod_name] = module  # so the class pickles for worker processes
    try:
        module_spec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[mod_name]
        raise SolverNotFoundError(f"{path}: import failed: {type(exc).__name__}: {exc}") from exc
    module.__orderbench_mtime_ns__ = mtime  # type: ignore[attr-defined]
    return module


def is_file_spec(name: str) -> bool:
    """``path/to/module.py:ClassName`` rather than a registered name."""
    return ".py:" in name


def builtin_entries() -> list[SolverEntry]:
    from orderbench.solvers import BUILTIN_SOLVERS

    return [SolverEntry(name, target, SolverSource.BUILT_IN)
            for name, targets in BUILTIN_SOLVERS.items() for target in targets]


def plugin_entries() -> list[SolverEntry]:
    """Solvers declared by installed packages in the ``orderbench.solvers`` entry-point group.

    Only the metadata is read here; nothing is imported.
    """
    out = []
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        dist = getattr(ep, "dist", None)
        dist_name = dist.name if dist is not None else None
        dist_version = dist.version if dist is not None else None
        out.append(SolverEntry(ep.name, ep.value, SolverSource.ENTRY_POINT, dist_name,
                               dist_version))
    return out


def all_entries() -> list[SolverEntry]:
    return builtin_entries() + plugin_entries()


class RegisteredSolver(NamedTuple):
    """A solver found by name: its registry entry and its loaded class.

    A named tuple, so that ``entry, cls = find_solver_class(...)`` keeps working while new
    code reads ``found.solver_class``.
    """

    entry: SolverEntry
    solver_class: type


def load_entry(entry: SolverEntry) -> type | None:
    """Load a solver class; a broken plug-in gives a warning naming it and None."""
    try:
        cls = entry.load()
    except Exception as exc:  # noqa: BLE001 - a plug-in's failure must never take the host down
        warnings.warn(f"solver plug-in {entry.name!r} ({entry.target}, {entry.origin}) failed to "
                      f"load: {type(exc).__name__}: {exc}", RuntimeWarning, stacklevel=2)
        return None
    problem = solver_class_problem(cls)
    if problem is not None:
        warnings.warn(f"solver plug-in {entry.name!r} ({entry.target}, {entry.origin}) is not a "
                      f"solver: {problem}", RuntimeWarning, stacklevel=2)
        return None
    return cls


def solver_class_problem(cls: object) -> str | None:
    """Why ``cls`` cannot be used as a solver class, or None if it can.

    Checks only what the registry relies on (the conformance kit checks the rest):
    ``name``, ``tags`` as a :class:`~orderbench.solver_api.SolverTags` and ``solve``.
    """
    from orderbench.solver_api import SolverTags

    missing = [a for a in ("name", "tags", "solve") if not hasattr(cls, a)]
    if missing:
        return f"it lacks {', '.join(missing)}"
    if not isinstance(cls.tags, SolverTags):
        return f"its tags are a {type(cls.tags).__name__}, not SolverTags"
    return None


def available_solvers(problem: str | None = None) -> list[RegisteredSolver]:
    """Every loadable solver (optionally only those supporting ``problem``)."""
    out = []
    for entry in all_entries():
        cls = load_entry(entry)
        if cls is None:
            continue
        if problem is not None and str(ProblemKind(problem)) not in cls.tags.problems:
            continue
        out.append(RegisteredSolver(entry, cls))
    return out


def _loaded(name: str) -> Iterator[RegisteredSolver]:
    """The loadable classes called ``name``, imported one at a time as the caller asks.

    This is the one lookup by name behind :func:`find_solver_class` and
    :func:`find_solver_classes`; a file spec is its own single entry.

    Raises
    ------
    SolverNotFoundError
        No entry has that name (the message lists the known names), or a file spec is bad.
    """
    if is_file_spec(name):
        yield load_file_solver(name)
        return
    entries = all_entries()
    candidates = [e for e in entries if e.name == name]
    if not candidates:
        known = sorted({e.name for e in entries})
        close = difflib.get_close_matches(name, known, n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise SolverNotFoundError(f"no solver named {name!r}; {hint}known solvers: "
                                  f"{', '.join(known)}")
    for entry in candidates:
        cls = load_entry(entry)
        if cls is not None:
            yield RegisteredSolver(entry, cls)


def _failed_to_load(name: str) -> SolverNotFoundError:
    return SolverNotFoundError(f"solver {name!r} is registered but failed to load (see the "
                               "warning above)")


def find_solver_class(name: str, problem: str | ProblemKind) -> RegisteredSolver:
    """The solver called ``name`` that supports ``problem``: its entry and loaded class.

    Only the classes up to the one found are imported.

    Raises
    ------
    SolverNotFoundError
        No such name, every class of that name failed to load, or none of them solves
        ``problem``.
    """
    kind = str(ProblemKind(problem))
    loaded = False
    for found in _loaded(name):
        loaded = True
        if kind in found.solver_class.tags.problems:
            return found
    if not loaded:
        raise _failed_to_load(name)
    raise SolverNotFoundError(f"solver {name!r} does not solve {kind} problems")


def load_file_solver(spec: str) -> RegisteredSolver:
    """The solver class of a ``path/to/module.py:ClassName`` spec.

    Raises
    ------
    SolverNotFoundError
        Bad spec, missing file or class, a file that fails to import, or a class that is
        not a solver; the message names the file.
    """
    entry = SolverEntry(spec, spec, SolverSource.FILE)
    cls = entry.load()
    problem = solver_class_problem(cls)
    if problem is not None:
        raise SolverNotFoundError(f"{spec}: not a solver class: {problem}")
    return RegisteredSolver(entry, cls)


def find_solver_classes(name: str) -> list[RegisteredSolver]:
    """Every loadable class registered as ``name`` (one per problem it serves), or the
    class of a file spec.  Broken plug-ins are skipped with a warning.

    Raises
    ------
    SolverNotFoundError
        If nothing loadable has that name.
    """
    found = list(_loaded(name))
    if not found:
        raise _failed_to_load(name)
    return found
