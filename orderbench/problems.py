"""The two ordering problems of an instance (docs/spec.md §2 and §3).

A problem object is what a solver receives: the instance plus the derived data a solver
needs (points to visit, cost matrix, candidate meetings) and the feasibility facts.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from functools import cached_property

import networkx as nx
import numpy as np
from numpy.typing import NDArray

from orderbench.instance import Instance


class ProblemKind(str, Enum):
    """Names used in files, results and on the command line."""

    NO_PROPAGATION = "no-propagation"
    PROPAGATION = "propagation"

    def __str__(self) -> str:
        return self.value


PROBLEM_KINDS: tuple[str, ...] = tuple(k.value for k in ProblemKind)


@dataclass(frozen=True, eq=False)
class NoPropagationProblem:
    """Problem A: agent 0 meets every other agent; a shortest open TSP path from node 0.

    Node 0 is ``u = 0``; node j (j >= 1) is ``u_0j``.  ``cost_matrix[i, j] = ||u_i - u_j||``
    with ``cost_matrix[i, 0] = 0``, so the shortest Hamiltonian path starting at node 0
    (ending anywhere) equals the shortest closed tour on this matrix.
    """

    instance: Instance
    kind: ProblemKind = ProblemKind.NO_PROPAGATION

    @property
    def n(self) -> int:
        return self.instance.n

    @cached_property
    def points(self) -> NDArray[np.float64]:
        """The n inputs to visit, shape (n, 2); row 0 is the origin."""
        pts = np.array(self.instance.meeting_points[0], dtype=np.float64)
        pts[0] = 0.0
        pts.setflags(write=False)
        return pts

    @cached_property
    def distance_matrix(self) -> NDArray[np.float64]:
        """Symmetric Euclidean distances between the points, shape (n, n)."""
        p = self.points
        d = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
        d.setflags(write=False)
        return d

    @cached_property
    def cost_matrix(self) -> NDArray[np.float64]:
        """Distances with the return to node 0 free (``c_i0 = 0``): the TSP of docs/spec.md §2."""
        c = np.array(self.distance_matrix)
        c[:, 0] = 0.0
        c.setflags(write=False)
        return c

    def unreachable_agents(self) -> list[int]:
        """Agents that can never meet agent 0 (same orientation, other position)."""
        return [j for i, j in self.instance.cannot_meet_pairs() if i == 0]

    def is_feasible(self) -> bool:
        return not self.unreachable_agents()

    def infeasibility_reason(self) -> str | None:
        bad = self.unreachable_agents()
        if not bad:
            return None
        return f"agents {bad} have agent 0's orientation and another position: they never meet it"

    def __repr__(self) -> str:
        return f"NoPropagationProblem({self.instance.name!r}, n={self.n})"


@dataclass(frozen=True, eq=False)
class PropagationProblem:
    """Problem B: any informed agent passes the information on (docs/spec.md §3).

    A candidate meeting is an ordered pair (informer i, informee j) of agents that can
    meet, at input ``u_ij``; candidates are grouped into clusters ``C_j`` by informee.
    """

    instance: Instance
    kind: ProblemKind = ProblemKind.PROPAGATION

    @property
    def n(self) -> int:
        return self.instance.n

    @property
    def meeting_points(self) -> NDArray[np.float64]:
        """``u_ij`` for every pair, shape (n, n, 2)."""
        return self.instance.meeting_points

    @property
    def can_meet(self) -> NDArray[np.bool_]:
        return self.instance.can_meet

    @cached_property
    def candidate_meetings(self) -> NDArray[np.int64]:
        """All (informer, informee) pairs with informee != 0 that can meet, shape (m, 2)."""
        i, j = np.nonzero(self.instance.can_meet)
        keep = j != 0
        out = np.stack([i[keep], j[keep]], axis=1).astype(np.int64)
        out.setflags(write=False)
        return out

    def cluster(self, informee: int) -> list[int]:
        """Possible informers of ``informee`` (the cluster ``C_j`` by informer)."""
        return [int(i) for i in np.nonzero(self.instance.can_meet[:, informee])[0]]

    def can_meet_graph(self) -> nx.Graph:
        g = nx.Graph()
        g.add_nodes_from(range(self.n))
        iu, ju = np.nonzero(np.triu(self.instance.can_meet, k=1))
        g.add_edges_from(zip(iu.tolist(), ju.tolist()))
        return g

    def unreachable_agents(self) -> list[int]:
        """Agents not connected to agent 0 in the can-meet graph.

        Searched on the complement: the pairs that cannot meet are few (near-parallel
        orientations only) and found without the all-pairs arrays, so this stays O(n + pairs)
        at any size instead of building a graph of n^2 / 2 edges.
        """
        blocked: dict[int, set[int]] = {}
        for i, j in self.instance.cannot_meet_pairs():
            blocked.setdefault(i, set()).add(j)
            blocked.setdefault(j, set()).add(i)
        unvisited = set(range(1, self.n))
        frontier = [0]
        while frontier and unvisited:
            v = frontier.pop()
            reached = unvisited - blocked.get(v, set())
            unvisited -= reached
            frontier.extend(reached)
        return sorted(unvisited)

    def is_feasible(self) -> bool:
        return not self.unreachable_agents()

    def infeasibility_reason(self) -> str | None:
        bad = self.unreachable_agents()
        if not bad:
            return None
        return f"the can-meet graph is disconnected: agents {bad} cannot be reached from agent 0"

    def __repr__(self) -> str:
        return f"PropagationProblem({self.instance.name!r}, n={self.n})"


Problem = NoPropagationProblem | PropagationProblem


def make_problem(instance: Instance, kind: str | ProblemKind) -> Problem:
    """The problem object of the given kind for an instance.

    Raises
    ------
    ValueError
        For an unknown problem name.
    """
    try:
        k = ProblemKind(kind)
    except ValueError:
        raise ValueError(f"unknown problem {kind!r}; choose one of {', '.join(PROBLEM_KINDS)}") from None
    if k is ProblemKind.NO_PROPAGATION:
        return NoPropagationProblem(instance)
    return PropagationProblem(instance)
