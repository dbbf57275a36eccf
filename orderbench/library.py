"""The instance library: named suites of shipped instance files and their manifest.

The library lives in the repository's ``instances/`` folder.  ``instances/standard/``
holds every generator family at n = 10, 15, 20, 25, 30, 50, 100, 200, 500 and 1000 with
three seeds each (and the paper's four-agent example); ``instances/quick/`` is the small
set CI and smoke tests use.  Each folder has a ``manifest.csv`` with one row per instance
(:class:`ManifestRow`): name, family, n, seed, file and content SHA-256, and per problem the
reference status, value, bound, the gap between them and who found them.

A :class:`Suite` names a selection of the library with its protocol: the time limit per
size tier and the number of seeds for non-deterministic solvers (docs/library.md).
``orderbench instances`` lists and filters a suite; ``orderbench run --suite NAME`` runs it.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from orderbench.errors import OrderbenchError
from orderbench.instance_io import atomic_write_text, file_sha256, read_instance
from orderbench.problems import PROBLEM_KINDS
from orderbench.reference_values import ReferenceEntry

#: The repository's instance folder (the library is used from a clone of the repository).
INSTANCES_DIR = Path(__file__).resolve().parents[1] / "instances"

MANIFEST_NAME = "manifest.csv"

#: Sizes, families and seeds of ``instances/standard/``.
STANDARD_SIZES = (10, 15, 20, 25, 30, 50, 100, 200, 500, 1000)
STANDARD_FAMILIES = ("uniform", "clustered", "near-parallel", "ring")
STANDARD_SEEDS = (0, 1, 2)
#: The ``paper`` family has only the paper's n = 4; its seeds place it differently.
PAPER_SEEDS = (0, 1, 2)


class LibraryError(OrderbenchError):
    """A suite, manifest or selection that cannot be used; the message says why."""


@dataclass(frozen=True)
class SizeTier:
    """Instances with ``n_min <= n <= n_max`` get ``time_limit_s`` per job."""

    name: str
    n_min: int
    n_max: int
    time_limit_s: float

    def contains(self, n: int) -> bool:
        return self.n_min <= n <= self.n_max


@dataclass(frozen=True)
class Suite:
    """A named selection of the library and the protocol it is run with.

    Attributes
    ----------
    name, description :
        How users call it and what it is for.
    folder :
        The library folder (below ``instances/``) it draws from.
    tiers :
        Time limit per size range; an instance outside every tier is not in the suite.
    families :
        Generator families included (empty: all).
    seeds :
        Instance seeds included (empty: all in the folder).
    sizes :
        Instance sizes included (empty: every n inside a tier).
    solver_seeds :
        Runs per (instance, solver) for solvers not tagged deterministic.
    """

    name: str
    description: str
    folder: str
    tiers: tuple[SizeTier, ...]
    families: tuple[str, ...] = ()
    seeds: tuple[int, ...] = ()
    sizes: tuple[int, ...] = ()
    solver_seeds: int = 1

    def time_limit_for(self, n: int) -> float | None:
        """The per-job limit for an instance of ``n`` agents (None: not in the suite)."""
        for tier in self.tiers:
            if tier.contains(n):
                return tier.time_limit_s
        return None

    def includes(self, row: ManifestRow) -> bool:
        return (self.time_limit_for(row.n) is not None
                and (not self.families or row.family in self.families)
                and (not self.seeds or row.seed in self.seeds)
                and (not self.sizes or row.n in self.sizes))

    def rows(self, root: Path | None = None) -> list[ManifestRow]:
        """The manifest rows of the suite's instances, in manifest order."""
        return [r for r in load_manifest(self.folder_path(root)) if self.includes(r)]

    def folder_path(self, root: Path | None = None) -> Path:
        return (root or INSTANCES_DIR) / self.folder

    def files(self, root: Path | None = None) -> list[Path]:
        """The suite's instance files."""
        folder = self.folder_path(root)
        return [folder / r.file for r in self.rows(root)]

    def tier_files(self, root: Path | None = None) -> list[tuple[SizeTier, list[Path]]]:
        """The instance files of each size tier that has any (what a run of the suite does,
        tier by tier, each with its time limit)."""
        folder = self.folder_path(root)
        rows = self.rows(root)
        out = []
        for tier in self.tiers:
            files = [folder / r.file for r in rows if tier.contains(r.n)]
            if files:
                out.append((tier, files))
        return out


