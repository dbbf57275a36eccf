"""The position-indexed (``layered``) formulation of problem B's MILP.

Binaries ``y[k, q]`` = "step k (0-based) is meeting q" and continuous flows ``x[k, q, r]``
= "step k is q and step k+1 is r" (a time-expanded network, as in a layered shortest
path): one meeting per step, one step per cluster, ``sum_r x[k, q, r] = y[k, q]``,
``sum_q x[k-1, q, r] = y[k, r]``, the cost ``sum ||u_q|| y[0, q] + sum c_qr x[k, q, r]``.
The informer rule is cumulative, ``sum_{k' <= k} y[k', (i, j)] <= sum_{k' < k}
sum_{q in C_i} y[k', q]`` for ``i >= 1``; a meeting point serves one informee
(``sum_k y[k, (i, j)] + y[k, (j, i)] <= 1``); and the cluster-level moves ``W_jm``
(``x`` summed over steps) obey the subtour rows ``W(S) <= |S| - 1`` for every set of
2 to 4 clusters.  With integer ``y`` the flow is the unique path through the chosen
meetings, so the model is exact.  Steps and arcs are pruned by the warm-start bound with
shortest prefix and suffix walks of the time-expanded network
(:func:`~.milp_reduction.layer_bounds`).

Its root LP is tighter than MTZ's (0.55 vs 0.39 of the optimum on uniform n = 10 seed 1,
0.60 vs 0.57 on seed 3) but it has 5x the variables, and CBC and HiGHS reach weaker bounds
with it in 60 s (see the benchmark), so it is an option, not the default.  The LP gap has a
structural cause that none of these rows removes: a fractional solution uses the same
meeting point u_ij = u_ji half for i and half for j and ping-pongs between two nearby
clusters while every cluster still totals one visit.
"""

from __future__ import annotations

import itertools

import numpy as np
import pulp

from orderbench.solution import Solution
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.kit.pulp_backends import add_variable
from orderbench.solvers.propagation.common import MeetingArrays
from orderbench.solvers.propagation.milp_reduction import Reduction, layer_bounds


