"""``orderbench tsplib``: validate the TSP core on a TSPLIB instance (closed tour)."""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from orderbench.errors import OrderbenchError
from orderbench.problems import ProblemKind


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "tsplib", help="solve a TSPLIB instance (closed tour) and compare with its optimum",
        description="Solve the closed tour of a TSPLIB EUC_2D instance with a no-propagation "
        "solver's TSP core; print the length, the published optimum (from optima.csv next to "
        "the file, or --optima) and the gap.")
    p.add_argument("file", help="TSPLIB .tsp file (EUC_2D)")
    p.add_argument("--solver", required=True,
                   help="no-propagation solver name (milp, local-search, ortools, ...)")
    p.add_argument("--time-limit", type=float, default=60.0, metavar="S", dest="time_limit_s",
                   help="time limit in seconds (default 60)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--optima", metavar="CSV",
                   help="table of published optima (default: optima.csv in the file's folder)")
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="solver option (JSON value), may repeat")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--no-warmup", action="store_true",
                   help="do not solve a tiny matrix first (imports and JIT compilation would "
                        "then be timed)")
    p.set_defaults(func=cmd_tsplib)


def _published_optimum(tsp_file: Path, name: str, optima_arg: str | None) -> int | None:
    from orderbench.solvers.tsp.tsplib import read_optima

    if optima_arg is not None:
        table = read_optima(optima_arg)
    else:
        default = tsp_file.parent / "optima.csv"
        if not default.is_file():
            return None
        table = read_optima(default)
    entry = table.get(name) or table.get(tsp_file.stem)
    return None if entry is None else entry.length


def cmd_tsplib(args: argparse.Namespace) -> int:
    from orderbench.cli.solving import parse_options, typed_options
    from orderbench.registry import find_solver_class
    from orderbench.solution import Status
    from orderbench.solvers.tsp.tours import is_permutation, tour_length
    from orderbench.solvers.tsp.tsplib import read_tsplib

    from orderbench.cli import arguments as arg

    if not (math.isfinite(args.time_limit_s) and args.time_limit_s > 0):
        raise OrderbenchError(f"--time-limit must be a positive number of seconds, got {args.time_limit_s}")
    arg.check_seconds(args.time_limit_s, "--time-limit")
    arg.check_int(args.seed, "--seed", minimum=0, maximum=arg.MAX_SEED)  # as solve does
    path = Path(args.file)
    inst = read_tsplib(path)
    optimum = _published_optimum(path, inst.name, args.optima)
    _, cls = find_solver_class(args.solver, ProblemKind.NO_PROPAGATION)
    if not hasattr(cls, "solve_matrix"):
        raise OrderbenchError(f"solver {args.solver!r} has no TSP core (solve_matrix) to run "
                              "on a TSPLIB matrix")
    try:
        solver = cls(**typed_options(args.solver, ProblemKind.NO_PROPAGATION.value,
                                     parse_options(args.option)))
    except TypeError as exc:
        raise OrderbenchError(f"solver {args.solver!r}: bad option ({exc})") from None
    dist = inst.distance_matrix()
    if not args.no_warmup:
        # As orderbench solve and the harness do: compile (or load the cached) kernels on
        # a tiny matrix, so the timed solve measures the algorithm only.
        tiny = dist[:5, :5] if len(dist) >= 5 else dist
        try:
            solver.solve_matrix(np.ascontiguousarray(tiny), None, time_limit_s=1.0, seed=0)
        except ValueError:
            pass  # a bad option: the timed solve below reports it
    t0 = time.perf_counter()
    try:
        res = solver.solve_matrix(dist, None, time_limit_s=args.time_limit_s, seed=args.seed)
    except ValueError as exc:  # solvers check their options when they run
        raise OrderbenchError(f"solver {args.solver!r}: {exc}") from None
    runtime = time.perf_counter() - t0
    if not is_permutation(res.order, inst.n):
        raise OrderbenchError(f"solver {args.solver!r} returned an order that is not a tour")
    length = tour_length(dist, np.asarray(res.order))  # recomputed, never the solver's claim
    status = (Status.OPTIMAL if res.optimal else Status.FEASIBLE).value
    gap = None if optimum is None else (length - optimum) / optimum
    record = {"instance": inst.name, "n": inst.n, "solver": args.solver, "status": status,
              "length": length, "bound": res.lower_bound, "optimum": optimum, "gap": gap,
              "runtime_s": runtime, "seed": args.seed, "time_limit_s": args.time_limit_s,
              "stats": dict(res.stats), "tour": list(res.order)}
    if args.json:
        print(json.dumps(record))
    else:
        opt_text = "unknown" if optimum is None else f"{optimum}"
        gap_text = "-" if gap is None else f"{100 * gap:.3f} %"
        bound_text = "-" if res.lower_bound is None else f"{res.lower_bound:.10g}"
        print(f"{inst.name} (n = {inst.n})  {args.solver}: {status}  length {length:.10g}  "
              f"optimum {opt_text}  gap {gap_text}  bound {bound_text}  {runtime:.2f} s")
        search = _search_summary(res.stats, optimum)
        if search:
            print(search)
    return 0


def _search_summary(stats: dict, optimum: float | None = None) -> str:
    """One line with the root bound, the tree's nodes and the cuts by family, for the
    solvers that report them (``branch-and-cut``); empty otherwise.  The root gap is
    (optimum - root bound) / optimum with the published optimum, else the solver's own
    (against the length it returned)."""
    parts = []
    # The root node's bound, then (branch-and-cut) the bound of its HiGHS cut loop alone.
    for key, label in (("root", "root"), ("root_lp", "root LP")):
        if stats.get(f"{key}_bound") is None:
            continue
        gap = stats.get(f"{key}_gap")
        if optimum:
            gap = (optimum - stats[f"{key}_bound"]) / optimum
        gap_text = "" if gap is None else f" ({label} gap {100 * gap:.3f} %)"
        parts.append(f"{label} bound {stats[f'{key}_bound']:.10g}{gap_text}")
    if "nodes" in stats:
        parts.append(f"nodes {stats['nodes']}")
    cuts = {key[: -len("_cuts")]: value for key, value in stats.items()
            if key.endswith("_cuts") and isinstance(value, int)}
    if cuts:
        parts.append("cuts " + ", ".join(f"{k} {v}" for k, v in sorted(cuts.items())))
    return "  ".join(parts)
