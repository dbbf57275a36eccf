"""``exact-bounded``: the exact DP stored sparsely, keeping only states that can still win.

What it solves
    The same recursion as :mod:`.exact_dp` (docs/spec.md §3): a state is ``(S, p)``, S the
    informed set (always holding agent 0) and ``p = {i, j}`` the pair met last (both in S).
    ``V(S + k, {l, k}) = min over states (S, p) of V(S, p) + ||u_lk - u_p||`` for every
    ``k`` not in S and informer ``l`` in S that can meet k; the start is
    ``V({0, k}, {0, k}) = ||u_0k||``.  The state keeps the *unordered* pair: the future of
    a path depends only on the input's position ``u_p`` (``u_ij = u_ji``) and on S, not on
    which of i and j informed the other, so merging ``(i, j)`` and ``(j, i)`` is exact and
    halves the states.

Why sparse
    ``exact-dp`` keeps a dense table of ``2^(n-1) n^2`` values (refused past n = 20 at
    4 GiB).  Here a layer (all sets of one size) holds only its *live* states: those with
    ``V + h <= UB``, where UB is the cost of the best known solution (or a threshold
    below it, see the threshold schedule) and ``h`` an admissible completion bound.  A
    state with ``V + h > UB`` lies on no path cheaper than UB, so dropping it keeps every
    path that could improve on UB; every other state is reached from the live states of
    the previous layer (the prefix of a path cheaper than UB is itself live, because
    ``h`` never overestimates).  So the DP is exact: it returns
    an optimum, or proves UB optimal when no complete state survives.

The completion bound (admissible; :mod:`.exact_bounded_tables`)
    ``h(S, p)`` is the largest of: the pair term (the shortest path from ``u_p`` through
    the clusters ``C_k = {u_lk}`` of two uninformed agents, in either order; it dominates
    the one-cluster bound of ``exact-dp``), the triple term (the same through three
    uninformed clusters, ``triples``: uniform n = 30 seed 1 below the threshold 1.45 keeps
    1.06M live states with it and 4.48M without, 16 x 2 groups), the group terms ``W_q(R_q(S), p)`` (the
    informees split into r k-means groups, one table per split q; R_q the groups none of
    whose agents is informed; the cheapest path entering them one by one, each first
    entry's informer in a group entered before or outside R: precedence kept between
    groups), and optionally the free group term (one meeting into every group that still
    has an uninformed agent, no precedence).  Each keeps only some meetings of any
    completion (triangle inequality), so each, and their maximum, is admissible; the
    tables module derives them.  r is the largest whose tables are predicted to be built
    in ``group_time_share`` (0.2) of the limit, at most ``max_groups`` (18), with
    ``splits`` (2) splits.  Two splits matter more than one more group: uniform n = 26
    seed 0 below the threshold 1.1 keeps 527k, 116k and 383k live states with one
    14-group split of k-means seeds 0, 1, 2, 92k with two and 79k with three; 72k with
    one 16-group split and 9.5k with two; at n = 30 (threshold 1.1) 2.8M with one
    16-group split and 75k with two.  Which k-means start a split comes from matters
    as much, so after the beams up to ``split_candidates`` (8) starts of the same size
    are built while a tenth of the limit allows, and the ``splits`` whose probe sweeps
    keep the fewest states are kept (:mod:`.exact_bounded_splits`; uniform n = 28 seed 1,
    threshold 1.33, 16 groups: 335k live states with starts 0 and 1, 16k with the chosen
    two of eight).

Pull sweep and early stop
    Layer c + 1 is built from layer c: every candidate set T (a live set plus one agent)
    gathers, for each last informee k, the live states of ``T - k`` (found by binary
    search in the sorted masks) and relaxes every informer l against them.  The states of
    a set are stored by increasing value, so the scan over them stops at the first state
    whose value alone reaches the best found (distances are >= 0): the DP stays exact.

Dominance
    Of two states ``(S, p)`` and ``(S, p')`` of one set, the first dominates the second
    when ``V(S, p) + ||u_p - u_p'|| <= V(S, p')``: any continuation of p' (its next leg
    goes from ``u_p'`` to some q) can follow p instead, at a cost of at most
    ``||u_p - u_p'|| + ||u_p' - q||`` (triangle inequality), with the same S.  Dropping a
    dominated state keeps an optimal path among the live states (replace its prefix by
    the dominating one's; repeat at later layers), so the DP and its layer bounds stay
    exact.  In measurements it removes about 3 to 6 % of the live states.

Upper bounds: local search, gtsp, widening beams
    The incumbent starts as the better of a short local search and (from n = 20)
    ``gtsp`` for ``gtsp_time_share`` (0.05) of the limit.  Restricted sweeps follow: the
    same sweep keeping only the ``beam_width`` states of smallest ``V + h`` per layer (a
    heuristic: a beam path is a valid sequence, its value proves nothing), 4 times wider
    each time while the next is predicted to end within ``beam_time_share`` of the limit.
    A beam sweep that never had to drop a state *was* the exact sweep, and its answer is
    proven.

Threshold schedule (exact sweeps below the incumbent)
    A sweep keeps the states with ``V + h <= t`` for a threshold t that need not be a
    solution's cost.  It finds every path of cost <= t (a path's prefixes all have
    ``V + h`` at most its cost; dominance replaces a prefix by one at most as long), so if
    its last layer has a state, the cheapest is the optimum.  If none survives, every path
    has a first state that was pruned, generated from live states and so with the
    DP's value at most the prefix's length: the path costs at least that state's
    ``V + h``, and the least ``V + h`` over the pruned states is a lower bound above t.
    The solver starts at the root bound (the least ``V + h`` of the first layer) and
    raises t after each such "exhausted" sweep (:func:`next_threshold`: a quarter of the
    gap to the incumbent, then the threshold whose sweep is predicted, from the fitted
    exponential growth of live states with t, to hold 4 times the last one's states),
    and ends with a sweep at the incumbent's cost at the latest, which always finds a
    path.  Whatever the schedule, the answer is exact; the schedule only decides how much
    work is repeated.  It pays twice: when the incumbent is well above the optimum the
    last sweep is at a t near the optimum instead (live states grow about 3-fold per
    0.05 of t at uniform n = 30), and when the limit stops the solver the last exhausted
    sweep's bound is close to the optimum where a single sweep at the incumbent proves
    only its last finished layer's bound (uniform n = 30: 0.909 against 1.2015 after
    610 s before this schedule).  When the incumbent already is the optimum the earlier
    sweeps are the price: about a third of the last.

Bounds on a time-out or memory stop
    Every path crosses each layer in a live state or was pruned at an earlier one, so the
    least of the last finished layer's ``V + h`` and of the pruned states' so far is a
    lower bound; it is reported after each layer (docs/spec.md §10), never below the last
    exhausted sweep's bound, and returned with the incumbent when the time limit or
    ``max_memory_gib`` stops the sweep.  Every layer is kept (the backtrack needs them),
    so memory is the sum of the live states (12 bytes each) and the tables.

Anytime (docs/spec.md §10)
    Incumbents: the local-search solution, gtsp's and each better beam path if better,
    the DP optimum (last).  Bounds: the root bound, each exact layer's bound as it
    improves, each exhausted sweep's, and the optimum when proven.
"""

