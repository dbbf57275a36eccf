"""Problem B as a generalized TSP path with precedence, solved by OR-Tools routing.

Reduction
---------
Every candidate meeting ``a = (i, j)`` (``can_meet[i, j]``, ``j >= 1``) is a routing node at
the point ``u_ij``; the nodes are grouped into the clusters ``C_j`` of their informee (SPEC 3
notes).  One vehicle starts at a node at the origin ``u = 0`` and ends at a dummy node
reached at zero cost from anywhere, so a route is an open path from the origin.  Arc costs
are Euclidean distances between meeting points, scaled to integers.

- **One disjunction per cluster** (mandatory, cardinality one): the path visits exactly one
  meeting of each informee, i.e. every agent is informed exactly once.
- **Precedence in the model**: for each agent ``i >= 1`` a routing dimension ``informed_i``
  counts the visits to ``C_i`` along the route (transit 1 when leaving a node of ``C_i``,
  capacity 1).  A node ``(i, j)`` with ``i >= 1`` gets ``informed_i >= 1`` there: its informer
  was informed earlier on the route.  Informer 0 needs nothing.

A route of this model is exactly a valid meeting sequence of SPEC 3 and its cost is the
polyline length, so the reduction is exact; the routing search (a first solution given by
the look-ahead greedy, then guided local search until the time limit, with the operators
that swap which meeting of a cluster is performed switched on) is a heuristic.

Candidates and repair
---------------------
For n above ``full_candidates_max_n`` each cluster keeps only the ``candidates_per_cluster``
informers whose meeting points lie nearest to the look-ahead greedy's meeting points, plus
the greedy's own meeting, so that the greedy route stays feasible in the reduced model.
Whatever the routing returns is then repaired and polished: its informee order gets its
exact best informers by the layered shortest path (:mod:`.layered`), which never increases
the cost, and the integer-rounded arc costs no longer matter.  If the routing finds no
route in time the greedy solution is returned.  Every returned sequence is checked with
the same rules as the verifier before it leaves the solver.
"""

from __future__ import annotations

import logging

import numpy as np
from ortools.constraint_solver import pywrapcp, routing_enums_pb2

from orderbench.solution import SolverResult, Status
from orderbench.solver_api import BaseSolver, SolverTags
from orderbench.solvers.kit import options
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.kit.integer_costs import scale_to_integers
from orderbench.solvers.propagation.common import MeetingArrays, Sequence, is_valid_sequence
from orderbench.solvers.propagation.greedy import greedy_sequence
from orderbench.solvers.propagation.layered import best_informers

log = logging.getLogger(__name__)

#: Routing operators that swap which meeting of a cluster is performed, off by default in
#: OR-Tools; they matter here because every cluster offers many alternative meetings.
EXTRA_OPERATORS = ("use_extended_swap_active", "use_relocate_and_make_active",
                   "use_exchange_and_make_active", "use_inactive_lns", "use_path_lns")
BOOL_TRUE = 3  # OptionalBoolean.BOOL_TRUE

#: Integer scale of arc costs: the longest arc becomes about this many units.
COST_SCALE = 10**7


def candidate_nodes(arrays: MeetingArrays, incumbent: Sequence, per_cluster: int | None) -> list[tuple[int, int]]:
    """Candidate meetings (informer, informee) kept in the routing model."""
    n = arrays.n
    nodes: list[tuple[int, int]] = []
    anchors = arrays.points[incumbent.informers, incumbent.order]  # the incumbent's points
    chosen = dict(zip(incumbent.order.tolist(), incumbent.informers.tolist()))
    for j in range(1, n):
        informers = [i for i in range(n) if arrays.can_meet[i, j]]
        if per_cluster is not None and len(informers) > per_cluster:
            pts = arrays.points[informers, j]
            near = np.min(np.hypot(pts[:, None, 0] - anchors[None, :, 0],
                                   pts[:, None, 1] - anchors[None, :, 1]), axis=1)
            keep = [informers[q] for q in np.argsort(near, kind="stable")[:per_cluster]]
            if chosen[j] not in keep:
                keep.append(chosen[j])
            informers = sorted(keep)
        nodes.extend((i, j) for i in informers)
    return nodes


