"""Run the conformance kit on every registered solver and tabulate the outcome.

Usage::

    .venv/bin/python benchmarks/conformance_kit.py [--quick] [--solvers a,b] [--replace | --out PATH]

Writes a new file in ``results/benchmarks/runs/`` (``--replace``: the shipped
``results/benchmarks/conformance_kit[_quick].md``) with one row per solver class: checks
passed / failed / skipped, kit wall time, and the reason of every failure) and prints it.
The kit runs solvers in this process one after another, so the times are those of a
single core; on a shared machine they vary with the load.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import warnings
from pathlib import Path

from orderbench.registry import available_solvers
from orderbench.testing import CheckStatus, check_solver
from _output import add_output_arguments, output_paths, write_table

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the quick kit")
    parser.add_argument("--solvers", help="comma-separated names (default: all)")
    add_output_arguments(parser, "conformance_kit.md")
    args = parser.parse_args(argv)
    if args.quick:
        parser.set_defaults(_default_output_name="conformance_kit_quick.md")
        args = parser.parse_args(argv)
    wanted = set(args.solvers.split(",")) if args.solvers else None
    mode = "quick" if args.quick else "full"
    paths = output_paths(args)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # PuLP 3 talks about PuLP 4
        rows, failures = [], []
        for entry, cls in available_solvers():
            if wanted is not None and entry.name not in wanted:
                continue
            start = time.perf_counter()
            report = check_solver(cls(), quick=args.quick)
            elapsed = time.perf_counter() - start
            counts = report.counts()
            rows.append(f"| {entry.name} | {cls.__name__} | {','.join(sorted(cls.tags.problems))} "
                        f"| {counts['passed']} | {counts['failed']} | {counts['skipped']} "
                        f"| {elapsed:.2f} | {'pass' if report.ok else 'FAIL'} |")
            failures += [f"- `{entry.name}` ({cls.__name__}) `{o.check}`: {o.reason}"
                         for o in report.outcomes if o.status is CheckStatus.FAILED]
            print(f"{entry.name} {cls.__name__}: {report.summary()}", file=sys.stderr)
    command = " ".join([".venv/bin/python", "benchmarks/conformance_kit.py",
                        *(argv if argv is not None else sys.argv[1:])])
    machine = (f"{_cpu_model()}, {os.cpu_count()} cores, Python {platform.python_version()} "
               "(machine shared with other jobs: times are indicative)")
    lines = [f"# Conformance kit ({mode}) on every registered solver", "",
             f"Machine: {machine}; command: `{command}`", "", "| solver | class | problems | passed | failed | skipped | kit time (s) | result |",
             "| --- | --- | --- | ---: | ---: | ---: | ---: | --- |", *rows, ""]
    lines += ["## Failures", "", *(failures or ["none"]), ""]
    text = "\n".join(lines)
    write_table(paths, text)
    print(text)
    return 0 if not failures else 1


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.partition(":")[2].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


if __name__ == "__main__":
    raise SystemExit(main())