from __future__ import annotations

import logging
import math
import resource
import time
from dataclasses import dataclass, field

import numba
import numpy as np
from numpy.typing import NDArray

from orderbench.progress import Progress
from orderbench.solution import Solution, SolverResult, Status
from orderbench.solver_api import BaseSolver, SolverTags, warm_up_once
from orderbench.solvers.kit import options
from orderbench.solvers.kit.deadline import Deadline
from orderbench.solvers.kit.warm_up import warm_up_by_solving
from orderbench.solvers.propagation.common import MeetingArrays, sequence_cost
from orderbench.solvers.propagation.exact_bounded_splits import choose_splits
from orderbench.solvers.propagation.exact_bounded_tables import Tables, completion
from orderbench.solvers.propagation.exact_dp import PRUNE_TOL_REL
from orderbench.solvers.propagation.local_search import PropagationLocalSearch

log = logging.getLogger(__name__)

#: Bytes one live state costs (point code int32 + value float64), plus its set's share.
STATE_BYTES = 12
#: Candidate target sets handled per numba call (keeps deadline checks frequent).
TARGETS_PER_CHUNK = 4096
#: Largest group completion tables (both together; ``2^r n(n-1)/2`` float32 values each).
MAX_GROUP_TABLE_BYTES = 2**30


@numba.njit(cache=True)
def _first_layer(points, can_meet, H, P, col, W, gm, F, fm, ub, T3, tri, FV,
                 FK):  # pragma: no cover - numba
    """Live states ``({0, k}, {0, k})``: masks, offsets, point codes, values, the minimum
    of V + h over them and over the pruned ones."""
    n = can_meet.shape[0]
    masks = np.empty(n, dtype=np.int64)
    pts = np.empty(n, dtype=np.int32)
    vals = np.empty(n)
    c = 0
    fmin = np.inf
    pruned_fmin = np.inf
    for k in range(1, n):
        if not can_meet[0, k]:
            continue
        v = math.hypot(points[0, k, 0], points[0, k, 1])
        mask = np.int64(1) << (k - 1)
        h = completion(H, P, k, mask, n, ub - v, col, W, gm, F, fm, T3, tri, FV, FK) if n > 2 else 0.0
        if v + h <= ub:
            masks[c] = mask
            pts[c] = k  # code 0 * n + k
            vals[c] = v
            fmin = min(fmin, v + h)
            c += 1
        else:
            pruned_fmin = min(pruned_fmin, v + h)
    offsets = np.arange(c + 1).astype(np.int64)
    return masks[:c].copy(), offsets, pts[:c].copy(), vals[:c].copy(), fmin, pruned_fmin


