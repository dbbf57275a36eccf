r"""Exact MILP of problem B: a GTSP path over candidate meetings with an informing order.

Formulation
-----------
Nodes are the origin ``o`` and the candidate meetings ``a = (i, j)`` (informer i, informee
``j >= 1``, ``can_meet[i, j]``); meeting a belongs to cluster ``C_j``.  Write ``c_ab`` for
``||u_a - u_b||`` and ``c_oa = ||u_a||``.  Variables:

- ``y_a in {0, 1}``: meeting a is used;
- ``z_oa in {0, 1}`` (only for informer 0, the only agent informed at step 1) and
  ``z_ab in {0, 1}`` for a, b in different clusters: b directly follows a (arcs whose
  successor informs a's informer are left out: that agent is informed already);
- ``t_j in [1, n-1]`` for every agent ``j >= 1`` and ``t_0 = 0``: the step at which j is
  informed (continuous, exact at the optimum);
- ``w_jk = sum over a in C_j, b in C_k of z_ab`` (an expression, not a variable).

.. math::

    \min\ & \sum_a c_{oa} z_{oa} + \sum_{a, b} c_{ab} z_{ab} \\
    & \textstyle\sum_{a \in C_j} y_a = 1 && j = 1..n-1 \\
    & \textstyle\sum_a z_{oa} = 1, \quad z_{ob} + \sum_a z_{ab} = y_b,
      \quad \sum_b z_{ab} \le y_a && \text{path through the chosen meetings} \\
    & t_j - t_k + (n-1) w_{jk} + (n-3) w_{kj} \le n-2 && \text{lifted MTZ on clusters} \\
    & t_k \le 1 + (n-2) (1 - \textstyle\sum_{a \in C_k} z_{oa}) && \text{first step} \\
    & t_j \ge t_i + 1 - (n-1)(1 - y_{(i, j)}) && i \ge 1: \text{the informer comes first}

Why it is exact: every cluster has in-degree one (from the origin or another cluster) and
out-degree at most one, and the MTZ rows force t to increase strictly along arcs, so there
is no cycle and the arcs form one path from the origin through every cluster, visiting
exactly the chosen meeting of each; t then increases strictly along that path, so
``t_i < t_j`` says "i is informed before j" and the last family is exactly SPEC 3's rule on
informers (for informer 0 it holds always).  Conversely a valid sequence with ``t`` = its
step numbers satisfies every row (the lifted term is valid because an arc ``k -> j`` means
``t_j = t_k + 1``).  The objective is the polyline length.  Size: about ``n^2`` meeting
nodes and ``n^4`` arcs (5,300 binaries at n = 10).

Valid cuts added to the ``mtz`` model (each holds for every valid sequence):
``y_(i,j) + y_(j,i) <= 1``, ``y_(i,j) + w_ji <= 1`` (if i informs j, j is not right before
i) and ``w_jk + w_kj <= 1``.

Alternative order model, ``formulation="flow"``
    Instead of t: cluster arcs ``W_pq = w_pq`` (p = 0 is the origin) and one flow commodity
    per cluster k, sending one unit from the origin to k on arcs with ``g^k_pq <= W_pq``;
    the precedence is ``inflow of g^k into cluster i >= y_(i,k)`` (the origin-to-k path
    passes through i).  With integer W the support is the origin path plus possibly cycles,
    but flow from the origin reaches only clusters on the path, so every cluster is on it;
    and the unique origin-to-k path passes i exactly when i comes before k.

Position-indexed model, ``formulation="layered"``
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
    shortest prefix and suffix walks of the time-expanded network (:func:`layer_bounds`).
    Its root LP is tighter than MTZ's (0.55 vs 0.39 of the optimum on uniform n = 10 seed 1,
    0.60 vs 0.57 on seed 3) but it has 5x the variables, and CBC and HiGHS reach weaker
    bounds with it in 60 s (see the benchmark), so it is an option, not the default.  The
    LP gap has a structural cause that none of these rows removes: a fractional solution
    uses the same meeting point u_ij = u_ji half for i and half for j and ping-pongs
    between two nearby clusters while every cluster still totals one visit.

Both LP relaxations are weak on this problem (about half of the optimum at n = 10: a
fractional solution mixes orders in which different informers come first), so the search
tree, not the model size, limits the MILP; ``exact-dp`` is the exact solver to use beyond
n = 9.

Reduction by the upper bound: before the model is built, meetings and arcs that no sequence
as short as the warm start can use are left out (:func:`reduce_by_bound`: every other
cluster is visited before the meeting, via some point, or after it, from it; the informer's
cluster always before).  The reduced model still holds every solution at least as good as
the warm start, so it stays exact; at n = 10 it keeps about 30-50 % of the arcs and lifts
the bound CBC reaches in 60 s from about half of the optimum to about 75-90 %.

Time limit: the warm start, the reduction and the model build count against
``time_limit_s``; the backend gets what is left (less an estimate of PuLP's file writing),
as wall-clock time (CBC ``timeMode elapsed``; HiGHS counts wall time).  If nothing is left,
or CBC exits without a solution (it sometimes does with a MIP start and a sub-second
limit), the warm start is returned with the cheap bound ``min(warm start, shortest walk of
the reduced network)``, which is valid because every better sequence lies in the reduction.

The backend gets a warm start (a short local-search run; for HiGHS passed through
``Highs.setSolution``, which PuLP's interface does not do) and the
solver reports the backend's proven bound: the optimum when solved, the best bound on
time-out (CBC's from its log, HiGHS's ``mip_dual_bound``).  A backend incumbent worse than
the warm start is replaced by the warm start.
"""

