r"""The SCIP model of problem B's branch-and-cut: GTSP path over meetings, order by cuts.

Nodes are the origin and the candidate meetings ``a = (i, j)`` kept by the bound
reduction (:func:`~.milp_reduction.reduce_by_bound`: every sequence no longer than the
warm start uses only kept meetings and arcs).  Binaries (as in :mod:`.milp_path`):
``y_a`` (meeting a is used), ``z_oa`` (a is first; only for informer 0, the only agent
informed at step 1) and ``z_ab`` (b directly follows a; arcs whose successor informs a's
cluster or a's informer are left out, those agents being informed already).  With
``W[p, k]`` the sum of the arcs from cluster p to cluster k and ``Y[i, j] = y_(i,j)``, the
rows built here are (all costs divided by ``scale``, the warm start's length, so the
objective is about 1 whatever the family's coordinates):

.. math::

    \min\ & \textstyle\sum_a c_{oa} z_{oa} + \sum_{a,b} c_{ab} z_{ab} \\
    & \textstyle\sum_{a \in C_j} y_a = 1,\quad \sum_a z_{oa} = 1,\quad
      z_{oa} + \sum_b z_{ba} = y_a,\quad \sum_b z_{ab} \le y_a,\quad
      \sum_{a,b} z_{ab} = n - 2 && \text{degree} \\
    & y_{(i,j)} + y_{(j,i)} \le 1 && \text{one direction per point} \\
    & y_{(i,j)} + W_{ji} \le 1,\quad W_{jk} + W_{kj} \le 1 && \text{short cycles} \\
    & \textstyle\sum_{a,b} c_{ab} z_{ab} + \sum_a c_{oa} z_{oa}
      \ge \sum_{(a,b) \text{ into } C_k} \mathrm{lb}_{ab} z_{ab} && \text{arc bounds, each } k

Why each row holds for every valid sequence: the degree rows say it is a path from the
origin through one meeting per cluster (n - 1 meetings, n - 2 arcs between them).  If i
informs j, i is informed before j, so j does not inform i (``u_ij = u_ji`` is the same
point: it may serve only one of its two directions) and j is not directly before i; a
path never goes j -> k -> j.  The arc bound ``lb_ab`` of the reduction bounds every
sequence that uses arc (a, b), and exactly one arc enters each cluster.

Exactness comes from the cuts of :mod:`.milp_scip_cuts`, enforced lazily by the
constraint handler (:mod:`.milp_scip_handler`): an integral point of these rows that is
not a valid sequence violates a ``gsec`` or ``precedence`` cut.

``formulation="order"`` adds linear-ordering binaries ``o_jk`` ("cluster j before
cluster k", ``o_kj = 1 - o_jk``, one variable per pair) with ``y_(i,j) <= o_ij``,
``W_jk <= o_jk`` and, for every third cluster l, ``o_lk >= o_lj + W_jk - 1`` and
``o_lj >= o_lk + W_jk - 1`` (if k directly follows j, every l is before both or after
both): valid for every sequence, with ``o`` its order.
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pyscipopt import Model, quicksum

from orderbench.solution import Solution
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.propagation.common import MeetingArrays
from orderbench.solvers.propagation.milp_reduction import Reduction
from orderbench.solvers.propagation.milp_scip_cuts import ClusterCut

log = logging.getLogger(__name__)


class ScipFormulation(StrEnum):
    """Which compact rows the branch-and-cut starts from (see the module docstring)."""

    CUTS = "cuts"
    ORDER = "order"
    #: The cuts model plus time-indexed step and leg columns linked to it
    #: (:mod:`.milp_scip_layers`; added by the solver after the build).
    LAYERED = "layered"


@dataclass(frozen=True)
class Index:
    """Where each variable sits, as arrays (for vectorised value aggregation).

    ``node_informer[q]``, ``node_cluster[q]`` of meeting q; ``first_nodes`` the meetings
    with a ``z_oa``; ``arc_from[e]``, ``arc_to[e]`` the meetings of arc e.
    """

    n: int
    nodes: list[tuple[int, int]]
    node_informer: NDArray[np.int64]
    node_cluster: NDArray[np.int64]
    first_nodes: NDArray[np.int64]
    arc_from: NDArray[np.int64]
    arc_to: NDArray[np.int64]

    def aggregate(self, y: NDArray[np.float64], z0: NDArray[np.float64],
                  z: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``W`` (cluster arcs, row 0 the origin) and ``Y`` (meetings) of a point."""
        W = np.zeros((self.n, self.n))
        np.add.at(W, (self.node_cluster[self.arc_from], self.node_cluster[self.arc_to]), z)
        np.add.at(W, (np.zeros(len(self.first_nodes), dtype=np.int64),
                      self.node_cluster[self.first_nodes]), z0)
        Y = np.zeros((self.n, self.n))
        Y[self.node_informer, self.node_cluster] = y
        return W, Y


