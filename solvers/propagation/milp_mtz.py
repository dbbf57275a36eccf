r"""The ``mtz`` order model of problem B's MILP (the default): step variables, lifted MTZ.

Added to the GTSP path of :mod:`.milp_path`: ``t_j in [1, n-1]`` for every agent
``j >= 1`` and ``t_0 = 0``, the step at which j is informed (continuous, exact at the
optimum), with

.. math::

    & t_j - t_k + (n-1) w_{jk} + (n-3) w_{kj} \le n-2 && \text{lifted MTZ on clusters} \\
    & t_k \le 1 + (n-2) (1 - \textstyle\sum_{a \in C_k} z_{oa}) && \text{first step} \\
    & t_j \ge t_i + 1 - (n-1)(1 - y_{(i, j)}) && i \ge 1: \text{the informer comes first}

Why it is exact: every cluster has in-degree one (from the origin or another cluster) and
out-degree at most one, and the MTZ rows force t to increase strictly along arcs, so there
is no cycle and the arcs form one path from the origin through every cluster, visiting
exactly the chosen meeting of each; t then increases strictly along that path, so
``t_i < t_j`` says "i is informed before j" and the last family is exactly docs/spec.md §3's rule on
informers (for informer 0 it holds always).  Conversely a valid sequence with ``t`` = its
step numbers satisfies every row (the lifted term is valid because an arc ``k -> j`` means
``t_j = t_k + 1``).  The objective is the polyline length.

Valid cuts added (each holds for every valid sequence): ``y_(i,j) + y_(j,i) <= 1``,
``y_(i,j) + w_ji <= 1`` (if i informs j, j is not right before i) and
``w_jk + w_kj <= 1``.
"""

from __future__ import annotations

import pulp

from orderbench.solvers.kit.pulp_backends import add_variable
from orderbench.solvers.propagation.milp_path import PathModel


def add_mtz_order(model: PathModel) -> None:
    """Order the clusters of ``model`` by step variables t with lifted MTZ rows."""
    n, prob, w = model.n, model.prob, model.cluster_arcs
    t = {j: add_variable(prob, f"t_{j}", low_bound=1, up_bound=n - 1) for j in range(1, n)}
    for j in range(1, n):
        for k in range(j + 1, n):
            wjk = pulp.lpSum(w.get((j, k), []))
            wkj = pulp.lpSum(w.get((k, j), []))
            prob += t[j] - t[k] + (n - 1) * wjk + (n - 3) * wkj <= n - 2, f"mtz_{j}_{k}"
            prob += t[k] - t[j] + (n - 1) * wkj + (n - 3) * wjk <= n - 2, f"mtz_{k}_{j}"
            if (j, k) in w and (k, j) in w:
                prob += pulp.lpSum(w[j, k]) + pulp.lpSum(w[k, j]) <= 1, f"twocycle_{j}_{k}"
        prob += t[j] <= 1 + (n - 2) * (1 - pulp.lpSum(w.get((0, j), []))), f"first_{j}"
    for (i, j), v in model.y.items():
        if i != 0:
            prob += t[j] >= t[i] + 1 - (n - 1) * (1 - v), f"prec_{i}_{j}"
            # Cuts the big-M row implies only weakly in the LP: if i informs j, then j
            # does not inform i and j does not come directly before i.
            if (j, i) in model.y and i < j:
                prob += v + model.y[j, i] <= 1, f"pair_{i}_{j}"
            prob += v + pulp.lpSum(w.get((j, i), [])) <= 1, f"notbefore_{i}_{j}"
