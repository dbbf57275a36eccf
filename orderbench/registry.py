"""Finding solvers by name: the built-ins, entry-point plug-ins and files.

Built-ins are listed in :data:`solvers.BUILTIN_SOLVERS`; third-party packages add solvers
through the entry-point group ``orderbench.solvers`` (name = solver name, value =
``module:Class``); ``path/to/file.py:Class`` loads a class from a file.  Nothing is imported
until it is needed, and a plug-in that fails to import is reported with a warning naming it,
never by crashing the host.
"""

from __future__ import annotations

import importlib
import importlib.util
import logging
import sys
import warnings
from dataclasses import dataclass
from importlib.metadata import entry_points
from pathlib import Path

from orderbench.errors import SolverNotFoundError
from orderbench.problems import ProblemKind

log = logging.getLogger(__name__)

ENTRY_POINT_GROUP = "orderbench.solvers"


@dataclass(frozen=True)
class SolverEntry:
    """A solver known by name; ``target`` is ``module:Class``, ``origin`` where it came from."""

    name: str
    target: str
    origin: str

    def load(self) -> type:
        """Import and return the solver class (raises ImportError/AttributeError)."""
        if self.origin.startswith("file "):
            return _load_from_file(self.target)
        module_name, _, attr = self.target.partition(":")
        module = importlib.import_module(module_name)
        return getattr(module, attr)


def _load_from_file(spec: str) -> type:
    path_text, sep, cls_name = spec.rpartition(":")
    if not sep or not path_text or not cls_name:
        raise SolverNotFoundError(f"solver file spec must be path/to/module.py:ClassName, got {spec!r}")
    path = Path(path_text)
    if not path.is_file():
        raise SolverNotFoundError(f"{path}: no such solver file")
    mod_name = f"orderbench_plugin_{abs(hash(str(path.resolve())))}"
    module_spec = importlib.util.spec_from_file_location(mod_name, path)
    if module_spec is None or module_spec.loader is None:
        raise SolverNotFoundError(f"{path}: cannot be imported as a Python module")
    module = importlib.util.module_from_spec(module_spec)
    sys.modules[mod_name] = module  # so the class pickles for worker processes
    module_spec.loader.exec_module(module)
    try:
        return getattr(module, cls_name)
    except AttributeError:
        raise SolverNotFoundError(f"{path}: has no class {cls_name!r}") from None


def is_file_spec(name: str) -> bool:
    """``path/to/module.py:ClassName`` rather than a registered name."""
    return ".py:" in name


def builtin_entries() -> list[SolverEntry]:
    from solvers import BUILTIN_SOLVERS

    return [SolverEntry(name, target, "built-in") for name, targets in BUILTIN_SOLVERS.items()
            for target in targets]


def plugin_entries() -> list[SolverEntry]:
    out = []
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        dist = getattr(ep, "dist", None)
        where = f"entry point ({dist.name} {dist.version})" if dist is not None else "entry point"
        out.append(SolverEntry(ep.name, ep.value, where))
    return out


def all_entries() -> list[SolverEntry]:
    return builtin_entries() + plugin_entries()


def load_entry(entry: SolverEntry) -> type | None:
    """Load a solver class; a broken plug-in gives a warning naming it and None."""
    try:
        cls = entry.load()
    except Exception as exc:  # a plug-in's failure must never take the host down
        warnings.warn(f"solver plug-in {entry.name!r} ({entry.target}, {entry.origin}) failed to "
                      f"load: {type(exc).__name__}: {exc}", RuntimeWarning, stacklevel=2)
        return None
    missing = [a for a in ("name", "tags", "solve") if not hasattr(cls, a)]
    if missing:
        warnings.warn(f"solver plug-in {entry.name!r} ({entry.target}) is not a solver: it lacks "
                      f"{', '.join(missing)}", RuntimeWarning, stacklevel=2)
        return None
    return cls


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
        entry = SolverEntry(name, name, f"file {name.rpartition(':')[0]}")
        cls = entry.load()
        if kind not in cls.tags.problems:
            raise SolverNotFoundError(f"solver {name!r} does not solve {kind} problems")
        return entry, cls
    candidates = [e for e in all_entries() if e.name == name]
    if not candidates:
        known = sorted({e.name for e in all_entries()})
        raise SolverNotFoundError(f"no solver named {name!r}; known solvers: {', '.join(known)}")
    for entry in candidates:
        cls = load_entry(entry)
        if cls is not None and kind in cls.tags.problems:
            return entry, cls
    raise SolverNotFoundError(f"solver {name!r} does not solve {kind} problems")


def make_solver(name: str, problem: str | ProblemKind, **options: object) -> object:
    """An instance of the named solver with the given options."""
    _, cls = find_solver_class(name, problem)
    return cls(**options)