class ScipModel:
    """The SCIP model and its variables (see the module docstring).

    Attributes
    ----------
    model : pyscipopt.Model
    index : Index
    y, z0, z : list
        SCIP variables in the order of ``index.nodes``, ``index.first_nodes``, arcs.
    scale : float
        Costs in the model are lengths divided by this.
    """

    def __init__(self, arrays: MeetingArrays, reduction: Reduction, scale: float,
                 formulation: ScipFormulation = ScipFormulation.CUTS,
                 deadline: Deadline | None = None) -> None:
        """Build the model.

        Raises
        ------
        TimeoutError
            ``deadline`` passed while the model was built (it grows as n^4 arcs).
        """
        self._deadline = deadline
        n = arrays.n
        self.n = n
        self.scale = scale
        nodes = list(reduction.nodes)
        pos = {a: q for q, a in enumerate(nodes)}
        arcs = sorted(reduction.arcs)
        self.index = Index(
            n, nodes,
            np.array([a[0] for a in nodes], dtype=np.int64),
            np.array([a[1] for a in nodes], dtype=np.int64),
            np.array([q for q, a in enumerate(nodes) if a[0] == 0], dtype=np.int64),
            np.array([pos[a] for a, _ in arcs], dtype=np.int64),
            np.array([pos[b] for _, b in arcs], dtype=np.int64))
        idx = self.index
        pts = np.array([arrays.points[a] for a in nodes])
        c0 = np.hypot(pts[:, 0], pts[:, 1]) / scale
        diff = pts[idx.arc_to] - pts[idx.arc_from]
        c = np.hypot(diff[:, 0], diff[:, 1]) / scale
        m = Model("propagation")
        self.model = m
        self.y = [m.addVar(vtype="B", name=f"y_{a[0]}_{a[1]}") for a in nodes]
        self.z0 = [m.addVar(vtype="B", obj=float(c0[q]), name=f"s_{nodes[q][0]}_{nodes[q][1]}")
                   for q in idx.first_nodes.tolist()]
        self.z = []
        for e, ce in enumerate(c.tolist()):
            if e % 5000 == 0:
                self._check_time()
            self.z.append(m.addVar(vtype="B", obj=float(ce), name=f"z{e}"))
        # Branch on meetings first: fixing y decides clusters' points, after which the
        # arcs are nearly determined.
        for v in self.y:
            m.chgVarBranchPriority(v, 10)
        self._degree_rows(n)
        self._check_time()
        self._short_cycle_rows(n)
        self._check_time()
        self._arc_bound_inputs = (reduction, c0, c)
        if formulation is not ScipFormulation.LAYERED:
            # Dense rows (every arc): the layers' pruning holds the same information, and
            # in the larger layered LP these rows slowed the simplex (measured).
            self.add_arc_bound_rows()
        if formulation is ScipFormulation.ORDER:
            self._check_time()
            self._order_rows(n)

    def _check_time(self) -> None:
        if self._deadline is not None and self._deadline.expired():
            raise TimeoutError("branch-and-cut: the time limit ran out while building the model")

    # -- compact rows -------------------------------------------------------------------
    def _cluster_arcs(self) -> dict[tuple[int, int], list[Any]]:
        idx = self.index
        w: dict[tuple[int, int], list[Any]] = {}
        for e, v in enumerate(self.z):
            w.setdefault((int(idx.node_cluster[idx.arc_from[e]]),
                          int(idx.node_cluster[idx.arc_to[e]])), []).append(v)
        for k, q in enumerate(idx.first_nodes.tolist()):
            w.setdefault((0, int(idx.node_cluster[q])), []).append(self.z0[k])
        return w

    def _degree_rows(self, n: int) -> None:
        m, idx = self.model, self.index
        for j in range(1, n):
            m.addCons(quicksum(self.y[q] for q in np.nonzero(idx.node_cluster == j)[0].tolist()) == 1,
                      name=f"cluster_{j}")
        m.addCons(quicksum(self.z0) == 1, name="start")
        inflow: list[list[Any]] = [[] for _ in idx.nodes]
        outflow: list[list[Any]] = [[] for _ in idx.nodes]
        for e, v in enumerate(self.z):
            outflow[idx.arc_from[e]].append(v)
            inflow[idx.arc_to[e]].append(v)
        for k, q in enumerate(idx.first_nodes.tolist()):
            inflow[q].append(self.z0[k])
        for q, a in enumerate(idx.nodes):
            m.addCons(quicksum(inflow[q]) == self.y[q], name=f"in_{a[0]}_{a[1]}")
            m.addCons(quicksum(outflow[q]) <= self.y[q], name=f"out_{a[0]}_{a[1]}")
        m.addCons(quicksum(self.z) == n - 2, name="arcs")

    def _short_cycle_rows(self, n: int) -> None:
        m, idx = self.model, self.index
        w = self._cluster_arcs()
        self.cluster_arcs = w
        pos = {a: q for q, a in enumerate(idx.nodes)}
        for (i, j), q in pos.items():
            if i == 0:
                continue
            if (j, i) in pos and i < j:
                m.addCons(self.y[q] + self.y[pos[j, i]] <= 1, name=f"pair_{i}_{j}")
            if w.get((j, i)):
                m.addCons(self.y[q] + quicksum(w[j, i]) <= 1, name=f"notbefore_{i}_{j}")
        for j, k in itertools.combinations(range(1, n), 2):
            if w.get((j, k)) and w.get((k, j)):
                m.addCons(quicksum(w[j, k]) + quicksum(w[k, j]) <= 1, name=f"twocycle_{j}_{k}")

    def add_arc_bound_rows(self) -> None:
        """The arc-bound rows (module docstring); the layered formulation adds them only
        when its layers are left out."""
        reduction, c0, c = self._arc_bound_inputs
        if not reduction.arc_lb:
            return
        m, idx = self.model, self.index
        length = quicksum(float(ce) * v for ce, v in zip(c.tolist(), self.z)) + quicksum(
            float(c0[q]) * v for q, v in zip(idx.first_nodes.tolist(), self.z0))
        entering: dict[int, list[Any]] = {}
        arcs = sorted(reduction.arcs)
        for e, (a, b) in enumerate(arcs):
            entering.setdefault(b[1], []).append(reduction.arc_lb[a, b] / self.scale * self.z[e])
        for k, q in enumerate(idx.first_nodes.tolist()):
            b = idx.nodes[q]
            entering.setdefault(b[1], []).append(reduction.first_lb[b] / self.scale * self.z0[k])
        for k, terms in entering.items():
            m.addCons(length >= quicksum(terms), name=f"lb_enter_{k}")

    def _order_rows(self, n: int) -> None:
        m = self.model
        o: dict[tuple[int, int], Any] = {}
        for j, k in itertools.combinations(range(1, n), 2):
            v = m.addVar(vtype="B", name=f"o_{j}_{k}")
            o[j, k] = v
            o[k, j] = 1 - v
        self.order = o
        w = self.cluster_arcs
        for q, (i, j) in enumerate(self.index.nodes):
            if i != 0:
                m.addCons(self.y[q] <= o[i, j], name=f"prec_{i}_{j}")
        for (j, k), vs in w.items():
            if j == 0:
                continue
            wjk = quicksum(vs)
            m.addCons(wjk <= o[j, k], name=f"arcorder_{j}_{k}")
            for l in range(1, n):
                if l in (j, k):
                    continue
                m.addCons(o[l, k] >= o[l, j] + wjk - 1, name=f"consec_a_{l}_{j}_{k}")
                m.addCons(o[l, j] >= o[l, k] + wjk - 1, name=f"consec_b_{l}_{j}_{k}")

    # -- values and solutions -----------------------------------------------------------
    def values(self, get: Any, solution: Any, transformed: list[Any] | None = None
               ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``(y, z0, z)`` of ``solution`` (None: the current LP point)."""
        variables = transformed if transformed is not None else [*self.y, *self.z0, *self.z]
        x = np.fromiter((get(solution, v) for v in variables), dtype=np.float64,
                        count=len(variables))
        ny, n0 = len(self.y), len(self.z0)
        return x[:ny], x[ny:ny + n0], x[ny + n0:]

    def cut_terms(self, cut: ClusterCut, variables: list[Any]) -> list[Any]:
        """The variables (in ``variables``' numbering, as :meth:`values`) a cut sums."""
        idx = self.index
        ny, n0 = len(self.y), len(self.z0)
        yq = np.nonzero(cut.y_mask[idx.node_informer, idx.node_cluster])[0]
        fq = np.nonzero(cut.w_mask[0, idx.node_cluster[idx.first_nodes]])[0]
        ze = np.nonzero(cut.w_mask[idx.node_cluster[idx.arc_from], idx.node_cluster[idx.arc_to]])[0]
        return ([variables[q] for q in yq.tolist()] + [variables[ny + k] for k in fq.tolist()]
                + [variables[ny + n0 + e] for e in ze.tolist()])

    def sequence(self, y: NDArray[np.float64], z0: NDArray[np.float64],
                 z: NDArray[np.float64]) -> Solution | None:
        """The meeting sequence of an integral point (None if it is not one path)."""
        idx = self.index
        first = idx.first_nodes[z0 > 0.5]
        if len(first) != 1:
            return None
        succ = dict(zip(idx.arc_from[z > 0.5].tolist(), idx.arc_to[z > 0.5].tolist()))
        seq = [int(first[0])]
        while seq[-1] in succ and len(seq) < self.n - 1:
            seq.append(succ[seq[-1]])
        if len(seq) != self.n - 1:
            return None
        return Solution(tuple(idx.nodes[q] for q in seq))

    def add_start(self, solution: Solution, extra: list[tuple[Any, float]] | None = None) -> bool:
        """Give SCIP a valid sequence as its first solution (True if accepted).

        ``extra`` holds the values of columns added outside this class (the layers).
        """
        idx = self.index
        pos = {a: q for q, a in enumerate(idx.nodes)}
        chosen = [pos[a] for a in solution.meetings]
        arc_pos = {(int(f), int(t)): e for e, (f, t) in enumerate(zip(idx.arc_from, idx.arc_to))}
        m = self.model
        sol = m.createSol()
        for v in [*self.y, *self.z0, *self.z]:
            m.setSolVal(sol, v, 0.0)
        for q in chosen:
            m.setSolVal(sol, self.y[q], 1.0)
        m.setSolVal(sol, self.z0[int(np.nonzero(idx.first_nodes == chosen[0])[0][0])], 1.0)
        for a, b in itertools.pairwise(chosen):
            m.setSolVal(sol, self.z[arc_pos[a, b]], 1.0)
        if hasattr(self, "order"):
            step = {int(idx.node_cluster[q]): s for s, q in enumerate(chosen)}
            for (j, k), v in self.order.items():
                if j < k:
                    m.setSolVal(sol, v, 1.0 if step[j] < step[k] else 0.0)
        for v, value in extra or []:
            m.setSolVal(sol, v, value)
        return bool(m.addSol(sol, free=True))