from __future__ import annotations

import contextlib
import itertools
import logging
import math
import os
import re
import sys
import tempfile
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
import pulp

from orderbench.solution import Solution, SolverResult, Status
from orderbench.solver_api import BaseSolver, SolverTags
from orderbench.solvers.propagation.common import Deadline, MeetingArrays, Sequence, sequence_cost
from orderbench.solvers.propagation.greedy import greedy_sequence
from orderbench.solvers.propagation.local_search import PropagationLocalSearch

log = logging.getLogger(__name__)

BACKENDS = ("cbc", "highs")
FORMULATIONS = ("layered", "mtz", "flow")

#: Below this many seconds left the backend is not started (it could not even read the model).
_MIN_BACKEND_S = 0.05

#: Relative gap at which the backend may stop (a proven "optimal" is optimal within it).
MIP_GAP_REL = 1e-9


def _highs_available() -> bool:
    try:
        return bool(pulp.HiGHS().available())
    except (ImportError, OSError, AttributeError, pulp.PulpSolverError):  # a broken highspy install
        return False


def default_backend() -> str:
    """``cbc``: bundled with PuLP, and faster than HiGHS on this model (see the benchmark)."""
    return "cbc"


def _var(prob: pulp.LpProblem, name: str, lowBound: float | None = None,
         upBound: float | None = None, cat: str = "Continuous") -> pulp.LpVariable:
    """A variable attached to ``prob`` (PuLP >= 3.3 API, plain constructor before)."""
    if hasattr(prob, "add_variable"):
        return prob.add_variable(name, lowBound, upBound, cat=cat)
    return pulp.LpVariable(name, lowBound, upBound, cat=cat)


@dataclass(frozen=True)
class Reduction:
    """Meetings and arcs that may lie on a solution no longer than an upper bound."""

    nodes: list[tuple[int, int]]
    arcs: set[tuple[tuple[int, int], tuple[int, int]]]
    #: Lower bounds on every sequence that uses a meeting (first, from the origin) or an arc.
    first_lb: dict[tuple[int, int], float] = field(default_factory=dict)
    arc_lb: dict[tuple[tuple[int, int], tuple[int, int]], float] = field(default_factory=dict)


