"""``orderbench reference``: store proven optima in instance files."""

from __future__ import annotations

import argparse
import math

from orderbench.errors import OrderbenchError
from orderbench.problems import PROBLEM_KINDS


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reference", help="prove optima and store them in instance files",
        description="Solve each instance with an exact solver (no-propagation: held-karp, "
        "then milp; propagation: exact-dp, then milp) and write the verified optimum into "
        "the file's 'reference' block. Only proven values are written; each file is "
        "rewritten atomically as soon as its values are known.")
    p.add_argument("files", nargs="+", metavar="FILE", help="instance file(s), updated in place")
    p.add_argument("--problem", action="append", choices=PROBLEM_KINDS, default=None,
                   help="problem(s) to do (default: both)")
    p.add_argument("--time-limit", type=float, default=60.0, metavar="S", dest="time_limit_s",
                   help="time limit per exact solve in seconds (default 60)")
    p.add_argument("--recompute", action="store_true",
                   help="solve again even where a proven value is stored")
    p.set_defaults(func=cmd_reference)


def cmd_reference(args: argparse.Namespace) -> int:
    from orderbench.instance_io import read_instance
    from orderbench.references import ReferenceStatus, update_reference_file

    if not (math.isfinite(args.time_limit_s) and args.time_limit_s > 0):
        raise OrderbenchError(f"--time-limit must be a positive number of seconds, got {args.time_limit_s}")
    problems = tuple(args.problem or PROBLEM_KINDS)
    for path in args.files:  # read every file first: a bad one stops before any work
        read_instance(path)
    unproven = 0
    for path in args.files:
        for out in update_reference_file(path, problems, time_limit_s=args.time_limit_s,
                                         recompute=args.recompute):
            value = out.block.get("value") if out.block else None
            shown = f"{value:.9g}" if isinstance(value, float) else out.status.value
            how = f"by {out.solver} in {out.runtime_s:.2f} s" if out.solver else "(already stored)"
            if out.status is ReferenceStatus.UNPROVEN:
                unproven += 1
                how = "no exact solver proved it within the limit; file unchanged"
            print(f"{path}  {out.problem:<15} {shown:<14} {how}")
    return 1 if unproven else 0