@numba.njit(cache=True)
def _candidate_targets(masks, n):  # pragma: no cover - numba
    """Every live set plus one agent not in it, sorted and unique."""
    out = np.empty(masks.shape[0] * (n - 1), dtype=np.int64)
    c = 0
    for t in range(masks.shape[0]):
        S = masks[t]
        for k in range(1, n):
            bit = np.int64(1) << (k - 1)
            if not S & bit:
                out[c] = S | bit
                c += 1
    out = np.sort(out[:c])
    if c == 0:
        return out
    keep = np.ones(c, dtype=np.bool_)
    for t in range(1, c):
        if out[t] == out[t - 1]:
            keep[t] = False
    return out[keep]


@numba.njit(cache=True)
def _extend(can_meet, D, H, P, col, W, gm, F, fm, ub, masks, offsets, pts, vals,
            targets, T3, tri, FV, FK):  # pragma: no cover
    """Live states of the sets ``targets`` (one layer up): pull from the live states of
    ``T - k`` for each last informee k.  Returns (masks, offsets, point codes, values,
    V + h of each state, minimum of V + h, states pruned, states dominated, minimum of
    V + h over the pruned states); the states of each set sorted by value."""
    n = can_meet.shape[0]
    per_set = n * (n - 1) // 2
    out_masks = np.empty(targets.shape[0], dtype=np.int64)
    out_off = np.zeros(targets.shape[0] + 1, dtype=np.int64)
    out_pts = np.empty(targets.shape[0] * per_set, dtype=np.int32)
    out_vals = np.empty(targets.shape[0] * per_set)
    out_f = np.empty(targets.shape[0] * per_set)
    best = np.full(n * n, np.inf)
    touched = np.empty(n * n, dtype=np.int64)
    members = np.empty(n, dtype=np.int64)
    tmp_v = np.empty(per_set)
    tmp_p = np.empty(per_set, dtype=np.int32)
    tmp_f = np.empty(per_set)
    ns = 0
    nstates = 0
    fmin = np.inf
    pruned = 0
    pruned_fmin = np.inf
    dominance = 0
    for t in range(targets.shape[0]):
        T = targets[t]
        c = 0
        for a in range(1, n):
            if (T >> (a - 1)) & 1:
                members[c] = a
                c += 1
        nt = 0
        for kk in range(c):
            k = members[kk]
            Pm = T & ~(np.int64(1) << (k - 1))
            idx = np.searchsorted(masks, Pm)
            if idx >= masks.shape[0] or masks[idx] != Pm:
                continue
            lo = offsets[idx]
            hi = offsets[idx + 1]
            for ll in range(c + 1):
                l = 0 if ll == c else members[ll]
                if l == k or not can_meet[l, k]:
                    continue
                b = l * n + k if l < k else k * n + l
                leg = l * n + k  # D is symmetric in ordered codes; any orientation works
                cur = best[b]
                if cur == np.inf:
                    touched[nt] = b
                    nt += 1
                for q in range(lo, hi):
                    v = vals[q]
                    if v >= cur:
                        break
                    d = v + D[pts[q], leg]
                    if d < cur:
                        cur = d
                best[b] = cur
        m = 0
        for x in range(nt):
            b = touched[x]
            v = best[b]
            best[b] = np.inf
            if v == np.inf:
                continue
            h = (completion(H, P, b, T, n, ub - v, col, W, gm, F, fm, T3, tri, FV, FK)
                 if c < n - 1 else 0.0)
            if v + h > ub:
                pruned += 1
                pruned_fmin = min(pruned_fmin, v + h)
                continue
            fmin = min(fmin, v + h)
            tmp_v[m] = v
            tmp_p[m] = b
            tmp_f[m] = v + h
            m += 1
        if m == 0:
            continue
        order = np.argsort(tmp_v[:m])
        out_masks[ns] = T
        kept = 0
        for x in range(m):
            o = order[x]
            px = tmp_p[o]
            vx = tmp_v[o]
            # Dominance: a cheaper state of the same set whose point is within the value
            # difference of this one can follow any continuation of it at no more cost.
            dominated = False
            for y in range(nstates, nstates + kept):
                if out_vals[y] + D[out_pts[y], px] <= vx:
                    dominated = True
                    break
            if dominated:
                dominance += 1
                continue
            out_pts[nstates + kept] = px
            out_vals[nstates + kept] = vx
            out_f[nstates + kept] = tmp_f[o]
            kept += 1
        nstates += kept
        ns += 1
        out_off[ns] = nstates
    return (out_masks[:ns].copy(), out_off[:ns + 1].copy(), out_pts[:nstates].copy(),
            out_vals[:nstates].copy(), out_f[:nstates].copy(), fmin, pruned, dominance,
            pruned_fmin)


