"""``orderbench reference``: establish and check the reference values of instance files."""

from __future__ import annotations

import argparse
import math
import sys

from orderbench.cli.conventions import add_problem_argument
from orderbench.errors import OrderbenchError
from orderbench.problems import PROBLEM_KINDS

#: Exit status when a bound exceeds a verified cost (as ``orderbench report`` uses it).
BUG_EXIT_STATUS = 3


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reference", help="prove optima, find best-known values and bounds, store them in instance files",
        description="For each instance and problem: run the exact solvers (built-ins tagged "
        "exact, each up to its max_n) within the time limit, then the --heuristic runs asked "
        "for; merge what they establish into the file's 'reference' block by the library's "
        "rules (docs/library.md): a proven entry is never replaced, a best-known value only by "
        "a strictly lower verified cost, a bound above a verified cost is a bug (exit 3) and "
        "is never stored. Each file is rewritten atomically as soon as an entry changes; "
        "running again resumes. With --check, re-verify every stored value from its meetings.")
    p.add_argument("files", nargs="+", metavar="FILE", help="instance file(s), updated in place")
    add_problem_argument(p, action="append", default=None,
                         help="problem(s) to do, by name or letter A/B (default: both)")
    p.add_argument("--time-limit", type=float, default=60.0, metavar="S", dest="time_limit_s",
                   help="time limit per exact solve in seconds (default 60)")
    p.add_argument("--heuristic", action="append", default=[], metavar="NAME[:seeds=K,time=S]",
                   help="also run this solver (repeatable), e.g. local-search:seeds=3,time=60; "
                        "its best verified cost is a best-known value and any bound it proves "
                        "counts")
    p.add_argument("--recompute", action="store_true",
                   help="solve again even where a proven value is stored (and check agreement)")
    p.add_argument("--check", action="store_true",
                   help="only re-verify the stored values from their meetings (no solving)")
    p.add_argument("--solution", metavar="SOLUTION", default=None,
                   help="instead of solving, offer this solution (a solve-result file or a bare "
                        "list of meetings) to the one FILE: verified, and stored by the same "
                        "rules as a solver's finding (docs/contributing-results.md)")
    p.add_argument("--found-by", metavar="NAME", default=None,
                   help="with --solution: who found it (default: the result file's solver)")
    p.set_defaults(func=cmd_reference)


def cmd_reference(args: argparse.Namespace) -> int:
    from orderbench.instance_io import read_instance
    from orderbench.reference_values import ReferenceConflict
    from orderbench.references import HeuristicRun, ReferenceAction, update_reference_file

    from orderbench.cli.arguments import check_seconds

    if not (math.isfinite(args.time_limit_s) and args.time_limit_s > 0):
        raise OrderbenchError(f"--time-limit must be a positive number of seconds, got {args.time_limit_s}")
    check_seconds(args.time_limit_s, "--time-limit")
    try:
        heuristics = tuple(HeuristicRun.parse(h, default_time_limit_s=args.time_limit_s)
                           for h in args.heuristic)
    except ValueError as exc:
        raise OrderbenchError(f"--{exc}") from None
    for h in heuristics:
        _check_solver(h.solver)
    for path in args.files:  # read every file first: a bad one stops before any work
        read_instance(path)
    if args.solution is not None or args.found_by is not None:
        return _contribute(args)
    problems = tuple(args.problem or PROBLEM_KINDS)
    if args.check:
        return _check(args.files, problems)
    unproven = 0
    for path in args.files:
        try:
            outcomes = update_reference_file(path, problems, time_limit_s=args.time_limit_s,
                                             recompute=args.recompute, heuristics=heuristics)
        except ReferenceConflict as exc:
            print(f"orderbench: BUG: {path}: {exc} (nothing stored for it)", file=sys.stderr)
            return BUG_EXIT_STATUS
        except ValueError as exc:  # a malformed stored block
            raise OrderbenchError(str(exc)) from None
        for out in outcomes:
            entry = out.entry
            status, shown = _entry_text(entry)
            if out.status is ReferenceAction.KEPT:
                how = f"(already {status}; not solved again)"
            elif out.status is ReferenceAction.UNPROVEN:
                unproven += 1
                how = out.message
            else:
                gap = "" if entry is None or entry.gap in (None, 0.0) else f", gap {100 * entry.gap:.3f} %"
                how = f"{out.status.value}: {out.message}{gap} ({out.solver}, {out.runtime_s:.2f} s)"
            print(f"{path}  {out.problem:<15} {status:<10} {shown:<14} {how}")
    return 1 if unproven else 0


