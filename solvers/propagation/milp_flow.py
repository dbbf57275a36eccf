"""The ``flow`` order model of problem B's MILP: one flow commodity per cluster.

Added to the GTSP path of :mod:`.milp_path` instead of step variables: cluster arcs
``W_pq = w_pq`` (p = 0 is the origin) and one flow commodity per cluster k, sending one unit
from the origin to k on arcs with ``g^k_pq <= W_pq``; the precedence is ``inflow of g^k into
cluster i >= y_(i,k)`` (the origin-to-k path passes through i).

Why it is exact: with integer W the support is the origin path plus possibly cycles, but
flow from the origin reaches only clusters on the path, so every cluster is on it; and the
unique origin-to-k path passes i exactly when i comes before k.
"""

from __future__ import annotations

import pulp

from orderbench.solvers.kit.pulp_backends import add_variable
from orderbench.solvers.propagation.milp_path import PathModel


def add_flow_order(model: PathModel) -> None:
    """Order the clusters of ``model`` by one flow commodity per cluster on cluster arcs ``W``."""
    n, prob, w = model.n, model.prob, model.cluster_arcs
    W = {(p, q): add_variable(prob, f"W_{p}_{q}", low_bound=0, up_bound=1)
         for p in range(n) for q in range(1, n) if p != q}
    for (p, q), v in W.items():
        prob += v == pulp.lpSum(w.get((p, q), [])), f"W_{p}_{q}"
    for k in range(1, n):
        g = {(p, q): add_variable(prob, f"g_{k}_{p}_{q}", low_bound=0) for (p, q) in W if p != k}
        for (p, q), v in g.items():
            prob += v <= W[p, q], f"cap_{k}_{p}_{q}"
        for c in range(n):
            inflow = pulp.lpSum(v for (p, q), v in g.items() if q == c)
            outflow = pulp.lpSum(v for (p, q), v in g.items() if p == c)
            rhs = -1 if c == 0 else (1 if c == k else 0)
            prob += inflow - outflow == rhs, f"flow_{k}_{c}"
            if c not in (0, k) and (c, k) in model.y:
                # If c informs k, the origin-to-k path runs through c: c comes first.
                prob += inflow >= model.y[c, k], f"prec_{c}_{k}"
