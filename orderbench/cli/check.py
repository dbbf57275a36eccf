"""``orderbench check-solver``: run the conformance kit on a registered or file solver."""

from __future__ import annotations

import argparse
import json

from orderbench.cli.conventions import add_problem_argument

#: Default per-check limit with ``--quick`` (its checks take a few seconds each).
QUICK_CHECK_TIME_LIMIT_S = 120.0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "check-solver", help="run the conformance kit on a solver",
        description="Run the conformance checks of orderbench.testing on a solver and print a "
                    "pass/fail table with the reason of every failure.  Exit status 1 when a "
                    "check fails.")
    p.add_argument("solver", metavar="NAME",
                   help="registered solver name, or path/to/module.py:ClassName")
    add_problem_argument(p, default=None,
                         help="check only this problem, by name or letter A/B (default: every "
                              "problem the solver supports)")
    p.add_argument("--quick", action="store_true",
                   help="smaller instances and shorter time limits (a few seconds)")
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="solver option (JSON value), may repeat")
    p.add_argument("--expect-fail", action="append", default=[], metavar="CHECK=REASON",
                   dest="expect_fail",
                   help="a known gap: report CHECK (name or name[problem]) as xfail, may repeat")
    p.add_argument("--check", action="append", default=None, metavar="NAME", dest="checks",
                   help="run only this check, may repeat")
    p.add_argument("--json", action="store_true", help="print the reports as JSON")
    p.add_argument("--check-time-limit", type=float, default=None, metavar="S",
                   dest="check_time_limit_s",
                   help="wall-clock limit of each check; one that overruns is killed and fails "
                        "(default 600, 120 with --quick)")
    p.add_argument("--memory-limit", type=int, default=4096, metavar="MB", dest="memory_limit_mb",
                   help="address-space cap of the checking process in MiB (0: none; default 4096)")
    p.set_defaults(func=cmd_check_solver)


def _expected(items: list[str]) -> dict[str, str]:
    from orderbench.errors import OrderbenchError

    out = {}
    for item in items:
        check, sep, reason = item.partition("=")
        if not sep or not check or not reason:
            raise OrderbenchError(f"--expect-fail must be CHECK=REASON, got {item!r}")
        out[check] = reason
    return out


def cmd_check_solver(args: argparse.Namespace) -> int:
    from orderbench.cli.solving import parse_options, typed_options
    from orderbench.errors import OrderbenchError
    from orderbench.registry import SolverSource, find_solver_classes

    from orderbench.cli.arguments import check_int, check_seconds
    from orderbench.testing.isolated import DEFAULT_CHECK_TIME_LIMIT_S, check_solver_isolated
    from orderbench.testing.kit import solver_checks, validate_expected

    check_limit_s = check_seconds(args.check_time_limit_s, "--check-time-limit")
    if check_limit_s is None:
        check_limit_s = QUICK_CHECK_TIME_LIMIT_S if args.quick else DEFAULT_CHECK_TIME_LIMIT_S
    check_int(args.memory_limit_mb, "--memory-limit", minimum=0, maximum=2**40)
    # As solve and run read them: typed, and an option the solver lacks named as such.
    options = typed_options(args.solver, args.problem, parse_options(args.option))
    expected = _expected(args.expect_fail)
    # The index in find_solver_classes' list is how the child process finds the same class.
    targets = list(enumerate(find_solver_classes(args.solver)))
    if args.problem is not None:
        targets = [(k, (e, c)) for k, (e, c) in targets if args.problem in c.tags.problems]
        if not targets:
            raise OrderbenchError(f"solver {args.solver!r} does not solve {args.problem} problems")
    reports = []
    for index, (entry, cls) in targets:
        try:
            solver = cls(**options)
        except TypeError as exc:
            raise OrderbenchError(f"solver {args.solver!r}: bad option ({exc})") from None
        try:  # argument errors are found here, before a process is started
            validate_expected(expected)
            solver_checks(solver, problem=args.problem, quick=args.quick, checks=args.checks)
        except ValueError as exc:  # unknown check names in --check / --expect-fail
            raise OrderbenchError(str(exc)) from None
        # The checks themselves run in a limited child process: a solver that exits,
        # crashes, hangs or eats memory fails its check instead of ending this command.
        try:
            report = check_solver_isolated(
                args.solver, index, options=options, problem=args.problem, quick=args.quick,
                checks=args.checks, expected_failed_checks=expected,
                check_time_limit_s=check_limit_s, memory_limit_mb=args.memory_limit_mb or None)
        except RuntimeError as exc:
            raise OrderbenchError(str(exc)) from None
        reports.append((entry, report))
        if not args.json:
            where = (entry.origin if entry.source is SolverSource.FILE
                     else f"{entry.origin}: {entry.target}")
            print(f"{report.solver}  [{where}]")
            print(report.format_table())
            print(report.summary())
            for o in report.unexpected_passes:
                print(f"note: {o.check} passed although listed as expected to fail")
            print()
    if args.json:
        print(json.dumps([{"name": e.name, "origin": e.origin, "target": e.target,
                           **r.to_dict()} for e, r in reports], indent=1))
    failed = [r for _, r in reports if not r.ok]
    if failed and not args.json:
        n = sum(len(r.failures) for r in failed)
        print(f"FAILED: {n} check(s) failed")
    return 1 if failed else 0
