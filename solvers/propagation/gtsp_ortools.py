"""GTSP engine with informer precedence in the model: OR-Tools routing.

One vehicle starts at a routing node at the origin and ends at a dummy node reached at
zero cost from anywhere (the open path).  **One mandatory disjunction per cluster**: the
route visits exactly one meeting of each informee.  **Precedence**: for each informer
``i >= 1`` a routing dimension ``informed_i`` counts the visits to ``C_i`` (transit 1 when
leaving a node of ``C_i``, capacity 1), and a node ``(i, j)`` requires ``informed_i >= 1``,
i.e. its informer was informed earlier on the route.  A route of this model is therefore
a valid meeting sequence and nothing is relaxed; the routing search (guided local search
from the given initial path, with the operators that swap which meeting of a cluster is
performed switched on) is a heuristic.  Arc lengths are scaled to integers (the longest
becomes ``COST_SCALE``).  ``initial_path`` must respect the precedence to be used.
"""

from __future__ import annotations

import logging
import time

from orderbench.solvers.kit.integer_costs import scale_to_integers
from orderbench.solvers.propagation.gtsp_reduction import GtspReduction

log = logging.getLogger(__name__)

#: Routing operators that swap which meeting of a cluster is performed, off by default in
#: OR-Tools; they matter here because every cluster offers many alternative meetings.
EXTRA_OPERATORS = ("use_extended_swap_active", "use_relocate_and_make_active",
                   "use_exchange_and_make_active", "use_inactive_lns", "use_path_lns")
BOOL_TRUE = 3  # OptionalBoolean.BOOL_TRUE

#: Integer length of the longest arc.
COST_SCALE = 10**7


def solve_gtsp_ortools(reduction: GtspReduction, *, time_limit_s: float, seed: int,
                       initial_path: list[int] | None = None) -> list[int] | None:
    """A precedence-feasible GTSP path (node numbers, origin left out), or None.

    ``seed`` is unused: the routing search is deterministic given its time limit.
    """
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    started = time.perf_counter()
    m = reduction.num_nodes - 1
    # Routing node 0 = origin, 1 = end dummy, 1 + q = GTSP node q (q >= 1).
    dist = reduction.arc_lengths()
    cost = scale_to_integers(dist, max_arc_units=COST_SCALE).costs.tolist()

    def routing_node(gtsp_node: int) -> int:
        return gtsp_node + 1

    def arc_cost_of(a: int, b: int) -> int:
        if a == 1 or b == 1:
            return 0
        return cost[0 if a == 0 else a - 1][0 if b == 0 else b - 1]

    manager = pywrapcp.RoutingIndexManager(m + 2, 1, [0], [1])
    routing = pywrapcp.RoutingModel(manager)

    def arc_cost(from_index: int, to_index: int) -> int:
        return arc_cost_of(manager.IndexToNode(from_index), manager.IndexToNode(to_index))

    routing.SetArcCostEvaluatorOfAllVehicles(routing.RegisterTransitCallback(arc_cost))
    for cluster in reduction.clusters():
        routing.AddDisjunction([manager.NodeToIndex(routing_node(int(v))) for v in cluster])
    cluster_of = [-1, -1] + reduction.informees.tolist()
    for i in sorted({int(a) for a in reduction.informers.tolist() if a != 0}):
        flags = [1 if c == i else 0 for c in cluster_of]

        def leaves_cluster(from_index: int, flags=flags) -> int:
            return flags[manager.IndexToNode(from_index)]

        callback = routing.RegisterUnaryTransitCallback(leaves_cluster)
        routing.AddDimension(callback, 0, 1, True, f"informed_{i}")
        dim = routing.GetDimensionOrDie(f"informed_{i}")
        for q in range(m):
            if int(reduction.informers[q]) == i:
                dim.CumulVar(manager.NodeToIndex(routing_node(q + 1))).SetMin(1)
    params = pywrapcp.DefaultRoutingSearchParameters()
    metaheuristics = routing_enums_pb2.LocalSearchMetaheuristic
    params.local_search_metaheuristic = metaheuristics.GUIDED_LOCAL_SEARCH
    for op in EXTRA_OPERATORS:
        setattr(params.local_search_operators, op, BOOL_TRUE)
    # A limit before closing too: OR-Tools warns about guided local search without one.
    params.time_limit.FromMilliseconds(int(max(0.05, time_limit_s) * 1000))
    routing.CloseModelWithParameters(params)
    initial = None
    if initial_path is not None:
        # ReadAssignmentFromRoutes takes routing indices, which differ from node numbers.
        route = [manager.NodeToIndex(routing_node(v)) for v in initial_path]
        initial = routing.ReadAssignmentFromRoutes([route], True)
        if initial is None:
            log.warning("gtsp: the routing model rejects the initial path")
    remaining = max(0.05, time_limit_s - (time.perf_counter() - started))
    params.time_limit.FromMilliseconds(int(remaining * 1000))
    if initial is None:
        solution = routing.SolveWithParameters(params)
    else:
        solution = routing.SolveFromAssignmentWithParameters(initial, params)
    if solution is None:
        return None
    path = []
    index = routing.Start(0)
    while not routing.IsEnd(index):
        node = manager.IndexToNode(index)
        if node >= 2:
            path.append(node - 1)
        index = solution.Value(routing.NextVar(index))
    return path if len(path) == len(reduction.clusters()) else None
