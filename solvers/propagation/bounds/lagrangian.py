"""Lagrangian relaxation of the step-indexed (layered) model: a q-path bound.

The exact DP's state (informed set S, current meeting) is relaxed to (step k = |S| - 1,
current meeting, informee met one step before): the walk must make exactly n - 1 steps,
start with a meeting of agent 0, never visit the same cluster twice in a row nor in two
steps (cluster 2-cycles are forbidden, as in the q-routes of Christofides, Mingozzi and
Toth), but may otherwise visit a cluster several times or not at all.  The constraint
"every cluster exactly once" is moved into the objective with one multiplier per agent:

    L(lambda) = min over relaxed walks W of  sum_legs ||.|| - sum_k lambda_{j_k}  +  sum_j lambda_j.

Validity: every solution is a relaxed walk (it visits each cluster once, so it has no
repeated cluster at all) and for it the two lambda sums cancel, so L(lambda) <= its cost
for *any* lambda; the maximum over lambda is approached by subgradient steps
(``g_j = 1 - visits_j``, Polyak step towards the local-search cost).

Sparse arcs without losing validity
    At n = 500 there are 250,000 nodes; the walk only uses, for each node q, the K
    nearest admissible predecessors exactly (:func:`~.candidates.in_neighbours`).  Every
    other predecessor p is at least ``floor[q]`` away, so the arc ``p -> q`` is replaced
    by a *jump* from the best label of any node at cost ``floor[q]``: a cheaper arc into
    a superset of walks, hence still a lower bound.  Jump labels carry no "previous
    cluster" (they stand for many predecessors), so they never block a step.

Memory
    The subgradient needs the visits of the minimising walk.  Instead of an
    ``(n - 1) x m`` back-pointer table (1 GB at n = 500) the forward pass stores its
    labels every B ~ sqrt(n) steps and the walk is rebuilt block by block.

The relaxation ignores who informs whom beyond the first step; the benchmark shows that
this is what keeps it far from the optimum (see ``docs/propagation-solvers.md``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np

from orderbench.solvers.propagation.bounds.candidates import NO_ARC, CandidateNodes, InNeighbours
from orderbench.solvers.propagation.bounds.subgradient import StepRule, ascend

#: Subgradient step scale at the start, its halving after this many rounds without a new
#: best, and the scale below which the ascent stops.
THETA_START = 2.0
THETA_PATIENCE = 8
THETA_MIN = 1e-4
STEP_RULE = StepRule(THETA_START, THETA_PATIENCE, THETA_MIN, min_gap_share=1e-9)


@numba.njit(cache=True)
def _init(informer, informee, xy, node_cost, v1, c1, v2, c2):  # pragma: no cover - numba
    m = informer.shape[0]
    for q in range(m):
        v1[q] = NO_ARC
        v2[q] = NO_ARC
        c1[q] = -2
        c2[q] = -2
        if informer[q] == 0:
            v1[q] = math.hypot(xy[q, 0], xy[q, 1]) + node_cost[q]
            c1[q] = -1


@numba.njit(cache=True)
def _step(informee, nb, nd, floor, node_cost, v1, c1, v2, c2, w1, d1, w2, d2, p1,
          p2):  # pragma: no cover - numba
    """One step of the two-label DP from (v1, c1, v2, c2) into (w1, d1, w2, d2).

    Label 1 of a node is its best value, label 2 the best among values whose previous
    cluster differs from label 1's (-1: a jump, no previous cluster).  ``p1``/``p2`` get
    the back pointers ``2 * node + label``.
    """
    m = informee.shape[0]
    k = nb.shape[1]
    gmin = NO_ARC
    garg = 0
    for p in range(m):
        if v1[p] < gmin:
            gmin = v1[p]
            garg = p
    for q in range(m):
        cq = informee[q]
        b1 = gmin + floor[q]
        e1 = -1
        a1 = 2 * garg
        b2 = NO_ARC
        e2 = -2
        a2 = -1
        for t in range(k):
            p = nb[q, t]
            if p < 0:
                break
            if c1[p] != cq:
                val = v1[p]
                arg = 2 * p
            else:
                val = v2[p]
                arg = 2 * p + 1
            if val >= NO_ARC:
                continue
            val += nd[q, t]
            cp = informee[p]
            if val < b1:
                if cp != e1:
                    b2, e2, a2 = b1, e1, a1
                b1, e1, a1 = val, cp, arg
            elif val < b2 and cp != e1:
                b2, e2, a2 = val, cp, arg
        w1[q] = b1 + node_cost[q]
        d1[q] = e1
        w2[q] = b2 + node_cost[q] if b2 < NO_ARC else NO_ARC
        d2[q] = e2
        p1[q] = a1
        p2[q] = a2


@numba.njit(cache=True)
def walk_bound(informer, informee, xy, nb, nd, floor, node_cost, steps, block):  # pragma: no cover
    """Value of the cheapest relaxed walk of ``steps`` steps and its visits per node."""
    m = informer.shape[0]
    nblocks = (steps - 1) // block + 1
    ck1 = np.empty((nblocks, m))
    ckc1 = np.empty((nblocks, m), dtype=np.int64)
    ck2 = np.empty((nblocks, m))
    ckc2 = np.empty((nblocks, m), dtype=np.int64)
    v1 = np.empty(m)
    c1 = np.empty(m, dtype=np.int64)
    v2 = np.empty(m)
    c2 = np.empty(m, dtype=np.int64)
    w1 = np.empty(m)
    d1 = np.empty(m, dtype=np.int64)
    w2 = np.empty(m)
    d2 = np.empty(m, dtype=np.int64)
    p1 = np.empty((block, m), dtype=np.int64)
    p2 = np.empty((block, m), dtype=np.int64)
    _init(informer, informee, xy, node_cost, v1, c1, v2, c2)
    for s in range(steps):
        if s % block == 0:
            b = s // block
            ck1[b] = v1
            ckc1[b] = c1
            ck2[b] = v2
            ckc2[b] = c2
        if s + 1 < steps:
            _step(informee, nb, nd, floor, node_cost, v1, c1, v2, c2, w1, d1, w2, d2,
                  p1[0], p2[0])
            v1, w1 = w1, v1
            c1, d1 = d1, c1
            v2, w2 = w2, v2
            c2, d2 = d2, c2
    best = NO_ARC
    label = -1
    for q in range(m):
        if v1[q] < best:
            best = v1[q]
            label = 2 * q
    visits = np.zeros(m)
    if label < 0:
        return best, visits
    # Rebuild the walk backwards, one block at a time, from the stored labels.
    last = steps - 1
    for b in range(nblocks - 1, -1, -1):
        first = b * block
        v1[:] = ck1[b]
        c1[:] = ckc1[b]
        v2[:] = ck2[b]
        c2[:] = ckc2[b]
        for s in range(first + 1, last + 1):
            _step(informee, nb, nd, floor, node_cost, v1, c1, v2, c2, w1, d1, w2, d2,
                  p1[s - first - 1], p2[s - first - 1])
            v1, w1 = w1, v1
            c1, d1 = d1, c1
            v2, w2 = w2, v2
            c2, d2 = d2, c2
        for s in range(last, first, -1):
            q = label // 2
            visits[q] += 1.0
            if label % 2 == 0:
                label = p1[s - first - 1, q]
            else:
                label = p2[s - first - 1, q]
        last = first
    visits[label // 2] += 1.0
    return best, visits


@dataclass(frozen=True)
class LagrangianOutcome:
    """Best Lagrangian bound found and how the ascent went."""

    bound: float
    iterations: int
    runtime_s: float


def block_size(steps: int) -> int:
    """Checkpoint spacing: about sqrt(steps), which balances stored labels and pointers."""
    return max(1, int(math.ceil(math.sqrt(max(steps, 1)))))


def lagrangian_bound(cand: CandidateNodes, neighbours: InNeighbours, *, upper_bound: float,
                     max_iterations: int, deadline_s: float) -> LagrangianOutcome:
    """Maximise L(lambda) by subgradient steps until ``max_iterations``, the step scale
    falls below :data:`THETA_MIN` or another iteration, as long as the last one, would end
    after ``deadline_s`` (``time.perf_counter()`` time).

    Each L(lambda) is rounded down by a relative 1e-9 of the magnitudes summed, so that
    float rounding in the DP never lifts it above a true cost.
    """
    start = time.perf_counter()
    steps = cand.n - 1
    block = block_size(steps)

    def walk(node_cost: np.ndarray) -> tuple[float, np.ndarray] | None:
        value, visits = walk_bound(cand.informer, cand.informee, cand.xy, neighbours.nodes,
                                   neighbours.dist, neighbours.floor, node_cost, steps, block)
        return None if value >= NO_ARC else (float(value), visits)

    out = ascend(walk, cand.informee, cand.n, upper_bound=upper_bound,
                 max_iterations=max_iterations, deadline_s=deadline_s, rule=STEP_RULE)
    return LagrangianOutcome(out.bound, out.iterations, time.perf_counter() - start)