def reduce_by_bound(arrays: MeetingArrays, upper: float | None,
                    keep: Solution | None = None, deadline: Deadline | None = None) -> Reduction:
    """Drop meetings and arcs that no sequence of length <= ``upper`` can use.

    A sequence that contains meeting q visits every other cluster C_k either after q (then
    it is at least ``||u_q|| + dist(u_q, C_k)`` long) or before q (at least
    ``min over p in C_k of ||u_p|| + ||u_p - u_q||``), so the larger of ``||u_q||`` and, over
    k, the smaller of the two is a lower bound for every sequence through q.  For an arc
    q -> r the same argument with "before q" or "after r" bounds sequences using the arc.
    With ``upper`` None nothing is dropped; the meetings and arcs of ``keep`` always stay.

    Raises
    ------
    TimeoutError
        ``deadline`` expired (the arc set grows as n^4: at n = 60 it takes minutes).
    """
    n = arrays.n
    nodes = [(int(i), int(j)) for j in range(1, n) for i in range(n) if arrays.can_meet[i, j]]
    # b = (l, k) may follow a = (i, j) unless it informs a's cluster or a's informer.
    arcs: set[tuple[tuple[int, int], tuple[int, int]]] = set()
    for a in nodes:
        if deadline is not None and deadline.expired():
            raise TimeoutError("milp: the time limit ran out while reducing the model")
        arcs.update((a, b) for b in nodes if b[1] != a[1] and b[1] != a[0])
    if upper is None:
        return Reduction(nodes, arcs)
    limit = upper * (1 + 1e-7) + 1e-12
    pts = np.array([arrays.points[a] for a in nodes])
    cl = np.array([a[1] for a in nodes])
    d0 = np.hypot(pts[:, 0], pts[:, 1])
    D = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
    via = np.zeros((len(nodes), n))    # via[q, k]: origin -> C_k -> u_q
    reach = np.zeros((len(nodes), n))  # reach[q, k]: u_q -> C_k
    for k in range(1, n):
        members = cl == k
        via[:, k] = (d0[members][None, :] + D[:, members]).min(axis=1)
        reach[:, k] = D[:, members].min(axis=1)
    other = np.ones((len(nodes), n), dtype=bool)
    other[:, 0] = False
    other[np.arange(len(nodes)), cl] = False
    # The informer of q is informed before q: its cluster is visited before, not after.
    informer = np.array([a[0] for a in nodes])
    first = np.zeros((len(nodes), n), dtype=bool)
    has_informer = informer > 0
    first[np.nonzero(has_informer)[0], informer[has_informer]] = True
    either = np.where(first, via, np.minimum(d0[:, None] + reach, via))
    node_lb = np.maximum(d0, np.where(other, either, 0.0).max(axis=1))
    alive = node_lb <= limit
    # Arc bound: ||u_q|| + ||u_q - u_r|| + max over other k of min(via - ||u_q||, reach from r),
    # where the informers of q and r must come before q.
    before = (via - d0[:, None])[:, None, :]
    extra = np.minimum(before, reach[None, :, :])
    must_before = first[:, None, :] | first[None, :, :]
    extra = np.where(must_before, np.broadcast_to(before, extra.shape), extra)
    mask = other[:, None, :] & other[None, :, :]
    arc_lb = d0[:, None] + D + np.where(mask, extra, 0.0).max(axis=2)
    index = {a: q for q, a in enumerate(nodes)}
    forced_nodes = set(keep.meetings) if keep is not None else set()
    forced_arcs = set(itertools.pairwise(keep.meetings)) if keep is not None else set()
    kept_nodes = [a for a in nodes if alive[index[a]] or a in forced_nodes]
    kept = set(kept_nodes)
    kept_arcs = {(a, b) for (a, b) in arcs
                 if (a in kept and b in kept and arc_lb[index[a], index[b]] <= limit)
                 or (a, b) in forced_arcs}
    first_lb = {a: float(node_lb[index[a]]) for a in kept_nodes if a[0] == 0}
    arc_bounds = {(a, b): float(arc_lb[index[a], index[b]]) for (a, b) in kept_arcs}
    return Reduction(kept_nodes, kept_arcs, first_lb, arc_bounds)


