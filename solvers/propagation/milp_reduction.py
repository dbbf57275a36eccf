"""Reduction of problem B's MILP by an upper bound, and walk bounds on what remains.

Before a model is built, meetings and arcs that no sequence as short as the warm start can
use are left out (:func:`reduce_by_bound`: every other cluster is visited before the
meeting, via some point, or after it, from it; the informer's cluster always before).  The
reduced model still holds every solution at least as good as the warm start, so every
formulation built on it stays exact; at n = 10 it keeps about 30-50 % of the arcs and lifts
the bound CBC reaches in 60 s from about half of the optimum to about 75-90 %.

:func:`layer_bounds` computes shortest prefix and suffix walks of the time-expanded network
of the reduction.  They prune the steps and arcs of the position-indexed formulation
(:mod:`.milp_layered`), and their shortest full walk is a lower bound on every sequence of
the reduction, which the solver reports when the backend gets no time.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from orderbench.solution import Solution
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.propagation.common import MeetingArrays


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
        ``deadline`` expired before the arcs were built.
    """
    n = arrays.n
    nodes = [(int(i), int(j)) for j in range(1, n) for i in range(n) if arrays.can_meet[i, j]]
    # b = (l, k) may follow a = (i, j) unless it informs a's cluster or a's informer.
    arcs: set[tuple[tuple[int, int], tuple[int, int]]] = set()
    for a in nodes:
        # The arc set grows as n^4 (minutes at n = 60): stop when the set-up time is up.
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


def reach_bound(arrays: MeetingArrays) -> float:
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
