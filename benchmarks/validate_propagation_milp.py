"""Validation of propagation ``branch-and-cut`` against ``exact-dp`` on many small instances.

For every generator family (``orderbench.generate.FAMILIES``; ``paper`` at its only size),
n = 5 .. 9 and a few seeds, each variant of ``branch-and-cut`` (default, the
``exact-bounded`` warm start, the ``layered`` formulation) must

- return a sequence whose verified cost is at least the optimum,
- report a bound at most the optimum (a bound above it is a bug), and
- when it says ``optimal``, match the optimum.

It is slower than a unit test (minutes), so it is a script; it exits non-zero on any
violation and writes the table of counts (proven / run, violations) as the benchmarks do.

Usage::

    OMP_NUM_THREADS=1 nice -n 10 .venv/bin/python benchmarks/validate_propagation_milp.py \\
        [--sizes 5,6,7,8,9] [--seeds 2] [--time-limit 30] [--out PATH]
"""

from __future__ import annotations

import argparse
import sys

from orderbench.generate import FAMILIES, generate
from orderbench.solve import solve
from _output import add_output_arguments, machine_facts, output_paths, require_modules, write_table

VARIANTS = {
    "default": {},
    "exact-bounded start": {"warm_start": "exact-bounded"},
    "layered": {"formulation": "layered"},
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="5,6,7,8,9")
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--time-limit", type=float, default=30.0)
    add_output_arguments(parser, "propagation_milp_validation.md")
    args = parser.parse_args(argv)
    require_modules({"pyscipopt": "pyscipopt"})
    sizes = [int(s) for s in args.sizes.split(",") if s]
    counts: dict[tuple[str, str], list[int]] = {}  # (family, variant) -> [runs, proven, violations]
    problems: list[str] = []
    for family, spec in FAMILIES.items():
        family_sizes = [spec.default_n] if family == "paper" else sizes
        for n in family_sizes:
            for seed in range(args.seeds):
                inst = generate(family, n, seed)
                exact = solve(inst, "propagation", "exact-dp", time_limit_s=600, seed=0)
                if exact.status != "optimal":
                    problems.append(f"{family} n={n} s={seed}: exact-dp {exact.status}")
                    continue
                opt = exact.cost
                for variant, options in VARIANTS.items():
                    rec = solve(inst, "propagation", "branch-and-cut", time_limit_s=args.time_limit,
                                seed=0, options=options)
                    c = counts.setdefault((family, variant), [0, 0, 0])
                    c[0] += 1
                    bad = []
                    if rec.status in ("invalid", "error") or rec.cost is None:
                        bad.append(f"status {rec.status}: {rec.message}")
                    else:
                        if rec.cost < opt * (1 - 1e-9):
                            bad.append(f"cost {rec.cost} below the optimum {opt}")
                        if rec.bound is not None and rec.bound > opt * (1 + 1e-9):
                            bad.append(f"bound {rec.bound} above the optimum {opt}")
                        if rec.status == "optimal":
                            c[1] += 1
                            if abs(rec.cost - opt) > 1e-7 * max(1.0, opt):
                                bad.append(f"'optimal' {rec.cost} but the optimum is {opt}")
                    if bad:
                        c[2] += 1
                        problems.extend(f"{family} n={n} s={seed} {variant}: {b}" for b in bad)
                    print(f"{family:13s} n={n} s={seed} {variant:20s} {rec.status:9s} "
                          f"cost {rec.cost} bound {rec.bound} opt {opt} {'BAD' if bad else 'ok'}",
                          flush=True)
    lines = ["# Propagation branch-and-cut validated against exact-dp", "",
             "Command: `OMP_NUM_THREADS=1 nice -n 10 .venv/bin/python "
             f"benchmarks/validate_propagation_milp.py --sizes {args.sizes} --seeds {args.seeds} "
             f"--time-limit {args.time_limit:g}`", "",
             "Machine: " + ", ".join(f"{k} {v}" for k, v in machine_facts("pyscipopt").items()), "",
             "Per family and variant: runs, runs proven optimal within the limit, runs with a "
             "violation (cost below the optimum, bound above it, or a wrong 'optimal').", "",
             "| family | " + " | ".join(VARIANTS) + " |",
             "| --- | " + " | ".join("---" for _ in VARIANTS) + " |"]
    for family in FAMILIES:
        cells = []
        for variant in VARIANTS:
            runs, proven, bad = counts.get((family, variant), [0, 0, 0])
            cells.append(f"{proven} / {runs} proven, {bad} violations")
        lines.append(f"| {family} | " + " | ".join(cells) + " |")
    lines += ["", "Violations: " + ("none" if not problems else ""), *[f"- {p}" for p in problems]]
    text = "\n".join(lines) + "\n"
    print(text)
    write_table(output_paths(args), text)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