class _Model:
    """The PuLP model and its variables (kept together to read the solution back)."""

    def __init__(self, arrays: MeetingArrays, formulation: str = "mtz",
                 reduction: Reduction | None = None) -> None:
        n = arrays.n
        pts = arrays.points
        self.n = n
        self.prob = pulp.LpProblem("propagation", pulp.LpMinimize)
        reduction = reduction if reduction is not None else reduce_by_bound(arrays, None)
        nodes = reduction.nodes
        self.nodes = nodes
        self.y = {a: _var(self.prob, f"y_{a[0]}_{a[1]}", cat="Binary") for a in nodes}
        self.z0 = {a: _var(self.prob, f"s_{a[0]}_{a[1]}", cat="Binary") for a in nodes if a[0] == 0}
        self.z: dict[tuple[tuple[int, int], tuple[int, int]], pulp.LpVariable] = {}
        for a, b in sorted(reduction.arcs):
            self.z[a, b] = _var(self.prob, f"z_{a[0]}_{a[1]}_{b[0]}_{b[1]}", cat="Binary")
        prob = self.prob

        def dist(a, b):
            return float(np.hypot(*(pts[a] - pts[b])))

        length = _var(prob, "length", 0)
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
        if formulation == "flow":
            self._add_flow_order(w)
        else:
            self._add_mtz_order(w)

    def _add_flow_order(self, w: dict) -> None:
        """Order by one flow commodity per cluster on cluster-level arcs ``W``."""
        n, prob = self.n, self.prob
        W = {(p, q): _var(self.prob, f"W_{p}_{q}", lowBound=0, upBound=1)
             for p in range(n) for q in range(1, n) if p != q}
        for (p, q), v in W.items():
            prob += v == pulp.lpSum(w.get((p, q), [])), f"W_{p}_{q}"
        for k in range(1, n):
            g = {(p, q): _var(self.prob, f"g_{k}_{p}_{q}", lowBound=0) for (p, q) in W if p != k}
            for (p, q), v in g.items():
                prob += v <= W[p, q], f"cap_{k}_{p}_{q}"
            for c in range(n):
                inflow = pulp.lpSum(v for (p, q), v in g.items() if q == c)
                outflow = pulp.lpSum(v for (p, q), v in g.items() if p == c)
                rhs = -1 if c == 0 else (1 if c == k else 0)
                prob += inflow - outflow == rhs, f"flow_{k}_{c}"
                if c not in (0, k) and (c, k) in self.y:
                    # If c informs k, the origin-to-k path runs through c: c comes first.
                    prob += inflow >= self.y[c, k], f"prec_{c}_{k}"

    def _add_mtz_order(self, w: dict) -> None:
        """Order by step variables t with lifted MTZ rows on cluster arcs."""
        n, prob = self.n, self.prob
        t = {j: _var(self.prob, f"t_{j}", lowBound=1, upBound=n - 1) for j in range(1, n)}
        for j in range(1, n):
            for k in range(j + 1, n):
                wjk = pulp.lpSum(w.get((j, k), []))
                wkj = pulp.lpSum(w.get((k, j), []))
                prob += t[j] - t[k] + (n - 1) * wjk + (n - 3) * wkj <= n - 2, f"mtz_{j}_{k}"
                prob += t[k] - t[j] + (n - 1) * wkj + (n - 3) * wjk <= n - 2, f"mtz_{k}_{j}"
                if (j, k) in w and (k, j) in w:
                    prob += pulp.lpSum(w[j, k]) + pulp.lpSum(w[k, j]) <= 1, f"twocycle_{j}_{k}"
            prob += t[j] <= 1 + (n - 2) * (1 - pulp.lpSum(w.get((0, j), []))), f"first_{j}"
        for (i, j), v in self.y.items():
            if i != 0:
                prob += t[j] >= t[i] + 1 - (n - 1) * (1 - v), f"prec_{i}_{j}"
                # Cuts the big-M row implies only weakly in the LP: if i informs j, then j
                # does not inform i and j does not come directly before i.
                if (j, i) in self.y and i < j:
                    prob += v + self.y[j, i] <= 1, f"pair_{i}_{j}"
                prob += v + pulp.lpSum(w.get((j, i), [])) <= 1, f"notbefore_{i}_{j}"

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