_ALL_SIZES = (SizeTier("all", 1, 10**9, 10.0),)

#: The named suites (docs/library.md lists them with their sizes, limits and seeds).
SUITES: dict[str, Suite] = {s.name: s for s in (
    Suite("quick", "CI and smoke tests: 20 instances, n = 4..12, every family, proven "
          "references for both problems.", "quick", _ALL_SIZES),
    Suite("small", "The library up to n = 30 (every family, 3 seeds): references proven for "
          "both problems up to n = 25; propagation at n = 30 proven on most instances, "
          "best-known with a certified bound on the rest.", "standard",
          (SizeTier("small", 1, 30, 10.0),)),
    Suite("main", "The README's main job: one seed per family at n = 10, 20, 30, 100 and 500: "
          "propagation's exact solvers stop proving at n = 20..30, no-propagation's at n = 500 "
          "within its 10 s, and the heuristics' gaps differ; heuristics stop at the certified "
          "bound, so the proven sizes take little time.", "standard",
          (SizeTier("small", 1, 30, 5.0), SizeTier("medium", 100, 200, 10.0),
           SizeTier("large", 500, 500, 10.0)),
          families=STANDARD_FAMILIES, seeds=(0,), sizes=(10, 20, 30, 100, 500)),
    Suite("standard", "The whole library, n = 4..1000, every family, 3 seeds.", "standard",
          (SizeTier("small", 1, 30, 10.0), SizeTier("medium", 31, 200, 60.0),
           SizeTier("large", 201, 10**9, 300.0))),
    Suite("large", "The library's n = 500 and 1000 instances.", "standard",
          (SizeTier("large", 500, 10**9, 300.0),)),
)}


def get_suite(name: str) -> Suite:
    """The suite of that name, or a :class:`LibraryError` listing the known ones."""
    try:
        return SUITES[name]
    except KeyError:
        raise LibraryError(f"no suite named {name!r}; known suites: {', '.join(SUITES)}") from None


@dataclass(frozen=True)
class ProblemReference:
    """One problem's columns of a manifest row."""

    status: str = ""
    value: float | None = None
    bound: float | None = None
    gap: float | None = None
    source: str = ""


@dataclass(frozen=True)
class ManifestRow:
    """One instance of a library folder."""

    name: str
    file: str
    family: str
    n: int
    seed: int | None
    file_sha256: str
    content_sha256: str
    references: dict[str, ProblemReference] = field(default_factory=dict)

    def reference(self, problem: str) -> ProblemReference:
        return self.references.get(problem, ProblemReference())


def manifest_columns() -> list[str]:
    cols = ["name", "file", "family", "n", "seed", "file_sha256", "content_sha256"]
    for problem in PROBLEM_KINDS:
        cols += [f"{problem}_{c}" for c in ("status", "value", "bound", "gap", "source")]
    return cols


def manifest_row(path: Path, folder: Path) -> ManifestRow:
    """The manifest row of one instance file (its references validated)."""
    instance = read_instance(path)
    refs = {}
    for problem in PROBLEM_KINDS:
        block = instance.reference.get(problem)
        if block is None:
            refs[problem] = ProblemReference(status="none")
            continue
        try:
            entry = ReferenceEntry.from_dict(block, f"{path}: reference.{problem}")
        except ValueError as exc:
            raise LibraryError(str(exc)) from None
        refs[problem] = ProblemReference(str(entry.status), entry.value, entry.bound, entry.gap,
                                         entry.source_label())
    seed = instance.meta.get("seed")
    return ManifestRow(name=instance.name, file=path.relative_to(folder).as_posix(),
                       family=str(instance.meta.get("family", "")), n=instance.n,
                       seed=int(seed) if isinstance(seed, int) else None,
                       file_sha256=file_sha256(path), content_sha256=instance.content_sha256(),
                       references=refs)


def _sort_key(row: ManifestRow) -> tuple[Any, ...]:
    return (row.n, row.family, -1 if row.seed is None else row.seed, row.name)


def build_manifest(folder: Path) -> list[ManifestRow]:
    """Rows of every ``*.json`` instance file in ``folder``, sorted by n, family, seed."""
    files = sorted(p for p in folder.glob("*.json"))
    if not files:
        raise LibraryError(f"{folder}: no instance files (*.json)")
    return sorted((manifest_row(p, folder) for p in files), key=_sort_key)


def _fmt(value: float | None) -> str:
    return "" if value is None else repr(float(value))


