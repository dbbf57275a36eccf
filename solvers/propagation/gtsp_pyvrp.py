"""GTSP engine: PyVRP's iterated local search with one required client group per cluster.

The reduction's nodes become PyVRP clients that are optional on their own
(``required=False``) and grouped into one required, mutually exclusive
:class:`pyvrp.ClientGroup` per cluster, so a solution visits exactly one meeting of every
informee.  A single vehicle starts at a depot at the origin; arcs back to the depot cost
nothing, which turns PyVRP's closed route into the open GTSP path.  PyVRP takes integer
distances: arc lengths are scaled so that the longest is ``MAX_ARC_COST`` and rounded
(:func:`orderbench.solvers.kit.integer_costs.scale_to_integers`; a path's length moves by at most
``(n - 1) / (2 * scale)``, and the solver rescoring every order exactly makes this harmless).
PyVRP knows nothing of informer precedence: that is restored afterwards.
"""

from __future__ import annotations

import numpy as np

from orderbench.solvers.kit.integer_costs import scale_to_integers
from orderbench.solvers.propagation.gtsp_reduction import GtspReduction

#: Integer length of the longest arc (PyVRP sums costs in int64; this leaves ample room).
MAX_ARC_COST = 10**6


def solve_gtsp_pyvrp(reduction: GtspReduction, *, time_limit_s: float, seed: int,
                     initial_path: list[int] | None = None) -> list[int] | None:
    """A GTSP path (node numbers, origin left out) found by PyVRP, or None if it found none.

    Raises
    ------
    ImportError
        If PyVRP is not installed.
    """
    try:
        import pyvrp
        from pyvrp.stop import MaxRuntime
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("gtsp: engine 'pyvrp' needs the package pyvrp "
                          "(pip install pyvrp)") from exc
    dist = scale_to_integers(reduction.arc_lengths(), max_arc_units=MAX_ARC_COST).costs
    m = reduction.num_nodes - 1
    locations = [pyvrp.Location(float(x), float(y)) for x, y in reduction.points.tolist()]
    cluster_index = {j: g for g, j in enumerate(np.unique(reduction.informees).tolist())}
    clients = [pyvrp.Client(location=q + 1, required=False,
                            group=cluster_index[int(reduction.informees[q])]) for q in range(m)]
    members: list[list[int]] = [[] for _ in cluster_index]
    for q in range(m):
        members[cluster_index[int(reduction.informees[q])]].append(q)
    groups = [pyvrp.ClientGroup(clients=c, required=True) for c in members]
    data = pyvrp.ProblemData(locations, clients, [pyvrp.Depot(0)], [pyvrp.VehicleType(1)],
                             [dist], [np.zeros_like(dist)], groups)
    initial = None
    if initial_path is not None:
        initial = pyvrp.Solution(data, [[node - 1 for node in initial_path]])
    result = pyvrp.solve(data, MaxRuntime(max(0.01, float(time_limit_s))), seed=int(seed) % 2**31,
                         collect_stats=False, display=False, initial_solution=initial)
    best = result.best
    if not best.is_feasible() or best.num_routes() != 1:
        return None
    return [int(a.idx) + 1 for a in best.routes()[0] if a.is_client()]
