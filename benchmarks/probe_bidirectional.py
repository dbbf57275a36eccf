"""Live states per layer of ``exact-bounded``'s forward sweep and of the bidirectional one.

One exact sweep of each at fixed thresholds (a work-independent measure): the forward sweep
(:func:`orderbench.solvers.propagation.exact_bounded.sparse_dp`) and the sweep from both
ends (:func:`orderbench.solvers.propagation.exact_bounded_backward.bidirectional_dp`), with
the same forward group tables; the table lists their live states per layer (forward
layers 1, 2, ...; backward layers n - 1, n - 2, ...) and the layer where the halves met.

Usage::

    .venv/bin/python benchmarks/probe_bidirectional.py --family uniform --n 22 --seed 0
        --groups 12,2 --prefix-groups 12,2 --thresholds 1.10,1.14622 [--out PATH]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _output import add_output_arguments, machine_facts, output_paths, write_table  # noqa: E402

from orderbench.generate import generate  # noqa: E402
from orderbench.problems import make_problem  # noqa: E402
from orderbench.solvers.kit.deadline import Deadline  # noqa: E402
from orderbench.solvers.propagation.common import MeetingArrays  # noqa: E402
from orderbench.solvers.propagation.exact_bounded import sparse_dp  # noqa: E402
from orderbench.solvers.propagation.exact_bounded_backward import (  # noqa: E402
    PrefixTables, bidirectional_dp)
from orderbench.solvers.propagation.exact_bounded_tables import Tables  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--family", default="uniform")
    parser.add_argument("--n", type=int, default=22)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--groups", default="12,2", help="forward groups,splits")
    parser.add_argument("--prefix-groups", default="12,2", help="prefix groups,splits")
    parser.add_argument("--thresholds", default="1.10,1.14622")
    parser.add_argument("--time-limit", type=float, default=300.0, help="per sweep (s)")
    parser.add_argument("--forward-only", action="store_true",
                        help="only the forward sweep (its layer profile)")
    add_output_arguments(parser, "bidirectional_probe.md")
    args = parser.parse_args()
    paths = output_paths(args)
    inst = generate(args.family, args.n, args.seed)
    arrays = MeetingArrays.from_problem(make_problem(inst, "propagation"))
    fg, fs = (int(x) for x in args.groups.split(","))
    pg, ps = (int(x) for x in args.prefix_groups.split(","))
    tab = Tables.of(arrays, inst.positions, seed=0, groups=fg, splits=fs)
    pre = (None if args.forward_only else
           PrefixTables.of(arrays, tab, inst.positions, groups=pg, splits=ps, seed=0))
    lines = [f"# Bidirectional probe: {args.family} n = {args.n} seed {args.seed}", "",
             f"Forward groups {fg} x {fs}, prefix groups {pg} x {ps}; {machine_facts()}", "",
             "| threshold | sweep | status | live states | time (s) | join layer | "
             "live states per layer |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for t in (float(x) for x in args.thresholds.split(",")):
        began = time.perf_counter()
        fwd = sparse_dp(arrays, t, deadline=Deadline(args.time_limit), max_bytes=3e9, tables=tab)
        took = time.perf_counter() - began
        lines.append(f"| {t} | forward | {fwd.status} | {fwd.states_live} | {took:.1f} | - | "
                     f"{', '.join(map(str, fwd.layer_states or []))} |")
        print(lines[-1], flush=True)
        if pre is None:
            continue
        began = time.perf_counter()
        bid = bidirectional_dp(arrays, t, deadline=Deadline(args.time_limit), max_bytes=3e9,
                               tables=tab, prefix=pre)
        took = time.perf_counter() - began
        lines.append(f"| {t} | both ends | {bid.status} | {bid.states_live} | {took:.1f} | "
                     f"{bid.join_layer} | forward {', '.join(map(str, bid.forward_states))}; "
                     f"backward {', '.join(map(str, bid.backward_states))} |")
        print(lines[-1], flush=True)
    write_table(paths, "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
