"""Finding solvers by name: the built-ins, entry-point plug-ins and files.

Built-ins are listed in :data:`solvers.BUILTIN_SOLVERS`; third-party packages add solvers
through the entry-point group ``orderbench.solvers`` (name = solver name, value =
``module:Class``); ``path/to/file.py:Class`` loads a class from a file.  Nothing is imported
until it is needed, and a plug-in that fails to import is reported with a warning naming it,
never by crashing the host.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import logging
import sys
import warnings
from dataclasses import dataclass
from importlib.metadata import entry_points
from pathlib import Path
from types import ModuleType

from orderbench.errors import SolverNotFoundError
from orderbench.problems import ProblemKind

log = logging.getLogger(__name__)

ENTRY_POINT_GROUP = "orderbench.solvers"


#: The three places a solver can come from (:attr:`SolverEntry.source`).
SOURCES = ("built-in", "entry point", "file")


@dataclass(frozen=True)
class SolverEntry:
    """A solver known by name; ``target`` is ``module:Class``, ``origin`` where it came from.

    ``origin`` is a readable summary (``built-in``, ``entry point (dist 1.0)``,
    ``file path/to/x.py``); ``distribution`` and ``distribution_version`` name the installed
    package that declared an entry point.
    """

    name: str
    target: str
    origin: str
    distribution: str | None = None
    distribution_version: str | None = None

    @property
    def source(self) -> str:
        """One of :data:`SOURCES`."""
        if self.origin.startswith("file"):
            return "file"
        if self.origin.startswith("entry point"):
            return "entry point"
        return "built-in"

    def load(self) -> type:
        """Import and return the solver class (raises ImportError/AttributeError)."""
        if self.origin.startswith("file "):
            return _load_from_file(self.target)
        # Entry-point syntax: "module:Class", "module:Outer.Inner", optional " [extras]".
        module_name, _, attr = self.target.partition(":")
        obj = importlib.import_module(module_name.strip())
        for part in attr.split("[")[0].strip().split("."):
            obj = getattr(obj, part)
        return obj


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

    return [SolverEntry(name, target, "built-in") for name, targets in BUILTIN_SOLVERS.items()
            for target in targets]


def plugin_entries() -> list[SolverEntry]:
    """Solvers declared by installed packages in the ``orderbench.solvers`` entry-point group.

    Only the metadata is read here; nothing is imported.
    """
    out = []
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        dist = getattr(ep, "dist", None)
        dist_name = dist.name if dist is not None else None
        dist_version = dist.version if dist is not None else None
        where = f"entry point ({dist_name} {dist_version})" if dist is not None else "entry point"
        out.append(SolverEntry(ep.name, ep.value, where, dist_name, dist_version))
    return out


def all_entries() -> list[SolverEntry]:
    return builtin_entries() + plugin_entries()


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


def available_solvers(problem: str | None = None) -> list[tuple[SolverEntry, type]]:
    """Every loadable solver (optionally only those supporting ``problem``)."""
    out = []
    for entry in all_entries():
        cls = load_entry(entry)
        if cls is None:
            continue
        if problem is not None and str(ProblemKind(problem)) not in cls.tags.problems:
            continue
        out.append((entry, cls))
    return out


def find_solver_class(name: str, problem: str | ProblemKind) -> tuple[SolverEntry, type]:
    """The solver class called ``name`` that supports ``problem``.

    Raises
    ------
    SolverNotFoundError
        No such name, or no solver of that name for this problem.
    """
    kind = str(ProblemKind(problem))
    if is_file_spec(name):
        entry, cls = load_file_solver(name)
        if kind not in cls.tags.problems:
            raise SolverNotFoundError(f"solver {name!r} does not solve {kind} problems")
        return entry, cls
    candidates = [e for e in all_entries() if e.name == name]
    if not candidates:
        known = sorted({e.name for e in all_entries()})
        raise SolverNotFoundError(f"no solver named {name!r}; known solvers: {', '.join(known)}")
    loaded = 0
    for entry in candidates:
        cls = load_entry(entry)
        loaded += cls is not None
        if cls is not None and kind in cls.tags.problems:
            return entry, cls
    if not loaded:
        raise SolverNotFoundError(f"solver {name!r} is registered but failed to load (see the "
                                  "warning above)")
    raise SolverNotFoundError(f"solver {name!r} does not solve {kind} problems")


def make_solver(name: str, problem: str | ProblemKind, **options: object) -> object:
    """An instance of the named solver with the given options."""
    _, cls = find_solver_class(name, problem)
    return cls(**options)


def load_file_solver(spec: str) -> tuple[SolverEntry, type]:
    """The solver class of a ``path/to/module.py:ClassName`` spec.

    Raises
    ------
    SolverNotFoundError
        Bad spec, missing file or class, a file that fails to import, or a class that is
        not a solver; the message names the file.
    """
    entry = SolverEntry(spec, spec, f"file {spec.rpartition(':')[0]}")
    cls = entry.load()
    problem = solver_class_problem(cls)
    if problem is not None:
        raise SolverNotFoundError(f"{spec}: not a solver class: {problem}")
    return entry, cls


def find_solver_classes(name: str) -> list[tuple[SolverEntry, type]]:
    """Every loadable class registered as ``name`` (one per problem it serves), or the
    class of a file spec.  Broken plug-ins are skipped with a warning.

    Raises
    ------
    SolverNotFoundError
        If nothing loadable has that name.
    """
    if is_file_spec(name):
        return [load_file_solver(name)]
    candidates = [e for e in all_entries() if e.name == name]
    if not candidates:
        known = sorted({e.name for e in all_entries()})
        raise SolverNotFoundError(f"no solver named {name!r}; known solvers: {', '.join(known)}")
    found = [(entry, cls) for entry in candidates if (cls := load_entry(entry)) is not None]
    if not found:
        raise SolverNotFoundError(f"solver {name!r} is registered but failed to load (see the "
                                  "warning above)")
    return found
