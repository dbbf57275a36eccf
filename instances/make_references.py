"""Give the standard library its reference values (resumable; hours with the default budget).

For each instance of ``instances/standard/`` (smallest first) and each problem, this runs
``orderbench reference`` with

- the exact solvers (built-ins tagged exact, each up to its ``max_n``) with a per-instance
  budget of ``--exact-time-limit`` seconds (default 600: what can be proven in ten minutes
  on 2 cores is proven; a time-out still gives a verified incumbent and a proven bound);
- the heuristic runs of ``--heuristics`` for the sizes above the exact solvers' reach
  (default: 3 seeds of 60 s of each strong heuristic, ``STRONG_HEURISTIC_NAMES``:
  ``local-search`` and ``lkh`` for no-propagation, ``local-search`` and ``gtsp`` for
  propagation, plus the propagation bounding solver), each verified;

and merges the findings into each file by the library's rules (docs/library.md): proven
entries are skipped, best-known values improve only, a bound above a verified cost stops the
script with exit status 3.  Files are rewritten atomically one at a time, so the script can
be stopped and started again at any moment: it resumes where it stopped.  At the end it
rebuilds ``manifest.csv`` and writes ``REFERENCES.md`` with the totals (status counts per
problem and size, the largest proven n per family, the largest gap, the time spent).

    .venv/bin/python instances/make_references.py                    # the full budget
    .venv/bin/python instances/make_references.py --n ..30 --exact-time-limit 60
    .venv/bin/python instances/make_references.py --n 500.. --problem no-propagation --exact branch-and-cut
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from pathlib import Path

from orderbench import library
from orderbench.problems import PROBLEM_KINDS
from orderbench.reference_values import ReferenceConflict
from orderbench.references import HeuristicRun, update_reference_file
from orderbench.registry import available_solvers

FOLDER = library.INSTANCES_DIR / "standard"

#: The log of every run of this script (what REFERENCES.md lists under its runs).
RUN_LOG = "references-runs.jsonl"

#: Solvers whose only job is a lower bound; run for references when they are registered.
BOUND_SOLVER_NAMES = ("lower-bound",)

#: The strongest heuristics per problem at the sizes past the exact solvers (measured in
#: docs/no-propagation-solvers.md and docs/propagation-solvers.md): LKH-3 beside our local
#: search for the TSP core, and the GTSP reduction, well ahead of local search at n >= 100.
#: Each runs when registered (``lkh`` needs the optional ``elkai``).
STRONG_HEURISTIC_NAMES = {"no-propagation": ("local-search", "lkh"),
                          "propagation": ("local-search", "gtsp")}


def default_heuristics(problem: str, time_limit_s: float, seeds: int) -> tuple[HeuristicRun, ...]:
    """The problem's strong heuristics with ``seeds`` seeds each, plus a registered bounding
    solver for the problem (one run: it is deterministic in its bound)."""
    names = {entry.name for entry, cls in available_solvers(problem)}
    runs = [HeuristicRun(name, seeds, time_limit_s) for name in STRONG_HEURISTIC_NAMES[problem]
            if name in names]
    runs += [HeuristicRun(name, 1, time_limit_s) for name in BOUND_SOLVER_NAMES if name in names]
    return tuple(runs)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", default=None, help="sizes to do: 50, 50..200, ..30 (default all)")
    parser.add_argument("--family", action="append", default=None)
    parser.add_argument("--problem", action="append", choices=PROBLEM_KINDS, default=None)
    parser.add_argument("--exact-time-limit", type=float, default=600.0, metavar="S")
    parser.add_argument("--heuristic-time-limit", type=float, default=60.0, metavar="S")
    parser.add_argument("--heuristic-seeds", type=int, default=3, metavar="K")
    parser.add_argument("--heuristic", action="append", default=None, metavar="NAME[:seeds=K,time=S]",
                        help="replace the default heuristic runs (repeatable)")
    parser.add_argument("--exact", action="append", default=None, metavar="NAME",
                        help="try only these exact solvers (repeatable; default every built-in "
                             "exact solver that applies, capped ones first)")
    args = parser.parse_args(argv)
    # Bad arguments are refused before any file is touched, with one line naming the option.
    try:
        sizes = library.SizeRange.parse(args.n) if args.n else None
    except library.LibraryError as exc:
        parser.error(f"--{exc}")  # the message starts "n: ..."; the option is --n
    try:
        for text in args.heuristic or ():
            HeuristicRun.parse(text, default_time_limit_s=args.heuristic_time_limit)
    except ValueError as exc:
        parser.error(f"--heuristic: {exc}")
    manifest = library.build_manifest(FOLDER)
    known_families = {row.family for row in manifest}
    for family in args.family or ():
        if family not in known_families:
            parser.error(f"--family: no family {family!r} in {FOLDER}; "
                         f"known: {', '.join(sorted(known_families))}")
    rows = library.select(manifest, sizes=sizes, families=args.family or ())
    problems = tuple(args.problem or PROBLEM_KINDS)
    spent: dict[str, float] = defaultdict(float)
    started = time.time()
    for row in rows:
        for problem in problems:
            if args.heuristic:
                runs = tuple(HeuristicRun.parse(h, default_time_limit_s=args.heuristic_time_limit)
                             for h in args.heuristic)
            else:
                runs = default_heuristics(problem, args.heuristic_time_limit, args.heuristic_seeds)
            try:
                # Exact solvers first; the heuristic runs only happen when they prove nothing.
                (out,) = update_reference_file(FOLDER / row.file, (problem,),
                                               time_limit_s=args.exact_time_limit,
                                               heuristics=runs,
                                               exact=None if args.exact is None else tuple(args.exact))
            except ReferenceConflict as exc:
                print(f"BUG: {row.file} {problem}: {exc}", file=sys.stderr)
                return 3
            spent[problem] += out.runtime_s
            entry = out.entry
            shown = "-" if entry is None or entry.value is None else f"{entry.value:.9g}"
            print(f"{row.file:<28} {problem:<15} {out.status.value:<10} {shown:<14} "
                  f"{out.runtime_s:8.1f} s  {out.message}", flush=True)
    library.write_manifest(FOLDER)
    write_totals(FOLDER, args, spent, time.time() - started)
    return 0


def write_totals(folder: Path, args: argparse.Namespace, spent: dict[str, float],
                 wall_s: float) -> None:
    """Log this run in ``RUN_LOG`` and rewrite REFERENCES.md."""
    from orderbench.instance_io import atomic_write_text

    log_path = folder / RUN_LOG
    runs = _read_runs(log_path)
    runs.append({"command": " ".join([".venv/bin/python instances/make_references.py",
                                      *sys.argv[1:]]),
                 "date": time.strftime("%Y-%m-%d", time.gmtime()),
                 "solver_time_h": {p: round(s / 3600, 3) for p, s in spent.items()},
                 "wall_time_h": round(wall_s / 3600, 3)})
    atomic_write_text(log_path, "".join(json.dumps(r, sort_keys=True) + "\n" for r in runs))
    render_totals(folder)


def render_totals(folder: Path) -> None:
    """REFERENCES.md: what the library's references are, and the runs that made them."""
    from orderbench.instance_io import atomic_write_text

    rows = library.load_manifest(folder)
    lines = ["# References of instances/standard", "",
             "Made by `instances/make_references.py` (docs/library.md). Status counts per "
             "problem and size; `gap` is (value - bound) / value, the largest among the "
             "size's instances that have a bound.", ""]
    for problem in PROBLEM_KINDS:
        lines += [f"## {problem}", "", "| n | optimal | best-known | with bound | largest gap | none |",
                  "|---:|---:|---:|---:|---:|---:|"]
        by_n: dict[int, list] = defaultdict(list)
        for r in rows:
            by_n[r.n].append(r.reference(problem))
        for n in sorted(by_n):
            refs = by_n[n]
            gaps = [x.gap for x in refs if x.gap is not None and x.status == "best-known"]
            count = {s: sum(x.status == s for x in refs) for s in ("optimal", "best-known", "none")}
            with_bound = sum(x.status == "best-known" and x.bound is not None for x in refs)
            gap = f"{100 * max(gaps):.2f} %" if gaps else "-"
            lines.append(f"| {n} | {count['optimal']} | {count['best-known']} | {with_bound} "
                         f"| {gap} | {count['none']} |")
        proven: dict[str, int] = {}
        for r in rows:
            if r.reference(problem).status == "optimal":
                proven[r.family] = max(proven.get(r.family, 0), r.n)
        lines += ["", "Largest n proven per family: " + ", ".join(
            f"{f} {n}" for f, n in sorted(proven.items())) + ".", ""]
    lines += ["## The runs that made them", "",
              "| date | command | solver time (h) | wall time (h) |", "|---|---|---|---:|"]
    for r in _read_runs(folder / RUN_LOG):
        solver = ", ".join(f"{p} {h:g}" for p, h in r["solver_time_h"].items()) or "-"
        lines.append(f"| {r['date']} | `{r['command']}` | {solver} | {r['wall_time_h']:g} |")
    atomic_write_text(folder / "REFERENCES.md", "\n".join(lines) + "\n")


def _read_runs(path: Path) -> list[dict]:
    """The run log (one JSON object a line); a missing log is an empty one."""
    try:
        return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()
                if line.strip()]
    except FileNotFoundError:
        return []


if __name__ == "__main__":
    sys.exit(main())
