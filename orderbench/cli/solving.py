"""``orderbench solve`` and ``orderbench solvers``."""

from __future__ import annotations

import argparse
import json
import math

from orderbench.instance_io import read_instance
from orderbench.problems import PROBLEM_KINDS
from orderbench.registry import available_solvers


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("solve", help="solve one instance with one solver",
                       description="Solve one instance; the reported cost is the verifier's.")
    p.add_argument("instance", help="instance file (JSON, SPEC 4)")
    p.add_argument("--problem", required=True, choices=PROBLEM_KINDS)
    p.add_argument("--solver", required=True,
                   help="registered solver name, or path/to/module.py:ClassName")
    p.add_argument("--time-limit", type=float, default=60.0, metavar="S", dest="time_limit_s",
                   help="time limit in seconds (default 60)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="solver option (JSON value), may repeat")
    p.add_argument("--json", action="store_true", help="print the SPEC 5 result JSON")
    p.set_defaults(func=cmd_solve)

    q = sub.add_parser("solvers", help="list the registered solvers")
    q.add_argument("--json", action="store_true", help="print as JSON")
    q.add_argument("--file", action="append", default=[], dest="files",
                   metavar="PATH.py:CLASS", help="also list a solver loaded from a file")
    q.set_defaults(func=cmd_solvers)


def parse_options(items: list[str], *, bare_strings: bool = True) -> dict[str, object]:
    """``KEY=VALUE`` command-line options; VALUE is JSON (``3``, ``0.5``, ``"highs"``).

    With ``bare_strings`` a VALUE that is not JSON is taken as a string (``backend=highs``);
    without, it is an error that says how to write it.
    """
    from orderbench.errors import OrderbenchError

    out: dict[str, object] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise OrderbenchError(f"--option must be KEY=VALUE, got {item!r}")
        try:
            out[key] = json.loads(raw)
        except json.JSONDecodeError:
            if not bare_strings:
                raise OrderbenchError(f"--option {key}: {raw!r} is not a JSON value "
                                      "(numbers as 0.01, strings in double quotes)") from None
            out[key] = raw
    return out


def cmd_solve(args: argparse.Namespace) -> int:
    from orderbench.errors import OrderbenchError
    from orderbench.solve import solve

    # inf would be stored in the SPEC 5 record, which must stay valid JSON.
    if not (math.isfinite(args.time_limit_s) and args.time_limit_s > 0):
        raise OrderbenchError(f"--time-limit must be a positive number of seconds, got {args.time_limit_s}")
    if args.seed < 0:
        raise OrderbenchError(f"--seed must be >= 0, got {args.seed}")
    from orderbench.cli import arguments as arg

    arg.check_seconds(args.time_limit_s, "--time-limit")
    arg.check_int(args.seed, "--seed", minimum=0, maximum=arg.MAX_SEED)
    instance = read_instance(args.instance)
    options = parse_options(args.option)
    from orderbench.watchdog import watchdog

    try:
        # A solver that ignores its limit must not block the command forever.
        with watchdog(args.time_limit_s, what=f"solver {args.solver!r}"):
            record = solve(instance, args.problem, args.solver, time_limit_s=args.time_limit_s,
                           seed=args.seed, options=options)
    except TypeError as exc:
        raise OrderbenchError(f"solver {args.solver!r}: bad option ({exc})") from None
    if args.json:
        print(record.to_json(indent=None))
    else:
        cost = "-" if record.cost is None else f"{record.cost:.9g}"
        bound = "-" if record.bound is None else f"{record.bound:.9g}"
        print(f"{record.instance}  {record.problem}  {record.solver}: {record.status}  "
              f"cost {cost}  bound {bound}  {record.runtime_s:.3f} s")
        if record.meetings is not None:
            print("meetings: " + " ".join(f"{i}->{j}" for i, j in record.meetings))
        if record.message:
            print(record.message)
    return 0 if record.status.is_solved else 1


def cmd_solvers(args: argparse.Namespace) -> int:
    import sys
    import warnings

    from orderbench.registry import load_file_solver, solver_name

    # A broken plug-in is a warning, never a crash; print it as one clean line each.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        found = available_solvers()
    for w in caught:
        print(f"orderbench: warning: {w.message}", file=sys.stderr)
    found += [load_file_solver(spec) for spec in getattr(args, "files", None) or []]
    rows = []
    for entry, cls in found:
        tags = cls.tags
        # A file solver is listed by its class's name; the origin column shows its file.
        rows.append({"name": solver_name(entry, cls), "class": entry.target,
                     "origin": entry.origin, "source": entry.source.value,
                     "distribution": entry.distribution,
                     "distribution_version": entry.distribution_version, **tags.to_dict()})
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    if not rows:
        print("no solvers registered")
        return 0
    header = f"{'name':<18} {'problems':<28} {'kind':<9} {'bound':<5} {'optional deps':<14} origin"
    print(header)
    print("-" * len(header))
    for r in rows:
        kind = "exact" if r["exact"] else "heuristic"
        deps = ",".join(r["optional_dependencies"]) or "-"
        print(f"{r['name']:<18} {','.join(r['problems']):<28} {kind:<9} "
              f"{'yes' if r['returns_bound'] else 'no':<5} {deps:<14} {r['origin']} ({r['class']})")
    return 0
