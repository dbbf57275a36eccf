"""GTSP engine: the Noon-Bean transformation to an asymmetric TSP, solved by LKH via elkai.

Noon-Bean (Noon and Bean 1993): the nodes of each cluster ``c_0 .. c_{r-1}`` are put on a
zero-cost cycle ``c_q -> c_{q+1}``, and every arc leaving the cluster is shifted to the
cycle predecessor and charged a constant ``M``: ``A[c_q, w] = D[c_{q+1}, w] + M`` for a node
``w`` of another cluster.  A tour that enters the cluster at ``c_k`` runs around the cycle
to ``c_{k-1}`` for free and leaves at the price ``D[c_k, w] + M``: it pays exactly the GTSP
path through ``c_k``.  Every tour that keeps clusters contiguous crosses exactly ``K``
cluster boundaries (``K`` clusters plus the origin's), so ``M`` adds a constant, and with
``M`` above the length of any path, splitting a cluster never pays.  Arcs back to the
origin cost ``M`` only, which turns the tour into the open path from the origin.  Arcs
inside a cluster other than the cycle are forbidden (cost ``FORBIDDEN``).

LKH takes integers and multiplies them by its internal precision, so the lengths are
scaled to keep every entry far below 2^31 (:func:`arc_scale`); a path's length moves by at
most ``(n - 1) / (2 * scale)`` through rounding.  The time limit is LKH's ``TIME_LIMIT``,
which excludes its preprocessing, so it gets half the budget.  A tour
that splits a cluster anyway (possible for a heuristic) is decoded by first visits.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from orderbench.solvers.propagation.gtsp_reduction import GtspReduction

#: Share of the budget given to LKH's search (its preprocessing takes the rest).
PREPROCESSING_SHARE = 0.5
#: Iterations of LKH's subgradient ascent before it must improve (LKH's default is n / 2).
INITIAL_PERIOD = 50
#: LKH trials (kicks of its local search) per run; the default, one per node, can outlast
#: the time limit, which LKH checks only between trials.
MAX_TRIALS = 50

#: Largest integer arc cost given to LKH (it multiplies by its precision, 100 by default).
MAX_ENTRY = 10**6


def arc_scale(dist: NDArray[np.float64], num_clusters: int) -> float:
    """Units per length unit such that ``M = (K + 2) * max arc`` stays at ``MAX_ENTRY``."""
    longest = max(float(dist.max()), 1e-300)
    return min(10**4, MAX_ENTRY / (num_clusters + 2)) / longest


def noon_bean_matrix(reduction: GtspReduction) -> tuple[NDArray[np.int64], list[int]]:
    """The ATSP matrix and its node map (ATSP node -> GTSP node; both start with the origin)."""
    dist = reduction.arc_lengths()
    clusters = reduction.clusters()
    scale = arc_scale(dist, len(clusters))
    cost = np.rint(dist * scale).astype(np.int64)
    big_m = int(cost.max()) * (len(clusters) + 2)
    forbidden = 2 * big_m
    node_map = [0] + [int(v) for c in clusters for v in c]
    cost = cost[np.ix_(node_map, node_map)]
    size = len(node_map)
    out = np.empty((size, size), dtype=np.int64)
    # The origin is a cluster of its own, so its row is a plain shifted row.
    out[0] = cost[0] + big_m
    start = 1
    for c in clusters:
        r = len(c)
        block = np.arange(start, start + r)
        succ = np.roll(block, -1)
        out[block] = cost[succ] + big_m
        out[np.ix_(block, block)] = forbidden
        if r > 1:
            out[block, succ] = 0
        start += r
    np.fill_diagonal(out, 0)
    return out, node_map


def solve_gtsp_lkh(reduction: GtspReduction, *, time_limit_s: float, seed: int,
                   initial_path: list[int] | None = None) -> list[int] | None:
    """A GTSP path (node numbers, origin left out) found by LKH, or None if it found none.

    ``initial_path`` is not used (elkai exposes no initial tour).

    Raises
    ------
    ImportError
        If elkai is not installed.
    """
    try:
        from elkai import _elkai
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("gtsp: engine 'lkh' needs the package elkai (pip install elkai)") from exc
    matrix, node_map = noon_bean_matrix(reduction)
    size = matrix.shape[0]
    if size < 3:  # LKH refuses tiny instances; a single cluster needs no search
        return [node_map[q] for q in range(1, size)]
    # LKH's TIME_LIMIT leaves out its preprocessing (the subgradient ascent on the 2x
    # symmetric transform), which at a few hundred nodes takes as long again: it gets half
    # the budget, and the ascent is cut short by INITIAL_PERIOD.
    search_s = max(0.01, PREPROCESSING_SHARE * float(time_limit_s))
    params = (f"RUNS = 1\nTRACE_LEVEL = 0\nSEED = {int(seed) % 2**31 + 1}\n"
              f"INITIAL_PERIOD = {INITIAL_PERIOD}\nMAX_TRIALS = {MAX_TRIALS}\n"
              f"TIME_LIMIT = {search_s:.3f}\nPROBLEM_FILE = :stdin:\n")
    rows = "\n".join(" ".join(map(str, row)) for row in matrix.tolist())
    problem = (f"TYPE : ATSP\nDIMENSION : {size}\nEDGE_WEIGHT_TYPE : EXPLICIT\n"
               f"EDGE_WEIGHT_FORMAT : FULL_MATRIX\nEDGE_WEIGHT_SECTION\n{rows}\nEOF\n")
    tour = [q - 1 for q in _elkai.solve_problem(params, problem)]
    if sorted(tour) != list(range(size)):
        return None
    at = tour.index(0)
    tour = tour[at:] + tour[:at]
    # The node where the tour enters a cluster is the one it pays for: keep first visits.
    path: list[int] = []
    seen: set[int] = set()
    for q in tour[1:]:
        node = node_map[q]
        cluster = int(reduction.informees[node - 1])
        if cluster not in seen:
            seen.add(cluster)
            path.append(node)
    return path