@dataclass(frozen=True)
class LayerBounds:
    """Which meetings may sit at which step, and walk-length bounds per step.

    ``prefix[k, q]`` is the length of the shortest walk of k + 1 legs from the origin that
    ends at meeting q (step k, 0-based), ``suffix[k, q]`` the shortest continuation from q
    at step k to the last step; both use only arcs of the reduction, so together they bound
    every sequence that has q at step k from below.
    """

    nodes: list[tuple[int, int]]
    dist0: np.ndarray   # ||u_q||, shape (N,)
    dist: np.ndarray    # ||u_q - u_r||, shape (N, N)
    arc_ok: np.ndarray  # reduction arcs, shape (N, N)
    prefix: np.ndarray  # shape (L, N), inf where unreachable
    suffix: np.ndarray  # shape (L, N)

    @property
    def walk_lower_bound(self) -> float:
        """A lower bound on every sequence in the reduction (shortest full walk)."""
        return float(self.prefix[-1].min())


#: Share of the time left after the warm start that reducing and building the model may use.
BUILD_TIME_SHARE = 0.5


def _reach_bound(arrays: MeetingArrays) -> float:
    """max over agents j of the distance from the origin to j's nearest meeting point: a
    lower bound on every sequence (each agent is met once), computed in O(n^2)."""
    dist = np.hypot(arrays.points[..., 0], arrays.points[..., 1])
    dist = np.where(arrays.can_meet, dist, np.inf)
    nearest = dist[:, 1:].min(axis=0)
    return float(nearest[np.isfinite(nearest)].max(initial=0.0))


def layer_bounds(arrays: MeetingArrays, reduction: Reduction,
                 deadline: Deadline | None = None) -> LayerBounds:
    """Shortest prefix and suffix walks in the time-expanded network of the reduction.

    A meeting whose informer is not agent 0 cannot be step 1 (only agent 0 is informed
    then); otherwise walks may revisit clusters, which is why these are bounds only.
    """
    nodes = reduction.nodes
    n_steps = arrays.n - 1
    index = {a: q for q, a in enumerate(nodes)}
    pts = np.array([arrays.points[a] for a in nodes])
    dist0 = np.hypot(pts[:, 0], pts[:, 1])
    dist = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
    arc_ok = np.zeros((len(nodes), len(nodes)), dtype=bool)
    for a, b in reduction.arcs:
        arc_ok[index[a], index[b]] = True
    leg = np.where(arc_ok, dist, np.inf)
    prefix = np.full((n_steps, len(nodes)), np.inf)
    prefix[0] = np.where(np.array([a[0] == 0 for a in nodes]), dist0, np.inf)
    for k in range(1, n_steps):
        if deadline is not None and deadline.expired():
            raise TimeoutError("milp: the time limit ran out while bounding the model")
        prefix[k] = (prefix[k - 1][:, None] + leg).min(axis=0)
    suffix = np.zeros((n_steps, len(nodes)))
    for k in range(n_steps - 2, -1, -1):
        if deadline is not None and deadline.expired():
            raise TimeoutError("milp: the time limit ran out while bounding the model")
        suffix[k] = (leg + suffix[k + 1][None, :]).min(axis=1)
    return LayerBounds(nodes, dist0, dist, arc_ok, prefix, suffix)


