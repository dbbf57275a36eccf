"""The informer-chain relaxation: the chains of informers to a few agents, in time order.

Derivation
    In a solution every informee j has one informer, informed before it, so the meetings
    that inform j's ancestors form a *chain* of nodes ``(a_0 = 0, a_1), (a_1, a_2), ..,
    (a_{k-1}, a_k = j)`` (node ``(x, y)``: y is informed by x at ``u_xy``): each node's
    informer is the previous node's informee, and the nodes are met in this order.  The
    path passes through their points in that order, so by the triangle inequality (F3 of
    docs/propagation-solvers.md) its length up to the meeting of any node ``b`` of the
    chain is at least

        ``F(b)`` = the shortest chain from the origin to ``b``
                 = min over chains ``||u_(0,a_1)|| + sum ||u_(a_t, a_t+1) - u_(a_t-1, a_t)||``

    (one Dijkstra over the ``n^2`` nodes with ``n^3`` arcs ``(x, y) -> (y, z)``).  So
    ``cost >= max_j min_i F(i, j)``, the *single-chain bound*: it is the farthest-cluster
    bound with the informers' detours added.

    Several agents at once.  Take r agents ``t_1, .., t_r`` in the order in which a
    solution informs them, at the points ``p_1, .., p_r``.  The first is reached by its
    chain from the origin.  For ``s >= 2`` the chain of ``t_s`` has a first node ``b`` met
    after ``p_{s-1}`` (at least its last node, which is met at ``p_s``); from ``b`` on the
    chain is a chain from ``b`` to ``t_s``, and the path walks from ``p_{s-1}`` to ``u_b``
    and then along it.  So the path length at ``p_s`` is at least

        ``L_s = max(L_{s-1} + ||u_b - p_{s-1}||, F(b))`` plus the chain from ``b`` to ``t_s``,

    where every node of that chain is also visited no earlier than ``F`` of it allows (the
    ``max`` is taken at every node: the length at a node is at least its ``F``, and at
    least the length at the previous node plus the leg).  Minimising over the unknown
    order, points and chains gives a DP over the subsets M of the r agents: the labels
    ``L(M, t)`` over t's informing nodes (t in M informed last among M) come from one
    multi-source Dijkstra per subset ``M \\ {t}`` started at every node with the *jump*
    ``max(F(b), min over the end nodes a of L(a) + ||u_b - u_a||)``.  Its value
    ``min_t min L(M, t)`` is a lower bound on the cost for every set M (a solution fixes
    one order, and each step of the DP is a relaxation of what it walks).  The bound is
    the largest value over the sets evaluated.

    Blocking.  Between ``p_{s-1}`` and ``p_s`` the agents ``t_s, .., t_r`` are still
    uninformed (they are informed at ``p_s`` and later).  So no node of that part of
    ``t_s``'s chain has one of them as informer (``b``'s informer is on the chain before
    ``b``, hence informed by ``p_{s-1}``; every later node's informer is the previous
    node's informee), and the only one informed on it is ``t_s``, at its last node; before
    ``t_1`` none of M is informed.  The Dijkstra of subset S therefore never labels a node
    whose informer is in ``M \\ S`` and never extends a node that informs one.  Only the
    evaluated set's own agents may be blocked: any other agent may be informed before
    ``t_1`` and lie on its chain.  The labels then belong to one set M, so a set of r
    agents costs ``2^r`` Dijkstra runs of its own; unblocked labels (weaker, still valid)
    are shared between all sets, which is how the pairs are screened.

Choosing the agents
    The candidates are the K agents with the largest single-chain distance (far agents
    need long paths).  Unblocked, each single's Dijkstra gives every pair, so all pairs of
    the candidates cost K Dijkstras; the best pair is then evaluated blocked and grows
    greedily by the agent whose blocked set has the highest value, while the time allows
    (a set's value need not grow with the set: a new first agent can replace a chain from
    the origin by a jump, so the largest value seen is kept).  Each Dijkstra is
    ``O(n^3 log n)``; a set is not started when its runs, predicted from the last one,
    would not fit the time left.

Sparse jumps and the cap
    The jump uses the ``MAX_SOURCES`` end nodes with the smallest labels; any other one
    has a label at least the next smallest ``L'``, and distances are ``>= 0``, so
    ``min(jump over the kept ones, L')`` is a lower value for it.  Labels at or above the
    upper bound are dropped: they can only lead to values at or above it, and the solver
    caps the bound at its upper bound.  Every value is rounded down by a relative 1e-9
    (it is a sum of non-negative distances).

What it leaves out: the other n - 1 - r agents' meetings, and that the r chains are one
informing tree (they may use the same meeting twice).
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.propagation.common import MeetingArrays

#: Candidate agents (those with the largest single-chain distance) the sets are drawn from.
CANDIDATES = 12
#: End nodes whose labels start a jump exactly (the rest through the next label, above).
MAX_SOURCES = 64
#: Relative rounding-down of every value (a sum of non-negative float distances).
ROUND_DOWN = 1e-9
#: Seconds per arc of one Dijkstra run (n^3 arcs; measured 1.4e-8 at n = 500 and 1.6e-8
#: at n = 1000 on the development machine, rounded up).
DIJKSTRA_S_PER_ARC = 2e-8


@dataclass(frozen=True)
class ChainBound:
    """The informer-chain bound, the single-chain bound, the agents of the best set, and how
    many sets and Dijkstra runs were evaluated."""

    bound: float
    single_chain: float
    agents: tuple[int, ...]
    sets: int
    dijkstras: int


@numba.njit(cache=True)
def _chains_from(points, can_meet, start, floor, cap, blocked):  # pragma: no cover - compiled
    """Shortest chain labels from ``start``: ``dist[y, z] = min(start[y, z], max(dist[x, y] +
    ||u_yz - u_xy||, floor[y, z]))`` over the arcs ``(x, y) -> (y, z)``, ``z`` not 0 nor x;
    labels ``>= cap`` are dropped (infinite).  No node has a ``blocked`` informer, and a
    node that informs a ``blocked`` agent ends its chain (it is labelled, not extended)."""
    n = points.shape[0]
    dist = np.full((n, n), np.inf)
    done = np.zeros((n, n), dtype=np.bool_)
    heap = [(0.0, 0, 0)]
    heap.pop()
    for x in range(n):
        if blocked[x]:
            continue
        for y in range(1, n):
            value = max(start[x, y], floor[x, y])
            if x != y and can_meet[x, y] and value < cap:
                dist[x, y] = value
                heap.append((value, x, y))
    heapq.heapify(heap)
    while len(heap) > 0:
        d, x, y = heapq.heappop(heap)
        if done[x, y]:
            continue
        done[x, y] = True
        if blocked[y]:
            continue
        px = points[x, y, 0]
        py = points[x, y, 1]
        for z in range(1, n):
            if z == x or z == y or not can_meet[y, z] or done[y, z]:
                continue
            value = max(d + math.hypot(points[y, z, 0] - px, points[y, z, 1] - py), floor[y, z])
            if value < dist[y, z] and value < cap:
                dist[y, z] = value
                heapq.heappush(heap, (value, y, z))
    return dist


@numba.njit(cache=True)
def _jump(points, can_meet, source_xy, source_value, rest):  # pragma: no cover - compiled
    """``min(rest, min_s source_value[s] + ||u_xy - source_xy[s]||)`` at every node."""
    n = points.shape[0]
    out = np.full((n, n), rest)
    for x in range(n):
        for y in range(1, n):
            if x == y or not can_meet[x, y]:
                continue
            best = rest
            for s in range(source_value.shape[0]):
                value = source_value[s] + math.hypot(points[x, y, 0] - source_xy[s, 0],
                                                     points[x, y, 1] - source_xy[s, 1])
                if value < best:
                    best = value
            out[x, y] = best
    return out


def chain_distances(arrays: MeetingArrays, cap: float = math.inf,
                    blocked: NDArray[np.bool_] | None = None) -> NDArray[np.float64]:
    """``F[i, j]``: the shortest chain of informers from the origin to the node ``(i, j)``
    (infinite where ``(i, j)`` cannot meet, for ``j = 0``, or at or above ``cap``); with
    ``blocked``, only chains that inform no blocked agent before their last node."""
    n = arrays.n
    start = np.full((n, n), np.inf)
    norms = np.hypot(arrays.points[0, :, 0], arrays.points[0, :, 1])
    start[0, 1:] = np.where(arrays.can_meet[0, 1:], norms[1:], np.inf)
    free = np.zeros(n, dtype=np.bool_) if blocked is None else blocked
    return _chains_from(arrays.points, arrays.can_meet, start, np.zeros((n, n)), float(cap), free)


def predicted_dijkstra_s(n: int) -> float:
    """Predicted seconds of one Dijkstra run at n agents (what the first, uninterruptible
    one costs)."""
    return DIJKSTRA_S_PER_ARC * float(n) ** 3


def single_chain_bound(chains: NDArray[np.float64]) -> float:
    """``max_j min_i F[i, j]`` over the informees (0 for n = 1)."""
    if chains.shape[0] < 2:
        return 0.0
    reach = chains[:, 1:].min(axis=0)
    return float(reach.max()) * (1.0 - ROUND_DOWN)


class _SetLabels:
    """The DP of the module docstring over subsets of the candidate agents, memoised.

    Subsets are bit masks over ``agents``; ``_phase(S)`` is the Dijkstra started by the jump
    from every end node of the subset S (its labels kept at the candidates' nodes only).
    With ``within = M`` the labels are those of the set M: the agents of M not yet informed
    (in M but not in S, or all of M before the first) inform nobody, and informing one ends
    a chain.  Without it (``None``) nothing is blocked, which is weaker but lets every set
    share the subsets' labels.
    """

    def __init__(self, arrays: MeetingArrays, chains: NDArray[np.float64],
                 agents: NDArray[np.int64], cap: float, within: int | None,
                 clock: _PhaseClock) -> None:
        self.arrays = arrays
        self.chains = chains
        self.agents = agents
        self.cap = float(cap)
        self.clock = clock
        self._in_set = np.zeros(arrays.n, dtype=np.bool_)
        self.first = chains
        if within is not None:
            # The first agent of M to be informed: its chain informs no other agent of M.
            self._in_set[agents[_bits(within)]] = True
            self.first = clock.run(lambda: chain_distances(arrays, cap, self._in_set))
        self._phases: dict[int, NDArray[np.float64]] = {}

    def end_labels(self, mask: int, t: int) -> NDArray[np.float64]:
        """``L(mask, t)``: labels over the informers x of the node ``(x, agents[t])``."""
        if mask == 1 << t:
            return self.first[:, self.agents[t]]
        return self._phase(mask & ~(1 << t))[:, t]

    def value(self, mask: int) -> float:
        best = math.inf
        for t in _bits(mask):
            best = min(best, float(self.end_labels(mask, t).min()))
        return min(best, self.cap)

    def cost_of(self, mask: int) -> int:
        """Dijkstra runs still needed for ``value(mask)``."""
        todo: set[int] = set()
        stack = [mask & ~(1 << t) for t in _bits(mask) if mask != 1 << t]
        while stack:
            s = stack.pop()
            if s in self._phases or s in todo:
                continue
            todo.add(s)
            stack.extend(s & ~(1 << t) for t in _bits(s) if s != 1 << t)
        return len(todo)

    def _phase(self, mask: int) -> NDArray[np.float64]:
        if mask in self._phases:
            return self._phases[mask]
        points = self.arrays.points
        xy_parts, value_parts = [], []
        for s in _bits(mask):
            labels = self.end_labels(mask, s)
            keep = np.isfinite(labels)
            xy_parts.append(points[keep, self.agents[s]])
            value_parts.append(labels[keep])
        source_xy = np.concatenate(xy_parts) if xy_parts else np.zeros((0, 2))
        source_value = np.concatenate(value_parts) if value_parts else np.zeros(0)
        rest = math.inf
        if source_value.size > MAX_SOURCES:
            order = np.argsort(source_value, kind="stable")
            rest = float(source_value[order[MAX_SOURCES]])
            order = order[:MAX_SOURCES]
            source_xy, source_value = source_xy[order], source_value[order]
        # Between the last agent of S and the next of M, the agents of M outside S are
        # uninformed: they inform nobody, and informing one ends the chain.
        blocked = self._in_set.copy()
        blocked[self.agents[_bits(mask)]] = False

        def run() -> NDArray[np.float64]:
            jump = _jump(points, self.arrays.can_meet, np.ascontiguousarray(source_xy),
                         np.ascontiguousarray(source_value), rest)
            return _chains_from(points, self.arrays.can_meet, jump, self.chains, self.cap,
                                blocked)
        labels = self.clock.run(run)
        kept = np.ascontiguousarray(labels[:, self.agents])
        self._phases[mask] = kept
        return kept


class _PhaseClock:
    """Counts the Dijkstra runs and keeps the last one's time (to predict the next)."""

    def __init__(self) -> None:
        self.runs = 0
        self.last_s = 0.0

    def run(self, work):
        started = time.perf_counter()
        out = work()
        self.last_s = time.perf_counter() - started
        self.runs += 1
        return out


def _bits(mask: int) -> list[int]:
    return [t for t in range(mask.bit_length()) if mask >> t & 1]


def chain_bound(arrays: MeetingArrays, *, upper_bound: float = math.inf,
                deadline_s: float = math.inf, candidates: int = CANDIDATES,
                max_agents: int | None = None) -> ChainBound:
    """The informer-chain bound (module docstring), within ``deadline_s`` (perf_counter).

    Parameters
    ----------
    upper_bound : float
        Cost of a known solution: labels at or above it are dropped (the bound is then at
        most this value, which is what a caller capping at it reports anyway).
    candidates : int
        Agents with the largest single-chain distance the sets are drawn from.
    max_agents : int, optional
        Largest set evaluated (default: every candidate).
    """
    n = arrays.n
    if n < 2:
        return ChainBound(0.0, 0.0, (), 0, 0)
    chains = chain_distances(arrays, cap=upper_bound)
    single = single_chain_bound(chains)
    reach = chains[:, 1:].min(axis=0)
    k = max(1, min(int(candidates), n - 1))
    agents = np.ascontiguousarray(np.argsort(-reach, kind="stable")[:k] + 1, dtype=np.int64)
    limit = k if max_agents is None else max(1, min(int(max_agents), k))
    clock = _PhaseClock()
    shared = _SetLabels(arrays, chains, agents, upper_bound, None, clock)
    best_value, best_mask, sets = single, 1, 0

    def fits(dp: _SetLabels, mask: int, extra: int = 0) -> bool:
        # Predicted from the last Dijkstra; a set that would overrun is not started.
        left = deadline_s - time.perf_counter()
        return left > 0 and (dp.cost_of(mask) + extra) * clock.last_s * 1.5 < left

    def consider(dp: _SetLabels, mask: int) -> float:
        nonlocal best_value, best_mask, sets
        value = dp.value(mask) * (1.0 - ROUND_DOWN)
        sets += 1
        if value > best_value:
            best_value, best_mask = value, mask
        return value

    def in_order(mask: int) -> float:
        """The value of the set with its agents blocked until informed, or -inf if it
        would not fit the time left."""
        if not fits(shared, mask, extra=2 ** bin(mask).count("1")):
            return -math.inf
        return consider(_SetLabels(arrays, chains, agents, upper_bound, mask, clock), mask)

    if limit >= 2:
        # Every pair, unblocked: one Dijkstra per single gives the labels of all its pairs;
        # the best pair is then evaluated blocked and grown greedily, each set anew.
        pair_best, pair_mask = -math.inf, 0
        for a in range(k):
            for b in range(a + 1, k):
                mask = 1 << a | 1 << b
                if not fits(shared, mask):
                    break
                value = consider(shared, mask)
                if value > pair_best:
                    pair_best, pair_mask = value, mask
        grown = pair_mask
        if grown:
            in_order(grown)
        while grown and bin(grown).count("1") < limit:
            step_best, step_mask = -math.inf, 0
            for t in range(k):
                if grown >> t & 1:
                    continue
                value = in_order(grown | 1 << t)
                if value == -math.inf:
                    break
                if value > step_best:
                    step_best, step_mask = value, grown | 1 << t
            if not step_mask:
                break
            grown = step_mask
    chosen = tuple(int(agents[t]) for t in _bits(best_mask))
    return ChainBound(max(0.0, min(best_value, upper_bound)), single, chosen, sets,
                      clock.runs)