def manifest_text(rows: Sequence[ManifestRow]) -> str:
    """The CSV text of a manifest (``\\n`` line ends, numbers as exact reprs)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(manifest_columns())
    for r in rows:
        line: list[Any] = [r.name, r.file, r.family, r.n, "" if r.seed is None else r.seed,
                           r.file_sha256, r.content_sha256]
        for problem in PROBLEM_KINDS:
            ref = r.reference(problem)
            line += [ref.status, _fmt(ref.value), _fmt(ref.bound), _fmt(ref.gap), ref.source]
        writer.writerow(line)
    return buf.getvalue()


def write_manifest(folder: Path) -> Path:
    """Rebuild ``folder/manifest.csv`` from the files (atomically); returns its path."""
    path = folder / MANIFEST_NAME
    atomic_write_text(path, manifest_text(build_manifest(folder)))
    return path


def _parse_float(text: str, where: str) -> float | None:
    if text == "":
        return None
    try:
        return float(text)
    except ValueError:
        raise LibraryError(f"{where}: {text!r} is not a number") from None


def load_manifest(folder: Path) -> list[ManifestRow]:
    """Read ``folder/manifest.csv``.

    Raises
    ------
    LibraryError
        The manifest is missing, has other columns, or a malformed cell (named by row
        and column).
    """
    path = folder / MANIFEST_NAME
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise LibraryError(f"{path}: no manifest (make it with `orderbench instances "
                           f"--write-manifest {folder}`)") from None
    except OSError as exc:
        raise LibraryError(f"{path}: cannot be read ({exc.strerror})") from None
    reader = csv.DictReader(io.StringIO(text))
    if reader.fieldnames != manifest_columns():
        raise LibraryError(f"{path}: the columns are not those of a manifest "
                           f"({', '.join(manifest_columns()[:5])}, ...)")
    rows = []
    for k, rec in enumerate(reader, start=2):
        where = f"{path}: line {k}"
        try:
            n = int(rec["n"])
            seed = int(rec["seed"]) if rec["seed"] != "" else None
        except ValueError:
            raise LibraryError(f"{where}: column 'n' or 'seed' is not an integer") from None
        refs = {p: ProblemReference(rec[f"{p}_status"],
                                    _parse_float(rec[f"{p}_value"], f"{where}, column {p}_value"),
                                    _parse_float(rec[f"{p}_bound"], f"{where}, column {p}_bound"),
                                    _parse_float(rec[f"{p}_gap"], f"{where}, column {p}_gap"),
                                    rec[f"{p}_source"])
                for p in PROBLEM_KINDS}
        rows.append(ManifestRow(rec["name"], rec["file"], rec["family"], n, seed,
                                rec["file_sha256"], rec["content_sha256"], refs))
    return rows


@dataclass(frozen=True)
class SizeRange:
    """``n_min..n_max`` (either end open), parsed from ``"50..200"``, ``"..30"`` or ``"100"``."""

    n_min: int | None = None
    n_max: int | None = None

    @classmethod
    def parse(cls, text: str) -> SizeRange:
        m = re.fullmatch(r"\s*(\d*)\s*(\.\.)?\s*(\d*)\s*", text)
        if not m or (not m.group(2) and not m.group(1)) or (m.group(2) and not (m.group(1) or m.group(3))):
            raise LibraryError(f"n: {text!r} is not a size or a range such as 50..200, ..30 or 100..")
        lo = int(m.group(1)) if m.group(1) else None
        hi = (int(m.group(3)) if m.group(3) else None) if m.group(2) else lo
        if lo is not None and hi is not None and lo > hi:
            raise LibraryError(f"n: the range {text!r} is empty ({lo} > {hi})")
        return cls(lo, hi)

    def contains(self, n: int) -> bool:
        return (self.n_min is None or n >= self.n_min) and (self.n_max is None or n <= self.n_max)


def select(rows: Iterable[ManifestRow], *, sizes: SizeRange | None = None,
           families: Sequence[str] = (), status: str | None = None,
           problem: str | None = None) -> list[ManifestRow]:
    """Rows by size range, families and (with ``problem``) reference status."""
    out = []
    for r in rows:
        if sizes is not None and not sizes.contains(r.n):
            continue
        if families and r.family not in families:
            continue
        if status is not None:
            problems = [problem] if problem else list(PROBLEM_KINDS)
            if not any(r.reference(p).status == status for p in problems):
                continue
        out.append(r)
    return out