class _LayeredModel:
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
                self.y[k, q] = _var(prob, f"y_{k}_{q}", cat="Binary")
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
                v = _var(prob, f"x_{k}_{q}_{r}", lowBound=0, upBound=1)
                self.x[k, q, r] = v
                out[k, q].append(v)
                inc[k + 1, r].append(v)
                objective.append(float(lb.dist[q, r]) * v)
        self.length = _var(prob, "length", 0)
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
            W[j, m] = _var(prob, f"W_{j}_{m}", lowBound=0, upBound=1)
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


def _highs_with_start(warm: bool, **options) -> pulp.LpSolver:
    """PuLP's HiGHS interface, handing HiGHS the variables' initial values as a MIP start
    when ``warm`` (PuLP 3.3 passes HiGHS no start of its own)."""

    class _HiGHSWithStart(pulp.HiGHS):
        def actualSolve(self, lp):
            self.createAndConfigureSolver(lp)
            self.buildSolverModel(lp)
            if warm:
                import highspy

                start = highspy.HighsSolution()
                start.col_value = [float(v.varValue or 0.0) for v in lp.variables()]
                start.value_valid = True
                lp.solverModel.setSolution(start)
            self.callSolver(lp)
            status, sol_status = self.findSolutionValues(lp)
            lp.assignStatus(status, sol_status)
            return status

    return _HiGHSWithStart(**options)


def _cbc_bound(log_text: str) -> float | None:
    """The proven lower bound in a CBC log (None when it states none).

    A completed search proves its objective; a stopped one prints ``Lower bound:`` in its
    summary, and ``best possible`` in its progress lines.
    """
    number = r"(-?[0-9][0-9.eE+-]*)"
    if "Result - Optimal solution found" in log_text:
        found = re.findall(r"Objective value:\s+" + number, log_text)
        done = re.findall(r"Search completed - best objective " + number, log_text)
        if done:
            return float(done[-1])
        if found:
            return float(found[-1])
    for pattern in (r"Lower bound:\s+" + number, r"best possible\s+" + number):
        found = re.findall(pattern, log_text)
        if found:
            return _round_down(found[-1])
    return None


def _round_down(text: str) -> float:
    """A printed number less half a unit of its last digit: CBC rounds its bound to a few
    digits, and a bound rounded up would no longer be proven."""
    mantissa = text.lower().split("e")[0]
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    exponent = int(text.lower().split("e")[1]) if "e" in text.lower() else 0
    return float(text) - 0.5 * 10.0 ** (exponent - decimals)


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence file descriptor 1: highspy prints a banner from C++ even with output off,
    which would corrupt the CLI's JSON output."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


