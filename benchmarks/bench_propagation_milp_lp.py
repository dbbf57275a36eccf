"""Root LPs of propagation ``branch-and-cut``'s formulations side by side (no cuts).

For each instance the model is reduced by the optimum (from ``exact-dp``), as the solver
reduces it by its best known sequence, and built twice: the arc model (``formulation="cuts"``,
:mod:`orderbench.solvers.propagation.milp_scip_model`) and the arc model with the
time-indexed layer rows (``formulation="layered"``,
:mod:`orderbench.solvers.propagation.milp_scip_layers`).  Every column is relaxed to
continuous and the LP is solved by HiGHS's interior point method (SCIP's SoPlex needed
48 s for the layered LP of uniform n = 10 seed 0, HiGHS 1.4 s), from the model SCIP
writes.  Reported: LP value / optimum, columns, rows and solve time.  No cut is added, so
this isolates what the layer rows add to the compact rows; the meeting-level cuts'
root is in ``bench_propagation_milp.py``.

Usage::

    OMP_NUM_THREADS=1 nice -n 10 .venv/bin/python benchmarks/bench_propagation_milp_lp.py \\
        [--sizes 8,10,12,14] [--seeds 1] [--out PATH | --replace]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from orderbench.generate import generate
from orderbench.problems import make_problem
from orderbench.solve import solve
from _output import add_output_arguments, machine_facts, output_paths, require_modules, write_table

FAMILIES = ("uniform", "clustered", "near-parallel")


def root_lp(arrays, reduction, optimum: float, layered: bool, folder: Path) -> tuple[float, int, int, float]:
    """(LP value / optimum, columns, rows, seconds) of one formulation's root LP."""
    import highspy
    from pyscipopt import SCIP_PARAMSETTING

    from orderbench.solvers.propagation.milp_reduction import layer_bounds
    from orderbench.solvers.propagation.milp_scip_layers import add_layer_rows
    from orderbench.solvers.propagation.milp_scip_model import ScipFormulation, ScipModel

    form = ScipFormulation.LAYERED if layered else ScipFormulation.CUTS
    sm = ScipModel(arrays, reduction, optimum, form)
    if layered:
        add_layer_rows(sm, layer_bounds(arrays, reduction), 1.0, None)
    m = sm.model
    m.hideOutput()
    m.setPresolve(SCIP_PARAMSETTING.OFF)
    path = folder / ("layered.lp" if layered else "cuts.lp")
    m.writeProblem(str(path), verbose=False)
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("threads", 1)
    h.readModel(str(path))
    h.setOptionValue("solver", "ipm")
    h.setOptionValue("solve_relaxation", True)
    t0 = time.perf_counter()
    h.run()
    elapsed = time.perf_counter() - t0
    return h.getInfo().objective_function_value, m.getNVars(), m.getNConss(), elapsed


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="8,10,12,14")
    parser.add_argument("--seeds", type=int, default=1)
    add_output_arguments(parser, "propagation_milp_lp.md")
    args = parser.parse_args(argv)
    require_modules({"pyscipopt": "pyscipopt", "highspy": "highspy"})
    from orderbench.solvers.propagation.common import MeetingArrays
    from orderbench.solvers.propagation.milp_reduction import reduce_by_bound

    rows = ["| family | n | seed | arc model: LP / opt | columns | rows | layered: LP / opt | columns "
            "| rows | LP s (arc / layered) | load |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for n in [int(s) for s in args.sizes.split(",") if s]:
            for family in FAMILIES:
                for seed in range(args.seeds):
                    inst = generate(family, n, seed)
                    optimum = solve(inst, "propagation", "exact-dp", time_limit_s=600, seed=0).cost
                    arrays = MeetingArrays.from_problem(make_problem(inst, "propagation"))
                    reduction = reduce_by_bound(arrays, optimum)
                    arc = root_lp(arrays, reduction, optimum, False, folder)
                    lay = root_lp(arrays, reduction, optimum, True, folder)
                    line = (f"| {family} | {n} | {seed} | {arc[0]:.3f} | {arc[1]} | {arc[2]} | {lay[0]:.3f} "
                            f"| {lay[1]} | {lay[2]} | {arc[3]:.2f} / {lay[3]:.2f} | {os.getloadavg()[0]:.1f} |")
                    print(line, flush=True)
                    rows.append(line)
    text = "\n".join(["# Root LPs of the propagation branch-and-cut formulations (no cuts)", "",
                      "Command: `OMP_NUM_THREADS=1 nice -n 10 .venv/bin/python "
                      f"benchmarks/bench_propagation_milp_lp.py --sizes {args.sizes} --seeds {args.seeds}`", "",
                      "Machine: " + ", ".join(f"{k} {v}" for k, v in machine_facts("pyscipopt", "highspy").items()),
                      "", "Both models reduced by the optimum; LP = every column continuous, solved by "
                      "HiGHS (interior point); values are shares of the optimum.", "", *rows]) + "\n"
    print(text)
    write_table(output_paths(args), text)


if __name__ == "__main__":
    main()
