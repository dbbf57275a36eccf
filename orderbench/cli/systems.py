"""The paper's other systems: ``gather``, ``avoid``, ``unicycle`` and ``paper`` (figures)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from orderbench.cli.figures import figure_path
from orderbench.errors import OrderbenchError
from orderbench.instance_io import atomic_save_figure

DEFAULT_FIGURE_DIR = "results/figures"


def register(sub: argparse._SubParsersAction) -> None:
    from orderbench.cli.conventions import add_output_argument

    p = sub.add_parser("gather", help="one input that packs all agents into the smallest disc",
                       description="Solve the gathering SOCP (paper IV-C, docs/spec.md §6.1): the input u "
                                   "minimising the radius r of the smallest disc containing "
                                   "every x_i + R(theta_i) u; reports u, the disc, r0 and r/r0.")
    p.add_argument("instance", help="instance file (JSON, docs/spec.md §4)")
    p.add_argument("--method", choices=("socp", "cutting-plane"), default="socp",
                   help="socp: cvxpy + Clarabel (default); cutting-plane: Welzl + Kelley cuts "
                        "with a certified gap")
    _output_args(p)
    p.set_defaults(func=cmd_gather)

    q = sub.add_parser("avoid", help="shortest input path that keeps disc-shaped agents apart",
                       description="Shortest collision-free input path from --start to --goal "
                                   "(paper IV-D, docs/spec.md §6.2), exact on the tangent graph of the "
                                   "pairs' collision discs, or the reason there is none. Exit "
                                   "status 1 when there is no path.")
    q.add_argument("instance", help="instance file (JSON, docs/spec.md §4)")
    q.add_argument("--radius", type=float, required=True, metavar="R",
                   help="radius of every agent (> 0)")
    q.add_argument("--start", type=float, nargs=2, required=True, metavar=("UX", "UY"),
                   help="start input u(0)")
    q.add_argument("--goal", type=float, nargs=2, required=True, metavar=("UX", "UY"),
                   help="goal input u(1)")
    _output_args(q)
    q.set_defaults(func=cmd_avoid)

    r = sub.add_parser("unicycle", help="agent 0 meets everyone, agents are unicycles",
                       description="No-propagation ordering for unicycle agents with a minimum "
                                   "turning radius (paper V, docs/spec.md §6.3): each leg is the shortest "
                                   "forward path to the next meeting point from the heading the "
                                   "previous legs left; agents are simulated to check they meet.")
    r.add_argument("instance", help="instance file (JSON, docs/spec.md §4)")
    r.add_argument("--turning-radius", type=float, required=True, metavar="RHO",
                   dest="turning_radius", help="minimum turning radius (> 0)")
    r.add_argument("--method", choices=("auto", "exact", "heuristic"), default="auto",
                   help="exact: enumerate orders (n <= 10); heuristic: nearest neighbour + "
                        "2-opt/or-opt; auto: exact for n <= 9 (default)")
    _output_args(r)
    r.set_defaults(func=cmd_unicycle)

    s = sub.add_parser("paper", help="regenerate the paper's Figs. 1-7",
                       description="Draw figures in the spirit of the paper's Figs. 1-7 from the "
                                   "'paper' family instance.")
    add_output_argument(s, metavar="DIR", default=DEFAULT_FIGURE_DIR,
                        help=f"directory for the figures (default {DEFAULT_FIGURE_DIR}/)")
    s.add_argument("--format", choices=("png", "svg", "pdf"), default="png",
                   help="image format (default png)")
    s.set_defaults(func=cmd_paper)


def _output_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--output", metavar="FIG", default=None,
                   help="write a figure (.png, .svg or .pdf)")
    p.add_argument("--json", action="store_true", help="print the numbers as one JSON object")


def _check_figure_path(path: str | None) -> Path | None:
    if path is None:
        return None
    return figure_path(path)


def _save(fig: Any, out: Path) -> None:
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        atomic_save_figure(fig, out, dpi=150,
                           metadata=None if out.suffix.lower() == ".png" else {"Date": None})
    except OSError as exc:
        raise OrderbenchError(f"{out}: cannot write the figure ({exc.strerror})") from None


def _positive(value: float, flag: str) -> float:
    if not (math.isfinite(value) and value > 0):
        raise OrderbenchError(f"{flag} must be a positive number, got {value}")
    return value


def _print_json(doc: dict[str, Any]) -> None:
    print(json.dumps(doc, allow_nan=False))


def cmd_gather(args: argparse.Namespace) -> int:
    from orderbench.instance_io import read_instance
    from orderbench.systems.gathering import gather

    out = _check_figure_path(args.output)
    instance = read_instance(args.instance)
    try:
        result = gather(instance, args.method)
    except RuntimeError as exc:
        raise OrderbenchError(f"{args.instance}: gathering failed: {exc}") from None
    if out is not None:
        from orderbench.plots.gathering import plot_gathering

        _save(plot_gathering(result).get_figure(), out)
    if args.json:
        _print_json(result.to_dict())
    else:
        print(f"{instance.name}: gathering ({result.method}), n = {instance.n}")
        print(f"input u = ({result.u[0]:.9g}, {result.u[1]:.9g})")
        print(f"radius r = {result.radius:.9g} (centre {result.centre[0]:.6g}, "
              f"{result.centre[1]:.6g}); at u = 0: r0 = {result.radius_at_zero:.9g}; "
              f"r / r0 = {result.ratio:.6f}")
        if result.lower_bound is not None:
            print(f"certified lower bound {result.lower_bound:.9g}")
        print(f"{result.iterations} iterations, {result.runtime_s:.3f} s")
        if out is not None:
            print(f"wrote {out}")
    return 0


def cmd_avoid(args: argparse.Namespace) -> int:
    from orderbench.instance_io import read_instance
    from orderbench.systems.collision import plan_collision_free_input

    radius = _positive(args.radius, "--radius")
    for flag, value in (("--start", args.start), ("--goal", args.goal)):
        if not all(math.isfinite(v) for v in value):
            raise OrderbenchError(f"{flag} must be two finite numbers, got {value}")
    out = _check_figure_path(args.output)
    instance = read_instance(args.instance)
    result = plan_collision_free_input(instance, radius, args.start, args.goal)
    if out is not None:
        from orderbench.plots.collision import plot_collision

        work, _ = plot_collision(result)
        _save(work.get_figure(), out)
    if args.json:
        _print_json(result.to_dict())
    else:
        print(f"{instance.name}: collision-free input, agent radius {radius:g}, "
              f"{len(result.discs)} collision discs")
        print(f"status: {result.status}")
        if result.found:
            assert result.length is not None
            kinds = " ".join(p.kind for p in result.pieces) or "(start = goal)"
            print(f"length {result.length:.9g} ({kinds})")
            if result.min_distance is not None:
                print(f"closest two agents along the path: {result.min_distance:.9g} "
                      f"(>= 2 x radius = {2 * radius:g})")
        else:
            print(f"reason: {result.reason}")
        if out is not None:
            print(f"wrote {out}")
    return 0 if result.found else 1


def cmd_unicycle(args: argparse.Namespace) -> int:
    from orderbench.instance_io import read_instance
    from orderbench.systems.unicycle import order_without_propagation

    from orderbench.instance import MAX_ABS_COORDINATE

    rho = _positive(args.turning_radius, "--turning-radius")
    if rho > MAX_ABS_COORDINATE:
        raise OrderbenchError(f"--turning-radius must be at most {MAX_ABS_COORDINATE:g} (the "
                              f"model's range of coordinates), got {rho:g}")
    out = _check_figure_path(args.output)
    instance = read_instance(args.instance)
    try:
        tour = order_without_propagation(instance, rho, args.method)
    except ValueError as exc:
        raise OrderbenchError(f"{args.instance}: {exc}") from None
    _check_simulation(tour, instance, rho)
    if out is not None:
        from orderbench.plots.unicycle import plot_unicycle

        _save(plot_unicycle(tour).get_figure(), out)
    if args.json:
        _print_json(tour.to_dict())
    else:
        kind = "optimal for the shortest-leg model" if tour.exact else "heuristic"
        print(f"{instance.name}: unicycles, turning radius {rho:g}, {tour.method} ({kind})")
        print("order: " + (" ".join(f"0->{j}" for j in tour.order) or "(nobody to meet)"))
        print(f"length {tour.length:.9g} (point agents, same order: {tour.euclidean_length:.9g})")
        print("legs: " + " ".join(f"{leg.word}:{leg.length:.4g}" for leg in tour.legs))
        print(f"simulated meeting error {tour.meeting_error:.2e}, {tour.runtime_s:.3f} s")
        if out is not None:
            print(f"wrote {out}")
    return 0


#: Largest simulated meeting error accepted, relative to the instance's scale (the largest
#: coordinate among the positions and the meeting points u_0j, at least 1).  A sound tour
#: simulates to ~1e-12 of it; a turning radius ~1e8 times the instance's scale and beyond
#: leaves float64 too few digits for the turns, and the "tour" no longer meets the agents.
MAX_MEETING_ERROR_REL = 1e-4


def _check_simulation(tour: Any, instance: Any, rho: float) -> None:
    """Refuse a tour whose simulation shows that the agents do not meet (docs/spec.md §6.3)."""
    import numpy as np

    points = [np.abs(instance.positions).max(initial=0.0)]
    if instance.n > 1:
        points.append(np.abs(instance.meeting_points[0, 1:]).max(initial=0.0))
    scale = max(1.0, *(float(p) for p in points if np.isfinite(p)))
    if not (math.isfinite(tour.length) and tour.meeting_error <= MAX_MEETING_ERROR_REL * scale):
        raise OrderbenchError(
            f"--turning-radius {rho:g}: the simulated agents miss their meetings by "
            f"{tour.meeting_error:.3g} (instance scale {scale:.3g}): float64 cannot follow "
            "turns that wide; use a turning radius nearer the instance's scale")


def cmd_paper(args: argparse.Namespace) -> int:
    from orderbench.plots.paper_figures import write_paper_figures

    target = Path(args.output)
    if target.exists() and not target.is_dir():
        raise OrderbenchError(f"{target}: exists and is not a directory")
    try:
        written = write_paper_figures(target, fmt=args.format)
    except OSError as exc:
        raise OrderbenchError(f"{target}: cannot write the figures ({exc.strerror})") from None
    for path in written:
        print(f"wrote {path}")
    return 0
