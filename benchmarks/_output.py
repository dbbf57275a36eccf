"""Where benchmark scripts write, and what they need before they start.

A benchmark run must never overwrite the tables shipped in ``results/benchmarks/`` unless
asked to: by default each run writes new files ``results/benchmarks/runs/NAME-YYYYmmddTHHMMSSZ.EXT``
and says where; ``--replace`` writes the shipped ``results/benchmarks/NAME.EXT`` instead (to
regenerate them), and ``--out PATH`` names the file explicitly.  Optional dependencies are
checked before any work, so a missing package fails in a second with the install command,
not after minutes of solving.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from dataclasses import dataclass
from pathlib import Path

RESULTS_DIR = Path(__file__).resolve().parents[1] / "results" / "benchmarks"


def add_output_arguments(parser: argparse.ArgumentParser, default_name: str) -> None:
    """Add ``--out`` and ``--replace`` for a table shipped as ``results/benchmarks/NAME``."""
    parser.add_argument("--out", type=Path, default=None,
                        help=f"write the table here (default: a new file "
                             f"results/benchmarks/runs/{Path(default_name).stem}-TIMESTAMP"
                             f"{Path(default_name).suffix})")
    parser.add_argument("--replace", action="store_true",
                        help=f"replace the shipped results/benchmarks/{default_name}")
    parser.set_defaults(_default_output_name=default_name)


@dataclass(frozen=True)
class OutputPaths:
    """The files of one benchmark run: the table and, for scripts that keep one, a log."""

    table: Path

    def sibling(self, suffix: str) -> Path:
        """A companion file next to the table (e.g. the ``.jsonl`` run log)."""
        return self.table.with_suffix(suffix)


def output_paths(args: argparse.Namespace) -> OutputPaths:
    """Resolve ``--out`` / ``--replace`` into the run's file paths (folders created)."""
    name = Path(args._default_output_name)
    if args.out is not None and args.replace:
        raise SystemExit("error: give --out or --replace, not both")
    if args.out is not None:
        table = Path(args.out)
    elif args.replace:
        table = RESULTS_DIR / name
    else:
        stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
        table = RESULTS_DIR / "runs" / f"{name.stem}-{stamp}{name.suffix}"
    table.parent.mkdir(parents=True, exist_ok=True)
    return OutputPaths(table)


def require_modules(modules: dict[str, str]) -> None:
    """Exit at once, naming the install command, when an import the run needs is missing.

    ``modules`` maps an import name to the pip requirement that provides it.
    """
    missing = {m: req for m, req in modules.items() if importlib.util.find_spec(m) is None}
    if missing:
        reqs = " ".join(f"'{r}'" for r in sorted(set(missing.values())))
        sys.exit(f"error: this benchmark needs {', '.join(sorted(missing))}: "
                 f".venv/bin/pip install {reqs}")


def write_table(paths: OutputPaths, text: str) -> None:
    """Write the table atomically and say where it went (on stderr; stdout is the table)."""
    from orderbench.instance_io import atomic_write_text

    atomic_write_text(paths.table, text)
    print(f"table written to {paths.table}", file=sys.stderr)


def finish_table(paths: OutputPaths, lines: list[str]) -> int:
    """End a table with the load and the run log's name, write it, print it; returns 0 (the
    script's exit status)."""
    import os

    lines.append(f"Load average at the end: {os.getloadavg()[0]:.1f}. "
                 f"Records: `{paths.sibling('.jsonl').name}`.")
    text = "\n".join(lines) + "\n"
    write_table(paths, text)
    print(text)
    return 0


def machine_facts(*packages: str) -> dict[str, object]:
    """Date, platform, Python, cores, load average and the versions of ``packages``: the
    header every benchmark record starts with (a shared machine's load explains its times)."""
    import importlib
    import os
    import platform

    facts: dict[str, object] = {
        "date_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
        "platform": platform.platform(), "python": platform.python_version(),
        "cpus": os.cpu_count(), "load_average_at_start": os.getloadavg()}
    for name in ("numpy", *packages):
        try:
            facts[name] = getattr(importlib.import_module(name), "__version__", "?")
        except ImportError:
            facts[name] = "not installed"
    return facts


class RunLog:
    """Appends each run (a dataclass) to a JSON-lines file as soon as it finishes, after a
    first line with the machine facts, so that a crash loses nothing measured."""

    def __init__(self, path: Path, meta: dict[str, object]) -> None:
        import json

        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"meta": meta}) + "\n")
        self.runs: list = []

    def add(self, run):
        """Record ``run`` (and keep it in :attr:`runs`); returns it."""
        import json
        from dataclasses import asdict

        self.runs.append(run)
        with self.path.open("a") as f:
            f.write(json.dumps(asdict(run), default=str) + "\n")
        self.show(run)
        return run

    def show(self, run) -> None:
        """Print one progress line (subclasses say what)."""


def keep_if_better(paths: OutputPaths, record, instance_path: Path, best_known: float,
                   label: str | None = None) -> Path | None:
    """Save a verified solve result whose cost is below the library's best-known value.

    A time-limited anytime run is not reproducible from its seed alone (how far the search
    gets depends on the machine's speed and load), so a benchmark's better solution would
    be lost if only its cost were logged.  It goes to ``<table>.solutions/`` as a
    solve-result file, and the line printed says how to offer it to the library
    (``orderbench reference FILE --solution PATH``, docs/contributing-results.md).
    ``label`` (default: the solver's name) tells apart contenders of one solver with
    different options.  Returns the file written, or None when the cost is not strictly
    lower.
    """
    from orderbench.instance_io import atomic_write_text

    if record.cost is None or record.meetings is None or not record.cost < best_known:
        return None
    folder = paths.table.parent / f"{paths.table.stem}.solutions"
    folder.mkdir(parents=True, exist_ok=True)
    tag = "".join(c if c.isalnum() or c in "-_" else "_" for c in (label or record.solver))
    target = folder / f"{record.instance}-{record.problem}-{tag}-s{record.seed}.json"
    atomic_write_text(target, record.to_json())
    print(f"{record.instance}: {record.solver} found {record.cost!r} < best known "
          f"{best_known!r}; to store it: .venv/bin/orderbench reference {instance_path} "
          f"--solution {target}", file=sys.stderr)
    return target