def _entry_text(entry) -> tuple[str, str]:
    """(status, value) of a stored entry as the output lines show them."""
    if entry is None:
        return "none", "-"
    return entry.status.value, "-" if entry.value is None else f"{entry.value:.9g}"


def _contribute(args: argparse.Namespace) -> int:
    """``--solution``: verify a solution found elsewhere and merge it into the one file."""
    import datetime

    from orderbench import __version__
    from orderbench.cli.instances import check_solution_is_for
    from orderbench.instance_io import read_instance, read_solution_document
    from orderbench.reference_values import Provenance, ReferenceConflict
    from orderbench.references import contribute_solution

    if args.solution is None:
        raise OrderbenchError("--found-by names who found a --solution; give the solution too")
    clashing = [flag for flag, given in (("--check", args.check), ("--recompute", args.recompute),
                                         ("--heuristic", bool(args.heuristic))) if given]
    if clashing:
        raise OrderbenchError(f"--solution stores a given solution; it does not combine with "
                              f"{', '.join(clashing)}")
    if len(args.files) != 1:
        raise OrderbenchError(f"--solution is for one instance file, got {len(args.files)}")
    path = args.files[0]
    doc = read_solution_document(args.solution)
    problems = list(dict.fromkeys(args.problem or ()))
    problem = problems[0] if len(problems) == 1 else doc.get("problem")
    if len(problems) > 1:
        raise OrderbenchError("--solution is for one problem; give --problem once")
    if problem not in PROBLEM_KINDS:
        raise OrderbenchError(f"{args.solution}: no valid 'problem' field ({problem!r}); "
                              "say which with --problem")
    if args.problem and doc.get("problem") not in (None, problem):
        raise OrderbenchError(f"{args.solution}: a {doc['problem']} result, not {problem}")
    check_solution_is_for(doc, read_instance(path), args.solution, path)
    solver = args.found_by if args.found_by is not None else doc.get("solver")
    if not isinstance(solver, str) or not solver.strip():
        raise OrderbenchError(f"{args.solution}: no 'solver' field; say who found it with --found-by")
    from_result = isinstance(doc.get("solver"), str) and "status" in doc
    fields = {"solver": solver.strip(), "date": datetime.date.today().isoformat(),
              "options": doc.get("options", {}) if from_result else {},
              "time_limit_s": doc.get("time_limit_s") if from_result else None,
              "seed": doc.get("seed") if from_result else None,
              "orderbench": __version__ if from_result else None}
    try:
        found_by = Provenance.from_dict(fields, args.solution)
        outcome = contribute_solution(path, problem, doc["meetings"], found_by)
    except ReferenceConflict as exc:
        print(f"orderbench: BUG: {path}: {exc} (nothing stored for it)", file=sys.stderr)
        return BUG_EXIT_STATUS
    except ValueError as exc:  # a malformed stored block or provenance field
        raise OrderbenchError(str(exc)) from None
    status, shown = _entry_text(outcome.entry)
    print(f"{path}  {problem:<15} {status:<10} {shown:<14} {outcome.status.value}: "
          f"{outcome.message} ({found_by.label()})")
    return 0


def _check_solver(name: str) -> None:
    from orderbench.errors import SolverNotFoundError
    from orderbench.registry import find_solver_classes

    try:
        find_solver_classes(name)
    except SolverNotFoundError as exc:
        raise OrderbenchError(f"--heuristic: {exc}") from None


def _check(files: list[str], problems: tuple[str, ...]) -> int:
    from orderbench.references import CheckVerdict, check_reference_file

    worst = 0
    for path in files:
        checks = check_reference_file(path)
        for problem in problems:  # say so, rather than print nothing for the file
            if not any(c.problem == problem for c in checks):
                print(f"{path}  {problem:<15} {'none':<6} no reference stored")
        for c in checks:
            # An entry under an unknown problem name is wrong whatever --problem asks for.
            if c.problem not in problems and c.problem in PROBLEM_KINDS:
                continue
            print(f"{c.path}  {c.problem:<15} {c.verdict.value:<6} {c.message}")
            if c.verdict is CheckVerdict.BUG:
                worst = BUG_EXIT_STATUS
            elif c.verdict is CheckVerdict.WRONG and worst == 0:
                worst = 1
    return worst
