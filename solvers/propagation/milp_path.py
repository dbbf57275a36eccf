r"""The GTSP path of problem B's MILP: candidate meetings joined by arcs from the origin.

Nodes are the origin ``o`` and the candidate meetings ``a = (i, j)`` (informer i, informee
``j >= 1``, ``can_meet[i, j]``); meeting a belongs to cluster ``C_j``.  Write ``c_ab`` for
``||u_a - u_b||`` and ``c_oa = ||u_a||``.  Variables:

- ``y_a in {0, 1}``: meeting a is used;
- ``z_oa in {0, 1}`` (only for informer 0, the only agent informed at step 1) and
  ``z_ab in {0, 1}`` for a, b in different clusters: b directly follows a (arcs whose
  successor informs a's informer are left out: that agent is informed already);
- ``w_jk = sum over a in C_j, b in C_k of z_ab`` (an expression, not a variable).

.. math::

    \min\ & \sum_a c_{oa} z_{oa} + \sum_{a, b} c_{ab} z_{ab} \\
    & \textstyle\sum_{a \in C_j} y_a = 1 && j = 1..n-1 \\
    & \textstyle\sum_a z_{oa} = 1, \quad z_{ob} + \sum_a z_{ab} = y_b,
      \quad \sum_b z_{ab} \le y_a && \text{path through the chosen meetings}

Every cluster then has in-degree one (from the origin or another cluster) and out-degree
at most one; what is missing is the order: the arcs may still form cycles besides the path
from the origin, and nothing yet says an informer is informed before its informee.  That
is the job of an order model added to :class:`PathModel`: step variables with lifted MTZ
rows (:mod:`.milp_mtz`) or one flow commodity per cluster (:mod:`.milp_flow`).  When the
reduction (:mod:`.milp_reduction`) has arc bounds, the length is also bounded below by the
bounds of the arcs entering each cluster.  Size: about ``n^2`` meeting nodes and ``n^4``
arcs (5,300 binaries at n = 10).
"""

from __future__ import annotations

import itertools

import numpy as np
import pulp

from orderbench.solution import Solution
from orderbench.solvers.kit.pulp_backends import add_variable
from orderbench.solvers.propagation.common import MeetingArrays
from orderbench.solvers.propagation.milp_reduction import Reduction, reduce_by_bound


class PathModel:
    """The GTSP-path part of the model and its variables, without an order model yet.

    Attributes
    ----------
    prob : pulp.LpProblem
        The model; :func:`~.milp_mtz.add_mtz_order` or :func:`~.milp_flow.add_flow_order`
        adds the rows that order the clusters.
    y, z0, z : dict
        The meeting, first-arc and arc binaries (see the module docstring).
    cluster_arcs : dict
        ``(j, k) ->`` the arc variables from cluster j (0: the origin) to cluster k, whose
        sum is ``w_jk``.
    """

    def __init__(self, arrays: MeetingArrays, reduction: Reduction | None = None) -> None:
        n = arrays.n
        pts = arrays.points
        self.n = n
        self.prob = pulp.LpProblem("propagation", pulp.LpMinimize)
        reduction = reduction if reduction is not None else reduce_by_bound(arrays, None)
        nodes = reduction.nodes
        self.nodes = nodes
        self.y = {a: add_variable(self.prob, f"y_{a[0]}_{a[1]}", cat="Binary") for a in nodes}
        self.z0 = {a: add_variable(self.prob, f"s_{a[0]}_{a[1]}", cat="Binary") for a in nodes if a[0] == 0}
        self.z: dict[tuple[tuple[int, int], tuple[int, int]], pulp.LpVariable] = {}
        for a, b in sorted(reduction.arcs):
            self.z[a, b] = add_variable(self.prob, f"z_{a[0]}_{a[1]}_{b[0]}_{b[1]}", cat="Binary")
        prob = self.prob

        def dist(a, b):
            return float(np.hypot(*(pts[a] - pts[b])))

        length = add_variable(prob, "length", 0)
        self.length = length
        self.points = pts
        prob += length
        prob += length == (pulp.lpSum(float(np.hypot(*pts[a])) * v for a, v in self.z0.items())
                           + pulp.lpSum(dist(a, b) * v for (a, b), v in self.z.items())), "length"
        if reduction.arc_lb:
            # Exactly one arc enters each cluster, and a sequence using an arc is at least as
            # long as that arc's bound: the length is at least their weighted average.
            entering: dict[int, list] = {}
            for (a, b), v in self.z.items():
                entering.setdefault(b[1], []).append(reduction.arc_lb[a, b] * v)
            for b, v in self.z0.items():
                entering.setdefault(b[1], []).append(reduction.first_lb[b] * v)
            for k, terms in entering.items():
                prob += length >= pulp.lpSum(terms), f"lb_enter_{k}"
        out_arcs: dict = {a: [] for a in nodes}
        in_arcs: dict = {a: [] for a in nodes}
        w: dict[tuple[int, int], list] = {}
        for (a, b), v in self.z.items():
            out_arcs[a].append(v)
            in_arcs[b].append(v)
            w.setdefault((a[1], b[1]), []).append(v)
        for a, v in self.z0.items():
            w.setdefault((0, a[1]), []).append(v)
        for j in range(1, n):
            prob += pulp.lpSum(self.y[a] for a in nodes if a[1] == j) == 1, f"cluster_{j}"
        prob += pulp.lpSum(self.z0.values()) == 1, "start"
        for a in nodes:
            prob += (pulp.lpSum(in_arcs[a]) + (self.z0.get(a, 0))
                     == self.y[a]), f"in_{a[0]}_{a[1]}"
            prob += pulp.lpSum(out_arcs[a]) <= self.y[a], f"out_{a[0]}_{a[1]}"
        self.cluster_arcs = w

    def warm_start(self, solution: Solution) -> None:
        """Set every variable's initial value from a valid meeting sequence."""
        chosen = list(solution.meetings)
        for v in [*self.y.values(), *self.z0.values(), *self.z.values()]:
            v.setInitialValue(0)
        for a in chosen:
            self.y[a].setInitialValue(1)
        polyline = np.vstack([np.zeros((1, 2)), [self.points[a] for a in chosen]])
        self.length.setInitialValue(float(np.hypot(*np.diff(polyline, axis=0).T).sum()))
        self.z0[chosen[0]].setInitialValue(1)
        for a, b in itertools.pairwise(chosen):
            self.z[a, b].setInitialValue(1)

    def extract(self) -> Solution | None:
        """The meeting sequence of the current variable values (None if there are none)."""
        succ = {a: b for (a, b), v in self.z.items() if (v.value() or 0) > 0.5}
        start = [a for a, v in self.z0.items() if (v.value() or 0) > 0.5]
        if len(start) != 1:
            return None
        seq = [start[0]]
        while seq[-1] in succ and len(seq) < self.n - 1:
            seq.append(succ[seq[-1]])
        return Solution(tuple(seq)) if len(seq) == self.n - 1 else None