@dataclass
class Layer:
    """The live states of all sets of one size: ``masks`` sorted; the states of set t are
    ``pts[offsets[t]:offsets[t+1]]`` (unordered point codes ``min*n + max``) with
    ``vals`` (path lengths) increasing."""

    masks: NDArray[np.int64]
    offsets: NDArray[np.int64]
    pts: NDArray[np.int32]
    vals: NDArray[np.float64]

    @property
    def states(self) -> int:
        return int(self.pts.shape[0])

    @property
    def nbytes(self) -> int:
        return int(self.masks.nbytes + self.offsets.nbytes + self.pts.nbytes + self.vals.nbytes)


def _concat(parts: list[tuple]) -> Layer:
    masks = np.concatenate([p[0] for p in parts]) if parts else np.empty(0, np.int64)
    pts = np.concatenate([p[2] for p in parts]) if parts else np.empty(0, np.int32)
    vals = np.concatenate([p[3] for p in parts]) if parts else np.empty(0)
    offs = [np.zeros(1, np.int64)]
    base = 0
    for p in parts:
        offs.append(p[1][1:] + base)
        base += int(p[1][-1])
    return Layer(masks, np.concatenate(offs), pts, vals)


def _backtrack(layers: list[Layer], D: NDArray[np.float64], can_meet: NDArray[np.bool_],
               n: int) -> list[tuple[int, int]]:
    """Meetings of a cheapest full state: each step finds a predecessor state whose value
    plus the leg equals the stored value (the minimum the sweep took), then the informer
    of the leg: of the pair {l, k} reached from ``T - k``, k is the new agent."""
    last = layers[-1]
    q = int(np.argmin(last.vals))
    T = int(last.masks[np.searchsorted(last.offsets, q, side="right") - 1])
    b, v = int(last.pts[q]), float(last.vals[q])
    meetings: list[tuple[int, int]] = []
    for c in range(len(layers) - 1, 0, -1):
        prev = layers[c - 1]
        lo_pair, hi_pair = divmod(b, n)
        found = None
        for k, l in ((lo_pair, hi_pair), (hi_pair, lo_pair)):
            if k == 0 or not (T >> (k - 1)) & 1 or not can_meet[l, k]:
                continue
            P = T & ~(1 << (k - 1))
            if l != 0 and not (P >> (l - 1)) & 1:
                continue
            idx = int(np.searchsorted(prev.masks, P))
            if idx >= prev.masks.shape[0] or int(prev.masks[idx]) != P:
                continue
            lo, hi = int(prev.offsets[idx]), int(prev.offsets[idx + 1])
            cand = prev.vals[lo:hi] + D[prev.pts[lo:hi], l * n + k]
            r = int(np.argmin(cand))
            if found is None or cand[r] < found[0]:
                found = (float(cand[r]), l, k, P, int(prev.pts[lo + r]), float(prev.vals[lo + r]))
        assert found is not None, "backtrack lost the path"
        _, l, k, T, b, v = found
        meetings.append((l, k))
    meetings.append((0, b % n if b // n == 0 else b // n))
    return meetings[::-1]


def _keep_best(layer: Layer, f: NDArray[np.float64], width: int) -> Layer:
    """The ``width`` states of smallest ``V + h`` (ties at the threshold kept), in the same
    per-set order; sets left without states are dropped."""
    if layer.states <= width:
        return layer
    threshold = np.partition(f, width - 1)[width - 1]
    keep = f <= threshold
    counts = np.add.reduceat(keep.astype(np.int64), layer.offsets[:-1])
    alive = counts > 0
    offsets = np.concatenate([np.zeros(1, np.int64), np.cumsum(counts[alive])])
    return Layer(layer.masks[alive], offsets, layer.pts[keep], layer.vals[keep])


@dataclass
class SweepResult:
    """Outcome of one sweep with threshold t: ``status`` is "optimal" (``meetings`` is a
    cheapest path, of cost ``best``: the optimum), "exhausted" (no path of cost <= t
    exists; ``bound`` is the smallest ``V + h`` of the pruned states, a proven lower bound
    above t), "beam" (a restricted sweep: ``meetings`` is a path of cost ``best`` if it
    found one), "time" or "memory" (stopped; ``bound`` is what the finished layers prove)."""

    status: str
    bound: float
    best: float = math.inf
    meetings: list[tuple[int, int]] | None = None
    states_live: int = 0
    states_pruned: int = 0
    states_dominated: int = 0
    layers_done: int = 0
    peak_layer_states: int = 0
    held_bytes: int = 0
    #: Whether a restricted sweep dropped states (if not, it was the exact sweep).
    truncated: bool = False
    #: Live states of each finished layer (1, 2, ...): where the sweep spends its states.
    layer_states: list[int] = field(default_factory=list)


def sparse_dp(arrays: MeetingArrays, threshold: float, *, deadline: Deadline,
              max_bytes: float, tables: Tables | None = None, beam_width: int | None = None,
              progress: Progress | None = None, upper_bound: float = math.inf,
              lower_bound: float = 0.0) -> SweepResult:
    """One sweep of the bounded sparse DP (module docstring), n >= 3, keeping the states
    with ``V + h <= threshold``.

    The sweep finds every path of cost <= threshold (up to dominance, which keeps an
    optimal one), so when the last layer has a state the cheapest is the optimum; when
    none survives, every path has a first pruned state, whose ``V + h`` (> threshold)
    its cost is at least: the least of these is a lower bound.  ``threshold`` may be the
    cost of a known solution or a guess below it (the threshold schedule of the solver).
    A stopped sweep proves the least of the last finished layer's ``V + h`` and of the
    pruned states' so far (every path crosses that layer live or was pruned before).

    With ``beam_width`` only that many states of smallest ``V + h`` are kept per layer: a
    restricted DP, a heuristic (its path is feasible, its bound means nothing).  Without
    it the sweep is exact and reports each layer's proven bound to ``progress``, capped by
    ``upper_bound`` (a known solution's cost) and never below ``lower_bound`` (proven
    before).
    """
    n = arrays.n
    exact = beam_width is None
    ub = threshold * (1 + PRUNE_TOL_REL)
    tab = tables or Tables.of(arrays)
    D, H, P, col, W, gm, F, fm = (tab.D, tab.H, tab.P, tab.col, tab.W, tab.group_masks, tab.F,
                                  tab.free_masks)
    masks, offs, pts, vals, fmin, pruned_fmin = _first_layer(
        arrays.points, arrays.can_meet, H, P, col, W, gm, F, fm, ub, tab.T3, tab.tri, tab.FV,
        tab.FK)
    pruned_fmin = float(pruned_fmin)

    def proven(layer_fmin: float) -> float:
        return max(lower_bound, min(upper_bound, layer_fmin, pruned_fmin))

    layers = [Layer(masks, offs, pts, vals)]
    out = SweepResult("time", bound=proven(float(fmin)), states_live=layers[0].states,
                      layers_done=1, peak_layer_states=layers[0].states,
                      layer_states=[layers[0].states])
    if exact and progress is not None:
        progress.bound(out.bound)
    held = layers[0].nbytes + tab.nbytes
    for c in range(2, n):
        if layers[-1].states == 0:
            break
        began = time.perf_counter()
        targets = _candidate_targets(layers[-1].masks, n)
        parts = []
        fs = []
        layer_fmin = math.inf
        for start in range(0, targets.shape[0], TARGETS_PER_CHUNK):
            if deadline.expired():
                out.status, out.held_bytes = "time", held
                return out
            prev = layers[-1]
            res = _extend(arrays.can_meet, D, H, P, col, W, gm, F, fm, ub, prev.masks,
                          prev.offsets, prev.pts, prev.vals,
                          targets[start:start + TARGETS_PER_CHUNK], tab.T3, tab.tri, tab.FV,
                          tab.FK)
            parts.append(res[:4])
            fs.append(res[4])
            layer_fmin = min(layer_fmin, float(res[5]))
            out.states_pruned += int(res[6])
            out.states_dominated += int(res[7])
            pruned_fmin = min(pruned_fmin, float(res[8]))
            held += sum(int(a.nbytes) for a in res[:5])
            if held > max_bytes:
                out.status, out.held_bytes = "memory", held
                return out
        layer = _concat(parts)
        if not exact and layer.states > int(beam_width):
            layer = _keep_best(layer, np.concatenate(fs), int(beam_width))
            out.truncated = True
        held -= sum(int(f.nbytes) for f in fs) + sum(int(a.nbytes) for p in parts for a in p)
        held += layer.nbytes
        layers.append(layer)
        out.states_live += layer.states
        out.peak_layer_states = max(out.peak_layer_states, layer.states)
        out.layer_states.append(layer.states)
        out.layers_done = c
        log.debug("layer %d: %d live states in %.2f s (threshold %.6g)", c, layer.states,
                  time.perf_counter() - began, threshold)
        if exact:
            out.bound = max(out.bound, proven(layer_fmin))
            if progress is not None:
                progress.bound(out.bound)
    out.held_bytes = held
    full = layers[-1]
    found = len(layers) == n - 1 and full.states > 0
    if found:
        out.best = float(full.vals.min())
        out.meetings = _backtrack(layers, D, arrays.can_meet, n)
    if not exact and out.truncated:
        out.status = "beam"
    elif found:
        out.status, out.bound = "optimal", max(lower_bound, min(out.best, upper_bound))
    else:
        # Every path has a first pruned state: its V + h is at most the path's cost.
        out.status, out.bound = "exhausted", max(lower_bound, min(upper_bound, pruned_fmin))
    return out


#: States a threshold sweep aims at, as a multiple of the last exhausted one's.
THRESHOLD_GROWTH = 4.0
#: The first threshold: this share of the way from the root bound to the upper bound.
FIRST_THRESHOLD_SHARE = 0.25
#: A threshold within this share of the gap below the upper bound becomes the upper bound.
THRESHOLD_SNAP_SHARE = 0.1


def root_bound(arrays: MeetingArrays, tables: Tables) -> float:
    """The least ``V + h`` of the first layer: every path starts there."""
    t = tables
    fmin = _first_layer(arrays.points, arrays.can_meet, t.H, t.P, t.col, t.W, t.group_masks, t.F,
                        t.free_masks, math.inf, t.T3, t.tri, t.FV, t.FK)[4]
    return max(0.0, float(fmin))


def next_threshold(lower: float, upper: float, tried: list[tuple[float, int]]) -> float:
    """The next threshold of the schedule: above the proven ``lower`` bound, at most the
    ``upper`` bound (a known solution's cost, which always ends the schedule).

    Live states grow about exponentially with the threshold, so after two exhausted
    sweeps ``(t, states)`` the rate is fitted and the threshold chosen whose sweep is
    predicted to hold :data:`THRESHOLD_GROWTH` times the last one's states (the sweeps
    before the last then cost about a third of it).  Before that (or when the
    states did not grow): a quarter of the gap, then half, then all of it.  A threshold
    within :data:`THRESHOLD_SNAP_SHARE` of the gap below ``upper`` becomes ``upper``.
    Any choice keeps the solver exact; this one only decides how much work is repeated.
    """
    gap = upper - lower
    if gap <= 0:
        return upper
    if len(tried) < 2 or tried[-1][1] <= tried[-2][1]:
        t = lower + min(1.0, FIRST_THRESHOLD_SHARE * 2.0 ** len(tried)) * gap
    else:
        (t0, n0), (t1, n1) = tried[-2], tried[-1]
        rate = math.log(n1 / max(n0, 1)) / max(t1 - t0, 1e-300)
        t = t1 + math.log(THRESHOLD_GROWTH) / rate
    t = max(t, lower)
    if t >= upper - THRESHOLD_SNAP_SHARE * gap:
        return upper
    return t


class PropagationExactBounded(BaseSolver):
    """Exact DP over live states only, bounded by an upper bound and admissible completion
    bounds; a threshold schedule below the upper bound.

    Parameters
    ----------
    max_memory_gib : float
        Stop (with the solution and the proven bound, status ``feasible``) when the live
        states and tables would exceed this size (GiB).
    upper_bound_time_share : float
        Share of the time limit given to the local search that provides the upper bound.
    gtsp_time_share : float
        Share of the time limit given to ``gtsp`` for a second upper bound (0 skips it).
    beam_width : int
        States per layer of the first restricted (beam) sweep, run before the exact one to
        lower the upper bound; each further one is 4 times wider (0 skips them).
    beam_time_share : float
        Share of the time limit the restricted sweeps may use (a wider one starts only if
        it is predicted to end within it).
    group_time_share : float
        Share of the time limit the group completion tables may take to build (the
        numbers of groups are the largest predicted to fit).
    max_groups : int
        Most groups of the group completion table (``2^r n(n-1)/2`` float32 values; 0 or
        1 leaves the term out).
    splits : int
        Group completion tables, each over its own k-means split (h takes the largest);
        two splits of r groups prune far more than one of r + 1 at about the same cost.
    max_free_groups : int
        Most groups of the free group completion table (the same size, built about four
        times slower; 0 or 1 leaves it out).
    thresholds : bool
        Run the exact sweeps with thresholds below the upper bound, raised after each
        sweep that finds nothing (false: one sweep at the upper bound).
    split_candidates : int
        Most k-means splits tried for the group term (the ``splits`` sized ones and
        further ones of the same size while they fit a tenth of the limit), of which the
        ``splits`` whose probe sweeps keep the fewest live states are used
        (:mod:`.exact_bounded_splits`; at most ``splits`` tries only those).
    triples : bool
        Add the triple term to h (the shortest path from the current point through three
        uninformed clusters, in the best order; a ``n(n-1)/2 x C(n-1, 3)`` float32 table).
    """

    name = "exact-bounded"
    # 2: the group splits are chosen by probe sweeps (split_candidates).
    # 3: the triple term in h (triples).
    version = "3"
    # max_n = 30: proofs at n = 28..30 take minutes (uniform n = 30 seed 0: 282 s), which
    # the references' 10-minute budget affords; beyond it the live states outgrow 4 GiB
    # before the sweep gets near the optimum, and a time-out still leaves a valid bound.
    tags = SolverTags(problems=frozenset({"propagation"}), exact=True, deterministic=True,
                      anytime=True, returns_bound=True, max_n=30)

    @classmethod
    def warm_up(cls) -> None:
        # The upper bounds are local-search's and gtsp's (their own large-n kernels); a
        # solve at n = WARM_UP_N then passes the beams, the group tables, the triple term and the
        # sweeps.  On an empty numba cache a 3 s solve at n = 30 took 16 s, compiling them.
        from orderbench.solvers.propagation.gtsp import PropagationGTSP

        warm_up_once(PropagationLocalSearch)
        warm_up_once(PropagationGTSP)
        warm_up_by_solving(cls(), "propagation", n=WARM_UP_N)

    def __init__(self, max_memory_gib: float = 4.0, upper_bound_time_share: float = 0.05,
                 gtsp_time_share: float = 0.05, beam_width: int = 2000,
                 beam_time_share: float = 0.3, group_time_share: float = 0.2,
                 max_groups: int = 18, splits: int = 2, max_free_groups: int = 0,
                 thresholds: bool = True, split_candidates: int = 8,
                 triples: bool = True) -> None:
        self.max_memory_gib = max_memory_gib
        self.upper_bound_time_share = upper_bound_time_share
        self.gtsp_time_share = gtsp_time_share
        self.beam_width = beam_width
        self.beam_time_share = beam_time_share
        self.group_time_share = group_time_share
        self.max_groups = max_groups
        self.splits = splits
        self.max_free_groups = max_free_groups
        self.thresholds = thresholds
        self.split_candidates = split_candidates
        self.triples = triples

    def _solve(self, problem, *, time_limit_s, seed, progress=None):
        max_gib = options.number(self.name, "max_memory_gib", self.max_memory_gib, minimum=0.0,
                                 minimum_exclusive=True)
        ub_share = options.number(self.name, "upper_bound_time_share", self.upper_bound_time_share,
                                  minimum=0.0, maximum=1.0)
        gtsp_share = options.number(self.name, "gtsp_time_share", self.gtsp_time_share,
                                    minimum=0.0, maximum=1.0)
        beam = int(options.number(self.name, "beam_width", self.beam_width, minimum=0.0))
        beam_share = options.number(self.name, "beam_time_share", self.beam_time_share,
                                    minimum=0.0, maximum=1.0)
        group_share = options.number(self.name, "group_time_share", self.group_time_share,
                                     minimum=0.0, maximum=1.0)
        max_groups = int(options.number(self.name, "max_groups", self.max_groups, minimum=0.0,
                                        maximum=24.0))
        splits = options.integer(self.name, "splits", self.splits, minimum=1)
        max_free = int(options.number(self.name, "max_free_groups", self.max_free_groups,
                                      minimum=0.0, maximum=24.0))
        thresholds = options.flag(self.name, "thresholds", self.thresholds)
        candidates = options.integer(self.name, "split_candidates", self.split_candidates,
                                     minimum=1)
        triples = options.flag(self.name, "triples", self.triples)
        n = problem.n
        if n > 63:
            raise ValueError(f"exact-bounded: n = {n} does not fit a 63-bit set mask")
        deadline = Deadline(time_limit_s)
        limit_s = float(time_limit_s)
        arrays = MeetingArrays.from_problem(problem)
        best = _Incumbent(arrays, progress)
        heuristic = PropagationLocalSearch(stall_rounds=30).solve(
            problem, time_limit_s=max(1e-3, ub_share * limit_s), seed=seed)
        assert heuristic.solution is not None
        best.offer(heuristic.solution)
        stats: dict[str, object] = {"upper_bound_local_search": best.cost}
        if n <= 2:
            if progress is not None:
                progress.bound(best.cost)
            return SolverResult(Status.OPTIMAL, best.solution, bound=best.cost,
                                objective=best.cost)
        if gtsp_share > 0 and n >= GTSP_MIN_N:
            from orderbench.solvers.propagation.gtsp import PropagationGTSP

            other = PropagationGTSP().solve(problem, time_limit_s=gtsp_share * limit_s,
                                            seed=seed)
            if other.solution is not None:
                best.offer(other.solution)
            stats["upper_bound_gtsp"] = best.cost
        began = deadline.elapsed_s()
        tables = Tables.within(arrays, problem.instance.positions, seed=seed,
                               time_s=group_share * limit_s, max_groups=max_groups,
                               max_free_groups=max_free, splits=splits,
                               max_bytes=min(MAX_GROUP_TABLE_BYTES, 0.25 * max_gib * 2**30),
                               triples=triples)
        tables_s = deadline.elapsed_s() - began
        max_bytes = max_gib * 2**30
        res = _beams(arrays, tables, best, beam, beam_share * limit_s, deadline, max_bytes, stats)
        stats["upper_bound_beam"] = best.cost
        probes: list = []
        split_tries = tables.splits
        if res is None:
            # After the beams: their incumbent sets a better probe threshold, and the
            # beams keep their time.  A build of one more split takes about the tables'
            # time over the splits (the growth steps before the last cost a fifth more).
            tables, probes, split_tries = choose_splits(
                arrays, problem.instance.positions, tables, seed=seed, candidates=candidates,
                upper_bound=best.cost, time_s=max(0.0, min(PROBE_TIME_SHARE * limit_s,
                                                           deadline.remaining_s())),
                build_s=tables_s / (1.2 * tables.splits),
                max_bytes=1.5 * min(MAX_GROUP_TABLE_BYTES, 0.25 * max_gib * 2**30))
        stats.update(completion_groups=tables.groups, completion_splits=tables.splits,
                     completion_split_probes=[p.states_live for p in probes],
                     completion_split_candidates=split_tries,
                     completion_free_groups=tables.free_groups,
                     tables_s=tables_s)
        lower = root_bound(arrays, tables)
        if progress is not None:
            progress.bound(min(lower, best.cost))
        tried: list[tuple[float, int]] = []
        sweeps = 0
        while res is None or res.status == "exhausted":
            if res is not None:
                lower = max(lower, res.bound)
                if lower >= best.cost * (1 - PRUNE_TOL_REL):
                    break  # nothing cheaper than the incumbent exists
            t = next_threshold(lower, best.cost, tried) if thresholds else best.cost
            res = sparse_dp(arrays, t, deadline=deadline, max_bytes=max_bytes, tables=tables,
                            progress=progress, upper_bound=best.cost, lower_bound=lower)
            sweeps += 1
            log.info("threshold %.6g: %s, %d live states, bound %.6g", t, res.status,
                     res.states_live, res.bound)
            if res.status == "exhausted":
                tried.append((t, res.states_live))
            stats.setdefault("thresholds", []).append(t)
        stats.update(states_live=res.states_live, states_pruned=res.states_pruned,
                     states_dominated=res.states_dominated, layers_done=res.layers_done,
                     peak_layer_states=res.peak_layer_states, held_bytes=res.held_bytes,
                     layer_states=res.layer_states,
                     sweep=res.status, sweeps=sweeps, runtime_s=deadline.elapsed_s(),
                     peak_rss_bytes=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)
        if res.status in ("time", "memory"):
            why = "time limit" if res.status == "time" else f"max_memory_gib = {max_gib}"
            bound = min(max(lower, res.bound), best.cost)
            if progress is not None:
                progress.bound(bound)
            return SolverResult(Status.FEASIBLE, best.solution, bound=bound,
                                objective=best.cost, stats=stats,
                                message=f"{why} after {res.layers_done} of {n - 1} layers of "
                                        f"sweep {sweeps}; the solution is the best heuristic "
                                        "one")
        if res.status == "optimal":
            assert res.meetings is not None
            best.offer(Solution(tuple(res.meetings)))
        # Proven: the DP's path is the optimum, or nothing cheaper than the incumbent exists.
        if progress is not None:
            progress.incumbent(best.solution, best.cost)
            progress.bound(best.cost)
        return SolverResult(Status.OPTIMAL, best.solution, bound=best.cost, objective=best.cost,
                            stats=stats)


#: Share of the time limit for building and probing further group split candidates.
PROBE_TIME_SHARE = 0.1
#: Smallest n at which ``gtsp`` is run for a second upper bound (below, local search and
#: the beams are optimal or close on every benchmark instance).
GTSP_MIN_N = 20
#: Size of the warm-up solve (:meth:`PropagationExactBounded.warm_up`): from GTSP_MIN_N on
#: every phase runs, so every kernel a timed solve calls is compiled before its clock.
WARM_UP_N = GTSP_MIN_N


class _Incumbent:
    """The best verified-cost solution so far, reported to ``progress`` on improvement."""

    def __init__(self, arrays: MeetingArrays, progress: Progress | None) -> None:
        self.arrays = arrays
        self.progress = progress
        self.solution: Solution | None = None
        self.cost = math.inf

    def offer(self, solution: Solution) -> bool:
        cost = sequence_cost(self.arrays, np.array(solution.informers),
                             np.array(solution.informees))
        if cost >= self.cost:
            return False
        self.solution, self.cost = solution, cost
        if self.progress is not None:
            self.progress.incumbent(solution, cost)
        return True


def _beams(arrays: MeetingArrays, tables: Tables, best: _Incumbent, width: int,
           budget_s: float, deadline: Deadline, max_bytes: float,
           stats: dict[str, object]) -> SweepResult | None:
    """Restricted sweeps at the incumbent's cost, each 4 times wider while the next is
    predicted to end within ``budget_s`` (from the solve's start): their paths are often
    much better than the heuristics' from n = 24 on, and a lower upper bound prunes the
    exact sweeps harder.  Returns the sweep if one never had to drop a state (it was the
    exact sweep at the incumbent's cost, so its answer is proven), else None."""
    while width > 0:
        began = deadline.elapsed_s()
        res = sparse_dp(arrays, best.cost, deadline=deadline, max_bytes=max_bytes,
                        tables=tables, beam_width=width, upper_bound=best.cost)
        stats["beam_width"] = width
        if res.meetings is not None:
            best.offer(Solution(tuple(res.meetings)))
        if res.status in ("optimal", "exhausted"):
            return res
        took = deadline.elapsed_s() - began
        if res.status != "beam" or deadline.elapsed_s() + 4.0 * took > budget_s:
            return None
        width *= 4
    return None