class PropagationGTSP(BaseSolver):
    """GTSP-path reduction with informer precedence, solved by OR-Tools routing.

    Parameters
    ----------
    full_candidates_max_n : int
        Up to this n every candidate meeting is a node; above it clusters are reduced.
    candidates_per_cluster : int
        Informers kept per cluster on larger instances.
    extra_operators : bool
        Switch on the routing operators that change which meeting of a cluster is used.
    """

    name = "gtsp"
    tags = SolverTags(problems=frozenset({"propagation"}), exact=False, deterministic=False,
                      anytime=True, optional_dependencies=("ortools",))

    def __init__(self, full_candidates_max_n: int = 16, candidates_per_cluster: int = 4,
                 extra_operators: bool = True) -> None:
        self.full_candidates_max_n = full_candidates_max_n
        self.candidates_per_cluster = candidates_per_cluster
        self.extra_operators = extra_operators

    def _solve(self, problem, *, time_limit_s, seed):
        per_cluster_max = options.integer(self.name, "candidates_per_cluster",
                                          self.candidates_per_cluster, minimum=1)
        full_max_n = options.integer(self.name, "full_candidates_max_n", self.full_candidates_max_n,
                                     minimum=0)
        options.flag(self.name, "extra_operators", self.extra_operators)
        deadline = Deadline(time_limit_s)
        arrays = MeetingArrays.from_problem(problem)
        n = arrays.n
        start = greedy_sequence(arrays, breadth=8, reoptimise_informers=True)
        per_cluster = None if n <= full_max_n else per_cluster_max
        nodes = candidate_nodes(arrays, start, per_cluster)
        stats: dict = {"nodes": len(nodes), "start_cost": start.cost, "routing_status": None}
        route = self._route(arrays, nodes, start, deadline, seed, stats)
        best = start
        if route is not None:
            order = np.array([nodes[q][1] for q in route], dtype=np.int64)
            polished = best_informers(arrays, order)
            if polished is not None and polished.cost < best.cost:
                best = polished
        assert is_valid_sequence(arrays, best.informers, best.order)
        stats["runtime_s"] = deadline.elapsed_s()
        return SolverResult(Status.FEASIBLE, best.to_solution(), objective=best.cost, stats=stats)

    def _route(self, arrays: MeetingArrays, nodes: list[tuple[int, int]], start: Sequence,
               deadline: Deadline, seed: int, stats: dict) -> list[int] | None:
        """Positions (into ``nodes``) of the routing's best route, or None."""
        n = arrays.n
        # Routing node 0 = origin, 1 = end dummy, 2 + q = nodes[q].
        pts = np.vstack([np.zeros((2, 2)), arrays.points[[a[0] for a in nodes], [a[1] for a in nodes]]])
        dist = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
        dist[:, 1] = 0.0
        dist[1, :] = 0.0
        cost = scale_to_integers(dist, max_arc_units=COST_SCALE).costs
        manager = pywrapcp.RoutingIndexManager(len(pts), 1, [0], [1])
        routing = pywrapcp.RoutingModel(manager)
        cost_rows = cost.tolist()

        def arc_cost(from_index: int, to_index: int) -> int:
            return cost_rows[manager.IndexToNode(from_index)][manager.IndexToNode(to_index)]

        routing.SetArcCostEvaluatorOfAllVehicles(routing.RegisterTransitCallback(arc_cost))
        by_cluster: dict[int, list[int]] = {}
        for q, (_, j) in enumerate(nodes):
            by_cluster.setdefault(j, []).append(manager.NodeToIndex(2 + q))
        for j in sorted(by_cluster):
            routing.AddDisjunction(by_cluster[j])
        informers = sorted({i for i, _ in nodes if i != 0})
        cluster_of = [-1, -1] + [j for _, j in nodes]
        for i in informers:
            flags = [1 if c == i else 0 for c in cluster_of]

            def leaves_cluster(from_index: int, flags=flags) -> int:
                return flags[manager.IndexToNode(from_index)]

            callback = routing.RegisterUnaryTransitCallback(leaves_cluster)
            routing.AddDimension(callback, 0, 1, True, f"informed_{i}")
            dim = routing.GetDimensionOrDie(f"informed_{i}")
            for q, (a, _) in enumerate(nodes):
                if a == i:
                    dim.CumulVar(manager.NodeToIndex(2 + q)).SetMin(1)
        params = pywrapcp.DefaultRoutingSearchParameters()
        params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
        for op in EXTRA_OPERATORS if self.extra_operators else ():
            setattr(params.local_search_operators, op, BOOL_TRUE)
        # A limit before closing too: OR-Tools warns about guided local search without one.
        params.time_limit.FromMilliseconds(int(max(0.05, deadline.remaining_s()) * 1000))
        index_of = {a: 2 + q for q, a in enumerate(nodes)}
        # ReadAssignmentFromRoutes takes routing indices, which differ from node numbers.
        initial_route = [manager.NodeToIndex(index_of[(int(i), int(j))])
                         for i, j in zip(start.informers, start.order)]
        routing.CloseModelWithParameters(params)
        initial = routing.ReadAssignmentFromRoutes([initial_route], True)
        # The search gets what is left after building the model, less a margin for the polish.
        remaining = max(0.05, 0.97 * deadline.remaining_s() - 0.05)
        params.time_limit.FromMilliseconds(int(remaining * 1000))
        if initial is None:
            log.warning("gtsp: the routing model rejects the greedy route")
            solution = routing.SolveWithParameters(params)
        else:
            solution = routing.SolveFromAssignmentWithParameters(initial, params)
        stats["routing_status"] = int(routing.status())
        if solution is None:
            return None
        route = []
        index = routing.Start(0)
        while not routing.IsEnd(index):
            node = manager.IndexToNode(index)
            if node >= 2:
                route.append(node - 2)
            index = solution.Value(routing.NextVar(index))
        return route if len(route) == n - 1 else None