class PropagationMILP(BaseSolver):
    """Exact MILP (GTSP path with cluster order variables), solved with PuLP.

    Parameters
    ----------
    backend : {"cbc", "highs"} or None
        MILP solver; None is CBC (bundled with PuLP); "highs" needs highspy.
    formulation : {"mtz", "flow", "layered"}
        How the order is modelled: step variables with lifted MTZ rows (default), one
        flow commodity per cluster, or position-indexed meetings with a time-expanded
        flow (see the module docstring).
    warm_start : bool
        Start from a short local-search run's solution (given to CBC and to HiGHS).
    warm_start_time_share : float
        Share of the time limit given to that local search.
    reduce_by_bound : bool
        Leave out meetings and arcs that no sequence as short as the warm start can use
        (:func:`reduce_by_bound`); the model keeps every better solution, so it stays exact.
    threads : int
        Solver threads.
    """

    name = "milp"
    tags = SolverTags(problems=frozenset({"propagation"}), exact=True, deterministic=True,
                      anytime=True, returns_bound=True, optional_dependencies=("pulp",), max_n=14)

    def __init__(self, backend: str | None = None, formulation: str = "mtz", warm_start: bool = True,
                 warm_start_time_share: float = 0.05, reduce_by_bound: bool = True,
                 threads: int = 1) -> None:
        self.backend = backend
        self.formulation = formulation
        self.reduce_by_bound = reduce_by_bound
        self.warm_start = warm_start
        self.warm_start_time_share = warm_start_time_share
        self.threads = threads

    def _solve(self, problem, *, time_limit_s, seed):
        backend = self.backend or default_backend()
        if backend not in BACKENDS:
            raise ValueError(f"milp: backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
        if self.formulation not in FORMULATIONS:
            raise ValueError(f"milp: formulation must be one of {', '.join(FORMULATIONS)}, "
                             f"got {self.formulation!r}")
        if backend == "highs" and not _highs_available():
            raise ValueError("milp: backend 'highs' needs the highspy package, which is not installed")
        deadline = Deadline(time_limit_s)
        arrays = MeetingArrays.from_problem(problem)
        start = greedy_sequence(arrays, breadth=8, reoptimise_informers=True)
        if self.warm_start:
            found = PropagationLocalSearch(stall_rounds=30).solve(
                problem, time_limit_s=max(1e-3, float(self.warm_start_time_share) * time_limit_s),
                seed=seed).solution
            assert found is not None
            start = Sequence(np.array(found.informees), np.array(found.informers),
                             sequence_cost(arrays, np.array(found.informers), np.array(found.informees)))
        stats: dict = {"backend": backend, "formulation": self.formulation}
        # Reducing and building must leave the backend time, and freeing a half-built
        # model of millions of arcs takes a good share of the time spent building it: set-up
        # that has not finished by half of what is left stops, so the call keeps its limit.
        build_deadline = Deadline(BUILD_TIME_SHARE * max(0.0, deadline.remaining()))
        try:
            reduction = reduce_by_bound(arrays, start.cost if self.reduce_by_bound else None,
                                        keep=start.to_solution(), deadline=build_deadline)
            stats.update({"meetings_kept": len(reduction.nodes),
                          "arcs_kept": len(reduction.arcs)})
            # Valid whatever happens next: a sequence shorter than the warm start lies in
            # the reduction, and no walk through the reduction is shorter than this.
            fallback_bound = min(start.cost,
                                 layer_bounds(arrays, reduction, build_deadline).walk_lower_bound)
        except TimeoutError as exc:
            # Out of time before a model exists: the warm start, with the bound that every
            # sequence must reach the farthest agent's nearest meeting point.
            stats["build_s"] = deadline.elapsed()
            return self._stopped_early(start, min(start.cost, _reach_bound(arrays)), stats,
                                       str(exc))
        try:
            if deadline.remaining() <= _MIN_BACKEND_S:
                raise TimeoutError("milp: the time limit ran out before the model was built")
            if self.formulation == "layered":
                model = _LayeredModel(arrays, reduction, start.cost if self.reduce_by_bound else None,
                                      keep=start.to_solution(), deadline=build_deadline)
            else:
                model = _Model(arrays, self.formulation, reduction)
        except TimeoutError as exc:
            stats["build_s"] = deadline.elapsed()
            return self._stopped_early(start, fallback_bound, stats, str(exc))
        stats.update({"variables": len(model.prob.variables()),
                      "constraints": model.prob.numConstraints(), "build_s": deadline.elapsed()})
        # PuLP writes the model to a file before CBC starts and reads the solution back after
        # it stops; that time is taken from the backend's share (measured: ~30 us a variable).
        limit = deadline.remaining() - 0.05 - 3e-5 * len(model.prob.variables())
        if limit <= _MIN_BACKEND_S:
            return self._stopped_early(start, fallback_bound, stats,
                                       "milp: the time limit ran out while building the model")
        bound: float | None = None
        finished = False
        stopped_on_limit = False  # the backend's search ended at its time limit
        if self.warm_start:
            model.warm_start(start.to_solution())
        if backend == "cbc":
            fd, log_path = tempfile.mkstemp(prefix="orderbench-cbc-", suffix=".log")
            os.close(fd)
            try:
                with warnings.catch_warnings():
                    # PuLP 3 flags its bundled CBC as deprecated for 4.0; it is what ships today.
                    warnings.simplefilter("ignore", DeprecationWarning)
                    solver = pulp.PULP_CBC_CMD(
                        msg=False, timeLimit=limit, threads=int(self.threads),
                        warmStart=bool(self.warm_start), logPath=log_path, gapRel=MIP_GAP_REL,
                        timeMode="elapsed",  # wall clock: a CPU-time limit overruns on a loaded machine
                        options=[f"randomSeed {int(seed) + 1}"])
                try:
                    model.prob.solve(solver)
                except pulp.PulpSolverError as exc:
                    # CBC given a MIP start and a sub-second limit sometimes exits without
                    # writing a solution file (seen at 0.2-0.6 s on n = 12); the warm start
                    # and the cheap bound are still a valid answer.
                    stats["runtime_s"] = deadline.elapsed()
                    return self._stopped_early(start, fallback_bound, stats,
                                               f"milp: CBC stopped without a solution ({exc}); "
                                               "the warm start is returned")
                with open(log_path, encoding="utf-8", errors="replace") as fh:
                    log_text = fh.read()
                bound = _cbc_bound(log_text)
                finished = "Result - Optimal solution found" in log_text
                stopped_on_limit = "Result - Stopped on time" in log_text
            finally:
                os.unlink(log_path)
        else:
            solver = _highs_with_start(bool(self.warm_start), msg=False, timeLimit=limit,
                                       threads=int(self.threads), gapRel=MIP_GAP_REL,
                                       random_seed=int(seed))
            with _quiet_stdout():
                model.prob.solve(solver)
            info = model.prob.solverModel.getInfo()
            bound = float(info.mip_dual_bound)
            if not math.isfinite(bound):  # HiGHS reports +-inf before it has a bound
                bound = None
        status_text = pulp.LpStatus[model.prob.status]
        solution = model.extract()
        stats["pulp_status"] = status_text
        stats["runtime_s"] = deadline.elapsed()
        # PuLP reports "Optimal" for a time-limited run with an incumbent too, so optimality
        # is judged by the gap between the incumbent and the backend's proven bound.
        # The length recomputed from the meetings: solution files print few digits.
        objective = (sequence_cost(arrays, np.array(solution.informers), np.array(solution.informees))
                     if solution is not None else None)
        if objective is not None and objective > start.cost:
            # The backend stopped with an incumbent worse than the warm start (HiGHS may
            # not keep a start it repaired): the warm start is the better answer.
            solution, objective = start.to_solution(), start.cost
        if finished and objective is not None:
            bound = objective  # a finished search proves its incumbent optimal
        if solution is None:
            # CBC reports "Infeasible" also when it stops at its time limit before finding an
            # integer solution: that is a stopped search, not a proof.
            if status_text == "Infeasible" and not stopped_on_limit:
                return SolverResult(Status.ERROR, message="milp: the model is infeasible on a "
                                    "feasible instance (a modelling bug)", stats=stats)
            stats["stopped_on_time_limit"] = stopped_on_limit
            return SolverResult(Status.FEASIBLE, start.to_solution(),
                                bound=fallback_bound if bound is None else max(bound, fallback_bound),
                                objective=start.cost, stats=stats,
                                message="milp found no solution in time; its warm-start solution is returned")
        if bound is not None and objective is not None:
            bound = min(max(bound, fallback_bound), objective)
        proven = (bound is not None and objective is not None
                  and objective - bound <= 1e-6 * max(1.0, abs(objective)))
        stats["gap"] = None if bound is None or objective is None else objective - bound
        status = Status.OPTIMAL if proven else Status.FEASIBLE
        return SolverResult(status, solution, bound=bound, objective=objective, stats=stats)

    @staticmethod
    def _stopped_early(start: Sequence, bound: float, stats: dict, message: str) -> SolverResult:
        """The warm start and the cheap bound, when no time is left for the backend."""
        proven = start.cost - bound <= 1e-6 * max(1.0, abs(start.cost))
        stats["gap"] = start.cost - bound
        return SolverResult(Status.OPTIMAL if proven else Status.FEASIBLE, start.to_solution(),
                            bound=bound, objective=start.cost, stats=stats, message=message)