class LayeredModel:
    """Position-indexed model: ``y[k, q]`` = "step k is meeting q", flows ``x[k, q, r]``.

    See the module docstring (``formulation="layered"``).
    """

    def __init__(self, arrays: MeetingArrays, reduction: Reduction, upper: float | None,
                 keep: Solution | None = None, deadline: Deadline | None = None,
                 subtour_size: int = 4) -> None:
        n = arrays.n
        self.n = n
        n_steps = n - 1
        lb = layer_bounds(arrays, reduction)
        self.bounds = lb
        nodes = lb.nodes
        self.nodes = nodes
        limit = np.inf if upper is None else upper * (1 + 1e-7) + 1e-9
        index = {a: q for q, a in enumerate(nodes)}
        forced = ({(k, index[a]) for k, a in enumerate(keep.meetings)} if keep is not None else set())
        node_ok = (lb.prefix + lb.suffix) <= limit
        for k, q in forced:
            node_ok[k, q] = True
        self.prob = prob = pulp.LpProblem("propagation_layered", pulp.LpMinimize)
        self.y: dict[tuple[int, int], pulp.LpVariable] = {}
        for k in range(n_steps):
            for q in np.nonzero(node_ok[k])[0].tolist():
                self.y[k, q] = add_variable(prob, f"y_{k}_{q}", cat="Binary")
        self.x: dict[tuple[int, int, int], pulp.LpVariable] = {}
        out: dict[tuple[int, int], list] = {key: [] for key in self.y}
        inc: dict[tuple[int, int], list] = {key: [] for key in self.y}
        forced_arcs = ({(k, index[a], index[b]) for k, (a, b) in enumerate(itertools.pairwise(keep.meetings))}
                       if keep is not None else set())
        objective = [float(lb.dist0[q]) * v for (k, q), v in self.y.items() if k == 0]
        for k in range(n_steps - 1):
            if deadline is not None and deadline.expired():
                raise TimeoutError("milp: the time limit ran out while building the model")
            here = node_ok[k] & np.isfinite(lb.prefix[k])
            there = node_ok[k + 1]
            total = lb.prefix[k][:, None] + lb.dist + lb.suffix[k + 1][None, :]
            ok = lb.arc_ok & here[:, None] & there[None, :] & (total <= limit)
            for kk, q, r in forced_arcs:
                if kk == k:
                    ok[q, r] = True
            for q, r in zip(*np.nonzero(ok)):
                q, r = int(q), int(r)
                v = add_variable(prob, f"x_{k}_{q}_{r}", low_bound=0, up_bound=1)
                self.x[k, q, r] = v
                out[k, q].append(v)
                inc[k + 1, r].append(v)
                objective.append(float(lb.dist[q, r]) * v)
        self.length = add_variable(prob, "length", 0)
        prob += self.length
        prob += self.length == pulp.lpSum(objective), "length"
        for k in range(n_steps):
            prob += pulp.lpSum(v for (kk, _), v in self.y.items() if kk == k) == 1, f"step_{k}"
        for j in range(1, n):
            prob += pulp.lpSum(v for (_, q), v in self.y.items() if nodes[q][1] == j) == 1, f"cluster_{j}"
        for (k, q), v in self.y.items():
            if k < n_steps - 1:
                prob += pulp.lpSum(out[k, q]) == v, f"out_{k}_{q}"
            if k > 0:
                prob += pulp.lpSum(inc[k, q]) == v, f"in_{k}_{q}"
        # Cluster-level transitions W_jm (summed over steps) and subtour rows on them: a
        # path visits each cluster once, so it makes at most |S| - 1 moves inside a set S of
        # clusters.  Without them the LP ping-pongs between nearby clusters with fractional
        # flow (each cluster still totals one visit), which is where it loses most.
        moves: dict[tuple[int, int], list] = {}
        for (k, q, r), v in self.x.items():
            moves.setdefault((nodes[q][1], nodes[r][1]), []).append(v)
        W = {}
        for (j, m), terms in moves.items():
            W[j, m] = add_variable(prob, f"W_{j}_{m}", low_bound=0, up_bound=1)
            prob += W[j, m] == pulp.lpSum(terms), f"W_{j}_{m}"
        for size in range(2, min(subtour_size, n - 2) + 1):
            for subset in itertools.combinations(range(1, n), size):
                inside = [W[j, m] for j in subset for m in subset if (j, m) in W]
                if len(inside) >= size:
                    prob += pulp.lpSum(inside) <= size - 1, f"sec_{'_'.join(map(str, subset))}"
        # A meeting point u_ij = u_ji serves one informee: i informs j or j informs i.
        uses: dict[tuple[int, int], list] = {}
        for (k, q), v in self.y.items():
            i, j = nodes[q]
            if i > 0:
                uses.setdefault((min(i, j), max(i, j)), []).append(v)
        for (i, j), terms in uses.items():
            prob += pulp.lpSum(terms) <= 1, f"pair_{i}_{j}"
        # Informer before informee, cumulatively: if (i, j) is used by step k, cluster i was
        # visited before step k.  The cumulative form is stronger in the LP than per step.
        informed_by: dict[tuple[int, int], list] = {}  # (k, agent) -> y of cluster agent at k
        for (k, q), v in self.y.items():
            informed_by.setdefault((k, nodes[q][1]), []).append(v)
        for q, (i, j) in enumerate(nodes):
            if i == 0:
                continue
            used: list = []
            earlier: list = []
            for k in range(n_steps):
                if (k, q) in self.y:
                    used.append(self.y[k, q])
                if used:
                    prob += pulp.lpSum(used) <= pulp.lpSum(earlier), f"prec_{k}_{i}_{j}"
                earlier.extend(informed_by.get((k, i), []))

    def warm_start(self, solution: Solution) -> None:
        """Set every variable's initial value from a valid meeting sequence."""
        index = {a: q for q, a in enumerate(self.nodes)}
        for v in [*self.y.values(), *self.x.values()]:
            v.setInitialValue(0)
        steps = [index[a] for a in solution.meetings]
        for k, q in enumerate(steps):
            self.y[k, q].setInitialValue(1)
        for k, (q, r) in enumerate(itertools.pairwise(steps)):
            self.x[k, q, r].setInitialValue(1)
        cost = self.bounds.dist0[steps[0]] + sum(self.bounds.dist[q, r] for q, r in itertools.pairwise(steps))
        self.length.setInitialValue(float(cost))

    def extract(self) -> Solution | None:
        """The meeting sequence of the current variable values (None if there are none)."""
        chosen = sorted((k, q) for (k, q), v in self.y.items() if (v.value() or 0) > 0.5)
        if [k for k, _ in chosen] != list(range(self.n - 1)):
            return None
        return Solution(tuple(self.nodes[q] for _, q in chosen))
