"""``orderbench instances``: list, filter and index the shipped instance library."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    from orderbench.cli.conventions import add_problem_argument
    from orderbench.generate import FAMILIES
    from orderbench.library import SUITES

    p = sub.add_parser(
        "instances", help="list the instance library's suites and instances, with references",
        description="List the instances of a suite from its manifest (one row per instance: "
        "family, n, seed and per problem the reference status, value, bound and gap), "
        "filtered by size, family and reference status. With --write-manifest DIR, rebuild "
        "DIR/manifest.csv from the instance files instead.")
    p.add_argument("--suite", default=None, choices=sorted(SUITES), metavar="NAME",
                   help=f"suite to list ({', '.join(SUITES)}); without it, the suites themselves")
    p.add_argument("--n", default=None, metavar="RANGE",
                   help="sizes: 50, 50..200, ..30 or 500..")
    p.add_argument("--family", action="append", default=None, metavar="NAME",
                   choices=tuple(FAMILIES), help=f"family (repeatable): {', '.join(FAMILIES)}")
    add_problem_argument(p, default=None,
                         help="with --status: the problem whose reference status counts (A/B)")
    p.add_argument("--status", default=None, choices=["optimal", "best-known", "infeasible", "none"],
                   help="only instances whose reference has this status")
    p.add_argument("--files", action="store_true", help="print only the file paths (for scripts)")
    p.add_argument("--json", action="store_true", help="rows as JSON")
    p.add_argument("--write-manifest", default=None, metavar="DIR", type=Path,
                   help="rebuild DIR/manifest.csv from its instance files")
    p.set_defaults(func=cmd_instances)


def cmd_instances(args: argparse.Namespace) -> int:
    from orderbench import library
    from orderbench.problems import ProblemKind

    if args.write_manifest is not None:
        path = library.write_manifest(args.write_manifest)
        print(f"manifest written to {path}", file=sys.stderr)
        return 0
    if args.suite is None:
        given = [flag for flag, value in (("--n", args.n), ("--family", args.family),
                                          ("--problem", args.problem), ("--status", args.status),
                                          ("--files", args.files)) if value]
        if given:  # they select rows of a suite; silently listing the suites would mislead
            raise library.LibraryError(f"{', '.join(given)} select(s) instances of a suite: "
                                       "give --suite NAME (orderbench instances lists them)")
        if args.json:
            from dataclasses import asdict

            print(json.dumps([asdict(suite) for suite in library.SUITES.values()], indent=1))
            return 0
        for suite in library.SUITES.values():
            tiers = ", ".join(f"n {t.n_min}..{t.n_max if t.n_max < 10**9 else ''}: "
                              f"{t.time_limit_s:g} s" for t in suite.tiers)
            # A suite that keeps only some sizes, seeds or families says which.
            kept = "".join(f"; {label} {', '.join(map(str, values))}" for label, values in
                           (("n =", suite.sizes), ("seeds", suite.seeds),
                            ("families", suite.families)) if values)
            print(f"{suite.name:<9} {suite.description}\n{'':<9} instances/{suite.folder}/; "
                  f"{tiers}{kept}")
        return 0
    if args.problem and not args.status:
        raise library.LibraryError("--problem only says whose reference --status counts: "
                                   "give --status too (the table shows both problems)")
    problem = str(ProblemKind(args.problem)) if args.problem else None
    suite = library.get_suite(args.suite)
    try:
        sizes = library.SizeRange.parse(args.n) if args.n is not None else None
    except library.LibraryError as exc:  # the library says "n:"; the user typed --n
        raise library.LibraryError(f"--{exc}") from None
    rows = library.select(suite.rows(), sizes=sizes, families=args.family or (),
                          status=args.status, problem=problem)
    folder = suite.folder_path()
    if args.files:
        for r in rows:
            print(folder / r.file)
        return 0
    if args.json:
        print(json.dumps([_row_dict(r, suite) for r in rows], indent=1))
        return 0
    print(_table(rows, suite))
    return 0


def _row_dict(row, suite) -> dict:
    from dataclasses import asdict

    doc = asdict(row)
    doc["time_limit_s"] = suite.time_limit_for(row.n)
    return doc


def _table(rows, suite) -> str:
    from orderbench.problems import PROBLEM_KINDS

    def ref(r, p):
        x = r.reference(p)
        if x.value is None:
            return f"{x.status:<10} {'':>12} {'':>8}"
        gap = "" if x.gap is None else f"{100 * x.gap:.2f}%"
        return f"{x.status:<10} {x.value:>12.6g} {gap:>8}"

    head = f"{'name':<26} {'n':>5} {'limit':>6}  " + "  ".join(
        f"{p + ' (status value gap)':<32}" for p in PROBLEM_KINDS)
    lines = [head]
    for r in rows:
        limit = suite.time_limit_for(r.n)
        lines.append(f"{r.name:<26} {r.n:>5} {limit:>5g}s  "
                     + "  ".join(f"{ref(r, p):<32}" for p in PROBLEM_KINDS))
    lines.append(f"{len(rows)} instance(s) of suite {suite.name} (instances/{suite.folder}/)")
    return "\n".join(lines)
