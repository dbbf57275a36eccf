"""``orderbench calibrate``: the machine-speed factor that normalises runtimes."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    from orderbench.calibration import DEFAULT_CACHE

    p = sub.add_parser(
        "calibrate", help="time a fixed workload and store this machine's speed factor",
        description="Time orderbench's fixed calibration workload (a numba 2-opt kernel and a "
        "numpy Held-Karp kernel, each the minimum of several runs) and print the speed factor "
        "= reference machine's time / this machine's time. It is stored for later runs, whose "
        "reports then show normalised times (seconds on the reference machine) next to raw ones. "
        "Run it on a quiet machine.")
    p.add_argument("--repeats", type=int, default=5, metavar="K",
                   help="timed runs per kernel, the minimum counts (default 5)")
    p.add_argument("--output", "-o", type=Path, default=DEFAULT_CACHE, metavar="FILE",
                   help=f"where to store it (default {DEFAULT_CACHE})")
    p.add_argument("--json", action="store_true", help="print the calibration as JSON")
    p.set_defaults(func=cmd_calibrate)


def cmd_calibrate(args: argparse.Namespace) -> int:
    from orderbench import calibration
    from orderbench.errors import OrderbenchError

    from orderbench.cli.arguments import MAX_CALIBRATION_REPEATS, check_int

    if args.repeats < 1:
        raise OrderbenchError(f"--repeats must be at least 1, got {args.repeats}")
    check_int(args.repeats, "--repeats", minimum=1, maximum=MAX_CALIBRATION_REPEATS)
    if Path(args.output).is_dir():  # found before the workload runs, not after
        raise OrderbenchError(f"{args.output}: is a directory; -o names the file to store "
                              "the calibration in")
    cal = calibration.calibrate(repeats=args.repeats)
    path = calibration.save(cal, args.output)
    if args.json:
        print(json.dumps(cal.to_dict(), indent=1))
    else:
        kernels = ", ".join(f"{k} {v:.3f} s (reference {cal.reference_seconds[k]:.3f} s)"
                            for k, v in cal.kernel_seconds.items())
        print(f"speed factor {cal.speed_factor:.3f}  ({kernels})")
    print(f"calibration stored in {path}", file=sys.stderr)
    return 0
